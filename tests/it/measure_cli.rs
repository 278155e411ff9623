//! Measurement end to end through the real binary: `synth` renders small bench datasets with ground
//! truth, `measure` and `dataset check` run on them and on broken copies of them.
//!
//! The sets are small (960×540 frames at 20 px/mm, a handful of frames) to keep the suite
//! fast; the full accuracy table (1920×1080, 1–3 joints, L = 3…12 mm) is produced by
//! `scripts/bench_accuracy.sh`.

use crate::util;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use util::{csv_rows, run};

fn synth(out: &Path, extra: &[&str]) {
    let o = out.to_str().unwrap();
    let mut args = vec![
        "synth", "--out", o, "--width", "960", "--height", "540", "--seed", "7",
    ];
    args.extend_from_slice(extra);
    let (code, _, err) = run(&args);
    assert_eq!(code, 0, "synth failed: {err}");
}

/// A one-case module of three 3 mm joints (angles `angles_deg` at the base joint, the others
/// 0.85 and 0.7 of it), with `extra` synth arguments before them.
fn synth_three_short_joints(out: &Path, angles_deg: &str, extra: &[&str]) {
    let mut args = extra.to_vec();
    args.extend_from_slice(&[
        "--joints",
        "3",
        "--length-mm",
        "3",
        "--angles-deg",
        angles_deg,
        "--joint-ratio",
        "1,0.85,0.7",
        "--cases",
        "1",
    ]);
    synth(out, &args);
}

