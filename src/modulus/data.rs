//! Readers for tension–bend-angle data: single-module points (long format, including the
//! `angles.csv` that `measure` writes) and multi-joint tables in the layout of the dissertation's
//! Tables 4.3–4.5 (including `measure`'s `summary.csv`), plus the bundled `datasets/paper/` data.
//!
//! Every value is checked as it is read; errors name the file, line and column. Lines starting
//! with `#` are comments (the bundled tables name their source there).

use super::error::{ModulusError, Result};
use crate::measure::summary::columns;
use crate::mechanics::ModuleDimensions;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One single-module observation: a tension and the joint's measured bend angle.
#[derive(Debug, Clone, PartialEq)]
pub struct SinglePoint {
    /// Joint length L (mm).
    pub length_mm: f64,
    /// Applied tendon tension (N).
    pub tension_n: f64,
    /// Loading case (order), when known.
    pub case: Option<u32>,
    /// Measured bend angle of the joint (°).
    pub bend_deg: f64,
    /// `file:line` the point came from.
    pub origin: String,
    /// The module the point was measured with (l_v, d, D, r_T; l₁ = l₂ = L/2). Readers give
    /// Table 2.2's; [`set_module`] sets the dataset's own (e.g. its rig.toml `[module]`).
    pub module: ModuleDimensions,
}

/// Sets the module every point was measured with (the dataset's rig.toml `[module]`, or the
/// command line's module flags).
pub fn set_module(points: &mut [SinglePoint], module: ModuleDimensions) {
    for p in points {
        p.module = module;
    }
}

/// Case-averaged single-module point (the dissertation's θ_exp).
#[derive(Debug, Clone, PartialEq)]
pub struct AveragedPoint {
    /// Joint length L (mm).
    pub length_mm: f64,
    /// Applied tendon tension (N).
    pub tension_n: f64,
    /// Mean of the cases' bend angles, θ_exp (°).
    pub bend_deg: f64,
    /// The individual cases' angles (°), in case order.
    pub cases_deg: Vec<f64>,
    /// The module the cases were measured with.
    pub module: ModuleDimensions,
}

/// Averages the cases of each (module, length, tension), sorted by length then tension (then
/// module).
pub fn average_cases(points: &[SinglePoint]) -> Vec<AveragedPoint> {
    type Key = (i64, i64, [i64; 4]);
    let mut groups: BTreeMap<Key, Vec<&SinglePoint>> = BTreeMap::new();
    for p in points {
        let m = &p.module;
        let mk = [
            key(m.vertebra_length_mm),
            key(m.vertebra_diameter_mm),
            key(m.tube_outer_diameter_mm),
            key(m.tendon_offset_mm),
        ];
        groups
            .entry((key(p.length_mm), key(p.tension_n), mk))
            .or_default()
            .push(p);
    }
    groups
        .into_values()
        .map(|mut g| {
            g.sort_by_key(|p| p.case.unwrap_or(0));
            let cases_deg: Vec<f64> = g.iter().map(|p| p.bend_deg).collect();
            AveragedPoint {
                length_mm: g[0].length_mm,
                tension_n: g[0].tension_n,
                bend_deg: cases_deg.iter().sum::<f64>() / cases_deg.len() as f64,
                cases_deg,
                module: g[0].module,
            }
        })
        .collect()
}

/// Grouping key: values equal to 1e-9 are the same tension / length.
fn key(v: f64) -> i64 {
    (v * 1e9).round() as i64
}

/// A multi-joint tension–bend table (Tables 4.3–4.5 layout).
#[derive(Debug, Clone, PartialEq)]
pub struct MultiJointTable {
    /// "Table 4.3", or the file name.
    pub name: String,
    /// Joint length L (mm), shared by every joint of the table.
    pub length_mm: f64,
    /// Number of joints (the largest J of the `case<K>_joint<J>_deg` columns).
    pub joints: usize,
    /// One row per tension, sorted by tension.
    pub rows: Vec<MultiRow>,
    /// The module the table was measured with (readers give Table 2.2's; set the dataset's own
    /// with [`MultiJointTable::with_module`]).
    pub module: ModuleDimensions,
}

