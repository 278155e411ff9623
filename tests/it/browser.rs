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

impl Browser {
    /// Sets the page's viewport to `width` × `height` CSS px (device scale 1, desktop).
    pub fn set_viewport(&mut self, width: u32, height: u32) -> Result<(), String> {
        self.call(
            "Emulation.setDeviceMetricsOverride",
            json!({ "width": width, "height": height, "deviceScaleFactor": 1, "mobile": false }),
        )?;
        Ok(())
    }

    /// A PNG screenshot of the whole page laid out `width` CSS px wide (the viewport is set to
    /// that width and to the page's full height first).
    pub fn full_page_screenshot(&mut self, width: u32) -> Result<Vec<u8>, String> {
        self.set_viewport(width, 1000)?;
        let h = self
            .eval("document.documentElement.scrollHeight")?
            .as_f64()
            .ok_or("no page height")?;
        self.set_viewport(width, h.ceil() as u32)?;
        let shot = self.screenshot();
        self.call("Emulation.clearDeviceMetricsOverride", json!({}))?;
        shot
    }
}

/// Tolerance of the domain check in data units: relative to the larger of the domain's bounds
/// (and 1), as `Domain::contains`; `data-points` are written with every digit, so a point on the
/// domain's edge reads back exactly.
pub const DOMAIN_TOL_REL: f64 = 1e-9;
/// Tolerance of the domain check of the drawn polylines: their vertices are written with two
/// decimals, so a drawn vertex may lie up to 0.005 px from the exact one; 0.1 px allows that
/// with margin, converted to data units per axis.
pub const DRAWN_TOL_PX: f64 = 0.1;
/// Two text boxes overlap when they share more than this many px in both directions (boxes of
/// lines set edge to edge touch without overlapping).
pub const TEXT_OVERLAP_PX: f64 = 1.0;

