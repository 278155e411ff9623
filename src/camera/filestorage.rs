//! A reader and writer for the subset of YAML that OpenCV's `cv::FileStorage` writes
//! (`%YAML:1.0`, `!!opencv-matrix`), which also covers ROS `camera_info` files.
//!
//! Written by hand because generic YAML crates reject OpenCV's `%YAML:1.0` directive (YAML
//! requires `%YAML 1.x`) and its `!!opencv-matrix` tag conventions. Supported: the
//! `%YAML:1.0` / `%YAML 1.x` directive, `---`/`...` markers, `#` comments, block mappings and
//! block sequences by indentation, flow sequences `[ … ]` and flow mappings `{ … }` (which may
//! span lines), tags (`!!opencv-matrix`), plain, single- and double-quoted scalars, and
//! OpenCV's `.Nan`, `.Inf`, `-.Inf` reals. Not supported (OpenCV never writes them): anchors,
//! aliases, multi-line plain scalars, block scalars (`|`, `>`). Keys are matched without regard
//! to case, so OpenCV samples' `camera_matrix` and `Camera_Matrix` both work.
//!
//! Compatibility with OpenCV itself is tested both ways: a file written here is read back by
//! OpenCV's own `FileStorage` through the bindings, and files OpenCV wrote are read here.
//!
//! Hostile input: nesting (block indentation or flow brackets) deeper than [`MAX_DEPTH`] is a
//! syntax error naming the line (the parser recurses per level), duplicate keys are found with
//! a hash set (a linear scan made 200 000 keys take 83 s), and a flow collection spanning many
//! lines is joined in linear time.

use std::collections::HashSet;
use std::fmt::Write as _;
use thiserror::Error;

/// Deepest nesting of mappings / sequences accepted.
pub const MAX_DEPTH: usize = 64;

/// A syntax error, with the 1-based line it was found on.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("line {line}: {message}")]
pub struct SyntaxError {
    /// The 1-based line of the error.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

fn syntax(line: usize, message: impl Into<String>) -> SyntaxError {
    SyntaxError {
        line,
        message: message.into(),
    }
}

/// A parsed value and the line it starts on.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// The 1-based line the value starts on (for a mapping's value, its key's line).
    pub line: usize,
    /// Tag without the leading `!!` or `!` (e.g. `opencv-matrix`).
    pub tag: Option<String>,
    /// The value.
    pub value: Value,
}

/// A parsed YAML value: scalar, sequence or mapping.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Text as written (quotes removed, escapes resolved); `quoted` tells strings from numbers.
    Scalar {
        /// The scalar's text.
        text: String,
        /// Written in quotes (a string, never a number).
        quoted: bool,
    },
    /// Items in file order.
    Seq(Vec<Node>),
    /// Entries in file order.
    Map(Vec<(String, Node)>),
}

impl Node {
    /// Entry of a mapping by key, case-insensitively (first match).
    pub fn get(&self, key: &str) -> Option<&Node> {
        match &self.value {
            Value::Map(m) => m
                .iter()
                .find(|(k, _)| k.eq_ignore_ascii_case(key))
                .map(|(_, v)| v),
            _ => None,
        }
    }

    /// First present key among `keys` (spellings of one field), with the spelling found.
    pub fn get_any<'a>(&'a self, keys: &[&'a str]) -> Option<(&'a str, &'a Node)> {
        keys.iter().find_map(|k| self.get(k).map(|n| (*k, n)))
    }

    /// A real number: plain scalar in decimal or exponent form, or `.Nan`, `.Inf`, `-.Inf`.
    pub fn as_f64(&self) -> Option<f64> {
        match &self.value {
            Value::Scalar {
                text,
                quoted: false,
            } => parse_real(text),
            _ => None,
        }
    }

    /// An integer: a plain (unquoted) scalar in decimal.
    pub fn as_i64(&self) -> Option<i64> {
        match &self.value {
            Value::Scalar {
                text,
                quoted: false,
            } => text.trim().parse().ok(),
            _ => None,
        }
    }