impl MultiJointTable {
    /// The table measured with `module` (the dataset's rig.toml `[module]`, or the command
    /// line's module flags).
    pub fn with_module(self, module: ModuleDimensions) -> Self {
        MultiJointTable { module, ..self }
    }
}

/// One tension of a multi-joint table.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiRow {
    /// Applied tendon tension (N).
    pub tension_n: f64,
    /// Angles (°) per case, per joint (base first).
    pub cases_deg: Vec<Vec<f64>>,
    /// The printed per-joint averages, when the file has them.
    pub printed_avg_deg: Option<Vec<f64>>,
    /// The printed overall bend angle, when the file has it.
    pub printed_overall_deg: Option<f64>,
}

impl MultiRow {
    /// Per-joint mean over cases (°).
    pub fn mean_deg(&self) -> Vec<f64> {
        let n = self.cases_deg[0].len();
        (0..n)
            .map(|j| self.cases_deg.iter().map(|c| c[j]).sum::<f64>() / self.cases_deg.len() as f64)
            .collect()
    }
}

fn reader(path: &Path, text: &str) -> csv::Reader<std::io::Cursor<Vec<u8>>> {
    let _ = path;
    csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(std::io::Cursor::new(text.as_bytes().to_vec()))
}

fn read_text(path: &Path) -> Result<String> {
    crate::input::read_to_string(path).map_err(|source| ModulusError::Io {
        path: path.into(),
        source,
    })
}

struct Cols {
    path: PathBuf,
    header: Vec<String>,
}

impl Cols {
    fn find(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
    fn need(&self, name: &str) -> Result<usize> {
        self.find(name).ok_or_else(|| ModulusError::MissingColumn {
            path: self.path.clone(),
            column: name.into(),
            found: format!(
                "{}{}",
                self.header.join(", "),
                crate::input::separator_hint(&self.header)
            ),
        })
    }
    fn bad(&self, line: u64, col: usize, value: &str, problem: &str) -> ModulusError {
        ModulusError::BadValue {
            path: self.path.clone(),
            line,
            column: self.header[col].clone(),
            value: value.into(),
            problem: problem.into(),
        }
    }
    /// Parses a finite number; `positive` also requires > 0.
    fn num(&self, rec: &csv::StringRecord, line: u64, col: usize, positive: bool) -> Result<f64> {
        let raw = rec.get(col).unwrap_or("");
        let v: f64 = raw
            .parse()
            .map_err(|_| self.bad(line, col, raw, "not a number"))?;
        if !v.is_finite() {
            return Err(self.bad(line, col, raw, "not finite"));
        }
        if positive && v <= 0.0 {
            return Err(self.bad(line, col, raw, "must be > 0"));
        }
        Ok(v)
    }
}

/// Reads single-module points from CSV text. Required columns: `tension_n`, `bend_deg`; optional
/// `length_mm` (else `default_length_mm` must be given), `case`, `joint` (only joint 1 may
/// occur) and `status`. Rows whose status is `failed`, and rows with an empty `bend_deg` (a
/// missing measurement, as `measure` writes for a failed joint), are skipped and listed in the
/// second return value as `file:line: why`.
pub fn parse_single(
    path: &Path,
    text: &str,
    default_length_mm: Option<f64>,
) -> Result<(Vec<SinglePoint>, Vec<String>)> {
    let mut rdr = reader(path, text);
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| ModulusError::BadFile {
            path: path.into(),
            problem: e.to_string(),
        })?
        .iter()
        .map(String::from)
        .collect();
    let cols = Cols {
        path: path.into(),
        header,
    };
    let c_t = cols.need("tension_n")?;
    let c_b = cols.need("bend_deg")?;
    let c_l = cols.find("length_mm");
    if c_l.is_none() && default_length_mm.is_none() {
        return Err(ModulusError::MissingColumn {
            path: path.into(),
            column: "length_mm (or give --length-mm)".into(),
            found: cols.header.join(", "),
        });
    }
    let c_case = cols.find("case");
    let c_joint = cols.find("joint");
    let c_status = cols.find("status");
    let mut points = Vec::new();
    let mut skipped = Vec::new();
    let mut seen: BTreeMap<(i64, i64, u32), u64> = BTreeMap::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| ModulusError::BadFile {
            path: path.into(),
            problem: e.to_string(),
        })?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        if let Some(c) = c_joint {
            let raw = rec.get(c).unwrap_or("");
            if raw != "1" {
                return Err(cols.bad(line, c, raw, "a single-module fit needs joint 1 only"));
            }
        }
        if let Some(c) = c_status {
            if rec.get(c) == Some("failed") {
                skipped.push(format!("{}:{line}: skipped, status failed", path.display()));
                continue;
            }
        }
        if rec.get(c_b).unwrap_or("").is_empty() {
            skipped.push(format!(
                "{}:{line}: skipped, no value in column 'bend_deg'",
                path.display()
            ));
            continue;
        }
        let tension_n = cols.num(&rec, line, c_t, true)?;
        let bend_deg = cols.num(&rec, line, c_b, false)?;
        if !(0.0..=180.0).contains(&bend_deg) {
            return Err(cols.bad(
                line,
                c_b,
                rec.get(c_b).unwrap_or(""),
                "must lie in [0, 180]°",
            ));
        }
        let length_mm = match c_l {
            Some(c) => cols.num(&rec, line, c, true)?,
            None => default_length_mm.unwrap_or(f64::NAN),
        };
        let case = match c_case {
            Some(c) => {
                let raw = rec.get(c).unwrap_or("");
                Some(
                    raw.parse::<u32>()
                        .map_err(|_| cols.bad(line, c, raw, "not a case number"))?,
                )
            }
            None => None,
        };
        let k = (key(length_mm), key(tension_n), case.unwrap_or(0));
        if let Some(first) = seen.insert(k, line) {
            return Err(ModulusError::Duplicate {
                path: path.into(),
                line,
                what: format!(
                    "length {length_mm} mm, tension {tension_n} N, case {}",
                    case.unwrap_or(0)
                ),
                first_line: first,
            });
        }
        points.push(SinglePoint {
            length_mm,
            tension_n,
            case,
            bend_deg,
            origin: format!("{}:{line}", path.display()),
            module: ModuleDimensions::default(),
        });
    }
    if points.is_empty() {
        return Err(no_rows(path, &skipped));
    }
    Ok((points, skipped))
}

