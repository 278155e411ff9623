//! Reports a researcher reads: one self-contained HTML page (inline CSS, plots inlined as SVG,
//! pictures as PNG data URIs, no network) and the same content as Markdown for terminals and
//! repositories.
//!
//! This module owns document structure and rendering only: callers build a [`Document`] of
//! sections and blocks from their results; nothing here computes or reads inputs.

use crate::output::{Format, Table};
use base64::Engine as _;
use std::fmt::Write as _;

/// A block of content.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// A paragraph of plain text.
    Text(String),
    /// A bullet list.
    List(Vec<String>),
    /// A table.
    Table(Table),
    /// An SVG chart with a caption; `file` is where the Markdown report links it from.
    Svg {
        /// The SVG document (an XML prologue is stripped when inlined).
        svg: String,
        /// The caption under the chart.
        caption: String,
        /// The chart's file, relative to the report (Markdown links it; HTML notes it as
        /// `data-file`).
        file: Option<String>,
    },
    /// A PNG picture with a caption, embedded as a data URI in HTML.
    Png {
        /// The PNG file's bytes.
        png: Vec<u8>,
        /// The caption under the picture.
        caption: String,
        /// The picture's file, relative to the report (as for [`Block::Svg`]).
        file: Option<String>,
    },
    /// A highlighted message (failures, warnings).
    Alert {
        /// How serious it is.
        level: AlertLevel,
        /// The message.
        text: String,
    },
    /// The section's verdict: one sentence saying what the section found and what to do,
    /// with the thresholds it was judged by; `level` colours it (info: nothing to do).
    Verdict {
        /// Info: nothing to do; warning: act on it; failure: the section's results are missing.
        level: AlertLevel,
        /// The sentence.
        text: String,
    },
}

/// Severity of an [`Block::Alert`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AlertLevel {
    /// For information; nothing to do.
    Info,
    /// Something to look at or act on.
    Warning,
    /// Something failed.
    Failure,
}

/// A titled section.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// The heading (and, made URL-safe, the anchor).
    pub title: String,
    /// The content in order.
    pub blocks: Vec<Block>,
}

impl Section {
    /// An empty section.
    pub fn new(title: impl Into<String>) -> Section {
        Section {
            title: title.into(),
            blocks: Vec::new(),
        }
    }
    /// Appends a block.
    pub fn push(&mut self, b: Block) -> &mut Section {
        self.blocks.push(b);
        self
    }
    /// Appends a paragraph.
    pub fn text(&mut self, t: impl Into<String>) -> &mut Section {
        self.push(Block::Text(t.into()))
    }
    /// Appends a table.
    pub fn table(&mut self, t: Table) -> &mut Section {
        self.push(Block::Table(t))
    }
    /// Opens the section with its verdict (placed first, whenever it is added).
    pub fn verdict(&mut self, level: AlertLevel, t: impl Into<String>) -> &mut Section {
        self.blocks.insert(
            0,
            Block::Verdict {
                level,
                text: t.into(),
            },
        );
        self
    }
    /// Appends a highlighted message.
    pub fn alert(&mut self, level: AlertLevel, t: impl Into<String>) -> &mut Section {
        self.push(Block::Alert {
            level,
            text: t.into(),
        })
    }
}

/// A report.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Document {
    /// The page title and top heading.
    pub title: String,
    /// The line under the title (tool version, folders).
    pub subtitle: String,
    /// The sections in order (the page's table of contents lists them).
    pub sections: Vec<Section>,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn anchor(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect::<String>()
        .split('-')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("-")
}

/// The CSS class of a level.
fn level_class(level: AlertLevel) -> &'static str {
    match level {
        AlertLevel::Info => "info",
        AlertLevel::Warning => "warning",
        AlertLevel::Failure => "failure",
    }
}

/// The figure's `data-file` attribute: where the figure's file is (relative to the report).
fn file_attr(file: &Option<String>) -> String {
    file.as_ref()
        .map(|f| format!(" data-file=\"{}\"", esc(f)))
        .unwrap_or_default()
}

/// Strips an SVG's XML prologue so it can be inlined in HTML.
fn inline_svg(svg: &str) -> &str {
    let s = svg.trim_start();
    match s.find("<svg") {
        Some(i) => &s[i..],
        None => s,
    }
}