    /// The text of a scalar, quoted or not.
    pub fn as_str(&self) -> Option<&str> {
        match &self.value {
            Value::Scalar { text, .. } => Some(text),
            _ => None,
        }
    }

    /// The items of a sequence.
    pub fn as_seq(&self) -> Option<&[Node]> {
        match &self.value {
            Value::Seq(s) => Some(s),
            _ => None,
        }
    }
}

fn parse_real(t: &str) -> Option<f64> {
    match t.trim() {
        ".Nan" | ".NaN" | ".nan" => Some(f64::NAN),
        ".Inf" | ".inf" | "+.Inf" => Some(f64::INFINITY),
        "-.Inf" | "-.inf" => Some(f64::NEG_INFINITY),
        s => s.parse().ok(),
    }
}

#[derive(Debug, Clone)]
struct Line {
    no: usize,
    indent: usize,
    text: String,
}

/// Removes a `#` comment that is outside quotes and starts the line or follows whitespace.
fn strip_comment(s: &str) -> &str {
    let (mut sq, mut dq) = (false, false);
    let mut prev_space = true;
    for (i, c) in s.char_indices() {
        match c {
            '\'' if !dq => sq = !sq,
            '"' if !sq => dq = !dq,
            '#' if !sq && !dq && prev_space => return &s[..i],
            _ => {}
        }
        prev_space = c == ' ' || c == '\t';
    }
    s
}

/// Parses a whole document into its root node (a mapping for OpenCV files).
pub fn parse(text: &str) -> Result<Node, SyntaxError> {
    let mut lines = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let no = i + 1;
        if raw[..raw.len() - raw.trim_start().len()].contains('\t') {
            return Err(syntax(no, "tab used for indentation"));
        }
        let s = strip_comment(raw).trim_end();
        let t = s.trim_start();
        if t.is_empty()
            || (t.starts_with('%') && s.len() == t.len())
            || t == "---"
            || t == "..."
            || t.starts_with("--- ")
        {
            continue;
        }
        lines.push(Line {
            no,
            indent: s.len() - t.len(),
            text: t.to_string(),
        });
    }
    if lines.is_empty() {
        return Ok(Node {
            line: 1,
            tag: None,
            value: Value::Map(Vec::new()),
        });
    }
    let mut p = Parser {
        lines,
        pos: 0,
        depth: 0,
    };
    let indent = p.lines[0].indent;
    let root = p.block(indent)?;
    if let Some(l) = p.lines.get(p.pos) {
        return Err(syntax(
            l.no,
            format!(
                "unexpected '{}' (indentation does not match the lines above)",
                l.text
            ),
        ));
    }
    Ok(root)
}

struct Parser {
    lines: Vec<Line>,
    pos: usize,
    depth: usize,
}

/// Splits `key: rest` at the first `:` that is outside quotes/brackets and followed by a space
/// or the end of the line. Returns (key, rest) with quotes removed from the key.
fn split_key(s: &str) -> Option<(String, &str)> {
    let (mut sq, mut dq, mut depth) = (false, false, 0i32);
    let b = s.as_bytes();
    for (i, c) in s.char_indices() {
        match c {
            '\'' if !dq => sq = !sq,
            '"' if !sq => dq = !dq,
            '[' | '{' if !sq && !dq => depth += 1,
            ']' | '}' if !sq && !dq => depth -= 1,
            ':' if !sq && !dq && depth == 0 && (i + 1 == b.len() || b[i + 1] == b' ') => {
                let k = s[..i].trim();
                if k.is_empty() || k.starts_with('[') || k.starts_with('{') {
                    return None;
                }
                let k = unquote(k).unwrap_or_else(|| k.to_string());
                return Some((k, s[i + 1..].trim()));
            }
            _ => {}
        }
    }
    None
}

