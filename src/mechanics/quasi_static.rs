//! Quasi-static single-module model (Eqs 3.22–3.23): the tendon tension that holds a bend angle,
//! and its inverse.
//!
//! Moment balance of the distal vertebra about the joint (Eq 3.23c):
//!
//! `T · a(θ) = M_R(θ) − s·W·(l₂ + l_v/2)·sin θ + F_C · d/2`
//!
//! where `M_R` is the tube moment ([`TubeMoment`], Eq 3.21), `s` the gravity sign
//! ([`Gravity`](super::Gravity)), `W` the vertebra weight acting at the distal vertebra's centre
//! (P_JW), `F_C` the tip contact force at the vertebra rim r_FC = d/2, and `a(θ)` the tendon
//! moment arm ([`TendonArm`]). With the tendon attached at P = (−r_T, l₂) on the distal vertebra
//! and pulling along (−sin θ, −cos θ) — Eq 3.23c's force components — the arm is
//! `a = r_T cos θ + l₂ sin θ`. At θ = 90° this is l₂, which is the reading that reproduces
//! Table 2.8 (T = M_R / l₂). Written as `a = √(r_T² + l₂²)·sin(θ + atan(r_T / l₂))`, this arm
//! vanishes at θ = 180° − atan(r_T / l₂) (146.3° for the nominal 3 mm module, 170.5° for 12 mm):
//! beyond that no tension can hold the bend and the model reports the angle as out of range.

use super::error::{modulus, positive, MechanicsError, Result};
use super::geometry::{Loads, ModuleGeometry};
use super::tube::{MomentPrefactor, TubeMoment};
use crate::numeric::brent_root;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How the tendon's moment arm about the joint depends on the bend angle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TendonArm {
    /// `r_T cos θ + l₂ sin θ`: tendon line at the full bend angle (Eq 3.23c). Quasi-static default.
    FullAngle,
    /// `r_T cos(θ/2) + l₂ sin(θ/2)`: tendon along the chord at θ/2 (Eq 3.25's T_i). Virtual-work
    /// default.
    HalfAngle,
    /// `r_T`: the constant offset, the reading `T = M_R' / r_T` with Eq 3.21a's prefactor.
    Offset,
}

impl TendonArm {
    /// Arm a(θ) in mm and its derivative da/dθ.
    #[inline]
    pub fn arm_and_slope(self, geometry: &ModuleGeometry, theta_rad: f64) -> (f64, f64) {
        let (r, l2) = (geometry.tendon_offset_mm, geometry.l2_mm);
        match self {
            TendonArm::FullAngle => {
                let (s, c) = theta_rad.sin_cos();
                (r * c + l2 * s, -r * s + l2 * c)
            }
            TendonArm::HalfAngle => {
                let (s, c) = (0.5 * theta_rad).sin_cos();
                (r * c + l2 * s, 0.5 * (-r * s + l2 * c))
            }
            TendonArm::Offset => (r, 0.0),
        }
    }

    /// Largest angle in [0, π] with a positive arm.
    pub fn max_angle_rad(self, geometry: &ModuleGeometry) -> f64 {
        match self {
            // r_T cos θ + l₂ sin θ = √(r_T² + l₂²) sin(θ + atan(r_T/l₂)): zero at π − atan(r_T/l₂).
            TendonArm::FullAngle => PI - (geometry.tendon_offset_mm / geometry.l2_mm).atan(),
            TendonArm::HalfAngle | TendonArm::Offset => PI,
        }
    }

    /// Short name used on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            TendonArm::FullAngle => "full-angle",
            TendonArm::HalfAngle => "half-angle",
            TendonArm::Offset => "offset",
        }
    }
}

/// Which readings of the printed equations the quasi-static model uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct QuasiStaticOptions {
    /// Which prefactor multiplies the tube's section integral I(θ) (Eq 3.21a or 3.21b).
    pub prefactor: MomentPrefactor,
    /// How the tendon's moment arm depends on the bend angle ([`TendonArm`]).
    pub arm: TendonArm,
}

impl Default for QuasiStaticOptions {
    fn default() -> Self {
        QuasiStaticOptions {
            prefactor: MomentPrefactor::JointLength,
            arm: TendonArm::FullAngle,
        }
    }
}

