//! `--policy ws://HOST:PORT`: a client of openpi's policy-server protocol, so existing servers (openpi,
//! LeRobot, BEHAVIOR and others speak it) can be evaluated unchanged.
//!
//! Protocol: on connect the server sends its metadata (msgpack); each request is one msgpack map of the
//! observation, numpy arrays in openpi's `msgpack_numpy` encoding (a map with binary keys `__ndarray__`,
//! `data`, `dtype`, `shape`), answered by one binary frame holding the action map; a text frame is a server
//! error. openpi has no reset message: servers see `step == 0` at the start of each episode.
//!
//! Failure handling: a lost connection is re-established with backoff and the request re-sent once (a
//! server restarted between episodes is picked up again); a request that gets no answer within the
//! timeout fails that episode, and the connection is dropped so a late answer cannot be taken for the
//! next request's.
//!
//! Several servers of one policy (`ws://A,ws://B`, `connect_servers`): an instance keeps one connection, to
//! one server at a time. When that server is lost (unreachable after the backoff, or the connection broke
//! twice), the episode fails with that reason and the instance moves to the next server in the list at the
//! start of its next episode, so the harness can run the failed episode again elsewhere
//! (`is_connection_failure` tells such a failure from the policy's own).

use crate::wire::{action_from_array, action_from_fields, encode_observation, Array, DType, Field};
use contract::*;
use rmpv::Value;
use std::net::TcpStream;
use std::time::{Duration, Instant};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

type Conn = WebSocket<MaybeTlsStream<TcpStream>>;

pub struct WebsocketPolicy {
    /// The servers, one for a plain `ws://` policy; `current` is the one in use.
    urls: Vec<String>,
    current: usize,
    /// The current server was lost during the last episode: move on at the next reset.
    lost: bool,
    conn: Option<Conn>,
    timeout: Duration,
    metadata: serde_json::Value,
}

/// Backoff between reconnection attempts: about 3 s in all before a request is given up.
const BACKOFF_MS: [u64; 5] = [100, 200, 400, 800, 1600];

fn bin(s: &str) -> Value {
    Value::Binary(s.as_bytes().to_vec())
}

fn ndarray(a: Array) -> Value {
    Value::Map(vec![
        (bin("__ndarray__"), Value::Boolean(true)),
        (bin("data"), Value::Binary(a.data)),
        (bin("dtype"), Value::String(a.dtype.numpy().into())),
        (
            bin("shape"),
            Value::Array(a.shape.iter().map(|&d| Value::from(d as u64)).collect()),
        ),
    ])
}

/// Encodes an observation as openpi's msgpack_numpy would.
pub fn encode_request(obs: &Observation) -> Vec<u8> {
    let map = encode_observation(obs)
        .into_iter()
        .map(|(k, f)| {
            let v = match f {
                Field::Array(a) => ndarray(a),
                Field::Str(s) => Value::String(s.into()),
                Field::Int(i) => Value::from(i),
                Field::StrList(v) => Value::Array(v.into_iter().map(|s| Value::String(s.into())).collect()),
            };
            (Value::String(k.into()), v)
        })
        .collect();
    let mut buf = Vec::new();
    rmpv::encode::write_value(&mut buf, &Value::Map(map)).expect("writing to a Vec cannot fail");
    buf
}

fn key_is(k: &Value, name: &str) -> bool {
    match k {
        Value::String(s) => s.as_str() == Some(name),
        Value::Binary(b) => b == name.as_bytes(),
        _ => false,
    }
}

fn get<'a>(map: &'a [(Value, Value)], name: &str) -> Option<&'a Value> {
    map.iter().find(|(k, _)| key_is(k, name)).map(|(_, v)| v)
}