fn unquote(s: &str) -> Option<String> {
    let s = s.trim();
    if s.len() >= 2 && s.starts_with('"') && s.ends_with('"') {
        let mut out = String::new();
        let mut it = s[1..s.len() - 1].chars();
        while let Some(c) = it.next() {
            if c == '\\' {
                match it.next() {
                    Some('n') => out.push('\n'),
                    Some('t') => out.push('\t'),
                    Some(o) => out.push(o),
                    None => {}
                }
            } else {
                out.push(c);
            }
        }
        Some(out)
    } else if s.len() >= 2 && s.starts_with('\'') && s.ends_with('\'') {
        Some(s[1..s.len() - 1].replace("''", "'"))
    } else {
        None
    }
}

fn bracket_depth(s: &str) -> i32 {
    let (mut sq, mut dq, mut d) = (false, false, 0);
    for c in s.chars() {
        match c {
            '\'' if !dq => sq = !sq,
            '"' if !sq => dq = !dq,
            '[' | '{' if !sq && !dq => d += 1,
            ']' | '}' if !sq && !dq => d -= 1,
            _ => {}
        }
    }
    d
}

impl Parser {
    /// A block (mapping, sequence or lone scalar) whose first line has exactly `indent`.
    fn block(&mut self, indent: usize) -> Result<Node, SyntaxError> {
        self.depth += 1;
        let r = self.block_inner(indent);
        self.depth -= 1;
        r
    }

    fn block_inner(&mut self, indent: usize) -> Result<Node, SyntaxError> {
        let first = self.lines[self.pos].clone();
        if self.depth > MAX_DEPTH {
            return Err(syntax(
                first.no,
                format!("nested more than {MAX_DEPTH} levels deep"),
            ));
        }
        if first.text == "-" || first.text.starts_with("- ") {
            return self.block_seq(indent);
        }
        if split_key(&first.text).is_some() {
            return self.block_map(indent);
        }
        self.pos += 1;
        self.inline(&first.text, first.no)
    }

    fn block_seq(&mut self, indent: usize) -> Result<Node, SyntaxError> {
        let line = self.lines[self.pos].no;
        let mut items = Vec::new();
        while let Some(l) = self.lines.get(self.pos).cloned() {
            if l.indent != indent || !(l.text == "-" || l.text.starts_with("- ")) {
                if l.indent > indent {
                    return Err(syntax(
                        l.no,
                        format!("unexpected indentation of '{}' in a sequence", l.text),
                    ));
                }
                break;
            }
            let rest = l.text[1..].trim_start();
            if rest.is_empty() {
                self.pos += 1;
                items.push(self.nested(indent, l.no)?);
            } else {
                // The item's content becomes a line of its own, indented past the dash.
                let col = l.indent + (l.text.len() - rest.len());
                self.lines[self.pos] = Line {
                    no: l.no,
                    indent: col,
                    text: rest.to_string(),
                };
                items.push(self.block(col)?);
            }
        }
        Ok(Node {
            line,
            tag: None,
            value: Value::Seq(items),
        })
    }

    fn block_map(&mut self, indent: usize) -> Result<Node, SyntaxError> {
        let line = self.lines[self.pos].no;
        let mut entries: Vec<(String, Node)> = Vec::new();
        let mut seen: HashSet<String> = HashSet::new();
        while let Some(l) = self.lines.get(self.pos).cloned() {
            if l.indent < indent {
                break;
            }
            if l.indent > indent {
                return Err(syntax(
                    l.no,
                    format!("unexpected indentation of '{}'", l.text),
                ));
            }
            let Some((key, rest)) = split_key(&l.text) else {
                if l.text.starts_with('-') {
                    break;
                }
                return Err(syntax(
                    l.no,
                    format!("expected 'key: value', found '{}'", l.text),
                ));
            };
            if !seen.insert(key.clone()) {
                return Err(syntax(l.no, format!("duplicate key '{key}'")));
            }
            self.pos += 1;
            let (tag, rest) = split_tag(rest);
            let mut node = if rest.is_empty() {
                // Value is the nested block (deeper, or a sequence at the same indent).
                match self.lines.get(self.pos) {
                    Some(n)
                        if n.indent > indent
                            || (n.indent == indent
                                && (n.text == "-" || n.text.starts_with("- "))) =>
                    {
                        let ni = n.indent;
                        self.block(ni)?
                    }
                    _ => Node {
                        line: l.no,
                        tag: None,
                        value: Value::Scalar {
                            text: String::new(),
                            quoted: false,
                        },
                    },
                }
            } else {
                let in_key = |e: SyntaxError| syntax(e.line, format!("key '{key}': {}", e.message));
                let text = self.flow_text(rest, l.no).map_err(in_key)?;
                self.inline(&text, l.no).map_err(in_key)?
            };
            if tag.is_some() {
                node.tag = tag;
            }
            node.line = l.no; // errors about a value point at its key
            entries.push((key, node));
        }
        Ok(Node {
            line,
            tag: None,
            value: Value::Map(entries),
        })
    }

