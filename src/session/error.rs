//! The errors that stop a whole session run: an output folder that cannot be used, a session
//! folder that does not exist, a stage whose folder cannot be opened. Everything else — a
//! failed stage, a bad frame, a dataset that cannot be measured — is reported in the outcome
//! ([`super::SessionOutcome`]) and reflected in the exit code, not returned as an error.

use crate::output::{GuardError, OutputError};
use std::path::PathBuf;

/// Why a session run stopped before any stage ran, or could not go on at all.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// `--out` (or a stage folder in it) refused by the output guard.
    #[error(transparent)]
    Output(#[from] GuardError),
    /// A file of the run could not be written.
    #[error(transparent)]
    Write(#[from] OutputError),
    /// A folder given to the run that cannot be used.
    #[error("{}: {message}", path.display())]
    Input {
        /// The folder.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A stage that could not run at all (its reason).
    #[error("{0}")]
    Stage(String),
}

impl From<String> for SessionError {
    fn from(message: String) -> Self {
        SessionError::Stage(message)
    }
}

impl From<&str> for SessionError {
    fn from(message: &str) -> Self {
        SessionError::Stage(message.to_string())
    }
}