/// A 3-frame single-joint dataset shared (read-only) by the bad-input tests.
fn base() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("base");
        synth(
            &d,
            &[
                "--angles-deg",
                "8,16,24",
                "--cases",
                "1",
                "--length-mm",
                "6",
            ],
        );
        (t, d)
    })
    .1
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// A private copy of the base dataset.
fn copy_of_base(tmp: &Path) -> PathBuf {
    let d = tmp.join("ds");
    copy_dir(base(), &d);
    d
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> HashMap<PathBuf, Vec<u8>> {
    let mut m = HashMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                m.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    m
}

fn measure(ds: &Path, out: &Path, extra: &[&str]) -> (i32, String, Vec<HashMap<String, String>>) {
    let mut args = vec![
        "measure",
        ds.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let (code, _, err) = run(&args);
    let rows = match std::fs::read_to_string(out.join("angles.csv")) {
        Ok(t) => {
            let (h, rows) = csv_rows(&t);
            rows.into_iter()
                .map(|r| h.iter().cloned().zip(r).collect())
                .collect()
        }
        Err(_) => Vec::new(),
    };
    (code, err, rows)
}

fn truth(ds: &Path) -> HashMap<(String, String), f64> {
    let (h, rows) = csv_rows(&std::fs::read_to_string(ds.join("truth.csv")).unwrap());
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    rows.iter()
        .map(|r| {
            (
                (r[col("frame")].clone(), r[col("joint")].clone()),
                r[col("bend_deg")].parse().unwrap(),
            )
        })
        .collect()
}

/// (rms, bias, max |error|) of `column` against truth over ok rows; panics on failed rows.
fn errors(ds: &Path, rows: &[HashMap<String, String>], column: &str) -> (f64, f64, f64) {
    let t = truth(ds);
    let mut e = Vec::new();
    for r in rows {
        assert_ne!(r["status"], "failed", "{r:?}");
        let v: f64 = r[column].parse().unwrap();
        e.push(v - t[&(r["frame"].clone(), r["joint"].clone())]);
    }
    let n = e.len() as f64;
    let rms = (e.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
    let bias = e.iter().sum::<f64>() / n;
    (rms, bias, e.iter().fold(0.0f64, |m, x| m.max(x.abs())))
}

/// The measurement's acceptance on a small set: per-joint RMS ≤ 0.3°, |bias| ≤ 0.1°, no failed frame,
/// on 1- and 2-joint modules (moderate noise, JPEG 90, 20 px/mm), with Kåsa reported beside.
#[test]
fn measures_rendered_datasets_within_the_acceptance_figures() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, extra) in [
        (
            "one",
            vec![
                "--angles-deg",
                "4,14,26,38",
                "--cases",
                "2",
                "--length-mm",
                "6",
            ],
        ),
        (
            "two",
            vec![
                "--joints",
                "2",
                "--angles-deg",
                "6,18,30",
                "--joint-ratio",
                "1,0.7",
                "--cases",
                "1",
                "--length-mm",
                "6",
            ],
        ),
    ] {
        let ds = tmp.path().join(name);
        synth(&ds, &extra);
        let before = snapshot(&ds);
        let out = tmp.path().join(format!("{name}-out"));
        let (code, err, rows) = measure(&ds, &out, &[]);
        assert_eq!(code, 0, "{name}: {err}");
        assert!(err.contains("corners used"), "{err}");
        let (rms, bias, max) = errors(&ds, &rows, "bend_deg");
        let (krms, kbias, _) = errors(&ds, &rows, "kasa_bend_deg");
        eprintln!("{name}: geometric rms {rms:.3}° bias {bias:+.3}° max {max:.3}°; kasa rms {krms:.3}° bias {kbias:+.3}°");
        assert!(rms <= 0.3, "{name}: bend RMS {rms}° > 0.3°");
        assert!(bias.abs() <= 0.1, "{name}: bend bias {bias}° beyond ±0.1°");
        // Nothing written into the dataset folder.
        assert_eq!(snapshot(&ds), before, "{name}: the dataset folder changed");
        for f in ["angles.csv", "summary.csv", "run.json"] {
            assert!(out.join(f).is_file(), "{f} missing");
        }
        let (h, s) = csv_rows(&std::fs::read_to_string(out.join("summary.csv")).unwrap());
        assert!(
            h.contains(&"overall_deg".to_string()) && h.contains(&"avg_joint1_deg".to_string()),
            "{h:?}"
        );
        assert!(!s.is_empty());
        let run: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
        assert_eq!(
            run["inputs"].as_array().unwrap().len(),
            3,
            "rig, calibration, manifest hashed"
        );
        assert_eq!(run["frames"][0]["blake3"].as_str().unwrap().len(), 64);
        assert_eq!(run["hash"], "blake3");
    }
}

#[test]
fn overlays_and_check_on_a_good_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    let (code, out, err) = run(&["dataset", "check", base().to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    let o = tmp.path().join("out");
    let (code, err, rows) = measure(base(), &o, &["--overlays"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(rows.len(), 3);
    let png = std::fs::read(o.join("overlays/frames__f0001.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

#[test]
fn corrupt_and_truncated_frames_fail_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = copy_of_base(tmp.path());
    std::fs::write(ds.join("frames/f0001.jpg"), b"this is not a JPEG").unwrap();
    let bytes = std::fs::read(ds.join("frames/f0002.jpg")).unwrap();
    std::fs::write(ds.join("frames/f0002.jpg"), &bytes[..bytes.len() / 2]).unwrap();
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &[]);
    assert_eq!(code, 3, "{err}");
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[0]["status"], "failed");
    assert!(
        rows[0]["reason"].contains("corrupt or unreadable image"),
        "{:?}",
        rows[0]
    );
    assert!(
        rows[1]["reason"].contains("truncated JPEG"),
        "{:?}",
        rows[1]
    );
    assert_eq!(rows[2]["status"], "ok", "{:?}", rows[2]);
    assert!(err.contains("frames/f0001.jpg"), "{err}");
    // Failed rows carry no angle in any angle column.
    for r in &rows[..2] {
        for c in ["bend_deg", "kasa_bend_deg", "radius_mm", "sector_deg"] {
            assert_eq!(r[c], "", "{c}: {r:?}");
        }
    }
    // summary.csv: the failed frame's tension has empty cells, its counts and a note naming it.
    let (h, s) = csv_rows(&std::fs::read_to_string(tmp.path().join("out/summary.csv")).unwrap());
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    assert_eq!(s[0][col("case1_joint1_deg")], "");
    assert_eq!(s[0][col("avg_joint1_n_cases")], "0");
    assert_eq!(s[0][col("case1_n_frames")], "1");
    assert!(
        s[0][col("note")].contains("case 1 missing (frames/f0001.jpg failed)"),
        "{:?}",
        s[0]
    );
    assert_eq!(s[2][col("avg_joint1_n_cases")], "1");
}

#[test]
fn missing_unlisted_and_duplicate_frames_are_reported() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = copy_of_base(tmp.path());
    std::fs::remove_file(ds.join("frames/f0002.jpg")).unwrap();
    std::fs::copy(ds.join("frames/f0001.jpg"), ds.join("frames/extra.jpg")).unwrap();
    std::fs::copy(
        ds.join("frames/f0003.jpg"),
        ds.join("frames/f0003-copy.jpg"),
    )
    .unwrap();
    let mut m = std::fs::read_to_string(ds.join("manifest.csv")).unwrap();
    m.push_str("frames/f0003-copy.jpg,9.9,2\n");
    std::fs::write(ds.join("manifest.csv"), m).unwrap();
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &[]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains(
            "manifest.csv:3: frames/f0002.jpg: frame listed in the manifest is not on disk"
        ),
        "{err}"
    );
    assert!(
        err.contains("frames/extra.jpg: image on disk is not listed in manifest.csv"),
        "{err}"
    );
    assert!(
        err.contains("duplicate frame: byte-identical to frames/f0003.jpg (manifest line 4)"),
        "{err}"
    );
    let copy: Vec<_> = rows
        .iter()
        .filter(|r| r["frame"] == "frames/f0003-copy.jpg")
        .collect();
    assert_eq!(copy[0]["status"], "warning");
    assert_eq!(
        rows.iter().filter(|r| r["status"] == "ok").count(),
        2,
        "f0001 and f0003 still measured"
    );
    // The missing frame is a failed row of angles.csv, in manifest order, with its reason.
    assert_eq!(rows.len(), 4, "f0001, f0002 (missing), f0003, f0003-copy");
    assert_eq!(rows[1]["frame"], "frames/f0002.jpg");
    assert_eq!(rows[1]["status"], "failed");
    assert!(
        rows[1]["reason"].contains("frame listed in the manifest is not on disk"),
        "{:?}",
        rows[1]
    );
    assert!(err.contains("1 failed"), "the summary counts it: {err}");
}

#[test]
fn hidden_pattern_and_missing_colour_are_flagged() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = copy_of_base(tmp.path());
    // Frame 3: the view blocked (a uniform grey picture of the right size).
    let grey = image::RgbImage::from_pixel(960, 540, image::Rgb([128, 128, 128]));
    grey.save(ds.join("frames/f0003.jpg")).unwrap();
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &[]);
    assert_eq!(code, 3, "{err}");
    assert!(
        rows[2]["reason"].contains("pattern not visible"),
        "{:?}",
        rows[2]
    );
    assert_eq!(rows[0]["status"], "ok");
    // Frame 2 converted to greyscale: not "marker not found", but why.
    let f2 = ds.join("frames/f0002.jpg");
    let luma = image::open(&f2).unwrap().into_luma8();
    image::DynamicImage::ImageLuma8(luma)
        .into_rgb8()
        .save(&f2)
        .unwrap();
    let (_, _, rows) = measure(&ds, &tmp.path().join("out-grey"), &[]);
    assert_eq!(rows[1]["status"], "failed");
    assert!(
        rows[1]["reason"].contains("the frame has no colour"),
        "{:?}",
        rows[1]
    );
    assert_eq!(rows[0]["status"], "ok");
    // A marker colour that is not in the pictures.
    let rig = std::fs::read_to_string(ds.join("rig.toml"))
        .unwrap()
        .replace("colour = \"red\"", "colour = \"blue\"");
    std::fs::write(ds.join("rig.toml"), rig).unwrap();
    let (code, _, rows) = measure(&ds, &tmp.path().join("out2"), &[]);
    assert_eq!(code, 3);
    assert!(
        rows[0]["reason"].contains("marker colour blue not found"),
        "{:?}",
        rows[0]
    );
}

#[test]
fn partly_occluded_marker_is_flagged_by_its_arc_length() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("occ");
    synth(
        &ds,
        &[
            "--angles-deg",
            "20,20",
            "--cases",
            "1",
            "--length-mm",
            "6",
            "--occlude",
            "2:1:0.35",
        ],
    );
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &[]);
    assert_eq!(code, 3, "{err}");
    assert_eq!(rows[0]["status"], "ok", "{:?}", rows[0]);
    assert_eq!(rows[1]["status"], "warning", "{:?}", rows[1]);
    assert!(
        rows[1]["reason"].contains("marker partly hidden"),
        "{:?}",
        rows[1]
    );
}

#[test]
fn malformed_manifest_rows_name_their_line() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = copy_of_base(tmp.path());
    let m = std::fs::read_to_string(ds.join("manifest.csv")).unwrap();
    let mut lines: Vec<String> = m.lines().map(String::from).collect();
    lines[2] = lines[2].replace(",3.47,", ",heavy,");
    std::fs::write(ds.join("manifest.csv"), lines.join("\n") + "\n").unwrap();
    let (code, out, _) = run(&["dataset", "check", ds.to_str().unwrap()]);
    assert_eq!(code, 3);
    assert!(
        out.contains("manifest.csv:3: tension_n: invalid value \"heavy\""),
        "{out}"
    );
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &[]);
    assert_eq!(code, 3, "{err}");
    assert_eq!(rows.len(), 2, "the bad row is skipped, the others measured");
}

