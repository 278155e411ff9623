//! Measurement files for `fit`: one printed part a row, factor columns and response columns.
//!
//! ```text
//! part,printer,resin,orientation_deg,layer_height_mm,channel_dia_mm,diameter_mm,channel_a_score,…
//! 1,anycubic,clear,45,0.025,0.6,3.041,2,…
//! ```
//! Factor columns are found by name (case-insensitive; all five of Section 2.7.1 unless
//! `factors` says otherwise); responses are the columns named in `responses`, or by default
//! every standard response column present (Eqs 2.7–2.11: `diameter_mm`, `channel_a_score`,
//! `channel_b_score`, `prongs_score`, `pins_score`). Other columns (part ids, notes) are ignored
//! and listed. An empty response cell, `NA` or `NaN` is a missing measurement: that part is left
//! out of that response's fit only. Everything else that is wrong is an error naming the line and
//! column.

use super::error::{PrintingError, Result};
use super::factors::{standard_factor, standard_factors, FactorSpec, STANDARD_RESPONSES};
use serde::Serialize;
use std::path::Path;

/// One part: its level per factor and its measured responses.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Observation {
    /// Line in the file (1 = header).
    pub line: u64,
    /// Level index per factor of [`PrintMeasurements::factors`].
    pub levels: Vec<usize>,
    /// Value per response of [`PrintMeasurements::responses`]; `None` = missing.
    pub values: Vec<Option<f64>>,
}

/// A measurement file read and validated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PrintMeasurements {
    /// The file read, as given (names it in errors).
    pub path: String,
    /// The factor columns used, in model order, with their levels.
    pub factors: Vec<FactorSpec>,
    /// The response columns: those requested, else the standard ones present (Eqs 2.7–2.11).
    pub responses: Vec<String>,
    /// One observation per part, in file order.
    pub rows: Vec<Observation>,
    /// Header columns neither factor nor response.
    pub ignored_columns: Vec<String>,
}

/// Which columns to use.
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// Factor columns (default: the five of Section 2.7.1).
    pub factors: Option<Vec<String>>,
    /// Response columns (default: every standard response present).
    pub responses: Option<Vec<String>>,
    /// Take each factor's levels from the data instead of requiring the design's levels.
    pub any_levels: bool,
}

impl ReadOptions {
    /// The columns as the command line lists them: an empty list takes the default.
    pub fn from_lists(factors: Vec<String>, responses: Vec<String>, any_levels: bool) -> Self {
        ReadOptions {
            factors: (!factors.is_empty()).then_some(factors),
            responses: (!responses.is_empty()).then_some(responses),
            any_levels,
        }
    }
}

const MISSING: [&str; 5] = ["", "na", "nan", "n/a", "-"];

/// Reads and validates a measurement file.
pub fn read_measurements(path: &Path, opts: &ReadOptions) -> Result<PrintMeasurements> {
    let name = path.display().to_string();
    let text = crate::input::read_to_string(path).map_err(|e| PrintingError::Io {
        path: name.clone(),
        message: e.to_string(),
    })?;
    parse_measurements(&name, &text, opts)
}

/// Parses measurement CSV text; `path` names it in messages.
pub fn parse_measurements(path: &str, text: &str, opts: &ReadOptions) -> Result<PrintMeasurements> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = read_header(path, &mut rdr)?;
    let (factor_names, factor_cols) = factor_columns(path, &header, opts)?;
    let (responses, response_cols) = response_columns(path, &header, opts, &factor_cols)?;
    let ignored_columns: Vec<String> = (0..header.names.len())
        .filter(|c| !factor_cols.contains(c) && !response_cols.contains(c))
        .map(|c| header.names[c].clone())
        .collect();

    let records: Vec<csv::StringRecord> = rdr
        .records()
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| csv_error(path, e))?;

    let factors: Vec<FactorSpec> = factor_names
        .iter()
        .zip(&factor_cols)
        .map(|(n, &c)| {
            if opts.any_levels {
                let observed: Vec<String> = records
                    .iter()
                    .map(|r| r.get(c).unwrap_or("").to_string())
                    .collect();
                FactorSpec::open(n, &observed)
            } else {
                standard_factor(n).expect("checked above")
            }
        })
        .collect();

    let layout = Layout {
        path,
        header: &header,
        factor_cols,
        response_cols,
    };
    let rows = records
        .iter()
        .map(|rec| layout.observation(&factors, rec))
        .collect::<Result<Vec<_>>>()?;
    Ok(PrintMeasurements {
        path: path.into(),
        factors,
        responses,
        rows,
        ignored_columns,
    })
}

