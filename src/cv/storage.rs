//! `cv::FileStorage`: reading and writing OpenCV's YAML, XML and JSON files (optionally
//! gzip-compressed, `.gz`), with base64-encoded matrices read as OpenCV reads them.
//!
//! What is read comes back as a plain [`FsValue`] tree; what is written is given as one. Files
//! are parsed by OpenCV itself, so anything `cv2.FileStorage` writes is read.
//!
//! OpenCV's parsers recurse once per nesting level and overflow the stack of the calling thread
//! on deeply nested input (100 000 levels abort the process). Text is therefore checked here
//! first ([`nesting_depth`], limit [`MAX_NESTING`]). Compressed files are inflated by the
//! caller (`camera::calibfile`) so that their text passes the same checks.

use super::CvError;
use opencv::core::{self, FileNode, FileStorage, Mat, Vector};
use opencv::prelude::*;
use std::path::Path;

/// Deepest nesting of sequences / mappings / elements accepted (calibration files use 2).
pub const MAX_NESTING: usize = 64;

/// A value read from or written to a FileStorage file.
#[derive(Debug, Clone, PartialEq)]
pub enum FsValue {
    /// An empty node, or a node of a type not read (written as nothing).
    None,
    /// An integer (written as a 32-bit int).
    Int(i64),
    /// A real number.
    Real(f64),
    /// A string.
    Str(String),
    /// A sequence, in file order.
    Seq(Vec<FsValue>),
    /// Entries in file order.
    Map(Vec<(String, FsValue)>),
    /// An `opencv-matrix` (any element type, read as f64), row-major.
    Mat {
        /// Rows of the matrix.
        rows: usize,
        /// Columns of the matrix.
        cols: usize,
        /// Elements, row-major (`rows · cols`).
        data: Vec<f64>,
    },
}

impl FsValue {
    /// Entry of a mapping by key, case-insensitively.
    pub fn get(&self, key: &str) -> Option<&FsValue> {
        match self {
            FsValue::Map(m) => m
                .iter()
                .find(|(k, _)| k.eq_ignore_ascii_case(key))
                .map(|(_, v)| v),
            _ => None,
        }
    }
}

/// File formats FileStorage writes, chosen from a file name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StorageFormat {
    /// YAML (`.yml`, `.yaml`).
    Yaml,
    /// XML (`.xml`).
    Xml,
    /// JSON (`.json`).
    Json,
}

impl StorageFormat {
    /// The format and gzip flag of a file name: `.yml`, `.yaml`, `.xml`, `.json`, each
    /// optionally followed by `.gz` (case-insensitive). `None` for any other name.
    pub fn from_path(path: &Path) -> Option<(StorageFormat, bool)> {
        let name = path.file_name()?.to_string_lossy().to_lowercase();
        let (base, gz) = match name.strip_suffix(".gz") {
            Some(b) => (b.to_string(), true),
            None => (name, false),
        };
        let ext = base.rsplit_once('.')?.1;
        let f = match ext {
            "yml" | "yaml" => StorageFormat::Yaml,
            "xml" => StorageFormat::Xml,
            "json" => StorageFormat::Json,
            _ => return None,
        };
        Some((f, gz))
    }

    fn flag(self) -> i32 {
        match self {
            StorageFormat::Yaml => core::FileStorage_FORMAT_YAML,
            StorageFormat::Xml => core::FileStorage_FORMAT_XML,
            StorageFormat::Json => core::FileStorage_FORMAT_JSON,
        }
    }

    fn extension(self) -> &'static str {
        match self {
            StorageFormat::Yaml => "yml",
            StorageFormat::Xml => "xml",
            StorageFormat::Json => "json",
        }
    }
}

