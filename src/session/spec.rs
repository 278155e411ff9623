//! `session.toml`: what a session folder holds and how its stages are set.
//!
//! ```toml
//! [calibration]              # optional; without photos the rigs' own calibration files are used
//! folder = "calibration"     # checkerboard photos, relative to the session folder
//! board = "9x6"              # inner corners, columns x rows
//! square_mm = 25.0
//! max_rms_px = 2.0           # optional: the largest RMS accepted (calibrate --max-rms-px)
//! [measure]
//! method = "geometric"       # geometric, hyper, taubin or kasa (Eqs 4.1–4.4)
//! overlays = 3               # overlay PNGs kept per dataset (first frames; 0: none)
//! vertebrae = true           # also read each joint from its vertebrae's outlines (measure --no-vertebrae)
//! [fit]
//! exclude_length_mm = [12.0] # lengths left out of the Eq 4.5 surface fit
//! [validate]
//! bootstrap = 200            # residual-bootstrap refits for the best variant (0: none)
//! seed = 1
//! ```
//! Datasets are every non-hidden sub-folder other than the calibration folder, sorted by name,
//! unless `datasets` lists them. An entry is either the *name* of a sub-folder of the session
//! (one plain folder name: no `/`, no `..`, not absolute, not hidden), or a table naming a folder
//! anywhere, `{ path = "/data/2026-12-15/two-joint-6mm", name = "yesterday" }` (`path`
//! relative to the session folder or absolute; `name` optional, by default the folder's own name
//! made safe). The name is the dataset's folder under `--out/measure/`, so it must be unique.
//! An entry that breaks these rules is refused with its line and left out; the others run.
//! Unknown keys are errors naming the line.
//!
//! ```toml
//! datasets = ["single-6mm", { path = "../2026-12-15/two-joint-6mm" }]
//! ```

use crate::camera::BoardGeometry;
use crate::fit::Method;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// File name of the session description.
pub const SESSION_FILE: &str = "session.toml";

/// Why session.toml could not be used.
#[derive(Debug, Error)]
pub enum SpecError {
    /// The file could not be read as text (size, encoding).
    #[error(transparent)]
    Input(crate::input::InputError),
    /// The file or folder could not be read.
    #[error("{path}: {message}")]
    Read {
        /// The file or folder.
        path: PathBuf,
        /// The system's reason.
        message: String,
    },
    /// The file is not valid TOML for a session.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message, with the line.
        message: String,
    },
    /// A parameter with a value it cannot have.
    #[error("{path}: invalid parameter {name} = {value}: {expected}")]
    Parameter {
        /// The file, with the line where known (`session.toml:7`).
        path: PathBuf,
        /// The parameter's name.
        name: &'static str,
        /// The value found.
        value: String,
        /// What the parameter accepts.
        expected: String,
    },
}

/// The `[calibration]` section: the session's calibration photos and their board.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSpec {
    /// The folder of calibration photos, relative to the session folder (default `calibration`).
    #[serde(default = "default_calibration_folder")]
    pub folder: String,
    /// The board, e.g. `chessboard 9x6` (inner corners) — see `calibrate --board`.
    pub board: String,
    /// The board's square size (mm).
    pub square_mm: f64,
    /// The largest overall RMS reprojection error accepted (px; `calibrate --max-rms-px`);
    /// absent: calibrate's default. A calibration above it is refused, and each dataset is then
    /// measured with its rig's own file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_rms_px: Option<f64>,
}

fn default_calibration_folder() -> String {
    "calibration".into()
}

/// The `[measure]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasureSpec {
    /// The arc fit used for bend angles.
    #[serde(default)]
    pub method: Method,
    /// Overlay pictures kept per dataset (of the first frames); 0 writes none.
    #[serde(default = "three")]
    pub overlays: usize,
    /// Read each joint's bend also from the outlines of its vertebrae (false: the markers
    /// alone, `measure --no-vertebrae`).
    #[serde(default = "yes")]
    pub vertebrae: bool,
}

