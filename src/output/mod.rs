//! Output: tables rendered as terminal text, CSV or Markdown behind one trait, and atomic file
//! writing (temporary file in the destination folder, then rename), so an interrupted run never
//! leaves a half-written file.
//!
//! This module owns formatting and file placement only; it computes nothing. Every output
//! folder is opened through [`guard`], which proves each path lies inside it and is the only
//! place that removes or renames files.

mod atomic;
pub mod guard;
pub mod print;
mod table;

pub use atomic::{write_atomic, write_atomic_with, OutputError};
pub use guard::{GuardError, OutDir, Policy};
pub use table::{Cell, Format, Table, TableText};
