//! Adapters for external learned policies: a Python class in the embedded interpreter, or a policy server
//! speaking openpi's websocket protocol (or several such servers, `ws://A,ws://B`, that a run's workers are
//! spread over). Both share the observation/action contract in `wire`.
pub mod python;
pub mod websocket;
pub mod wire;

use contract::Policy;
use std::time::Duration;

/// What `--policy` and its options say.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicySpec {
    /// `oracle`, `noop`, `python:PATH.py:Class`, `python:module:Class`, `ws://HOST:PORT`, or several servers
    /// of one policy joined by commas, `ws://HOST1:PORT,ws://HOST2:PORT`.
    pub spec: String,
    /// `--policy-arg key=value` pairs (constructor keyword arguments of a Python policy).
    pub args: Vec<(String, String)>,
    /// Per-request timeout of external policies.
    pub timeout: Duration,
}

fn is_ws(s: &str) -> bool {
    s.starts_with("ws://") || s.starts_with("wss://")
}

/// The policy servers of a `ws://` spec, in order (one for a single server); None for other policies.
pub fn servers(spec: &str) -> Result<Option<Vec<String>>, String> {
    if !spec.contains(',') {
        return Ok(is_ws(spec).then(|| vec![spec.to_string()]));
    }
    let urls: Vec<String> = spec.split(',').map(|u| u.trim().to_string()).collect();
    for (i, u) in urls.iter().enumerate() {
        if !is_ws(u) {
            return Err(format!("--policy `{spec}` lists several policies, which only policy servers can be (ws://HOST:PORT,ws://HOST:PORT); `{u}` is not a ws:// URL"));
        }
        if urls[..i].contains(u) {
            return Err(format!("--policy `{spec}` names the server {u} twice"));
        }
    }
    Ok(Some(urls))
}

/// Whether an episode's failure reason says its policy server was lost (unreachable, or the connection
/// broke), as opposed to an answer of the policy (an error, a bad action, a timeout).
pub fn is_server_lost(reason: &str) -> bool {
    websocket::is_connection_failure(reason)
}

/// Builds worker `worker`'s instance of an external policy (`python:` or `ws://`), or Ok(None) when `p` names
/// neither: the built-in policies are the caller's to build (`harness::policies`, which falls back to them),
/// so this crate does not link them. Over several servers, worker `worker` starts on server `worker mod S`
/// (the next reachable one if that one is down) and keeps one connection.
pub fn make_external_for_worker(p: &PolicySpec, worker: usize) -> Result<Option<Box<dyn Policy>>, String> {
    if let Some(rest) = p.spec.strip_prefix("python:") {
        return Ok(Some(Box::new(python::PythonPolicy::load(
            rest, &p.args, p.timeout,
        )?)));
    }
    if let Some(urls) = servers(&p.spec)? {
        if urls.len() == 1 {
            return Ok(Some(Box::new(websocket::WebsocketPolicy::connect(
                &urls[0], p.timeout,
            )?)));
        }
        return Ok(Some(Box::new(websocket::WebsocketPolicy::connect_servers(
            urls, worker, p.timeout,
        )?)));
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn server_lists_parse_and_lost_servers_are_told_from_policy_failures() {
        assert_eq!(servers("oracle").unwrap(), None);
        assert_eq!(servers("ws://a:1").unwrap(), Some(vec!["ws://a:1".to_string()]));
        assert_eq!(
            servers("ws://a:1, ws://b:2").unwrap(),
            Some(vec!["ws://a:1".to_string(), "ws://b:2".to_string()])
        );
        assert!(servers("ws://a:1,noop")
            .unwrap_err()
            .contains("`noop` is not a ws:// URL"));
        assert!(servers("ws://a:1,ws://a:1").unwrap_err().contains("twice"));
        for lost in [
            "policy error: policy server ws://a:1 unreachable: refused (after 6 attempts)",
            "policy error: policy server ws://a:1 connection lost: reset",
            "policy error: policy server ws://a:1 closed the connection",
        ] {
            assert!(is_server_lost(lost), "{lost}");
        }
        for not in [
            "policy error: policy server error: ValueError: x",
            "policy error: policy timeout: no answer from ws://a:1 within 1.0 s",
            "invalid action: NaN",
        ] {
            assert!(!is_server_lost(not), "{not}");
        }
    }
}