#[test]
fn rig_with_missing_and_unknown_keys_is_rejected_listing_both() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = copy_of_base(tmp.path());
    let rig = std::fs::read_to_string(ds.join("rig.toml"))
        .unwrap()
        .replace("square_mm = 2\n", "squares_mm = 2\n");
    std::fs::write(ds.join("rig.toml"), rig).unwrap();
    let (code, out, err) = run(&["dataset", "check", ds.to_str().unwrap()]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        out.contains("rig.toml:4: pattern.squares_mm: unknown key"),
        "{out}"
    );
    assert!(out.contains("pattern.square_mm: missing key"), "{out}");
    let (code, err, _) = measure(&ds, &tmp.path().join("out"), &[]);
    assert_eq!(code, 1, "{err}");
    assert!(
        !tmp.path().join("out").exists(),
        "nothing written for a dataset that cannot be measured"
    );
}

#[test]
fn output_inside_the_dataset_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = copy_of_base(tmp.path());
    let before = snapshot(&ds);
    let (code, err, _) = measure(&ds, &ds.join("results"), &[]);
    assert_eq!(code, 1);
    // The output guard refuses it before anything is created, naming the dataset folder.
    assert!(
        err.contains("lies inside the input") && err.contains(ds.to_str().unwrap()),
        "{err}"
    );
    assert_eq!(snapshot(&ds), before);
}

/// `synth` is deterministic from its seed, and model angles are the quasi-static model's.
#[test]
fn synth_is_deterministic_and_uses_the_model_angles() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for d in [&a, &b] {
        let o = d.to_str().unwrap();
        let args = [
            "synth",
            "--out",
            o,
            "--width",
            "480",
            "--height",
            "270",
            "--tensions-n",
            "3,4",
            "--mu",
            "0.3",
            "--cases",
            "1",
            "--length-mm",
            "6",
        ];
        let (code, _, err) = run(&args);
        assert_eq!(code, 0, "{err}");
    }
    let (sa, sb) = (snapshot(&a), snapshot(&b));
    assert_eq!(sa.len(), sb.len());
    for (p, bytes) in &sa {
        let q = b.join(p.strip_prefix(&a).unwrap());
        assert!(
            sb[&q] == *bytes,
            "{} differs between two runs with one seed",
            p.display()
        );
    }
    let (_, model, _) = run(&[
        "model",
        "angle",
        "--tension-n",
        "3,4",
        "--mu",
        "0.3",
        "--length-mm",
        "6",
    ]);
    let (_, rows) = csv_rows(&model);
    let t = truth(&a);
    for (k, r) in rows.iter().enumerate() {
        let want: f64 = r[1].parse().unwrap();
        let got = t[&(format!("frames/f{:04}.jpg", k + 1), "1".to_string())];
        assert!(
            (got - want).abs() < 1e-9,
            "frame {}: truth {got}° vs model {want}°",
            k + 1
        );
    }
}

/// `--pattern-per-frame`: every frame finds its own pattern (recorded per frame in run.json),
/// the angles agree with the once-per-dataset mapping and with the truth, and a frame whose
/// pattern is hidden fails alone while the others are measured.
#[test]
fn pattern_per_frame_maps_each_frame_on_its_own() {
    let tmp = tempfile::tempdir().unwrap();
    let once = tmp.path().join("once");
    let (code, err, base_rows) = measure(base(), &once, &[]);
    assert_eq!(code, 0, "{err}");
    let per = tmp.path().join("per");
    let (code, err, rows) = measure(base(), &per, &["--pattern-per-frame"]);
    assert_eq!(code, 0, "{err}");
    let (rms, _, _) = errors(base(), &rows, "bend_deg");
    assert!(rms <= 0.3, "per-frame mapping: RMS {rms}° > 0.3°");
    for (a, b) in rows.iter().zip(&base_rows) {
        let (x, y): (f64, f64) = (
            a["bend_deg"].parse().unwrap(),
            b["bend_deg"].parse().unwrap(),
        );
        // Same pictures, independently found corner sets: the mappings agree to ≈ 0.01 %.
        assert!((x - y).abs() < 0.05, "{}: {x}° vs {y}°", a["frame"]);
    }
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(per.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["settings"]["pattern_per_frame"], true);
    assert!(run["pattern"].is_null(), "no dataset-wide pattern");
    for f in run["frames"].as_array().unwrap() {
        assert!(f["board"]["corners_used"].as_u64().unwrap() > 50, "{f}");
    }
    // Frame 2's view blocked: only it fails, with the pattern's reason.
    let ds = copy_of_base(tmp.path());
    let grey = image::RgbImage::from_pixel(960, 540, image::Rgb([128, 128, 128]));
    grey.save(ds.join("frames/f0002.jpg")).unwrap();
    let (code, err, rows) = measure(&ds, &tmp.path().join("blocked"), &["--pattern-per-frame"]);
    assert_eq!(code, 3, "{err}");
    assert_eq!(rows[1]["status"], "failed");
    assert!(
        rows[1]["reason"].contains("pattern not found"),
        "{:?}",
        rows[1]
    );
    assert_eq!(
        (rows[0]["status"].as_str(), rows[2]["status"].as_str()),
        ("ok", "ok")
    );
}

/// (rms, count) of `bend_deg` against truth over the rows with status ok.
fn ok_rms(ds: &Path, rows: &[HashMap<String, String>]) -> (f64, usize) {
    let t = truth(ds);
    let e: Vec<f64> = rows
        .iter()
        .filter(|r| r["status"] == "ok")
        .map(|r| {
            r["bend_deg"].parse::<f64>().unwrap() - t[&(r["frame"].clone(), r["joint"].clone())]
        })
        .collect();
    (
        (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt(),
        e.len(),
    )
}

/// Three 3 mm joints: the vertebra chain pins the short markers' angles. Moderate conditions:
/// chain RMS ≤ 0.1° (measured 0.04° on the 1920×1080 benchmark set) and under half the RMS of
/// the same frames fitted joint by joint (`--independent-joints`, 0.16° there).
#[test]
fn short_joints_are_measured_on_their_vertebra_chain() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("j3");
    synth_three_short_joints(&ds, "6,20,34", &[]);
    // The markers alone (no vertebra outlines), on the chain and joint by joint.
    let (code, err, rows) = measure(&ds, &tmp.path().join("chain"), &["--no-vertebrae"]);
    assert_eq!(code, 0, "{err}");
    assert!(rows.iter().all(|r| r["fit"] == "chain"), "{rows:?}");
    let (chain, _, _) = errors(&ds, &rows, "bend_deg");
    let n = rows.len();
    let (code, err, single) = measure(
        &ds,
        &tmp.path().join("single"),
        &["--independent-joints", "--no-vertebrae"],
    );
    assert!(code == 0 || code == 3, "{err}");
    assert!(single.iter().all(|r| r["fit"] == "single"));
    let (indep, _, _) = errors(&ds, &single, "bend_deg");
    eprintln!("3 × 3 mm, {n} joints: chain RMS {chain:.3}°, independent {indep:.3}°");
    assert!(chain <= 0.1, "chain RMS {chain}° > 0.1°");
    assert!(
        chain < 0.5 * indep,
        "chain {chain}° vs independent {indep}°"
    );
}

