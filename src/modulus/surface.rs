//! The bivariate polynomial surface μ_est,eq(L, θ) of Eq 4.5 and its lower-order relatives,
//! fitted by linear least squares.
//!
//! A surface `polyXY` (MATLAB's naming) has the terms Lⁿ θᵐ with n ≤ X, m ≤ Y and
//! n + m ≤ max(X, Y); Eq 4.5 is `poly24`, 12 terms, in the printed order p00 … p04, p10 … p13,
//! p20 … p22. The fit scales each design column to unit maximum and solves by SVD (nalgebra),
//! which gives the coefficients, their standard errors (σ²(XᵀX)⁻¹), the condition number of the
//! scaled design and the hat matrix for exact leave-one-out residuals eᵢ/(1 − hᵢᵢ). Confidence
//! bands use Student's t with the residual degrees of freedom (statrs).

use super::error::{ModulusError, Result};
use super::invert::ModulusPoint;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// Eq 4.5's coefficients as printed (two decimals), in the printed order.
pub const PUBLISHED_EQ_4_5: [f64; 12] = [
    2.73, -26.03, 89.28, -101.30, 2.54, -0.77, 6.76, -18.02, 15.02, 0.03, -0.25, 0.42,
];
/// Half the last printed digit of Eq 4.5's coefficients.
pub const PUBLISHED_ROUNDING: f64 = 0.005;
/// Scaled-design condition number above which the fit is flagged as ill-conditioned.
pub const ILL_CONDITIONED: f64 = 1e8;

/// A polynomial surface in (L mm, θ rad).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct PolySurface {
    /// Highest power n of L (mm) in the terms Lⁿθᵐ (X in `polyXY`).
    pub l_order: u32,
    /// Highest power m of θ (rad) in the terms Lⁿθᵐ (Y in `polyXY`).
    pub theta_order: u32,
}

impl PolySurface {
    /// Eq 4.5: second order in L, fourth in θ (12 terms).
    pub const EQ_4_5: PolySurface = PolySurface {
        l_order: 2,
        theta_order: 4,
    };

    /// Exponents (n, m) of Lⁿθᵐ in Eq 4.5's order.
    pub fn terms(&self) -> Vec<(u32, u32)> {
        let cap = self.l_order.max(self.theta_order);
        let mut t = Vec::new();
        for n in 0..=self.l_order {
            for m in 0..=self.theta_order {
                if n + m <= cap {
                    t.push((n, m));
                }
            }
        }
        t
    }

    /// MATLAB's name `polyXY` (e.g. `poly24` for Eq 4.5).
    pub fn name(&self) -> String {
        format!("poly{}{}", self.l_order, self.theta_order)
    }

    /// Coefficient names p_nm.
    pub fn coefficient_names(&self) -> Vec<String> {
        self.terms()
            .iter()
            .map(|(n, m)| format!("p{n}{m}"))
            .collect()
    }

    /// The design row at (L, θ).
    pub fn row(&self, length_mm: f64, theta_rad: f64) -> Vec<f64> {
        self.terms()
            .iter()
            .map(|&(n, m)| length_mm.powi(n as i32) * theta_rad.powi(m as i32))
            .collect()
    }

    /// Σ p · Lⁿθᵐ.
    pub fn eval(&self, coefficients: &[f64], length_mm: f64, theta_rad: f64) -> f64 {
        self.row(length_mm, theta_rad)
            .iter()
            .zip(coefficients)
            .map(|(x, p)| x * p)
            .sum()
    }
}

/// One fitted coefficient.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Coefficient {
    /// Name p_nm of the coefficient of Lⁿθᵐ.
    pub name: String,
    /// Fitted value, in N/mm² per mmⁿ radᵐ.
    pub value: f64,
    /// Standard error (NaN when there are no residual degrees of freedom).
    pub std_error: f64,
}

/// A fitted surface with its statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SurfaceFit {
    /// The surface fitted.
    pub surface: PolySurface,
    /// The coefficients in [`PolySurface::terms`] order.
    pub coefficients: Vec<Coefficient>,
    /// Number of points fitted.
    pub n_points: usize,
    /// Sum of squared residuals of μ ((N/mm²)²).
    pub sse: f64,
    /// Coefficient of determination R² (NaN when every μ_exp is equal).
    pub r_squared: f64,
    /// R² adjusted for the number of terms (NaN without residual degrees of freedom).
    pub adj_r_squared: f64,
    /// √(SSE / (n − p)), MATLAB's RMSE.
    pub rmse: f64,
    /// Condition number of the column-scaled design.
    pub condition_number: f64,
    /// Leave-one-out (PRESS) sum of squares and RMS.
    pub loo_sse: f64,
    /// √(PRESS / n): the leave-one-out RMS residual (N/mm²).
    pub loo_rmse: f64,
    /// Cautions about the fit: few or no residual degrees of freedom, an ill-conditioned design.
    pub warnings: Vec<String>,
    #[serde(skip)]
    covariance: DMatrix<f64>,
    #[serde(skip)]
    dof: usize,
}