/// The page's style: the screen layout, then a print stylesheet (white page, no side margins
/// of the screen layout, figures and table rows kept whole across page breaks, wide tables
/// wrapped instead of scrolled).
const CSS: &str = "body{font-family:'DejaVu Sans',Verdana,sans-serif;margin:0;color:#1d1d1f;background:#fafafa}\
main{max-width:1100px;margin:0 auto;padding:1.5em}\
h1{font-size:1.7em;margin-bottom:.2em}h2{border-bottom:2px solid #1f77b4;padding-bottom:.2em;margin-top:2em}\
.sub{color:#555}nav ul{columns:2;font-size:.95em}\
table{border-collapse:collapse;margin:.8em 0;font-size:.85em;background:#fff}\
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:left;vertical-align:top}th{background:#eef3f8}\
figure{margin:1em 0;background:#fff;border:1px solid #ddd;padding:.5em}figure svg,figure img{max-width:100%;height:auto}\
figcaption{font-size:.85em;color:#444}.tablewrap{overflow-x:auto}\
.alert{padding:.5em .8em;margin:.5em 0;border-left:5px solid}\
.verdict{font-weight:600;padding:.45em .8em;margin:.6em 0;border-left:5px solid;background:#fff}.verdict.info{border-color:#2ca02c;background:#effaef}.info{background:#eef6ff;border-color:#1f77b4}\
.warning{background:#fff6e5;border-color:#ff7f0e}.failure{background:#fdecec;border-color:#d62728}@page{margin:14mm}@media print{body{background:#fff;font-size:10pt}main{max-width:none;padding:0}h2{break-after:avoid;margin-top:1.2em}figure,.alert,.verdict,tr{break-inside:avoid}figure{border:none;padding:0}.tablewrap{overflow:visible}table{font-size:8pt;max-width:100%}th,td{overflow-wrap:anywhere}a{color:inherit;text-decoration:none}}";

impl Document {
    /// A document without sections.
    pub fn new(title: impl Into<String>, subtitle: impl Into<String>) -> Document {
        Document {
            title: title.into(),
            subtitle: subtitle.into(),
            sections: Vec::new(),
        }
    }

    /// Number of charts and pictures in the document.
    pub fn figure_count(&self) -> usize {
        self.sections
            .iter()
            .flat_map(|s| &s.blocks)
            .filter(|b| matches!(b, Block::Svg { .. } | Block::Png { .. }))
            .count()
    }

    /// The self-contained HTML page.
    pub fn to_html(&self) -> String {
        let mut h = String::new();
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
             <title>{}</title><style>{CSS}</style></head><body><main>\n<h1>{}</h1><p class=\"sub\">{}</p>\n",
            esc(&self.title),
            esc(&self.title),
            esc(&self.subtitle)
        );
        h.push_str("<nav><ul>");
        for s in &self.sections {
            let _ = write!(
                h,
                "<li><a href=\"#{}\">{}</a></li>",
                anchor(&s.title),
                esc(&s.title)
            );
        }
        h.push_str("</ul></nav>\n");
        for s in &self.sections {
            let _ = writeln!(
                h,
                "<section id=\"{}\"><h2>{}</h2>",
                anchor(&s.title),
                esc(&s.title)
            );
            for b in &s.blocks {
                match b {
                    Block::Text(t) => {
                        let _ = writeln!(h, "<p>{}</p>", esc(t));
                    }
                    Block::List(items) => {
                        h.push_str("<ul>");
                        for i in items {
                            let _ = write!(h, "<li>{}</li>", esc(i));
                        }
                        h.push_str("</ul>\n");
                    }
                    Block::Table(t) => h.push_str(&table_html(t)),
                    Block::Svg { svg, caption, file } => {
                        let _ = writeln!(
                            h,
                            "<figure class=\"plot\"{}>{}<figcaption>{}</figcaption></figure>",
                            file_attr(file),
                            inline_svg(svg),
                            esc(caption)
                        );
                    }
                    Block::Png { png, caption, file } => {
                        let b64 = base64::engine::general_purpose::STANDARD.encode(png);
                        let _ = writeln!(
                            h,
                            "<figure class=\"picture\"{}><img alt=\"{}\" src=\"data:image/png;base64,{b64}\"><figcaption>{}</figcaption></figure>",
                            file_attr(file),
                            esc(caption),
                            esc(caption)
                        );
                    }
                    Block::Alert { level, text } => {
                        let _ = writeln!(
                            h,
                            "<div class=\"alert {}\">{}</div>",
                            level_class(*level),
                            esc(text)
                        );
                    }
                    Block::Verdict { level, text } => {
                        let _ = writeln!(
                            h,
                            "<p class=\"verdict {}\">{}</p>",
                            level_class(*level),
                            esc(text)
                        );
                    }
                }
            }
            h.push_str("</section>\n");
        }
        h.push_str("</main></body></html>\n");
        h
    }

    /// The Markdown report; figures are linked by their `file` (relative to the report).
    pub fn to_markdown(&self) -> String {
        let mut m = format!("# {}\n\n{}\n\n", self.title, self.subtitle);
        for s in &self.sections {
            let _ = writeln!(m, "## {}\n", s.title);
            for b in &s.blocks {
                match b {
                    Block::Text(t) => {
                        let _ = writeln!(m, "{t}\n");
                    }
                    Block::List(items) => {
                        for i in items {
                            let _ = writeln!(m, "- {i}");
                        }
                        m.push('\n');
                    }
                    Block::Table(t) => {
                        let _ = writeln!(m, "{}", t.render(Format::Markdown));
                    }
                    Block::Svg { caption, file, .. } | Block::Png { caption, file, .. } => {
                        match file {
                            Some(f) => {
                                let _ = writeln!(m, "![{caption}]({f})\n");
                            }
                            None => {
                                let _ = writeln!(m, "*{caption}* (in report.html)\n");
                            }
                        }
                    }
                    Block::Verdict { text, .. } => {
                        let _ = writeln!(m, "**{text}**\n");
                    }
                    Block::Alert { level, text } => {
                        let tag = match level {
                            AlertLevel::Info => "Note",
                            AlertLevel::Warning => "Warning",
                            AlertLevel::Failure => "FAILED",
                        };
                        let _ = writeln!(m, "> **{tag}:** {text}\n");
                    }
                }
            }
        }
        m
    }
}

