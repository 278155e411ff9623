//! Experimental modulus μ_exp of each single-module point: the μ for which the quasi-static model
//! (Eqs 3.21–3.23) holds the measured case-averaged angle at the applied tension (Section 4.2).
//!
//! The root is found by Brent's method on μ ∈ [1e-6, 1e3] N/mm²; T(θ; μ) is increasing in μ, so
//! a bracket either exists or the point cannot be explained (angle beyond the model's range, a
//! straight joint under load, a tension below the weight/contact share) and is reported with its
//! reason instead of being dropped silently.

use super::data::AveragedPoint;
use crate::mechanics::{Loads, ModuleDimensions, QuasiStatic, QuasiStaticOptions};
use crate::numeric::brent_root;
use serde::Serialize;

/// Smallest and largest modulus searched (N/mm²).
pub const MU_BRACKET: (f64, f64) = (1e-6, 1e3);

/// A point with its experimental modulus.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModulusPoint {
    /// Joint length L (mm).
    pub length_mm: f64,
    /// Applied tendon tension (N).
    pub tension_n: f64,
    /// Case-averaged bend angle (°).
    pub bend_deg: f64,
    /// Experimental modulus μ_exp (N/mm²) that makes the model hold `bend_deg` at `tension_n`.
    pub mu_exp: f64,
    /// The cases' angles (°).
    pub cases_deg: Vec<f64>,
    /// The module the point was measured with, and modelled with.
    pub module: ModuleDimensions,
}

impl ModulusPoint {
    /// The case-averaged bend angle θ in radians (the unit Eq 4.5 takes).
    pub fn theta_rad(&self) -> f64 {
        self.bend_deg.to_radians()
    }
}

/// A point the model cannot explain, with the reason.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Unexplained {
    /// Joint length L (mm).
    pub length_mm: f64,
    /// Applied tendon tension (N).
    pub tension_n: f64,
    /// Case-averaged bend angle (°).
    pub bend_deg: f64,
    /// Why no modulus explains the point (e.g. angle beyond the model's limit).
    pub reason: String,
    /// The module the point was measured with.
    pub module: ModuleDimensions,
}

/// How a module is modelled for the inversion: loads and readings of the equations. The
/// geometry is each point's own ([`AveragedPoint::module`]); `module` is the geometry of
/// [`InversionModel::model`], for callers that evaluate the model without a point (default Table 2.2).
#[derive(Debug, Clone, Copy, Default)]
pub struct InversionModel {
    /// Module dimensions used by [`InversionModel::model`] (default: Table 2.2's nominal module).
    pub module: ModuleDimensions,
    /// External loads (vertebra weight, gravity, …) in the model.
    pub loads: Loads,
    /// Which readings of the printed equations the model uses.
    pub options: QuasiStaticOptions,
}

impl InversionModel {
    /// The spec with `module` as the geometry of [`InversionModel::model`].
    pub fn with_module(module: ModuleDimensions) -> Self {
        InversionModel {
            module,
            ..InversionModel::default()
        }
    }

    /// The quasi-static model of length `length_mm` at modulus `mu`, with [`InversionModel::module`].
    pub fn model(
        &self,
        length_mm: f64,
        mu: f64,
    ) -> Result<QuasiStatic, crate::mechanics::MechanicsError> {
        self.model_of(&self.module, length_mm, mu)
    }

    /// The quasi-static model of a module `module` of joint length `length_mm` at modulus `mu`
    /// (l₁ = l₂ = L/2).
    pub fn model_of(
        &self,
        module: &ModuleDimensions,
        length_mm: f64,
        mu: f64,
    ) -> Result<QuasiStatic, crate::mechanics::MechanicsError> {
        QuasiStatic::new(module.geometry(length_mm), mu, self.loads, self.options)
    }