impl SurfaceFit {
    /// The coefficient values, in [`PolySurface::terms`] order.
    pub fn values(&self) -> Vec<f64> {
        self.coefficients.iter().map(|c| c.value).collect()
    }

    /// μ(L, θ).
    pub fn predict(&self, length_mm: f64, theta_rad: f64) -> f64 {
        self.surface.eval(&self.values(), length_mm, theta_rad)
    }

    /// Standard error of the fitted mean at (L, θ).
    pub fn predict_std_error(&self, length_mm: f64, theta_rad: f64) -> f64 {
        let x = DVector::from_vec(self.surface.row(length_mm, theta_rad));
        (x.transpose() * &self.covariance * &x)[(0, 0)]
            .max(0.0)
            .sqrt()
    }

    /// Half-width of the two-sided confidence band of the mean at `level` (e.g. 0.95).
    pub fn band_half_width(&self, length_mm: f64, theta_rad: f64, level: f64) -> f64 {
        t_quantile(self.dof, level) * self.predict_std_error(length_mm, theta_rad)
    }

    /// Residual degrees of freedom n − p.
    pub fn dof(&self) -> usize {
        self.dof
    }
}

/// Two-sided Student-t quantile t_{(1+level)/2, dof} (∞ for dof = 0).
pub fn t_quantile(dof: usize, level: f64) -> f64 {
    if dof == 0 {
        return f64::INFINITY;
    }
    StudentsT::new(0.0, 1.0, dof as f64)
        .map(|t| t.inverse_cdf(0.5 + level / 2.0))
        .unwrap_or(f64::NAN)
}

fn distinct(values: impl Iterator<Item = f64>) -> usize {
    let mut v: Vec<i64> = values.map(|x| (x * 1e9).round() as i64).collect();
    v.sort_unstable();
    v.dedup();
    v.len()
}

/// Fits `surface` to the points' μ_exp over (L, θ).
pub fn fit_surface(points: &[ModulusPoint], surface: PolySurface) -> Result<SurfaceFit> {
    check_identifiable(points, surface)?;
    let p = surface.terms().len();
    let n = points.len();
    let (x, y) = design(points, surface);
    let ScaledSvd {
        scale,
        u,
        vt,
        s,
        condition_number,
    } = scaled_svd(&x, surface)?;
    let uty = u.transpose() * &y;
    let bs = vt.transpose() * DVector::from_iterator(p, (0..p).map(|k| uty[k] / s[k]));
    let b: Vec<f64> = (0..p).map(|j| bs[j] / scale[j]).collect();
    let fitted = &x * DVector::from_vec(b.clone());
    let resid = &y - &fitted;
    let sse = resid.norm_squared();
    let mean = y.mean();
    let sst: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let dof = n - p;
    let r_squared = if sst > 0.0 { 1.0 - sse / sst } else { f64::NAN };
    let adj_r_squared = if dof > 0 {
        1.0 - (1.0 - r_squared) * (n as f64 - 1.0) / dof as f64
    } else {
        f64::NAN
    };
    let sigma2 = if dof > 0 { sse / dof as f64 } else { f64::NAN };
    let cov = coefficient_covariance(&vt, &s, &scale, sigma2);
    let loo_sse = leave_one_out_sse(&u, &resid);
    let warnings = fit_warnings(n, p, condition_number);
    let coefficients = surface
        .coefficient_names()
        .into_iter()
        .zip(&b)
        .enumerate()
        .map(|(j, (name, &value))| Coefficient {
            name,
            value,
            std_error: cov[(j, j)].sqrt(),
        })
        .collect();
    Ok(SurfaceFit {
        surface,
        coefficients,
        n_points: n,
        sse,
        r_squared,
        adj_r_squared,
        rmse: sigma2.sqrt(),
        condition_number,
        loo_sse,
        loo_rmse: (loo_sse / n as f64).sqrt(),
        warnings,
        covariance: cov,
        dof,
    })
}

