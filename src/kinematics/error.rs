//! Errors of the kinematics module, each carrying the offending file, line, key and value.

use thiserror::Error;

/// What went wrong while reading a description or setting up a kinematic computation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KinematicsError {
    /// The description file is not valid TOML or does not match the schema (missing key,
    /// unknown joint type, wrong value type). `message` is the TOML parser's own text.
    #[error("{file} line {line}: {message}")]
    Parse {
        file: String,
        line: usize,
        message: String,
    },
    /// The description file cannot be read.
    #[error("{file}: cannot read: {message}")]
    Io { file: String, message: String },
    /// A key of the description has an invalid value.
    #[error("{file} line {line}: {key} = {value}: {expected}")]
    InvalidValue {
        file: String,
        line: usize,
        key: String,
        value: String,
        expected: String,
    },
    /// The description is inconsistent as a whole (a missing row, an unused variable …).
    #[error("{file}: {message}")]
    Inconsistent { file: String, message: String },
    /// A joint vector has the wrong length.
    #[error("joint vector has {found} values, the robot has {expected} variables ({names})")]
    JointCount {
        expected: usize,
        found: usize,
        names: String,
    },
    /// A joint value is not finite or outside its limits.
    #[error("joint {name} = {value} {unit}: {expected}")]
    InvalidJoint {
        name: String,
        value: f64,
        unit: &'static str,
        expected: String,
    },
    /// A target is not usable: not finite, or not on the bladder wall.
    #[error("target ({x_mm}, {y_mm}, {z_mm}) mm: {reason}")]
    InvalidTarget {
        x_mm: f64,
        y_mm: f64,
        z_mm: f64,
        reason: String,
    },
    /// A solver or analysis parameter is invalid.
    #[error("invalid parameter {name} = {value}: {expected}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// A named motion does not exist.
    #[error("unknown motion '{name}': Table 3.4 has motions A, B, C, D, E")]
    UnknownMotion { name: String },
}

pub type Result<T> = std::result::Result<T, KinematicsError>;

/// 1-based line of byte `offset` in `text`.
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Checks a solver parameter: finite and > 0.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(KinematicsError::InvalidParameter {
            name,
            value,
            expected: "must be finite and > 0",
        })
    }
}
