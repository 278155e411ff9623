//! `tendon-bench run`: the main job — a whole bench session end to end, with a report.

use super::args::value_enum;
use super::ExitStatus;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use tendon_bench::session::default::DefaultScale;
use tendon_bench::session::report::write_report;
use tendon_bench::session::summary::{summary, StageBars};
use tendon_bench::session::{run_session, RunOptions};

/// Run a bench session end to end: calibrate → measure every dataset → fit-modulus → validate
/// → reproduce, each into its own folder under --out, then report.html and report.md.
///
/// A stage whose inputs and settings are unchanged (content hashes in its stage.json) is
/// skipped. Without --session the bundled default session is rendered by `synth` into
/// OUT/session (deterministic; synthetic frames with ground truth). Exit code 3 when any stage
/// failed or flagged items (the report lists each with its reason).
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Session folder: session.toml, calibration/ photos, one sub-folder per bench dataset.
    #[arg(long)]
    pub session: Option<PathBuf>,
    /// Output folder (never inside the session folder).
    #[arg(long, alias = "out-dir", default_value = "out")]
    pub out: PathBuf,
    /// Size of the default session rendered when --session is not given (quick: a reduced set
    /// for smoke tests).
    #[arg(long, value_enum, default_value = "full")]
    pub default_scale: DefaultScaleArg,
    /// Run every stage even when its run record is current.
    #[arg(long)]
    pub force: bool,
}

value_enum!(
    /// How much of the default session to render (the command line's names of [`DefaultScale`]).
    DefaultScaleArg => DefaultScale {
    /// Everything: 1280×720 frames at 24 px/mm, 12 calibration views, 4 single-module datasets with both
    /// loading cases, Tables 4.3, 4.4 and 4.5 as 2- and 3-joint datasets.
    Full => Full,
    /// A reduced set for smoke tests: 960×540 frames at 24 px/mm, 6 calibration views, 5 loads in one case
    /// per single module, 3 loads of Table 4.3.
    Quick => Quick,
});

pub fn run(a: RunArgs) -> Result<ExitStatus> {
    let opts = RunOptions {
        session: a.session.clone(),
        out: a.out.clone(),
        default_scale: a.default_scale.into(),
        force: a.force,
    };
    let outcome = run_session(&opts, &StageBars::default())?;
    let doc = write_report(&outcome)?;
    super::args::print_out(&summary(&outcome, doc.figure_count()))?;
    Ok(ExitStatus::partial_if(outcome.partial()))
}