/// The error of a table with no usable row: "no data rows", or how many rows were skipped and
/// the first few reasons (a table whose every joint failed is not an empty file).
fn no_rows(path: &Path, skipped: &[String]) -> ModulusError {
    const SHOWN: usize = 3;
    let problem = match skipped.len() {
        0 => "no data rows".to_string(),
        n => {
            let first: Vec<&str> = skipped.iter().take(SHOWN).map(String::as_str).collect();
            let more = if n > SHOWN { "; …" } else { "" };
            format!(
                "no usable data rows: all {n} rows were skipped ({}{more})",
                first.join("; ")
            )
        }
    };
    ModulusError::BadFile {
        path: path.into(),
        problem,
    }
}

/// Reads a single-module CSV file (see [`parse_single`]).
pub fn read_single(
    path: &Path,
    default_length_mm: Option<f64>,
) -> Result<(Vec<SinglePoint>, Vec<String>)> {
    parse_single(path, &read_text(path)?, default_length_mm)
}

/// Parses a multi-joint table (see [`parse_multi_noted`]; the notes are dropped).
pub fn parse_multi(
    path: &Path,
    text: &str,
    name: &str,
    length_mm: Option<f64>,
) -> Result<MultiJointTable> {
    parse_multi_noted(path, text, name, length_mm).map(|(t, _)| t)
}

