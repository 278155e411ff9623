//! `session.toml`: what a session folder holds and how its stages are set.
//!
//! ```toml
//! [calibration]              # optional; without photos the rigs' own calibration files are used
//! folder = "calibration"     # checkerboard photos, relative to the session folder
//! board = "9x6"              # inner corners, columns x rows
//! square_mm = 25.0
//! [measure]
//! method = "geometric"       # geometric, hyper, taubin or kasa (Eqs 4.1–4.4)
//! overlays = 3               # overlay PNGs kept per dataset (first frames; 0: none)
//! [fit]
//! exclude_length_mm = [12.0] # lengths left out of the Eq 4.5 surface fit
//! [validate]
//! bootstrap = 200            # resamples over the cases for the best variant (0: none)
//! seed = 1
//! ```
//! Datasets are every non-hidden sub-folder other than the calibration folder, sorted by name,
//! unless `datasets = ["a", "b"]` lists them. Unknown keys are errors naming the line.

use crate::camera::BoardGeometry;
use crate::fit::Method;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// File name of the session description.
pub const SESSION_FILE: &str = "session.toml";

#[derive(Debug, Error)]
pub enum SpecError {
    #[error("{path}: {message}")]
    Read { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: invalid parameter {name} = {value}: {expected}")]
    Parameter {
        path: PathBuf,
        name: &'static str,
        value: String,
        expected: String,
    },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSpec {
    #[serde(default = "default_calibration_folder")]
    pub folder: String,
    pub board: String,
    pub square_mm: f64,
}

fn default_calibration_folder() -> String {
    "calibration".into()
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasureSpec {
    #[serde(default)]
    pub method: Method,
    /// Overlay pictures kept per dataset (of the first frames); 0 writes none.
    #[serde(default = "three")]
    pub overlays: usize,
}

impl Default for MeasureSpec {
    fn default() -> Self {
        MeasureSpec {
            method: Method::default(),
            overlays: three(),
        }
    }
}

fn three() -> usize {
    3
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSpec {
    #[serde(default = "default_excluded")]
    pub exclude_length_mm: Vec<f64>,
}

impl Default for FitSpec {
    fn default() -> Self {
        FitSpec {
            exclude_length_mm: default_excluded(),
        }
    }
}

fn default_excluded() -> Vec<f64> {
    vec![12.0]
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidateSpec {
    #[serde(default = "default_bootstrap")]
    pub bootstrap: usize,
    #[serde(default = "one")]
    pub seed: u64,
}

impl Default for ValidateSpec {
    fn default() -> Self {
        ValidateSpec {
            bootstrap: default_bootstrap(),
            seed: 1,
        }
    }
}

fn default_bootstrap() -> usize {
    200
}

fn one() -> u64 {
    1
}

/// The parsed `session.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SessionSpec {
    /// A note shown at the top of the report.
    #[serde(default)]
    pub title: Option<String>,
    #[serde(default)]
    pub calibration: Option<CalibrationSpec>,
    /// Dataset folders; default every sub-folder but the calibration folder.
    #[serde(default)]
    pub datasets: Option<Vec<String>>,
    #[serde(default)]
    pub measure: MeasureSpec,
    #[serde(default)]
    pub fit: FitSpec,
    #[serde(default)]
    pub validate: ValidateSpec,
}

impl SessionSpec {
    /// Parses `text` (the content of `path`), checking values.
    pub fn parse(path: &Path, text: &str) -> Result<SessionSpec, SpecError> {
        let spec: SessionSpec = toml::from_str(text).map_err(|e| SpecError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().replace('\n', " "),
        })?;
        let bad = |name, value: String, expected: &str| SpecError::Parameter {
            path: path.to_path_buf(),
            name,
            value,
            expected: expected.into(),
        };
        if let Some(c) = &spec.calibration {
            if let Err(e) = BoardGeometry::parse(&c.board, c.square_mm) {
                return Err(bad(
                    "calibration.board / square_mm",
                    format!("{} / {}", c.board, c.square_mm),
                    &e.to_string(),
                ));
            }
        }
        for l in &spec.fit.exclude_length_mm {
            if !(l.is_finite() && *l > 0.0) {
                return Err(bad(
                    "fit.exclude_length_mm",
                    l.to_string(),
                    "finite lengths > 0 mm",
                ));
            }
        }
        if spec.validate.bootstrap > 100_000 {
            return Err(bad(
                "validate.bootstrap",
                spec.validate.bootstrap.to_string(),
                "at most 100000 resamples",
            ));
        }
        Ok(spec)
    }

    /// Reads `<dir>/session.toml`; a folder without one gets the defaults (no calibration).
    pub fn read(dir: &Path) -> Result<SessionSpec, SpecError> {
        let path = dir.join(SESSION_FILE);
        if !path.exists() {
            return Ok(SessionSpec::default());
        }
        let text = std::fs::read_to_string(&path).map_err(|e| SpecError::Read {
            path: path.clone(),
            message: e.to_string(),
        })?;
        SessionSpec::parse(&path, &text)
    }

    /// The calibration folder (absolute under `dir`), when one is configured.
    pub fn calibration_dir(&self, dir: &Path) -> PathBuf {
        dir.join(
            self.calibration
                .as_ref()
                .map(|c| c.folder.as_str())
                .unwrap_or("calibration"),
        )
    }

    /// The dataset folders of the session in `dir`: names and paths, sorted by name.
    pub fn dataset_dirs(&self, dir: &Path) -> Result<Vec<(String, PathBuf)>, SpecError> {
        if let Some(list) = &self.datasets {
            return Ok(list.iter().map(|n| (n.clone(), dir.join(n))).collect());
        }
        let cal = self.calibration_dir(dir);
        let rd = std::fs::read_dir(dir).map_err(|e| SpecError::Read {
            path: dir.to_path_buf(),
            message: e.to_string(),
        })?;
        let mut out: Vec<(String, PathBuf)> = rd
            .filter_map(|e| e.ok())
            .filter(|e| e.file_type().map(|t| t.is_dir()).unwrap_or(false))
            .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
            .filter(|(n, p)| !n.starts_with('.') && *p != cal)
            .collect();
        out.sort_by(|a, b| natural_key(&a.0).cmp(&natural_key(&b.0)));
        Ok(out)
    }
}

/// Sort key that orders embedded numbers by value ("single-3mm" before "single-12mm").
pub fn natural_key(s: &str) -> Vec<(u8, u64, String)> {
    let mut out = Vec::new();
    let mut chars = s.chars().peekable();
    while let Some(&c) = chars.peek() {
        let digit = c.is_ascii_digit();
        let mut part = String::new();
        while let Some(&d) = chars.peek() {
            if d.is_ascii_digit() != digit {
                break;
            }
            part.push(d);
            chars.next();
        }
        out.push(if digit {
            (1, part.parse().unwrap_or(u64::MAX), part)
        } else {
            (0, 0, part)
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_unknown_keys() {
        let p = Path::new("s/session.toml");
        let s = SessionSpec::parse(p, "[calibration]\nboard = \"9x6\"\nsquare_mm = 25\n").unwrap();
        assert_eq!(s.calibration.unwrap().folder, "calibration");
        assert_eq!(s.validate.bootstrap, 200);
        assert_eq!(s.fit.exclude_length_mm, vec![12.0]);
        let e = SessionSpec::parse(p, "[measure]\nmethd = \"kasa\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("methd") && e.contains("line 2"), "{e}");
        let e = SessionSpec::parse(p, "[calibration]\nboard = \"9\"\nsquare_mm = 25\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("calibration.board"), "{e}");
    }

    #[test]
    fn numbers_in_names_sort_by_value() {
        let mut v = vec!["single-12mm", "single-3mm", "single-9mm", "two-joint-6mm"];
        v.sort_by_key(|s| natural_key(s));
        assert_eq!(
            v,
            ["single-3mm", "single-9mm", "single-12mm", "two-joint-6mm"]
        );
    }
}