/// A numeric value (openpi ndarray, nested list or number) as (shape, f64 values).
fn numeric(v: &Value) -> Result<(Vec<usize>, Vec<f64>), String> {
    match v {
        Value::Map(m) if get(m, "__ndarray__").is_some() => {
            let dtype = get(m, "dtype")
                .and_then(|d| d.as_str())
                .ok_or("ndarray without dtype")?;
            let dtype = DType::from_numpy(dtype).ok_or_else(|| format!("unsupported dtype {dtype}"))?;
            let shape: Vec<usize> = get(m, "shape")
                .and_then(|s| s.as_array())
                .ok_or("ndarray without shape")?
                .iter()
                .map(|d| d.as_u64().unwrap_or(0) as usize)
                .collect();
            let data = match get(m, "data") {
                Some(Value::Binary(b)) => b.clone(),
                _ => return Err("ndarray without data".into()),
            };
            if data.len() != shape.iter().product::<usize>() * dtype.size() {
                return Err(format!(
                    "ndarray data of {} bytes does not match shape {shape:?} {dtype:?}",
                    data.len()
                ));
            }
            Ok((shape.clone(), Array { dtype, shape, data }.to_f64()))
        }
        Value::Map(m) if get(m, "__npgeneric__").is_some() => {
            numeric(get(m, "data").ok_or("npgeneric without data")?)
        }
        Value::Array(items) => {
            let parts: Vec<(Vec<usize>, Vec<f64>)> = items.iter().map(numeric).collect::<Result<_, _>>()?;
            let inner = parts.first().map(|p| p.0.clone()).unwrap_or_default();
            if parts.iter().any(|p| p.0 != inner) {
                return Err("ragged nested list".into());
            }
            let mut shape = vec![parts.len()];
            shape.extend(inner);
            Ok((shape, parts.into_iter().flat_map(|p| p.1).collect()))
        }
        Value::F64(x) => Ok((vec![], vec![*x])),
        Value::F32(x) => Ok((vec![], vec![*x as f64])),
        Value::Integer(i) => Ok((vec![], vec![i.as_f64().unwrap_or(f64::NAN)])),
        Value::Boolean(b) => Ok((vec![], vec![*b as u8 as f64])),
        other => Err(format!("not a number or array: {other}")),
    }
}

/// Decodes the server's answer: `{"actions": array}` / `{"action": array}` (openpi's convention), the
/// named-field map, or a bare array.
pub fn decode_action(bytes: &[u8]) -> Result<Action, PolicyError> {
    let bad = |m: String| PolicyError::Failed(format!("invalid action from the policy server: {m}"));
    let v = rmpv::decode::read_value(&mut &bytes[..]).map_err(|e| bad(format!("not msgpack ({e})")))?;
    let arr = |v: &Value| {
        numeric(v)
            .map_err(bad)
            .and_then(|(s, x)| action_from_array(&s, &x))
    };
    match &v {
        Value::Map(m) if get(m, "__ndarray__").is_none() => {
            if let Some(a) = get(m, "actions").or_else(|| get(m, "action")) {
                return arr(a);
            }
            action_from_fields(&|k| get(m, k).and_then(|x| numeric(x).ok()))
        }
        other => arr(other),
    }
}

fn to_json(v: &Value) -> serde_json::Value {
    match v {
        Value::Nil => serde_json::Value::Null,
        Value::Boolean(b) => (*b).into(),
        Value::Integer(i) => i
            .as_i64()
            .map(Into::into)
            .or_else(|| i.as_u64().map(Into::into))
            .unwrap_or(serde_json::Value::Null),
        Value::F32(x) => (*x as f64).into(),
        Value::F64(x) => (*x).into(),
        Value::String(s) => s.as_str().unwrap_or("").into(),
        Value::Binary(b) => format!("<{} bytes>", b.len()).into(),
        Value::Array(a) => a.iter().map(to_json).collect(),
        Value::Map(m) => {
            if get(m, "__ndarray__").is_some() {
                return serde_json::json!({ "ndarray_shape": get(m, "shape").map(to_json) });
            }
            m.iter()
                .map(|(k, v)| {
                    (
                        k.as_str()
                            .map(String::from)
                            .unwrap_or_else(|| String::from_utf8_lossy(k.as_slice().unwrap_or(b"?")).into()),
                        to_json(v),
                    )
                })
                .collect::<serde_json::Map<_, _>>()
                .into()
        }
        Value::Ext(..) => serde_json::Value::Null,
    }
}

