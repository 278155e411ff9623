//! The inputs of `fit-modulus` and `validate`: single-module files (or the bundled
//! reconstructed Table 4.1) and multi-joint tables (or the bundled Tables 4.3–4.5), each point
//! given the module it was measured with.
//!
//! # Conventions
//! Joint lengths mm, tensions N, bend angles degrees, as in the files. The bundled data was
//! measured with Table 2.2's module and is always modelled with it; module flags apply to
//! input files only (a note says so when they differ).

use super::data::{
    average_cases, bundled_single, bundled_tables, read_multi_noted, read_single, set_module,
    AveragedPoint,
};
use super::{ModulusError, MultiJointTable, SinglePoint};
use crate::input::values::ValueError;
use crate::mechanics::ModuleDimensions;
use crate::output::{print::is_stdio, GuardError, OutDir, Policy};
use std::path::{Path, PathBuf};

/// The name of the bundled single-module set.
pub const BUNDLED_SINGLE: &str =
    "bundled datasets/paper/table-4.1-reconstructed.csv (RECONSTRUCTED)";

/// Single-module points read from files or the bundled set.
#[derive(Debug, Clone)]
pub struct SingleInputs {
    /// Every point, each with its module.
    pub points: Vec<SinglePoint>,
    /// Rows skipped, each with its file and line.
    pub skipped: Vec<String>,
    /// Where the points come from (file names, or the bundled set).
    pub source: String,
    /// Notes to print (module flags that do not apply to the bundled set).
    pub notes: Vec<String>,
}

/// Why the module flags do not apply to the bundled data.
pub fn bundled_note(what: &str) -> String {
    format!(
        "note: the module flags apply to input files only; the bundled {what} was measured with \
         Table 2.2's module and is modelled with it"
    )
}

/// Reads the single-module inputs (`length_mm` for files without a length column), every
/// point measured with `module`; no inputs: the bundled set with Table 2.2's module.
pub fn load_single(
    inputs: &[PathBuf],
    length_mm: Option<f64>,
    module: ModuleDimensions,
) -> Result<SingleInputs, ModulusError> {
    if inputs.is_empty() {
        let notes = if module.is_nominal() {
            vec![]
        } else {
            vec![bundled_note("single-module set")]
        };
        return Ok(SingleInputs {
            points: bundled_single()?,
            skipped: vec![],
            source: BUNDLED_SINGLE.into(),
            notes,
        });
    }
    let mut points = Vec::new();
    let mut skipped = Vec::new();
    let mut notes = Vec::new();
    for p in inputs {
        let (pts, sk) = read_single(p, length_mm)?;
        notes.extend(unused_length_note(p, &pts, length_mm));
        points.extend(pts);
        skipped.extend(sk);
    }
    set_module(&mut points, module);
    let names: Vec<String> = inputs.iter().map(|p| p.display().to_string()).collect();
    Ok(SingleInputs {
        points,
        skipped,
        source: names.join(", "),
        notes,
    })
}

/// A note when `--length-mm` was given but the file's own `length_mm` column gives other
/// lengths (the flag is only for files without that column, so it was not used).
fn unused_length_note(
    path: &Path,
    points: &[SinglePoint],
    length_mm: Option<f64>,
) -> Option<String> {
    let flag = length_mm?;
    let mut lengths: Vec<f64> = points.iter().map(|p| p.length_mm).collect();
    lengths.sort_by(f64::total_cmp);
    lengths.dedup();
    if lengths.iter().all(|&l| l == flag) {
        return None;
    }
    let list: Vec<String> = lengths.iter().map(|l| format!("{l}")).collect();
    Some(format!(
        "note: {}: --length-mm {flag} is not used: the file's length_mm column gives {} mm",
        path.display(),
        list.join(", ")
    ))
}

