//! Reading the user's text files: a size limit per kind of file and one encoding (UTF-8), each
//! refusal naming the file and what was found.
//!
//! Every parser of the tool takes text; this module is the one place that turns a path into
//! that text. A file larger than its kind's limit is refused before it is read (a 50 MB
//! rig.toml is a mistake, and parsing it would take minutes); UTF-16 files (as spreadsheet
//! programs on Windows save them) and other non-UTF-8 encodings are named as such with the line
//! of the first offending byte, instead of surfacing later as garbled keys. A UTF-8 byte-order
//! mark is dropped.

pub mod values;
pub mod walk;

use std::path::{Path, PathBuf};
use thiserror::Error;

/// Size limits (bytes) by kind of file. Each is far above any real file of that kind.
pub mod limits {
    /// rig.toml: a few dozen lines.
    pub const RIG_TOML: u64 = 1 << 20;
    /// session.toml.
    pub const SESSION_TOML: u64 = 1 << 20;
    /// manifest.csv: ~60 bytes per frame, so 32 MiB is ~500 000 frames.
    pub const MANIFEST_CSV: u64 = 32 << 20;
    /// Calibration files (YAML, XML, JSON): a few kB, up to ~1 MB with per-view data.
    pub const CALIBRATION: u64 = 16 << 20;
    /// Tables of measurements (angles.csv, summary.csv, print-model CSVs).
    pub const TABLE_CSV: u64 = 64 << 20;
}

/// Why a text file could not be read.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum InputError {
    /// The file could not be opened or read (missing, a folder, no permission…).
    #[error("{path}: cannot read: {message}")]
    Read {
        /// The file that could not be read.
        path: PathBuf,
        /// Why: the operating system's error, or that the path is a folder.
        message: String,
    },
    /// The file is larger than its kind's limit (see [`limits`]).
    #[error("{path}: file is {size} bytes, more than the {limit} bytes a {kind} may have")]
    TooLarge {
        /// The file refused.
        path: PathBuf,
        /// The kind of file, as named in the message (e.g. `rig.toml`).
        kind: &'static str,
        /// Its size in bytes (for standard input: `limit + 1`, as reading stopped there).
        size: u64,
        /// The limit for its kind, in bytes.
        limit: u64,
    },
    /// The file starts with a UTF-16 byte-order mark.
    #[error("{path}: the file is UTF-16 encoded ({order} byte-order mark); save it as UTF-8")]
    Utf16 {
        /// The file refused.
        path: PathBuf,
        /// The byte order of the mark: `little-endian` or `big-endian`.
        order: &'static str,
    },
    /// The file holds bytes that are not valid UTF-8.
    #[error(
        "{path}:{line}: not UTF-8 text (byte 0x{byte:02x} at column {column}; Latin-1 or another legacy encoding?): save it as UTF-8"
    )]
    NotUtf8 {
        /// The file refused.
        path: PathBuf,
        /// The line (1-based) of the first invalid byte.
        line: usize,
        /// The column (1-based, in bytes) of the first invalid byte.
        column: usize,
        /// The first invalid byte.
        byte: u8,
    },
    /// The file holds a NUL byte, so it is not text.
    #[error("{path}:{line}: the file holds a NUL byte: not a text file")]
    Binary {
        /// The file refused.
        path: PathBuf,
        /// The line (1-based) of the first NUL byte.
        line: usize,
    },
}

/// The path `-`: standard input where a file is read (standard output where one is written).
pub const STDIO: &str = "-";

/// Reads all of standard input, at most `limit` bytes (`None`: more than that).
fn read_stdin(limit: u64) -> std::io::Result<Option<Vec<u8>>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::io::stdin()
        .lock()
        .take(limit + 1)
        .read_to_end(&mut bytes)?;
    Ok((bytes.len() as u64 <= limit).then_some(bytes))
}

/// The whole text of `path`, or of standard input for `-` (no size limit, no encoding check:
/// for parsers that report those themselves).
pub fn read_to_string(path: &Path) -> std::io::Result<String> {
    if path != Path::new(STDIO) {
        return std::fs::read_to_string(path);
    }
    let bytes = read_stdin(u64::MAX - 1)?.unwrap_or_default();
    String::from_utf8(bytes).map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))
}

