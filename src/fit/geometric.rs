//! Geometric (orthogonal-distance) circle fit by Levenberg–Marquardt.
//!
//! Parametrisation of Karimäki (1991, NIM A305 187): signed curvature κ, direction φ and signed
//! distance of closest approach d to the data centroid. The residual
//! `εᵢ = 2Pᵢ / (1 + √(1 + 2κPᵢ))`, with
//! `Pᵢ = ½κ(xᵢ² + yᵢ²) − (1 + κd)(xᵢ sin φ − yᵢ cos φ) + ½κd² + d`,
//! is the exact signed orthogonal distance and stays finite for κ → 0, so straight joints
//! need no special case.

use super::circle::{hyper, Circle};
use super::FitError;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::{storage::Owned, DVector, Dyn, Point2, Vector3, Vector4, U3};

/// How the Levenberg–Marquardt refinement ended.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometricReport {
    /// Whether Levenberg–Marquardt ended successfully with a fit no worse than the Hyper start
    /// (otherwise the better of start and end is kept).
    pub converged: bool,
    /// Why the refinement stopped, as text (e.g. `converged (ftol …, xtol …)`).
    pub termination: String,
    /// Number of residual evaluations Levenberg–Marquardt used.
    pub evaluations: usize,
    /// RMS orthogonal distance after refinement (mm).
    pub rms_mm: f64,
}

struct Problem {
    /// Points relative to the centroid, divided by `scale`.
    pts: Vec<(f64, f64)>,
    p: Vector3<f64>,
}

impl Problem {
    fn terms(&self, x: f64, y: f64) -> (f64, f64, [f64; 3]) {
        let (k, phi, d) = (self.p[0], self.p[1], self.p[2]);
        let (s, c) = phi.sin_cos();
        let u = x * s - y * c;
        let z = x * x + y * y;
        let pv = 0.5 * k * z - (1.0 + k * d) * u + 0.5 * k * d * d + d;
        let q = (1.0 + 2.0 * k * pv).max(1e-24).sqrt();
        let eps = 2.0 * pv / (1.0 + q);
        let de_dp = 2.0 / (1.0 + q) - 2.0 * pv / (1.0 + q).powi(2) * (k / q);
        let de_dk_explicit = -2.0 * pv / (1.0 + q).powi(2) * (pv / q);
        let dp_dk = 0.5 * z - d * u + 0.5 * d * d;
        let dp_dphi = -(1.0 + k * d) * (x * c + y * s);
        let dp_dd = -k * u + k * d + 1.0;
        (
            eps,
            pv,
            [
                de_dp * dp_dk + de_dk_explicit,
                de_dp * dp_dphi,
                de_dp * dp_dd,
            ],
        )
    }
}

impl LeastSquaresProblem<f64, Dyn, U3> for Problem {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U3>;
    type ParameterStorage = Owned<f64, U3>;

    fn set_params(&mut self, x: &Vector3<f64>) {
        self.p = *x;
    }
    fn params(&self) -> Vector3<f64> {
        self.p
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        Some(DVector::from_iterator(
            self.pts.len(),
            self.pts.iter().map(|&(x, y)| self.terms(x, y).0),
        ))
    }
    fn jacobian(&self) -> Option<nalgebra::OMatrix<f64, Dyn, U3>> {
        let mut j = nalgebra::OMatrix::<f64, Dyn, U3>::zeros(self.pts.len());
        for (i, &(x, y)) in self.pts.iter().enumerate() {
            let g = self.terms(x, y).2;
            for c in 0..3 {
                j[(i, c)] = g[c];
            }
        }
        Some(j)
    }
}

