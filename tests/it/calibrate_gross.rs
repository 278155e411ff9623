//! Gross errors on synthetic truth: a set of 12 views (exact projections of a 9 × 6, 25 mm
//! board through a known camera, Gaussian corner noise σ 0.1 px) calibrates with every view and
//! corner kept; with one board flipped (its corner order mirrored, as a board seen from behind
//! or a detector order flip gives) and one corner moved 2.9 px (a glare spot), exactly that view
//! and that corner are left out and named, and the camera is still recovered.

use crate::calib_fixtures;

use calib_fixtures::{corner_set, synthetic_camera, synthetic_poses};
use nalgebra::Vector2;
use tendon_bench::camera::calibrate::{DropReason, HoldOut};
use tendon_bench::camera::{calibrate, BoardGeometry, CalibrationOptions};

/// fx, fy within 0.5 %, cx, cy within 2 px of the truth (12 views, σ 0.1 px).
fn assert_recovers(c: &tendon_bench::camera::CameraModel) {
    let t = synthetic_camera();
    assert!((c.fx_px / t.fx_px - 1.0).abs() < 0.005, "fx {}", c.fx_px);
    assert!((c.fy_px / t.fy_px - 1.0).abs() < 0.005, "fy {}", c.fy_px);
    assert!((c.cx_px - t.cx_px).abs() < 2.0, "cx {}", c.cx_px);
    assert!((c.cy_px - t.cy_px).abs() < 2.0, "cy {}", c.cy_px);
}

#[test]
fn flipped_board_and_glare_corner_are_named_and_nothing_else() {
    let board = BoardGeometry::new(9, 6, 25.0).unwrap();
    let poses = synthetic_poses(12);
    let clean = corner_set(&synthetic_camera(), &board, &poses, 0.1, 7);
    let opts = CalibrationOptions {
        holdout: false,
        ..CalibrationOptions::new(board)
    };
    let cal = calibrate(&clean, &opts).unwrap();
    assert!(cal.dropped.is_empty(), "{:?}", cal.dropped);
    assert!(
        cal.rejected_corners.is_empty(),
        "{:?}",
        cal.rejected_corners
    );
    assert_eq!(cal.used.len(), 12);
    assert_recovers(&cal.camera);
    assert!(
        cal.summary_line()
            .ends_with("; every view and point kept, none flagged"),
        "{}",
        cal.summary_line()
    );

    let mut bad = clean.clone();
    // View 4: corner order mirrored (each row reversed).
    let v = &mut bad.views[4];
    let rows: Vec<Vec<_>> = v.corners_px.chunks(9).map(|r| r.to_vec()).collect();
    v.corners_px = rows.into_iter().flat_map(|r| r.into_iter().rev()).collect();
    // View 7, corner 20: on a glare spot, 2.9 px off.
    bad.views[7].corners_px[20] += Vector2::new(2.5, -1.47);
    let cal = calibrate(&bad, &opts).unwrap();
    assert_eq!(cal.dropped.len(), 1, "{:?}", cal.dropped);
    let d = &cal.dropped[0];
    assert_eq!((d.view, d.reason.clone()), (4, DropReason::SeenFromBehind));
    assert!(d.describe().contains("v04.png") && d.describe().contains("seen from behind"));
    assert_eq!(cal.rejected_corners.len(), 1, "{:?}", cal.rejected_corners);
    let r = &cal.rejected_corners[0];
    assert_eq!((r.view, r.index), (7, 20));
    assert!(
        r.residual_px > 2.0 && r.residual_px > r.threshold_px,
        "{r:?}"
    );
    assert_eq!(cal.used.len(), 11);
    assert_recovers(&cal.camera);
    let line = cal.summary_line();
    assert!(
        line.contains("dropped v04.png (gross error: board seen from behind")
            && line.contains("1 gross corner(s) left out")
            && line.contains("1 in v07.png"),
        "{line}"
    );

    // A view whose corners are mis-ordered (rows 1 and 2 swapped) is structured, not noise.
    let mut shuffled = clean.clone();
    let v = &mut shuffled.views[2];
    for c in 0..9 {
        v.corners_px.swap(9 + c, 18 + c);
    }
    let cal = calibrate(&shuffled, &opts).unwrap();
    assert_eq!(cal.dropped.len(), 1, "{:?}", cal.dropped);
    assert_eq!(cal.dropped[0].view, 2);
    assert!(
        matches!(cal.dropped[0].reason, DropReason::Structured { .. }),
        "{:?}",
        cal.dropped[0]
    );
    assert!(
        cal.rejected_corners.is_empty(),
        "{:?}",
        cal.rejected_corners
    );
    assert_recovers(&cal.camera);
    assert!(matches!(cal.holdout, HoldOut::Skipped(_)));
}

