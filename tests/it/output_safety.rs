//! Nothing outside `--out` is ever written or deleted: dataset entries of session.toml that
//! point elsewhere, `..` through missing folders, output folders holding the user's own files,
//! killed runs and their temporaries, re-runs with fewer frames — through the real binary.
//!
//! Every check compares SHA-256 digests of every file outside the output folder before and
//! after, so a deletion, an overwrite or a new file anywhere else fails the test.

use crate::util;

use proptest::prelude::*;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};
use util::run;

/// A small single-joint dataset (960×540) of 1, 3 or 8 frames, rendered once per size.
fn dataset(frames: usize) -> &'static Path {
    static ONE: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    static SMALL: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    static LARGE: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let cell = match frames {
        1 => &ONE,
        3 => &SMALL,
        8 => &LARGE,
        n => panic!("no {n}-frame fixture"),
    };
    &cell
        .get_or_init(|| {
            let t = tempfile::tempdir().unwrap();
            let d = t.path().join("ds");
            let angles = if frames == 1 {
                "12".to_string()
            } else {
                format!("4:28@{frames}")
            };
            let (code, _, err) = run(&[
                "synth",
                "--out",
                d.to_str().unwrap(),
                "--width",
                "960",
                "--height",
                "540",
                "--seed",
                "3",
                "--cases",
                "1",
                "--angles-deg",
                &angles,
            ]);
            assert_eq!(code, 0, "synth: {err}");
            (t, d)
        })
        .1
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        let t = to.join(e.file_name());
        if p.is_dir() {
            copy_dir(&p, &t);
        } else {
            std::fs::copy(&p, &t).unwrap();
        }
    }
}

