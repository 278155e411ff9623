//! `truth.csv`, a synthetic dataset's ground truth: one row per (frame, joint), written by
//! [`super::bench::write_bench_dataset`] beside the frames. This module owns the format — the
//! typed row, the writer, the reader and the one scorer of measured angles against it
//! ([`truth_errors`]); the report, the session summary and the benchmarks use it (the accuracy
//! script `scripts/score_truth.py` reads the documented columns below).
//!
//! # Columns
//! | column | unit | meaning |
//! |---|---|---|
//! | `frame` | | the frame's file name (manifest.csv) |
//! | `case` | | the manifest's case number |
//! | `tension_n` | N | the tendon tension the angles were computed for |
//! | `joint` | | joint number, 1 = nearest the base |
//! | `length_mm` | mm | the joint's (tube's) length |
//! | `marker_length_mm` | mm | the painted marker's length along the joint |
//! | `colour` | | the marker colour of rig.toml |
//! | `bend_deg` | ° | the true bend angle of the joint |
//! | `rotation_deg` | ° | the module's rotation in the image plane |
//! | `occluded_fraction` | | share of the marker hidden by an occluder (0 = none) |
//! | `px_per_mm` | px/mm | the nominal image scale |
//! | `gap_mm` | mm | total length of the painted marker's gaps (0 = none) |

use crate::measure::angles::AngleRow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The file's name in a synthetic dataset folder.
pub const FILE: &str = "truth.csv";

/// The header, in order.
pub const COLUMNS: [&str; 12] = [
    "frame",
    "case",
    "tension_n",
    "joint",
    "length_mm",
    "marker_length_mm",
    "colour",
    "bend_deg",
    "rotation_deg",
    "occluded_fraction",
    "px_per_mm",
    "gap_mm",
];

/// One row of truth.csv.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthRow {
    /// The frame's file name.
    pub frame: String,
    /// The manifest's case number.
    pub case: u32,
    /// Tendon tension (N).
    pub tension_n: f64,
    /// Joint number, 1 = base.
    pub joint: usize,
    /// The joint's length (mm).
    pub length_mm: f64,
    /// The marker's length (mm).
    pub marker_length_mm: f64,
    /// The marker colour's name.
    pub colour: String,
    /// The true bend angle (°).
    pub bend_deg: f64,
    /// The module's in-plane rotation (°).
    pub rotation_deg: f64,
    /// Share of the marker occluded.
    pub occluded_fraction: f64,
    /// Nominal image scale (px/mm).
    pub px_per_mm: f64,
    /// Total gap length of the painted marker (mm).
    pub gap_mm: f64,
}

/// The file's text for `rows`: numbers in their shortest exact form, `gap_mm` to 0.1 µm.
pub fn to_csv(rows: &[TruthRow]) -> String {
    let mut out = COLUMNS.join(",");
    out.push('\n');
    for r in rows {
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{:.4}\n",
            r.frame,
            r.case,
            r.tension_n,
            r.joint,
            r.length_mm,
            r.marker_length_mm,
            r.colour,
            r.bend_deg,
            r.rotation_deg,
            r.occluded_fraction,
            r.px_per_mm,
            r.gap_mm
        ));
    }
    out
}

/// Why truth.csv could not be read.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum TruthError {
    /// The file could not be read or is not CSV.
    #[error("{}: cannot read: {message}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A required column is missing.
    #[error("{}: not a truth.csv: no column '{column}' (found: {found})", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column looked for.
        column: &'static str,
        /// The header found.
        found: String,
    },
    /// A cell is not a value of its column.
    #[error("{}:{line}: column '{column}': invalid value {value:?}", path.display())]
    BadValue {
        /// The file.
        path: PathBuf,
        /// The line (1 = header).
        line: u64,
        /// The column.
        column: &'static str,
        /// The cell's text.
        value: String,
    },
}

/// Parses truth.csv text. Required columns: `frame`, `joint`, `bend_deg`; the others may be
/// absent (files of older versions) and read as NaN, 0 or empty.
pub fn parse(path: &Path, text: &str) -> Result<Vec<TruthRow>, TruthError> {
    let io = |e: csv::Error| TruthError::Io {
        path: path.into(),
        message: e.to_string(),
    };
    let mut r = csv::ReaderBuilder::new()
        .flexible(true)
        .from_reader(text.as_bytes());
    let header: Vec<String> = r
        .headers()
        .map_err(io)?
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    let at: Vec<Option<usize>> = COLUMNS
        .iter()
        .map(|c| header.iter().position(|h| h == c))
        .collect();
    for need in ["frame", "joint", "bend_deg"] {
        let i = COLUMNS.iter().position(|c| *c == need).unwrap_or(0);
        if at[i].is_none() {
            return Err(TruthError::MissingColumn {
                path: path.into(),
                column: need,
                found: header.join(", "),
            });
        }
    }
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(io)?;
        let line = rec.position().map_or(0, |p| p.line());
        let cell = |name: &'static str| -> &str {
            let i = COLUMNS.iter().position(|c| *c == name).unwrap_or(0);
            at[i].and_then(|c| rec.get(c)).unwrap_or("").trim()
        };
        let bad = |column: &'static str| TruthError::BadValue {
            path: path.into(),
            line,
            column,
            value: cell(column).to_string(),
        };
        let number = |column: &'static str| -> Result<f64, TruthError> {
            match cell(column) {
                "" => Ok(f64::NAN),
                s => s.parse::<f64>().map_err(|_| bad(column)),
            }
        };
        let whole = |column: &'static str| -> Result<usize, TruthError> {
            match cell(column) {
                "" => Ok(0),
                s => s.parse().map_err(|_| bad(column)),
            }
        };
        rows.push(TruthRow {
            frame: cell("frame").to_string(),
            case: match cell("case") {
                "" => 0,
                v => v.parse().map_err(|_| bad("case"))?,
            },
            tension_n: number("tension_n")?,
            joint: whole("joint")?,
            length_mm: number("length_mm")?,
            marker_length_mm: number("marker_length_mm")?,
            colour: cell("colour").to_string(),
            bend_deg: number("bend_deg")?,
            rotation_deg: number("rotation_deg")?,
            occluded_fraction: number("occluded_fraction")?,
            px_per_mm: number("px_per_mm")?,
            gap_mm: number("gap_mm")?,
        });
    }
    Ok(rows)
}