impl WebsocketPolicy {
    /// Connects (with backoff) and reads the server's metadata; an unreachable server is an error here,
    /// before any episode runs.
    pub fn connect(url: &str, timeout: Duration) -> Result<WebsocketPolicy, String> {
        let mut p = WebsocketPolicy {
            urls: vec![url.into()],
            current: 0,
            lost: false,
            conn: None,
            timeout,
            metadata: serde_json::Value::Null,
        };
        p.ensure_connected().map_err(|e| format!("cannot reach the policy server at {url}: {e} (start the server first, e.g. policy/examples/serve_policy.py)"))?;
        Ok(p)
    }

    /// One instance over several servers of the same policy, starting on `urls[first mod S]`, or the next
    /// reachable one in the list when that one is down; an error only when none is reachable.
    pub fn connect_servers(
        urls: Vec<String>,
        first: usize,
        timeout: Duration,
    ) -> Result<WebsocketPolicy, String> {
        let n = urls.len();
        let mut p = WebsocketPolicy {
            urls,
            current: first % n.max(1),
            lost: false,
            conn: None,
            timeout,
            metadata: serde_json::Value::Null,
        };
        let mut errors = Vec::new();
        for _ in 0..n {
            match p.ensure_connected() {
                Ok(()) => return Ok(p),
                Err(e) => errors.push(format!("{}: {e}", p.url())),
            }
            p.current = (p.current + 1) % n;
        }
        Err(format!("cannot reach any of the policy servers ({}) (start the servers first, e.g. policy/examples/serve_policy.py)", errors.join("; ")))
    }

    /// The server in use.
    pub fn url(&self) -> &str {
        &self.urls[self.current]
    }

    fn open(&self) -> Result<(Conn, serde_json::Value), String> {
        let (mut ws, _) = tungstenite::connect(self.url()).map_err(|e| e.to_string())?;
        set_timeout(&mut ws, Some(self.timeout));
        match ws
            .read()
            .map_err(|e| format!("no metadata from the server: {e}"))?
        {
            Message::Binary(b) => {
                let v = rmpv::decode::read_value(&mut &b[..])
                    .map_err(|e| format!("metadata is not msgpack: {e}"))?;
                Ok((ws, to_json(&v)))
            }
            Message::Text(t) => Err(format!("server error: {t}")),
            other => Err(format!("unexpected first frame {other:?}")),
        }
    }

    fn ensure_connected(&mut self) -> Result<(), String> {
        if self.conn.is_some() {
            return Ok(());
        }
        let mut last = String::new();
        for (i, wait) in std::iter::once(0).chain(BACKOFF_MS).enumerate() {
            std::thread::sleep(Duration::from_millis(wait));
            match self.open() {
                Ok((c, meta)) => {
                    self.conn = Some(c);
                    self.metadata = meta;
                    return Ok(());
                }
                Err(e) => last = format!("{e} (after {} attempts)", i + 1),
            }
        }
        Err(last)
    }

    /// One request/response; Err(true, msg) when the connection broke (worth one reconnect).
    fn round_trip(&mut self, request: &[u8]) -> Result<Action, (bool, PolicyError)> {
        let conn = self.conn.as_mut().expect("connected");
        let url = &self.urls[self.current];
        if let Err(e) = conn.send(Message::Binary(request.to_vec().into())) {
            return Err((
                true,
                PolicyError::Failed(format!("policy server {url} connection lost: {e}")),
            ));
        }
        let t0 = Instant::now();
        loop {
            match conn.read() {
                Ok(Message::Binary(b)) => return decode_action(&b).map_err(|e| (false, e)),
                Ok(Message::Text(t)) => {
                    return Err((
                        false,
                        PolicyError::Failed(format!("policy server error: {}", t.as_str().trim())),
                    ))
                }
                Ok(Message::Ping(_) | Message::Pong(_) | Message::Frame(_)) => continue,
                Ok(Message::Close(_)) => {
                    return Err((
                        true,
                        PolicyError::Failed(format!("policy server {url} closed the connection")),
                    ))
                }
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return Err((
                        false,
                        PolicyError::Failed(format!(
                            "policy timeout: no answer from {url} within {:.1} s (--policy-timeout)",
                            t0.elapsed().as_secs_f64()
                        )),
                    ));
                }
                Err(e) => {
                    return Err((
                        true,
                        PolicyError::Failed(format!("policy server {url} connection lost: {e}")),
                    ))
                }
            }
        }
    }
}

