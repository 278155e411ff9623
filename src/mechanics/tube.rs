//! Reaction moment M_R of the joint's incompressible neo-Hookean tube (Eqs 3.19–3.21).
//!
//! With t = (D − d)/2, r_c = d/2, R = L/θ and, for a material point at depth c ∈ [0, t] and
//! angle φ ∈ [0, π] of the cross-section,
//!
//! - c' = (t + r_c) − (c + r_c)·cos φ                        (Eq 3.20)
//! - λ  = (R + c')/R = 1 + κ c',  κ = θ/L                   (Eq 3.20)
//! - σ₁ = μ (λ − λ⁻³)                                        (Eq 3.19 with σ₃ = 0)
//! - I(θ) = ∫₀ᵗ ∫₀^π σ₁ · c' · (r_c + c) dφ dc               (Eq 3.21b's integrand with the
//!   area element dA = (r_c + c) dφ dc)
//!
//! the moment is M_R = k · I(θ), where the prefactor k is one of two readings
//! ([`MomentPrefactor`]): `2L` as Eq 3.21b is printed (the default: it reproduces Table 2.8's
//! as-designed tensions and Table 3.6's shape), or `2(r_c + t)` from Eq 3.21a without its `L`.
//!
//! The double integral uses a tensor Gauss–Legendre rule whose nodes, c' and area weights are
//! precomputed per cross-section, so one evaluation is a single pass over the nodes. The order
//! is chosen per cross-section from a ladder (8 × 16 … 32 × 64 points): the first rung whose
//! moment at θ = π and at a small angle agrees with the next rung's to 1e-11 relative, so the
//! rule is converged to better than 1e-9 for every realistic geometry (tested against a
//! 64 × 96 rule) while thin tubes use only 128 nodes. λ − λ⁻³ is evaluated as
//! x(2 + x)(λ² + 1)/λ³ with x = κc' to avoid cancellation, so M_R → 0 continuously (linearly)
//! as θ → 0 with no NaN; θ = 0 gives exactly 0.

use super::error::{modulus, MechanicsError, Result};
use super::geometry::ModuleGeometry;
use crate::numeric::GaussLegendre;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Quadrature orders (wall, angle) tried in turn by [`TubeMoment::new`].
pub const ORDER_LADDER: [(usize, usize); 5] = [(8, 16), (10, 20), (12, 24), (16, 32), (32, 64)];
/// Relative agreement between consecutive rungs that selects a rung.
pub const ORDER_AGREEMENT: f64 = 1e-11;

/// Which prefactor multiplies the section integral I(θ) (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MomentPrefactor {
    /// `M_R = 2 L · I(θ)`, Eq 3.21b as printed. Default.
    #[default]
    JointLength,
    /// `M_R = 2 (r_c + t) · I(θ)`, Eq 3.21a without its factor L.
    TubeRadius,
}

impl MomentPrefactor {
    /// Short name used on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            MomentPrefactor::JointLength => "joint-length",
            MomentPrefactor::TubeRadius => "tube-radius",
        }
    }
}

/// A tube cross-section with its precomputed quadrature, able to evaluate M_R(θ) quickly.
#[derive(Debug, Clone)]
pub struct TubeMoment {
    joint_length_mm: f64,
    prefactor_mm: f64,
    prefactor: MomentPrefactor,
    /// c' at each node (mm).
    c_prime: Vec<f64>,
    /// w_c · w_φ · c' · (r_c + c) at each node (mm³).
    weight: Vec<f64>,
}

impl TubeMoment {
    /// Builds the moment for a module's tube, choosing the quadrature order from
    /// [`ORDER_LADDER`] (see the module docs).
    pub fn new(geometry: &ModuleGeometry, prefactor: MomentPrefactor) -> Result<Self> {
        let mut current =
            Self::with_order(geometry, prefactor, ORDER_LADDER[0].0, ORDER_LADDER[0].1)?;
        for &(w, a) in &ORDER_LADDER[1..] {
            let next = Self::with_order(geometry, prefactor, w, a)?;
            let agree = [PI, 1e-3].iter().all(|&th| {
                let (x, y) = (current.moment_n_mm(th, 1.0), next.moment_n_mm(th, 1.0));
                ((x - y) / y).abs() <= ORDER_AGREEMENT
            });
            if agree {
                return Ok(current);
            }
            current = next;
        }
        Ok(current)
    }

    /// Number of quadrature nodes in use.
    pub fn nodes(&self) -> usize {
        self.c_prime.len()
    }

    /// Builds the moment with an explicit quadrature order (for convergence studies).
    pub fn with_order(
        geometry: &ModuleGeometry,
        prefactor: MomentPrefactor,
        order_wall: usize,
        order_angle: usize,
    ) -> Result<Self> {
        geometry.validate()?;
        let t = geometry.wall_mm();
        let rc = geometry.inner_radius_mm();
        let joint_length_mm = geometry.joint_length_mm();
        let wall = GaussLegendre::cached(order_wall).on_interval(0.0, t);
        let angle = GaussLegendre::cached(order_angle).on_interval(0.0, PI);
        let mut c_prime = Vec::with_capacity(wall.len() * angle.len());
        let mut weight = Vec::with_capacity(wall.len() * angle.len());
        for &(c, wc) in &wall {
            for &(phi, wp) in &angle {
                let cp = (t + rc) - (c + rc) * phi.cos();
                c_prime.push(cp);
                weight.push(wc * wp * cp * (rc + c));
            }
        }
        let prefactor_mm = match prefactor {
            MomentPrefactor::JointLength => 2.0 * joint_length_mm,
            MomentPrefactor::TubeRadius => 2.0 * (rc + t),
        };
        Ok(TubeMoment {
            joint_length_mm,
            prefactor_mm,
            prefactor,
            c_prime,
            weight,
        })
    }