/// Refuses a surface the points cannot determine: fewer points than terms, or an order in L
/// or θ not below the number of distinct lengths or angles.
fn check_identifiable(points: &[ModulusPoint], surface: PolySurface) -> Result<()> {
    let terms = surface.terms();
    let p = terms.len();
    let n = points.len();
    if n < p {
        return Err(ModulusError::NotIdentifiable(format!(
            "{} has {p} terms but there are only {n} points (fewer points than terms)",
            surface.name()
        )));
    }
    let lengths = distinct(points.iter().map(|q| q.length_mm));
    if surface.l_order as usize >= lengths {
        return Err(ModulusError::NotIdentifiable(format!(
            "{} is of order {} in L but the data have {lengths} distinct joint length(s); \
             order k in L needs at least k + 1 lengths",
            surface.name(),
            surface.l_order
        )));
    }
    let angles = distinct(points.iter().map(|q| q.bend_deg));
    if surface.theta_order as usize >= angles {
        return Err(ModulusError::NotIdentifiable(format!(
            "{} is of order {} in θ but the data have {angles} distinct angle(s)",
            surface.name(),
            surface.theta_order
        )));
    }
    Ok(())
}

/// The design matrix (one row per point) and the response μ_exp.
fn design(points: &[ModulusPoint], surface: PolySurface) -> (DMatrix<f64>, DVector<f64>) {
    let p = surface.terms().len();
    let n = points.len();
    let mut x = DMatrix::zeros(n, p);
    for (i, q) in points.iter().enumerate() {
        for (j, v) in surface
            .row(q.length_mm, q.theta_rad())
            .into_iter()
            .enumerate()
        {
            x[(i, j)] = v;
        }
    }
    let y = DVector::from_iterator(n, points.iter().map(|q| q.mu_exp));
    (x, y)
}

/// The SVD U Σ Vᵀ of the design with each column scaled to unit maximum, the scales and the
/// condition number.
struct ScaledSvd {
    scale: Vec<f64>,
    u: DMatrix<f64>,
    vt: DMatrix<f64>,
    s: DVector<f64>,
    condition_number: f64,
}

/// The SVD of design `x` scaled column by column; a rank-deficient design is refused.
fn scaled_svd(x: &DMatrix<f64>, surface: PolySurface) -> Result<ScaledSvd> {
    let p = x.ncols();
    let scale: Vec<f64> = (0..p)
        .map(|j| x.column(j).amax().max(f64::MIN_POSITIVE))
        .collect();
    let mut xs = x.clone();
    for (j, &sj) in scale.iter().enumerate() {
        xs.column_mut(j).scale_mut(1.0 / sj);
    }
    let svd = xs.clone().svd(true, true);
    let (u, vt) = match (svd.u, svd.v_t) {
        (Some(u), Some(vt)) => (u, vt),
        _ => return Err(ModulusError::NotIdentifiable("SVD failed".into())),
    };
    let s = svd.singular_values;
    let smax = s.max();
    let smin = s.min();
    let smin_floor = smax * 1e-13;
    if smin.is_nan() || smin_floor.is_nan() || smin <= smin_floor {
        return Err(ModulusError::NotIdentifiable(format!(
            "the design of {} is rank-deficient (singular values {smax:.3e} … {smin:.3e})",
            surface.name()
        )));
    }
    let condition_number = smax / smin;
    Ok(ScaledSvd {
        scale,
        u,
        vt,
        s,
        condition_number,
    })
}

/// The coefficients' covariance σ²(XᵀX)⁻¹ from the scaled design's SVD.
fn coefficient_covariance(
    vt: &DMatrix<f64>,
    s: &DVector<f64>,
    scale: &[f64],
    sigma2: f64,
) -> DMatrix<f64> {
    let p = scale.len();
    // Cov(b_s) = σ² V Σ⁻² Vᵀ, then unscale.
    let v = vt.transpose();
    let mut cov = DMatrix::zeros(p, p);
    for a in 0..p {
        for c in 0..p {
            let mut acc = 0.0;
            for k in 0..p {
                acc += v[(a, k)] * v[(c, k)] / (s[k] * s[k]);
            }
            cov[(a, c)] = sigma2 * acc / (scale[a] * scale[c]);
        }
    }
    cov
}

/// The exact leave-one-out (PRESS) sum of squares Σ (eᵢ/(1 − hᵢᵢ))², hᵢᵢ from U (∞ when a
/// point has leverage 1).
fn leave_one_out_sse(u: &DMatrix<f64>, resid: &DVector<f64>) -> f64 {
    let (n, p) = (resid.len(), u.ncols());
    let mut loo_sse = 0.0;
    for i in 0..n {
        let h: f64 = (0..p).map(|k| u[(i, k)] * u[(i, k)]).sum();
        if 1.0 - h < 1e-10 {
            loo_sse = f64::INFINITY;
        } else {
            loo_sse += (resid[i] / (1.0 - h)).powi(2);
        }
    }
    loo_sse
}