    fn nested(&mut self, indent: usize, line: usize) -> Result<Node, SyntaxError> {
        match self.lines.get(self.pos) {
            Some(n) if n.indent > indent => {
                let ni = n.indent;
                self.block(ni)
            }
            _ => Ok(Node {
                line,
                tag: None,
                value: Value::Scalar {
                    text: String::new(),
                    quoted: false,
                },
            }),
        }
    }

    /// A flow collection may continue over the following lines until its brackets close.
    fn flow_text(&mut self, first: &str, line: usize) -> Result<String, SyntaxError> {
        let mut text = first.to_string();
        let mut depth = bracket_depth(&text);
        while depth > 0 {
            let Some(l) = self.lines.get(self.pos) else {
                return Err(syntax(line, "unclosed '[' or '{' (file ends inside it)"));
            };
            text.push(' ');
            text.push_str(&l.text);
            // Quotes do not span lines in what OpenCV writes: each line's brackets add up.
            depth += bracket_depth(&l.text);
            self.pos += 1;
        }
        if depth < 0 {
            return Err(syntax(line, "unbalanced ']' or '}'"));
        }
        Ok(text)
    }

    fn inline(&self, text: &str, line: usize) -> Result<Node, SyntaxError> {
        let (tag, rest) = split_tag(text);
        let mut f = Flow {
            s: rest.as_bytes(),
            i: 0,
            line,
            depth: self.depth,
        };
        let mut node = f.value()?;
        f.ws();
        if f.i < f.s.len() {
            return Err(syntax(
                line,
                format!("unexpected '{}' after the value", &rest[f.i..]),
            ));
        }
        node.tag = tag.or(node.tag);
        Ok(node)
    }
}

fn split_tag(s: &str) -> (Option<String>, &str) {
    if let Some(t) = s.strip_prefix('!') {
        let t = t.trim_start_matches('!');
        let end = t.find(' ').unwrap_or(t.len());
        (Some(t[..end].to_string()), t[end..].trim_start())
    } else {
        (None, s)
    }
}

struct Flow<'a> {
    s: &'a [u8],
    i: usize,
    line: usize,
    depth: usize,
}

