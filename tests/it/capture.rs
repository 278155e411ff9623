//! From the bench to a dataset through the real binary: `init` writes a skeleton, `capture`
//! grabs frames from an image sequence and from an MJPG/AVI video (rendered by `synth`,
//! written with OpenCV's VideoWriter), by plan, by load-cell log and interactively; the
//! captured datasets measure like the rendered frames, survive a kill, and run end to end.

use crate::util;

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};
use util::{csv_rows, run};

/// Loads and angles of the rendered frames (the dissertation's load steps).
const LOADS_N: [f64; 7] = [2.98, 3.47, 3.96, 4.45, 4.94, 5.43, 5.92];

/// A 7-frame single-joint dataset (960×540, JPEG) rendered once.
fn rendered() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("rendered");
        let (code, _, err) = run(&[
            "synth",
            "--out",
            d.to_str().unwrap(),
            "--width",
            "960",
            "--height",
            "540",
            "--seed",
            "11",
            "--cases",
            "1",
            "--angles-deg",
            "6:30@7",
            "--length-mm",
            "6",
            "--colours",
            "red",
        ]);
        assert_eq!(code, 0, "synth: {err}");
        (t, d)
    })
    .1
}

/// The rendered frames in manifest order: (file, tension, truth angle).
fn frames() -> Vec<(PathBuf, f64, f64)> {
    let d = rendered();
    let (_, truth) = csv_rows(&std::fs::read_to_string(d.join("truth.csv")).unwrap());
    truth
        .iter()
        .map(|r| (d.join(&r[0]), r[2].parse().unwrap(), r[7].parse().unwrap()))
        .collect()
}