impl QuasiStaticOptions {
    /// The other reading that reproduces Table 2.8: Eq 3.21a's prefactor with arm r_T.
    pub fn eq_3_21a() -> Self {
        QuasiStaticOptions {
            prefactor: MomentPrefactor::TubeRadius,
            arm: TendonArm::Offset,
        }
    }
}

/// Number of samples used to bracket θ(T) before Brent's method refines it.
const BRACKET_SAMPLES: usize = 24;

/// A single module under quasi-static load.
#[derive(Debug, Clone)]
pub struct QuasiStatic {
    geometry: ModuleGeometry,
    mu: f64,
    loads: Loads,
    options: QuasiStaticOptions,
    tube: TubeMoment,
    max_angle_rad: f64,
}

impl QuasiStatic {
    /// Validates the inputs and precomputes the tube's quadrature.
    pub fn new(
        geometry: ModuleGeometry,
        mu: f64,
        loads: Loads,
        options: QuasiStaticOptions,
    ) -> Result<Self> {
        geometry.validate()?;
        modulus("mu", mu)?;
        loads.validate()?;
        let tube = TubeMoment::new(&geometry, options.prefactor)?;
        let max_angle_rad = options.arm.max_angle_rad(&geometry);
        Ok(QuasiStatic {
            geometry,
            mu,
            loads,
            options,
            tube,
            max_angle_rad,
        })
    }

    /// The module's geometry.
    pub fn geometry(&self) -> &ModuleGeometry {
        &self.geometry
    }

    /// Shear modulus μ (N/mm²).
    pub fn mu(&self) -> f64 {
        self.mu
    }

    /// Largest bend angle the model can hold (rad).
    pub fn max_angle_rad(&self) -> f64 {
        self.max_angle_rad
    }

    /// Tension (N) needed to hold `theta_rad`, checked: θ ∈ [0, max_angle).
    pub fn tension_n(&self, theta_rad: f64) -> Result<f64> {
        if !theta_rad.is_finite() || theta_rad < 0.0 || theta_rad >= self.max_angle_rad {
            return Err(MechanicsError::AngleOutOfRange {
                theta_deg: theta_rad.to_degrees(),
                max_deg: self.max_angle_rad.to_degrees(),
                reason: "the tendon's moment arm vanishes at the upper limit (Eq 3.23c)",
            });
        }
        Ok(self.tension_unchecked(theta_rad))
    }

    /// Tension and its derivative dT/dθ (N, N/rad), unchecked.
    pub fn tension_and_slope(&self, theta_rad: f64) -> (f64, f64) {
        let (m, dm) = self.tube.moment_and_slope(theta_rad, self.mu);
        let h = self.geometry.l2_mm + 0.5 * self.geometry.vertebra_length_mm;
        let sw = self.loads.gravity.sign() * self.loads.vertebra_weight_n * h;
        let (s, c) = theta_rad.sin_cos();
        let contact = self.loads.contact_force_n * self.geometry.inner_radius_mm();
        let num = m - sw * s + contact;
        let dnum = dm - sw * c;
        let (a, da) = self.options.arm.arm_and_slope(&self.geometry, theta_rad);
        (num / a, (dnum * a - num * da) / (a * a))
    }

    fn tension_unchecked(&self, theta_rad: f64) -> f64 {
        self.tension_and_slope(theta_rad).0
    }

