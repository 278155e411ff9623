//! Circle grids and ChArUco boards on real photos (calib/opencv-charuco-5x7,
//! calib/opencv-extra-circles, calib/opencv-extra-acircles; see their SOURCE.txt), against
//! OpenCV-Python's own detection and calibration with the same detector
//! (calib/reference/opencv-reference.json, written by scripts/opencv_reference_sets.py with
//! Debian's python3-opencv 4.6.0) and against OpenCV's published ChArUco calibration.
//!
//! Tolerances (from the acceptance of the calibration work): fx within 1.5 %, cx and cy within
//! 4 px; circle centres equal to OpenCV's (1e-3 px: both are OpenCV's float32 output).

use crate::util;

use std::path::{Path, PathBuf};
use tendon_bench::camera::calibrate::{detect_paths, Target, ViewStatus};
use tendon_bench::camera::{read_calibration, BoardGeometry, CalibrationOptions};
use util::run;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn reference() -> serde_json::Value {
    let p = root().join("calib/reference/opencv-reference.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

/// fx within 1.5 %, cx, cy within 4 px of `want` (a reference's fx, cx, cy).
fn close(what: &str, got: &tendon_bench::camera::CameraModel, fx: f64, cx: f64, cy: f64) {
    let msg = format!(
        "{what}: fx {:.2} cx {:.2} cy {:.2} vs fx {fx:.2} cx {cx:.2} cy {cy:.2}",
        got.fx_px, got.cx_px, got.cy_px
    );
    assert!((got.fx_px / fx - 1.0).abs() <= 0.015, "{msg}");
    assert!((got.cx_px - cx).abs() <= 4.0, "{msg}");
    assert!((got.cy_px - cy).abs() <= 4.0, "{msg}");
    eprintln!("{msg}");
}

/// Copies the named photos into a fresh folder.
fn subset(dir: &Path, names: &[&str], to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for n in names {
        std::fs::copy(dir.join(n), to.join(n)).unwrap();
    }
}

fn calibrate_cli(dir: &Path, out: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut a = vec![
        "calibrate",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    let r = run(&a);
    assert!(r.0 == 0 || r.0 == 3, "{}\n{}", r.1, r.2);
    r
}

const CHARUCO: [&str; 10] = [
    "--pattern",
    "charuco",
    "--board",
    "5x7",
    "--square-mm",
    "40",
    "--marker-mm",
    "20",
    "--dictionary",
    "DICT_6X6_250",
];

#[test]
fn charuco_matches_opencv_and_its_published_calibration() {
    let r = reference();
    let c = &r["charuco_5x7"];
    let data = root().join("calib/opencv-charuco-5x7");
    // Detection equals OpenCV-Python's, the occluded view included (partial: 16 of 24 corners).
    let board = BoardGeometry::new(4, 6, 40.0).unwrap();
    let opts = CalibrationOptions {
        target: Target::Charuco {
            marker_mm: 20.0,
            dictionary: 10,
        },
        ..CalibrationOptions::new(board)
    };
    let mut names: Vec<&str> = c["detections"]
        .as_object()
        .unwrap()
        .keys()
        .map(|s| s.as_str())
        .collect();
    names.sort();
    let paths: Vec<PathBuf> = names.iter().map(|n| data.join(n)).collect();
    let set = detect_paths(&paths, &opts);
    for (v, n) in set.views.iter().zip(&names) {
        let d = &c["detections"][*n];
        let ids: Vec<usize> = d["ids"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| i.as_u64().unwrap() as usize)
            .collect();
        assert_eq!(v.status, ViewStatus::Ok, "{n}");
        assert_eq!(v.ids, ids, "{n}");
        for (p, q) in v.corners_px.iter().zip(d["corners_px"].as_array().unwrap()) {
            assert!(
                (p.x - f(&q[0])).abs() < 1e-3 && (p.y - f(&q[1])).abs() < 1e-3,
                "{n}"
            );
        }
    }
    assert_eq!(set.views[0].ids.len(), 16, "the occluded view is partial");

    // All five views against OpenCV-Python's calibrateCameraCharuco over the same five.
    let tmp = tempfile::tempdir().unwrap();
    let (_, stdout, err) = calibrate_cli(&data, &tmp.path().join("all.yml"), &CHARUCO);
    let all = read_calibration(&tmp.path().join("all.yml")).unwrap();
    let a = &c["all_views"];
    close(
        "5 views vs OpenCV-Python",
        &all.camera,
        f(&a["fx"]),
        f(&a["cx"]),
        f(&a["cy"]),
    );
    assert_eq!(all.view_names.len(), 5, "{stdout}\n{err}");
    assert!(
        (all.rms_px.unwrap() - f(&a["rms_px"])).abs() < 0.05,
        "{stdout}"
    );

    // img_00..img_03 against OpenCV's published calibration of them and OpenCV-Python's.
    let four = tmp.path().join("four");
    subset(
        &data,
        &["img_00.jpg", "img_01.jpg", "img_02.jpg", "img_03.jpg"],
        &four,
    );
    calibrate_cli(&four, &tmp.path().join("four.yml"), &CHARUCO);
    let got = read_calibration(&tmp.path().join("four.yml"))
        .unwrap()
        .camera;
    close(
        "4 views vs published tutorial_camera_charuco.yml",
        &got,
        452.5107,
        317.7030,
        277.7516,
    );
    let p = &c["published_views"];
    close(
        "4 views vs OpenCV-Python",
        &got,
        f(&p["fx"]),
        f(&p["cx"]),
        f(&p["cy"]),
    );
}

#[test]
fn circle_grids_are_found_where_opencv_finds_them_with_its_centres() {
    let r = reference();
    let grids = r["circle_grids"].as_object().unwrap();
    let mut checked = 0;
    for (name, g) in grids {
        let folder = if g["symmetric"].as_bool().unwrap() {
            "calib/opencv-extra-circles"
        } else {
            "calib/opencv-extra-acircles"
        };
        let pat = g["pattern"].as_array().unwrap();
        let (cols, rows) = (
            pat[0].as_u64().unwrap() as u32,
            pat[1].as_u64().unwrap() as u32,
        );
        let opts = CalibrationOptions {
            target: if g["symmetric"].as_bool().unwrap() {
                Target::Circles
            } else {
                Target::AsymmetricCircles
            },
            ..CalibrationOptions::new(BoardGeometry::new(cols, rows, 1.0).unwrap())
        };
        let set = detect_paths(&[root().join(folder).join(name)], &opts);
        let v = &set.views[0];
        assert_eq!(
            v.status == ViewStatus::Ok,
            g["found"].as_bool().unwrap(),
            "{name}"
        );
        let want = g["centres_px"].as_array().unwrap();
        assert_eq!(v.corners_px.len(), want.len(), "{name}");
        for (p, q) in v.corners_px.iter().zip(want) {
            assert!(
                (p.x - f(&q[0])).abs() < 1e-3 && (p.y - f(&q[1])).abs() < 1e-3,
                "{name}: {p:?} vs {q:?}"
            );
        }
        checked += 1;
    }
    assert_eq!(checked, 23, "14 symmetric and 9 asymmetric photos");
}

#[test]
fn asymmetric_circle_views_calibrate_like_opencv() {
    let r = reference();
    let a = &r["acircles_7x13_calibration"];
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("ac");
    subset(
        &root().join("calib/opencv-extra-acircles"),
        &["acircles1.png", "acircles2.png", "acircles3.png"],
        &dir,
    );
    let (_, stdout, err) = calibrate_cli(
        &dir,
        &tmp.path().join("ac.yml"),
        &[
            "--pattern",
            "acircles",
            "--board",
            "7x13",
            "--square-mm",
            "1",
        ],
    );
    let got = read_calibration(&tmp.path().join("ac.yml")).unwrap();
    close(
        "acircles 7x13 vs OpenCV-Python",
        &got.camera,
        f(&a["fx"]),
        f(&a["cx"]),
        f(&a["cy"]),
    );
    assert_eq!(got.view_names.len(), 3, "{stdout}\n{err}");
}

/// A ChArUco `--board` that is not the photographed 5x7 is refused, nothing written: 4x6 (the
/// inner corners counted) by the marker ids beyond its 12 markers, 7x5 (transposed) and 6x8
/// by an RMS far above the plausible 2 px; the hint says that `--board` counts squares.
#[test]
fn wrong_charuco_board_is_refused_with_a_hint() {
    let data = root().join("calib/opencv-charuco-5x7");
    let tmp = tempfile::tempdir().unwrap();
    for (board, needle) in [
        ("4x6", "holds 12 markers, ids 0–11"),
        ("7x5", "calibration refused: RMS reprojection error"),
        ("6x8", "calibration refused: RMS reprojection error"),
    ] {
        let mut a = CHARUCO;
        a[3] = board;
        let out = tmp.path().join(format!("{board}.yml"));
        let mut args = vec![
            "calibrate",
            data.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(&a);
        let (code, _, err) = run(&args);
        assert_eq!(code, 1, "{board}: {err}");
        assert!(
            err.contains(needle) && err.contains("counts squares (OpenCV's sample board is 5x7)"),
            "{board}: {err}"
        );
        assert!(!out.exists(), "{board}: no calibration written");
    }
}

/// The gross-error rule's view share is of the view's detected points: a view whose corners
/// are left out round by round is dropped once more than half of its 49 are gone (circles4.png
/// was kept with 28 of 49 left out), and every kept view keeps at least half its points. The
/// dropped views' corners are not also listed as left-out corners of kept views.
#[test]
fn a_view_with_most_of_its_points_gross_over_the_rounds_is_dropped() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("c.yml");
    let (_, _, err) = calibrate_cli(
        &root().join("calib/opencv-extra-circles"),
        &out,
        &[
            "--pattern",
            "circles",
            "--board",
            "7x7",
            "--square-mm",
            "10",
        ],
    );
    let summary = err.lines().find(|l| l.starts_with("calibrated:")).unwrap();
    assert!(
        summary
            .contains("circles4.png (gross error: 26 of its 49 points gross (3 off by more than")
            && summary.contains("23 left out in earlier rounds)"),
        "{summary}"
    );
    assert!(
        !summary.contains("in circles4.png") && !summary.contains("in circles5.png"),
        "{summary}"
    );
    let csv = std::fs::read_to_string(tmp.path().join("c.views.csv")).unwrap();
    let (h, rows) = util::csv_rows(&csv);
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let mut kept = 0;
    for r in rows.iter().filter(|r| r[col("kept")] == "yes") {
        let used: f64 = r[col("points_used")].parse().unwrap();
        assert!(used >= 24.5, "{}: {used} of 49 points used", r[col("view")]);
        kept += 1;
    }
    assert_eq!(kept, 11, "{csv}");
}