/// A session skeleton from `init` with the rendered rig's pattern and camera.
fn init_session(root: &Path) -> PathBuf {
    let s = root.join("session");
    let cal = rendered().join("camera.yml");
    let (code, out, err) = run(&[
        "init",
        s.to_str().unwrap(),
        "--dataset",
        "module-1",
        "--joints",
        "1",
        "--length-mm",
        "6",
        "--colours",
        "red",
        "--pattern",
        "20x11",
        "--pattern-square-mm",
        "2",
        "--marker-height-mm",
        "2",
        "--calibration",
        cal.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "init: {out}\n{err}");
    s
}

/// An image sequence `seq/0001.jpg …` of the rendered frames (byte copies).
fn sequence(root: &Path) -> String {
    let dir = root.join("seq");
    std::fs::create_dir_all(&dir).unwrap();
    for (i, (f, _, _)) in frames().iter().enumerate() {
        std::fs::copy(f, dir.join(format!("{:04}.jpg", i + 1))).unwrap();
    }
    dir.join("%04d.jpg").to_string_lossy().into_owned()
}

fn load_rgb(p: &Path) -> image::RgbImage {
    image::open(p).unwrap().to_rgb8()
}

fn write_plan(p: &Path, rows: &[(f64, u32, Option<f64>)]) {
    let mut s = String::from("tension_n,case,time_s\n");
    for (t, c, time) in rows {
        s.push_str(&format!(
            "{t},{c},{}\n",
            time.map(|x| x.to_string()).unwrap_or_default()
        ));
    }
    std::fs::write(p, s).unwrap();
}

fn manifest(ds: &Path) -> Vec<HashMap<String, String>> {
    let (h, rows) = csv_rows(&std::fs::read_to_string(ds.join("manifest.csv")).unwrap());
    rows.into_iter()
        .map(|r| h.iter().cloned().zip(r).collect())
        .collect()
}

/// Measures `ds` and returns the bend angles in manifest order.
fn measured(ds: &Path, out: &Path) -> Vec<f64> {
    let (code, _, err) = run(&[
        "measure",
        ds.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(code == 0 || code == 3, "measure: {err}");
    let (h, rows) = csv_rows(&std::fs::read_to_string(out.join("angles.csv")).unwrap());
    let i = h.iter().position(|c| c == "bend_deg").unwrap();
    rows.iter()
        .map(|r| r[i].parse().unwrap_or(f64::NAN))
        .collect()
}

fn rms(e: &[f64]) -> f64 {
    (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt()
}

#[test]
fn plan_captures_from_a_sequence_and_a_video_measure_like_the_rendered_frames() {
    let t = tempfile::tempdir().unwrap();
    let fr = frames();
    let truth: Vec<f64> = fr.iter().map(|f| f.2).collect();
    // The rendered dataset itself: the reference accuracy.
    let reference = measured(rendered(), &t.path().join("m-rendered"));
    let ref_err: Vec<f64> = reference.iter().zip(&truth).map(|(m, t)| m - t).collect();

    // Image sequence, one frame per plan row.
    let s = init_session(t.path());
    let ds = s.join("module-1");
    let plan = t.path().join("plan.csv");
    write_plan(
        &plan,
        &fr.iter().map(|f| (f.1, 1, None)).collect::<Vec<_>>(),
    );
    let seq = sequence(t.path());
    let (code, out, err) = run(&[
        "capture",
        ds.to_str().unwrap(),
        "--source",
        &seq,
        "--plan",
        plan.to_str().unwrap(),
    ]);
    assert!(code == 0 || code == 3, "capture: {out}\n{err}");
    assert!(out.contains("joint 1 (red):"), "live angles printed: {out}");
    let rows = manifest(&ds);
    assert_eq!(rows.len(), 7);
    for (r, f) in rows.iter().zip(&fr) {
        assert_eq!(
            r["tension_n"].parse::<f64>().unwrap(),
            f.1,
            "planned tension"
        );
        assert!(
            r["frame"].ends_with(".jpg"),
            "the sequence's JPEG kept untouched"
        );
    }
    let seq_angles = measured(&ds, &t.path().join("m-seq"));
    // Byte-identical frames: the same angles as the rendered dataset (to the CSV's 4 decimals).
    for (a, b) in seq_angles.iter().zip(&reference) {
        assert!((a - b).abs() < 1e-3, "sequence {a} vs rendered {b}");
    }
    let (code, _, err) = run(&["dataset", "check", ds.to_str().unwrap(), "--decode"]);
    assert_eq!(code, 0, "dataset check: {err}");

    // MJPG/AVI video at 5 frames/s, each frame held 3 frames; the plan picks by time.
    let video = t.path().join("run.avi");
    let imgs: Vec<image::RgbImage> = fr.iter().map(|f| load_rgb(&f.0)).collect();
    let held: Vec<&image::RgbImage> = imgs.iter().flat_map(|i| [i, i, i]).collect();
    let n = tendon_bench::cv::video::write_mjpg_avi(video.to_str().unwrap(), 5.0, held).unwrap();
    assert_eq!(n, 21);
    let s2 = t.path().join("v");
    std::fs::create_dir_all(&s2).unwrap();
    let s2 = init_session(&s2);
    let ds2 = s2.join("module-1");
    // Middle frame of each hold: t = (3k + 1) / 5 s.
    write_plan(
        &plan,
        &fr.iter()
            .enumerate()
            .map(|(k, f)| (f.1, 2, Some((3 * k + 1) as f64 / 5.0)))
            .collect::<Vec<_>>(),
    );
    let (code, out, err) = run(&[
        "capture",
        ds2.to_str().unwrap(),
        "--source",
        video.to_str().unwrap(),
        "--plan",
        plan.to_str().unwrap(),
    ]);
    assert!(code == 0 || code == 3, "capture video: {out}\n{err}");
    let rows = manifest(&ds2);
    assert_eq!(rows.len(), 7);
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r["case"], "2");
        let ts: f64 = r["source_time_s"].parse().unwrap();
        assert!(
            (ts - (3 * k + 1) as f64 / 5.0).abs() < 1e-6,
            "frame time {ts}"
        );
    }
    let video_angles = measured(&ds2, &t.path().join("m-video"));
    let video_err: Vec<f64> = video_angles
        .iter()
        .zip(&truth)
        .map(|(m, t)| m - t)
        .collect();
    // Tolerance: the measurement's bound on rendered frames (0.3° RMS), and within 0.1° of
    // the rendered frames' own error (MJPG re-encodes each frame once more).
    assert!(
        rms(&video_err) <= 0.3,
        "video RMS {:.3}° (errors {video_err:?})",
        rms(&video_err)
    );
    assert!(
        rms(&video_err) <= rms(&ref_err) + 0.1,
        "video RMS {:.3}° vs rendered {:.3}°",
        rms(&video_err),
        rms(&ref_err)
    );
}

#[test]
fn a_load_cell_log_picks_one_frame_per_plateau() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let t = tempfile::tempdir().unwrap();
    let fr = frames();
    let imgs: Vec<image::RgbImage> = fr.iter().map(|f| load_rgb(&f.0)).collect();
    // 5 frames/s: per load a 1 s ramp (the previous picture) and a 3 s hold (its picture).
    let fps = 5.0;
    let (ramp, hold) = (5usize, 15usize);
    let mut video_frames: Vec<&image::RgbImage> = Vec::new();
    let mut holds = Vec::new();
    for k in 0..7 {
        for _ in 0..ramp {
            video_frames.push(&imgs[k.max(1) - 1]);
        }
        let start = video_frames.len();
        for _ in 0..hold {
            video_frames.push(&imgs[k]);
        }
        holds.push((start as f64 / fps, video_frames.len() as f64 / fps));
    }
    let video = t.path().join("loads.avi");
    tendon_bench::cv::video::write_mjpg_avi(
        video.to_str().unwrap(),
        fps,
        video_frames.iter().copied(),
    )
    .unwrap();
    // The load cell at 100 Hz, σ = 0.01 N, ramping linearly between loads.
    let sigma = 0.01;
    let noise = Normal::new(0.0, sigma).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut log = String::from("time_s,tension_n\n");
    let total_s = (7 * (ramp + hold)) as f64 / fps;
    let mut i = 0;
    loop {
        let ts = i as f64 / 100.0;
        if ts > total_s {
            break;
        }
        let k = ((ts * fps) as usize / (ramp + hold)).min(6);
        let in_load = ts - (k * (ramp + hold)) as f64 / fps;
        let prev = if k == 0 { 0.0 } else { LOADS_N[k - 1] };
        let ramp_s = ramp as f64 / fps;
        let truth = if in_load < ramp_s {
            prev + (LOADS_N[k] - prev) * in_load / ramp_s
        } else {
            LOADS_N[k]
        };
        log.push_str(&format!("{ts:.3},{:.5}\n", truth + noise.sample(&mut rng)));
        i += 1;
    }
    let logf = t.path().join("loadcell.csv");
    std::fs::write(&logf, &log).unwrap();
    let s = init_session(t.path());
    let ds = s.join("module-1");
    let (code, out, err) = run(&[
        "capture",
        ds.to_str().unwrap(),
        "--source",
        video.to_str().unwrap(),
        "--tension-log",
        logf.to_str().unwrap(),
        "--settle-s",
        "1",
    ]);
    assert!(code == 0 || code == 3, "capture: {out}\n{err}");
    let rows = manifest(&ds);
    assert_eq!(rows.len(), 7, "one capture per plateau: {rows:?}");
    for (k, r) in rows.iter().enumerate() {
        let tension: f64 = r["tension_n"].parse().unwrap();
        let samples: f64 = r["tension_samples"].parse().unwrap();
        let se = sigma / samples.sqrt();
        assert!(
            (tension - LOADS_N[k]).abs() <= 3.0 * se + 1e-5,
            "load {k}: {tension} N vs {} N (3σ/√n = {:.5}) {}",
            LOADS_N[k],
            3.0 * se,
            err
        );
        let ts: f64 = r["source_time_s"].parse().unwrap();
        assert!(
            ts >= holds[k].0 && ts < holds[k].1,
            "frame at {ts} s lies outside hold {k} {:?}",
            holds[k]
        );
        let spread: f64 = r["tension_spread_n"].parse().unwrap();
        assert!(spread < 2.0 * sigma, "spread {spread}");
    }
}

fn spawn_capture(ds: &Path, source: &str) -> std::process::Child {
    std::process::Command::new(env!("CARGO_BIN_EXE_tendon-bench"))
        .args(["capture", ds.to_str().unwrap(), "--source", source])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn interactive_capture_grabs_asks_undoes_and_quits() {
    let t = tempfile::tempdir().unwrap();
    let s = init_session(t.path());
    let ds = s.join("module-1");
    let seq = sequence(t.path());
    let mut child = spawn_capture(&ds, &seq);
    // grab (3.0 N, case 1), grab (3.5 N, default case), undo, grab (4.0 N, case 2), bad tension
    // then a good one (4.5 N, case 2 kept), quit.
    child
        .stdin
        .take()
        .unwrap()
        .write_all(b"\n3.0\n1\n\n3.5\n\nu\n\n4.0\n2\n\nabc\n4.5\n\nq\n")
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.code() == Some(0) || out.status.code() == Some(3),
        "{stdout}"
    );
    assert!(stdout.contains("undone: frames/f0002.jpg"), "{stdout}");
    assert!(stdout.contains("invalid tension \"abc\""), "{stdout}");
    let rows = manifest(&ds);
    let got: Vec<(String, String, String)> = rows
        .iter()
        .map(|r| {
            (
                r["frame"].clone(),
                r["tension_n"].clone(),
                r["case"].clone(),
            )
        })
        .collect();
    assert_eq!(
        got,
        [
            ("frames/f0001.jpg".into(), "3".into(), "1".into()),
            ("frames/f0003.jpg".into(), "4".into(), "2".into()),
            ("frames/f0004.jpg".into(), "4.5".into(), "2".into()),
        ]
    );
    assert!(
        !ds.join("frames/f0002.jpg").exists(),
        "the undone frame's file is removed"
    );
    // The second grab took the sequence's 2nd image, the third its 3rd (after the undo).
    let fr = frames();
    assert_eq!(
        std::fs::read(ds.join("frames/f0003.jpg")).unwrap(),
        std::fs::read(&fr[2].0).unwrap()
    );
    let (code, _, err) = run(&["dataset", "check", ds.to_str().unwrap(), "--decode"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_killed_capture_leaves_a_valid_dataset_with_every_frame_taken_before() {
    let t = tempfile::tempdir().unwrap();
    let s = init_session(t.path());
    let ds = s.join("module-1");
    let seq = sequence(t.path());
    let mut child = spawn_capture(&ds, &seq);
    let mut stdin = child.stdin.take().unwrap();
    stdin.write_all(b"\n3.0\n1\n\n3.5\n1\n").unwrap();
    stdin.flush().unwrap();
    // Wait until both captures are in the manifest, then kill between grabs.
    let t0 = Instant::now();
    while manifest(&ds).len() < 2 && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    child.kill().unwrap();
    let _ = child.wait();
    assert_eq!(manifest(&ds).len(), 2);
    let (code, out, err) = run(&["dataset", "check", ds.to_str().unwrap(), "--decode"]);
    assert_eq!(code, 0, "{out}\n{err}");
}

#[test]
fn init_capture_run_end_to_end_without_editing_a_file() {
    let t = tempfile::tempdir().unwrap();
    let s = init_session(t.path());
    let ds = s.join("module-1");
    for f in [
        "session.toml",
        "README.txt",
        "module-1/rig.toml",
        "module-1/manifest.csv",
        "module-1/camera.yml",
        "calibration/README.txt",
    ] {
        assert!(s.join(f).is_file(), "{f} written by init");
    }
    let rig = std::fs::read_to_string(ds.join("rig.toml")).unwrap();
    for key in [
        "inner_corners",
        "square_mm",
        "marker_height_mm",
        "calibration",
        "length_mm",
        "marker_length_mm",
        "colour",
        "vertebra_length_mm",
        "tendon_offset_mm",
        "magenta",
    ] {
        assert!(rig.contains(key), "rig.toml explains {key}");
    }
    // init never overwrites.
    let (code, _, err) = run(&["init", s.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("never overwrites"), "{err}");
    let plan = t.path().join("plan.csv");
    write_plan(
        &plan,
        &frames().iter().map(|f| (f.1, 1, None)).collect::<Vec<_>>(),
    );
    let seq = sequence(t.path());
    let (code, out, err) = run(&[
        "capture",
        ds.to_str().unwrap(),
        "--source",
        &seq,
        "--plan",
        plan.to_str().unwrap(),
    ]);
    assert!(code == 0 || code == 3, "{out}\n{err}");
    let o = t.path().join("out");
    let (code, out, err) = run(&[
        "run",
        "--session",
        s.to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
    ]);
    // No calibration photos were configured, so the calibrate stage reports that (exit 3); the
    // dataset is measured with its rig's camera file.
    assert!(code == 0 || code == 3, "{out}\n{err}");
    let (h, rows) =
        csv_rows(&std::fs::read_to_string(o.join("measure/module-1/angles.csv")).unwrap());
    let i = h.iter().position(|c| c == "status").unwrap();
    assert_eq!(rows.len(), 7);
    assert!(rows.iter().all(|r| r[i] == "ok"), "{rows:?}");
    assert!(o.join("report.html").is_file());
}

#[test]
fn bad_capture_inputs_are_named_and_nothing_is_half_written() {
    let t = tempfile::tempdir().unwrap();
    let s = init_session(t.path());
    let ds = s.join("module-1");
    let before = std::fs::read(ds.join("manifest.csv")).unwrap();
    let seq = sequence(t.path());
    let plan = t.path().join("plan.csv");
    std::fs::write(&plan, "tension_n,case\n2.98,1\n-1,1\n").unwrap();
    let not_video = t.path().join("notes.avi");
    std::fs::write(&not_video, "not a video").unwrap();
    let log = t.path().join("short.csv");
    std::fs::write(&log, "time_s,tension_n\n0,1\n0.1,1\n0.2,1\n0.3,1\n").unwrap();
    let video = t.path().join("one.avi");
    let img = load_rgb(&frames()[0].0);
    tendon_bench::cv::video::write_mjpg_avi(
        video.to_str().unwrap(),
        5.0,
        std::iter::repeat_n(&img, 50),
    )
    .unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--source", "/dev/video9"], "no camera answers"),
        (
            vec!["--source", not_video.to_str().unwrap()],
            "not a video OpenCV can read",
        ),
        (
            vec!["--source", "/nonexistent/run.avi"],
            "no such video file",
        ),
        (
            vec!["--source", &seq, "--plan", plan.to_str().unwrap()],
            "plan.csv:3: tension_n = -1",
        ),
        (
            vec![
                "--source",
                video.to_str().unwrap(),
                "--tension-log",
                log.to_str().unwrap(),
            ],
            "the log must cover the video",
        ),
        (
            vec!["--source", "/tmp/none/%04d.png"],
            "no image for index 0 or 1",
        ),
    ];
    for (args, needle) in cases {
        let mut a = vec!["capture", ds.to_str().unwrap()];
        a.extend(args.iter().copied());
        let (code, out, err) = run(&a);
        assert_eq!(code, 1, "{a:?}: {out}\n{err}");
        assert!(err.contains(needle), "{a:?}: {err}");
        assert_eq!(err.matches(needle).count(), 1, "{a:?}: said once: {err}");
        assert_eq!(
            std::fs::read(ds.join("manifest.csv")).unwrap(),
            before,
            "{a:?} changed the manifest"
        );
        assert!(!ds.join("frames").exists(), "{a:?} wrote a frame");
    }
    // A calibration of another size than the source's frames.
    let big = t.path().join("big");
    std::fs::create_dir_all(&big).unwrap();
    let small = image::imageops::resize(&img, 480, 270, image::imageops::FilterType::Triangle);
    small.save(big.join("0001.png")).unwrap();
    let (code, _, err) = run(&[
        "capture",
        ds.to_str().unwrap(),
        "--source",
        big.join("%04d.png").to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    let first = big.join("0001.png");
    assert!(
        err.contains(&format!("{}: the frame is 480×270 px", first.display()))
            && err.contains("is for 960×540 px"),
        "{err}"
    );
    assert!(!ds.join("frames").exists(), "nothing written");
}

/// `capture DS --source SEQ --plan PLAN [extra…]`: (exit code, stdout, stderr).
fn capture_plan(ds: &Path, seq: &str, plan: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut a = vec![
        "capture",
        ds.to_str().unwrap(),
        "--source",
        seq,
        "--plan",
        plan.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    run(&a)
}

fn manifest_frames(ds: &Path) -> Vec<String> {
    manifest(ds).iter().map(|r| r["frame"].clone()).collect()
}

fn frame_files(ds: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(ds.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn capture_never_replaces_a_frame_file_the_manifest_does_not_list() {
    let t = tempfile::tempdir().unwrap();
    let fr = frames();
    let seq = sequence(t.path());
    let plan3 = t.path().join("plan3.csv");
    write_plan(&plan3, &[(2.98, 1, None), (3.47, 1, None), (3.96, 1, None)]);
    let plan1 = t.path().join("plan1.csv");
    write_plan(&plan1, &[(5.0, 1, None)]);

    // Rows dropped from the manifest by hand: their files stay and keep their bytes.
    let s = init_session(t.path());
    let ds = s.join("module-1");
    let (code, out, err) = capture_plan(&ds, &seq, &plan3, &[]);
    assert_eq!(code, 0, "{out}\n{err}");
    std::fs::write(
        ds.join("manifest.csv"),
        "frame,tension_n,case,source_time_s\nframes/f0001.jpg,2.98,1,0.0000\n",
    )
    .unwrap();
    let (code, out, err) = capture_plan(&ds, &seq, &plan1, &[]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        out.contains("note: frames/ holds 2 frame files that manifest.csv does not list (e.g. frames/f0002.jpg): kept; new frames are numbered from f0004"),
        "{out}"
    );
    assert_eq!(
        manifest_frames(&ds),
        ["frames/f0001.jpg", "frames/f0004.jpg"]
    );
    assert_eq!(manifest(&ds)[1]["tension_n"], "5");
    for (name, src) in [("f0002.jpg", 1), ("f0003.jpg", 2), ("f0004.jpg", 0)] {
        assert_eq!(
            std::fs::read(ds.join("frames").join(name)).unwrap(),
            std::fs::read(&fr[src].0).unwrap(),
            "{name}"
        );
    }

    // A photo put into frames/ by hand, without and with --force: never replaced.
    let t2 = tempfile::tempdir().unwrap();
    let s = init_session(t2.path());
    let ds = s.join("module-1");
    std::fs::create_dir_all(ds.join("frames")).unwrap();
    let photo = b"a lab photo, not written by tendon-bench".to_vec();
    std::fs::write(ds.join("frames/f0001.jpg"), &photo).unwrap();
    let (code, out, err) = capture_plan(&ds, &seq, &plan1, &[]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert_eq!(manifest_frames(&ds), ["frames/f0002.jpg"]);
    let (code, out, err) = capture_plan(&ds, &seq, &plan1, &["--force"]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert_eq!(
        manifest_frames(&ds),
        ["frames/f0002.jpg", "frames/f0003.jpg"]
    );
    assert_eq!(std::fs::read(ds.join("frames/f0001.jpg")).unwrap(), photo);
    assert_eq!(frame_files(&ds), ["f0001.jpg", "f0002.jpg", "f0003.jpg"]);
}

#[test]
fn a_capture_stopped_after_some_frames_exits_3_and_lists_every_frame_written() {
    let t = tempfile::tempdir().unwrap();
    let fr = frames();
    let plan = t.path().join("plan.csv");
    write_plan(&plan, &[(2.98, 1, None), (3.47, 1, None), (3.96, 1, None)]);

    // The second image of the sequence has another size: named, and the first frame kept.
    let s = init_session(t.path());
    let ds = s.join("module-1");
    let seqm = t.path().join("seqm");
    std::fs::create_dir_all(&seqm).unwrap();
    std::fs::copy(&fr[0].0, seqm.join("0001.png")).unwrap();
    let small = image::imageops::resize(
        &load_rgb(&fr[1].0),
        640,
        480,
        image::imageops::FilterType::Triangle,
    );
    small.save(seqm.join("0002.png")).unwrap();
    let seq = seqm.join("%04d.png").to_string_lossy().into_owned();
    let (code, out, err) = capture_plan(&ds, &seq, &plan, &[]);
    assert_eq!(code, 3, "{out}\n{err}");
    let bad = seqm.join("0002.png");
    assert!(
        err.contains(&format!(
            "error: {}: the frame is 640×480 px but the calibration",
            bad.display()
        )) && err.contains("is for 960×540 px"),
        "{err}"
    );
    assert!(
        err.contains("capture stopped after writing 1 frame into"),
        "{err}"
    );
    assert_eq!(manifest_frames(&ds), ["frames/f0001.png"]);
    assert_eq!(frame_files(&ds), ["f0001.png"]);
    let (code, out, err) = run(&["dataset", "check", ds.to_str().unwrap(), "--decode"]);
    assert_eq!(code, 0, "{out}\n{err}");

    // The sequence ends before the plan: the frames taken stay, the count said in words.
    let t2 = tempfile::tempdir().unwrap();
    let s = init_session(t2.path());
    let ds = s.join("module-1");
    let one = t2.path().join("one");
    std::fs::create_dir_all(&one).unwrap();
    std::fs::copy(&fr[0].0, one.join("0001.jpg")).unwrap();
    let seq = one.join("%04d.jpg").to_string_lossy().into_owned();
    let (code, out, err) = capture_plan(&ds, &seq, &plan, &[]);
    assert_eq!(code, 3, "{out}\n{err}");
    assert!(
        err.contains(&format!(
            "the source ended before {}:3 (after 1 capture)",
            plan.display()
        )),
        "{err}"
    );
    assert_eq!(manifest_frames(&ds), ["frames/f0001.jpg"]);
    assert_eq!(frame_files(&ds), ["f0001.jpg"]);
}

#[test]
fn init_names_the_list_that_disagrees_with_joints_and_writes_nothing() {
    let t = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &str); 4] = [
        (
            &["--joints", "3", "--length-mm", "6,7"],
            "invalid parameter --length-mm = 6,7: 2 values but --joints is 3",
        ),
        (
            &[
                "--joints",
                "2",
                "--length-mm",
                "6,7,8",
                "--colours",
                "red,green,blue",
            ],
            "invalid parameter --length-mm = 6,7,8: 3 values but --joints is 2",
        ),
        (
            &["--joints", "2", "--colours", "red,green,blue"],
            "invalid parameter --colours = red,green,blue: 3 values but --joints is 2",
        ),
        (
            &["--joints", "2", "--colours", "red"],
            "invalid parameter --colours = red: 1 value but --joints is 2",
        ),
    ];
    for (i, (args, needle)) in cases.iter().enumerate() {
        let dir = t.path().join(format!("s{i}"));
        let mut a = vec!["init", dir.to_str().unwrap()];
        a.extend_from_slice(args);
        let (code, out, err) = run(&a);
        assert_eq!(code, 1, "{a:?}: {out}\n{err}");
        assert!(err.contains(needle), "{a:?}: {err}");
        assert!(!dir.exists(), "{a:?} wrote {}", dir.display());
    }
    // Without --colours, the joints take the first of red, green, blue.
    let dir = t.path().join("ok");
    let (code, out, err) = run(&[
        "init",
        dir.to_str().unwrap(),
        "--joints",
        "2",
        "--length-mm",
        "6,7",
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    let rig = std::fs::read_to_string(dir.join("module-1/rig.toml")).unwrap();
    let colours: Vec<&str> = rig
        .lines()
        .filter_map(|l| l.strip_prefix("colour = \""))
        .map(|l| l.split('"').next().unwrap())
        .collect();
    assert_eq!(colours, ["red", "green"]);
}

#[test]
fn init_keeps_the_calibration_format_in_the_copied_file_name() {
    let t = tempfile::tempdir().unwrap();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/calib_fixtures/opencv-files");
    for (src, name, size) in [
        ("left.yml.gz", "camera.yml.gz", (640, 480)),
        ("left.xml", "camera.xml", (640, 480)),
        ("left.json", "camera.json", (640, 480)),
        ("fisheye-ros.yaml", "camera.yml", (1280, 960)),
    ] {
        let dir = t.path().join(src);
        let cal = fixtures.join(src);
        let (code, out, err) = run(&[
            "init",
            dir.to_str().unwrap(),
            "--calibration",
            cal.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{src}: {out}\n{err}");
        let ds = dir.join("module-1");
        assert_eq!(
            std::fs::read(ds.join(name)).unwrap(),
            std::fs::read(&cal).unwrap(),
            "{src}: copied byte for byte as {name}"
        );
        if name != "camera.yml" {
            assert!(!ds.join("camera.yml").exists(), "{src}");
        }
        let rig_path = ds.join("rig.toml");
        let (rig, problems) = tendon_bench::dataset::parse_rig(
            &rig_path,
            &std::fs::read_to_string(&rig_path).unwrap(),
        );
        assert!(problems.is_empty(), "{src}: {problems:?}");
        let rig = rig.unwrap();
        assert_eq!(rig.calibration, ds.join(name), "{src}");
        let cam = tendon_bench::camera::read_camera(&rig.calibration).unwrap();
        assert_eq!((cam.width_px, cam.height_px), size, "{src}");
        let readme = std::fs::read_to_string(dir.join("README.txt")).unwrap();
        assert!(
            readme.contains(&format!("--out {}", ds.join(name).display())),
            "{src}: {readme}"
        );
    }
}