/// Parses a multi-joint table. Columns: `tension_n`, `case<K>_joint<J>_deg` for every case K and
/// joint J (1-based), optionally `avg_joint<J>_deg`, `overall_deg` and `length_mm` (else
/// `length_mm` must be given); other columns (such as `summary.csv`'s counts and note) are
/// ignored.
///
/// An empty angle cell is a missing measurement (`measure` leaves a case's cell empty when all
/// its frames failed for that joint): the case is left out of that tension's row, so each row
/// keeps only its complete cases, and a row with no complete case is left out. Each omission is
/// returned as a note `file:line: …`. Empty printed averages or overall angle make that row's
/// printed values `None`. Any other bad value is an error naming the file, line and column.
pub fn parse_multi_noted(
    path: &Path,
    text: &str,
    name: &str,
    length_mm: Option<f64>,
) -> Result<(MultiJointTable, Vec<String>)> {
    let mut rdr = reader(path, text);
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| ModulusError::BadFile {
            path: path.into(),
            problem: e.to_string(),
        })?
        .iter()
        .map(String::from)
        .collect();
    let cols = Cols {
        path: path.into(),
        header,
    };
    let layout = MultiLayout::new(path, cols)?;
    let mut table = MultiReader {
        path,
        layout: &layout,
        file_length: length_mm,
        seen: BTreeMap::new(),
        notes: Vec::new(),
    };
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| ModulusError::BadFile {
            path: path.into(),
            problem: e.to_string(),
        })?;
        if let Some(row) = table.row(&rec)? {
            rows.push(row);
        }
    }
    let MultiReader {
        file_length, notes, ..
    } = table;
    let cols = &layout.cols;
    if rows.is_empty() {
        return Err(ModulusError::BadFile {
            path: path.into(),
            problem: if notes.is_empty() {
                "no data rows".into()
            } else {
                format!("no complete data rows ({})", notes.join("; "))
            },
        });
    }
    let length_mm = file_length.ok_or_else(|| ModulusError::MissingColumn {
        path: path.into(),
        column: "length_mm (or give the joint length)".into(),
        found: cols.header.join(", "),
    })?;
    rows.sort_by(|a, b| a.tension_n.total_cmp(&b.tension_n));
    Ok((
        MultiJointTable {
            name: name.into(),
            length_mm,
            joints: layout.joints,
            rows,
            module: ModuleDimensions::default(),
        },
        notes,
    ))
}

/// Where a multi-joint table's columns are: tension, every case's angle per joint, and the
/// optional printed averages, overall angle and joint length.
struct MultiLayout {
    cols: Cols,
    tension: usize,
    case_cols: BTreeMap<(usize, usize), usize>,
    cases: usize,
    joints: usize,
    avg: Option<Vec<usize>>,
    overall: Option<usize>,
    length: Option<usize>,
}

impl MultiLayout {
    /// The layout of header `cols`; `tension_n` and every `case<K>_joint<J>_deg` up to the
    /// largest K and J are required.
    fn new(path: &Path, cols: Cols) -> Result<MultiLayout> {
        let c_t = cols.need(columns::TENSION_N)?;
        let mut case_cols: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        for (i, h) in cols.header.iter().enumerate() {
            if let Some((k, j)) = columns::parse_case_joint_deg(h) {
                case_cols.insert((k, j), i);
            }
        }
        let cases = case_cols.keys().map(|k| k.0).max().unwrap_or(0);
        let joints = case_cols.keys().map(|k| k.1).max().unwrap_or(0);
        if cases == 0 || joints == 0 {
            return Err(ModulusError::MissingColumn {
                path: path.into(),
                column: "case1_joint1_deg (case<K>_joint<J>_deg columns)".into(),
                found: cols.header.join(", "),
            });
        }
        for k in 1..=cases {
            for j in 1..=joints {
                if !case_cols.contains_key(&(k, j)) {
                    return Err(ModulusError::MissingColumn {
                        path: path.into(),
                        column: columns::case_joint_deg(k, j),
                        found: cols.header.join(", "),
                    });
                }
            }
        }
        let avg_cols: Option<Vec<usize>> = (1..=joints)
            .map(|j| cols.find(&columns::avg_joint_deg(j)))
            .collect();
        let c_over = cols.find(columns::OVERALL_DEG);
        let c_len = cols.find(columns::LENGTH_MM);
        Ok(MultiLayout {
            cols,
            tension: c_t,
            case_cols,
            cases,
            joints,
            avg: avg_cols,
            overall: c_over,
            length: c_len,
        })
    }
}