/// Hard conditions (low light, cast, defocus, JPEG 35–55, rotated rig) on 3 mm joints:
/// ok rows within the acceptance's 0.6° RMS, every other row flagged with its reason.
#[test]
fn short_joints_under_hard_conditions_stay_within_acceptance() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("hard");
    synth_three_short_joints(&ds, "8,20,32", &["--preset", "hard"]);
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &[]);
    assert!(code == 0 || code == 3, "{err}");
    assert_eq!(rows.len(), 9);
    for r in &rows {
        assert!(r["status"] == "ok" || !r["reason"].is_empty(), "{r:?}");
    }
    let (rms, n) = ok_rms(&ds, &rows);
    let chained = rows
        .iter()
        .filter(|r| r["fit"].starts_with("chain"))
        .count();
    eprintln!("hard 3 × 3 mm: {n} of 9 joints ok, {chained} on the chain, RMS {rms:.3}°");
    assert!(
        chained >= 6,
        "only {chained} of 9 joints on the chain: {rows:?}"
    );
    assert!(n >= 5, "only {n} of 9 joints ok: {rows:?}");
    assert!(rms <= 0.6, "ok rows RMS {rms}° > 0.6°");
}

/// A rig.toml whose vertebra length is 30 % off: the chain's fitted length (within 0.2 mm of
/// the rendered 5 mm) is beyond the 20 % allowed, so the chain is rejected with a warning
/// naming both lengths, and the joints are fitted alone.
#[test]
fn a_wrong_vertebra_length_rejects_the_chain() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("j2");
    synth(
        &ds,
        &[
            "--joints",
            "2",
            "--length-mm",
            "3",
            "--angles-deg",
            "24",
            "--cases",
            "1",
        ],
    );
    let rig = std::fs::read_to_string(ds.join("rig.toml")).unwrap();
    assert!(rig.contains("vertebra_length_mm = 5\n"), "{rig}");
    std::fs::write(
        ds.join("rig.toml"),
        rig.replace("vertebra_length_mm = 5\n", "vertebra_length_mm = 6.5\n"),
    )
    .unwrap();
    // The markers alone (the vertebra outlines are looked for over rig.toml's length too).
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &["--no-vertebrae"]);
    assert_eq!(code, 3, "{err}");
    // "Fitted alone": the same numbers as a run without the chain.
    let (_, _, alone) = measure(
        &ds,
        &tmp.path().join("alone"),
        &["--independent-joints", "--no-vertebrae"],
    );
    assert_eq!(alone.len(), rows.len());
    for (r, a) in rows.iter().zip(&alone) {
        assert_eq!(r["bend_deg"], a["bend_deg"], "{r:?} vs {a:?}");
        assert_eq!(r["kasa_bend_deg"], a["kasa_bend_deg"]);
    }
    for r in &rows {
        assert_eq!(r["fit"], "single", "{r:?}");
        assert_eq!(r["status"], "warning", "{r:?}");
        let reason = &r["reason"];
        assert!(reason.contains("vertebra chain rejected"), "{reason}");
        let fitted: f64 = reason
            .split("fitted vertebra length ")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no fitted length in {reason}"));
        assert!(
            (fitted - 5.0).abs() <= 0.2,
            "fitted vertebra {fitted} mm: {reason}"
        );
    }
}

/// The dataset's pattern is taken from the frame most others agree with, not blindly from the
/// first: a first frame shifted by half a square (the camera knocked between shots), or of
/// another size, fails alone with its reason while the good frames are measured; run.json and
/// stderr name the reference frame.
#[test]
fn the_pattern_reference_is_chosen_by_consistency() {
    let tmp = tempfile::tempdir().unwrap();
    // 20 px/mm × 2 mm squares: half a square is 20 px.
    let shifted = |img: &image::RgbImage| {
        image::RgbImage::from_fn(img.width(), img.height(), |x, y| {
            *img.get_pixel(x.saturating_sub(20), y)
        })
    };
    let resized =
        |img: &image::RgbImage| image::imageops::resize(img, 800, 450, image::imageops::Triangle);
    for (name, edit, reason) in [
        (
            "shifted",
            &shifted as &dyn Fn(&image::RgbImage) -> image::RgbImage,
            "pattern not visible",
        ),
        (
            "resized",
            &resized,
            "frame is 800×450 px but the calibration is for 960×540 px",
        ),
    ] {
        let ds = tmp.path().join(name);
        copy_dir(base(), &ds);
        let f1 = ds.join("frames/f0001.jpg");
        let img = image::open(&f1).unwrap().into_rgb8();
        edit(&img).save(&f1).unwrap();
        let out = tmp.path().join(format!("{name}-out"));
        let (code, err, rows) = measure(&ds, &out, &[]);
        assert_eq!(code, 3, "{name}: {err}");
        assert_eq!(rows[0]["status"], "failed", "{name}: {:?}", rows[0]);
        assert!(rows[0]["reason"].contains(reason), "{name}: {:?}", rows[0]);
        assert_eq!(rows[0]["bend_deg"], "", "a failed row has no angle");
        for r in &rows[1..] {
            assert_eq!(r["status"], "ok", "{name}: {r:?}");
        }
        assert!(
            err.contains("pattern taken from frames/f0002.jpg"),
            "{name}: {err}"
        );
        let run: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
        assert_eq!(run["pattern_reference"]["frame"], "frames/f0002.jpg");
        // `dataset check` without --decode reads the sizes in the frames' headers.
        let (code, out, err) = crate::util::run(&["dataset", "check", ds.to_str().unwrap()]);
        if name == "resized" {
            assert_eq!(code, 3, "{out}\n{err}");
            assert!(
                out.contains("frames/f0001.jpg")
                    && out.contains(
                        "frame is 800×450 px (its header) but the calibration is for 960×540 px"
                    ),
                "{out}"
            );
        } else {
            assert_eq!(code, 0, "{out}\n{err}");
        }
    }
}

