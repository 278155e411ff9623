//! The one-screen summary `tendon-bench run` prints after a session: the stages run and
//! skipped, the calibration, each dataset's angles (and their error against ground truth when
//! the dataset has a truth.csv), the model stages' first messages, the problems and where the
//! report is.

use super::pipeline::Progress;
use super::report::{read_angles, read_truth};
use super::{SessionOutcome, StageOutcome, StageStatus};
use crate::synth::truth::truth_errors;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::fmt::Write as _;
use std::sync::Mutex;

/// The progress of a session on stderr: a bar per stage on a terminal (hidden otherwise), and
/// one line per finished stage with its status and time.
pub struct StageBars {
    visible: bool,
    bar: Mutex<Option<ProgressBar>>,
}

impl Default for StageBars {
    fn default() -> Self {
        StageBars {
            visible: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            bar: Mutex::new(None),
        }
    }
}

impl Progress for StageBars {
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

/// The summary of a finished session (`figures`: the report's figure count).
pub fn summary(outcome: &SessionOutcome, figures: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "tendon-bench run: session {} → {}",
        outcome.session_dir.display(),
        outcome.out.display()
    );
    let ran = outcome.stages.iter().filter(|s| !s.skipped).count();
    let _ = writeln!(
        s,
        "{} stages ({} ran, {} skipped as unchanged) in {:.1} s",
        outcome.stages.len(),
        ran,
        outcome.stages.len() - ran,
        outcome.seconds
    );
    if let Some(c) = outcome.stage("calibrate") {
        if c.status() != StageStatus::Failed {
            if let Ok(f) = crate::camera::read_calibration(&c.dir.join("camera.yml")) {
                let _ = writeln!(
                    s,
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
        let failed = rows.iter().filter(|r| r.failed()).count();
        let flagged = rows
            .iter()
            .filter(|r| r.status != "ok" && !r.failed())
            .count();
        let measured = rows.len() - failed;
        let failed = match failed {
            0 => String::new(),
            n => format!(", {n} failed"),
        };
        let truth = read_truth(&d.dir.join("truth.csv"));
        let err = truth_errors(&rows, &truth, false)
            .map(|e| format!("; vs truth RMS {:.3}°, bias {:+.3}°", e.rms_deg, e.bias_deg))
            .unwrap_or_default();
        let _ = match st.status() {
            StageStatus::Failed => writeln!(
                s,
                "  {:<18} FAILED: {}",
                d.name,
                st.record.messages.first().cloned().unwrap_or_default()
            ),
            status => writeln!(
                s,
                "  {:<18} {:<7} {measured} joint angles, {flagged} flagged{failed}{err}",
                d.name,
                status.name(),
            ),
        };
    }
    for name in ["fit-modulus", "validate", "reproduce"] {
        if let Some(st) = outcome.stage(name) {
            let note = st.record.messages.first().cloned().unwrap_or_default();
            let more = match st.record.messages.len() {
                n if n > 1 => format!(" (+{} more)", n - 1),
                _ => String::new(),
            };
            let _ = writeln!(s, "  {:<18} {:<7} {note}{more}", name, st.status().name());
        }
    }
    for p in &outcome.problems {
        let _ = writeln!(s, "  problem: {p}");
    }
    let _ = writeln!(
        s,
        "report: {} ({} figures) and {}",
        outcome.out.join("report.html").display(),
        figures,
        outcome.out.join("report.md").display()
    );
    if outcome.partial() {
        let _ = writeln!(
            s,
            "some stages failed or flagged items: exit code 3 (details in the report)"
        );
    }
    s
}
