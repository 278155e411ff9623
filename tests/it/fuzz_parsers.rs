//! Mutation fuzzing of every parser of user files: no panic, no abort, no hang, and every error
//! names the file (and, where the problem has one, the line).
//!
//! Each parser gets valid seed files (the project's own bundled files and the README's
//! examples), mutated by a seeded generator: byte flips, inserted tokens (brackets, quotes,
//! `nan`, `1e308`, keys of the format), deleted and duplicated ranges, lines repeated thousands
//! of times, brackets nested thousands deep, truncation. Each case runs on a worker thread and
//! must finish within [`CASE_LIMIT`] (a hang fails the test with the case's text).
//!
//! `TENDON_FUZZ_CASES` sets the cases per parser (default 500, the test-suite budget);
//! `scripts/fuzz_parsers.sh` runs 10 000 per parser in a release build.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::sync::mpsc;
use std::time::Duration;
use tendon_bench::dataset::{parse_manifest, parse_rig, Severity};

/// Longest a single case may take before it counts as a hang.
const CASE_LIMIT: Duration = Duration::from_secs(2);

fn cases() -> usize {
    std::env::var("TENDON_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(500)
}

const TOKENS: &[&str] = &[
    "[",
    "]",
    "[[",
    "]]",
    "{",
    "}",
    "=",
    "\"",
    "'",
    ",",
    "\n",
    "\r\n",
    "#",
    ":",
    ";",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "-1",
    "0",
    "1e-320",
    "99999999999999999999",
    "🦀",
    "\t",
    "\u{feff}",
    "true",
    "\"\"",
    "[[joint]]",
    "[pattern]",
    "[module]",
    "[camera]",
    "colour = \"red\"",
    "length_mm = ",
    "square_mm = 0",
    "tension_n",
    "case",
    "frame",
    "bend_deg",
    "status",
    "failed",
    "length_mm",
    "datasets = [",
    "{ path = \"..\" }",
    "..",
    "/etc/passwd",
    "%YAML:1.0",
    "!!opencv-matrix",
];

/// One random mutation of `s`.
fn mutate(rng: &mut ChaCha8Rng, s: &mut Vec<u8>) {
    let pos = |rng: &mut ChaCha8Rng, s: &Vec<u8>| rng.random_range(0..=s.len());
    match rng.random_range(0..9) {
        0 if !s.is_empty() => {
            let i = rng.random_range(0..s.len());
            s[i] ^= 1 << rng.random_range(0..8);
        }
        1 | 2 => {
            let t = TOKENS[rng.random_range(0..TOKENS.len())].as_bytes();
            let i = pos(rng, s);
            s.splice(i..i, t.iter().copied());
        }
        3 if !s.is_empty() => {
            let a = rng.random_range(0..s.len());
            let b = (a + rng.random_range(1..64)).min(s.len());
            s.drain(a..b);
        }
        4 if !s.is_empty() => {
            let a = rng.random_range(0..s.len());
            let b = (a + rng.random_range(1..200)).min(s.len());
            let copy: Vec<u8> = s[a..b].to_vec();
            let i = pos(rng, s);
            s.splice(i..i, copy);
        }
        5 => {
            // A line repeated many times.
            let text = String::from_utf8_lossy(s).into_owned();
            let lines: Vec<&str> = text.lines().collect();
            if !lines.is_empty() {
                let line = lines[rng.random_range(0..lines.len())];
                let n = rng.random_range(100..3000);
                let mut rep = String::with_capacity(n * (line.len() + 1));
                for _ in 0..n {
                    rep.push_str(line);
                    rep.push('\n');
                }
                let i = pos(rng, s);
                s.splice(i..i, rep.into_bytes());
            }
        }
        6 => {
            // Brackets nested thousands deep.
            let depth = rng.random_range(100..5000);
            let open = ["[", "{", "[{a=", "- ", "  "][rng.random_range(0..5)];
            let i = pos(rng, s);
            let nested: Vec<u8> = open.repeat(depth).into_bytes();
            s.splice(i..i, nested);
        }
        7 if !s.is_empty() => {
            let n = rng.random_range(0..s.len());
            s.truncate(n);
        }
        _ => {
            let i = pos(rng, s);
            let b: u8 = rng.random_range(0..=255);
            s.insert(i, b);
        }
    }
}

/// Runs `check` on `cases()` mutants of the seeds, each on a worker with a time limit.
fn fuzz(name: &str, seeds: Vec<String>, check: fn(&str) -> Result<(), String>) {
    assert!(!seeds.is_empty(), "{name}: no seeds");
    let n = cases();
    let mut rng = ChaCha8Rng::seed_from_u64(0x7e4d0 ^ name.len() as u64);
    let mut inputs = Vec::with_capacity(n);
    for k in 0..n {
        let mut s = seeds[k % seeds.len()].clone().into_bytes();
        for _ in 0..rng.random_range(1..5) {
            mutate(&mut rng, &mut s);
        }
        inputs.push(String::from_utf8_lossy(&s).into_owned());
    }
    let (tx, rx) = mpsc::channel::<(usize, Result<(), String>)>();
    let work = inputs.clone();
    let worker = std::thread::Builder::new()
        .stack_size(8 << 20)
        .spawn(move || {
            for (k, text) in work.iter().enumerate() {
                let r = std::panic::catch_unwind(|| check(text))
                    .unwrap_or_else(|_| Err("panicked".to_string()));
                if tx.send((k, r)).is_err() {
                    return;
                }
            }
        })
        .unwrap();
    let mut failures = Vec::new();
    for k in 0..n {
        match rx.recv_timeout(CASE_LIMIT) {
            Ok((_, Ok(()))) => {}
            Ok((i, Err(e))) => failures.push(format!(
                "case {i}: {e}\n--- input ({} bytes, first 300) ---\n{}",
                inputs[i].len(),
                inputs[i].chars().take(300).collect::<String>()
            )),
            Err(_) => panic!(
                "{name}: case {k} did not finish within {CASE_LIMIT:?} (hang):\n{}",
                inputs[k].chars().take(300).collect::<String>()
            ),
        }
    }
    let _ = worker.join();
    assert!(
        failures.is_empty(),
        "{name}: {} of {n} cases failed; first:\n{}",
        failures.len(),
        failures[0]
    );
}

fn project_file(rel: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(rel))
        .unwrap_or_else(|e| panic!("{rel}: {e}"))
}

