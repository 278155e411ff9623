//! `angles.csv`, the measured bend angles: one row per (frame, joint), in manifest order. This
//! module owns the format — the typed row, the writer and the reader side by side; every other
//! place in the crate reads the file through [`read`] (the modulus loader takes the columns it
//! names below). Scripts read it by these column names.
//!
//! # Columns
//! | column | unit | meaning |
//! |---|---|---|
//! | `frame` | | the frame's file name (manifest.csv) |
//! | `case` | | the manifest's case number |
//! | `tension_n` | N | the tendon tension |
//! | `joint` | | joint number, 1 = nearest the base |
//! | `colour` | | the marker colour of rig.toml |
//! | `bend_deg` | ° | the bend angle's size (see `bend_dir`); **empty** on a failed row (no measurement) |
//! | `sector_deg` | ° | the arc's sector angle |
//! | `radius_mm` | mm | the fitted circle's radius (`inf` for a straight marker) |
//! | `fit_rmse_mm` | mm | RMS distance of the centre-line points to the fitted arc |
//! | `arc_length_mm` | mm | the length of marker seen |
//! | `n_points` | | centre-line points fitted |
//! | `status` | | `ok`, `warning` (flagged, see `reason`) or `failed` |
//! | `reason` | | why a row is flagged or failed; empty when ok |
//! | `method` | | the arc fit (`geometric`, `kasa`, …) |
//! | `kasa_bend_deg` | ° | the algebraic (Kåsa) fit's angle beside, for comparison |
//! | `bend_sigma_deg` | ° | standard uncertainty of `bend_deg` |
//! | `fit` | | which fit produced `bend_deg`: `single` (the marker alone) or `chain` (with its neighbours), `+vertebrae` when combined with the vertebra outlines' reading |
//! | `diagnostic_bend_deg` | ° | on a failed row, the rejected fit's angle — for diagnosis, never a measurement |
//! | `gap_mm` | mm | ink gaps bridged along the marker |
//! | `washed_fraction` | | share of the marker's length washed out by a highlight |
//! | `bend_dir` | | `1` when the joint bends counter-clockwise seen from the camera going from the module's base to its tip, `-1` clockwise; empty when it cannot be told (a one-joint module, a failed joint, no other marker measured in the frame) or the bend is under twice its `bend_sigma_deg`. `bend_deg` is the angle's size; summary.csv counts a joint that bends the other way from the base joint as negative |
//! | `marker_bend_deg` | ° | the marker's own reading (its arc, `fit` single or chain) before the vertebrae's was combined with it; empty on a failed row |
//! | `marker_sigma_deg` | ° | its standard uncertainty |
//! | `vertebrae_bend_deg` | ° | the bend read from the outlines of the two vertebrae the joint joins; empty when they were not read. When it agrees with the marker's within 3σ, `bend_deg` is the two combined (`fit` ends in `+vertebrae`); otherwise `bend_deg` is the marker's and the row is flagged |
//! | `vertebrae_sigma_deg` | ° | its standard uncertainty |
//!
//! A number that does not exist is an empty cell; an infinite radius is `inf`.

use std::path::{Path, PathBuf};

/// The file's name in a measure output folder.
pub const FILE: &str = "angles.csv";

/// The header, in order.
pub const COLUMNS: [&str; 25] = [
    "frame",
    "case",
    "tension_n",
    "joint",
    "colour",
    "bend_deg",
    "sector_deg",
    "radius_mm",
    "fit_rmse_mm",
    "arc_length_mm",
    "n_points",
    "status",
    "reason",
    "method",
    "kasa_bend_deg",
    "bend_sigma_deg",
    "fit",
    "diagnostic_bend_deg",
    "gap_mm",
    "washed_fraction",
    "bend_dir",
    "marker_bend_deg",
    "marker_sigma_deg",
    "vertebrae_bend_deg",
    "vertebrae_sigma_deg",
];

/// Status value of a failed row.
pub const FAILED: &str = "failed";

