//! Errors of the modulus identification, naming the file, line, column and value.

use std::path::PathBuf;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ModulusError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: missing column '{column}' (found: {found})")]
    MissingColumn {
        path: PathBuf,
        column: String,
        found: String,
    },
    #[error("{path}, line {line}, column '{column}': {problem} (value '{value}')")]
    BadValue {
        path: PathBuf,
        line: u64,
        column: String,
        value: String,
        problem: String,
    },
    #[error("{path}, line {line}: duplicate row for {what} (first at line {first_line})")]
    Duplicate {
        path: PathBuf,
        line: u64,
        what: String,
        first_line: u64,
    },
    #[error("{path}: {problem}")]
    BadFile { path: PathBuf, problem: String },
    #[error("the surface cannot be fitted: {0}")]
    NotIdentifiable(String),
    #[error(transparent)]
    Mechanics(#[from] crate::mechanics::MechanicsError),
}

pub type Result<T> = std::result::Result<T, ModulusError>;
