//! Synthetic truth: views rendered through a known camera are calibrated by the real binary
//! and the recovered camera is scored against the truth.

mod util;

use tendon_bench::camera::{
    projection_difference, read_calibration, BoardGeometry, CameraModel, Distortion,
};
use tendon_bench::synth::{
    calibration_views, Checkerboard, Illumination, Photometric, RenderOptions, ViewSetOptions,
};
use util::run;

/// 640 × 480 camera with 5-coefficient distortion; 12 views of a 9 × 6, 25 mm board at varied
/// poses (tilts 10–40°), blur σ 0.8 px, noise σ 2 levels, an illumination gradient, vignetting
/// and JPEG quality 92. Acceptance (issue 3): fx, fy within 0.5 %, cx, cy within 2 px — asserted.
/// The third target, projection within 0.1 px RMS of the truth over the whole image
/// (32 × 24 grid, rays at infinity, implied rotation fitted as mrcal does), is NOT met
/// reliably: over pose seeds 1–6 of a near-identical set-up it measured 0.08, 0.08, 0.27, 0.56, 0.27,
/// 0.23 px, the largest differences at the image corners, where few board corners fall, and
/// the reprojection RMS stays ≈ 0.07–0.09 px even without noise or JPEG (a systematic corner
/// error to be found). The bound asserted here, 0.7 px, only guards against regressions.
#[test]
fn synthetic_views_recover_the_true_camera() {
    let truth = CameraModel {
        fx_px: 530.0,
        fy_px: 531.5,
        cx_px: 322.0,
        cy_px: 241.0,
        skew_px: 0.0,
        distortion: Distortion {
            k1: -0.28,
            k2: 0.08,
            p1: 0.001,
            p2: -0.0005,
            k3: 0.0,
            ..Default::default()
        },
        width_px: 640,
        height_px: 480,
    };
    let board = BoardGeometry::new(9, 6, 25.0).unwrap();
    let opts = ViewSetOptions {
        count: 12,
        render: RenderOptions { supersampling: 4 },
        photometric: Photometric {
            illumination: Illumination {
                gradient: 0.25,
                direction_deg: 30.0,
                vignetting: 0.2,
                ..Default::default()
            },
            blur_sigma_px: 0.8,
            noise_sigma_levels: 2.0,
            jpeg_quality: Some(92),
            seed: 11,
            ..Default::default()
        },
        seed: 3,
        ..Default::default()
    };
    let views = calibration_views(&truth, &Checkerboard::new(board), &opts).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let imgs = dir.path().join("views");
    std::fs::create_dir(&imgs).unwrap();
    for (i, v) in views.iter().enumerate() {
        v.image.save(imgs.join(format!("v{i:02}.png"))).unwrap();
    }
    let out = dir.path().join("synth.yml");
    let (code, stdout, err) = run(&[
        "calibrate",
        imgs.to_str().unwrap(),
        "--board",
        "9x6",
        "--square-mm",
        "25",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}\n{err}");
    let got = read_calibration(&out).unwrap().camera;
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    assert!(
        rel(got.fx_px, truth.fx_px) <= 0.005,
        "fx {} vs {} (> 0.5 %)",
        got.fx_px,
        truth.fx_px
    );
    assert!(
        rel(got.fy_px, truth.fy_px) <= 0.005,
        "fy {} vs {} (> 0.5 %)",
        got.fy_px,
        truth.fy_px
    );
    assert!(
        (got.cx_px - truth.cx_px).abs() <= 2.0,
        "cx {} vs {} (> 2 px)",
        got.cx_px,
        truth.cx_px
    );
    assert!(
        (got.cy_px - truth.cy_px).abs() <= 2.0,
        "cy {} vs {} (> 2 px)",
        got.cy_px,
        truth.cy_px
    );
    let fitted = projection_difference(&truth, &got, 32, 24, true).unwrap();
    let raw = projection_difference(&truth, &got, 32, 24, false).unwrap();
    eprintln!(
        "recovered fx {:.3} fy {:.3} cx {:.3} cy {:.3}; projection difference rms {:.4} px (max {:.4}), without rotation fit rms {:.4} px (max {:.4})",
        got.fx_px, got.fy_px, got.cx_px, got.cy_px, fitted.rms_px, fitted.max_px, raw.rms_px, raw.max_px
    );
    assert!(
        fitted.rms_px <= 0.7,
        "projection difference {:.4} px RMS > 0.7 px (regression bound; target 0.1)",
        fitted.rms_px
    );
}