/// A calibration with k1 ten times too large (−0.8 for −0.08) bends the straight grid lines
/// the plane mapping assumes: the pattern's corner residual (≈ 3 px rms at 960×540, 0.07 px
/// with the right k1) is above the stated 1 px limit, so no frame is measured through it, no
/// row is ok or carries an angle, and the messages name the calibration file. The untouched
/// dataset measures every row ok.
#[test]
fn a_wrong_calibration_is_named_and_measures_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = copy_of_base(tmp.path());
    let (code, err, rows) = measure(&ds, &tmp.path().join("good"), &[]);
    assert_eq!(code, 0, "{err}");
    assert!(rows.iter().all(|r| r["status"] == "ok"), "{rows:?}");
    let yml = std::fs::read_to_string(ds.join("camera.yml")).unwrap();
    let k1 = "-8.0000000000000002e-02";
    assert!(yml.contains(k1), "{yml}");
    std::fs::write(ds.join("camera.yml"), yml.replace(k1, "-8.0e-01")).unwrap();
    let (code, err, rows) = measure(&ds, &tmp.path().join("bad"), &[]);
    assert_eq!(code, 3, "{err}");
    assert_eq!(rows.len(), 3);
    for r in &rows {
        assert_eq!(r["status"], "failed", "{r:?}");
        assert_eq!(r["bend_deg"], "", "{r:?}");
        assert!(
            r["reason"].contains("pattern fit residual") && r["reason"].contains("camera.yml"),
            "{r:?}"
        );
    }
    assert!(
        err.contains("camera.yml") && err.contains("above the limit"),
        "{err}"
    );
}

/// A 2-frame glossy-tube dataset (phone sensor, lamp beside the lens: a clipped specular
/// stripe along the tube, over part of the marker; lateral colour 1.5 px at the half
/// diagonal) at 18 px/mm, shared read-only by the realism tests.
fn glossy() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("glossy");
        synth(
            &d,
            &[
                "--preset",
                "glossy",
                "--px-per-mm",
                "18",
                "--angles-deg",
                "10,30",
                "--cases",
                "1",
                "--length-mm",
                "6",
                "--lateral-ca-px",
                "1.5",
            ],
        );
        (t, d)
    })
    .1
}

/// Per ok or warning row: (error against truth, bend_sigma_deg).
fn errors_and_sigmas(ds: &Path, rows: &[HashMap<String, String>]) -> Vec<(f64, f64)> {
    let t = truth(ds);
    rows.iter()
        .filter(|r| r["status"] != "failed")
        .map(|r| {
            let v: f64 = r["bend_deg"].parse().unwrap();
            (
                v - t[&(r["frame"].clone(), r["joint"].clone())],
                r["bend_sigma_deg"].parse().unwrap(),
            )
        })
        .collect()
}

/// The clipped highlight along the tube, over the marker's edge, is missing ink, not tube:
/// the joint is flagged as partly washed out, its angle stays within 0.5° of the truth, and
/// bend_sigma_deg covers the error (|error| ≤ 3σ).
#[test]
fn a_highlight_over_the_marker_is_flagged_and_its_angle_holds() {
    let ds = glossy();
    let tmp = tempfile::tempdir().unwrap();
    let (code, err, rows) = measure(ds, &tmp.path().join("out"), &[]);
    assert!(code == 0 || code == 3, "{err}");
    assert_eq!(rows.len(), 2);
    let flagged = rows
        .iter()
        .filter(|r| r["status"] == "warning" && r["reason"].contains("washed out"))
        .count();
    assert!(flagged >= 1, "no washed-out flag: {rows:?}");
    let es = errors_and_sigmas(ds, &rows);
    assert_eq!(es.len(), 2, "a failed row: {rows:?}");
    for (e, s) in es {
        eprintln!("glossy: error {e:+.3}°, σ {s:.3}°");
        assert!(e.abs() <= 0.5, "error {e}° > 0.5°: {rows:?}");
        assert!(
            e.abs() <= 3.0 * s,
            "error {e}° > 3σ = {}°: {rows:?}",
            3.0 * s
        );
    }
}

/// Demosaicing and lateral colour put red/blue fringes on every black/white edge of the
/// pattern. A rig that asks for a blue marker where the module carries a red one gets no
/// value from those fringes: every row failed with an empty bend_deg.
#[test]
fn colour_fringes_alone_give_no_value() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("fringe");
    copy_dir(glossy(), &ds);
    let rig = std::fs::read_to_string(ds.join("rig.toml")).unwrap();
    assert!(rig.contains("colour = \"red\""), "{rig}");
    std::fs::write(
        ds.join("rig.toml"),
        rig.replace("colour = \"red\"", "colour = \"blue\""),
    )
    .unwrap();
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &[]);
    assert_eq!(code, 3, "{err}");
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert_eq!(r["status"], "failed", "{r:?}");
        assert_eq!(r["bend_deg"], "", "{r:?}");
        assert!(
            r["reason"].contains("marker colour blue not found"),
            "{r:?}"
        );
    }
}

/// Two joints bent the same way and two bent opposite ways (an S): `bend_dir` is each joint's
/// turn seen from the camera — the renderer's camera is on its board's −z side, so a true angle
/// counter-clockwise from +z (positive in truth.csv) reads −1 — and summary.csv counts the joint
/// that bends the other way from the base joint as negative, so `overall_deg` is the tip's turn
/// (within 0.3° of the truth: 0° for the S, 1.5 × the angle for the same-way module).
#[test]
fn a_joint_bending_the_other_way_counts_negative() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, ratio, overall) in [("same", "1,0.5", 1.5), ("s", "1,-1", 0.0)] {
        let ds = tmp.path().join(name);
        synth(
            &ds,
            &[
                "--joints",
                "2",
                "--angles-deg",
                "10,30",
                "--cases",
                "1",
                "--joint-ratio",
                ratio,
            ],
        );
        let out = tmp.path().join(format!("{name}-out"));
        let (code, err, rows) = measure(&ds, &out, &[]);
        assert_eq!(code, 0, "{err}");
        assert_eq!(rows.len(), 4);
        let t = truth(&ds);
        for r in &rows {
            let dir: f64 = r["bend_dir"].parse().unwrap();
            let true_deg = t[&(r["frame"].clone(), r["joint"].clone())];
            assert_eq!(dir, -true_deg.signum(), "{name}: {r:?}");
        }
        let (h, summary) = csv_rows(&std::fs::read_to_string(out.join("summary.csv")).unwrap());
        let col = |n: &str| h.iter().position(|x| x == n).unwrap();
        for (row, angle) in summary.iter().zip([10.0, 30.0]) {
            let v: f64 = row[col("overall_deg")].parse().unwrap();
            assert!(
                (v - overall * angle).abs() < 0.3,
                "{name} at {angle}°: overall {v}"
            );
            let j2: f64 = row[col("avg_joint2_deg")].parse().unwrap();
            assert_eq!(j2 < 0.0, name == "s", "{name}: joint 2 {j2}");
        }
    }
}