/// (κ, φ, d) from a normalised algebraic circle whose origin is the centroid, in scaled units.
fn karimaki_from(a: Vector4<f64>) -> Vector3<f64> {
    let (aa, b, c, d) = (a[0], a[1], a[2], a[3]);
    // A = κ/2, B = −(1+κd) sin φ, C = (1+κd) cos φ, D = ½κd² + d (normalised form).
    let s = (1.0 + 4.0 * aa * d).max(0.0).sqrt();
    Vector3::new(2.0 * aa, (-b).atan2(c), 2.0 * d / (1.0 + s))
}

fn coeffs_from(p: Vector3<f64>) -> Vector4<f64> {
    let (k, phi, d) = (p[0], p[1], p[2]);
    Vector4::new(
        0.5 * k,
        -(1.0 + k * d) * phi.sin(),
        (1.0 + k * d) * phi.cos(),
        0.5 * k * d * d + d,
    )
}

/// Geometric fit started from the Hyper fit. Non-convergence is reported, not an error: the
/// returned circle is then the best point reached.
pub fn geometric(points: &[Point2<f64>]) -> Result<(Circle, GeometricReport), FitError> {
    let start = hyper(points)?;
    let o = start.origin;
    let n = points.len() as f64;
    let scale = (points.iter().map(|p| (p - o).norm_squared()).sum::<f64>() / n).sqrt();
    // Start coefficients in scaled units: A·s, B, C, D/s.
    let a = start.coeffs;
    let a_scaled = Vector4::new(a[0] * scale, a[1], a[2], a[3] / scale);
    let problem = Problem {
        pts: points
            .iter()
            .map(|p| ((p.x - o.x) / scale, (p.y - o.y) / scale))
            .collect(),
        p: karimaki_from(a_scaled),
    };
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(200)
        .minimize(problem);
    let c = coeffs_from(problem.p);
    let fitted = Circle::from_coeffs(o, Vector4::new(c[0] / scale, c[1], c[2], c[3] * scale));
    let (circle, converged) = match fitted {
        Some(f)
            if report.termination.was_successful()
                && f.rms_mm(points) <= start.rms_mm(points) * (1.0 + 1e-6) + 1e-12 =>
        {
            (f, true)
        }
        // Keep the better of the start and the end point.
        Some(f) if f.rms_mm(points) < start.rms_mm(points) => (f, false),
        _ => (start, false),
    };
    let termination = match &report.termination {
        TerminationReason::Converged { ftol, xtol } => {
            format!("converged (ftol {ftol}, xtol {xtol})")
        }
        other => format!("{other:?}"),
    };
    let rms_mm = circle.rms_mm(points);
    Ok((
        circle,
        GeometricReport {
            converged,
            termination,
            evaluations: report.number_of_evaluations,
            rms_mm,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_matches_finite_differences() {
        let pts = vec![(0.3, -0.2), (-1.1, 0.4), (0.9, 1.3), (2.0, -0.7)];
        for p in [
            Vector3::new(0.7, 0.4, -0.3),
            Vector3::new(0.0, -1.2, 0.5),
            Vector3::new(-2.0, 2.5, 0.1),
        ] {
            let mut pr = Problem {
                pts: pts.clone(),
                p,
            };
            let j = pr.jacobian().unwrap();
            let h = 1e-6;
            for c in 0..3 {
                let mut e = Vector3::zeros();
                e[c] = h;
                pr.set_params(&(p + e));
                let rp = pr.residuals().unwrap();
                pr.set_params(&(p - e));
                let rm = pr.residuals().unwrap();
                pr.set_params(&p);
                let fd = (rp - rm) / (2.0 * h);
                for i in 0..pts.len() {
                    assert!(
                        (j[(i, c)] - fd[i]).abs() < 1e-6,
                        "param {c} point {i}: {} vs {}",
                        j[(i, c)],
                        fd[i]
                    );
                }
            }
        }
    }

    #[test]
    fn karimaki_round_trip() {
        let p = Vector3::new(0.8, 0.3, -0.4);
        let back = karimaki_from(coeffs_from(p));
        assert!((back - p).norm() < 1e-12, "{back:?}");
    }
}