impl Flow<'_> {
    fn ws(&mut self) {
        while self.i < self.s.len() && (self.s[self.i] == b' ' || self.s[self.i] == b'\t') {
            self.i += 1;
        }
    }

    fn value(&mut self) -> Result<Node, SyntaxError> {
        self.depth += 1;
        let r = self.value_inner();
        self.depth -= 1;
        r
    }

    fn value_inner(&mut self) -> Result<Node, SyntaxError> {
        self.ws();
        let line = self.line;
        if self.depth > MAX_DEPTH {
            return Err(syntax(
                line,
                format!("nested more than {MAX_DEPTH} levels deep"),
            ));
        }
        match self.s.get(self.i) {
            Some(b'[') => {
                self.i += 1;
                let mut items = Vec::new();
                loop {
                    self.ws();
                    if self.s.get(self.i) == Some(&b']') {
                        self.i += 1;
                        break;
                    }
                    items.push(self.value()?);
                    self.ws();
                    match self.s.get(self.i) {
                        Some(b',') => self.i += 1,
                        Some(b']') => {}
                        _ => return Err(syntax(line, "expected ',' or ']' in a flow sequence")),
                    }
                }
                Ok(Node {
                    line,
                    tag: None,
                    value: Value::Seq(items),
                })
            }
            Some(b'{') => {
                self.i += 1;
                let mut entries = Vec::new();
                loop {
                    self.ws();
                    if self.s.get(self.i) == Some(&b'}') {
                        self.i += 1;
                        break;
                    }
                    let k = self.scalar(true)?;
                    self.ws();
                    if self.s.get(self.i) != Some(&b':') {
                        return Err(syntax(line, "expected ':' in a flow mapping"));
                    }
                    self.i += 1;
                    let v = self.value()?;
                    let key = k.as_str().unwrap_or_default().to_string();
                    entries.push((key, v));
                    self.ws();
                    match self.s.get(self.i) {
                        Some(b',') => self.i += 1,
                        Some(b'}') => {}
                        _ => return Err(syntax(line, "expected ',' or '}' in a flow mapping")),
                    }
                }
                Ok(Node {
                    line,
                    tag: None,
                    value: Value::Map(entries),
                })
            }
            Some(b'!') => {
                let start = self.i;
                while self.i < self.s.len() && self.s[self.i] != b' ' {
                    self.i += 1;
                }
                let tag = String::from_utf8_lossy(&self.s[start..self.i])
                    .trim_start_matches('!')
                    .to_string();
                let mut n = self.value()?;
                n.tag = Some(tag);
                Ok(n)
            }
            _ => self.scalar(false),
        }
    }

    fn scalar(&mut self, key: bool) -> Result<Node, SyntaxError> {
        self.ws();
        let line = self.line;
        let start = self.i;
        match self.s.get(self.i) {
            Some(&q @ (b'"' | b'\'')) => {
                self.i += 1;
                while self.i < self.s.len() {
                    let c = self.s[self.i];
                    if q == b'"' && c == b'\\' {
                        self.i += 2;
                        continue;
                    }
                    if c == q {
                        if q == b'\'' && self.s.get(self.i + 1) == Some(&b'\'') {
                            self.i += 2;
                            continue;
                        }
                        break;
                    }
                    self.i += 1;
                }
                if self.i >= self.s.len() {
                    return Err(syntax(line, "unterminated quoted string"));
                }
                self.i += 1;
                let raw = String::from_utf8_lossy(&self.s[start..self.i]).into_owned();
                Ok(Node {
                    line,
                    tag: None,
                    value: Value::Scalar {
                        text: unquote(&raw).unwrap_or(raw),
                        quoted: true,
                    },
                })
            }
            _ => {
                while self.i < self.s.len() {
                    let c = self.s[self.i];
                    if c == b',' || c == b']' || c == b'}' || (key && c == b':') {
                        break;
                    }
                    self.i += 1;
                }
                let text = String::from_utf8_lossy(&self.s[start..self.i])
                    .trim()
                    .to_string();
                Ok(Node {
                    line,
                    tag: None,
                    value: Value::Scalar {
                        text,
                        quoted: false,
                    },
                })
            }
        }
    }
}

/// Formats a real the way OpenCV's FileStorage does: integral values as `"%d."`, others as
/// `"%.16e"` (exponent with sign and at least two digits), `.Nan`, `.Inf`, `-.Inf`.
pub fn format_real(v: f64) -> String {
    if v.is_nan() {
        return ".Nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 {
            ".Inf".into()
        } else {
            "-.Inf".into()
        };
    }
    if v == v.round() && v.abs() < 2.0e9 {
        return format!("{}.", v as i64);
    }
    let s = format!("{v:.16e}");
    let (m, e) = s.split_once('e').expect("exponent form");
    let e: i32 = e.parse().expect("integer exponent");
    format!("{m}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
}