/// Warnings on a fit of `p` terms to `n` points: few residual degrees of freedom, an
/// ill-conditioned design.
fn fit_warnings(n: usize, p: usize, condition_number: f64) -> Vec<String> {
    let dof = n - p;
    let mut warnings = Vec::new();
    if dof == 0 {
        warnings.push(format!(
            "{n} points for {p} terms: the surface interpolates the data; no residual degrees of \
             freedom, so no standard errors or leave-one-out check"
        ));
    } else if dof < 3 {
        warnings.push(format!(
            "only {dof} residual degrees of freedom for {p} terms"
        ));
    }
    if condition_number > ILL_CONDITIONED {
        warnings.push(format!(
            "the design is ill-conditioned (condition number {condition_number:.2e} > {ILL_CONDITIONED:.0e}); coefficients are poorly determined"
        ));
    }
    warnings
}

/// The surface to report: Eq 4.5's poly24 when the data support it, otherwise the
/// highest-order surface they do — the largest order in L (at most one less than the number of
/// distinct joint lengths, at most 2), then the largest order in θ (at most 4), preferring a fit
/// with residual degrees of freedom — with a note saying which and why. Errors only when not
/// even a constant μ can be fitted.
pub fn fit_supported(points: &[ModulusPoint]) -> Result<(SurfaceFit, Option<String>)> {
    let why = match fit_surface(points, PolySurface::EQ_4_5) {
        Ok(f) => return Ok((f, None)),
        Err(e) => e,
    };
    let lengths = distinct(points.iter().map(|q| q.length_mm));
    let angles = distinct(points.iter().map(|q| q.bend_deg));
    let max_l = (lengths.saturating_sub(1)).min(2) as u32;
    let max_t = (angles.saturating_sub(1)).min(4) as u32;
    let mut order: Vec<PolySurface> = Vec::new();
    for l_order in (0..=max_l).rev() {
        for theta_order in (0..=max_t).rev() {
            order.push(PolySurface {
                l_order,
                theta_order,
            });
        }
    }
    let fits: Vec<SurfaceFit> = order
        .iter()
        .filter_map(|&s| fit_surface(points, s).ok())
        .collect();
    let chosen = fits
        .iter()
        .find(|f| f.dof() > 0)
        .or_else(|| fits.first())
        .cloned()
        .ok_or_else(|| {
            ModulusError::NotIdentifiable(format!(
                "{why}; not even a constant μ can be fitted to {} point(s)",
                points.len()
            ))
        })?;
    let note = format!(
        "Eq 4.5's poly24 cannot be fitted ({}); fitted {} instead ({} terms, {} points), the \
         highest-order surface these data support: {lengths} distinct joint length(s) allow \
         order ≤ {max_l} in L, {angles} distinct angle(s) order ≤ {max_t} in θ",
        why.to_string()
            .trim_start_matches("the surface cannot be fitted: "),
        chosen.surface.name(),
        chosen.surface.terms().len(),
        points.len()
    );
    Ok((chosen, Some(note)))
}

/// Every identifiable surface of order ≤ (2, 4) with at least one residual degree of freedom,
/// sorted by leave-one-out RMS (best first).
pub fn candidate_fits(points: &[ModulusPoint]) -> Vec<SurfaceFit> {
    let mut fits: Vec<SurfaceFit> = (0..=2)
        .flat_map(|x| {
            (1..=4).map(move |y| PolySurface {
                l_order: x,
                theta_order: y,
            })
        })
        .filter_map(|s| fit_surface(points, s).ok())
        .filter(|f| f.dof() > 0 && f.loo_rmse.is_finite())
        .collect();
    fits.sort_by(|a, b| a.loo_rmse.total_cmp(&b.loo_rmse));
    fits
}

