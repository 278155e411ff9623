//! Errors of the modulus identification, naming the file, line, column and value.

use std::path::PathBuf;
use thiserror::Error;

/// Why modulus data could not be read or the modulus surface not be fitted.
#[derive(Debug, Error)]
pub enum ModulusError {
    /// A data file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A column the reader needs is absent from the header.
    #[error("{path}: missing column '{column}' (found: {found})")]
    MissingColumn {
        /// The file concerned.
        path: PathBuf,
        /// The column that is missing (with a hint where an alternative exists).
        column: String,
        /// The header's columns, comma-separated.
        found: String,
    },
    /// A cell holds a value its column cannot take.
    #[error("{path}, line {line}, column '{column}': {problem} (value '{value}')")]
    BadValue {
        /// The file concerned.
        path: PathBuf,
        /// The line (1-based, header = 1) of the bad value.
        line: u64,
        /// The column of the bad value.
        column: String,
        /// The cell's text.
        value: String,
        /// What is wrong with it.
        problem: String,
    },
    /// Two rows describe the same point.
    #[error("{path}, line {line}: duplicate row for {what} (first at line {first_line})")]
    Duplicate {
        /// The file concerned.
        path: PathBuf,
        /// The line (1-based) of the later row.
        line: u64,
        /// The point both rows describe (e.g. `tension 1.5 N`).
        what: String,
        /// The line (1-based) of the first row for it.
        first_line: u64,
    },
    /// The file as a whole is unusable (malformed CSV, no data rows).
    #[error("{path}: {problem}")]
    BadFile {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong with it.
        problem: String,
    },
    /// The data do not determine the surface (too few points, a singular design); holds why.
    #[error("the surface cannot be fitted: {0}")]
    NotIdentifiable(String),
    /// The mechanics model refused its inputs.
    #[error(transparent)]
    Mechanics(#[from] crate::mechanics::MechanicsError),
}

/// A result whose error is a [`ModulusError`].
pub type Result<T> = std::result::Result<T, ModulusError>;
