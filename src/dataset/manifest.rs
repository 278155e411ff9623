//! `manifest.csv`: one row per frame with at least `frame,tension_n,case`.

use super::{Problem, Severity};
use serde::Serialize;
use std::collections::HashMap;
use std::path::Path;

/// One manifest row that passed validation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameEntry {
    /// Path relative to the dataset folder, as written.
    pub frame: String,
    /// Tendon tension applied for this frame (N), ≥ 0.
    pub tension_n: f64,
    /// Loading order (1, 2, …): the dissertation repeats each load in two orders.
    pub case: u32,
    /// Line in manifest.csv (1 = header).
    pub line: usize,
}

/// The valid rows, in file order.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Manifest {
    /// The valid rows (duplicate frames and bad rows left out).
    pub entries: Vec<FrameEntry>,
}

const REQUIRED: [&str; 3] = ["frame", "tension_n", "case"];

/// The header of a new manifest.
pub const MANIFEST_HEADER: &str = "frame,tension_n,case";

/// A manifest as a table of text cells, for tools that add rows (`capture`) and write it back
/// whole: every column kept (extra columns too), new columns appended to the header.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ManifestTable {
    /// Column names, in file order, required columns included.
    pub header: Vec<String>,
    /// The data rows' cells, in file order; a row may be shorter than the header.
    pub rows: Vec<Vec<String>>,
}

impl ManifestTable {
    /// An empty manifest with the required columns.
    pub fn new() -> ManifestTable {
        ManifestTable {
            header: REQUIRED.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// The cells of `text` (any CSV with a header), without validation; errors name the file
    /// and line.
    pub fn parse(file: &Path, text: &str) -> Result<ManifestTable, Problem> {
        let mut rdr = csv::ReaderBuilder::new()
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let problem =
            |line: Option<usize>, m: String| Problem::new(Severity::Fatal, file, line, None, m);
        let header: Vec<String> = rdr
            .headers()
            .map_err(|e| problem(Some(1), format!("unreadable header: {e}")))?
            .iter()
            .map(String::from)
            .collect();
        if header.iter().all(|h| h.is_empty()) {
            return Ok(ManifestTable::new());
        }
        let mut rows = Vec::new();
        for rec in rdr.records() {
            let rec =
                rec.map_err(|e| problem(e.position().map(|p| p.line() as usize), e.to_string()))?;
            rows.push(rec.iter().map(String::from).collect());
        }
        let mut t = ManifestTable { header, rows };
        for c in REQUIRED {
            t.column(c);
        }
        Ok(t)
    }

    /// The index of column `name`, appended (empty in every row) when absent.
    pub fn column(&mut self, name: &str) -> usize {
        if let Some(i) = self.header.iter().position(|h| h == name) {
            return i;
        }
        self.header.push(name.to_string());
        self.header.len() - 1
    }

    /// Appends a row from (column, value) pairs; other columns stay empty.
    pub fn push(&mut self, cells: &[(&str, String)]) {
        let idx: Vec<usize> = cells.iter().map(|(c, _)| self.column(c)).collect();
        let mut row = vec![String::new(); self.header.len()];
        for (i, (_, v)) in idx.into_iter().zip(cells) {
            row[i] = v.clone();
        }
        self.rows.push(row);
    }

    /// The CSV text (every row padded to the widest row's width; no cell is dropped).
    pub fn to_csv(&self) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        // A row with more cells than the header (a note typed with a comma) keeps every cell:
        // the header grows by `extra_<column>` names instead of the cells being cut.
        let width = self
            .rows
            .iter()
            .map(Vec::len)
            .fold(self.header.len(), usize::max);
        let mut header = self.header.clone();
        for c in header.len()..width {
            header.push(format!("extra_{}", c + 1));
        }
        let _ = w.write_record(&header);
        for r in &self.rows {
            let mut r = r.clone();
            r.resize(width, String::new());
            let _ = w.write_record(&r);
        }
        String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
    }

    /// The `frame` cells, in order.
    pub fn frames(&self) -> Vec<&str> {
        let i = self.header.iter().position(|h| h == "frame");
        self.rows
            .iter()
            .map(|r| i.and_then(|i| r.get(i)).map(|s| s.as_str()).unwrap_or(""))
            .collect()
    }
}

/// Parses manifest text; bad rows are reported (by line) and left out.
pub fn parse_manifest(file: &Path, text: &str) -> (Manifest, Vec<Problem>) {
    let mut problems = Vec::new();
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = match rdr.headers() {
        Ok(h) => h.clone(),
        Err(e) => {
            problems.push(Problem::new(
                Severity::Fatal,
                file,
                Some(1),
                None,
                format!("unreadable header: {e}"),
            ));
            return (Manifest::default(), problems);
        }
    };
    let Some(cols) = required_columns(file, &header, &mut problems) else {
        return (Manifest::default(), problems);
    };
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut entries = Vec::new();
    for rec in rdr.records() {
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                let line = e.position().map(|p| p.line() as usize);
                problems.push(Problem::new(
                    Severity::Item,
                    file,
                    line,
                    None,
                    format!("malformed row: {e}"),
                ));
                continue;
            }
        };
        let Some(entry) = parse_row(file, &rec, &cols, &mut problems) else {
            continue;
        };
        let (frame, line) = (&entry.frame, entry.line);
        if let Some(first) = seen.get(frame) {
            problems.push(row_problem(file, line, "frame", format!("duplicate frame \"{frame}\" (first listed on line {first}); this row is skipped")));
            continue;
        }
        seen.insert(frame.clone(), line);
        entries.push(entry);
    }
    (Manifest { entries }, problems)
}

