//! `tendon-bench calibrate` on OpenCV's own sample photos (calib/opencv-left, 13 views, 9 × 6,
//! 25 mm), against OpenCV's published numbers, and file compatibility with OpenCV's FileStorage.

use crate::util;

use opencv::core::{FileStorage, FileStorage_READ};
use opencv::prelude::*;
use std::path::{Path, PathBuf};
use tendon_bench::camera::read_calibration;
use util::run;

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/opencv-left")
}

/// OpenCV's test recipe (modules/calib3d/misc/python/test/test_calibration.py: classic
/// detector, cornerSubPix 11 × 11, criteria 30 / 0.1, flags 0) reproduces OpenCV's result:
/// RMS 0.19633 ± 0.01 px (OpenCV's own tolerance) and fx, fy, cx, cy each within 1 px of
/// 532.81, 532.93, 342.50, 233.89. Camera matrix only: k₃ is poorly determined (σ ≈ 0.13).
/// The written file is then read back by OpenCV's own FileStorage (through the bindings).
#[test]
fn opencv_test_recipe_reproduces_opencv_and_opencv_reads_our_file() {
    let out = tempfile::tempdir().unwrap();
    let yml = out.path().join("left.yml");
    let (code, stdout, err) = run(&[
        "calibrate",
        sample().to_str().unwrap(),
        "--board",
        "9x6",
        "--square-mm",
        "25",
        "--detector",
        "classic",
        "--subpix-window",
        "5",
        "--no-reject",
        "--ros",
        "--out",
        yml.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}\n{err}");
    let f = read_calibration(&yml).unwrap();
    let c = f.camera;
    let rms = f.rms_px.unwrap();
    assert!(
        (rms - 0.1963).abs() <= 0.01,
        "RMS {rms} px vs OpenCV 0.1963 ± 0.01"
    );
    for (name, got, want) in [
        ("fx", c.fx_px, 532.81),
        ("fy", c.fy_px, 532.93),
        ("cx", c.cx_px, 342.50),
        ("cy", c.cy_px, 233.89),
    ] {
        assert!(
            (got - want).abs() <= 1.0,
            "{name} = {got} px, OpenCV {want} ± 1 px"
        );
    }
    assert_eq!(f.per_view_rms_px.len(), 13);
    assert!(
        stdout.contains("## Hold-out check")
            && stdout.contains("Inside the observed region")
            && stdout.contains("Verdict: **the halves agree**"),
        "{stdout}"
    );

    // OpenCV's FileStorage reads what we wrote, value for value.
    let fs = FileStorage::new(yml.to_str().unwrap(), FileStorage_READ, "").unwrap();
    assert!(fs.is_opened().unwrap());
    let k = fs.get_node("camera_matrix").unwrap().mat().unwrap();
    assert_eq!((k.rows(), k.cols()), (3, 3));
    assert_eq!(*k.at_2d::<f64>(0, 0).unwrap(), c.fx_px);
    assert_eq!(*k.at_2d::<f64>(1, 1).unwrap(), c.fy_px);
    assert_eq!(*k.at_2d::<f64>(0, 2).unwrap(), c.cx_px);
    assert_eq!(*k.at_2d::<f64>(1, 2).unwrap(), c.cy_px);
    let d = fs
        .get_node("distortion_coefficients")
        .unwrap()
        .mat()
        .unwrap();
    let theirs: Vec<f64> = (0..5).map(|i| *d.at::<f64>(i).unwrap()).collect();
    assert_eq!(theirs, c.distortion.to_opencv());
    assert_eq!(fs.get_node("image_width").unwrap().to_i32().unwrap(), 640);
    assert_eq!(fs.get_node("image_height").unwrap().to_i32().unwrap(), 480);
    assert_eq!(fs.get_node("board_width").unwrap().to_i32().unwrap(), 9);
    assert_eq!(
        fs.get_node("avg_reprojection_error")
            .unwrap()
            .real()
            .unwrap(),
        rms
    );
    let names = fs.get_node("view_names").unwrap();
    assert_eq!(names.size().unwrap(), 13);
    assert_eq!(names.at(0).unwrap().string().unwrap(), "left01.jpg");
    let ext = fs.get_node("extrinsic_parameters").unwrap().mat().unwrap();
    assert_eq!((ext.rows(), ext.cols()), (13, 6));

    // The ROS camera_info file carries the same camera.
    let ros = read_calibration(&out.path().join("left.camera_info.yaml")).unwrap();
    assert_eq!(ros.camera, c);
    for s in [
        "left.report.md",
        "left.views.csv",
        "left.per-view.svg",
        "left.coverage.svg",
    ] {
        assert!(out.path().join(s).is_file(), "{s} written");
    }
    let svg = std::fs::read_to_string(out.path().join("left.per-view.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("left01.jpg"));
    // The pictures folder (written through the output guard, so journaled): the residuals of
    // every view together, one picture per view, and the uncertainty map.
    let plots = out.path().join("left.plots");
    for n in ["residuals.svg", "uncertainty.svg"] {
        assert!(plots.join(n).is_file(), "{n} written");
    }
    for v in f.view_names.iter() {
        let n = format!("residuals-{}.svg", v.trim_end_matches(".jpg"));
        let svg = std::fs::read_to_string(plots.join(&n)).unwrap_or_else(|e| panic!("{n}: {e}"));
        assert!(svg.starts_with("<svg") && svg.contains(v.as_str()), "{n}");
    }
    let journal = std::fs::read_to_string(plots.join(".tendon-bench-files")).unwrap();
    assert!(journal.contains("residuals-left14.svg") && journal.contains("uncertainty.svg"));
    assert!(
        err.contains("calibrated: RMS") && err.contains("every view and point kept"),
        "{err}"
    );
}

/// `left_intrinsics.yml` (OpenCV's calibration sample output beside the photos) is read as
/// OpenCV's FileStorage reads it, and carries the published values.
#[test]
fn left_intrinsics_yml_is_read_like_opencv_reads_it() {
    let p = sample().join("left_intrinsics.yml");
    let f = read_calibration(&p).unwrap();
    let c = f.camera;
    // SOURCE.txt: fx = fy = 535.9157, cx = 342.2832, cy = 235.5708, RMS 0.39259, flags 2.
    assert!((c.fx_px - 535.9157).abs() < 1e-4 && c.fx_px == c.fy_px);
    assert!((c.cx_px - 342.2832).abs() < 1e-4 && (c.cy_px - 235.5708).abs() < 1e-4);
    assert!((f.rms_px.unwrap() - 0.39259).abs() < 1e-5);
    assert_eq!(
        (f.board, f.flags, (c.width_px, c.height_px)),
        (Some((9, 6)), Some(2), (640, 480))
    );
    assert_eq!(f.per_view_rms_px.len(), 13);
    assert_eq!(f.extrinsics.len(), 13);
    let fs = FileStorage::new(p.to_str().unwrap(), FileStorage_READ, "").unwrap();
    let k = fs.get_node("camera_matrix").unwrap().mat().unwrap();
    let d = fs
        .get_node("distortion_coefficients")
        .unwrap()
        .mat()
        .unwrap();
    assert_eq!(
        c.k().transpose().as_slice(),
        (0..9)
            .map(|i| *k.at::<f64>(i).unwrap())
            .collect::<Vec<_>>()
            .as_slice()
    );
    assert_eq!(
        c.distortion.to_opencv(),
        (0..5).map(|i| *d.at::<f64>(i).unwrap()).collect::<Vec<_>>()
    );
    let pv = fs
        .get_node("per_view_reprojection_errors")
        .unwrap()
        .mat()
        .unwrap();
    // Stored as dt: f (float32) by OpenCV; ours are the same decimals as f64.
    for i in 0..13 {
        assert!((f.per_view_rms_px[i] - *pv.at::<f32>(i as i32).unwrap() as f64).abs() < 1e-7);
    }
    // The other sample file (a plain image list) is not a calibration: named key missing.
    let e = read_calibration(&sample().join("calibration.yml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("calibration.yml") && e.contains("key 'camera_matrix': missing"),
        "{e}"
    );
}

/// Calibration files written by cv2.FileStorage (scripts/opencv_reference_sets.py) as XML,
/// JSON, gzip-compressed YAML and YAML with base64 matrices are read, value for value; `--out`
/// with .xml / .json / .yml.gz writes those formats (read back by OpenCV's own FileStorage, the
/// code cv2 runs), and an extension FileStorage cannot write is refused before any work.
#[test]
fn opencv_file_formats_are_read_and_written() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/calib_fixtures/opencv-files");
    for name in ["left.xml", "left.json", "left.yml.gz", "left-base64.yml"] {
        let f = read_calibration(&dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let c = f.camera;
        assert_eq!(
            (c.fx_px, c.fy_px, c.cx_px, c.cy_px),
            (532.81, 532.93, 342.5, 233.89),
            "{name}"
        );
        assert_eq!(
            c.distortion.to_opencv(),
            vec![-0.281326, 0.029113, 0.00121234, -0.000140825, 0.154866],
            "{name}"
        );
        assert_eq!((c.width_px, c.height_px), (640, 480), "{name}");
        assert_eq!(f.rms_px, Some(0.196334638034), "{name}");
    }
    let out = tempfile::tempdir().unwrap();
    for name in ["left.xml", "left.json", "left.yml.gz"] {
        let p = out.path().join(name);
        let (code, _, err) = run(&[
            "calibrate",
            sample().to_str().unwrap(),
            "--board",
            "9x6",
            "--square-mm",
            "25",
            "--no-holdout",
            "--force",
            "--out",
            p.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{name}: {err}");
        let bytes = std::fs::read(&p).unwrap();
        match name {
            "left.xml" => assert!(bytes.starts_with(b"<?xml"), "{name}"),
            "left.json" => assert!(bytes.starts_with(b"{"), "{name}"),
            _ => assert!(bytes.starts_with(&[0x1f, 0x8b]), "{name} is gzip"),
        }
        let ours = read_calibration(&p).unwrap();
        let fs = FileStorage::new(p.to_str().unwrap(), FileStorage_READ, "").unwrap();
        let k = fs.get_node("camera_matrix").unwrap().mat().unwrap();
        assert_eq!(*k.at_2d::<f64>(0, 0).unwrap(), ours.camera.fx_px, "{name}");
        assert_eq!(*k.at_2d::<f64>(1, 2).unwrap(), ours.camera.cy_px, "{name}");
        assert_eq!(fs.get_node("image_width").unwrap().to_i32().unwrap(), 640);
        assert!(
            (ours.camera.fx_px - 532.81).abs() < 1.0,
            "{name}: fx {}",
            ours.camera.fx_px
        );
        assert!(out
            .path()
            .join(format!("{}.report.md", name.split('.').next().unwrap()))
            .is_file());
    }
    let (code, _, err) = run(&[
        "calibrate",
        sample().to_str().unwrap(),
        "--board",
        "9x6",
        "--square-mm",
        "25",
        "--out",
        out.path().join("left.txt").to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(
        err.contains("left.txt: OpenCV's FileStorage writes .yml, .yaml, .xml and .json files"),
        "{err}"
    );
}

/// The default recipe (findChessboardCornersSB, cornerSubPix with the automatic window, the
/// gross-error rules on) keeps all 13 views and agrees with OpenCV-Python's calibration over all
/// views with the same detector (calib/reference/opencv-reference.json, `opencv_left`, written
/// by scripts/opencv_reference_sets.py): fx within 1.5 %, cx and cy within 4 px (the
/// acceptance bound for every real chessboard set); measured equal to 0.001 px (fx 532.809, cx
/// 342.501, cy 233.839 on both sides), so the same views and corners went in.
#[test]
fn default_recipe_keeps_every_view_and_matches_opencv_python() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/reference/opencv-reference.json");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    let r = &r["opencv_left"];
    let want_views: Vec<&str> = r["views"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let out = tempfile::tempdir().unwrap();
    let yml = out.path().join("left.yml");
    let (code, _, err) = run(&[
        "calibrate",
        sample().to_str().unwrap(),
        "--board",
        "9x6",
        "--square-mm",
        "25",
        "--no-holdout",
        "--out",
        yml.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        !err.contains("dropped") && !err.contains("left out"),
        "{err}"
    );
    let f = read_calibration(&yml).unwrap();
    assert_eq!(f.view_names, want_views, "every view kept");
    let c = f.camera;
    let g = |k: &str| r[k].as_f64().unwrap();
    let msg = format!(
        "fx {:.3} cx {:.3} cy {:.3} RMS {:.4} vs OpenCV-Python fx {:.3} cx {:.3} cy {:.3} RMS {:.4}",
        c.fx_px,
        c.cx_px,
        c.cy_px,
        f.rms_px.unwrap(),
        g("fx"),
        g("cx"),
        g("cy"),
        g("rms_px")
    );
    eprintln!("{msg}");
    assert!((c.fx_px / g("fx") - 1.0).abs() <= 0.015, "{msg}");
    assert!((c.cx_px - g("cx")).abs() <= 4.0, "{msg}");
    assert!((c.cy_px - g("cy")).abs() <= 4.0, "{msg}");
}

/// A fixed cornerSubPix window wider than the corner spacing is refused, naming the parameter,
/// its value and the views (15: 31 px window, spacing 22–37 px; it gave fx 2.7σ off under a
/// better-looking RMS); wider than half the spacing is a warning and exit 3 (6: 13 px window
/// against left02, left07 and left13, 22–26 px).
#[test]
fn subpix_window_wider_than_the_spacing_is_refused_or_flagged() {
    let out = tempfile::tempdir().unwrap();
    let args = |h: &'static str, yml: &Path| -> Vec<String> {
        [
            "calibrate",
            sample().to_str().unwrap(),
            "--board",
            "9x6",
            "--square-mm",
            "25",
            "--no-holdout",
            "--subpix-window-px",
            h,
            "--out",
            yml.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec()
    };
    let yml = out.path().join("h15.yml");
    let a = args("15", &yml);
    let (code, _, err) = run(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("invalid parameter subpix_window = 15: the 31 × 31 px cornerSubPix window is wider than the corner spacing in 6 of 13 views")
            && err.contains("left02.jpg")
            && err.contains("at most --subpix-window-px 5"),
        "{err}"
    );
    assert!(!yml.exists());
    let yml = out.path().join("h6.yml");
    let a = args("6", &yml);
    let (code, _, err) = run(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("warning: --subpix-window-px 6: the 13 × 13 px cornerSubPix window is wider than half the corner spacing in 3 of 13 views (left02.jpg")
            && err.contains("left07.jpg")
            && err.contains("left13.jpg"),
        "{err}"
    );
}

/// The intrinsics do not depend on the unit of `--square-mm`: the same detections calibrated
/// with squares of 2.5, 25 and 25000 (and 1e-5) give the reference result (fx 532.809, cx
/// 342.501 within 0.001 px of OpenCV-Python's, RMS 0.1961 within 1e-4) and agree with each other
/// to 1e-9 px, while the translations scale with the square (relative 1e-12). (Before, 25000
/// gave fx 538.555, cx 329.257 and 1e-5 an RMS of 0.46–0.77 px.)
#[test]
fn intrinsics_do_not_depend_on_the_square_unit() {
    use tendon_bench::camera::{calibrate, detect_folder, BoardGeometry, CalibrationOptions};
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/reference/opencv-reference.json");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    let g = |k: &str| r["opencv_left"][k].as_f64().unwrap();
    let opts = |square: f64| CalibrationOptions {
        holdout: false,
        ..CalibrationOptions::new(BoardGeometry::new(9, 6, square).unwrap())
    };
    let set = detect_folder(&sample(), &opts(25.0)).unwrap();
    let base = calibrate(&set, &opts(25.0)).unwrap();
    let k = &base.camera;
    assert!((k.fx_px - g("fx")).abs() < 1e-3 && (k.cx_px - g("cx")).abs() < 1e-3);
    assert!((base.rms_px - g("rms_px")).abs() < 1e-4, "{}", base.rms_px);
    for square in [2.5, 25000.0, 1e-5] {
        let c = calibrate(&set, &opts(square)).unwrap();
        let m = &c.camera;
        for (name, a, b) in [
            ("fx", m.fx_px, k.fx_px),
            ("fy", m.fy_px, k.fy_px),
            ("cx", m.cx_px, k.cx_px),
            ("cy", m.cy_px, k.cy_px),
            ("rms", c.rms_px, base.rms_px),
        ] {
            assert!((a - b).abs() <= 1e-9, "square {square}: {name} {a} vs {b}");
        }
        for (u, v) in c.used.iter().zip(&base.used) {
            let want = v.tvec_mm * (square / 25.0);
            assert!(
                (u.tvec_mm - want).norm() <= 1e-12 * want.norm(),
                "square {square}: {}",
                u.name
            );
        }
    }
}
