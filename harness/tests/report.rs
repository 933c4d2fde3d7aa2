//! `harness report`, opened in a real headless browser (Debian's `chromium`, driven over the DevTools
//! protocol): the report of a 13-task run and of a sweep loads with no console error, every image loads, and
//! the success counts on the pages equal those of each run's summary.json. Skipped, saying so, only where no
//! Chromium is installed (`.ci/run` installs it).

use serde_json::{json, Value};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

mod common;
use common::run_ok;

/// A headless Chromium and one page, driven over the DevTools protocol.
struct Browser {
    child: Child,
    ws: WebSocket<MaybeTlsStream<TcpStream>>,
    session: String,
    next_id: u64,
    /// Console errors, uncaught exceptions and failed loads seen so far, as text.
    errors: Vec<String>,
    _profile: tempfile::TempDir,
}

fn find_browser() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|b| std::env::split_paths(&path).map(move |d| d.join(b)))
        .find(|p| p.is_file())
}

impl Browser {
    fn launch(binary: &Path) -> Browser {
        let profile = tempfile::tempdir().unwrap();
        let mut child = Command::new(binary)
            .args([
                "--headless=new",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--remote-debugging-port=0",
                "--window-size=1280,1600",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg("about:blank")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let stderr = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if let Some(url) = line.split("DevTools listening on ").nth(1) {
                    let _ = tx.send(url.trim().to_string());
                }
            }
        });
        let url = rx
            .recv_timeout(Duration::from_secs(120))
            .expect("chromium did not print its DevTools address within 120 s");
        let (ws, _) = tungstenite::connect(url.as_str()).unwrap();
        if let MaybeTlsStream::Plain(s) = ws.get_ref() {
            s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
        }
        let mut b = Browser {
            child,
            ws,
            session: String::new(),
            next_id: 0,
            errors: Vec::new(),
            _profile: profile,
        };
        let target = b.call("Target.createTarget", json!({ "url": "about:blank" }), false)["targetId"]
            .as_str()
            .unwrap()
            .to_string();
        b.session = b.call(
            "Target.attachToTarget",
            json!({ "targetId": target, "flatten": true }),
            false,
        )["sessionId"]
            .as_str()
            .unwrap()
            .to_string();
        for domain in ["Runtime.enable", "Log.enable", "Page.enable"] {
            b.call(domain, json!({}), true);
        }
        b
    }

    /// Reads one protocol message; events are checked for errors as they pass.
    fn read(&mut self) -> Value {
        loop {
            match self
                .ws
                .read()
                .expect("the DevTools connection closed or timed out")
            {
                Message::Text(t) => {
                    let v: Value = serde_json::from_str(&t).unwrap();
                    self.note_event(&v);
                    return v;
                }
                Message::Close(_) => panic!("chromium closed the DevTools connection"),
                _ => continue,
            }
        }
    }

    fn note_event(&mut self, v: &Value) {
        let p = &v["params"];
        match v["method"].as_str() {
            Some("Runtime.exceptionThrown") => {
                self.errors.push(format!("exception: {}", p["exceptionDetails"]))
            }
            Some("Runtime.consoleAPICalled") if p["type"] == "error" || p["type"] == "assert" => {
                self.errors.push(format!("console.{}: {}", p["type"], p["args"]))
            }
            Some("Log.entryAdded") if p["entry"]["level"] == "error" => self
                .errors
                .push(format!("log: {} {}", p["entry"]["text"], p["entry"]["url"])),
            _ => {}
        }
    }

    fn call(&mut self, method: &str, params: Value, in_page: bool) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut msg = json!({ "id": id, "method": method, "params": params });
        if in_page {
            msg["sessionId"] = json!(self.session);
        }
        self.ws.send(Message::Text(msg.to_string().into())).unwrap();
        loop {
            let v = self.read();
            if v["id"] == id {
                assert!(v.get("error").is_none(), "{method}: {}", v["error"]);
                return v["result"].clone();
            }
        }
    }

    /// Opens a page and waits for its load event (images included).
    fn open(&mut self, page: &Path) {
        let url = format!("file://{}", page.canonicalize().unwrap().display());
        self.call("Page.navigate", json!({ "url": url }), true);
        let t0 = Instant::now();
        loop {
            let v = self.read();
            if v["method"] == "Page.loadEventFired" {
                return;
            }
            assert!(t0.elapsed() < Duration::from_secs(120), "{url} did not load");
        }
    }

    fn eval(&mut self, js: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({ "expression": js, "returnByValue": true }),
            true,
        );
        assert!(
            r.get("exceptionDetails").is_none(),
            "{js}: {}",
            r["exceptionDetails"]
        );
        r["result"]["value"].clone()
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// What a page shows: its images (and whether each loaded) and its success counts.
const PAGE_FACTS: &str = r#"JSON.stringify({
  images: Array.from(document.images).map(i => ({ src: i.getAttribute('src'), ok: i.complete && i.naturalWidth > 0 })),
  counts: Array.from(document.querySelectorAll('[data-successes]')).map(e => [e.dataset.task, +e.dataset.successes, +e.dataset.episodes]),
  links: Array.from(document.querySelectorAll('a[href$=".html"]')).map(a => a.getAttribute('href')),
})"#;