/// Deepest nesting in a FileStorage text: flow brackets `[ {` (YAML, JSON), element tags
/// (XML) and block indentation levels (YAML), whichever is larger. Quoted text is skipped.
pub fn nesting_depth(text: &str) -> usize {
    let (mut flow, mut max_flow) = (0usize, 0usize);
    let (mut tags, mut max_tags) = (0usize, 0usize);
    let (mut sq, mut dq) = (false, false);
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        match c {
            b'"' if !sq => dq = !dq,
            b'\'' if !dq && (i == 0 || !b[i - 1].is_ascii_alphanumeric()) => sq = !sq,
            b'\n' => {
                sq = false;
            }
            b'[' | b'{' if !sq && !dq => {
                flow += 1;
                max_flow = max_flow.max(flow);
            }
            b']' | b'}' if !sq && !dq => flow = flow.saturating_sub(1),
            b'<' if !sq && !dq => {
                match b.get(i + 1) {
                    Some(b'/') => tags = tags.saturating_sub(1),
                    Some(b'?') | Some(b'!') => {}
                    Some(_) => {
                        // self-closing <a/> does not nest
                        let end = b[i..].iter().position(|&x| x == b'>').map(|p| i + p);
                        if !end.is_some_and(|e| e > 0 && b[e - 1] == b'/') {
                            tags += 1;
                            max_tags = max_tags.max(tags);
                        }
                    }
                    None => {}
                }
            }
            _ => {}
        }
        i += 1;
    }
    // Block indentation: a stack of increasing indents. A compact sequence `- - - x` nests one
    // level per dash on a single line, each at the column of its dash. A mutated directive line
    // (`%YAML:1.- - -`) counts too: OpenCV reads on past a directive it does not recognise.
    let mut stack: Vec<usize> = Vec::new();
    let mut max_block = 0;
    for line in text.lines() {
        let t = line.trim_start_matches(' ');
        if t.is_empty() || t.starts_with('#') || t == "%YAML:1.0" {
            continue;
        }
        let lb = line.as_bytes();
        let mut col = line.len() - t.len();
        loop {
            while stack.last().is_some_and(|&s| s >= col) {
                stack.pop();
            }
            stack.push(col);
            max_block = max_block.max(stack.len());
            // The next level on this line: after a dash that starts a sequence item.
            let Some(dash) = lb[col..]
                .iter()
                .position(|&c| c == b'-')
                .map(|p| col + p)
                .filter(|&d| lb.get(d + 1).is_none_or(|&c| c == b' '))
                .filter(|&d| {
                    lb[col..d].iter().all(|&c| {
                        c == b' '
                            || c == b'%'
                            || c.is_ascii_alphanumeric()
                            || c == b':'
                            || c == b'.'
                    })
                })
            else {
                break;
            };
            let next = dash + 1 + lb[dash + 1..].iter().take_while(|&&c| c == b' ').count();
            if next >= lb.len() {
                break;
            }
            col = next;
        }
    }
    max_flow.max(max_tags).max(max_block)
}

fn node_to_value(node: &FileNode, depth: usize) -> Result<FsValue, CvError> {
    let w = || CvError::wrap("FileStorage (reading a node)");
    if depth > MAX_NESTING {
        return Err(CvError::Unexpected {
            operation: "FileStorage",
            detail: format!("nested more than {MAX_NESTING} levels deep"),
        });
    }
    if node.is_map().map_err(w())? {
        let keys: Vec<String> = node
            .keys()
            .map_err(CvError::wrap("FileNode::keys"))?
            .iter()
            .collect();
        let has = |k: &str| keys.iter().any(|x| x == k);
        if has("rows") && has("cols") && has("dt") && has("data") {
            // A matrix OpenCV cannot assemble (sizes and data disagree, …) is returned as its
            // plain entries, for the caller to say what is wrong with them.
            if let Ok(m) = node.mat() {
                let (rows, cols) = (m.rows().max(0) as usize, m.cols().max(0) as usize);
                let data = super::calib::mat_values(&m, "FileNode::mat")?;
                return Ok(FsValue::Mat { rows, cols, data });
            }
        }
        // Walked with an iterator (each child names its key): looking every key up by name
        // scans the map, quadratic in a hostile file's thousands of keys.
        let mut entries = Vec::with_capacity(keys.len());
        let mut it = node.begin().map_err(CvError::wrap("FileNode::begin"))?;
        for _ in 0..keys.len() {
            let child = it
                .try_deref()
                .map_err(CvError::wrap("FileNodeIterator::operator*"))?;
            let k = child.name().map_err(CvError::wrap("FileNode::name"))?;
            entries.push((k, node_to_value(&child, depth + 1)?));
            it.incr()
                .map_err(CvError::wrap("FileNodeIterator::operator++"))?;
        }
        return Ok(FsValue::Map(entries));
    }
    if node.is_seq().map_err(CvError::wrap("FileNode::isSeq"))? {
        let n = node.size().map_err(CvError::wrap("FileNode::size"))?;
        let mut items = Vec::with_capacity(n);
        // Walked with an iterator: FileNode::at(i) starts from the first element each time, so
        // indexing a long sequence (a hostile file's 18 000 values) would take quadratic time.
        let mut it = node.begin().map_err(CvError::wrap("FileNode::begin"))?;
        for _ in 0..n {
            let child = it
                .try_deref()
                .map_err(CvError::wrap("FileNodeIterator::operator*"))?;
            items.push(node_to_value(&child, depth + 1)?);
            it.incr()
                .map_err(CvError::wrap("FileNodeIterator::operator++"))?;
        }
        return Ok(FsValue::Seq(items));
    }
    if node.is_int().map_err(CvError::wrap("FileNode::isInt"))? {
        return Ok(FsValue::Int(
            node.to_i32().map_err(CvError::wrap("FileNode::int"))? as i64,
        ));
    }
    if node.is_real().map_err(CvError::wrap("FileNode::isReal"))? {
        return Ok(FsValue::Real(
            node.to_f64().map_err(CvError::wrap("FileNode::real"))?,
        ));
    }
    if node
        .is_string()
        .map_err(CvError::wrap("FileNode::isString"))?
    {
        return Ok(FsValue::Str(
            node.string().map_err(CvError::wrap("FileNode::string"))?,
        ));
    }
    Ok(FsValue::None)
}