/// `--method kasa` (the dissertation's fit, biased toward small radii on short arcs) counts its
/// bias in `bend_sigma_deg`: on a 3 mm marker nearly straight, under the phone sensor, every
/// row's σ covers the Kåsa angle's distance from the geometric fit's on the same points, and
/// its error from the truth is within 3σ. Without the term, rows 4σ off were ok.
#[test]
fn the_kasa_fit_counts_its_bias_in_sigma() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("kasa");
    synth(
        &ds,
        &[
            "--preset",
            "sensor",
            "--px-per-mm",
            "18",
            "--angles-deg",
            "1,2,3",
            "--cases",
            "1",
            "--length-mm",
            "3",
        ],
    );
    let (code, err, geo) = measure(&ds, &tmp.path().join("geo"), &[]);
    assert!(code == 0 || code == 3, "{err}");
    let (code, err, kasa) = measure(&ds, &tmp.path().join("kasa-out"), &["--method", "kasa"]);
    assert!(code == 0 || code == 3, "{err}");
    for (g, k) in geo.iter().zip(&kasa) {
        if g["status"] == "failed" || k["status"] == "failed" {
            continue;
        }
        let (bg, bk): (f64, f64) = (
            g["bend_deg"].parse().unwrap(),
            k["bend_deg"].parse().unwrap(),
        );
        let s: f64 = k["bend_sigma_deg"].parse().unwrap();
        eprintln!("kasa {bk:.3}°, geometric {bg:.3}°, σ {s:.3}°");
        assert!(s >= (bk - bg).abs() - 1e-3, "σ {s} < |{bk} − {bg}|: {k:?}");
    }
    for (e, s) in errors_and_sigmas(&ds, &kasa) {
        assert!(e.abs() <= 3.0 * s, "error {e}° > 3σ = {}°", 3.0 * s);
    }
}

/// rig.toml listing a 2-joint module's joints tip to base (colours swapped): the angles would
/// belong to the other joints, so every row is flagged (the base joint's outer end moves
/// across the frames, the tip's stays) and the run exits 3; listed base first, nothing is.
#[test]
fn joints_listed_tip_to_base_are_flagged() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("order");
    synth(
        &ds,
        &[
            "--joints",
            "2",
            "--angles-deg",
            "10,25,40",
            "--cases",
            "1",
            "--joint-ratio",
            "1,0.5",
        ],
    );
    let (code, err, rows) = measure(&ds, &tmp.path().join("right"), &[]);
    assert_eq!(code, 0, "{err}");
    assert!(rows.iter().all(|r| r["status"] == "ok"), "{rows:?}");
    let rig = std::fs::read_to_string(ds.join("rig.toml")).unwrap();
    assert!(rig.contains("colour = \"red\"") && rig.contains("colour = \"green\""));
    let swapped = rig
        .replace("colour = \"red\"", "colour = \"@\"")
        .replace("colour = \"green\"", "colour = \"red\"")
        .replace("colour = \"@\"", "colour = \"green\"");
    std::fs::write(ds.join("rig.toml"), swapped).unwrap();
    let (code, err, rows) = measure(&ds, &tmp.path().join("reversed"), &[]);
    assert_eq!(code, 3, "{err}");
    assert_eq!(rows.len(), 6);
    for r in &rows {
        assert_eq!(r["status"], "warning", "{r:?}");
        assert!(r["reason"].contains("tip to base"), "{r:?}");
    }
}

/// A 4 mm marker centred on a 6 mm joint: `bend_deg` is the joint's angle (its marker's
/// curvature over the joint's length), within 0.3° and 3σ of the truth. Read as L_cur/R it
/// was two thirds of it (23° for 35°) with status ok.
#[test]
fn a_marker_shorter_than_its_joint_reads_the_joint_angle() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("short");
    synth(
        &ds,
        &[
            "--angles-deg",
            "10,35",
            "--cases",
            "1",
            "--length-mm",
            "6",
            "--marker-length-mm",
            "4",
        ],
    );
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &[]);
    assert_eq!(code, 0, "{err}");
    let es = errors_and_sigmas(&ds, &rows);
    assert_eq!(es.len(), 2, "{rows:?}");
    for (e, s) in es {
        eprintln!("4 mm marker on a 6 mm joint: error {e:+.3}°, σ {s:.3}°");
        assert!(
            e.abs() <= 0.3 && e.abs() <= 3.0 * s,
            "error {e}°, σ {s}°: {rows:?}"
        );
    }
}

/// A marker painted with a 0.3 mm gap 2.5 mm from its base end, on the phone sensor: the
/// pieces are joined, the gap is left out of the fit and reported in gap_mm (within 0.1 mm of
/// the painted 0.3 mm), and the angle stays within 0.5° of the truth and 3σ.
#[test]
fn a_gap_in_a_painted_marker_is_bridged_and_reported() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("gap");
    synth(
        &ds,
        &[
            "--preset",
            "sensor",
            "--px-per-mm",
            "18",
            "--angles-deg",
            "12,28",
            "--cases",
            "1",
            "--length-mm",
            "6",
            "--marker-gap",
            "1:2.5:0.3",
        ],
    );
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &[]);
    assert!(code == 0 || code == 3, "{err}");
    let (h, truth_rows) = csv_rows(&std::fs::read_to_string(ds.join("truth.csv")).unwrap());
    let gap_col = h.iter().position(|x| x == "gap_mm").unwrap();
    for (r, t) in rows.iter().zip(&truth_rows) {
        assert_ne!(r["status"], "failed", "{r:?}");
        let (found, painted): (f64, f64) =
            (r["gap_mm"].parse().unwrap(), t[gap_col].parse().unwrap());
        eprintln!("gap found {found:.3} mm, painted {painted:.3} mm");
        assert!((painted - 0.3).abs() < 1e-3, "{t:?}");
        assert!(
            (found - painted).abs() <= 0.1,
            "gap {found} mm vs painted {painted} mm: {r:?}"
        );
    }
    for (e, s) in errors_and_sigmas(&ds, &rows) {
        eprintln!("gap: error {e:+.3}°, σ {s:.3}°");
        assert!(
            e.abs() <= 0.5 && e.abs() <= 3.0 * s,
            "error {e}°, σ {s}°: {rows:?}"
        );
    }
}