const RIG: &str = r#"[pattern]
inner_corners = [19, 11]
square_mm = 2.0
marker_height_mm = 2.0
[camera]
calibration = "camera.yml"
[[joint]]
length_mm = 6.0
marker_length_mm = 6.0
colour = "red"
[[joint]]
length_mm = 6.0
colour = { hue_deg = [100, 140], min_saturation = 0.35, min_value = 0.2 }
[module]
vertebra_length_mm = 5.0
vertebra_diameter_mm = 3.0
tube_outer_diameter_mm = 4.0
tendon_offset_mm = 1.0
"#;

#[test]
fn rig_toml() {
    fuzz("rig.toml", vec![RIG.to_string()], |text| {
        let (rig, problems) = parse_rig(Path::new("/d/rig.toml"), text);
        if rig.is_none() && problems.is_empty() {
            return Err("no rig and no problem".into());
        }
        for p in &problems {
            if p.file != Path::new("/d/rig.toml") {
                return Err(format!("problem names another file: {p}"));
            }
            if p.message.starts_with("TOML syntax") && p.line.is_none() {
                return Err(format!("syntax error without a line: {p}"));
            }
        }
        if problems.len() > 10 + text.lines().count() {
            return Err(format!(
                "{} problems for {} lines",
                problems.len(),
                text.lines().count()
            ));
        }
        Ok(())
    });
}

#[test]
fn manifest_csv() {
    let seed = "frame,tension_n,case\nframes/f0001.jpg,2.98,1\nframes/f0002.jpg,3.47,1\nframes/f0003.jpg,3.47,2\n";
    fuzz("manifest.csv", vec![seed.to_string()], |text| {
        let (_, problems) = parse_manifest(Path::new("/d/manifest.csv"), text);
        for p in &problems {
            if p.file != Path::new("/d/manifest.csv") {
                return Err(format!("problem names another file: {p}"));
            }
            if p.severity == Severity::Item && p.line.is_none() {
                return Err(format!("row problem without a line: {p}"));
            }
        }
        Ok(())
    });
}