fn root_value(fs: &FileStorage) -> Result<FsValue, CvError> {
    let root = fs.root(0).map_err(CvError::wrap("FileStorage::root"))?;
    node_to_value(&root, 0)
}

/// Reads FileStorage text (YAML, XML or JSON, told apart by OpenCV from the content).
pub fn read_text(text: &str) -> Result<FsValue, CvError> {
    let d = nesting_depth(text);
    if d > MAX_NESTING {
        return Err(CvError::Unexpected {
            operation: "FileStorage",
            detail: format!("nested {d} levels deep, more than the {MAX_NESTING} accepted"),
        });
    }
    let fs = FileStorage::new(text, core::FileStorage_READ | core::FileStorage_MEMORY, "")
        .map_err(CvError::wrap("FileStorage (parsing)"))?;
    if !fs
        .is_opened()
        .map_err(CvError::wrap("FileStorage::isOpened"))?
    {
        return Err(CvError::Unexpected {
            operation: "FileStorage",
            detail: "not a YAML, XML or JSON FileStorage document".into(),
        });
    }
    root_value(&fs)
}

fn write_value(fs: &mut FileStorage, name: &str, v: &FsValue) -> Result<(), CvError> {
    let w = || CvError::wrap("FileStorage (writing)");
    match v {
        FsValue::None => Ok(()),
        FsValue::Int(i) => fs.write_i32(name, *i as i32).map_err(w()),
        FsValue::Real(x) => fs.write_f64(name, *x).map_err(w()),
        FsValue::Str(s) => fs.write_str(name, s).map_err(w()),
        FsValue::Mat { rows, cols, data } => {
            let m = Mat::new_rows_cols_with_data(*rows as i32, *cols as i32, data)
                .map_err(CvError::wrap("Mat::new_rows_cols_with_data"))?;
            fs.write_mat(name, &m.try_clone().map_err(w())?)
                .map_err(w())
        }
        FsValue::Seq(items) => {
            if items.iter().all(|x| matches!(x, FsValue::Str(_))) {
                let mut v: Vector<String> = Vector::new();
                for x in items {
                    if let FsValue::Str(s) = x {
                        v.push(s);
                    }
                }
                return fs.write_str_vec(name, &v).map_err(w());
            }
            fs.start_write_struct(name, core::FileNode_SEQ, "")
                .map_err(w())?;
            for x in items {
                write_value(fs, "", x)?;
            }
            fs.end_write_struct()
                .map_err(CvError::wrap("FileStorage (writing)"))
        }
        FsValue::Map(entries) => {
            fs.start_write_struct(name, core::FileNode_MAP, "")
                .map_err(w())?;
            for (k, x) in entries {
                write_value(fs, k, x)?;
            }
            fs.end_write_struct()
                .map_err(CvError::wrap("FileStorage (writing)"))
        }
    }
}