    /// μ_exp for one point of a module `module`, or why there is none.
    pub fn invert(
        &self,
        module: &ModuleDimensions,
        length_mm: f64,
        tension_n: f64,
        bend_deg: f64,
    ) -> Result<f64, String> {
        let theta = bend_deg.to_radians();
        if bend_deg <= 0.0 {
            return Err("bend angle is 0°: a straight joint gives no modulus".into());
        }
        let probe = self
            .model_of(module, length_mm, 1.0)
            .map_err(|e| e.to_string())?;
        if theta >= probe.max_angle_rad() {
            return Err(format!(
                "bend angle {bend_deg}° is beyond the model's {:.2}° limit",
                probe.max_angle_rad().to_degrees()
            ));
        }
        let f = |mu: f64| match self
            .model_of(module, length_mm, mu)
            .and_then(|m| m.tension_n(theta))
        {
            Ok(t) => t - tension_n,
            Err(_) => f64::NAN,
        };
        brent_root(f, MU_BRACKET.0, MU_BRACKET.1, 1e-12, 200)
            .map(|r| r.x)
            .map_err(|e| {
                format!(
                    "no modulus in [{}, {}] N/mm² holds {bend_deg}° at {tension_n} N ({e})",
                    MU_BRACKET.0, MU_BRACKET.1
                )
            })
    }
}

/// A bench rig's `[module]` (rig.toml) as the models' dimensions: the geometry a dataset was
/// measured with is the geometry modelled.
impl From<&crate::dataset::ModuleSpec> for ModuleDimensions {
    fn from(m: &crate::dataset::ModuleSpec) -> Self {
        ModuleDimensions {
            vertebra_length_mm: m.vertebra_length_mm,
            vertebra_diameter_mm: m.vertebra_diameter_mm,
            tube_outer_diameter_mm: m.tube_outer_diameter_mm,
            tendon_offset_mm: m.tendon_offset_mm,
        }
    }
}

/// Inverts every averaged point; unexplained points are returned separately.
pub fn invert_points(
    points: &[AveragedPoint],
    spec: &InversionModel,
) -> (Vec<ModulusPoint>, Vec<Unexplained>) {
    let mut ok = Vec::new();
    let mut bad = Vec::new();
    for p in points {
        match spec.invert(&p.module, p.length_mm, p.tension_n, p.bend_deg) {
            Ok(mu_exp) => ok.push(ModulusPoint {
                length_mm: p.length_mm,
                tension_n: p.tension_n,
                bend_deg: p.bend_deg,
                mu_exp,
                cases_deg: p.cases_deg.clone(),
                module: p.module,
            }),
            Err(reason) => bad.push(Unexplained {
                length_mm: p.length_mm,
                tension_n: p.tension_n,
                bend_deg: p.bend_deg,
                reason,
                module: p.module,
            }),
        }
    }
    (ok, bad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inversion_recovers_the_modulus() {
        let spec = InversionModel::default();
        let m = spec.model(6.0, 0.31).unwrap();
        let t = m.tension_n(0.4).unwrap();
        let mu = spec
            .invert(&spec.module, 6.0, t, 0.4f64.to_degrees())
            .unwrap();
        assert!((mu - 0.31).abs() < 1e-10, "{mu}");
    }

    /// Points beyond the former 90° + atan(r_T/l₂) limit (123.7° at 3 mm) and below the arm's
    /// zero 180° − atan(r_T/l₂) (146.3°) are inverted.
    #[test]
    fn large_angles_below_the_arm_zero_are_inverted() {
        let spec = InversionModel::default();
        for deg in [125.0f64, 130.0, 145.0] {
            let t = spec
                .model(3.0, 0.22)
                .unwrap()
                .tension_n(deg.to_radians())
                .unwrap();
            let mu = spec.invert(&spec.module, 3.0, t, deg).unwrap();
            assert!((mu - 0.22).abs() < 1e-9, "{deg}°: {mu}");
        }
    }

    #[test]
    fn unexplainable_points_say_why() {
        let spec = InversionModel::default();
        let m = &spec.module;
        assert!(spec
            .invert(m, 3.0, 4.0, 0.0)
            .unwrap_err()
            .contains("straight"));
        assert!(spec
            .invert(m, 3.0, 4.0, 170.0)
            .unwrap_err()
            .contains("limit"));
        assert!(spec
            .invert(m, 3.0, 1e9, 1.0)
            .unwrap_err()
            .contains("no modulus"));
    }
}