/// The rows of a multi-joint table being read: the joint length so far, the line of each
/// tension seen, and the notes on what was skipped.
struct MultiReader<'a> {
    path: &'a Path,
    layout: &'a MultiLayout,
    file_length: Option<f64>,
    seen: BTreeMap<i64, u64>,
    notes: Vec<String>,
}

impl MultiReader<'_> {
    /// Record `rec` as a row, or `None` (with a note) when no case has every joint.
    fn row(&mut self, rec: &csv::StringRecord) -> Result<Option<MultiRow>> {
        let (path, layout) = (self.path, self.layout);
        let cols = &layout.cols;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let tension_n = cols.num(rec, line, layout.tension, true)?;
        if let Some(first) = self.seen.insert(key(tension_n), line) {
            return Err(ModulusError::Duplicate {
                path: path.into(),
                line,
                what: format!("tension {tension_n} N"),
                first_line: first,
            });
        }
        if let Some(c) = layout.length {
            let l = cols.num(rec, line, c, true)?;
            if self.file_length.is_some_and(|f| (f - l).abs() > 1e-9) {
                return Err(cols.bad(
                    line,
                    c,
                    rec.get(c).unwrap_or(""),
                    "differs from the table's joint length",
                ));
            }
            self.file_length = Some(l);
        }
        let empty = |c: usize| rec.get(c).unwrap_or("").is_empty();
        let cases_deg = self.complete_cases(rec, line, tension_n)?;
        if cases_deg.is_empty() {
            self.notes.push(format!(
                "{}:{line}: tension {tension_n} N: row skipped, no case has every joint",
                path.display()
            ));
            return Ok(None);
        }
        let printed_avg_deg = match &layout.avg {
            Some(c) if !c.iter().any(|&c| empty(c)) => Some(
                c.iter()
                    .map(|&c| cols.num(rec, line, c, false))
                    .collect::<Result<Vec<_>>>()?,
            ),
            _ => None,
        };
        let printed_overall_deg = match layout.overall {
            Some(c) if !empty(c) => Some(cols.num(rec, line, c, false)?),
            _ => None,
        };
        Ok(Some(MultiRow {
            tension_n,
            cases_deg,
            printed_avg_deg,
            printed_overall_deg,
        }))
    }

    /// The angles of every case of `rec` that has a value for every joint; each other case is
    /// noted as skipped.
    fn complete_cases(
        &mut self,
        rec: &csv::StringRecord,
        line: u64,
        tension_n: f64,
    ) -> Result<Vec<Vec<f64>>> {
        let (path, layout) = (self.path, self.layout);
        let (cols, case_cols, joints) = (&layout.cols, &layout.case_cols, layout.joints);
        let empty = |c: usize| rec.get(c).unwrap_or("").is_empty();
        let mut cases_deg = Vec::with_capacity(layout.cases);
        for k in 1..=layout.cases {
            let missing: Vec<usize> = (1..=joints)
                .filter(|j| empty(case_cols[&(k, *j)]))
                .collect();
            if !missing.is_empty() {
                let list: Vec<String> = missing
                    .iter()
                    .map(|j| format!("case{k}_joint{j}_deg"))
                    .collect();
                self.notes.push(format!(
                    "{}:{line}: tension {tension_n} N: case {k} skipped, no value in {}",
                    path.display(),
                    list.join(", ")
                ));
                continue;
            }
            let mut v = Vec::with_capacity(joints);
            for j in 1..=joints {
                let c = case_cols[&(k, j)];
                let deg = cols.num(rec, line, c, false)?;
                // A joint bending the other way is negative (summary.csv): both signs, at most
                // half a turn, as the single-module tables' [0, 180]°.
                if !(-180.0..=180.0).contains(&deg) {
                    return Err(cols.bad(
                        line,
                        c,
                        rec.get(c).unwrap_or(""),
                        "must lie in [-180, 180]°",
                    ));
                }
                v.push(deg);
            }
            cases_deg.push(v);
        }
        Ok(cases_deg)
    }
}