fn table_html(t: &Table) -> String {
    let mut h = String::from("<div class=\"tablewrap\"><table>");
    if !t.title.is_empty() {
        let _ = write!(h, "<caption>{}</caption>", esc(&t.title));
    }
    h.push_str("<thead><tr>");
    for c in &t.header {
        let _ = write!(h, "<th>{}</th>", esc(c));
    }
    h.push_str("</tr></thead><tbody>");
    // Render through CSV to reuse the cells' number formatting.
    let csv = t.render(Format::Csv);
    let mut r = csv::ReaderBuilder::new().from_reader(csv.as_bytes());
    for rec in r.records().flatten() {
        h.push_str("<tr>");
        for c in rec.iter() {
            let _ = write!(h, "<td>{}</td>", esc(c));
        }
        h.push_str("</tr>");
    }
    h.push_str("</tbody></table></div>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::Cell;

    #[test]
    fn html_is_self_contained_and_escaped() {
        let mut d = Document::new("Run <1>", "session x");
        let mut s = Section::new("Calibration quality");
        let mut t = Table::new("views", &["view", "rms_px"]);
        t.push(vec!["a&b".into(), Cell::num(0.123456, 3)]);
        s.table(t)
            .text("1 < 2")
            .alert(AlertLevel::Failure, "frame 3 failed");
        s.push(Block::Svg {
            svg:
                "<?xml version=\"1.0\"?>\n<svg width=\"10\"><rect width=\"5\" height=\"5\"/></svg>"
                    .into(),
            caption: "c".into(),
            file: Some("a.svg".into()),
        });
        s.push(Block::Png {
            png: vec![1, 2, 3],
            caption: "p".into(),
            file: None,
        });
        d.sections.push(s);
        let h = d.to_html();
        assert!(
            h.contains("<title>Run &lt;1&gt;</title>")
                && h.contains("a&amp;b")
                && h.contains("0.123")
        );
        assert!(
            h.contains("<figure class=\"plot\" data-file=\"a.svg\"><svg width")
                && !h.contains("<?xml")
        );
        assert!(h.contains("data:image/png;base64,AQID"));
        assert!(
            !h.contains("http://") && !h.contains("https://"),
            "no network references"
        );
        assert!(h.contains("href=\"#calibration-quality\""));
        assert_eq!(d.figure_count(), 2);
        let m = d.to_markdown();
        assert!(
            m.contains("![c](a.svg)")
                && m.contains("> **FAILED:** frame 3 failed")
                && m.contains("| a&b | 0.123 |")
        );
    }
}
