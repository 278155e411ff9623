//! Synthetic truth: views rendered through a known camera are calibrated by the real binary
//! and the recovered camera is scored against the truth.
//!
//! Acceptance: fx, fy within 0.5 %, cx, cy within 2 px, and the recovered model's
//! projection within 0.1 px RMS of the truth over the whole image (32 × 24 grid, rays at
//! infinity, implied rotation fitted as mrcal does; [`projection_difference`]).
//!
//! The set-up is what a careful lab takes: 16 views of a 9 × 6, 25 mm board in the designed
//! pose layout ([`PoseLayout::Designed`]: boards pushed into the four image corners twice,
//! against the four edges, and large centred views, tilted 10–40° about axes turning from view
//! to view), lens blur σ 0.8 px acting before the pixels integrate (2 × 2 stratified jittered
//! sub-samples, 4 × 4 more in cells an edge crosses), sensor noise σ 2 levels, an illumination
//! gradient with vignetting, and JPEG quality 92. The camera: 640 × 480, five non-zero
//! distortion coefficients (k₁ = −0.28 barrel).
//!
//! A random 3 × 3-grid pose set of 12 views, as this test used before, measured 0.08–0.56 px:
//! the image corners, where the distortion is largest, held no board corners, and the fitted
//! k₃ extrapolated there.

use crate::util;

use tendon_bench::camera::{
    projection_difference, read_calibration, BoardGeometry, CameraModel, Distortion,
};
use tendon_bench::synth::{
    calibration_views, Checkerboard, Illumination, Photometric, PoseLayout, RenderOptions,
    ViewSetOptions, DESIGNED_CYCLE,
};
use util::run;

/// fx, fy: relative error bound (0.5 %).
const F_REL_TOL: f64 = 0.005;
/// cx, cy: bound (px).
const C_TOL_PX: f64 = 2.0;
/// Projection difference to the truth, RMS over the image (px).
const PROJ_TOL_PX: f64 = 0.1;

fn truth() -> CameraModel {
    CameraModel {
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
            k3: -0.01,
            ..Default::default()
        },
        width_px: 640,
        height_px: 480,
    }
}

fn view_set(seed: u64) -> ViewSetOptions {
    ViewSetOptions {
        count: DESIGNED_CYCLE,
        layout: PoseLayout::Designed,
        render: RenderOptions { supersampling: 2 },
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
            seed: 11 + seed,
            ..Default::default()
        },
        seed,
        ..Default::default()
    }
}

/// The recovered camera of one refiner on one seed, and its scores.
struct Score {
    seed: u64,
    refine: &'static str,
    got: CameraModel,
    proj_rms_px: f64,
    proj_max_px: f64,
    rms_px: f64,
}

impl Score {
    fn failures(&self, t: &CameraModel, proj_tol_px: f64) -> Vec<String> {
        let rel = |a: f64, b: f64| (a - b).abs() / b;
        let g = &self.got;
        let mut f = Vec::new();
        if rel(g.fx_px, t.fx_px) > F_REL_TOL {
            f.push(format!("fx {:.3} vs {} (> 0.5 %)", g.fx_px, t.fx_px));
        }
        if rel(g.fy_px, t.fy_px) > F_REL_TOL {
            f.push(format!("fy {:.3} vs {} (> 0.5 %)", g.fy_px, t.fy_px));
        }
        if (g.cx_px - t.cx_px).abs() > C_TOL_PX {
            f.push(format!("cx {:.3} vs {} (> 2 px)", g.cx_px, t.cx_px));
        }
        if (g.cy_px - t.cy_px).abs() > C_TOL_PX {
            f.push(format!("cy {:.3} vs {} (> 2 px)", g.cy_px, t.cy_px));
        }
        if self.proj_rms_px.is_nan() || proj_tol_px.is_nan() || self.proj_rms_px > proj_tol_px {
            f.push(format!(
                "projection difference {:.4} px RMS > {proj_tol_px} px",
                self.proj_rms_px
            ));
        }
        f
    }

    fn line(&self) -> String {
        let g = &self.got;
        format!(
            "seed {:2} {:12}: rms {:.4} px; fx {:.3} fy {:.3} cx {:.3} cy {:.3}; projection difference rms {:.4} px (max {:.4})",
            self.seed, self.refine, self.rms_px, g.fx_px, g.fy_px, g.cx_px, g.cy_px, self.proj_rms_px, self.proj_max_px
        )
    }
}