impl Default for MeasureSpec {
    fn default() -> Self {
        MeasureSpec {
            method: Method::default(),
            overlays: three(),
            vertebrae: yes(),
        }
    }
}

fn yes() -> bool {
    true
}

fn three() -> usize {
    3
}

/// The `[fit]` section (fit-modulus).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSpec {
    /// Joint lengths (mm) left out of the Eq 4.5 surface fit (default 12 mm, as the dissertation did).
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

/// The `[validate]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidateSpec {
    /// Bootstrap resamples for the identified parameters' intervals (0 = none).
    #[serde(default = "default_bootstrap")]
    pub bootstrap: usize,
    /// The bootstrap's random seed.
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

/// One entry of `datasets`: a sub-folder's name, or a folder anywhere with an optional name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum DatasetRef {
    /// The name of a sub-folder of the session folder.
    Name(String),
    /// A folder given by path (relative to the session folder, or absolute).
    Path {
        /// The folder.
        path: String,
        /// Its name in the run (default: the folder's own name).
        #[serde(default)]
        name: Option<String>,
    },
}

/// A dataset of the session: its name (its folder under `--out/measure/`) and its folder.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetEntry {
    /// The dataset's name: its folder under `--out/measure/`.
    pub name: String,
    /// The dataset folder.
    pub dir: PathBuf,
    /// The line of its `datasets` entry in session.toml (none for discovered sub-folders).
    pub line: Option<usize>,
}

/// The parsed `session.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SessionSpec {
    /// A note shown at the top of the report.
    #[serde(default)]
    pub title: Option<String>,
    /// The calibration photos; without it each dataset uses its rig's calibration file.
    #[serde(default)]
    pub calibration: Option<CalibrationSpec>,
    /// Dataset folders; default every sub-folder but the calibration folder.
    #[serde(default)]
    pub datasets: Option<Vec<toml::Spanned<DatasetRef>>>,
    /// How frames are measured.
    #[serde(default)]
    pub measure: MeasureSpec,
    /// How the modulus surface is fitted.
    #[serde(default)]
    pub fit: FitSpec,
    /// How the models are validated.
    #[serde(default)]
    pub validate: ValidateSpec,
    /// The file this was read from (for messages).
    #[serde(skip)]
    pub source: Option<PathBuf>,
    /// The line of each `datasets` entry.
    #[serde(skip)]
    pub dataset_lines: Vec<usize>,
}

/// 1-based line of byte offset `at` in `text`.
fn line_of(text: &str, at: usize) -> usize {
    1 + text
        .as_bytes()
        .iter()
        .take(at.min(text.len()))
        .filter(|&&b| b == b'\n')
        .count()
}

/// True when `name` is one plain, visible folder name (no separator, `..`, root or leading dot).
pub fn is_plain_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && !name.contains(['/', '\\', '\0'])
        && Path::new(name).components().count() == 1
}

/// A safe dataset name from a folder name: characters other than letters, digits, `.`, `_` and
/// `-` become `-`, leading dots are dropped; empty gives `dataset`.
pub fn sanitise_name(raw: &str) -> String {
    let s: String = raw
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '-'
            }
        })
        .collect();
    let s = s.trim_start_matches('.').to_string();
    if s.is_empty() {
        "dataset".into()
    } else {
        s
    }
}

