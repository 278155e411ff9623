//! `tendon-bench run`: the main job — a whole bench session end to end, with a report.

use super::ExitStatus;
use anyhow::Result;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Mutex;
use tendon_bench::session::default::DefaultScale;
use tendon_bench::session::pipeline::Progress;
use tendon_bench::session::report::{read_angles, read_truth, truth_errors, write_report};
use tendon_bench::session::{run_session, RunOptions, StageOutcome, StageStatus};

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
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Size of the default session rendered when --session is not given (quick: a reduced set
    /// for smoke tests).
    #[arg(long, value_enum, default_value = "full")]
    pub default_scale: DefaultScaleArg,
    /// Run every stage even when its run record is current.
    #[arg(long)]
    pub force: bool,
}

/// How much of the default session to render (the command line's names of [`DefaultScale`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DefaultScaleArg {
    /// Everything: 1280×720 frames at 24 px/mm, 12 calibration views, 4 single-module datasets with both
    /// loading cases, Tables 4.3, 4.4 and 4.5 as 2- and 3-joint datasets.
    Full,
    /// A reduced set for smoke tests: 960×540 frames at 24 px/mm, 6 calibration views, 5 loads in one case
    /// per single module, 3 loads of Table 4.3.
    Quick,
}

impl From<DefaultScaleArg> for DefaultScale {
    fn from(s: DefaultScaleArg) -> DefaultScale {
        match s {
            DefaultScaleArg::Full => DefaultScale::Full,
            DefaultScaleArg::Quick => DefaultScale::Quick,
        }
    }
}

struct Bars {
    visible: bool,
    bar: Mutex<Option<ProgressBar>>,
}

impl Progress for Bars {
    fn begin(&self, stage: &str, total: u64) {
        let b = ProgressBar::new(total.max(1));
        if self.visible {
            b.set_style(
                ProgressStyle::with_template("{prefix:>24} {bar:30} {pos}/{len} {elapsed}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b.set_prefix(stage.to_string());
        } else {
            b.set_draw_target(ProgressDrawTarget::hidden());
        }
        *self.bar.lock().unwrap_or_else(|e| e.into_inner()) = Some(b);
    }
    fn tick(&self) {
        if let Some(b) = self.bar.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
            b.inc(1);
        }
    }
    fn end(&self, o: &StageOutcome) {
        if let Some(b) = self.bar.lock().unwrap_or_else(|e| e.into_inner()).take() {
            b.finish_and_clear();
        }
        let how = if o.skipped {
            "skipped (unchanged)".to_string()
        } else {
            format!("{:.1} s", o.record.seconds)
        };
        eprintln!("{:>24}  {:<8} {how}", o.name, o.status().name());
    }
}

pub fn run(a: RunArgs) -> Result<ExitStatus> {
    let opts = RunOptions {
        session: a.session.clone(),
        out: a.out.clone(),
        default_scale: a.default_scale.into(),
        force: a.force,
    };
    let bars = Bars {
        visible: std::io::stderr().is_terminal(),
        bar: Mutex::new(None),
    };
    let outcome = run_session(&opts, &bars)?;
    let doc = write_report(&outcome)?;
    // One screen of summary.
    println!(
        "tendon-bench run: session {} → {}",
        outcome.session_dir.display(),
        outcome.out.display()
    );
    let ran = outcome.stages.iter().filter(|s| !s.skipped).count();
    println!(
        "{} stages ({} ran, {} skipped as unchanged) in {:.1} s",
        outcome.stages.len(),
        ran,
        outcome.stages.len() - ran,
        outcome.seconds
    );
    if let Some(c) = outcome.stage("calibrate") {
        if c.status() != StageStatus::Failed {
            if let Ok(f) = tendon_bench::camera::read_calibration(&c.dir.join("camera.yml")) {
                println!(
                    "calibration: RMS {:.3} px over {} views; fx {:.1} fy {:.1} cx {:.1} cy {:.1} px",
                    f.rms_px.unwrap_or(f64::NAN),
                    f.per_view_rms_px.len(),
                    f.camera.fx_px,
                    f.camera.fy_px,
                    f.camera.cx_px,
                    f.camera.cy_px
                );
            }
        }
    }
    for d in &outcome.datasets {
        let st = &outcome.stages[d.stage];
        let rows = read_angles(&st.dir.join("angles.csv"));
        let flagged = rows.iter().filter(|r| r.status != "ok").count();
        let truth = read_truth(&d.dir.join("truth.csv"));
        let err = truth_errors(&rows, &truth, false)
            .map(|e| format!("; vs truth RMS {:.3}°, bias {:+.3}°", e.rms_deg, e.bias_deg))
            .unwrap_or_default();
        match st.status() {
            StageStatus::Failed => println!(
                "  {:<18} FAILED: {}",
                d.name,
                st.record.messages.first().cloned().unwrap_or_default()
            ),
            s => println!(
                "  {:<18} {:<7} {} joint angles, {} flagged{err}",
                d.name,
                s.name(),
                rows.len(),
                flagged
            ),
        }
    }
    for name in ["fit-modulus", "validate", "reproduce"] {
        if let Some(s) = outcome.stage(name) {
            let note = s.record.messages.first().cloned().unwrap_or_default();
            let n = s.record.messages.len();
            println!(
                "  {:<18} {:<7} {}{}",
                name,
                s.status().name(),
                note,
                if n > 1 {
                    format!(" (+{} more)", n - 1)
                } else {
                    String::new()
                }
            );
        }
    }
    for p in &outcome.problems {
        println!("  problem: {p}");
    }
    println!(
        "report: {} ({} figures) and {}",
        outcome.out.join("report.html").display(),
        doc.figure_count(),
        outcome.out.join("report.md").display()
    );
    Ok(if outcome.partial() {
        println!("some stages failed or flagged items: exit code 3 (details in the report)");
        ExitStatus::Partial
    } else {
        ExitStatus::Success
    })
}