/// One row of angles.csv. Missing numbers are NaN.
#[derive(Debug, Clone, PartialEq)]
pub struct AngleRow {
    /// The frame's file name (manifest.csv).
    pub frame: String,
    /// The manifest's case number.
    pub case: u32,
    /// The tendon tension (N).
    pub tension_n: f64,
    /// Joint number, 1 = nearest the base.
    pub joint: usize,
    /// The marker colour of rig.toml.
    pub colour: String,
    /// The bend angle (°); NaN on a failed row (no measurement).
    pub bend_deg: f64,
    /// The arc's sector angle (°).
    pub sector_deg: f64,
    /// The fitted circle's radius (mm; +∞ for a straight marker).
    pub radius_mm: f64,
    /// RMS distance of the centre-line points to the fitted arc (mm).
    pub fit_rmse_mm: f64,
    /// The length of marker seen (mm).
    pub arc_length_mm: f64,
    /// Centre-line points fitted.
    pub n_points: usize,
    /// `ok`, `warning` (flagged, see `reason`) or `failed` ([`FAILED`]).
    pub status: String,
    /// Why the row is flagged or failed; empty when ok.
    pub reason: String,
    /// The arc fit (`geometric`, `kasa`, …).
    pub method: String,
    /// The algebraic (Kåsa) fit's angle beside, for comparison (°).
    pub kasa_bend_deg: f64,
    /// Standard uncertainty of `bend_deg` (°).
    pub bend_sigma_deg: f64,
    /// Which fit produced `bend_deg`.
    pub fit: String,
    /// On a failed row, the rejected fit's angle (°): for diagnosis, never a measurement.
    pub diagnostic_bend_deg: f64,
    /// Ink gaps bridged along the marker (mm).
    pub gap_mm: f64,
    /// Share of the marker's length washed out by a highlight (0–1).
    pub washed_fraction: f64,
    /// +1 when the joint bends counter-clockwise seen from the camera going base to tip, −1
    /// clockwise; NaN when it cannot be told (one joint, failed, straight).
    pub bend_dir: f64,
    /// The marker's own reading (°) before the vertebrae's was combined with it.
    pub marker_bend_deg: f64,
    /// σ of `marker_bend_deg` (°).
    pub marker_sigma_deg: f64,
    /// The bend read from the vertebrae's outlines (°); NaN when not read.
    pub vertebrae_bend_deg: f64,
    /// σ of `vertebrae_bend_deg` (°).
    pub vertebrae_sigma_deg: f64,
    /// The row's line in the file it was read from (0 for a row not read from a file).
    pub line: u64,
}

impl AngleRow {
    /// True for a row with no measurement.
    pub fn failed(&self) -> bool {
        self.status == FAILED
    }
}

/// A number with `d` decimals; empty when it does not exist, `inf` for +∞.
fn num(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else if v == f64::INFINITY {
        "inf".into()
    } else {
        String::new()
    }
}

/// The file's text for `rows`.
pub fn to_csv(rows: &[AngleRow]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let _ = w.write_record(COLUMNS);
    for a in rows {
        let _ = w.write_record([
            a.frame.clone(),
            a.case.to_string(),
            format!("{}", a.tension_n),
            a.joint.to_string(),
            a.colour.clone(),
            num(a.bend_deg, 4),
            num(a.sector_deg, 4),
            num(a.radius_mm, 4),
            num(a.fit_rmse_mm, 5),
            num(a.arc_length_mm, 4),
            a.n_points.to_string(),
            a.status.clone(),
            a.reason.clone(),
            a.method.clone(),
            num(a.kasa_bend_deg, 4),
            num(a.bend_sigma_deg, 4),
            a.fit.clone(),
            num(a.diagnostic_bend_deg, 4),
            num(a.gap_mm, 3),
            num(a.washed_fraction, 3),
            num(a.bend_dir, 0),
            num(a.marker_bend_deg, 4),
            num(a.marker_sigma_deg, 4),
            num(a.vertebrae_bend_deg, 4),
            num(a.vertebrae_sigma_deg, 4),
        ]);
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

/// Why angles.csv could not be read.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum AnglesError {
    /// The file could not be read, or its CSV could not be parsed.
    #[error("{}: cannot read: {message}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The reader's or CSV parser's message.
        message: String,
    },
    /// A required column is absent from the header.
    #[error("{}: not an angles.csv: no column '{column}' (found: {found})", path.display())]
    MissingColumn {
        /// The file concerned.
        path: PathBuf,
        /// The column that is missing.
        column: &'static str,
        /// The header's columns, comma-separated.
        found: String,
    },
    /// A cell holds a value its column cannot take.
    #[error("{}:{line}: column '{column}': invalid value {value:?} ({problem})", path.display())]
    BadValue {
        /// The file concerned.
        path: PathBuf,
        /// The line (1-based, header = 1) of the bad value.
        line: u64,
        /// The column of the bad value.
        column: &'static str,
        /// The cell's text.
        value: String,
        /// What is wrong with it (e.g. `not a number`).
        problem: &'static str,
    },
}

