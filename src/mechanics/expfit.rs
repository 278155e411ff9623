//! Two-term exponential fit T(θ) = a·e^{bθ} + c·e^{dθ} of a tension–bend curve (Table 3.5's form).
//!
//! θ is in **radians** (the unit that makes Table 3.5's magnitudes possible; degrees give
//! hundreds of newtons at 35°). The start is found by variable projection — for each (b, d) on a
//! grid the best (a, c) is a 2 × 2 linear least-squares solve — and the four parameters are then
//! refined together by Levenberg–Marquardt (`levenberg-marquardt` crate, analytic Jacobian).

use super::error::{MechanicsError, Result};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DVector, Dyn, Matrix2, OMatrix, Vector2, Vector4, U4};
use serde::Serialize;

/// Fitted parameters with goodness of fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ExpFit {
    /// a (N)
    pub a: f64,
    /// b (1/rad)
    pub b: f64,
    /// c (N)
    pub c: f64,
    /// d (1/rad)
    pub d: f64,
    /// Coefficient of determination on the fitted points.
    pub r_squared: f64,
    /// Root-mean-square residual (N).
    pub rmse_n: f64,
    /// Residual evaluations used by Levenberg–Marquardt.
    pub evaluations: usize,
    /// Whether Levenberg–Marquardt reported success.
    pub converged: bool,
}

impl ExpFit {
    /// Evaluates the fitted curve at θ (rad).
    pub fn eval(&self, theta_rad: f64) -> f64 {
        self.a * (self.b * theta_rad).exp() + self.c * (self.d * theta_rad).exp()
    }
}

struct Problem<'a> {
    theta: &'a [f64],
    tension: &'a [f64],
    p: Vector4<f64>,
}

impl LeastSquaresProblem<f64, Dyn, U4> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U4>;
    type ParameterStorage = Owned<f64, U4>;

    fn set_params(&mut self, x: &Vector4<f64>) {
        self.p = *x;
    }
    fn params(&self) -> Vector4<f64> {
        self.p
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        let [a, b, c, d] = [self.p[0], self.p[1], self.p[2], self.p[3]];
        let r = DVector::from_iterator(
            self.theta.len(),
            self.theta
                .iter()
                .zip(self.tension)
                .map(|(&t, &y)| a * (b * t).exp() + c * (d * t).exp() - y),
        );
        r.iter().all(|v| v.is_finite()).then_some(r)
    }
    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U4>> {
        let [a, b, c, d] = [self.p[0], self.p[1], self.p[2], self.p[3]];
        let mut j = OMatrix::<f64, Dyn, U4>::zeros(self.theta.len());
        for (i, &t) in self.theta.iter().enumerate() {
            let eb = (b * t).exp();
            let ed = (d * t).exp();
            j[(i, 0)] = eb;
            j[(i, 1)] = a * t * eb;
            j[(i, 2)] = ed;
            j[(i, 3)] = c * t * ed;
        }
        Some(j)
    }
}

/// Fits the two-term exponential to points (θᵢ in rad, Tᵢ in N). Needs ≥ 5 finite points.
pub fn fit_two_term_exponential(theta_rad: &[f64], tension_n: &[f64]) -> Result<ExpFit> {
    if theta_rad.len() != tension_n.len() || theta_rad.len() < 5 {
        return Err(MechanicsError::InvalidParameter {
            name: "points",
            value: theta_rad.len().min(tension_n.len()) as f64,
            expected: "at least 5 (θ, T) pairs of equal length",
        });
    }
    if let Some(v) = theta_rad.iter().chain(tension_n).find(|v| !v.is_finite()) {
        return Err(MechanicsError::InvalidParameter {
            name: "points",
            value: *v,
            expected: "finite θ and T",
        });
    }
    // Variable projection over a (b, d) grid, b > d to keep the two terms distinct.
    let mut best: Option<(f64, Vector4<f64>)> = None;
    for bi in 0..=40 {
        let b = -2.0 + 0.1 * bi as f64;
        for di in 0..=60 {
            let d = -30.0 + 0.5 * di as f64;
            if d >= b - 0.05 {
                continue;
            }
            let (mut m, mut v) = (Matrix2::zeros(), Vector2::zeros());
            for (&t, &y) in theta_rad.iter().zip(tension_n) {
                let e = Vector2::new((b * t).exp(), (d * t).exp());
                m += e * e.transpose();
                v += e * y;
            }
            let Some(ac) = m.try_inverse().map(|inv| inv * v) else {
                continue;
            };
            let sse: f64 = theta_rad
                .iter()
                .zip(tension_n)
                .map(|(&t, &y)| (ac[0] * (b * t).exp() + ac[1] * (d * t).exp() - y).powi(2))
                .sum();
            if sse.is_finite() && best.as_ref().is_none_or(|(s, _)| sse < *s) {
                best = Some((sse, Vector4::new(ac[0], b, ac[1], d)));
            }
        }
    }
    let (_, p0) = best.ok_or_else(|| MechanicsError::NotConverged {
        what: "two-term exponential fit",
        reason: "no finite start on the (b, d) grid".into(),
    })?;
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(400)
        .minimize(Problem {
            theta: theta_rad,
            tension: tension_n,
            p: p0,
        });
    let p = problem.p;
    let mean = tension_n.iter().sum::<f64>() / tension_n.len() as f64;
    let sst: f64 = tension_n.iter().map(|y| (y - mean).powi(2)).sum();
    let fit = ExpFit {
        a: p[0],
        b: p[1],
        c: p[2],
        d: p[3],
        r_squared: 0.0,
        rmse_n: 0.0,
        evaluations: report.number_of_evaluations,
        converged: report.termination.was_successful(),
    };
    let sse: f64 = theta_rad
        .iter()
        .zip(tension_n)
        .map(|(&t, &y)| (fit.eval(t) - y).powi(2))
        .sum();
    Ok(ExpFit {
        r_squared: if sst > 0.0 { 1.0 - sse / sst } else { f64::NAN },
        rmse_n: (sse / tension_n.len() as f64).sqrt(),
        ..fit
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_known_parameters() {
        let th: Vec<f64> = (0..8).map(|k| (5.0 * k as f64).to_radians()).collect();
        let t: Vec<f64> = th
            .iter()
            .map(|&x| 12.0 * (0.4 * x).exp() - 12.0 * (-4.0 * x).exp())
            .collect();
        let f = fit_two_term_exponential(&th, &t).unwrap();
        assert!(f.converged, "{f:?}");
        assert!(f.rmse_n < 1e-8, "{f:?}");
        assert!(
            (f.a - 12.0).abs() < 1e-5 && (f.b - 0.4).abs() < 1e-6,
            "{f:?}"
        );
        assert!(
            (f.c + 12.0).abs() < 1e-5 && (f.d + 4.0).abs() < 1e-5,
            "{f:?}"
        );
        assert!((f.r_squared - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_too_few_or_non_finite_points() {
        assert!(fit_two_term_exponential(&[0.0, 1.0], &[0.0, 1.0]).is_err());
        let e = fit_two_term_exponential(&[0.0, 0.1, 0.2, 0.3, f64::NAN], &[0.0; 5]).unwrap_err();
        assert!(e.to_string().contains("NaN"), "{e}");
    }
}