/// Ends a connection with the closing handshake (a close frame, then the server's answering one), so that
/// the server sees a clean end of the session instead of a dropped socket (a `websockets` server logs
/// `ConnectionClosedError: no close frame received or sent` otherwise). Bounded by a short timeout: a
/// server that does not answer is left behind.
fn close_gracefully(mut ws: Conn) {
    set_timeout(&mut ws, Some(CLOSE_TIMEOUT));
    if ws.close(None).is_err() {
        return;
    }
    let t0 = Instant::now();
    while t0.elapsed() < CLOSE_TIMEOUT {
        match ws.read() {
            Ok(_) => continue,
            Err(_) => break, // ConnectionClosed once the server answered, or the timeout.
        }
    }
}

const CLOSE_TIMEOUT: Duration = Duration::from_secs(2);

/// Whether a failure reason is one of this client's lost-server failures (`policy server URL unreachable`,
/// `… connection lost`, `… closed the connection`), not an answer of the policy.
pub fn is_connection_failure(reason: &str) -> bool {
    reason.contains("policy server ")
        && (reason.contains(" unreachable: ")
            || reason.contains(" connection lost: ")
            || reason.ends_with(" closed the connection"))
}

impl Drop for WebsocketPolicy {
    fn drop(&mut self) {
        if let Some(ws) = self.conn.take() {
            close_gracefully(ws);
        }
    }
}

fn set_timeout(ws: &mut Conn, t: Option<Duration>) {
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        let _ = s.set_read_timeout(t);
        let _ = s.set_write_timeout(t);
    }
}

impl Policy for WebsocketPolicy {
    fn name(&self) -> String {
        self.url().to_string()
    }
    fn needs(&self) -> ObservationNeeds {
        ObservationNeeds {
            cameras: true,
            expert: false,
            segmentation: false,
        }
    }
    fn reset(&mut self, _: &EpisodeInfo) -> Result<(), PolicyError> {
        if std::mem::take(&mut self.lost) {
            // The last episode lost this server: this one starts on the next (a single server: the same).
            self.current = (self.current + 1) % self.urls.len();
            if let Some(ws) = self.conn.take() {
                close_gracefully(ws);
            }
        }
        Ok(())
    }
    fn act(&mut self, obs: &Observation) -> Result<Action, PolicyError> {
        let request = encode_request(obs);
        for attempt in 0..2 {
            if let Err(e) = self.ensure_connected() {
                self.lost = true;
                return Err(PolicyError::Failed(format!(
                    "policy server {} unreachable: {e}",
                    self.url()
                )));
            }
            match self.round_trip(&request) {
                Ok(a) => return Ok(a),
                Err((broken, e)) => {
                    // After a timeout or a broken connection the stream may still deliver a stale answer:
                    // start the next request on a fresh connection (ending this one with a close frame when
                    // the
                    // server is still there to receive it).
                    if let Some(ws) = self.conn.take() {
                        close_gracefully(ws);
                    }
                    if !broken || attempt == 1 {
                        self.lost |= broken;
                        return Err(e);
                    }
                }
            }
        }
        unreachable!()
    }
    fn metadata(&self) -> Option<String> {
        let mut m = serde_json::json!({ "adapter": "openpi-websocket", "url": self.url(), "server_metadata": self.metadata });
        if self.urls.len() > 1 {
            m["servers"] = self.urls.clone().into();
        }
        Some(m.to_string())
    }
}
