//! Errors of the kinematics module, each carrying the offending file, line, key and value.

use thiserror::Error;

/// What went wrong while reading a description or setting up a kinematic computation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KinematicsError {
    /// The description file is not valid TOML or does not match the schema (missing key,
    /// unknown joint type, wrong value type). `message` is the TOML parser's own text.
    #[error("{file} line {line}: {message}")]
    Parse {
        /// The description file (as named to the user).
        file: String,
        /// The line (1-based) of the error; 0 when the parser gives no position.
        line: usize,
        /// The TOML parser's message.
        message: String,
    },
    /// The description file cannot be read.
    #[error("{file}: cannot read: {message}")]
    Io {
        /// The description file.
        file: String,
        /// The I/O error.
        message: String,
    },
    /// A key of the description has an invalid value.
    #[error("{file} line {line}: {key} = {value}: {expected}")]
    InvalidValue {
        /// The description file.
        file: String,
        /// The line (1-based) of the bad value.
        line: usize,
        /// The key.
        key: String,
        /// The value as given.
        value: String,
        /// What is accepted.
        expected: String,
    },
    /// The description is inconsistent as a whole (a missing row, an unused variable …).
    #[error("{file}: {message}")]
    Inconsistent {
        /// The description file.
        file: String,
        /// What is inconsistent.
        message: String,
    },
    /// A joint vector has the wrong length.
    #[error("joint vector has {found} values, the robot has {expected} variables ({names})")]
    JointCount {
        /// The robot's number of joint variables.
        expected: usize,
        /// Values given.
        found: usize,
        /// The robot's variable names, in order.
        names: String,
    },
    /// A joint value is not finite or outside its limits.
    #[error("joint {name} = {value} {unit}: {expected}")]
    InvalidJoint {
        /// The joint variable's name.
        name: String,
        /// The value (in `unit`).
        value: f64,
        /// Its unit: `"mm"` or `"deg"`.
        unit: &'static str,
        /// What is accepted (the limits, or "must be finite").
        expected: String,
    },
    /// A target is not usable: not finite, or not on the bladder wall.
    #[error("target ({x_mm}, {y_mm}, {z_mm}) mm: {reason}")]
    InvalidTarget {
        /// Target x in {B} (mm).
        x_mm: f64,
        /// Target y in {B} (mm).
        y_mm: f64,
        /// Target z in {B} (mm).
        z_mm: f64,
        /// Why it is unusable (e.g. its distance from the wall).
        reason: String,
    },
    /// A solver or analysis parameter is invalid.
    #[error("invalid parameter {name} = {value}: {expected}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A named motion does not exist.
    #[error("unknown motion '{name}': Table 3.4 has motions A, B, C, D, E")]
    UnknownMotion {
        /// The name given.
        name: String,
    },
}

/// Result of the kinematics functions.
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