/// SHA-256 of every file (and symlink target name) under `root`, skipping `skip`.
fn digests(root: &Path, skip: &Path) -> BTreeMap<PathBuf, String> {
    fn walk(d: &Path, skip: &Path, out: &mut BTreeMap<PathBuf, String>) {
        let Ok(rd) = std::fs::read_dir(d) else {
            return;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p == skip {
                continue;
            }
            let t = e.file_type().unwrap();
            if t.is_symlink() {
                let target = std::fs::read_link(&p).unwrap();
                out.insert(p, format!("link:{}", target.display()));
            } else if t.is_dir() {
                walk(&p, skip, out);
            } else {
                let bytes = std::fs::read(&p).unwrap();
                out.insert(p, hex(&Sha256::digest(&bytes)));
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(root, skip, &mut out);
    out
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn write(p: &Path, text: &str) {
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, text).unwrap();
}

/// A session without calibration photos and with a cheap validate stage.
fn session_toml(datasets: &str) -> String {
    format!("datasets = {datasets}\n[validate]\nbootstrap = 0\n")
}

fn run_session(session: &Path, out: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut args = vec![
        "run",
        "--session",
        session.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn a_dataset_named_by_absolute_path_is_refused_by_name_and_measured_by_path() {
    let t = tempfile::tempdir().unwrap();
    let yesterday = t.path().join("other-session/two-joint-6mm");
    copy_dir(dataset(3), &yesterday);
    let session = t.path().join("s2");
    let abs = yesterday.to_str().unwrap();
    write(
        &session.join("session.toml"),
        &session_toml(&format!("[\n  \"{abs}\",\n]")),
    );
    let before = digests(t.path(), &t.path().join("s2-out"));
    let out = t.path().join("s2-out");
    let (code, stdout, stderr) = run_session(&session, &out, &[]);
    assert_eq!(code, 3, "{stdout}\n{stderr}");
    assert_eq!(
        digests(t.path(), &out),
        before,
        "files outside --out changed"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("session.toml:2") && md.contains("datasets") && md.contains("{ path"),
        "the refusal names the file, line and key, and says how to name a folder elsewhere: {md}"
    );
    // The same folder given as { path = ... } is measured into --out.
    write(
        &session.join("session.toml"),
        &session_toml(&format!("[{{ path = \"{abs}\" }}]")),
    );
    let before = digests(t.path(), &out);
    let (code, stdout, stderr) = run_session(&session, &out, &[]);
    assert!(code == 0 || code == 3, "{stdout}\n{stderr}");
    assert_eq!(
        digests(t.path(), &out),
        before,
        "files outside --out changed"
    );
    let angles = out.join("measure/two-joint-6mm/angles.csv");
    assert!(angles.is_file(), "{stdout}\n{stderr}");
}

#[test]
fn dotdot_entries_and_output_folders_with_the_users_files() {
    let t = tempfile::tempdir().unwrap();
    let work = t.path().join("a/b/c");
    let precious = t.path().join("precious");
    write(&precious.join("frame.png"), "raw frame");
    let session = work.join("session");
    copy_dir(dataset(3), &session.join("x"));
    write(
        &session.join("session.toml"),
        &session_toml("[\"x\", \"../../../../precious\", \"calibration\", \"x\"]"),
    );
    let out = work.join("out");
    let before = digests(t.path(), &out);
    let (code, stdout, stderr) = run_session(&session, &out, &[]);
    assert_eq!(code, 3, "{stdout}\n{stderr}");
    assert_eq!(digests(t.path(), &out), before);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "session.toml:1: invalid parameter datasets = \"../../../../precious\"",
        "\"calibration\": the calibration photos' folder is not a dataset",
        "\"x\": a name may be used only once",
    ] {
        assert!(md.contains(needle), "{needle} not in the report: {md}");
    }
    assert!(out.join("measure/x/angles.csv").is_file());

    // An output folder holding the user's own file: refused without --force …
    let proj = work.join("proj");
    write(&proj.join("validate/my.py"), "print('mine')");
    let before = digests(t.path(), &t.path().join("none"));
    let (code, _, stderr) = run_session(&session, &proj, &[]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("validate/my.py") && stderr.contains("--force"),
        "{stderr}"
    );
    assert_eq!(digests(t.path(), &t.path().join("none")), before);
    // … and with it, the user's file survives, also a second forced run that clears stages.
    for _ in 0..2 {
        let (code, stdout, stderr) = run_session(&session, &proj, &["--force"]);
        assert_eq!(code, 3, "{stdout}\n{stderr}");
        assert_eq!(
            std::fs::read_to_string(proj.join("validate/my.py")).unwrap(),
            "print('mine')"
        );
        assert!(proj.join("report.md").is_file());
    }
}

#[test]
fn measure_refuses_dotdot_bypass_and_earlier_results_without_force() {
    let t = tempfile::tempdir().unwrap();
    let ds = t.path().join("ds");
    copy_dir(dataset(3), &ds);
    let before = digests(t.path(), &t.path().join("none"));
    let bypass = t.path().join("nonexist/../ds/bypass");
    let (code, _, err) = run(&[
        "measure",
        ds.to_str().unwrap(),
        "--out",
        bypass.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("inside the input"), "{err}");
    assert_eq!(digests(t.path(), &t.path().join("none")), before);
    assert!(!t.path().join("nonexist").exists(), "nothing created");
    // Into a folder with earlier results, or with files of the user's: refused without --force.
    let out = t.path().join("m");
    let (code, _, err) = run(&[
        "measure",
        ds.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(code == 0 || code == 3, "{err}");
    let (code, _, err) = run(&[
        "measure",
        ds.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("earlier run") && err.contains("--force"),
        "{err}"
    );
    write(&out.join("notes.txt"), "my notes");
    let (code, _, err) = run(&[
        "measure",
        ds.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--force",
    ]);
    assert!(code == 0 || code == 3, "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "my notes"
    );
    // Another dataset's folder as output: refused (it holds files the tool did not write).
    let other = t.path().join("other");
    copy_dir(dataset(3), &other);
    let before = digests(&other, &t.path().join("none"));
    let (code, _, err) = run(&[
        "measure",
        ds.to_str().unwrap(),
        "--out",
        other.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("did not write"), "{err}");
    assert_eq!(digests(&other, &t.path().join("none")), before);
}

fn temporaries(d: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(d) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            temporaries(&p, out);
        } else if e.file_name().to_string_lossy().contains(".tmp-") {
            out.push(p);
        }
    }
}

/// When run.json exists it names the digests of the angles.csv and summary.csv beside it.
fn results_are_one_set(out: &Path) -> Result<(), String> {
    let Ok(text) = std::fs::read_to_string(out.join("run.json")) else {
        return Ok(()); // no record: not done
    };
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    for name in ["angles.csv", "summary.csv"] {
        let want = v["outputs"][name]
            .as_str()
            .ok_or(format!("{name} not in run.json"))?;
        let bytes = std::fs::read(out.join(name)).map_err(|e| format!("{name}: {e}"))?;
        // The record names its hash (BLAKE3 since the frames' hashes moved to it).
        let got = match v["hash"].as_str() {
            Some("blake3") => blake3::hash(&bytes).to_hex().to_string(),
            _ => hex(&Sha256::digest(&bytes)),
        };
        if got != want {
            return Err(format!("{name} is not the one run.json describes"));
        }
    }
    Ok(())
}

#[test]
fn killed_measure_runs_leave_no_temporaries_and_no_mixed_results() {
    let t = tempfile::tempdir().unwrap();
    let ds = dataset(8);
    let out = t.path().join("m");
    let args = |force: bool| {
        let mut a = vec![
            "measure".to_string(),
            ds.to_str().unwrap().into(),
            "--out".into(),
            out.to_str().unwrap().into(),
            "--overlays".into(),
            "--threads".into(),
            "1".into(),
        ];
        if force {
            a.push("--force".into());
        }
        a
    };
    let (code, _, err) = run(&args(false).iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert!(code == 0 || code == 3, "{err}");
    assert_eq!(
        std::fs::read_dir(out.join("overlays"))
            .unwrap()
            .flatten()
            .filter(|e| e.path().extension().is_some_and(|x| x == "png"))
            .count(),
        8
    );
    // Kill forced re-runs at increasing delays after a temporary file has appeared.
    let mut saw_temporary = 0;
    for delay_ms in [0u64, 150] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_tendon-bench"))
            .args(args(true))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        let mut found = false;
        while t0.elapsed() < Duration::from_secs(60) {
            let mut tmp = Vec::new();
            temporaries(&out, &mut tmp);
            if !tmp.is_empty() {
                found = true;
                break;
            }
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        saw_temporary += found as usize;
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = child.kill();
        let _ = child.wait();
        results_are_one_set(&out).unwrap();
    }
    assert!(
        saw_temporary > 0,
        "no kill happened while a temporary existed"
    );
    let (code, _, err) = run(&args(true).iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert!(code == 0 || code == 3, "{err}");
    let mut tmp = Vec::new();
    temporaries(&out, &mut tmp);
    assert!(tmp.is_empty(), "temporaries survived the re-run: {tmp:?}");
    results_are_one_set(&out).unwrap();

    // A re-run on fewer frames leaves only its own overlays.
    let fewer = t.path().join("fewer");
    copy_dir(ds, &fewer);
    let manifest = std::fs::read_to_string(fewer.join("manifest.csv")).unwrap();
    let kept: Vec<&str> = manifest.lines().take(4).collect();
    std::fs::write(fewer.join("manifest.csv"), kept.join("\n") + "\n").unwrap();
    let (code, _, err) = run(&[
        "measure",
        fewer.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--overlays",
        "--force",
    ]);
    assert!(code == 0 || code == 3, "{err}");
    let pngs = std::fs::read_dir(out.join("overlays"))
        .unwrap()
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "png"))
        .count();
    assert_eq!(pngs, 3, "overlays of the earlier 8-frame run survived");
}

/// One entry of a random session.toml `datasets` list.
fn entry() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("\"good\"".to_string()),
        Just("\"../precious\"".to_string()),
        Just("\"../../precious\"".to_string()),
        Just("\"ROOT/precious\"".to_string()),
        Just("{ path = \"ROOT/precious\" }".to_string()),
        Just("{ path = \"ROOT/precious\", name = \"../x\" }".to_string()),
        Just("{ path = \"link-to-precious\" }".to_string()),
        Just("\"link-to-precious\"".to_string()),
        Just("{ path = \"ROOT/out\" }".to_string()),
        Just("{ path = \"link-to-out\" }".to_string()),
        Just("{ path = \"ROOT/out/measure\" }".to_string()),
        Just("\"calibration\"".to_string()),
        Just("\".\"".to_string()),
        Just("\"\"".to_string()),
        Just("\"a/b\"".to_string()),
        Just("{ path = \".\" }".to_string()),
        Just("{ path = \"..\" }".to_string()),
        Just("{ path = \"good\", name = \"measure\" }".to_string()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, failure_persistence: None, ..ProptestConfig::default() })]

    /// For random dataset entries (absolute, `..`, symlinks, the calibration folder, the output
    /// folder itself, duplicates), `run` changes no file outside --out.
    #[test]
    fn run_never_changes_a_file_outside_out(entries in prop::collection::vec(entry(), 1..5), force: bool) {
        let t = tempfile::tempdir().unwrap();
        let root = std::fs::canonicalize(t.path()).unwrap();
        let session = root.join("session");
        let good = session.join("good");
        copy_dir(dataset(1), &good);
        write(&root.join("precious/frame.png"), "raw");
        write(&session.join("calibration/view.png"), "view");
        std::os::unix::fs::symlink(root.join("precious"), session.join("link-to-precious")).unwrap();
        let out = root.join("out");
        std::fs::create_dir_all(&out).unwrap();
        std::os::unix::fs::symlink(&out, session.join("link-to-out")).unwrap();
        let list = format!("[{}]", entries.join(", ")).replace("ROOT", root.to_str().unwrap());
        write(&session.join("session.toml"), &session_toml(&list));
        let before = digests(&root, &out);
        let mut extra = vec![];
        if force { extra.push("--force"); }
        let (code, stdout, stderr) = run_session(&session, &out, &extra);
        prop_assert!(code == 0 || code == 1 || code == 3, "exit {code}: {stdout}\n{stderr}");
        prop_assert_eq!(digests(&root, &out), before, "{}\n{}", stdout, stderr);
    }
}