    /// Bend angle (rad) reached at tension `tension_n`: the smallest θ with T(θ) = T, found by
    /// bracketing on a grid and refining with Brent's method to 1e-12 rad.
    pub fn bend_angle_rad(&self, tension_n: f64) -> Result<f64> {
        positive("tension_n", tension_n)?;
        let t0 = self.tension_unchecked(0.0);
        if tension_n < t0 {
            return Err(MechanicsError::TensionBelowThreshold {
                tension_n,
                threshold_n: t0,
            });
        }
        let hi = self.max_angle_rad * (1.0 - 1e-9);
        let f = |th: f64| self.tension_unchecked(th) - tension_n;
        let mut prev = 0.0;
        let mut best = (t0, 0.0);
        for k in 1..=BRACKET_SAMPLES {
            let th = hi * k as f64 / BRACKET_SAMPLES as f64;
            let t = self.tension_unchecked(th);
            if t > best.0 {
                best = (t, th);
            }
            if t >= tension_n {
                let root = brent_root(f, prev, th, 1e-12, 200).map_err(|e| {
                    MechanicsError::NotConverged {
                        what: "θ(T) root find",
                        reason: e.to_string(),
                    }
                })?;
                return Ok(root.x);
            }
            prev = th;
        }
        Err(MechanicsError::TensionUnreachable {
            tension_n,
            max_tension_n: best.0,
            max_angle_deg: best.1.to_degrees(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::Gravity;
    use std::f64::consts::FRAC_PI_2;

    fn qs(l: f64, mu: f64) -> QuasiStatic {
        QuasiStatic::new(
            ModuleGeometry::nominal(l),
            mu,
            Loads::default(),
            Default::default(),
        )
        .unwrap()
    }

    /// Table 2.8, as designed: 11.38 N (μ = 0.22) and 103.5 N (μ = 2) at 90°, L = 3 mm.
    #[test]
    fn table_2_8_as_designed_both_readings() {
        for opts in [
            QuasiStaticOptions::default(),
            QuasiStaticOptions::eq_3_21a(),
        ] {
            for (mu, paper) in [(0.22, 11.38), (2.0, 103.5)] {
                let m = QuasiStatic::new(ModuleGeometry::nominal(3.0), mu, Loads::default(), opts)
                    .unwrap();
                let t = m.tension_n(FRAC_PI_2).unwrap();
                assert!(
                    (t / paper - 1.0).abs() < 0.005,
                    "{opts:?} μ={mu}: {t} N vs {paper}"
                );
            }
        }
    }

    #[test]
    fn zero_angle_needs_zero_tension_and_inverse_round_trips() {
        let m = qs(6.0, 0.91);
        assert_eq!(m.tension_n(0.0).unwrap(), 0.0);
        for &deg in &[0.01f64, 1.0, 10.0, 45.0, 90.0, 105.0, 130.0, 145.0] {
            let th = deg.to_radians();
            let t = m.tension_n(th).unwrap();
            let back = m.bend_angle_rad(t).unwrap();
            assert!((back - th).abs() < 1e-10, "{deg}°: {back} rad");
        }
    }

    #[test]
    fn tension_is_proportional_to_mu() {
        let a = qs(3.0, 0.45).tension_n(0.6).unwrap();
        let b = qs(3.0, 1.8).tension_n(0.6).unwrap();
        assert!((b / a - 4.0).abs() < 1e-9, "{}", b / a);
    }

    #[test]
    fn angle_beyond_arm_limit_is_an_error() {
        let m = qs(3.0, 0.91);
        let lim = m.max_angle_rad().to_degrees();
        // a = r_T cos θ + l₂ sin θ with r_T = 1, l₂ = 1.5 vanishes at 180° − atan(1/1.5).
        assert!((lim - (180.0 - (1.0f64 / 1.5).atan().to_degrees())).abs() < 1e-9);
        let (a, _) = TendonArm::FullAngle.arm_and_slope(m.geometry(), m.max_angle_rad());
        assert!(a.abs() < 1e-12, "arm at the limit: {a} mm");
        let (a, _) = TendonArm::FullAngle.arm_and_slope(m.geometry(), m.max_angle_rad() - 1e-6);
        assert!(a > 0.0, "arm just below the limit: {a} mm");
        let e = m.tension_n(PI).unwrap_err().to_string();
        assert!(e.contains("180") && e.contains("146.31"), "{e}");
        assert!(m.tension_n(-0.1).is_err());
        assert!(m.tension_n(f64::NAN).is_err());
    }

    /// Independent evaluation: T = 2L·μ·I(θ)/a(θ) with I(θ) = ∫₀ᵗ∫₀^π (λ − λ⁻³)·c'·(r_c + c) dφ dc
    /// integrated here by composite Simpson (400 × 400 panels, error ≪ 1e-9 relative) with λ − λ⁻³
    /// written out directly — no shared code with the model's Gauss–Legendre tube. Up to the arm's
    /// zero (146.31° at 3 mm, 170.54° at 12 mm), including angles the former 90° + atan(r_T/l₂)
    /// limit refused. Tolerance 1e-8 relative.
    #[test]
    fn tension_near_the_arm_limit_matches_direct_quadrature() {
        fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
            let h = (b - a) / n as f64;
            let mut s = f(a) + f(b);
            for i in 1..n {
                s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(a + h * i as f64);
            }
            s * h / 3.0
        }
        let direct = |l: f64, mu: f64, theta_deg: f64| {
            let (t, rc, r_t, l2) = (0.5, 1.5, 1.0, l / 2.0);
            let th = theta_deg.to_radians();
            let k = th / l;
            let i = simpson(
                |c| {
                    simpson(
                        |phi| {
                            let cp = (t + rc) - (c + rc) * phi.cos();
                            let lam = 1.0 + k * cp;
                            (lam - lam.powi(-3)) * cp * (rc + c)
                        },
                        0.0,
                        PI,
                        400,
                    )
                },
                0.0,
                t,
                400,
            );
            2.0 * l * mu * i / (r_t * th.cos() + l2 * th.sin())
        };
        for (l, deg) in [
            (3.0, 124.0f64),
            (3.0, 130.0),
            (3.0, 140.0),
            (3.0, 146.0),
            (3.0, 146.3),
            (12.0, 110.0),
            (12.0, 160.0),
            (12.0, 170.5),
        ] {
            let m = qs(l, 0.22);
            let got = m.tension_n(deg.to_radians()).unwrap();
            let want = direct(l, 0.22, deg);
            assert!(
                (got / want - 1.0).abs() < 1e-8,
                "L {l} mm, θ {deg}°: {got} N vs direct {want} N"
            );
            let back = m.bend_angle_rad(got).unwrap().to_degrees();
            assert!(
                (back - deg).abs() < 1e-8,
                "L {l} mm: θ(T) {back}° vs {deg}°"
            );
        }
        // The numbers: 43.6 N at 130° (3 mm, μ 0.22).
        let t = qs(3.0, 0.22).tension_n(130f64.to_radians()).unwrap();
        assert!((t - 43.5945).abs() < 1e-3, "{t} N");
    }

    #[test]
    fn unreachable_and_bad_tensions_are_errors() {
        let m = QuasiStatic::new(
            ModuleGeometry::nominal(3.0),
            0.91,
            Loads::default(),
            QuasiStaticOptions {
                prefactor: MomentPrefactor::JointLength,
                arm: TendonArm::Offset,
            },
        )
        .unwrap();
        let e = m.bend_angle_rad(1e6).unwrap_err();
        assert!(
            matches!(e, MechanicsError::TensionUnreachable { .. }),
            "{e}"
        );
        assert!(m
            .bend_angle_rad(-1.0)
            .unwrap_err()
            .to_string()
            .contains("tension_n = -1"));
        assert!(m.bend_angle_rad(f64::INFINITY).is_err());
    }

    #[test]
    fn contact_force_sets_a_threshold_and_weight_changes_little() {
        let mut loads = Loads {
            contact_force_n: 0.5,
            ..Loads::default()
        };
        let m = QuasiStatic::new(
            ModuleGeometry::nominal(3.0),
            0.91,
            loads,
            Default::default(),
        )
        .unwrap();
        let e = m.bend_angle_rad(0.1).unwrap_err();
        assert!(
            matches!(e, MechanicsError::TensionBelowThreshold { .. }),
            "{e}"
        );
        // Section 3.3.2: the weight changes the tension by ≈ 0.01–0.03 %.
        loads.contact_force_n = 0.0;
        loads.gravity = Gravity::Assisting;
        let w = QuasiStatic::new(
            ModuleGeometry::nominal(3.0),
            0.91,
            loads,
            Default::default(),
        )
        .unwrap();
        let t0 = qs(3.0, 0.91).tension_n(0.5).unwrap();
        let tw = w.tension_n(0.5).unwrap();
        let rel = (t0 - tw) / t0;
        assert!(rel > 0.0 && rel < 1e-3, "relative change {rel}");
    }
}