    /// The prefactor reading in use.
    pub fn prefactor(&self) -> MomentPrefactor {
        self.prefactor
    }

    /// Joint (bent tube) length L in mm.
    pub fn joint_length_mm(&self) -> f64 {
        self.joint_length_mm
    }

    /// M_R(θ) in N·mm for shear modulus `mu` (N/mm²), with checked inputs:
    /// θ ∈ [0, π] and μ > 0.
    pub fn moment_checked(&self, theta_rad: f64, mu: f64) -> Result<f64> {
        check_theta(theta_rad)?;
        modulus("mu", mu)?;
        Ok(self.moment_n_mm(theta_rad, mu))
    }

    /// M_R(θ) in N·mm (unchecked fast path; odd in θ).
    #[inline]
    pub fn moment_n_mm(&self, theta_rad: f64, mu: f64) -> f64 {
        self.moment_and_slope(theta_rad, mu).0
    }

    /// (M_R(θ), dM_R/dθ) in (N·mm, N·mm/rad), unchecked; dM_R/dθ is even in θ.
    pub fn moment_and_slope(&self, theta_rad: f64, mu: f64) -> (f64, f64) {
        let kappa = theta_rad.abs() / self.joint_length_mm;
        let mut sum = 0.0;
        let mut dsum = 0.0;
        for (&cp, &w) in self.c_prime.iter().zip(&self.weight) {
            let x = kappa * cp;
            let lam = 1.0 + x;
            let lam2 = lam * lam;
            let inv3 = 1.0 / (lam2 * lam);
            // λ − λ⁻³ = (λ⁴ − 1)/λ³ = x (2 + x)(λ² + 1)/λ³, free of cancellation at small x.
            sum += w * x * (2.0 + x) * (lam2 + 1.0) * inv3;
            // d(λ − λ⁻³)/dλ = 1 + 3λ⁻⁴, dλ/dθ = c'/L.
            dsum += w * cp * (1.0 + 3.0 * inv3 / lam);
        }
        let scale = self.prefactor_mm * mu;
        let m = scale * sum;
        let dm = scale * dsum / self.joint_length_mm;
        (m.copysign(theta_rad), dm)
    }

    /// Small-angle stiffness dM_R/dθ at θ = 0 (N·mm/rad).
    pub fn stiffness_at_zero(&self, mu: f64) -> f64 {
        self.moment_and_slope(0.0, mu).1
    }
}

/// Checks a bend angle for the tube model: finite and within [0, π].
pub fn check_theta(theta_rad: f64) -> Result<()> {
    if !theta_rad.is_finite() || !(0.0..=PI * (1.0 + 1e-12)).contains(&theta_rad) {
        return Err(MechanicsError::AngleOutOfRange {
            theta_deg: theta_rad.to_degrees(),
            max_deg: 180.0,
            reason: "the tube model is defined for 0 ≤ θ ≤ 180°",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nominal(l: f64) -> TubeMoment {
        TubeMoment::new(&ModuleGeometry::nominal(l), MomentPrefactor::JointLength).unwrap()
    }

    #[test]
    fn zero_at_zero_and_continuous_near_zero() {
        let m = nominal(3.0);
        assert_eq!(m.moment_n_mm(0.0, 0.91), 0.0);
        let k = m.stiffness_at_zero(0.91);
        for &th in &[1e-300, 1e-200, 1e-12, 1e-8, 1e-5] {
            let v = m.moment_n_mm(th, 0.91);
            assert!(v.is_finite() && v > 0.0, "θ={th}: {v}");
            assert!(
                ((v / th) - k).abs() / k < 1e-4,
                "θ={th}: slope {} vs {}",
                v / th,
                k
            );
        }
    }

    #[test]
    fn valid_up_to_180_degrees_and_monotone() {
        for &l in &[1.0, 3.0, 6.0, 9.0, 12.0] {
            let m = nominal(l);
            let mut prev = 0.0;
            for i in 1..=1800 {
                let th = PI * i as f64 / 1800.0;
                let (v, dv) = m.moment_and_slope(th, 0.5);
                assert!(v.is_finite() && v > prev, "L={l} θ={th}: {v} after {prev}");
                assert!(dv > 0.0);
                prev = v;
            }
        }
    }

    #[test]
    fn linear_in_mu_and_odd_in_theta() {
        let m = nominal(6.0);
        let a = m.moment_n_mm(0.7, 0.3);
        let b = m.moment_n_mm(0.7, 0.9);
        assert!((b / a - 3.0).abs() < 1e-12);
        assert_eq!(m.moment_n_mm(-0.7, 0.3), -a);
    }

    #[test]
    fn prefactor_readings_differ_by_their_ratio() {
        let g = ModuleGeometry::nominal(6.0);
        let a = TubeMoment::new(&g, MomentPrefactor::JointLength).unwrap();
        let b = TubeMoment::new(&g, MomentPrefactor::TubeRadius).unwrap();
        let r = a.moment_n_mm(1.0, 1.0) / b.moment_n_mm(1.0, 1.0);
        assert!((r - 12.0 / 4.0).abs() < 1e-12, "{r}");
    }

    #[test]
    fn checked_rejects_out_of_range() {
        let m = nominal(3.0);
        assert!(m.moment_checked(-0.1, 1.0).is_err());
        assert!(m.moment_checked(3.2, 1.0).is_err());
        assert!(m.moment_checked(f64::NAN, 1.0).is_err());
        let e = m.moment_checked(1.0, 0.0).unwrap_err().to_string();
        assert!(e.contains("mu = 0"), "{e}");
        assert!(m.moment_checked(PI, 1.0).is_ok());
    }
}