/// Where the required columns are in a manifest's header, and the header's width.
struct Columns {
    frame: usize,
    tension: usize,
    case: usize,
    width: usize,
}

/// The required columns of `header`; a missing one is a fatal problem (and `None`).
fn required_columns(
    file: &Path,
    header: &csv::StringRecord,
    problems: &mut Vec<Problem>,
) -> Option<Columns> {
    let col = |name: &str| header.iter().position(|h| h == name);
    let missing: Vec<&str> = REQUIRED
        .iter()
        .copied()
        .filter(|c| col(c).is_none())
        .collect();
    if !missing.is_empty() {
        problems.push(Problem::new(
            Severity::Fatal,
            file,
            Some(1),
            Some(&missing.join(",")),
            format!(
                "missing column(s) {} in header \"{}\" (need frame,tension_n,case){}",
                missing.join(", "),
                header.iter().collect::<Vec<_>>().join(","),
                crate::input::separator_hint(&header.iter().collect::<Vec<_>>())
            ),
        ));
        return None;
    }
    Some(Columns {
        frame: col("frame").unwrap_or(0),
        tension: col("tension_n").unwrap_or(0),
        case: col("case").unwrap_or(0),
        width: header.len(),
    })
}

/// A problem with one row (at `line`), under `key`.
fn row_problem(file: &Path, line: usize, key: &str, msg: String) -> Problem {
    Problem::new(Severity::Item, file, Some(line), Some(key), msg)
}

/// Row `rec` as an entry, or `None` after reporting every problem it has (field count, frame
/// path, tension, case).
fn parse_row(
    file: &Path,
    rec: &csv::StringRecord,
    cols: &Columns,
    problems: &mut Vec<Problem>,
) -> Option<FrameEntry> {
    let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
    let mut bad = |key: &str, msg: String| problems.push(row_problem(file, line, key, msg));
    if rec.len() != cols.width {
        bad(
            "row",
            format!(
                "malformed row: {} fields, header has {}",
                rec.len(),
                cols.width
            ),
        );
        return None;
    }
    let frame = rec.get(cols.frame).unwrap_or("").to_string();
    let tension = rec.get(cols.tension).unwrap_or("");
    let case = rec.get(cols.case).unwrap_or("");
    let mut ok = true;
    if frame.is_empty() {
        bad("frame", "empty frame path".into());
        ok = false;
    } else if Path::new(&frame).is_absolute()
        || Path::new(&frame)
            .components()
            .any(|c| matches!(c, std::path::Component::ParentDir))
    {
        bad(
            "frame",
            format!("frame path \"{frame}\" must be relative and stay inside the dataset folder"),
        );
        ok = false;
    }
    let tension_n = match tension.parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.0 => t,
        _ => {
            bad(
                "tension_n",
                format!("invalid value \"{tension}\": expected a tension in N, ≥ 0"),
            );
            ok = false;
            0.0
        }
    };
    let case_n = match case.parse::<u32>() {
        Ok(c) if c >= 1 => c,
        _ => {
            bad(
                "case",
                format!("invalid value \"{case}\": expected the loading order 1, 2, …"),
            );
            ok = false;
            0
        }
    };
    if !ok {
        return None;
    }
    Some(FrameEntry {
        frame,
        tension_n,
        case: case_n,
        line,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_wider_than_the_header_keeps_every_cell() {
        let text = "frame,tension_n,case\nf1.png,1,1,weight swung, re-hung\nf2.png,2,1\n";
        let t = ManifestTable::parse(Path::new("m.csv"), text).unwrap();
        assert_eq!(
            t.to_csv(),
            "frame,tension_n,case,extra_4,extra_5\nf1.png,1,1,weight swung,re-hung\nf2.png,2,1,,\n"
        );
    }

    #[test]
    fn reads_rows_and_names_bad_lines() {
        let text = "frame,tension_n,case,note\nf1.jpg,2.98,1,a\nf2.jpg,abc,1,b\nf3.jpg,3.47\nf1.jpg,3.96,2,c\n../x.jpg,1,1,d\nf4.jpg,1,0,e\n";
        let (m, p) = parse_manifest(Path::new("manifest.csv"), text);
        assert_eq!(m.entries.len(), 1);
        assert_eq!(
            m.entries[0],
            FrameEntry {
                frame: "f1.jpg".into(),
                tension_n: 2.98,
                case: 1,
                line: 2
            }
        );
        let all: Vec<String> = p.iter().map(|x| x.to_string()).collect();
        assert_eq!(all.len(), 5, "{all:#?}");
        assert!(
            all[0].starts_with("manifest.csv:3: tension_n: invalid value \"abc\""),
            "{}",
            all[0]
        );
        assert!(
            all[1].starts_with("manifest.csv:4: row: malformed row: 2 fields"),
            "{}",
            all[1]
        );
        assert!(
            all[2].contains(":5: frame: duplicate frame \"f1.jpg\" (first listed on line 2)"),
            "{}",
            all[2]
        );
        assert!(all[3].contains(":6: frame:"), "{}", all[3]);
        assert!(
            all[4].contains(":7: case: invalid value \"0\""),
            "{}",
            all[4]
        );
    }

    #[test]
    fn missing_columns_are_fatal() {
        let (m, p) = parse_manifest(Path::new("m.csv"), "frame,tension\nf.jpg,1\n");
        assert!(m.entries.is_empty());
        assert_eq!(p[0].severity, Severity::Fatal);
        assert!(p[0].to_string().contains("tension_n, case"), "{}", p[0]);
    }
}
