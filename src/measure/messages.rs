//! What `measure` says about a run: the default output folder, the checks of its settings and
//! the lines about failed frames, flagged joints, the pattern reference and the board fit.

use super::{MeasureSettings, RunOutcome};
use crate::fit::ArcStatus;
use crate::input::values::ValueError;
use std::path::{Path, PathBuf};

/// The default output folder of a dataset: `<dataset>-measure` beside it.
pub fn default_out(dataset: &Path) -> PathBuf {
    let name = dataset
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "dataset".into());
    let parent = dataset
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    parent.join(format!("{name}-measure"))
}

impl MeasureSettings {
    /// Checks the values a user types: the denoise σ in [0, 5] px, the σ threshold > 0°.
    pub fn validate(&self) -> Result<(), ValueError> {
        if !(self.denoise_sigma_px >= 0.0 && self.denoise_sigma_px <= 5.0) {
            return Err(ValueError(format!(
                "invalid parameter --denoise-sigma-px = {}: must lie in [0, 5]",
                self.denoise_sigma_px
            )));
        }
        if self.max_bend_sigma_deg.is_nan() || self.max_bend_sigma_deg <= 0.0 {
            return Err(ValueError(format!(
                "invalid parameter --max-sigma-deg = {}: must be > 0",
                self.max_bend_sigma_deg
            )));
        }
        Ok(())
    }
}

impl RunOutcome {
    /// The failed frames and flagged joints, the problems found while measuring (after the
    /// dataset check's first `known`), the pattern reference and the board fit, one line each.
    pub fn messages(&self, known: usize) -> Vec<String> {
        let mut m = Vec::new();
        for r in &self.records {
            if let Some(e) = &r.error {
                m.push(format!("{}: {}", r.entry.frame, e));
            }
            for j in r.joints.iter().filter(|_| r.error.is_none()) {
                if j.arc.status != ArcStatus::Ok {
                    m.push(format!(
                        "{}: joint {} ({}): {}: {}",
                        r.entry.frame,
                        j.joint,
                        j.colour,
                        j.arc.status.name(),
                        j.arc.reason
                    ));
                }
            }
        }
        m.extend(self.problems.iter().skip(known).map(|p| p.to_string()));
        m.extend(self.pattern_reference.iter().map(|r| r.describe()));
        m.extend(self.board.iter().map(|b| {
            format!(
            "pattern: {} corners used, residual {:.3} px rms ({:.4} mm), max {:.3} px, {:.2} px/mm",
            b.corners_used, b.residual_rms_px, b.residual_rms_mm, b.residual_max_px, b.px_per_mm
        )
        }));
        m
    }
}