/// The error of the CSV reader, at its line of file `path`.
fn csv_error(path: &str, e: csv::Error) -> PrintingError {
    PrintingError::Csv {
        path: path.into(),
        line: e.position().map(|p| p.line()).unwrap_or(0),
        message: e.to_string(),
    }
}

/// A measurement file's header: the names as written, lower-cased, and listed for messages.
struct Header {
    names: Vec<String>,
    lower: Vec<String>,
    found: String,
}

/// The header of `rdr`, refused when a column name repeats (case-insensitively).
fn read_header(path: &str, rdr: &mut csv::Reader<&[u8]>) -> Result<Header> {
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| csv_error(path, e))?
        .iter()
        .map(|h| h.to_string())
        .collect();
    let lower: Vec<String> = header.iter().map(|h| h.to_ascii_lowercase()).collect();
    let found = format!(
        "{}{}",
        header.join(", "),
        crate::input::separator_hint(&header)
    );
    for (i, h) in lower.iter().enumerate() {
        if let Some(j) = lower[i + 1..].iter().position(|x| x == h) {
            return Err(PrintingError::DuplicateColumn {
                path: path.into(),
                column: header[i].clone(),
                first: i + 1,
                second: i + j + 2,
            });
        }
    }
    Ok(Header {
        names: header,
        lower,
        found,
    })
}

