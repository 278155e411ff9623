//! Bench datasets: the folder a user brings (frames, `manifest.csv`, `rig.toml`, the camera
//! calibration it names), its parsing and its validation.
//!
//! This module owns the dataset *format* — documented in the README
//! ("Bench datasets") — and [`check`], which lists every problem at once, each naming the file,
//! the line and the key or column. It reads files but never writes into a dataset folder, and
//! it does no image processing (decoding frames belongs to the measurement).
//!
//! # Conventions
//! - Paths in `manifest.csv` are relative to the dataset folder; `rig.toml`'s calibration path
//!   is relative to `rig.toml`.
//! - Lines are 1-based; the manifest's header is line 1.
//! - Units are in the key names (`_mm`, `_n`, `_deg`).

mod check;
mod manifest;
mod rig;

pub use check::{check, list_frames, verdict, Dataset};
pub use manifest::{parse_manifest, FrameEntry, Manifest, ManifestTable, MANIFEST_HEADER};
pub use rig::{
    parse_rig, ColourSpec, HueRange, JointSpec, ModuleSpec, PatternSpec, Rig, MAX_JOINTS,
    NAMED_COLOURS,
};

use serde::Serialize;
use std::fmt;
use std::path::PathBuf;

/// How much a problem matters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// One item (a frame, a manifest row) is unusable; the rest of the run goes on.
    Item,
    /// The dataset cannot be measured at all (no rig, no calibration, no manifest header).
    Fatal,
}

/// One problem found in a dataset, with where it is.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Problem {
    /// Whether the problem sinks the whole dataset or one item.
    pub severity: Severity,
    /// The file the problem is in.
    pub file: PathBuf,
    /// The line (1-based) concerned, when the problem is tied to one.
    pub line: Option<usize>,
    /// The key, column or frame concerned.
    pub key: Option<String>,
    /// What is wrong, for the user.
    pub message: String,
}

impl Problem {
    /// A problem of `severity` in `file`, at `line` and `key` when known.
    pub fn new(
        severity: Severity,
        file: impl Into<PathBuf>,
        line: Option<usize>,
        key: Option<&str>,
        message: impl Into<String>,
    ) -> Self {
        Problem {
            severity,
            file: file.into(),
            line,
            key: key.map(String::from),
            message: message.into(),
        }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": {k}")?;
        }
        write!(f, ": {}", self.message)
    }
}

/// 1-based line of byte offset `pos` in `text`.
pub(crate) fn line_of(text: &str, pos: usize) -> usize {
    text.as_bytes()[..pos.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}