/// NaN, infinite or physically impossible render parameters are refused before anything is
/// rendered, naming the flag, the value and the bound.
#[test]
fn synth_refuses_impossible_render_parameters() {
    let t = tempfile::tempdir().unwrap();
    for (flag, value, bound) in [
        ("--px-per-mm", "NaN", "[1, 500]"),
        ("--px-per-mm", "0.01", "[1, 500]"),
        ("--tilt-deg", "NaN", "[0, 60]"),
        ("--tilt-deg", "89", "[0, 60]"),
        ("--k1", "1e308", "[-1, 1]"),
    ] {
        let out = t.path().join("ds");
        let (code, _, err) = run(&[
            "synth",
            "--out",
            out.to_str().unwrap(),
            "--angles-deg",
            "10",
            flag,
            value,
        ]);
        assert!(code == 1 || code == 2, "{flag} {value}: exit {code}");
        assert!(
            err.contains(flag) && err.contains(bound),
            "{flag} {value}: {err}"
        );
        assert!(!out.join("manifest.csv").exists(), "nothing rendered");
    }
}

/// Below 10 px/mm (a 0.5 mm marker 4 px wide) the measurement is untested: at 8 px/mm the
/// marker was reported as "colour not found" alone, at 9 px/mm as washed out by a highlight
/// that is not there. Every row now says the pattern's scale is the likely cause; at 12 px/mm
/// nothing is said.
#[test]
fn a_pattern_scale_below_the_tested_range_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    for (px_per_mm, named) in [("8", true), ("12", false)] {
        let ds = tmp.path().join(format!("s{px_per_mm}"));
        synth(
            &ds,
            &[
                "--angles-deg",
                "10,20",
                "--cases",
                "1",
                "--length-mm",
                "6",
                "--px-per-mm",
                px_per_mm,
            ],
        );
        let (_, err, rows) = measure(&ds, &tmp.path().join(format!("o{px_per_mm}")), &[]);
        for r in &rows {
            assert_eq!(
                r["reason"].contains("below the 10 px/mm the measurement is tested at"),
                named,
                "{px_per_mm} px/mm: {r:?}\n{err}"
            );
            if named {
                assert_ne!(r["status"], "ok", "{r:?}");
            } else {
                assert_eq!(r["status"], "ok", "{r:?}");
            }
        }
    }
}

/// A 4-frame hand-painted 3 mm single joint at 18 px/mm on the phone sensor (ragged edges and
/// ends, ±25 % width, gaps), shared read-only by the vertebra tests.
fn painted_short() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("painted");
        synth(
            &d,
            &[
                "--preset",
                "painted",
                "--px-per-mm",
                "18",
                "--angles-deg",
                "8,14,20,32",
                "--cases",
                "1",
                "--length-mm",
                "3",
            ],
        );
        (t, d)
    })
    .1
}

/// Per row: (error of `column` against truth, the σ in `sigma`).
fn column_errors(
    ds: &Path,
    rows: &[HashMap<String, String>],
    column: &str,
    sigma: &str,
) -> Vec<(f64, f64)> {
    let t = truth(ds);
    rows.iter()
        .map(|r| {
            let v: f64 = r[column]
                .parse()
                .unwrap_or_else(|_| panic!("{column}: {r:?}"));
            (
                v - t[&(r["frame"].clone(), r["joint"].clone())],
                r[sigma].parse().unwrap(),
            )
        })
        .collect()
}

fn rms(e: &[(f64, f64)]) -> f64 {
    (e.iter().map(|(x, _)| x * x).sum::<f64>() / e.len() as f64).sqrt()
}

/// The outlines of the two vertebrae a joint joins give its bend without the paint's
/// raggedness: on a hand-painted 3 mm marker every row has a vertebra reading within 3σ of the
/// truth, the combined bend_deg is within 0.25° RMS and better than the marker's own reading,
/// and σ covers it (|error| ≤ 3σ). With --no-vertebrae the marker's reading alone is written,
/// the same as the marker_bend_deg column of the combined run.
#[test]
fn the_vertebrae_outlines_read_a_painted_short_joint() {
    let ds = painted_short();
    let tmp = tempfile::tempdir().unwrap();
    let (code, err, rows) = measure(ds, &tmp.path().join("out"), &[]);
    assert!(code == 0 || code == 3, "{err}");
    assert_eq!(rows.len(), 4);
    for r in &rows {
        assert_eq!(r["fit"], "single+vertebrae", "{r:?}");
    }
    let vert = column_errors(ds, &rows, "vertebrae_bend_deg", "vertebrae_sigma_deg");
    let marker = column_errors(ds, &rows, "marker_bend_deg", "marker_sigma_deg");
    let both = column_errors(ds, &rows, "bend_deg", "bend_sigma_deg");
    for ((v, m), b) in vert.iter().zip(&marker).zip(&both) {
        eprintln!(
            "painted 3 mm: vertebrae {:+.3}° ± {:.3}°, marker {:+.3}° ± {:.3}°, combined {:+.3}° ± {:.3}°",
            v.0, v.1, m.0, m.1, b.0, b.1
        );
        assert!(v.0.abs() <= 3.0 * v.1, "vertebrae {v:?}");
        assert!(b.0.abs() <= 3.0 * b.1 && b.0.abs() <= 0.5, "combined {b:?}");
        assert!(
            b.1 < m.1,
            "combined σ {} not below the marker's {}",
            b.1,
            m.1
        );
    }
    let (rv, rm, rb) = (rms(&vert), rms(&marker), rms(&both));
    eprintln!("RMS: vertebrae {rv:.3}°, marker {rm:.3}°, combined {rb:.3}°");
    assert!(rb <= 0.25, "combined RMS {rb}°");
    assert!(rb < rm, "combined RMS {rb}° not below the marker's {rm}°");

    let (code, err, alone) = measure(ds, &tmp.path().join("alone"), &["--no-vertebrae"]);
    assert!(code == 0 || code == 3, "{err}");
    for (a, r) in alone.iter().zip(&rows) {
        assert_eq!(a["fit"], "single", "{a:?}");
        assert_eq!(a["vertebrae_bend_deg"], "", "{a:?}");
        assert_eq!(a["bend_deg"], a["marker_bend_deg"], "{a:?}");
        assert_eq!(a["bend_deg"], r["marker_bend_deg"], "{a:?} vs {r:?}");
    }
}