#[test]
fn session_toml() {
    let seed = "title = \"batch 7\"\ndatasets = [\"a\", { path = \"../b\", name = \"b\" }]\n[calibration]\nfolder = \"calibration\"\nboard = \"9x6\"\nsquare_mm = 25.0\n[measure]\nmethod = \"geometric\"\noverlays = 3\n[fit]\nexclude_length_mm = [12.0]\n[validate]\nbootstrap = 200\nseed = 1\n";
    fuzz("session.toml", vec![seed.to_string()], |text| {
        let path = Path::new("/s/session.toml");
        match tendon_bench::session::SessionSpec::parse(path, text) {
            Ok(spec) => {
                // Entries are checked without touching the file system (a listed set).
                if spec.datasets.is_some() {
                    let (_, refused) = spec
                        .dataset_dirs(Path::new("/nonexistent-session"))
                        .map_err(|e| e.to_string())?;
                    for r in refused {
                        let m = r.to_string();
                        if !m.starts_with("/s/session.toml:") {
                            return Err(format!("refusal without file and line: {m}"));
                        }
                    }
                }
                Ok(())
            }
            Err(e) => {
                let m = e.to_string();
                if m.contains("/s/session.toml") {
                    Ok(())
                } else {
                    Err(format!("error without the file: {m}"))
                }
            }
        }
    });
}

#[test]
fn print_model_measurements_and_coefficients() {
    let seeds = vec![
        project_file("datasets/print-model/synthetic_balanced.csv")
            .lines()
            .take(30)
            .collect::<Vec<_>>()
            .join("\n"),
        project_file("datasets/print-model/synthetic_unbalanced.csv")
            .lines()
            .take(30)
            .collect::<Vec<_>>()
            .join("\n"),
    ];
    fuzz("print-model measurements", seeds, |text| {
        let opts = tendon_bench::printing::ReadOptions::default();
        match tendon_bench::printing::parse_measurements("/p/m.csv", text, &opts) {
            Ok(_) => Ok(()),
            Err(e) if e.to_string().contains("/p/m.csv") => Ok(()),
            Err(e) => Err(format!("error without the file: {e}")),
        }
    });
    let seeds = vec![project_file(
        "datasets/print-model/published_coefficients.csv",
    )];
    fuzz("print-model coefficients", seeds, |text| {
        match tendon_bench::printing::CoefficientSet::parse("/p/c.csv", text) {
            Ok(_) => Ok(()),
            Err(e) if e.to_string().contains("/p/c.csv") => Ok(()),
            Err(e) => Err(format!("error without the file: {e}")),
        }
    });
}

#[test]
fn modulus_tables() {
    let seeds = vec![
        project_file("datasets/paper/table-4.1-reconstructed.csv"),
        "frame,case,tension_n,joint,colour,bend_deg,status\nf1.jpg,1,2.98,1,red,10.5,ok\nf2.jpg,2,2.98,1,red,,failed\n".to_string(),
    ];
    fuzz("single-module CSV", seeds, |text| {
        let p = Path::new("/m/angles.csv");
        match tendon_bench::modulus::data::parse_single(p, text, Some(6.0)) {
            Ok(_) => Ok(()),
            Err(e) if e.to_string().contains("/m/angles.csv") => Ok(()),
            Err(e) => Err(format!("error without the file: {e}")),
        }
    });
    let seeds = vec![
        project_file("datasets/paper/table-4.3.csv"),
        project_file("datasets/paper/table-4.5.csv"),
    ];
    fuzz("multi-joint CSV", seeds, |text| {
        let p = Path::new("/m/summary.csv");
        match tendon_bench::modulus::data::parse_multi(p, text, "t", Some(6.0)) {
            Ok(_) => Ok(()),
            Err(e) if e.to_string().contains("/m/summary.csv") => Ok(()),
            Err(e) => Err(format!("error without the file: {e}")),
        }
    });
}

#[test]
fn text_decoding() {
    let seeds = vec![RIG.to_string(), "frame,tension_n,case\nä,1,1\n".to_string()];
    fuzz("text decoding", seeds, |text| {
        // Raw bytes: the fuzzed text with arbitrary bytes re-inserted.
        let mut bytes = text.as_bytes().to_vec();
        if let Some(b) = bytes.first_mut() {
            *b = b.wrapping_add(0x80);
        }
        match tendon_bench::input::decode_text(Path::new("/t/x.csv"), bytes) {
            Ok(_) => Ok(()),
            Err(e) if e.to_string().starts_with("/t/x.csv") => Ok(()),
            Err(e) => Err(format!("error without the file: {e}")),
        }
    });
}

