//! Errors of the mechanics models, each carrying the offending parameter and value.

use thiserror::Error;

/// What went wrong in a mechanics computation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MechanicsError {
    /// A model parameter is outside its valid range.
    #[error("invalid parameter {name} = {value}: {expected}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// Two parameters are inconsistent with each other.
    #[error("invalid geometry: {name_a} = {value_a} and {name_b} = {value_b}: {expected}")]
    Inconsistent {
        name_a: &'static str,
        value_a: f64,
        name_b: &'static str,
        value_b: f64,
        expected: &'static str,
    },
    /// The requested tension cannot be held by the model below its largest valid angle.
    #[error(
        "tension {tension_n} N cannot be reached: the model reaches at most {max_tension_n:.6} N \
         (at {max_angle_deg:.3}°)"
    )]
    TensionUnreachable {
        tension_n: f64,
        max_tension_n: f64,
        max_angle_deg: f64,
    },
    /// The requested tension is below what is needed to start bending (friction or contact).
    #[error("tension {tension_n} N is below the {threshold_n:.6} N needed to start bending")]
    TensionBelowThreshold { tension_n: f64, threshold_n: f64 },
    /// The requested angle is beyond the model's valid range.
    #[error("bend angle {theta_deg}° is outside the model's range [0°, {max_deg:.3}°]: {reason}")]
    AngleOutOfRange {
        theta_deg: f64,
        max_deg: f64,
        reason: &'static str,
    },
    /// A fit or solve did not converge; the report says why.
    #[error("{what} did not converge: {reason}")]
    NotConverged { what: &'static str, reason: String },
}

pub type Result<T> = std::result::Result<T, MechanicsError>;

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(MechanicsError::InvalidParameter {
            name,
            value,
            expected: "must be finite and > 0",
        })
    }
}

/// Checks that `value` is finite and ≥ 0.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(MechanicsError::InvalidParameter {
            name,
            value,
            expected: "must be finite and ≥ 0",
        })
    }
}