/// Parses angles.csv text. Required columns: `frame`, `case`, `tension_n`, `joint`,
/// `bend_deg`, `status`, `reason`; the others may be absent (files of older versions) and read
/// as NaN or empty.
pub fn parse(path: &Path, text: &str) -> Result<Vec<AngleRow>, AnglesError> {
    let mut r = csv::ReaderBuilder::new()
        .flexible(true)
        .from_reader(text.as_bytes());
    let header: Vec<String> = r
        .headers()
        .map_err(|e| AnglesError::Io {
            path: path.into(),
            message: e.to_string(),
        })?
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    let col = |n: &str| header.iter().position(|c| c == n);
    let need = |n: &'static str| {
        col(n).ok_or_else(|| AnglesError::MissingColumn {
            path: path.into(),
            column: n,
            found: format!(
                "{}{}",
                header.join(", "),
                crate::input::separator_hint(&header)
            ),
        })
    };
    for n in [
        "frame",
        "case",
        "tension_n",
        "joint",
        "bend_deg",
        "status",
        "reason",
    ] {
        need(n)?;
    }
    let optional: Vec<Option<usize>> = COLUMNS.iter().map(|c| col(c)).collect();
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| AnglesError::Io {
            path: path.into(),
            message: e.to_string(),
        })?;
        let line = rec.position().map_or(0, |p| p.line());
        let cell = |name: &str| -> &str {
            let i = COLUMNS.iter().position(|c| *c == name).unwrap_or(0);
            optional[i].and_then(|c| rec.get(c)).unwrap_or("").trim()
        };
        let bad = |column: &'static str, problem: &'static str| AnglesError::BadValue {
            path: path.into(),
            line,
            column,
            value: cell(column).to_string(),
            problem,
        };
        let number = |column: &'static str| -> Result<f64, AnglesError> {
            match cell(column) {
                "" => Ok(f64::NAN),
                "inf" => Ok(f64::INFINITY),
                s => s.parse::<f64>().map_err(|_| bad(column, "not a number")),
            }
        };
        let count = |column: &'static str| -> Result<usize, AnglesError> {
            match cell(column) {
                "" => Ok(0),
                s => s.parse().map_err(|_| bad(column, "not a whole number")),
            }
        };
        rows.push(AngleRow {
            frame: cell("frame").to_string(),
            case: cell("case")
                .parse()
                .map_err(|_| bad("case", "not a case number"))?,
            tension_n: number("tension_n")?,
            joint: count("joint")?,
            colour: cell("colour").to_string(),
            bend_deg: number("bend_deg")?,
            sector_deg: number("sector_deg")?,
            radius_mm: number("radius_mm")?,
            fit_rmse_mm: number("fit_rmse_mm")?,
            arc_length_mm: number("arc_length_mm")?,
            n_points: count("n_points")?,
            status: cell("status").to_string(),
            reason: cell("reason").to_string(),
            method: cell("method").to_string(),
            kasa_bend_deg: number("kasa_bend_deg")?,
            bend_sigma_deg: number("bend_sigma_deg")?,
            fit: cell("fit").to_string(),
            diagnostic_bend_deg: number("diagnostic_bend_deg")?,
            gap_mm: number("gap_mm")?,
            washed_fraction: number("washed_fraction")?,
            bend_dir: number("bend_dir")?,
            marker_bend_deg: number("marker_bend_deg")?,
            marker_sigma_deg: number("marker_sigma_deg")?,
            vertebrae_bend_deg: number("vertebrae_bend_deg")?,
            vertebrae_sigma_deg: number("vertebrae_sigma_deg")?,
            line,
        });
    }
    Ok(rows)
}

/// The rows' bend angles signed as summary.csv counts them: a joint whose `bend_dir` is the
/// opposite of the base joint's (the sign of Σ `bend_dir`·`bend_deg` over joint 1's measured
/// rows; over every joint's when that is 0; else +1) is negative. A row without a direction
/// keeps its size (its bend is under 2σ, so its sign is not known); a failed row stays NaN.
pub fn signed_bend_deg(rows: &[AngleRow]) -> Vec<f64> {
    let directed = |r: &&AngleRow| r.status != "failed" && r.bend_dir.is_finite();
    let sum = |base_only: bool| -> f64 {
        rows.iter()
            .filter(directed)
            .filter(|r| !base_only || r.joint == 1)
            .map(|r| r.bend_dir * r.bend_deg)
            .filter(|v| v.is_finite())
            .sum()
    };
    let reference = match sum(true) {
        s if s != 0.0 => s.signum(),
        _ if sum(false) < 0.0 => -1.0,
        _ => 1.0,
    };
    rows.iter()
        .map(|r| {
            if r.bend_dir.is_finite() {
                r.bend_dir * reference * r.bend_deg
            } else {
                r.bend_deg
            }
        })
        .collect()
}

