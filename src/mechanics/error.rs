//! Errors of the mechanics models, each carrying the offending parameter and value.

use thiserror::Error;

/// What went wrong in a mechanics computation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MechanicsError {
    /// A model parameter is outside its valid range.
    #[error("invalid parameter {name} = {value}: {expected}")]
    InvalidParameter {
        /// The parameter (e.g. `mu`).
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// Two parameters are inconsistent with each other.
    #[error("invalid geometry: {name_a} = {value_a} and {name_b} = {value_b}: {expected}")]
    Inconsistent {
        /// The first parameter.
        name_a: &'static str,
        /// Its value.
        value_a: f64,
        /// The second parameter.
        name_b: &'static str,
        /// Its value.
        value_b: f64,
        /// How they must relate.
        expected: &'static str,
    },
    /// The requested tension cannot be held by the model below its largest valid angle.
    #[error(
        "tension {tension_n} N cannot be reached: the model reaches at most {max_tension_n:.6} N \
         (at {max_angle_deg:.3}°)"
    )]
    TensionUnreachable {
        /// The tension asked for (N).
        tension_n: f64,
        /// The largest tension the model reaches (N).
        max_tension_n: f64,
        /// The bend angle at which it is reached (°).
        max_angle_deg: f64,
    },
    /// The requested tension is below what is needed to start bending (friction or contact).
    #[error("tension {tension_n} N is below the {threshold_n:.6} N needed to start bending")]
    TensionBelowThreshold {
        /// The tension asked for (N).
        tension_n: f64,
        /// The tension needed to start bending (N).
        threshold_n: f64,
    },
    /// The requested angle is beyond the model's valid range.
    #[error("bend angle {theta_deg}° is outside the model's range [0°, {max_deg:.3}°]: {reason}")]
    AngleOutOfRange {
        /// The angle asked for (°).
        theta_deg: f64,
        /// The model's largest valid angle (°).
        max_deg: f64,
        /// Why the range ends there (e.g. which equation fails).
        reason: &'static str,
    },
    /// A fit or solve did not converge; the report says why.
    #[error("{what} did not converge: {reason}")]
    NotConverged {
        /// The computation (e.g. "θ(T) root find").
        what: &'static str,
        /// Why it did not converge.
        reason: String,
    },
}

/// Result of the mechanics models.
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

/// Largest tube shear modulus the models accept (N/mm²): 10⁵ N/mm² = 100 GPa is above the shear
/// modulus of every structural solid (steel ≈ 8·10⁴); elastomer tubes are ≈ 0.1–10.
pub const MAX_MODULUS_N_PER_MM2: f64 = 1e5;

/// Largest length the module geometry accepts (mm): a bench module is millimetres to
/// centimetres; beyond a metre the models' small-module assumptions mean nothing.
pub const MAX_LENGTH_MM: f64 = 1000.0;

/// Checks a tube shear modulus: finite, > 0 and ≤ [`MAX_MODULUS_N_PER_MM2`].
pub(crate) fn modulus(name: &'static str, value: f64) -> Result<f64> {
    positive(name, value)?;
    if value > MAX_MODULUS_N_PER_MM2 {
        return Err(MechanicsError::InvalidParameter {
            name,
            value,
            expected: "must be ≤ 1e5 N/mm² (MAX_MODULUS_N_PER_MM2: above every solid's shear \
                       modulus; steel ≈ 8e4)",
        });
    }
    Ok(value)
}

/// Largest friction coefficient accepted (μ_f, μ_R): dry rubber on glass reaches ≈ 1–2; above
/// 5 a contact does not slide at all, and Eqs 3.26–3.27 no longer describe it.
pub const MAX_FRICTION_COEFFICIENT: f64 = 5.0;
/// Largest force accepted for the loads of the virtual-work model (vertebra weight, contact
/// force, tendon normal load) (N): the bench's tendon carries ≤ 15 N, a vertebra weighs 0.3 mN.
pub const MAX_LOAD_N: f64 = 100.0;
/// Largest radius at which joint friction acts (mm): the snap pin's 1.07 mm on the bench; a
/// joint of a continuum module is millimetres across.
pub const MAX_FRICTION_RADIUS_MM: f64 = 50.0;

/// Checks a value that must be finite, ≥ 0 and ≤ `max`; `expected` states the bound and why.
pub(crate) fn at_most(
    name: &'static str,
    value: f64,
    max: f64,
    expected: &'static str,
) -> Result<f64> {
    non_negative(name, value)?;
    if value > max {
        return Err(MechanicsError::InvalidParameter {
            name,
            value,
            expected,
        });
    }
    Ok(value)
}

/// Checks a module length: finite, > 0 and ≤ [`MAX_LENGTH_MM`].
pub(crate) fn length_mm(name: &'static str, value: f64) -> Result<f64> {
    positive(name, value)?;
    if value > MAX_LENGTH_MM {
        return Err(MechanicsError::InvalidParameter {
            name,
            value,
            expected: "must be ≤ 1000 mm (MAX_LENGTH_MM: a bench module)",
        });
    }
    Ok(value)
}