impl SessionSpec {
    /// Parses `text` (the content of `path`), checking values.
    pub fn parse(path: &Path, text: &str) -> Result<SessionSpec, SpecError> {
        let mut spec: SessionSpec = toml::from_str(text).map_err(|e| SpecError::Parse {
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
        if let Some(v) = spec.calibration.as_ref().and_then(|c| c.max_rms_px) {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(
                    "calibration.max_rms_px",
                    v.to_string(),
                    "a finite RMS > 0 px",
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
        spec.source = Some(path.to_path_buf());
        spec.dataset_lines = spec
            .datasets
            .iter()
            .flatten()
            .map(|d| line_of(text, d.span().start))
            .collect();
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
        let text =
            crate::input::read_text(&path, "session.toml", crate::input::limits::SESSION_TOML)
                .map_err(SpecError::Input)?;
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

    /// The dataset folders of the session in `dir`, and the entries refused (each naming the
    /// file, key and line). Listed entries keep their order; discovered sub-folders are sorted
    /// by name.
    pub fn dataset_dirs(
        &self,
        dir: &Path,
    ) -> Result<(Vec<DatasetEntry>, Vec<SpecError>), SpecError> {
        let cal = self.calibration_dir(dir);
        let Some(list) = &self.datasets else {
            return Ok((discover_datasets(dir, &cal)?, vec![]));
        };
        let file = self
            .source
            .clone()
            .unwrap_or_else(|| dir.join(SESSION_FILE));
        let cal_resolved = resolve(&cal);
        let mut entries: Vec<DatasetEntry> = Vec::new();
        let mut refused = Vec::new();
        for (k, item) in list.iter().enumerate() {
            let line = self.dataset_lines.get(k).copied();
            let at = match line {
                Some(l) => format!("{}:{l}", file.display()),
                None => file.display().to_string(),
            };
            let refuse = |value: String, expected: &str| SpecError::Parameter {
                path: PathBuf::from(&at),
                name: "datasets",
                value,
                expected: expected.into(),
            };
            match listed_entry(item.get_ref(), dir, line, &refuse)
                .and_then(|e| distinct_entry(e, &entries, &cal_resolved, &refuse))
            {
                Ok(entry) => entries.push(entry),
                Err(e) => refused.push(e),
            }
        }
        Ok((entries, refused))
    }
}

/// `p` resolved (links, `..`), or as given when it cannot be.
fn resolve(p: &Path) -> PathBuf {
    crate::output::guard::resolve(p).unwrap_or_else(|_| p.to_path_buf())
}

/// Without a `datasets` list: every sub-folder of `dir` but hidden ones and the calibration
/// folder `cal`, in natural order.
fn discover_datasets(dir: &Path, cal: &Path) -> Result<Vec<DatasetEntry>, SpecError> {
    let rd = std::fs::read_dir(dir).map_err(|e| SpecError::Read {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut out: Vec<DatasetEntry> = rd
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().map(|t| t.is_dir()).unwrap_or(false))
        .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
        .filter(|(n, p)| !n.starts_with('.') && *p != cal)
        .map(|(name, dir)| DatasetEntry {
            name,
            dir,
            line: None,
        })
        .collect();
    out.sort_by_key(|a| natural_key(&a.name));
    Ok(out)
}

/// The entry of one `datasets` item (of session line `line`), or why it is refused.
fn listed_entry(
    item: &DatasetRef,
    dir: &Path,
    line: Option<usize>,
    refuse: &dyn Fn(String, &str) -> SpecError,
) -> Result<DatasetEntry, SpecError> {
    Ok(match item {
        DatasetRef::Name(n) => {
            if !is_plain_name(n) {
                return Err(refuse(
                    format!("{n:?}"),
                    "a dataset name is one folder inside the session folder (no '/', '..', leading '.' or absolute path); for a folder elsewhere write { path = \"...\" }",
                ));
            }
            DatasetEntry {
                name: n.clone(),
                dir: dir.join(n),
                line,
            }
        }
        DatasetRef::Path { path, name } => {
            if path.trim().is_empty() {
                return Err(refuse("{ path = \"\" }".into(), "a folder path"));
            }
            let folder = dir.join(path);
            let name = match name {
                Some(n) if !is_plain_name(n) => {
                    return Err(refuse(
                        format!("{{ name = {n:?} }}"),
                        "a plain folder name (no '/', '..', leading '.')",
                    ));
                }
                Some(n) => n.clone(),
                None => sanitise_name(
                    &resolve(&folder)
                        .file_name()
                        .map(|f| f.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                ),
            };
            DatasetEntry {
                name,
                dir: folder,
                line,
            }
        }
    })
}

/// `entry` when it is not the calibration folder and neither its name nor its folder is already
/// among `entries`.
fn distinct_entry(
    entry: DatasetEntry,
    entries: &[DatasetEntry],
    cal_resolved: &Path,
    refuse: &dyn Fn(String, &str) -> SpecError,
) -> Result<DatasetEntry, SpecError> {
    let r = resolve(&entry.dir);
    if r == cal_resolved {
        return Err(refuse(
            format!("{:?}", entry.name),
            "the calibration photos' folder is not a dataset",
        ));
    }
    if let Some(prev) = entries.iter().find(|e| e.name == entry.name) {
        return Err(refuse(
            format!("{:?}", entry.name),
            &format!(
                "a name may be used only once: it is also the entry of line {} (give {{ path = ..., name = \"other\" }})",
                prev.line.unwrap_or(0)
            ),
        ));
    }
    if let Some(prev) = entries.iter().find(|e| resolve(&e.dir) == r) {
        return Err(refuse(
            format!("{:?}", entry.name),
            &format!(
                "a folder listed once: {} is already entry {:?}",
                r.display(),
                prev.name
            ),
        ));
    }
    Ok(entry)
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
        assert!(s.measure.vertebrae, "the vertebrae are read by default");
        let off = SessionSpec::parse(p, "[measure]\nvertebrae = false\n").unwrap();
        assert!(!off.measure.vertebrae);
        let e = SessionSpec::parse(p, "[measure]\nvertebrae = \"yes\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("vertebrae") && e.contains("line 2"), "{e}");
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
    fn the_calibration_rms_limit_is_read_and_checked() {
        let p = Path::new("session.toml");
        let s = SessionSpec::parse(
            p,
            "[calibration]\nboard = \"9x6\"\nsquare_mm = 25\nmax_rms_px = 3.5\n",
        )
        .unwrap();
        assert_eq!(s.calibration.unwrap().max_rms_px, Some(3.5));
        let e = SessionSpec::parse(
            p,
            "[calibration]\nboard = \"9x6\"\nsquare_mm = 25\nmax_rms_px = -1\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("calibration.max_rms_px") && e.contains("-1"),
            "{e}"
        );
    }
    #[test]
    fn dataset_entries_are_names_or_paths_and_refusals_name_their_line() {
        let d = tempfile::tempdir().unwrap();
        let dir = d.path().join("s");
        let text = "datasets = [\n  \"a\",\n  \"/abs/x\",\n  \"../up\",\n  \"a\",\n  { path = \"/data/old run/two-joint\" },\n  { path = \"q\", name = \"../n\" },\n  \"calibration\",\n  \".hidden\",\n]\n";
        let p = dir.join(SESSION_FILE);
        let spec = SessionSpec::parse(&p, text).unwrap();
        let (ok, refused) = spec.dataset_dirs(&dir).unwrap();
        let names: Vec<&str> = ok.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["a", "two-joint"]);
        assert_eq!(ok[1].dir, PathBuf::from("/data/old run/two-joint"));
        assert_eq!(ok[1].line, Some(6));
        let msgs: Vec<String> = refused.iter().map(|e| e.to_string()).collect();
        let at = |line: usize| format!("{}:{line}: invalid parameter datasets", p.display());
        for (k, line) in [3, 4, 5, 7, 8, 9].iter().enumerate() {
            assert!(msgs[k].starts_with(&at(*line)), "{k}: {}", msgs[k]);
        }
        assert_eq!(msgs.len(), 6, "{msgs:?}");
        assert!(msgs[0].contains("{ path"), "{}", msgs[0]);
        assert!(
            msgs[2].contains("line 2"),
            "duplicate names the first: {}",
            msgs[2]
        );
        assert_eq!(sanitise_name("old run (2)"), "old-run--2-");
        assert_eq!(sanitise_name(".."), "dataset");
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