/// Reads an angles.csv file (see [`parse`]).
pub fn read(path: &Path) -> Result<Vec<AngleRow>, AnglesError> {
    let text = crate::input::read_to_string(path).map_err(|e| AnglesError::Io {
        path: path.into(),
        message: e.to_string(),
    })?;
    parse(path, &text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(frame: &str, joint: usize, bend_deg: f64, status: &str) -> AngleRow {
        AngleRow {
            frame: frame.into(),
            case: 2,
            tension_n: 1.25,
            joint,
            colour: "blue".into(),
            bend_deg,
            sector_deg: bend_deg,
            radius_mm: f64::INFINITY,
            fit_rmse_mm: 0.00123,
            arc_length_mm: 2.5,
            n_points: 40,
            status: status.into(),
            reason: if status == "ok" {
                ""
            } else {
                "a, quoted \"reason\""
            }
            .into(),
            method: "geometric".into(),
            kasa_bend_deg: f64::NAN,
            bend_sigma_deg: 0.0312,
            fit: "arc".into(),
            diagnostic_bend_deg: f64::NAN,
            gap_mm: 0.0,
            washed_fraction: 0.125,
            bend_dir: if joint == 1 { -1.0 } else { f64::NAN },
            marker_bend_deg: bend_deg,
            marker_sigma_deg: 0.0456,
            vertebrae_bend_deg: f64::NAN,
            vertebrae_sigma_deg: 0.0789,
            line: 0,
        }
    }

    #[test]
    fn written_rows_read_back_equal() {
        let rows = vec![
            row("f01.png", 1, 12.3456, "ok"),
            row("f01.png", 2, f64::NAN, "failed"),
        ];
        let text = to_csv(&rows);
        assert!(text.starts_with(&COLUMNS.join(",")));
        let back = parse(Path::new("angles.csv"), &text).unwrap();
        assert_eq!(back.len(), 2);
        // Lines count from the header (line 1); NaN never equals NaN, so compare field-wise.
        assert_eq!(back[0].line, 2);
        assert_eq!(back[1].line, 3);
        assert_eq!(back[0].bend_deg, 12.3456);
        assert_eq!(back[0].radius_mm, f64::INFINITY);
        assert!(back[1].bend_deg.is_nan() && back[1].failed());
        assert_eq!(back[1].reason, "a, quoted \"reason\"");
        assert_eq!(back[0].washed_fraction, 0.125);
        assert_eq!(back[0].bend_dir, -1.0);
        assert!(back[1].bend_dir.is_nan());
        assert_eq!(to_csv(&back), text, "a read file writes back byte for byte");
    }

    #[test]
    fn angles_are_signed_against_the_base_joint_as_in_summary() {
        let with = |joint, deg, dir: f64, status| {
            let mut r = row("f.png", joint, deg, status);
            r.bend_dir = dir;
            r
        };
        // Base joint clockwise (-1): it counts positive, a counter-clockwise joint negative, a
        // joint without a direction keeps its size, a failed row stays NaN.
        let rows = vec![
            with(1, 20.0, -1.0, "ok"),
            with(2, 15.0, 1.0, "ok"),
            with(3, 0.1, f64::NAN, "ok"),
            with(2, f64::NAN, f64::NAN, "failed"),
        ];
        let s = signed_bend_deg(&rows);
        assert_eq!(&s[..3], &[20.0, -15.0, 0.1]);
        assert!(s[3].is_nan());
        // No direction at all (a one-joint module): sizes unchanged.
        let one = vec![with(1, 5.0, f64::NAN, "ok")];
        assert_eq!(signed_bend_deg(&one), vec![5.0]);
    }

    #[test]
    fn a_bad_cell_is_named_with_line_column_and_value() {
        let text = "frame,case,tension_n,joint,bend_deg,status,reason\na.png,1,x,1,2.0,ok,\n";
        let e = parse(Path::new("d/angles.csv"), text)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "d/angles.csv:2: column 'tension_n': invalid value \"x\" (not a number)"
        );
        let e = parse(Path::new("a.csv"), "frame,case\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no column 'tension_n'"), "{e}");
    }
}