/// The factor names (lower-cased) and their columns.
fn factor_columns(
    path: &str,
    header: &Header,
    opts: &ReadOptions,
) -> Result<(Vec<String>, Vec<usize>)> {
    let factor_names: Vec<String> = match &opts.factors {
        Some(f) => f.iter().map(|s| s.trim().to_ascii_lowercase()).collect(),
        None => standard_factors().into_iter().map(|f| f.name).collect(),
    };
    let mut factor_cols = Vec::new();
    for n in &factor_names {
        if !opts.any_levels && standard_factor(n).is_none() {
            return Err(PrintingError::UnknownFactor {
                name: n.clone(),
                expected: format!(
                    "{} (or pass --any-levels to fit other factors)",
                    standard_factors()
                        .iter()
                        .map(|f| f.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }
        let c = header.lower.iter().position(|h| h == n).ok_or_else(|| {
            PrintingError::MissingColumn {
                path: path.into(),
                column: n.clone(),
                found: header.found.clone(),
            }
        })?;
        factor_cols.push(c);
    }
    Ok((factor_names, factor_cols))
}

/// The response names and their columns, none of which may be a factor's.
fn response_columns(
    path: &str,
    header: &Header,
    opts: &ReadOptions,
    factor_cols: &[usize],
) -> Result<(Vec<String>, Vec<usize>)> {
    let lower = &header.lower;
    let responses: Vec<String> = match &opts.responses {
        Some(r) => r.iter().map(|s| s.trim().to_string()).collect(),
        None => STANDARD_RESPONSES
            .iter()
            .filter(|r| lower.iter().any(|h| h == r.0))
            .map(|r| r.0.to_string())
            .collect(),
    };
    if responses.is_empty() {
        return Err(PrintingError::NoResponses {
            path: path.into(),
            expected: STANDARD_RESPONSES
                .iter()
                .map(|r| r.0)
                .collect::<Vec<_>>()
                .join(", "),
            found: header.found.clone(),
        });
    }
    let mut response_cols = Vec::new();
    for r in &responses {
        let c = lower
            .iter()
            .position(|h| *h == r.to_ascii_lowercase())
            .ok_or_else(|| PrintingError::MissingResponse {
                path: path.into(),
                column: r.clone(),
                found: header.found.clone(),
            })?;
        if factor_cols.contains(&c) {
            return Err(PrintingError::InvalidParameter {
                name: "response".into(),
                value: r.clone(),
                expected: "a column that is not a factor".into(),
            });
        }
        response_cols.push(c);
    }
    Ok((responses, response_cols))
}

/// Where the factors and responses are in a measurement file's records.
struct Layout<'a> {
    path: &'a str,
    header: &'a Header,
    factor_cols: Vec<usize>,
    response_cols: Vec<usize>,
}

impl Layout<'_> {
    /// One record: a known level of every factor, and a finite number or a missing mark for
    /// every response.
    fn observation(&self, factors: &[FactorSpec], rec: &csv::StringRecord) -> Result<Observation> {
        let (path, header) = (self.path, &self.header.names);
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let mut levels = Vec::with_capacity(factors.len());
        for (spec, &c) in factors.iter().zip(&self.factor_cols) {
            let v = rec.get(c).unwrap_or("");
            let l = spec
                .parse_level(v)
                .ok_or_else(|| PrintingError::UnknownLevel {
                    path: path.into(),
                    line,
                    column: header[c].clone(),
                    column_index: c + 1,
                    value: if v.is_empty() {
                        "(empty cell)".into()
                    } else {
                        v.into()
                    },
                    expected: spec.level_list(),
                })?;
            levels.push(l);
        }
        let mut values = Vec::with_capacity(self.response_cols.len());
        for &c in &self.response_cols {
            let v = rec.get(c).unwrap_or("");
            if MISSING.contains(&v.to_ascii_lowercase().as_str()) {
                values.push(None);
                continue;
            }
            match v.parse::<f64>() {
                Ok(x) if x.is_finite() => values.push(Some(x)),
                _ => {
                    return Err(PrintingError::NonNumeric {
                        path: path.into(),
                        line,
                        column: header[c].clone(),
                        column_index: c + 1,
                        value: v.into(),
                    })
                }
            }
        }
        Ok(Observation {
            line,
            levels,
            values,
        })
    }
}

impl PrintMeasurements {
    /// The note on the columns that are neither factor nor response, if any.
    pub fn ignored_note(&self) -> Option<String> {
        (!self.ignored_columns.is_empty()).then(|| {
            format!(
                "note: ignored columns (neither factor nor response): {}",
                self.ignored_columns.join(", ")
            )
        })
    }

    /// Writes the dataset as a measurement CSV with a leading `part` column (1, 2, …).
    pub fn to_csv(&self, decimals: usize) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut head = vec!["part".to_string()];
        head.extend(self.factors.iter().map(|f| f.name.clone()));
        head.extend(self.responses.iter().cloned());
        let _ = w.write_record(&head);
        for (i, r) in self.rows.iter().enumerate() {
            let mut rec = vec![(i + 1).to_string()];
            rec.extend(
                r.levels
                    .iter()
                    .zip(&self.factors)
                    .map(|(&l, f)| f.levels[l].key.clone()),
            );
            rec.extend(r.values.iter().map(|v| match v {
                Some(x) => format!("{x:.decimals$}"),
                None => String::new(),
            }));
            let _ = w.write_record(&rec);
        }
        String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str =
        "part,printer,resin,orientation_deg,layer_height_mm,channel_dia_mm,diameter_mm,note\n";

    #[test]
    fn reads_levels_missing_cells_and_ignores_extra_columns() {
        let text =
            format!("{HEAD}1,Anycubic,gray,45°,0.05,0.60,3.01,ok\n2,form3b,clear,90,0.025,0.8,,\n");
        let d = parse_measurements("m.csv", &text, &ReadOptions::default()).unwrap();
        assert_eq!(d.responses, ["diameter_mm"]);
        assert_eq!(d.ignored_columns, ["part", "note"]);
        assert_eq!(d.rows[0].levels, [0, 1, 0, 1, 0]);
        assert_eq!(d.rows[1].levels, [1, 0, 1, 0, 2]);
        assert_eq!(d.rows[0].values, [Some(3.01)]);
        assert_eq!(d.rows[1].values, [None]);
        assert_eq!(d.rows[1].line, 3);
    }

    #[test]
    fn unknown_level_names_line_and_column() {
        let text =
            format!("{HEAD}1,anycubic,clear,45,0.025,0.6,3.0,\n2,prusa,clear,45,0.025,0.6,3.0,\n");
        let e = parse_measurements("m.csv", &text, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.csv, line 3, column 2 `printer`: unknown level 'prusa'"),
            "{e}"
        );
        let d = parse_measurements(
            "m.csv",
            &text,
            &ReadOptions {
                any_levels: true,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(d.factors[0].level_list(), "anycubic, prusa");
    }
}