/// `--distortion fisheye`: corners projected through a fisheye camera (OpenCV's model,
/// tendon-bench's own projection, which equals `fisheye::projectPoints` to 1e-6 px) are
/// calibrated by `cv::fisheye::calibrate` back to the camera: fx, fy within 0.5 %, cx, cy
/// within 2 px, k₁ within 0.01 (σ 0.1 px noise, 12 views); the standard deviations come from
/// tendon-bench's covariance (fisheye::calibrate returns none).
#[test]
fn fisheye_calibration_recovers_a_fisheye_camera() {
    use tendon_bench::camera::{CameraModel, Distortion, LensModel};
    let cam = CameraModel {
        fx_px: 300.0,
        fy_px: 300.5,
        cx_px: 318.0,
        cy_px: 243.0,
        skew_px: 0.0,
        distortion: Distortion::fisheye([0.05, -0.012, 0.004, -0.0008]),
        width_px: 640,
        height_px: 480,
    };
    let board = BoardGeometry::new(9, 6, 25.0).unwrap();
    let poses: Vec<_> = synthetic_poses(12)
        .into_iter()
        .map(|mut p| {
            p.translation.vector *= 0.55;
            p
        })
        .collect();
    // tendon-bench's fisheye projection against OpenCV's.
    let obj = board.object_points_mm();
    let rvec = poses[3].rotation.scaled_axis();
    let tvec = poses[3].translation.vector;
    let theirs = tendon_bench::cv::project_points_jacobian(&cam, &obj, &rvec, &tvec).unwrap();
    for (p, q) in obj.iter().zip(&theirs.points_px) {
        let ours = cam.project(&poses[3], *p).unwrap();
        assert!((ours - q).norm() < 1e-6, "{ours:?} vs {q:?}");
    }
    let set = corner_set(&cam, &board, &poses, 0.1, 3);
    let opts = CalibrationOptions {
        lens: LensModel::Fisheye,
        holdout: false,
        ..CalibrationOptions::new(board)
    };
    let cal = calibrate(&set, &opts).unwrap();
    let c = &cal.camera;
    assert!(c.distortion.is_fisheye());
    assert!((c.fx_px / cam.fx_px - 1.0).abs() < 0.005, "fx {}", c.fx_px);
    assert!((c.fy_px / cam.fy_px - 1.0).abs() < 0.005, "fy {}", c.fy_px);
    assert!(
        (c.cx_px - cam.cx_px).abs() < 2.0 && (c.cy_px - cam.cy_px).abs() < 2.0,
        "{c:?}"
    );
    assert!(
        (c.distortion.k1 - 0.05).abs() < 0.01,
        "k1 {}",
        c.distortion.k1
    );
    assert!(cal.dropped.is_empty() && cal.rejected_corners.is_empty());
    assert!(
        cal.std_devs.fx_px > 0.0 && cal.std_devs.fx_px < 1.0,
        "{:?}",
        cal.std_devs
    );
    assert!(cal.rms_px < 0.15, "rms {}", cal.rms_px);
}