/// Reads the multi-joint tables (`lengths_mm[i]` for file i without a length column), each
/// measured with `module`; no files: the bundled Tables 4.3–4.5. Returns the tables and the
/// notes (the bundled note, skipped cells with their lines).
pub fn load_multi(
    files: &[PathBuf],
    lengths_mm: &[f64],
    module: ModuleDimensions,
) -> Result<(Vec<MultiJointTable>, Vec<String>), ModulusError> {
    if files.is_empty() {
        let notes = if module.is_nominal() {
            vec![]
        } else {
            vec![bundled_note("Tables 4.3–4.5")]
        };
        return Ok((bundled_tables()?, notes));
    }
    let mut tables = Vec::new();
    let mut notes = Vec::new();
    for (i, p) in files.iter().enumerate() {
        // Missing cells (a case whose frames failed) are skipped, each with its line.
        let (t, n) = read_multi_noted(p, lengths_mm.get(i).copied())?;
        notes.extend(n);
        tables.push(t.with_module(module));
    }
    // Every measure output is called summary.csv: tables of the same file name are named by
    // their folder too, so their rows, plots and files stay apart.
    let shared: Vec<bool> = tables
        .iter()
        .map(|t| tables.iter().filter(|u| u.name == t.name).count() > 1)
        .collect();
    for i in 0..tables.len() {
        if shared[i] {
            let folder = files[i]
                .parent()
                .and_then(|d| d.file_name())
                .map(|d| d.to_string_lossy().into_owned());
            if let Some(folder) = folder {
                tables[i].name = format!("{folder}/{}", tables[i].name);
            }
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    for (t, p) in tables.iter().zip(files) {
        if !seen.insert(t.name.clone()) {
            return Err(ModulusError::BadFile {
                path: p.clone(),
                problem: format!(
                    "another --multi table has the same name '{}': give the files distinct \
                     names or folders",
                    t.name
                ),
            });
        }
    }
    Ok((tables, notes))
}

/// Why the output folder of `fit-modulus` or `validate` cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OutFolderError {
    /// `--out` is the folder of an input.
    #[error("--out {} is the folder of input {}: tendon-bench never writes into an input folder", .out.display(), .input.display())]
    InputFolder {
        /// The output folder as given.
        out: PathBuf,
        /// The input inside it.
        input: PathBuf,
    },
    /// The output guard refused the folder.
    #[error(transparent)]
    Guard(#[from] GuardError),
}

/// Opens the output folder `out` of the command `owner`: never the folder of one of `inputs`
/// (`-`, stdin, is no folder), earlier results replaced only with `force`.
pub fn open_out(
    out: &Path,
    inputs: &[PathBuf],
    owner: &str,
    force: bool,
) -> Result<OutDir, OutFolderError> {
    let inputs: Vec<&Path> = inputs
        .iter()
        .map(|p| p.as_path())
        .filter(|p| !is_stdio(p))
        .collect();
    let o = std::fs::canonicalize(out).unwrap_or_else(|_| out.to_path_buf());
    for i in &inputs {
        let folder = |d: &Path| {
            std::fs::canonicalize(if d.as_os_str().is_empty() {
                Path::new(".")
            } else {
                d
            })
            .ok()
        };
        if i.parent().and_then(folder).is_some_and(|dir| o == dir) {
            return Err(OutFolderError::InputFolder {
                out: out.to_path_buf(),
                input: i.to_path_buf(),
            });
        }
    }
    Ok(OutDir::open(out, &inputs, owner, Policy::Fresh, force)?)
}

/// The held-out single-module points of `--validation` (`length_mm` for a file without a
/// length column), measured with `module` and averaged over the loading cases.
pub fn load_validation(
    path: &Path,
    length_mm: Option<f64>,
    module: ModuleDimensions,
) -> Result<Vec<AveragedPoint>, ModulusError> {
    let mut v = read_single(path, length_mm)?.0;
    set_module(&mut v, module);
    Ok(average_cases(&v))
}

/// Refuses `--multi-length-mm` values that are not one per `--multi` file (none is fine).
pub fn check_multi_lengths(files: &[PathBuf], lengths_mm: &[f64]) -> Result<(), ValueError> {
    if !files.is_empty() && !lengths_mm.is_empty() && lengths_mm.len() != files.len() {
        return Err(ValueError(format!(
            "--multi-length-mm has {} values for {} --multi files: give one per file, in order",
            lengths_mm.len(),
            files.len()
        )));
    }
    Ok(())
}

/// The joint lengths (mm) left out of the surface fit, as typed for `--exclude-length-mm`
/// (`none`: every length is kept).
pub fn excluded_lengths(spec: &[String]) -> Result<Vec<f64>, ValueError> {
    if spec.len() == 1 && spec[0].eq_ignore_ascii_case("none") {
        return Ok(vec![]);
    }
    spec.iter()
        .map(|s| match s.trim().parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
            Ok(v) => Err(ValueError(format!(
                "invalid parameter exclude_length_mm = {v}: must be finite and > 0"
            ))),
            Err(_) => Err(ValueError(format!(
                "--exclude-length-mm: '{s}' is not a number"
            ))),
        })
        .collect()
}
