use serde::Serialize;
use std::fmt::Write as _;

/// One table cell: text, or a number printed with a fixed number of decimals.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Cell {
    /// Text, printed as is.
    Text(String),
    /// A number; non-finite values print as Rust formats them (`NaN`, `inf`; `null` in JSON).
    Num {
        /// The number.
        value: f64,
        /// Decimals printed (finite values).
        decimals: usize,
    },
}

impl Cell {
    /// A number cell printed with `decimals` decimals.
    pub fn num(value: f64, decimals: usize) -> Cell {
        Cell::Num { value, decimals }
    }
    /// A text cell.
    pub fn text(s: impl Into<String>) -> Cell {
        Cell::Text(s.into())
    }
    fn render(&self) -> String {
        match self {
            Cell::Text(s) => s.clone(),
            Cell::Num { value, decimals } if value.is_finite() => format!("{value:.decimals$}"),
            Cell::Num { value, .. } => format!("{value}"),
        }
    }
}

impl From<&str> for Cell {
    fn from(s: &str) -> Cell {
        Cell::Text(s.to_string())
    }
}
impl From<String> for Cell {
    fn from(s: String) -> Cell {
        Cell::Text(s)
    }
}

/// Output formats for a [`Table`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Format {
    /// Aligned columns for a terminal.
    #[default]
    Text,
    /// Comma-separated values with a header row.
    Csv,
    /// A GitHub-flavoured Markdown table.
    Markdown,
    /// One JSON object: `{"title", "columns", "rows": [{column: value}]}`, numbers as numbers
    /// at their printed precision, non-finite numbers as `null`.
    Json,
}

/// A titled table of rows; rendered by [`Table::render`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table {
    /// The table's title.
    pub title: String,
    /// The column names.
    pub header: Vec<String>,
    /// The rows, each as wide as `header`.
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    /// An empty table with this title and these columns.
    pub fn new(title: impl Into<String>, header: &[&str]) -> Table {
        Table {
            title: title.into(),
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row (as wide as the header; checked in debug builds).
    pub fn push(&mut self, row: Vec<Cell>) {
        debug_assert_eq!(row.len(), self.header.len(), "row width");
        self.rows.push(row);
    }

    /// Renders in `format`.
    pub fn render(&self, format: Format) -> String {
        match format {
            Format::Text => self.to_text(),
            Format::Csv => self.to_csv(),
            Format::Markdown => self.to_markdown(),
            Format::Json => {
                let mut s = serde_json::to_string_pretty(&self.to_json()).unwrap_or_default();
                s.push('\n');
                s
            }
        }
    }

    /// The table as one JSON object (see [`Format::Json`]).
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::{Map, Value};
        let cell = |c: &Cell| match c {
            Cell::Text(s) => Value::String(s.clone()),
            // The printed precision, as a number (the text a reader sees, not more digits).
            Cell::Num { value, .. } if value.is_finite() => c
                .render()
                .parse::<f64>()
                .ok()
                .and_then(serde_json::Number::from_f64)
                .map_or(Value::Null, Value::Number),
            Cell::Num { .. } => Value::Null,
        };
        let rows = self
            .rows
            .iter()
            .map(|r| {
                let m: Map<String, Value> = self
                    .header
                    .iter()
                    .cloned()
                    .zip(r.iter().map(cell))
                    .collect();
                Value::Object(m)
            })
            .collect();
        serde_json::json!({ "title": self.title, "columns": self.header, "rows": Value::Array(rows) })
    }

    fn cells(&self) -> Vec<Vec<String>> {
        self.rows
            .iter()
            .map(|r| r.iter().map(Cell::render).collect())
            .collect()
    }

    fn to_csv(&self) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        // Writing to a Vec cannot fail.
        let _ = w.write_record(&self.header);
        for r in self.cells() {
            let _ = w.write_record(&r);
        }
        String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
    }

    fn to_markdown(&self) -> String {
        let mut s = String::new();
        if !self.title.is_empty() {
            let _ = writeln!(s, "**{}**\n", self.title);
        }
        let esc = |c: &str| c.replace('|', "\\|");
        let _ = writeln!(
            s,
            "| {} |",
            self.header
                .iter()
                .map(|h| esc(h))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(s, "|{}", "---|".repeat(self.header.len()));
        for r in self.cells() {
            let _ = writeln!(
                s,
                "| {} |",
                r.iter().map(|c| esc(c)).collect::<Vec<_>>().join(" | ")
            );
        }
        s
    }

    fn to_text(&self) -> String {
        let cells = self.cells();
        let mut width: Vec<usize> = self.header.iter().map(|h| h.chars().count()).collect();
        for r in &cells {
            for (i, c) in r.iter().enumerate() {
                width[i] = width[i].max(c.chars().count());
            }
        }
        let line = |r: &[String]| {
            r.iter()
                .enumerate()
                .map(|(i, c)| format!("{c:<w$}", w = width[i]))
                .collect::<Vec<_>>()
                .join("  ")
                .trim_end()
                .to_string()
        };
        let mut s = String::new();
        if !self.title.is_empty() {
            let _ = writeln!(s, "{}", self.title);
        }
        let _ = writeln!(s, "{}", line(&self.header));
        let _ = writeln!(
            s,
            "{}",
            width
                .iter()
                .map(|w| "-".repeat(*w))
                .collect::<Vec<_>>()
                .join("  ")
        );
        for r in &cells {
            let _ = writeln!(s, "{}", line(r));
        }
        s
    }
}

/// A table file as the tool writes them ([`Table::render`] with [`Format::Csv`]) read back as
/// text: its header and rows (`#` lines are comments; rows may be shorter than the header).
/// The one reader of that format: the report reads the stages' tables through it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TableText {
    /// Column names, in order.
    pub header: Vec<String>,
    /// Every row's cells as written.
    pub rows: Vec<Vec<String>>,
}

impl TableText {
    /// Reads `path`; `None` when it is missing or has no header.
    pub fn read(path: &std::path::Path) -> Option<TableText> {
        let mut r = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .flexible(true)
            .from_path(path)
            .ok()?;
        let header = r.headers().ok()?.iter().map(String::from).collect();
        let rows = r
            .records()
            .flatten()
            .map(|rec| rec.iter().map(String::from).collect())
            .collect();
        Some(TableText { header, rows })
    }

    /// The index of column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t() -> Table {
        let mut t = Table::new("T", &["name", "value"]);
        t.push(vec!["a|b".into(), Cell::num(1.23456, 2)]);
        t.push(vec!["c,d".into(), Cell::num(f64::NAN, 2)]);
        t
    }

    #[test]
    fn renders_all_formats() {
        assert_eq!(
            t().render(Format::Csv),
            "name,value\na|b,1.23\n\"c,d\",NaN\n"
        );
        let md = t().render(Format::Markdown);
        assert!(md.contains("| a\\|b | 1.23 |"), "{md}");
        let txt = t().render(Format::Text);
        assert!(txt.contains("a|b   1.23"), "{txt}");
        let json: serde_json::Value = serde_json::from_str(&t().render(Format::Json)).unwrap();
        assert_eq!(json["columns"][1], "value");
        assert_eq!(json["rows"][0]["name"], "a|b");
        assert_eq!(json["rows"][0]["value"], 1.23);
        assert!(json["rows"][1]["value"].is_null(), "NaN is null: {json}");
    }
}