/// Reads a truth.csv file (see [`parse`]).
pub fn read(path: &Path) -> Result<Vec<TruthRow>, TruthError> {
    let text = crate::input::read_to_string(path).map_err(|e| TruthError::Io {
        path: path.into(),
        message: e.to_string(),
    })?;
    parse(path, &text)
}

/// The true bend angle (°) per (frame, joint): empty when the dataset has no readable
/// truth.csv (a lab dataset).
pub fn bend_by_frame_joint(rows: &[TruthRow]) -> BTreeMap<(String, usize), f64> {
    rows.iter()
        .filter(|r| r.bend_deg.is_finite())
        .map(|r| ((r.frame.clone(), r.joint), r.bend_deg))
        .collect()
}

/// Error statistics of measured angles against ground truth (°).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthErrors {
    /// Rows scored.
    pub n: usize,
    /// Root mean square of measured − true.
    pub rms_deg: f64,
    /// Mean of measured − true.
    pub bias_deg: f64,
    /// Largest |measured − true|.
    pub max_abs_deg: f64,
}

/// Errors of the measured (non-failed) angles against truth; `kasa` scores the algebraic fit's
/// column instead. `bend_deg` is an angle's size (its direction is angles.csv's `bend_dir`), so
/// it is scored against the size of the signed true angle. None when no row could be scored.
pub fn truth_errors(
    rows: &[AngleRow],
    truth: &BTreeMap<(String, usize), f64>,
    kasa: bool,
) -> Option<TruthErrors> {
    let e: Vec<f64> = rows
        .iter()
        .filter(|r| !r.failed())
        .filter_map(|r| {
            let m = if kasa { r.kasa_bend_deg } else { r.bend_deg };
            let t = truth.get(&(r.frame.clone(), r.joint))?;
            m.is_finite().then_some(m - t.abs())
        })
        .collect();
    if e.is_empty() {
        return None;
    }
    let n = e.len() as f64;
    Some(TruthErrors {
        n: e.len(),
        rms_deg: (e.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
        bias_deg: e.iter().sum::<f64>() / n,
        max_abs_deg: e.iter().fold(0.0, |a, x| a.max(x.abs())),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(frame: &str, joint: usize, bend_deg: f64, gap_mm: f64) -> TruthRow {
        TruthRow {
            frame: frame.into(),
            case: 2,
            tension_n: 1.5,
            joint,
            length_mm: 3.0,
            marker_length_mm: 2.5,
            colour: "blue".into(),
            bend_deg,
            rotation_deg: -4.0,
            occluded_fraction: 0.0,
            px_per_mm: 18.0,
            gap_mm,
        }
    }

    #[test]
    fn written_rows_read_back_equal() {
        let rows = vec![
            row("f001.png", 1, 12.345678901234, 0.0),
            row("f001.png", 2, 0.1, 0.2634),
        ];
        let text = to_csv(&rows);
        assert!(text.starts_with("frame,case,tension_n,joint,length_mm,"));
        let back = parse(Path::new("truth.csv"), &text).unwrap();
        assert_eq!(back, rows);
    }

    #[test]
    fn a_bad_cell_names_file_line_column_and_value() {
        let text = "frame,joint,bend_deg\nf.png,1,12\nf.png,two,3\n";
        let e = parse(Path::new("d/truth.csv"), text)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "d/truth.csv:3: column 'joint': invalid value \"two\"");
        let e = parse(Path::new("t.csv"), "frame,bend\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no column 'joint'"), "{e}");
    }

    #[test]
    fn the_scorer_skips_failed_rows_and_rows_without_truth() {
        // Two scored rows with errors +0.3 and −0.1 → RMS √0.05, bias 0.1, max 0.3 (exact
        // arithmetic; 1e-12 for rounding).
        let truth = bend_by_frame_joint(&[
            row("a", 1, 10.0, 0.0),
            row("a", 2, 20.0, 0.0),
            row("b", 1, 5.0, 0.0),
        ]);
        let text = "frame,case,tension_n,joint,bend_deg,status,reason\n\
                    a,1,1,1,10.3,ok,\na,1,1,2,19.9,warning,x\nb,1,1,1,,failed,gross\nc,1,1,1,7,ok,\n";
        let rows = crate::measure::angles::parse(Path::new("angles.csv"), text).unwrap();
        let e = truth_errors(&rows, &truth, false).unwrap();
        assert_eq!(e.n, 2);
        assert!((e.rms_deg - 0.05f64.sqrt()).abs() < 1e-12, "{e:?}");
        assert!((e.bias_deg - 0.1).abs() < 1e-12, "{e:?}");
        assert!((e.max_abs_deg - 0.3).abs() < 1e-12, "{e:?}");
        assert!(truth_errors(&rows, &truth, true).is_none());
    }
}