/// The bytes of a FileStorage document holding `entries` at the top level, in `format`,
/// gzip-compressed when `gz` (OpenCV compresses only when writing to a file, so the `.gz`
/// document goes through a temporary file in the system's temporary folder).
pub fn write_document(
    entries: &[(String, FsValue)],
    format: StorageFormat,
    gz: bool,
) -> Result<Vec<u8>, CvError> {
    let w = || CvError::wrap("FileStorage (writing)");
    if !gz {
        let mut fs = FileStorage::new(
            format!(".{}", format.extension()),
            core::FileStorage_WRITE | core::FileStorage_MEMORY | format.flag(),
            "",
        )
        .map_err(w())?;
        for (k, v) in entries {
            write_value(&mut fs, k, v)?;
        }
        return Ok(fs
            .release_and_get_string()
            .map_err(CvError::wrap("FileStorage::releaseAndGetString"))?
            .into_bytes());
    }
    // OpenCV compresses only when writing a file: write into a private temporary folder
    // (created 0700 with an unpredictable name, removed with everything in it on drop).
    let dir = tempfile::Builder::new()
        .prefix("tendon-bench-")
        .tempdir()
        .map_err(|e| CvError::Unexpected {
            operation: "FileStorage",
            detail: format!("cannot make a temporary folder: {e}"),
        })?;
    let tmp = dir
        .path()
        .join(format!("calibration.{}.gz", format.extension()));
    let mut fs = FileStorage::new(tmp.as_os_str(), core::FileStorage_WRITE, "").map_err(w())?;
    for (k, v) in entries {
        write_value(&mut fs, k, v)?;
    }
    fs.release()
        .map_err(CvError::wrap("FileStorage::release"))?;
    std::fs::read(&tmp).map_err(|e| CvError::Unexpected {
        operation: "FileStorage",
        detail: format!("cannot read the compressed document back: {e}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_counts_flow_tags_and_indentation() {
        assert_eq!(nesting_depth("a: [[1, 2], [3]]\n"), 2);
        assert_eq!(nesting_depth("a: \"[[[[\"\n"), 1);
        assert_eq!(nesting_depth("<a><b><c/></b></a>"), 2);
        assert_eq!(nesting_depth("a:\n  b:\n    c: 1\n  d: 2\n"), 3);
        // A compact sequence nests once per dash, on one line too (a directive mutated into
        // `%YAML:1.- - - …` made OpenCV 4.6 run for minutes).
        assert_eq!(nesting_depth("%YAML:1.0\n- - - x\n"), 4);
        assert_eq!(nesting_depth("rows: -1\nname: a-b - c\n"), 1);
        let dashes = format!("%YAML:1.{}x\n", "- ".repeat(3000));
        assert!(nesting_depth(&dashes) > 3000);
        let deep = format!("a: {}1{}\n", "[".repeat(5000), "]".repeat(5000));
        assert_eq!(nesting_depth(&deep), 5000);
        let e = read_text(&format!("%YAML:1.0\n{deep}")).unwrap_err();
        assert!(e.to_string().contains("5000 levels deep"), "{e}");
    }

    #[test]
    fn formats_come_from_the_name() {
        assert_eq!(
            StorageFormat::from_path(Path::new("a/b.XML")),
            Some((StorageFormat::Xml, false))
        );
        assert_eq!(
            StorageFormat::from_path(Path::new("c.yml.gz")),
            Some((StorageFormat::Yaml, true))
        );
        assert_eq!(StorageFormat::from_path(Path::new("c.txt")), None);
        assert_eq!(StorageFormat::from_path(Path::new("yml")), None);
    }

    #[test]
    fn documents_round_trip_in_every_format() {
        let entries = vec![
            ("n".to_string(), FsValue::Int(7)),
            ("x".to_string(), FsValue::Real(0.196_334_638_034)),
            ("s".to_string(), FsValue::Str("a b".into())),
            (
                "m".to_string(),
                FsValue::Mat {
                    rows: 2,
                    cols: 3,
                    data: vec![1.5, -2.0, 3.25e-7, 4.0, 5.0, 6.0],
                },
            ),
            (
                "names".to_string(),
                FsValue::Seq(vec![
                    FsValue::Str("a.jpg".into()),
                    FsValue::Str("b.jpg".into()),
                ]),
            ),
        ];
        for f in [StorageFormat::Yaml, StorageFormat::Xml, StorageFormat::Json] {
            let text = String::from_utf8(write_document(&entries, f, false).unwrap()).unwrap();
            let back = read_text(&text).unwrap();
            for (k, v) in &entries {
                assert_eq!(back.get(k), Some(v), "{f:?} {k}\n{text}");
            }
            let gz = write_document(&entries, f, true).unwrap();
            assert_eq!(&gz[..2], &[0x1f, 0x8b], "gzip magic");
        }
    }
}
