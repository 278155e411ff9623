//! A minimal Chrome DevTools Protocol client for tests: starts Debian's headless Chromium, opens a
//! page, evaluates JavaScript in it, collects console errors, exceptions and failed resource loads,
//! and takes a screenshot. Hand-written over `tungstenite` because the maintained CDP crates pull
//! an async runtime and a browser download; this needs only the system `chromium`.
#![allow(dead_code)]

use serde_json::{json, Value};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::{stream::MaybeTlsStream, Message, WebSocket};

/// Where Debian installs Chromium (package `chromium`).
pub const CHROMIUM: &str = "/usr/bin/chromium";

pub struct Browser {
    child: Child,
    ws: WebSocket<MaybeTlsStream<TcpStream>>,
    next_id: u64,
    session: Option<String>,
    /// Every event received so far.
    pub events: Vec<Value>,
    _profile: tempfile::TempDir,
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Browser {
    /// Starts headless Chromium with a fresh profile and connects to it.
    pub fn launch() -> Result<Browser, String> {
        let exe = std::env::var("CHROMIUM").unwrap_or_else(|_| CHROMIUM.to_string());
        if !Path::new(&exe).exists() {
            return Err(format!(
                "{exe} not found: scripts/setup.sh --test installs Debian's chromium"
            ));
        }
        let profile = tempfile::tempdir().map_err(|e| e.to_string())?;
        let mut child = Command::new(&exe)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--disable-dev-shm-usage",
                "--remote-debugging-port=0",
                "--window-size=1280,2000",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg("about:blank")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("starting {exe}: {e}"))?;
        let stderr = child.stderr.take().ok_or("no stderr")?;
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if let Some(i) = line.find("ws://") {
                    let _ = tx.send(line[i..].trim().to_string());
                }
            }
        });
        let url = rx
            .recv_timeout(Duration::from_secs(60))
            .map_err(|_| "Chromium did not print its DevTools URL within 60 s".to_string())?;
        let (ws, _) =
            tungstenite::connect(url.as_str()).map_err(|e| format!("connecting to {url}: {e}"))?;
        Ok(Browser {
            child,
            ws,
            next_id: 1,
            session: None,
            events: Vec::new(),
            _profile: profile,
        })
    }

    /// Sends a command (to the attached page when there is one) and waits for its result.
    pub fn call(&mut self, method: &str, params: Value) -> Result<Value, String> {
        let id = self.next_id;
        self.next_id += 1;
        let mut msg = json!({ "id": id, "method": method, "params": params });
        if let Some(s) = &self.session {
            msg["sessionId"] = json!(s);
        }
        self.ws
            .send(Message::Text(msg.to_string().into()))
            .map_err(|e| e.to_string())?;
        let deadline = Instant::now() + Duration::from_secs(60);
        while Instant::now() < deadline {
            let m = self.ws.read().map_err(|e| e.to_string())?;
            let Message::Text(t) = m else { continue };
            let v: Value = serde_json::from_str(&t).map_err(|e| e.to_string())?;
            if v.get("id").and_then(Value::as_u64) == Some(id) {
                if let Some(e) = v.get("error") {
                    return Err(format!("{method}: {e}"));
                }
                return Ok(v["result"].clone());
            }
            self.events.push(v);
        }
        Err(format!("{method}: no answer within 60 s"))
    }

    /// Reads events until one named `method` arrives (or the timeout).
    pub fn wait_event(&mut self, method: &str, timeout: Duration) -> Result<Value, String> {
        if let Some(e) = self.events.iter().find(|e| e["method"] == method) {
            return Ok(e.clone());
        }
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            let m = self.ws.read().map_err(|e| e.to_string())?;
            let Message::Text(t) = m else { continue };
            let v: Value = serde_json::from_str(&t).map_err(|e| e.to_string())?;
            let hit = v["method"] == method;
            self.events.push(v.clone());
            if hit {
                return Ok(v);
            }
        }
        Err(format!("no {method} within {timeout:?}"))
    }

    /// Opens `file` in a new page with console, log and network reporting on, and waits for load.
    pub fn open(&mut self, file: &Path) -> Result<(), String> {
        let target = self.call("Target.createTarget", json!({ "url": "about:blank" }))?;
        let tid = target["targetId"]
            .as_str()
            .ok_or("no targetId")?
            .to_string();
        let att = self.call(
            "Target.attachToTarget",
            json!({ "targetId": tid, "flatten": true }),
        )?;
        self.session = Some(att["sessionId"].as_str().ok_or("no sessionId")?.to_string());
        for d in [
            "Page.enable",
            "Runtime.enable",
            "Log.enable",
            "Network.enable",
        ] {
            self.call(d, json!({}))?;
        }
        let url = format!(
            "file://{}",
            std::fs::canonicalize(file)
                .map_err(|e| e.to_string())?
                .display()
        );
        self.call("Page.navigate", json!({ "url": url }))?;
        self.wait_event("Page.loadEventFired", Duration::from_secs(60))?;
        Ok(())
    }

    /// Evaluates a JavaScript expression and returns its JSON value.
    pub fn eval(&mut self, expression: &str) -> Result<Value, String> {
        let r = self.call(
            "Runtime.evaluate",
            json!({ "expression": expression, "returnByValue": true }),
        )?;
        if let Some(e) = r.get("exceptionDetails") {
            return Err(format!("script threw: {e}"));
        }
        Ok(r["result"]["value"].clone())
    }

    /// A full-page PNG screenshot.
    pub fn screenshot(&mut self) -> Result<Vec<u8>, String> {
        use base64::Engine as _;
        let r = self.call(
            "Page.captureScreenshot",
            json!({ "format": "png", "captureBeyondViewport": true }),
        )?;
        let data = r["data"].as_str().ok_or("no screenshot data")?;
        base64::engine::general_purpose::STANDARD
            .decode(data)
            .map_err(|e| e.to_string())
    }

    /// Console errors, uncaught exceptions, error log entries and failed loads seen so far.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        for e in &self.events {
            let p = &e["params"];
            match e["method"].as_str() {
                Some("Runtime.consoleAPICalled") if p["type"] == "error" => {
                    out.push(format!("console error: {}", p["args"]))
                }
                Some("Runtime.exceptionThrown") => {
                    out.push(format!("exception: {}", p["exceptionDetails"]))
                }
                Some("Log.entryAdded") if p["entry"]["level"] == "error" => {
                    out.push(format!("log error: {}", p["entry"]))
                }
                Some("Network.loadingFailed") => out.push(format!("failed load: {p}")),
                _ => {}
            }
        }
        out
    }
}

/// A folder for test outputs that survives the test (screenshots), under target/.
pub fn test_output_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::create_dir_all(&d);
    d
}

/// JavaScript run in the page: per figure, the number of drawn SVG shapes with a non-empty
/// bounding box, or for PNG pictures whether the image decoded with a size.
pub const CHECK_FIGURES_JS: &str = r#"
(() => {
  const figs = [...document.querySelectorAll('figure')];
  return figs.map(f => {
    const svg = f.querySelector('svg');
    const img = f.querySelector('img');
    if (svg) {
      const shapes = [...svg.querySelectorAll('path,polyline,line,circle,rect,polygon,text')]
        .filter(e => { const b = e.getBBox(); return b.width > 0 || b.height > 0; });
      const box = svg.getBoundingClientRect();
      return { kind: 'svg', shapes: shapes.length, width: box.width, height: box.height };
    }
    if (img) return { kind: 'png', shapes: img.complete && img.naturalWidth > 0 ? 1 : 0, width: img.naturalWidth, height: img.naturalHeight };
    return { kind: 'none', shapes: 0, width: 0, height: 0 };
  });
})()
"#;