/// Sensitivity of Eq 4.5 to the two-decimal rounding of its coefficients at (L, θ): the worst
/// case Σ 0.005·|Lⁿθᵐ| and the standard deviation 0.005/√3 · ‖row‖ for independent errors
/// uniform in ±0.005.
pub fn rounding_sensitivity(length_mm: f64, theta_rad: f64) -> (f64, f64) {
    let row = PolySurface::EQ_4_5.row(length_mm, theta_rad);
    let worst = PUBLISHED_ROUNDING * row.iter().map(|v| v.abs()).sum::<f64>();
    let sd = PUBLISHED_ROUNDING / 3f64.sqrt() * row.iter().map(|v| v * v).sum::<f64>().sqrt();
    (worst, sd)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(f: impl Fn(f64, f64) -> f64, lengths: &[f64]) -> Vec<ModulusPoint> {
        let mut v = Vec::new();
        for &l in lengths {
            for k in 0..7 {
                let deg = 8.0 + 3.0 * k as f64 + l;
                v.push(ModulusPoint {
                    length_mm: l,
                    tension_n: 1.0,
                    bend_deg: deg,
                    mu_exp: f(l, deg.to_radians()),
                    cases_deg: vec![],
                    module: Default::default(),
                });
            }
        }
        v
    }

    #[test]
    fn eq_4_5_has_twelve_terms_in_printed_order() {
        assert_eq!(
            PolySurface::EQ_4_5.coefficient_names(),
            ["p00", "p01", "p02", "p03", "p04", "p10", "p11", "p12", "p13", "p20", "p21", "p22"]
        );
    }

    #[test]
    fn exact_polynomial_is_recovered() {
        let truth = [
            0.3, -0.2, 0.5, 0.1, -0.05, 0.01, 0.02, -0.03, 0.004, 0.001, -0.002, 0.003,
        ];
        let p = pts(
            |l, t| PolySurface::EQ_4_5.eval(&truth, l, t),
            &[3.0, 6.0, 9.0],
        );
        let f = fit_surface(&p, PolySurface::EQ_4_5).unwrap();
        for (c, t) in f.values().iter().zip(truth) {
            assert!((c - t).abs() < 1e-6, "{c} vs {t}");
        }
        assert!(f.sse < 1e-20 && f.r_squared > 1.0 - 1e-12);
    }

    #[test]
    fn single_length_and_too_few_points_are_errors() {
        let p = pts(|_, t| t, &[3.0]);
        let e = fit_surface(&p, PolySurface::EQ_4_5)
            .unwrap_err()
            .to_string();
        assert!(e.contains("fewer points than terms"), "{e}");
        let p = pts(|_, t| t, &[3.0, 6.0]);
        let e = fit_surface(&p, PolySurface::EQ_4_5)
            .unwrap_err()
            .to_string();
        assert!(e.contains("2 distinct joint length"), "{e}");
        assert!(fit_surface(
            &p,
            PolySurface {
                l_order: 1,
                theta_order: 2
            }
        )
        .is_ok());
    }

    /// Two joint lengths cannot carry Eq 4.5's second order in L: the highest supported surface
    /// is poly14 (order 1 in L), recovered exactly from an exact poly14 μ.
    #[test]
    fn two_lengths_get_the_highest_supported_surface_with_a_note() {
        let truth_surface = PolySurface {
            l_order: 1,
            theta_order: 4,
        };
        let truth = [0.3, -0.2, 0.5, 0.1, -0.05, 0.01, 0.02, -0.03, 0.004];
        let p = pts(|l, t| truth_surface.eval(&truth, l, t), &[6.0, 9.0]);
        let (f, note) = fit_supported(&p).unwrap();
        assert_eq!(f.surface, truth_surface);
        for (c, t) in f.values().iter().zip(truth) {
            assert!((c - t).abs() < 1e-6, "{c} vs {t}");
        }
        let note = note.unwrap();
        assert!(
            note.contains("fitted poly14 instead") && note.contains("2 distinct joint length"),
            "{note}"
        );
        // One length: order 0 in L.
        let (f, note) = fit_supported(&pts(|_, t| 0.2 + t, &[3.0])).unwrap();
        assert_eq!(f.surface.l_order, 0);
        assert!(note.unwrap().contains("1 distinct joint length"));
        // Three lengths: Eq 4.5 itself, no note.
        let (f, note) = fit_supported(&pts(|_, t| 0.2 + t, &[3.0, 6.0, 9.0])).unwrap();
        assert_eq!(f.surface, PolySurface::EQ_4_5);
        assert!(note.is_none());
    }

    #[test]
    fn rounding_sensitivity_matches_the_facts_file() {
        // Facts file: rounding moves μ by ±0.11 (6 mm), ±0.24 (9 mm), ±0.43 (12 mm) — the 1σ of
        // independent uniform rounding errors, here at θ = 12°; tolerance: the facts' own
        // rounding to 0.01 (±0.005).
        for (l, want) in [(6.0, 0.11), (9.0, 0.24), (12.0, 0.43)] {
            let (worst, sd) = rounding_sensitivity(l, 12f64.to_radians());
            assert!((sd - want).abs() <= 0.005, "L {l}: {sd}");
            assert!(worst > sd);
        }
    }
}
