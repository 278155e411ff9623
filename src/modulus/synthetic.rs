//! Single-module data with a known truth: the reconstruction of the dissertation's missing
//! Table 4.1, and synthetic sets from a known μ(L, θ) with measurement noise.
//!
//! The quasi-static model (Eqs 3.21–3.23) generates the angles: for a modulus surface μ(L, θ)
//! the angle at tension T solves T = T_QS(θ; μ(L, θ)), found by bracketing and Brent's method.

use super::data::SinglePoint;
use super::error::{ModulusError, Result};
use super::invert::InversionModel;
use crate::mechanics::ModuleDimensions;
use crate::numeric::brent_root;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Table 4.1's tensions (Section 4.1): 2.98 … 5.92 N in 0.49 N steps.
pub const TABLE_4_1_TENSIONS_N: [f64; 7] = [2.98, 3.47, 3.96, 4.45, 4.94, 5.43, 5.92];

/// What the text says of Table 4.1, per joint length (Section 4.3): μ_exp's range as the
/// tension increases, and the largest difference between the two loading cases.
pub const TABLE_4_1_FACTS: [(f64, f64, f64, f64); 4] = [
    // (L mm, μ_exp min, μ_exp max, max case difference °)
    (3.0, 0.21, 0.31, 2.0),
    (6.0, 0.20, 0.34, 1.0),
    (9.0, 0.21, 0.36, 0.9),
    (12.0, 0.27, 0.44, 0.9),
];

/// Fixed pattern of case differences (case 1 − case 2), scaled so the largest equals the stated
/// maximum; an assumption of the reconstruction, documented in `datasets/paper/README.md`.
pub const CASE_DIFFERENCE_PATTERN: [f64; 7] = [0.6, -1.0, 0.3, 0.8, -0.5, 0.4, -0.7];

/// The angle (rad) at which a module `module` of length L under tension T balances when its
/// modulus is μ(L, θ).
pub fn angle_for_surface(
    spec: &InversionModel,
    module: &ModuleDimensions,
    length_mm: f64,
    tension_n: f64,
    mu: &dyn Fn(f64, f64) -> f64,
) -> Result<f64> {
    let max = spec.model_of(module, length_mm, 1.0)?.max_angle_rad() * (1.0 - 1e-9);
    let g = |th: f64| match spec
        .model_of(module, length_mm, mu(length_mm, th))
        .and_then(|m| m.tension_n(th))
    {
        Ok(t) => t - tension_n,
        Err(_) => f64::NAN,
    };
    let mut lo = 0.0;
    for k in 1..=64 {
        let hi = max * k as f64 / 64.0;
        if g(hi) >= 0.0 {
            return brent_root(g, lo, hi, 1e-13, 200).map(|r| r.x).map_err(|e| {
                ModulusError::NotIdentifiable(format!(
                    "no angle for T = {tension_n} N at L = {length_mm} mm: {e}"
                ))
            });
        }
        lo = hi;
    }
    Err(ModulusError::NotIdentifiable(format!(
        "T = {tension_n} N is beyond the model at L = {length_mm} mm"
    )))
}

/// The reconstructed Table 4.1 (Table 2.2's module, whatever `spec.module` says): for each length, μ_exp rises linearly with tension over the
/// stated range; the case-averaged angle is the quasi-static angle at that μ, the two cases are
/// split by [`CASE_DIFFERENCE_PATTERN`] scaled to the stated maximum; angles rounded to 0.01°
/// as the dissertation prints them.
pub fn reconstruct_table_4_1(spec: &InversionModel) -> Result<Vec<SinglePoint>> {
    let mut out = Vec::new();
    let n = TABLE_4_1_TENSIONS_N.len();
    for (l, lo, hi, max_diff) in TABLE_4_1_FACTS {
        for (k, &t) in TABLE_4_1_TENSIONS_N.iter().enumerate() {
            let mu = lo + (hi - lo) * k as f64 / (n - 1) as f64;
            let theta_deg = spec
                .invert_tension(&ModuleDimensions::default(), l, t, mu)?
                .to_degrees();
            let half = 0.5 * max_diff * CASE_DIFFERENCE_PATTERN[k];
            for (case, v) in [(1, theta_deg + half), (2, theta_deg - half)] {
                out.push(SinglePoint {
                    length_mm: l,
                    tension_n: t,
                    case: Some(case),
                    bend_deg: (v * 100.0).round() / 100.0,
                    origin: "reconstruction".into(),
                    module: ModuleDimensions::default(),
                });
            }
        }
    }
    Ok(out)
}

impl InversionModel {
    /// θ (rad) at tension T for a constant modulus μ, for a module `module`.
    pub fn invert_tension(
        &self,
        module: &ModuleDimensions,
        length_mm: f64,
        tension_n: f64,
        mu: f64,
    ) -> Result<f64> {
        Ok(self
            .model_of(module, length_mm, mu)?
            .bend_angle_rad(tension_n)?)
    }
}

/// Points as CSV in the long single-module format (`length_mm,tension_n,case,bend_deg`).
pub fn single_points_csv(points: &[SinglePoint], comment: &str) -> String {
    let mut s = String::new();
    for line in comment.lines() {
        s.push_str("# ");
        s.push_str(line);
        s.push('\n');
    }
    s.push_str("length_mm,tension_n,case,bend_deg\n");
    for p in points {
        s.push_str(&format!(
            "{},{},{},{:.2}\n",
            p.length_mm,
            p.tension_n,
            p.case.unwrap_or(1),
            p.bend_deg
        ));
    }
    s
}

/// A synthetic single-module set of modules `spec.module`: for every length and tension, `cases`
/// noisy measurements of the true angle (Gaussian noise of `noise_deg` standard deviation,
/// seeded). Returns the points (carrying `spec.module`) and the true angles (°) per
/// (length, tension), in the same order as the lengths × tensions.
pub fn synthetic_single(
    spec: &InversionModel,
    mu: &dyn Fn(f64, f64) -> f64,
    lengths_mm: &[f64],
    tensions_n: &[f64],
    cases: u32,
    noise_deg: f64,
    seed: u64,
) -> Result<(Vec<SinglePoint>, Vec<f64>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, noise_deg.max(0.0))
        .map_err(|e| ModulusError::NotIdentifiable(format!("noise_deg = {noise_deg}: {e}")))?;
    let mut points = Vec::new();
    let mut truth = Vec::new();
    for &l in lengths_mm {
        for &t in tensions_n {
            let th = angle_for_surface(spec, &spec.module, l, t, mu)?.to_degrees();
            truth.push(th);
            for case in 1..=cases {
                points.push(SinglePoint {
                    length_mm: l,
                    tension_n: t,
                    case: Some(case),
                    bend_deg: th + normal.sample(&mut rng),
                    origin: format!("synthetic seed {seed}"),
                    module: spec.module,
                });
            }
        }
    }
    Ok((points, truth))
}