/// Reads a multi-joint table file (see [`parse_multi`]).
pub fn read_multi(path: &Path, length_mm: Option<f64>) -> Result<MultiJointTable> {
    read_multi_noted(path, length_mm).map(|(t, _)| t)
}

/// Reads a multi-joint table file with the notes on what was skipped (see
/// [`parse_multi_noted`]).
pub fn read_multi_noted(
    path: &Path,
    length_mm: Option<f64>,
) -> Result<(MultiJointTable, Vec<String>)> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    parse_multi_noted(path, &read_text(path)?, &name, length_mm)
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TablesToml {
    table: Vec<TableEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TableEntry {
    file: String,
    name: String,
    joints: usize,
    length_mm: f64,
    #[allow(dead_code)]
    description: String,
}

const TABLES_TOML: &str = include_str!("../../datasets/paper/tables.toml");
const BUNDLED: [(&str, &str); 3] = [
    (
        "table-4.3.csv",
        include_str!("../../datasets/paper/table-4.3.csv"),
    ),
    (
        "table-4.4.csv",
        include_str!("../../datasets/paper/table-4.4.csv"),
    ),
    (
        "table-4.5.csv",
        include_str!("../../datasets/paper/table-4.5.csv"),
    ),
];
/// The reconstructed single-module set (Table 4.1 is missing from the dissertation's text).
pub const RECONSTRUCTED_4_1_CSV: &str =
    include_str!("../../datasets/paper/table-4.1-reconstructed.csv");

/// The dissertation's Tables 4.3, 4.4 and 4.5 as bundled in `datasets/paper/`.
pub fn bundled_tables() -> Result<Vec<MultiJointTable>> {
    let path = Path::new("datasets/paper/tables.toml");
    let idx: TablesToml = toml::from_str(TABLES_TOML).map_err(|e| ModulusError::BadFile {
        path: path.into(),
        problem: e.to_string(),
    })?;
    idx.table
        .iter()
        .map(|t| {
            let text = BUNDLED
                .iter()
                .find(|(f, _)| *f == t.file)
                .map(|(_, s)| *s)
                .ok_or_else(|| ModulusError::BadFile {
                    path: path.into(),
                    problem: format!("{} is not bundled", t.file),
                })?;
            let p = PathBuf::from("datasets/paper").join(&t.file);
            let table = parse_multi(&p, text, &t.name, Some(t.length_mm))?;
            if table.joints != t.joints {
                return Err(ModulusError::BadFile {
                    path: p,
                    problem: format!("has {} joints, tables.toml says {}", table.joints, t.joints),
                });
            }
            Ok(table)
        })
        .collect()
}

/// The bundled reconstructed single-module set (`datasets/paper/table-4.1-reconstructed.csv`).
pub fn bundled_single() -> Result<Vec<SinglePoint>> {
    let p = Path::new("datasets/paper/table-4.1-reconstructed.csv");
    Ok(parse_single(p, RECONSTRUCTED_4_1_CSV, None)?.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: &str = "x.csv";

    #[test]
    fn single_errors_name_line_and_column() {
        let p = Path::new(P);
        let e = parse_single(p, "tension_n,bend_deg,length_mm\n1,nan,3\n", None).unwrap_err();
        assert!(e.to_string().contains("line 2, column 'bend_deg'"), "{e}");
        let e = parse_single(p, "tension_n,bend_deg,length_mm\n-1,5,3\n", None).unwrap_err();
        assert!(
            e.to_string().contains("'tension_n'") && e.to_string().contains("> 0"),
            "{e}"
        );
        let e = parse_single(p, "tension_n,bend_deg,length_mm\n0,5,3\n", None).unwrap_err();
        assert!(e.to_string().contains("value '0'"), "{e}");
        let e = parse_single(p, "tension_n,length_mm\n1,3\n", None).unwrap_err();
        assert!(e.to_string().contains("missing column 'bend_deg'"), "{e}");
        let e = parse_single(
            p,
            "tension_n,bend_deg,length_mm,case\n1,5,3,1\n1,6,3,1\n",
            None,
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("line 3: duplicate") && e.to_string().contains("line 2"),
            "{e}"
        );
        let e = parse_single(p, "tension_n,bend_deg\n1,5\n", None).unwrap_err();
        assert!(e.to_string().contains("length_mm"), "{e}");
        let (pts, _) = parse_single(p, "tension_n,bend_deg\n1,5\n", Some(6.0)).unwrap();
        assert_eq!(pts[0].length_mm, 6.0);
    }

    #[test]
    fn averages_cases() {
        let text = "length_mm,tension_n,case,bend_deg\n3,1,1,4\n3,1,2,6\n3,2,1,8\n";
        let (pts, _) = parse_single(Path::new(P), text, None).unwrap();
        let a = average_cases(&pts);
        assert_eq!(a.len(), 2);
        assert_eq!(a[0].bend_deg, 5.0);
        assert_eq!(a[0].cases_deg, vec![4.0, 6.0]);
    }

    /// `measure`'s own files with missing cells: an empty `bend_deg` (a failed joint) is
    /// skipped with its line; a garbage value is still an error.
    #[test]
    fn single_skips_empty_angles_with_their_line() {
        let text = "frame,case,tension_n,joint,bend_deg,status\n\
                    a.jpg,1,3,1,5.5,ok\n\
                    b.jpg,1,4,1,,failed\n\
                    c.jpg,2,3,1,,warning\n\
                    d.jpg,2,4,1,7.0,ok\n";
        let (pts, skipped) = parse_single(Path::new(P), text, Some(3.0)).unwrap();
        assert_eq!(pts.len(), 2);
        assert_eq!(
            skipped,
            [
                "x.csv:3: skipped, status failed",
                "x.csv:4: skipped, no value in column 'bend_deg'"
            ]
        );
        let e = parse_single(Path::new(P), "tension_n,bend_deg\n3,abc\n", Some(3.0)).unwrap_err();
        assert!(e.to_string().contains("not a number (value 'abc')"), "{e}");
    }

    /// Empty cells of a multi-joint table drop that case of that row (noted with the line); a
    /// row with no complete case is dropped; empty printed averages are `None`.
    #[test]
    fn multi_skips_incomplete_cases_with_a_note() {
        let text = "tension_n,case1_joint1_deg,case1_joint2_deg,case2_joint1_deg,case2_joint2_deg,avg_joint1_deg,avg_joint2_deg,overall_deg\n\
                    4,,,6,5,6,5,11\n\
                    5,10,8,11,9,10.5,8.5,19\n\
                    6,,12,14,,,,\n";
        let (t, notes) = parse_multi_noted(Path::new(P), text, "t", Some(3.0)).unwrap();
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.rows[0].cases_deg, vec![vec![6.0, 5.0]]);
        assert_eq!(t.rows[0].mean_deg(), vec![6.0, 5.0]);
        assert_eq!(t.rows[1].cases_deg.len(), 2);
        assert_eq!(t.rows[1].printed_overall_deg, Some(19.0));
        assert_eq!(
            notes,
            [
                "x.csv:2: tension 4 N: case 1 skipped, no value in case1_joint1_deg, case1_joint2_deg",
                "x.csv:4: tension 6 N: case 1 skipped, no value in case1_joint1_deg",
                "x.csv:4: tension 6 N: case 2 skipped, no value in case2_joint2_deg",
                "x.csv:4: tension 6 N: row skipped, no case has every joint",
            ]
        );
        let e = parse_multi(
            Path::new(P),
            "tension_n,case1_joint1_deg\n4,\n",
            "t",
            Some(3.0),
        )
        .unwrap_err();
        assert!(e.to_string().contains("no complete data rows"), "{e}");
    }

    #[test]
    fn multi_needs_every_case_joint_column() {
        let e = parse_multi(
            Path::new(P),
            "tension_n,case1_joint1_deg,case2_joint2_deg\n1,2,3\n",
            "t",
            Some(3.0),
        )
        .unwrap_err();
        assert!(e.to_string().contains("case1_joint2_deg"), "{e}");
    }
}