/// A rig.toml whose joint length is a third too long makes the marker's L / R a third too
/// large, while the vertebrae give the true bend: a row whose vertebrae are found is flagged,
/// naming both readings, and bend_deg is the marker's (no blend of two readings that disagree).
/// The vertebrae are looked for along the tangents at rig.toml's joint ends, which a wrong
/// length also tilts (≈ κ·ΔL/2, 3° at 20°): beyond the search's tolerance nothing is found and
/// the error goes unnoticed, as without the vertebrae; the check catches small length errors
/// and bends.
#[test]
fn a_joint_length_the_vertebrae_contradict_is_flagged() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("long");
    copy_dir(painted_short(), &ds);
    let rig = std::fs::read_to_string(ds.join("rig.toml")).unwrap();
    assert!(
        rig.contains("length_mm = 3\nmarker_length_mm = 3\n"),
        "{rig}"
    );
    std::fs::write(
        ds.join("rig.toml"),
        rig.replace(
            "length_mm = 3\nmarker_length_mm = 3\n",
            "length_mm = 4\nmarker_length_mm = 3\n",
        ),
    )
    .unwrap();
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &[]);
    assert_eq!(code, 3, "{err}");
    let t = truth(&ds);
    // The vertebrae are looked for where rig.toml's joint would end: half a millimetre onto
    // them, so a frame may not give a reading; most do.
    let read: Vec<_> = rows
        .iter()
        .filter(|r| !r["vertebrae_bend_deg"].is_empty())
        .collect();
    assert!(read.len() >= 2, "{rows:?}");
    for r in &rows {
        assert_eq!(r["bend_deg"], r["marker_bend_deg"], "{r:?}");
        assert_eq!(r["fit"], "single", "{r:?}");
    }
    for r in read {
        assert_eq!(r["status"], "warning", "{r:?}");
        assert!(r["reason"].contains("they disagree"), "{r:?}");
        let v: f64 = r["vertebrae_bend_deg"].parse().unwrap();
        let truth = t[&(r["frame"].clone(), r["joint"].clone())];
        assert!(
            (v - truth).abs() <= 0.5,
            "vertebrae {v}° vs truth {truth}°: {r:?}"
        );
    }
}

/// A vertebra diameter in rig.toml that is not the module's: no outline is found where it is
/// looked for, so no vertebra reading is made and bend_deg is the marker's — where the right
/// diameter reads every frame.
#[test]
fn a_wrong_vertebra_diameter_gives_no_vertebra_reading() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, err, right) = measure(painted_short(), &tmp.path().join("right"), &[]);
    assert!(
        right.iter().all(|r| !r["vertebrae_bend_deg"].is_empty()),
        "{err}: {right:?}"
    );
    let ds = tmp.path().join("wide");
    copy_dir(painted_short(), &ds);
    let rig = std::fs::read_to_string(ds.join("rig.toml")).unwrap();
    assert!(rig.contains("vertebra_diameter_mm = 3\n"), "{rig}");
    std::fs::write(
        ds.join("rig.toml"),
        rig.replace("vertebra_diameter_mm = 3\n", "vertebra_diameter_mm = 3.6\n"),
    )
    .unwrap();
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &[]);
    assert!(code == 0 || code == 3, "{err}");
    for r in &rows {
        assert_eq!(r["vertebrae_bend_deg"], "", "{r:?}");
        assert_eq!(r["fit"], "single", "{r:?}");
        assert_eq!(r["bend_deg"], r["marker_bend_deg"], "{r:?}");
    }
}

/// A joint bent by a fraction of a degree beside a bent one, measured joint by joint: where
/// the combined reading of marker and vertebrae gives a direction (`bend_dir`, shown at 2σ), it
/// is the true one — also where the vertebrae turn the bend the other way from the marker's arc.
#[test]
fn a_nearly_straight_joint_keeps_its_true_direction() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("straight");
    let o = ds.to_str().unwrap();
    let (code, _, err) = run(&[
        "synth",
        "--out",
        o,
        "--width",
        "960",
        "--height",
        "540",
        "--preset",
        "painted",
        "--px-per-mm",
        "16",
        "--joints",
        "2",
        "--length-mm",
        "3",
        "--angles-deg",
        "10:30@12",
        "--joint-ratio",
        "1,0.015",
        "--rotation-deg",
        "-30:30",
        "--seed",
        "81",
        "--cases",
        "1",
    ]);
    assert_eq!(code, 0, "synth failed: {err}");
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &["--independent-joints"]);
    assert!(code == 0 || code == 3, "{err}");
    let t = truth(&ds);
    let mut shown = 0;
    for r in rows
        .iter()
        .filter(|r| r["status"] == "ok" && !r["bend_dir"].is_empty())
    {
        let dir: f64 = r["bend_dir"].parse().unwrap();
        let true_deg = t[&(r["frame"].clone(), r["joint"].clone())];
        // The renderer's camera is on the board's −z side: a positive truth reads −1.
        assert_eq!(dir, -true_deg.signum(), "{r:?}");
        shown += 1;
    }
    assert!(shown >= 12, "{rows:?}");
}

/// Three 3 mm joints on the phone sensor with hand-painted markers: the vertebrae between the
/// joints are shared, each joint's reading uses the two beside it. Joints are combined with the
/// chain's reading, the vertebrae's error within 3σ of theirs, and the combined RMS within
/// 0.2°.
#[test]
fn a_module_of_three_short_joints_reads_its_shared_vertebrae() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("j3");
    synth_three_short_joints(
        &ds,
        "8,20,32",
        &["--preset", "painted", "--px-per-mm", "18"],
    );
    let (code, err, rows) = measure(&ds, &tmp.path().join("out"), &[]);
    assert!(code == 0 || code == 3, "{err}");
    assert_eq!(rows.len(), 9);
    let combined: Vec<_> = rows
        .iter()
        .filter(|r| r["fit"] == "chain+vertebrae")
        .collect();
    assert!(combined.len() >= 7, "{rows:?}");
    let vert = column_errors(
        &ds,
        &combined.iter().map(|r| (*r).clone()).collect::<Vec<_>>(),
        "vertebrae_bend_deg",
        "vertebrae_sigma_deg",
    );
    for (e, s) in &vert {
        assert!(
            e.abs() <= 3.0 * s,
            "vertebrae: error {e}°, σ {s}°: {rows:?}"
        );
    }
    let both = column_errors(&ds, &rows, "bend_deg", "bend_sigma_deg");
    let r = rms(&both);
    eprintln!(
        "3 × 3 mm painted: combined RMS {r:.3}° over {} joints",
        both.len()
    );
    assert!(r <= 0.2, "combined RMS {r}°");
}