#[test]
fn the_report_of_a_13_task_run_and_a_sweep_opens_in_a_browser_with_its_numbers_and_images() {
    let Some(binary) = find_browser() else {
        eprintln!("SKIPPED: no chromium on PATH (apt-get install chromium; .ci/run installs it)");
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("all");
    let sweep = tmp.path().join("sweep");
    let out = tmp.path().join("report");
    // noop fails every episode, so every task gets a filmstrip; two keyposes keep it short.
    run_ok(&[
        "run",
        "--task",
        "all",
        "--policy",
        "noop",
        "--episodes",
        "1",
        "--max-keyposes",
        "2",
        "--seed",
        "3535",
        "--no-progress",
        "--out",
        run.to_str().unwrap(),
    ]);
    run_ok(&[
        "sweep",
        "--task",
        "lift_ball",
        "--policy",
        "oracle",
        "--severity",
        "paper:0,4",
        "--depth-repair",
        "none,nearest",
        "--episodes",
        "2",
        "--seed",
        "3535",
        "--no-progress",
        "--out",
        sweep.to_str().unwrap(),
    ]);
    let o = run_ok(&[
        "report",
        run.to_str().unwrap(),
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let line = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(line.contains("13 task pages, 13 filmstrips"), "{line}");

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    let expected: Vec<(String, u64, u64)> = summary["tasks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            (
                s["task"].as_str().unwrap().to_string(),
                s["successes"].as_u64().unwrap(),
                s["episodes"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(expected.len(), 13);

    let mut browser = Browser::launch(&binary);
    browser.open(&out.join("index.html"));
    let facts: Value = serde_json::from_str(browser.eval(PAGE_FACTS).as_str().unwrap()).unwrap();
    let counts: Vec<(String, u64, u64)> = facts["counts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c[0].as_str().unwrap().into(),
                c[1].as_u64().unwrap(),
                c[2].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(counts, expected, "the index's success counts are the summary's");
    let images = facts["images"].as_array().unwrap();
    assert!(
        images
            .iter()
            .any(|i| i["src"].as_str().unwrap().ends_with("robustness.png")),
        "the sweep's plot is on the index"
    );
    assert!(
        images.iter().all(|i| i["ok"] == true),
        "an image of the index did not load: {images:?}"
    );
    let text = browser
        .eval("document.body.innerText")
        .as_str()
        .unwrap()
        .to_string();
    assert!(
        text.contains("Table 1") && text.contains("3DFA"),
        "Table 1 with the cited rows"
    );

    let pages: Vec<String> = facts["links"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_str().unwrap().to_string())
        .collect();
    assert_eq!(pages.len(), 13, "{pages:?}");
    let mut strip_images = 0;
    for (page, (task, successes, episodes)) in pages.iter().zip(&expected) {
        browser.open(&out.join(page));
        let facts: Value = serde_json::from_str(browser.eval(PAGE_FACTS).as_str().unwrap()).unwrap();
        assert_eq!(facts["counts"], json!([[task, successes, episodes]]), "{page}");
        let images = facts["images"].as_array().unwrap();
        // Two keyposes, then the end: three views of the failed episode.
        assert_eq!(images.len(), 3, "{page}: {images:?}");
        assert!(
            images.iter().all(|i| i["ok"] == true),
            "{page}: an image did not load: {images:?}"
        );
        strip_images += images.len();
    }
    assert_eq!(strip_images, 39);
    assert!(browser.errors.is_empty(), "console errors: {:#?}", browser.errors);

    // The check can fail: a missing image is seen as not loaded, and as a console error.
    let first = out.join(&pages[0]);
    let html = std::fs::read_to_string(&first).unwrap();
    let img = html
        .split("<img src=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap();
    std::fs::remove_file(first.parent().unwrap().join(img)).unwrap();
    browser.open(&first);
    let facts: Value = serde_json::from_str(browser.eval(PAGE_FACTS).as_str().unwrap()).unwrap();
    assert!(facts["images"]
        .as_array()
        .unwrap()
        .iter()
        .any(|i| i["ok"] == false));
    assert!(
        !browser.errors.is_empty(),
        "a missing image shows as a console error"
    );
}