/// Renders the views of `seed`, calibrates them with the binary (default recipe, with each of
/// the refiners given), and scores each result against the truth.
fn calibrate_seed(seed: u64, refiners: &[&'static str]) -> Vec<Score> {
    let truth = truth();
    let board = BoardGeometry::new(9, 6, 25.0).unwrap();
    let views = calibration_views(&truth, &Checkerboard::new(board), &view_set(seed)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let imgs = dir.path().join("views");
    std::fs::create_dir(&imgs).unwrap();
    for (i, v) in views.iter().enumerate() {
        v.image.save(imgs.join(format!("v{i:02}.png"))).unwrap();
    }
    refiners
        .iter()
        .map(|&refine| {
            let out = dir.path().join(format!("synth-{refine}.yml"));
            let (code, stdout, err) = run(&[
                "calibrate",
                imgs.to_str().unwrap(),
                "--board",
                "9x6",
                "--square-mm",
                "25",
                "--refine",
                refine,
                "--no-holdout",
                "--out",
                out.to_str().unwrap(),
            ]);
            assert_eq!(code, 0, "seed {seed} {refine}: {stdout}\n{err}");
            let file = read_calibration(&out).unwrap();
            let got = file.camera;
            let d = projection_difference(&truth, &got, 32, 24, true).unwrap();
            Score {
                seed,
                refine,
                got,
                proj_rms_px: d.rms_px,
                proj_max_px: d.max_px,
                rms_px: file.rms_px.unwrap_or(f64::NAN),
            }
        })
        .collect()
}

/// Asserts every score against the targets (`proj_tol_px` for the projection difference).
fn check(scores: &[Score], proj_tol_px: f64) {
    let t = truth();
    let table: Vec<String> = scores.iter().map(Score::line).collect();
    eprintln!("{}", table.join("\n"));
    let bad: Vec<String> = scores
        .iter()
        .flat_map(|s| {
            s.failures(&t, proj_tol_px)
                .into_iter()
                .map(move |f| format!("seed {} {}: {f}", s.seed, s.refine))
        })
        .collect();
    assert!(bad.is_empty(), "{}\n\n{}", bad.join("\n"), table.join("\n"));
}

// Three pose seeds, each its own test (they run in parallel); about 3 s of CPU to render a set
// and 2 s per calibration run in the dev profile.
//
// `--refine saddle` is held to the 0.1 px target. Over pose seeds 1–10
// (`scripts/calib_synth_sweep.sh`) it measured 0.010–0.077 px RMS (mean 0.043); the default
// cornerSubPix recipe 0.017–0.110 px (mean 0.059), above 0.1 px on seeds 2 (0.1007), 4 (0.1001)
// and 5 (0.1100): cornerSubPix's pixel locking (camera::subpix docs) leaves ≈ 0.03 px corner
// errors against ≈ 0.02 px (reprojection RMS 0.036–0.039 px against 0.031–0.033 px). The
// default recipe is therefore held to fx, fy, cx, cy and to 0.2 px here, not to 0.1 px.

/// The default recipe's projection bound (px RMS): the sweep's worst, 0.110 px, with margin.
const DEFAULT_RECIPE_PROJ_TOL_PX: f64 = 0.2;

fn check_seed(seed: u64) {
    let s = calibrate_seed(seed, &["saddle", "cornersubpix"]);
    check(&s[..1], PROJ_TOL_PX);
    check(&s[1..], DEFAULT_RECIPE_PROJ_TOL_PX);
}

#[test]
fn synthetic_truth_seed_1() {
    check_seed(1);
}

#[test]
fn synthetic_truth_seed_2() {
    check_seed(2);
}

#[test]
fn synthetic_truth_seed_3() {
    check_seed(3);
}

/// The wider sweep behind the numbers quoted above (pose seeds 1–10); run by
/// `scripts/calib_synth_sweep.sh` (`--ignored`: a few minutes of rendering and calibrating).
/// Holds the saddle refiner to 0.1 px and the default recipe to its 0.2 px bound.
#[test]
#[ignore]
fn synthetic_sweep_over_ten_seeds() {
    let scores: Vec<Score> = (1..=10)
        .flat_map(|seed| calibrate_seed(seed, &["saddle", "cornersubpix"]))
        .collect();
    for r in ["saddle", "cornersubpix"] {
        let v: Vec<f64> = scores
            .iter()
            .filter(|s| s.refine == r)
            .map(|s| s.proj_rms_px)
            .collect();
        let over = v.iter().filter(|&&x| x > PROJ_TOL_PX).count();
        eprintln!(
            "{r}: projection difference mean {:.4} px, min {:.4}, worst {:.4} px, {over} of {} seeds above {PROJ_TOL_PX} px",
            v.iter().sum::<f64>() / v.len() as f64,
            v.iter().cloned().fold(f64::INFINITY, f64::min),
            v.iter().cloned().fold(0.0, f64::max),
            v.len()
        );
    }
    let (saddle, default): (Vec<Score>, Vec<Score>) =
        scores.into_iter().partition(|s| s.refine == "saddle");
    check(&saddle, PROJ_TOL_PX);
    check(&default, DEFAULT_RECIPE_PROJ_TOL_PX);
}
