//! From a predicted print deviation to the link-length deviations Δν = (ΔL_v, Δl_J1, Δl_J2) of
//! the kinematic pose-error analysis (Eqs 3.2–3.5, Table 3.2).
//!
//! The print model predicts only the vertebra **diameter** (Eq 2.7). The dissertation attributes
//! its deviation to resin shrinkage during curing (§2.7.3); taken as isotropic, the diameter's
//! scale s = d_predicted / d_design applies to every printed length, so
//! Δν = (s − 1)·ν_nominal for the vertebra length L_v and the link lengths l_J1, l_J2. This is an
//! assumption of this tool, not a measurement: the lengths were not measured in §2.7. Signs are
//! kept (negative = shrinkage); Table 3.2 uses magnitudes.
//!
//! The pose error itself belongs to the kinematics module; this module hands the deviations to any
//! [`PoseErrorModel`] (a closure works), so it does not depend on how the pose error is computed.
//! With `pose-error` on the command line, pass the three `delta_*_mm` values of
//! `print-model predict --deviations` as its ΔL_v, Δl_J1, Δl_J2 inputs.

use super::error::{PrintingError, Result};
use super::model::{PrintSettings, ResolvedModel};
use serde::Serialize;

/// As-designed diameter of the test vertebra (§2.7.3: "as-designed diameter 3mm").
pub const DESIGN_DIAMETER_MM: f64 = 3.0;

/// Nominal printed lengths the scale is applied to (defaults: Table 2.2, 3 mm joint, l_J = L/2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NominalLinks {
    /// As-designed vertebra diameter d_design (mm; default 3).
    pub design_diameter_mm: f64,
    /// Nominal vertebra length L_v (mm; default 5, Table 2.2).
    pub vertebra_length_mm: f64,
    /// Nominal top link length l_J1 (mm; default 1.5 = L/2 of the 3 mm joint).
    pub l_j1_mm: f64,
    /// Nominal base link length l_J2 (mm; default 1.5 = L/2 of the 3 mm joint).
    pub l_j2_mm: f64,
}

impl Default for NominalLinks {
    fn default() -> Self {
        NominalLinks {
            design_diameter_mm: DESIGN_DIAMETER_MM,
            vertebra_length_mm: 5.0,
            l_j1_mm: 1.5,
            l_j2_mm: 1.5,
        }
    }
}

/// Link-length deviations implied by a predicted diameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinkDeviations {
    /// Diameter predicted by Eq 2.7 (mm).
    pub predicted_diameter_mm: f64,
    /// d_predicted / d_design.
    pub scale: f64,
    /// ΔL_v = (s − 1)·L_v (mm; negative = shrinkage).
    pub delta_vertebra_length_mm: f64,
    /// Δl_J1 = (s − 1)·l_J1 (mm; negative = shrinkage).
    pub delta_l_j1_mm: f64,
    /// Δl_J2 = (s − 1)·l_J2 (mm; negative = shrinkage).
    pub delta_l_j2_mm: f64,
}

impl LinkDeviations {
    /// (ΔL_v, Δl_J1, Δl_J2) in Table 3.2's order, mm.
    pub fn as_array(&self) -> [f64; 3] {
        [
            self.delta_vertebra_length_mm,
            self.delta_l_j1_mm,
            self.delta_l_j2_mm,
        ]
    }
}

/// Isotropic-scale deviations for a predicted diameter (module docs).
pub fn isotropic_deviations(
    predicted_diameter_mm: f64,
    nominal: &NominalLinks,
) -> Result<LinkDeviations> {
    for (name, v) in [
        ("design_diameter_mm", nominal.design_diameter_mm),
        ("vertebra_length_mm", nominal.vertebra_length_mm),
        ("l_j1_mm", nominal.l_j1_mm),
        ("l_j2_mm", nominal.l_j2_mm),
        ("predicted_diameter_mm", predicted_diameter_mm),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(PrintingError::InvalidParameter {
                name: name.into(),
                value: v.to_string(),
                expected: "finite and > 0".into(),
            });
        }
    }
    let s = predicted_diameter_mm / nominal.design_diameter_mm;
    Ok(LinkDeviations {
        predicted_diameter_mm,
        scale: s,
        delta_vertebra_length_mm: (s - 1.0) * nominal.vertebra_length_mm,
        delta_l_j1_mm: (s - 1.0) * nominal.l_j1_mm,
        delta_l_j2_mm: (s - 1.0) * nominal.l_j2_mm,
    })
}

/// A pose-error computation from Δν = (ΔL_v, Δl_J1, Δl_J2) in mm. Closures implement it.
pub trait PoseErrorModel {
    /// What a successful computation returns.
    type Output;
    /// Why a computation failed.
    type Error;
    /// The pose error for the deviations (ΔL_v, Δl_J1, Δl_J2), mm.
    fn pose_error(
        &self,
        deviations_mm: &[f64; 3],
    ) -> std::result::Result<Self::Output, Self::Error>;
}

impl<F, T, E> PoseErrorModel for F
where
    F: Fn(&[f64; 3]) -> std::result::Result<T, E>,
{
    type Output = T;
    type Error = E;
    fn pose_error(&self, d: &[f64; 3]) -> std::result::Result<T, E> {
        self(d)
    }
}

/// One setting's predicted diameter, deviations and the pose error they imply.
#[derive(Debug, Clone, PartialEq)]
pub struct ImpliedPoseError<T, E> {
    /// The print setting (a level per factor).
    pub settings: PrintSettings,
    /// The deviations its predicted diameter implies.
    pub deviations: LinkDeviations,
    /// The pose error the deviations give, or why it could not be computed.
    pub pose_error: std::result::Result<T, E>,
}

/// The pose error each print setting implies: Eq 2.7's diameter → [`isotropic_deviations`] →
/// `pose`. `model` must have an equation for `diameter_mm`.
pub fn implied_pose_errors<M: PoseErrorModel>(
    model: &ResolvedModel,
    settings: &[PrintSettings],
    nominal: &NominalLinks,
    pose: &M,
) -> Result<Vec<ImpliedPoseError<M::Output, M::Error>>> {
    let eq =
        model
            .set
            .equation_index("diameter_mm")
            .ok_or_else(|| PrintingError::InvalidParameter {
                name: "coefficients".into(),
                value: model.set.source.clone(),
                expected: "an equation for diameter_mm (Eq 2.7)".into(),
            })?;
    settings
        .iter()
        .map(|s| {
            let deviations = isotropic_deviations(model.predict(eq, s)?, nominal)?;
            Ok(ImpliedPoseError {
                settings: s.clone(),
                deviations,
                pose_error: pose.pose_error(&deviations.as_array()),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_applies_to_every_length() {
        let d = isotropic_deviations(2.97, &NominalLinks::default()).unwrap();
        assert!((d.scale - 0.99).abs() < 1e-12);
        assert!((d.delta_vertebra_length_mm + 0.05).abs() < 1e-12);
        assert!((d.delta_l_j1_mm + 0.015).abs() < 1e-12 && (d.delta_l_j2_mm + 0.015).abs() < 1e-12);
        assert!(isotropic_deviations(f64::NAN, &NominalLinks::default()).is_err());
    }
}