/// Reads `path` (`-`: standard input) as UTF-8 text of at most `limit` bytes (`kind` names
/// the file in messages).
pub fn read_text(path: &Path, kind: &'static str, limit: u64) -> Result<String, InputError> {
    let read_err = |e: std::io::Error| InputError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    if path == Path::new(STDIO) {
        return match read_stdin(limit).map_err(read_err)? {
            Some(bytes) => decode_text(path, bytes),
            None => Err(InputError::TooLarge {
                path: path.to_path_buf(),
                kind,
                size: limit + 1,
                limit,
            }),
        };
    }
    let meta = std::fs::metadata(path).map_err(read_err)?;
    if meta.is_dir() {
        return Err(InputError::Read {
            path: path.to_path_buf(),
            message: "is a folder, not a file".into(),
        });
    }
    if meta.len() > limit {
        return Err(InputError::TooLarge {
            path: path.to_path_buf(),
            kind,
            size: meta.len(),
            limit,
        });
    }
    let bytes = std::fs::read(path).map_err(read_err)?;
    if bytes.len() as u64 > limit {
        return Err(InputError::TooLarge {
            path: path.to_path_buf(),
            kind,
            size: bytes.len() as u64,
            limit,
        });
    }
    decode_text(path, bytes)
}

/// UTF-8 text from `bytes` (BOM dropped), or the encoding problem with its line.
pub fn decode_text(path: &Path, bytes: Vec<u8>) -> Result<String, InputError> {
    match bytes.as_slice() {
        [0xFF, 0xFE, ..] => {
            return Err(InputError::Utf16 {
                path: path.to_path_buf(),
                order: "little-endian",
            })
        }
        [0xFE, 0xFF, ..] => {
            return Err(InputError::Utf16 {
                path: path.to_path_buf(),
                order: "big-endian",
            })
        }
        _ => {}
    }
    let start = if bytes.starts_with(&[0xEF, 0xBB, 0xBF]) {
        3
    } else {
        0
    };
    let body = &bytes[start..];
    let position = |at: usize| {
        let before = &body[..at];
        let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
        let column = 1 + before.iter().rev().take_while(|&&b| b != b'\n').count();
        (line, column)
    };
    if let Some(at) = body.iter().position(|&b| b == 0) {
        return Err(InputError::Binary {
            path: path.to_path_buf(),
            line: position(at).0,
        });
    }
    match std::str::from_utf8(body) {
        Ok(s) => Ok(s.to_string()),
        Err(e) => {
            let at = e.valid_up_to();
            let (line, column) = position(at);
            Err(InputError::NotUtf8 {
                path: path.to_path_buf(),
                line,
                column,
                byte: body[at],
            })
        }
    }
}

/// A hint for a CSV header that did not have the columns a reader needs: when the header is one
/// field holding `;` or a tab, the file was most likely saved with that separator (a spreadsheet
/// in a locale whose decimal mark is a comma saves `;`-separated files). Empty otherwise; else
/// it starts with "; " so it can be appended to the message.
pub fn separator_hint<S: AsRef<str>>(header: &[S]) -> String {
    let [only] = header else {
        return String::new();
    };
    let only = only.as_ref();
    let sep = if only.contains(';') {
        "';'"
    } else if only.contains('\t') {
        "a tab"
    } else {
        return String::new();
    };
    format!(
        "; the header is one column holding {sep}: the file seems to be {sep}-separated — \
         save it comma-separated, with '.' as the decimal mark"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_semicolon_or_tab_separated_header_is_named() {
        let hint = separator_hint(&["tension_n;bend_deg;length_mm"]);
        assert!(
            hint.starts_with("; ") && hint.contains("';'-separated"),
            "{hint}"
        );
        assert!(separator_hint(&["tension_n\tbend_deg"]).contains("a tab-separated"));
        // A comma-separated header that lacks a column, or a one-column header without a
        // separator, gets no hint.
        assert_eq!(separator_hint(&["tension_n", "bend;deg"]), "");
        assert_eq!(separator_hint(&["tension"]), "");
    }

    #[test]
    fn encodings_and_sizes_are_named() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("manifest.csv");
        std::fs::write(&p, b"\xEF\xBB\xBFframe,tension_n,case\n").unwrap();
        assert_eq!(
            read_text(&p, "manifest", 100).unwrap(),
            "frame,tension_n,case\n"
        );
        std::fs::write(&p, b"\xFF\xFEf\0r\0").unwrap();
        let e = read_text(&p, "manifest", 100).unwrap_err().to_string();
        assert!(e.contains("UTF-16") && e.contains("manifest.csv"), "{e}");
        std::fs::write(&p, b"frame,case\nf\xe9te.png,1\n").unwrap();
        let e = read_text(&p, "manifest", 100).unwrap_err().to_string();
        assert!(
            e.contains("manifest.csv:2") && e.contains("0xe9") && e.contains("column 2"),
            "{e}"
        );
        std::fs::write(&p, vec![b'a'; 101]).unwrap();
        let e = read_text(&p, "manifest", 100).unwrap_err().to_string();
        assert!(
            e.contains("101 bytes") && e.contains("100 bytes a manifest"),
            "{e}"
        );
        std::fs::write(&p, b"a\nb\0").unwrap();
        let e = read_text(&p, "manifest", 100).unwrap_err().to_string();
        assert!(e.contains("manifest.csv:2") && e.contains("NUL"), "{e}");
    }
}