/// The harness itself fails on a parser that panics or reports an error without its file.
#[test]
#[should_panic(expected = "cases failed")]
fn the_harness_reports_a_parser_that_fails() {
    fuzz("self-check", vec!["abc".to_string()], |t| {
        if t.contains('b') {
            Err("an error without the file".into())
        } else {
            Ok(())
        }
    });
}

/// Calibration files: OpenCV FileStorage YAML (plain and base64 matrices), XML and JSON (read by
/// OpenCV's own parser after the nesting and size checks), OpenCV's fisheye files, and ROS
/// `camera_info` YAML (the hand parser). A file is either read or refused with an error that
/// names the file; a syntax error names its line (OpenCV's own parse errors name the line
/// wherever OpenCV's message carries one, so that is not required of them).
#[test]
fn calibration_files() {
    let seeds = vec![
        project_file("tests/calib_fixtures/opencv-files/left.xml"),
        project_file("tests/calib_fixtures/opencv-files/left.json"),
        project_file("tests/calib_fixtures/opencv-files/left-base64.yml"),
        project_file("tests/calib_fixtures/opencv-files/fisheye.yml"),
        project_file("tests/calib_fixtures/opencv-files/fisheye-ros.yaml"),
        project_file("calib/opencv-left/left_intrinsics.yml"),
        project_file("calib/opencv-charuco-5x7/tutorial_camera_charuco.yml"),
    ];
    fuzz("calibration files", seeds, |text| {
        let p = Path::new("/c/camera.yml");
        // TENDON_FUZZ_DUMP=<file>: each case is written there before it runs (a hang's input).
        if let Ok(dump) = std::env::var("TENDON_FUZZ_DUMP") {
            let _ = std::fs::write(dump, text);
        }
        match tendon_bench::camera::calibfile::parse_calibration(text, p) {
            Ok(f) => {
                let c = &f.camera;
                let k = [c.fx_px, c.fy_px, c.cx_px, c.cy_px];
                if k.iter().any(|v| !v.is_finite()) {
                    return Err(format!("read with a non-finite camera matrix {k:?}"));
                }
                Ok(())
            }
            Err(e) => {
                let m = e.to_string();
                if !m.starts_with("/c/camera.yml") {
                    return Err(format!("error without the file: {m}"));
                }
                let hand_syntax = e.key.is_none()
                    && !m.contains("OpenCV FileStorage")
                    && !m.contains("nested")
                    && !m.contains("larger");
                if hand_syntax && e.line.is_none() {
                    return Err(format!("syntax error without a line: {m}"));
                }
                Ok(())
            }
        }
    });
}

/// Compressed calibration files (`.gz`): each mutant is gzipped, and every third one has a byte
/// of the compressed stream flipped as well, then read from a file through `read_calibration` —
/// the inflated text passes the same checks as an uncompressed file, and a broken stream is an
/// error naming the file.
#[test]
fn compressed_calibration_files() {
    let seeds = vec![
        project_file("tests/calib_fixtures/opencv-files/left-base64.yml"),
        project_file("tests/calib_fixtures/opencv-files/left.xml"),
        project_file("calib/opencv-left/left_intrinsics.yml"),
    ];
    fuzz("compressed calibration files", seeds, |text| {
        use std::io::Write as _;
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        gz.write_all(text.as_bytes()).map_err(|e| e.to_string())?;
        let mut bytes = gz.finish().map_err(|e| e.to_string())?;
        let h = text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
        });
        if h % 3 == 0 && bytes.len() > 10 {
            let at = 10 + (h / 3) as usize % (bytes.len() - 10);
            bytes[at] ^= 1 << (h % 8);
        }
        let f = tempfile::Builder::new()
            .suffix(".yml.gz")
            .tempfile()
            .map_err(|e| e.to_string())?;
        std::fs::write(f.path(), &bytes).map_err(|e| e.to_string())?;
        match tendon_bench::camera::calibfile::read_calibration(f.path()) {
            Ok(c) => {
                let k = [
                    c.camera.fx_px,
                    c.camera.fy_px,
                    c.camera.cx_px,
                    c.camera.cy_px,
                ];
                if k.iter().any(|v| !v.is_finite()) {
                    return Err(format!("read with a non-finite camera matrix {k:?}"));
                }
                Ok(())
            }
            Err(e) => {
                let m = e.to_string();
                if !m.starts_with(&f.path().display().to_string()) {
                    return Err(format!("error without the file: {m}"));
                }
                Ok(())
            }
        }
    });
}