/// JavaScript run in the page: per figure, what the chart checks need (`{domainTol}`,
/// `{drawnTolPx}` and `{overlapPx}` are replaced by the constants above, see
/// [`check_charts_js`]):
/// - `models`: per model curve (`g.series[data-kind=model]`), its points (`data-points`) and its
///   drawn polyline vertices mapped back to data units through `rect.plot-frame`, and those of
///   either outside the curve's declared domain (`data-tension-min-n` … `data-bend-max-deg`);
/// - `extrapolated`: per dashed part (`data-kind=extrapolated`), whether it is dashed, labelled
///   "extrapolated", and its points strictly inside the domain's tension range (only the point
///   joining the solid part may touch it);
/// - `measured`: per measured series (`data-kind=measured`), its points, error bars
///   (`g.errbar`), dots, and the points without a bar;
/// - `overlaps`: pairs of text boxes (every SVG `text` and the `figcaption`, from
///   getBoundingClientRect) sharing more than the tolerance in both directions.
const CHECK_CHARTS_TEMPLATE: &str = r#"
(() => {
  const domainTol = {domainTol}, drawnTolPx = {drawnTolPx}, overlapPx = {overlapPx};
  const pts = s => (s || '').trim().split(/\s+/).filter(x => x).map(p => p.split(',').map(Number));
  const within = (v, lo, hi, t) => v >= lo - t && v <= hi + t;
  return [...document.querySelectorAll('figure')].map((f, index) => {
    const svg = f.querySelector('svg');
    const cap = f.querySelector('figcaption');
    const r = { index, file: f.dataset.file || null, figure: svg ? (svg.dataset.figure || null) : null,
      caption: cap ? cap.textContent.slice(0, 80) : '', models: [], extrapolated: [], measured: [],
      texts: 0, overlaps: [] };
    const boxes = [];
    if (svg) {
      const fr = svg.querySelector('rect.plot-frame');
      const frame = fr && {
        x: +fr.getAttribute('x'), y: +fr.getAttribute('y'), w: +fr.getAttribute('width'), h: +fr.getAttribute('height'),
        x0: +fr.dataset.xMin, x1: +fr.dataset.xMax, y0: +fr.dataset.yMin, y1: +fr.dataset.yMax };
      const toData = ([px, py]) => [frame.x0 + (px - frame.x) / frame.w * (frame.x1 - frame.x0),
                                    frame.y0 + (frame.y + frame.h - py) / frame.h * (frame.y1 - frame.y0)];
      for (const g of svg.querySelectorAll('g.series[data-kind=model], g.series[data-kind=extrapolated]')) {
        const d = g.dataset;
        const dom = [+d.tensionMinN, +d.tensionMaxN, +d.bendMinDeg, +d.bendMaxDeg];
        const tt = domainTol * Math.max(Math.abs(dom[0]), Math.abs(dom[1]), 1);
        const tb = domainTol * Math.max(Math.abs(dom[2]), Math.abs(dom[3]), 1);
        const p = pts(d.points);
        const lines = [...g.querySelectorAll('polyline')];
        const drawn = frame ? lines.flatMap(pl => pts(pl.getAttribute('points')).map(toData)) : [];
        const c = { label: d.label, dataset: d.dataset, joint: +d.joint, domain: dom, points: p.length, drawn: drawn.length };
        if (d.kind === 'model') {
          const dx = drawnTolPx / frame.w * (frame.x1 - frame.x0), dy = drawnTolPx / frame.h * (frame.y1 - frame.y0);
          c.outside = p.filter(([t, b]) => !(within(t, dom[0], dom[1], tt) && within(b, dom[2], dom[3], tb)));
          c.drawnOutside = drawn.filter(([t, b]) => !(within(t, dom[0], dom[1], tt + dx) && within(b, dom[2], dom[3], tb + dy)));
          c.dashed = lines.some(l => l.hasAttribute('stroke-dasharray'));
          r.models.push(c);
        } else {
          c.inside = p.filter(([t]) => t > dom[0] + tt && t < dom[1] - tt);
          c.dashed = lines.length > 0 && lines.every(l => l.hasAttribute('stroke-dasharray'));
          c.labelled = /extrapolated/.test(d.label);
          r.extrapolated.push(c);
        }
      }
      for (const g of svg.querySelectorAll('g.series[data-kind=measured]')) {
        const p = pts(g.dataset.points);
        const bars = [...g.querySelectorAll('g.errbar')];
        const at = bars.map(b => [+b.dataset.x, +b.dataset.y]);
        const missing = p.filter(([x, y]) => !at.some(([bx, by]) => bx === x && by === y));
        const empty = bars.filter(b => b.querySelectorAll('polyline,line,path').length === 0).length;
        r.measured.push({ label: g.dataset.label, points: p.length, bars: bars.length,
          dots: g.querySelectorAll('circle').length, missing, empty });
      }
      for (const t of svg.querySelectorAll('text')) {
        const b = t.getBoundingClientRect();
        if (b.width > 0 && b.height > 0) boxes.push({ text: t.textContent.trim(), b });
      }
    }
    if (cap) { const b = cap.getBoundingClientRect(); if (b.width > 0) boxes.push({ text: 'figcaption', b }); }
    r.texts = boxes.length;
    for (let i = 0; i < boxes.length; i++) for (let j = i + 1; j < boxes.length; j++) {
      const A = boxes[i].b, B = boxes[j].b;
      const w = Math.min(A.right, B.right) - Math.max(A.left, B.left);
      const h = Math.min(A.bottom, B.bottom) - Math.max(A.top, B.top);
      if (w > overlapPx && h > overlapPx) r.overlaps.push([boxes[i].text, boxes[j].text, +w.toFixed(1), +h.toFixed(1)]);
    }
    return r;
  });
})()
"#;

/// [`CHECK_CHARTS_TEMPLATE`] with the tolerances filled in.
pub fn check_charts_js() -> String {
    CHECK_CHARTS_TEMPLATE
        .replace("{domainTol}", &DOMAIN_TOL_REL.to_string())
        .replace("{drawnTolPx}", &DRAWN_TOL_PX.to_string())
        .replace("{overlapPx}", &TEXT_OVERLAP_PX.to_string())
}

/// JavaScript: the page's scroll width and the elements whose box reaches beyond `{width}` px
/// (replaced by the caller), outside any box that scrolls on its own.
pub const OVERFLOW_JS: &str = r#"
(() => {
  const width = {width};
  const scrolls = e => { for (let p = e.parentElement; p; p = p.parentElement) { const o = getComputedStyle(p).overflowX; if (o === 'auto' || o === 'scroll' || o === 'hidden') return true; } return false; };
  const wide = [...document.body.querySelectorAll('*')].filter(e => e.getBoundingClientRect().right > width + 0.5 && !scrolls(e))
    .slice(0, 10).map(e => e.tagName.toLowerCase() + (e.className && typeof e.className === 'string' ? '.' + e.className : ''));
  return { scrollWidth: document.documentElement.scrollWidth, wide };
})()
"#;
