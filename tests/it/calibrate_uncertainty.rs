//! Projection uncertainty against the scatter of repeated calibrations on synthetic truth.
//!
//! One set of 12 poses (9 × 6, 25 mm board, 640 × 480 camera) is observed 60 times with fresh
//! Gaussian corner noise (σ 0.15 px) and calibrated each time. A point fixed by a pixel of the
//! true camera at 500 mm depth is carried into each view's board frame with the true poses and
//! back with each calibration's poses (averaged over the views, as mrcal does) and projected with
//! that calibration's intrinsics; the scatter of those projections (√λ_max of their sample
//! covariance) is the empirical 1σ. The predicted 1σ is the one `calibrate` reports
//! (`camera::uncertainty`), averaged over the repeats. Acceptance: the two agree within a factor
//! 1.5 at every test pixel (60 repeats: the sample σ itself scatters by about 1/√120 ≈ 9 %).
//! The covariance's standard deviations of fx, fy, cx, cy also equal OpenCV's
//! `stdDeviationsIntrinsics` once OpenCV's residual variance is corrected (within 2 %), which
//! checks the Jacobian and the Schur complement: OpenCV divides Σ‖r‖² over both coordinates by
//! (points − parameters) instead of (2·points − parameters), so its σ are √((2N − P)/(N − P))
//! ≈ √2 too large.

use crate::calib_fixtures;

use calib_fixtures::{corner_set, synthetic_camera, synthetic_poses};
use nalgebra::{Matrix2, Point2, Vector2, Vector3};
use tendon_bench::camera::uncertainty::{projection_covariances, worst_sigma};
use tendon_bench::camera::{calibrate, BoardGeometry, CalibrationOptions};

const REPEATS: usize = 60;
const DEPTH_MM: f64 = 500.0;
const SIGMA_PX: f64 = 0.15;
/// Predicted / empirical must lie in [1/1.5, 1.5].
const FACTOR: f64 = 1.5;

#[test]
fn predicted_uncertainty_matches_repeated_calibrations() {
    let truth = synthetic_camera();
    let board = BoardGeometry::new(9, 6, 25.0).unwrap();
    let poses = synthetic_poses(12);
    let opts = CalibrationOptions {
        holdout: false,
        gross: None,
        uncertainty_distance_mm: Some(DEPTH_MM),
        ..CalibrationOptions::new(board)
    };
    let pixels = [
        Point2::new(320.0, 240.0),
        Point2::new(200.0, 150.0),
        Point2::new(450.0, 330.0),
        Point2::new(150.0, 350.0),
        Point2::new(500.0, 120.0),
    ];
    // The fixed points: true rays at the working depth, in each true board frame.
    let in_boards: Vec<Vec<Vector3<f64>>> = pixels
        .iter()
        .map(|q| {
            let n = truth.pixel_to_normalized(*q).unwrap();
            let p = Vector3::new(n.x, n.y, 1.0) * DEPTH_MM;
            poses
                .iter()
                .map(|t| t.inverse_transform_vector(&(p - t.translation.vector)))
                .collect()
        })
        .collect();
    let mut projected: Vec<Vec<Vector2<f64>>> = vec![Vec::new(); pixels.len()];
    let mut predicted = vec![0.0; pixels.len()];
    let mut sd_checked = false;
    for r in 0..REPEATS {
        let set = corner_set(&truth, &board, &poses, SIGMA_PX, 1000 + r as u64);
        let cal = calibrate(&set, &opts).unwrap();
        let cov = cal.covariance.as_ref().expect("covariance");
        if !sd_checked {
            let n_pts = (cov.residuals / 2) as f64;
            let p = cov.parameters as f64;
            let correction = ((n_pts - p) / (2.0 * n_pts - p)).sqrt();
            for (name, ours, theirs) in [
                ("fx", cov.std_dev("fx").unwrap(), cal.std_devs.opencv[0]),
                ("fy", cov.std_dev("fy").unwrap(), cal.std_devs.opencv[1]),
                ("cx", cov.std_dev("cx").unwrap(), cal.std_devs.opencv[2]),
                ("cy", cov.std_dev("cy").unwrap(), cal.std_devs.opencv[3]),
            ] {
                assert!(
                    (ours / (theirs * correction) - 1.0).abs() < 0.02,
                    "σ({name}): ours {ours}, OpenCV {theirs} × {correction}"
                );
            }
            sd_checked = true;
        }
        let est: Vec<(Vector3<f64>, Vector3<f64>)> =
            cal.used.iter().map(|u| (u.rvec, u.tvec_mm)).collect();
        let covs = projection_covariances(&cal.camera, cov, &est, DEPTH_MM, &pixels).unwrap();
        for (k, c) in covs.iter().enumerate() {
            predicted[k] += worst_sigma(c.as_ref().unwrap()) / REPEATS as f64;
            // The fixed point through this calibration (mean over its views' poses).
            let mut p = Vector3::zeros();
            for (u, b) in cal.used.iter().zip(&in_boards[k]) {
                p += nalgebra::Rotation3::new(u.rvec) * b + u.tvec_mm;
            }
            p /= cal.used.len() as f64;
            let q = cal.camera.project_camera(p.into()).unwrap();
            projected[k].push(Vector2::new(q.x, q.y));
        }
    }
    let mut lines = Vec::new();
    let mut bad = Vec::new();
    for (k, q) in pixels.iter().enumerate() {
        let n = projected[k].len() as f64;
        let mean: Vector2<f64> = projected[k].iter().sum::<Vector2<f64>>() / n;
        let mut c = Matrix2::zeros();
        for p in &projected[k] {
            let d = p - mean;
            c += d * d.transpose();
        }
        c /= n - 1.0;
        let empirical = worst_sigma(&c);
        let ratio = predicted[k] / empirical;
        lines.push(format!(
            "pixel ({:.0}, {:.0}): predicted {:.4} px, scatter of {REPEATS} calibrations {:.4} px, ratio {ratio:.3}",
            q.x, q.y, predicted[k], empirical
        ));
        if !(1.0 / FACTOR..=FACTOR).contains(&ratio) {
            bad.push(k);
        }
    }
    eprintln!("{}", lines.join("\n"));
    assert!(bad.is_empty(), "{}", lines.join("\n"));
}