fn quote(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

/// Builds a FileStorage YAML document in OpenCV's layout.
#[derive(Debug, Clone)]
pub struct Writer {
    out: String,
}

impl Default for Writer {
    fn default() -> Writer {
        Writer::new()
    }
}

impl Writer {
    /// Starts a document with OpenCV's header lines `%YAML:1.0` and `---`.
    pub fn new() -> Writer {
        Writer {
            out: "%YAML:1.0\n---\n".into(),
        }
    }

    /// An integer entry `key: v`.
    pub fn int(&mut self, key: &str, v: i64) -> &mut Writer {
        let _ = writeln!(self.out, "{key}: {v}");
        self
    }

    /// A real entry `key: v`, formatted by [`format_real`].
    pub fn real(&mut self, key: &str, v: f64) -> &mut Writer {
        let _ = writeln!(self.out, "{key}: {}", format_real(v));
        self
    }

    /// A string entry `key: "v"` (double-quoted, `\` and `"` escaped).
    pub fn string(&mut self, key: &str, v: &str) -> &mut Writer {
        let _ = writeln!(self.out, "{key}: {}", quote(v));
        self
    }

    /// A block sequence of strings.
    pub fn strings(&mut self, key: &str, v: &[String]) -> &mut Writer {
        let _ = writeln!(self.out, "{key}:");
        for s in v {
            let _ = writeln!(self.out, "   - {}", quote(s));
        }
        self
    }

    /// An `!!opencv-matrix` of doubles (`dt: d`), row-major `data`.
    pub fn matrix(&mut self, key: &str, rows: usize, cols: usize, data: &[f64]) -> &mut Writer {
        assert_eq!(
            rows * cols,
            data.len(),
            "matrix {key}: rows × cols must equal the data length"
        );
        let _ = writeln!(
            self.out,
            "{key}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d"
        );
        self.out.push_str(&format_list("   data: [ ", data, " ]"));
        self.out.push('\n');
        self
    }

    /// The document so far.
    pub fn finish(&self) -> String {
        self.out.clone()
    }
}

/// `prefix v1, v2, …suffix`, wrapped like OpenCV (continuation lines indented 7 spaces).
pub fn format_list(prefix: &str, data: &[f64], suffix: &str) -> String {
    let mut s = prefix.to_string();
    let mut col = s.len();
    for (i, v) in data.iter().enumerate() {
        let mut t = format_real(*v);
        if i + 1 < data.len() {
            t.push(',');
        }
        if col + t.len() > 72 && i > 0 {
            s.push_str("\n       ");
            col = 7;
        } else if i > 0 {
            s.push(' ');
            col += 1;
        }
        s.push_str(&t);
        col += t.len();
    }
    s.push_str(suffix);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const OPENCV: &str = "%YAML:1.0\n---\nnframes: 13\nsquare_size: 2.5000000372529030e-02\naspectRatio: 1.\n\
camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 5.3591573396163199e+02, 0., 3.4228315473308373e+02, 0.,\n       \
5.3591573396163199e+02, 2.3557082909788173e+02, 0., 0., 1. ]\nname: \"a \\\"b\\\"\"\nimages:\n  - left01.jpg\n  - 'x y'\n\
pts: [ { x: 1, y: 2 }, { x: 3, y: .Nan } ]  # comment\nempty:\n";

    #[test]
    fn parses_what_opencv_writes() {
        let root = parse(OPENCV).unwrap();
        assert_eq!(root.get("NFrames").unwrap().as_i64(), Some(13));
        let k = root.get("Camera_Matrix").unwrap();
        assert_eq!(k.tag.as_deref(), Some("opencv-matrix"));
        assert_eq!(k.get("rows").unwrap().as_i64(), Some(3));
        let data: Vec<f64> = k
            .get("data")
            .unwrap()
            .as_seq()
            .unwrap()
            .iter()
            .map(|n| n.as_f64().unwrap())
            .collect();
        assert_eq!(data.len(), 9);
        assert_eq!(data[0], 535.915_733_961_632);
        assert_eq!(data[8], 1.0);
        assert_eq!(root.get("name").unwrap().as_str(), Some("a \"b\""));
        let imgs = root.get("images").unwrap().as_seq().unwrap();
        assert_eq!(imgs[1].as_str(), Some("x y"));
        let pts = root.get("pts").unwrap().as_seq().unwrap();
        assert!(pts[1].get("y").unwrap().as_f64().unwrap().is_nan());
        assert_eq!(root.get("empty").unwrap().as_str(), Some(""));
        assert_eq!(k.line, 6);
    }

    #[test]
    fn syntax_errors_name_the_line() {
        let e = parse("%YAML:1.0\n---\na: 1\n  b: 2\n").unwrap_err();
        assert_eq!(e.line, 4, "{e}");
        let e = parse("a: [1, 2\nb: 3\n").unwrap_err();
        assert!(
            e.message.contains("expected ','") || e.message.contains("unclosed"),
            "{e}"
        );
        let e = parse("a: 1\na: 2\n").unwrap_err();
        assert!(e.to_string().contains("line 2: duplicate key 'a'"), "{e}");
        assert!(parse("a: \"open\n").is_err());
    }

    #[test]
    fn deep_nesting_and_many_keys_are_bounded() {
        let deep = format!("a: {}1{}\n", "[".repeat(5000), "]".repeat(5000));
        let e = parse(&deep).unwrap_err();
        assert!(
            e.to_string()
                .contains("line 1: key 'a': nested more than 64"),
            "{e}"
        );
        let block: String = (0..5000)
            .map(|i| format!("{}k{i}:\n", " ".repeat(i)))
            .collect();
        let e = parse(&block).unwrap_err();
        assert!(e.to_string().contains("nested more than 64"), "{e}");
        let t0 = std::time::Instant::now();
        let many: String = (0..200_000).map(|i| format!("k{i}: {i}\n")).collect();
        let root = parse(&(many.clone() + "k7: 1\n")).unwrap_err();
        assert!(
            root.to_string().contains("line 200001: duplicate key 'k7'"),
            "{root}"
        );
        assert!(parse(&many).is_ok());
        // A long flow list over many lines is joined in linear time.
        let list = format!(
            "d: [ {} ]\n",
            (0..50_000).map(|i| format!("{i}.5,\n")).collect::<String>() + "0"
        );
        assert_eq!(
            parse(&list)
                .unwrap()
                .get("d")
                .unwrap()
                .as_seq()
                .unwrap()
                .len(),
            50_001
        );
        assert!(t0.elapsed().as_secs_f64() < 20.0, "{:?}", t0.elapsed());
    }

    #[test]
    fn writer_round_trips_through_the_reader() {
        let mut w = Writer::new();
        w.int("image_width", 640)
            .real("rms", 0.19633463803)
            .real("one", 1.0)
            .string("s", "q\"x");
        w.matrix("m", 2, 3, &[1.5, -2.0, 3.25e-7, 4.0, f64::NAN, 6.0]);
        w.strings("views", &["a.jpg".into(), "b c.png".into()]);
        let text = w.finish();
        assert!(text.starts_with("%YAML:1.0\n---\n"));
        assert!(text.contains("rms: 1.9633463803000001e-01\n"), "{text}"); // C's %.16e
        assert!(text.contains("one: 1.\n"));
        let root = parse(&text).unwrap();
        assert_eq!(root.get("rms").unwrap().as_f64(), Some(0.19633463803));
        let d = root
            .get("m")
            .unwrap()
            .get("data")
            .unwrap()
            .as_seq()
            .unwrap();
        assert_eq!(d[2].as_f64(), Some(3.25e-7));
        assert!(d[4].as_f64().unwrap().is_nan());
        assert_eq!(root.get("s").unwrap().as_str(), Some("q\"x"));
        assert_eq!(
            root.get("views").unwrap().as_seq().unwrap()[1].as_str(),
            Some("b c.png")
        );
        assert_eq!(format_real(-1.0e-300), "-1.0000000000000000e-300");
    }
}
