//! A bench session end to end: calibration photos and bench datasets in, every stage's outputs
//! and one report out (`tendon-bench run`).
//!
//! This module owns the orchestration only — which stage runs on what, run records, skipping,
//! and the report's assembly. The work itself is done by [`crate::camera`] (calibrate),
//! [`crate::measure`] (bend angles), [`crate::modulus`] (fit-modulus), [`crate::validation`]
//! (validate) and [`crate::reproduce`]; the default session is rendered by [`crate::synth`].
//!
//! # Layout
//! A session folder holds `session.toml` ([`spec`]), a folder of calibration photos
//! (default `calibration/`) and one bench dataset per other sub-folder (the `measure` format:
//! frames, `manifest.csv`, `rig.toml`). Outputs under `--out`:
//! `calibrate/`, `measure/<dataset>/`, `fit-modulus/`, `validate/`, `reproduce/`, each with
//! its run record `stage.json`, and `report.html`, `report.md`, `run.json` at the top. The
//! default session is rendered into `<out>/session/` first (stage `synth`).
//!
//! # Run records and skipping
//! A stage's record holds the SHA-256 of every input file, its settings and the tool version,
//! and the SHA-256 of every output. On a re-run a stage is skipped when all of these match and
//! every output is still on disk unchanged; otherwise its folder is cleared and it runs again.
//! Every file is written atomically (temporary file, then rename) and the record last, so an
//! interrupted run leaves no half-written file and a re-run resumes at the first stage whose
//! record is missing; stale temporary files (`.*.tmp-*`) are removed at start.
//!
//! # Units
//! Angles in degrees (`_deg`), tensions in newtons (`_n`), lengths in millimetres (`_mm`).

pub mod curves;
pub mod default;
pub mod error;
pub mod pipeline;
pub mod record;
pub mod report;
pub mod spec;
pub mod summary;

pub use error::SessionError;
pub use pipeline::{run_session, DatasetOutcome, RunOptions, SessionOutcome, StageOutcome};
pub use record::{StageRecord, StageStatus};
pub use spec::{SessionSpec, SpecError};
