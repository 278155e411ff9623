//! Calibration files: OpenCV FileStorage files — YAML, XML, JSON, each optionally gzip-compressed
//! (`.gz`), base64 matrices included — read and written through OpenCV's own `cv::FileStorage`
//! ([`crate::cv::storage`]; the format is chosen by the output's extension, and an extension
//! FileStorage cannot write is refused), and ROS `camera_info` YAML, read by the hand parser of
//! [`super::filestorage`] and written here.
//!
//! # Why ROS files have their own reader
//! ROS writes `camera_info` as generic YAML (camera_calibration_parsers, PyYAML): no `%YAML:1.0`
//! directive, no `!!opencv-matrix` tag, matrices as `{rows, cols, data}` mappings — and people
//! edit these files by hand. FileStorage's nodes carry no line numbers, so an error found in a
//! value could only name the key; the hand parser names the line of every error, and it limits
//! nesting depth and size (OpenCV's parser overflows its stack on deeply nested input). A YAML
//! file is read by FileStorage when it is OpenCV's dialect (a `%YAML:1.0` directive or an
//! `!!opencv-matrix` tag), by the hand parser otherwise; errors in FileStorage files name the
//! key and, for text files, the line where the key appears.
//!
//! # Limits
//! Files larger than [`MAX_FILE_BYTES`] are refused before they are parsed (a calibration of a
//! thousand views with their poses is about 0.2 MB); nesting deeper than
//! [`crate::cv::storage::MAX_NESTING`] is an error.
//!
//! # Lens models
//! A file names its model by `distortion_model` (ROS: `plumb_bob`, `rational_polynomial`,
//! `equidistant`; `fisheye` is accepted as a synonym of `equidistant`) or by OpenCV's
//! calibration sample's `fisheye_model: 1`; any other model name is an error naming the file,
//! key and value, never a silent substitute. The coefficient count must fit the model (4 for
//! fisheye, 4, 5 or 8 otherwise).
//!
//! # Plausibility
//! Non-finite values are errors naming the key and element. A distortion that maps an image
//! corner to a ray more than 10× nearer or farther from the axis than the pinhole part alone
//! (e.g. k₁ = 10⁶) is not a lens and is an error; a model that cannot be inverted at the image
//! border (it folds inside the image) is read with a warning ([`CalibrationFile::warnings`]).
//!
//! # Keys
//! Written (OpenCV's calibration-sample names): `image_width`, `image_height`, `board_width`,
//! `board_height` (inner corners), `square_size` (mm), `flags` (OpenCV's `CALIB_*` word),
//! `nr_of_frames`, `camera_matrix` and `distortion_coefficients` (`!!opencv-matrix`, the
//! distortion as N × 1 with N = 5 or 8), `avg_reprojection_error` (px),
//! `per_view_reprojection_errors` (px, N × 1), `extrinsic_parameters` (N × 6: Rodrigues
//! rotation vector in rad, translation in mm, board → camera), `view_names`, and
//! `std_dev_intrinsics` (fx, fy, cx, cy, k₁, k₂, p₁, p₂, k₃, k₄, k₅, k₆, …; px and unitless).
//!
//! Read: `camera_matrix` / `Camera_Matrix` (any case), `distortion_coefficients` /
//! `Distortion_Coefficients` with 4, 5 or 8 values as 1 × N or N × 1 (or a plain list),
//! `image_width` / `image_height`, and the optional keys above; ROS files (`camera_matrix` as a
//! `{rows, cols, data}` mapping, `distortion_model`) are read by the same code.

use super::filestorage::{self, Node, Value, Writer};
use super::{CameraModel, Distortion, LensModel};
use crate::cv::storage::{self, FsValue, StorageFormat};
use nalgebra::Point2;
use std::fmt;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Largest calibration file read (bytes).
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// Which convention a file follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileFormat {
    /// OpenCV FileStorage (calibration-sample keys, `!!opencv-matrix` matrices).
    OpenCv,
    /// ROS `camera_info` YAML (`distortion_model`, `{rows, cols, data}` matrices).
    Ros,
}

/// A camera calibration as stored in a file.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationFile {
    /// The intrinsics and lens distortion.
    pub camera: CameraModel,
    /// Overall RMS reprojection error (px), when stored (`avg_reprojection_error`).
    pub rms_px: Option<f64>,
    /// Inner corners (cols, rows).
    pub board: Option<(u32, u32)>,
    /// Square side in the file's unit (mm in tendon-bench's files; OpenCV's samples often use m).
    pub square_size: Option<f64>,
    /// OpenCV `CALIB_*` flag word.
    pub flags: Option<i32>,
    /// RMS reprojection error of each view (px), calibration order.
    pub per_view_rms_px: Vec<f64>,
    /// Name of each view (its image file), calibration order.
    pub view_names: Vec<String>,
    /// Per view: rvec (rad) then tvec.
    pub extrinsics: Vec<[f64; 6]>,
    /// Standard deviations of the intrinsics in OpenCV's `stdDeviationsIntrinsics` layout (fx,
    /// fy, cx, cy, k₁, k₂, p₁, p₂, k₃, …; px and unitless); empty when not stored.
    pub std_intrinsics: Vec<f64>,
    /// The convention the file was read in (OpenCV for files built in memory).
    pub format: FileFormat,
    /// ROS `camera_name` (read, or written with `--camera-name`).
    pub camera_name: Option<String>,
    /// The target (`pattern` key: chessboard, circles, acircles, charuco).
    pub pattern: Option<String>,
    /// Things a reader should know about the model (see the module docs).
    pub warnings: Vec<String>,
}

impl CalibrationFile {
    /// A calibration's file: the camera with its RMS, per-view errors and poses, parameter
    /// standard deviations, board geometry and flags.
    pub fn from_calibration(
        cal: &super::Calibration,
        opts: &super::CalibrationOptions,
    ) -> CalibrationFile {
        CalibrationFile {
            rms_px: Some(cal.rms_px),
            board: Some((opts.board.inner_cols, opts.board.inner_rows)),
            square_size: Some(opts.board.square_mm),
            flags: Some(opts.flags.bits()),
            per_view_rms_px: cal.used.iter().map(|u| u.rms_px).collect(),
            view_names: cal.used.iter().map(|u| u.name.clone()).collect(),
            extrinsics: cal
                .used
                .iter()
                .map(|u| {
                    [
                        u.rvec.x,
                        u.rvec.y,
                        u.rvec.z,
                        u.tvec_mm.x,
                        u.tvec_mm.y,
                        u.tvec_mm.z,
                    ]
                })
                .collect(),
            std_intrinsics: cal.std_devs.raw.clone(),
            pattern: Some(opts.target.name().to_string()),
            ..CalibrationFile::from_camera(cal.camera)
        }
    }

    /// Just a camera, no metadata.
    pub fn from_camera(camera: CameraModel) -> CalibrationFile {
        CalibrationFile {
            camera,
            rms_px: None,
            board: None,
            square_size: None,
            flags: None,
            per_view_rms_px: Vec::new(),
            view_names: Vec::new(),
            extrinsics: Vec::new(),
            std_intrinsics: Vec::new(),
            format: FileFormat::OpenCv,
            camera_name: None,
            pattern: None,
            warnings: Vec::new(),
        }
    }
}

/// A calibration file that cannot be read; names the file, and the line and key when known.
#[derive(Debug, Error, Clone, PartialEq)]
pub struct CalibFileError {
    /// The file that could not be read.
    pub path: PathBuf,
    /// The 1-based line of the error, when known (0 or `None`: not known).
    pub line: Option<usize>,
    /// The key the error concerns, when known.
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for CalibFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(l) = self.line.filter(|&l| l > 0) {
            write!(f, ": line {l}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": key '{k}'")?;
        }
        write!(f, ": {}", self.message)
    }
}

struct Ctx<'a> {
    path: &'a Path,
}

impl Ctx<'_> {
    fn err(
        &self,
        line: Option<usize>,
        key: Option<&str>,
        message: impl Into<String>,
    ) -> CalibFileError {
        CalibFileError {
            path: self.path.to_path_buf(),
            line,
            key: key.map(String::from),
            message: message.into(),
        }
    }

    fn required<'n>(
        &self,
        root: &'n Node,
        keys: &[&'n str],
    ) -> Result<(&'n str, &'n Node), CalibFileError> {
        root.get_any(keys).ok_or_else(|| {
            let alts = if keys.len() > 1 {
                format!(" (also looked for {})", keys[1..].join(", "))
            } else {
                String::new()
            };
            self.err(None, Some(keys[0]), format!("missing{alts}"))
        })
    }

    fn positive_int(&self, key: &str, n: &Node) -> Result<u32, CalibFileError> {
        match n.as_i64() {
            Some(v) if v > 0 && v <= u32::MAX as i64 => Ok(v as u32),
            _ => Err(self.err(
                Some(n.line),
                Some(key),
                format!("expected a positive integer, found '{}'", show(n)),
            )),
        }
    }

    fn real(&self, key: &str, n: &Node) -> Result<f64, CalibFileError> {
        n.as_f64().ok_or_else(|| {
            self.err(
                Some(n.line),
                Some(key),
                format!("expected a number, found '{}'", show(n)),
            )
        })
    }

    /// (rows, cols, row-major data) of an `!!opencv-matrix`, a ROS `{rows, cols, data}` mapping
    /// or a plain list (taken as N × 1).
    fn matrix(&self, key: &str, n: &Node) -> Result<(usize, usize, Vec<f64>), CalibFileError> {
        let list = |d: &Node| -> Result<Vec<f64>, CalibFileError> {
            let items = d.as_seq().ok_or_else(|| {
                self.err(
                    Some(d.line),
                    Some(key),
                    format!("'data' must be a list [ … ], found '{}'", show(d)),
                )
            })?;
            items
                .iter()
                .enumerate()
                .map(|(i, x)| {
                    x.as_f64().ok_or_else(|| {
                        self.err(
                            Some(x.line),
                            Some(key),
                            format!("data value {} is not a number: '{}'", i + 1, show(x)),
                        )
                    })
                })
                .collect()
        };
        match &n.value {
            Value::Seq(_) => {
                let d = list(n)?;
                Ok((d.len(), 1, d))
            }
            Value::Map(_) => {
                let dim = |k: &str| -> Result<usize, CalibFileError> {
                    let v = n.get(k).ok_or_else(|| {
                        self.err(Some(n.line), Some(key), format!("matrix lacks '{k}'"))
                    })?;
                    Ok(self.positive_int(&format!("{key}.{k}"), v)? as usize)
                };
                let (rows, cols) = (dim("rows")?, dim("cols")?);
                let d = n
                    .get("data")
                    .ok_or_else(|| self.err(Some(n.line), Some(key), "matrix lacks 'data'"))?;
                let data = list(d)?;
                if data.len() != rows * cols {
                    return Err(self.err(
                        Some(d.line),
                        Some(key),
                        format!(
                            "{rows} × {cols} matrix needs {} values, 'data' has {}",
                            rows * cols,
                            data.len()
                        ),
                    ));
                }
                Ok((rows, cols, data))
            }
            Value::Scalar { .. } => Err(self.err(
                Some(n.line),
                Some(key),
                format!("expected a matrix, found '{}'", show(n)),
            )),
        }
    }
}

fn show(n: &Node) -> String {
    match &n.value {
        Value::Scalar { text, .. } => text.clone(),
        Value::Seq(s) => format!("a list of {}", s.len()),
        Value::Map(_) => "a mapping".into(),
    }
}

/// The camera of a rig's calibration file ([`read_calibration`]), the error as text: the
/// reader the dataset check and capture take.
pub fn read_camera(path: &Path) -> Result<super::CameraModel, String> {
    read_calibration(path)
        .map(|f| f.camera)
        .map_err(|e| e.to_string())
}

/// Reads a calibration: OpenCV FileStorage (YAML, XML, JSON, `.gz`) or ROS `camera_info`
/// YAML (see the module docs).
pub fn read_calibration(path: &Path) -> Result<CalibrationFile, CalibFileError> {
    let cx = Ctx { path };
    let meta =
        std::fs::metadata(path).map_err(|e| cx.err(None, None, format!("cannot read: {e}")))?;
    if !meta.is_file() {
        return Err(cx.err(None, None, "not a file"));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(cx.err(
            None,
            None,
            format!(
                "file is {} bytes, more than the {} bytes accepted for a calibration file",
                meta.len(),
                MAX_FILE_BYTES
            ),
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| cx.err(None, None, format!("cannot read: {e}")))?;
    let bytes = if bytes.starts_with(&[0x1f, 0x8b]) {
        inflate(&bytes).map_err(|m| cx.err(None, None, m))?
    } else {
        bytes
    };
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        cx.err(
            None,
            None,
            format!("not UTF-8 text (invalid byte at offset {at}); calibration files are YAML, XML or JSON text"),
        )
    })?;
    parse_calibration(&text, path)
}

/// A gzip file (`.gz`, as FileStorage writes it) inflated in memory, at most
/// [`MAX_FILE_BYTES`], so that its text passes the same checks as an uncompressed file before
/// OpenCV parses it.
fn inflate(bytes: &[u8]) -> Result<Vec<u8>, String> {
    use std::io::Read as _;
    let mut out = Vec::new();
    flate2::read::MultiGzDecoder::new(bytes)
        .take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut out)
        .map_err(|e| format!("not a valid gzip file: {e}"))?;
    if out.len() as u64 > MAX_FILE_BYTES {
        return Err(format!(
            "compressed file inflates to more than the {MAX_FILE_BYTES} bytes accepted"
        ));
    }
    Ok(out)
}

/// True for OpenCV's own text dialects (read through FileStorage): XML, JSON, or YAML with a
/// `%YAML:1.0` directive or an `!!opencv-matrix` tag.
fn is_opencv_dialect(text: &str) -> bool {
    let t = text.trim_start_matches('\u{feff}').trim_start();
    t.starts_with("<?xml")
        || t.starts_with("<opencv_storage")
        || t.starts_with('{')
        || t.starts_with("%YAML:1.")
        || text.contains("!!opencv-matrix")
}

/// What is wrong with a YAML `!!binary` block, with its line (1-based), or `None`: a character
/// that is not base64 in a `!!binary |` block (the lines after it indented deeper than its key),
/// base64 after a `!!binary` tag not in that block form, or a block whose decoded header (OpenCV's
/// 24-byte element-type string, e.g. `"d"` padded with spaces) holds no valid type. OpenCV 4.6's
/// parser does not end on any of them (a stray `[` in 2000 lines of base64, `data: !!binary
/// gICA…`, or a header of spaces ran for minutes), so they are refused before OpenCV sees them.
fn bad_base64(text: &str) -> Option<(usize, String)> {
    // (line of the `!!binary |` key, its indentation, the base64 collected so far)
    let mut block: Option<(usize, usize, String)> = None;
    for (i, l) in text.lines().enumerate() {
        let t = l.trim_start_matches(' ');
        let ind = l.len() - t.len();
        if let Some((_, key_ind, data)) = block.as_mut() {
            if t.trim().is_empty() {
                continue;
            }
            if ind > *key_ind {
                let t = t.trim_end();
                if let Some(c) = t
                    .chars()
                    .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '+' | '/' | '=')))
                {
                    return Some((i + 1, format!("holds {c:?}, not a base64 character")));
                }
                if data.len() < BASE64_HEADER_CHARS {
                    data.push_str(t);
                }
                continue;
            }
            if let Some(e) = block
                .take()
                .and_then(|(line, _, d)| bad_base64_header(&d, line))
            {
                return Some(e);
            }
        }
        if t.trim_end().ends_with("!!binary |") {
            block = Some((i + 1, ind, String::new()));
        } else if let Some(at) = t.find("!!binary") {
            // Inline base64 after the tag (OpenCV writes only the block form): OpenCV 4.6
            // does not end on it either.
            let c = t[at + "!!binary".len()..]
                .chars()
                .find(|c| !c.is_whitespace())
                .unwrap_or(' ');
            return Some((
                i + 1,
                format!("holds {c:?} after the tag: only the block form '!!binary |' is read"),
            ));
        }
    }
    block.and_then(|(line, _, d)| bad_base64_header(&d, line))
}

/// Base64 characters that encode OpenCV's 24-byte header.
const BASE64_HEADER_CHARS: usize = 32;

/// The header check of [`bad_base64`]: the element-type string (up to the first space or NUL)
/// must be non-empty and made of counts 1–9999 and OpenCV's type letters `ucwsifdhr`.
fn bad_base64_header(data: &str, line: usize) -> Option<(usize, String)> {
    use base64::Engine as _;
    let head = &data[..data.len().min(BASE64_HEADER_CHARS)];
    let Ok(bytes) = base64::engine::general_purpose::STANDARD.decode(head) else {
        // Too short or badly padded: OpenCV refuses these with an error of its own.
        return None;
    };
    let dt: String = bytes
        .iter()
        .take_while(|&&b| b != 0 && !b.is_ascii_whitespace())
        .map(|&b| b as char)
        .collect();
    let mut digits = 0;
    let mut valid = !dt.is_empty();
    for c in dt.chars() {
        if c.is_ascii_digit() {
            digits += 1;
            valid &= digits <= 4;
        } else {
            digits = 0;
            valid &= "ucwsifdhr".contains(c);
        }
    }
    valid &= digits == 0;
    (!valid).then(|| {
        (
            line,
            format!(
                "decodes to the element type {dt:?}: OpenCV needs a type such as \"d\" or \"3f\" \
                 in the first 24 bytes"
            ),
        )
    })
}

/// The line (1-based) where `key` first appears as a key in FileStorage text; 0 if not found.
fn line_of_key(text: &str, key: &str) -> usize {
    for (i, l) in text.lines().enumerate() {
        let t = l.trim_start();
        let hit = t
            .strip_prefix(key)
            .is_some_and(|r| r.trim_start().starts_with(':'))
            || t.starts_with(&format!("<{key}>"))
            || t.starts_with(&format!("<{key} "))
            || t.starts_with(&format!("\"{key}\""));
        if hit {
            return i + 1;
        }
    }
    0
}

/// A FileStorage value as a parser node (so that one interpretation serves both readers);
/// `line` is that of the enclosing top-level key (0 when unknown).
fn fs_to_node(v: &FsValue, text: &str, line: usize) -> Node {
    let scalar = |t: String, quoted: bool| Value::Scalar { text: t, quoted };
    let (tag, value) = match v {
        FsValue::None => (None, scalar(String::new(), false)),
        FsValue::Int(i) => (None, scalar(i.to_string(), false)),
        FsValue::Real(x) => (None, scalar(real_text(*x), false)),
        FsValue::Str(s) => (None, scalar(s.clone(), true)),
        FsValue::Seq(items) => (
            None,
            Value::Seq(items.iter().map(|x| fs_to_node(x, text, line)).collect()),
        ),
        FsValue::Map(entries) => (
            None,
            Value::Map(
                entries
                    .iter()
                    .map(|(k, x)| {
                        let l = if line == 0 && !text.is_empty() {
                            line_of_key(text, k)
                        } else {
                            line
                        };
                        (k.clone(), fs_to_node(x, text, l))
                    })
                    .collect(),
            ),
        ),
        FsValue::Mat { rows, cols, data } => {
            let n = |t: String| Node {
                line,
                tag: None,
                value: scalar(t, false),
            };
            (
                Some("opencv-matrix".to_string()),
                Value::Map(vec![
                    ("rows".into(), n(rows.to_string())),
                    ("cols".into(), n(cols.to_string())),
                    ("dt".into(), n("d".into())),
                    (
                        "data".into(),
                        Node {
                            line,
                            tag: None,
                            value: Value::Seq(data.iter().map(|x| n(real_text(*x))).collect()),
                        },
                    ),
                ]),
            )
        }
    };
    Node { line, tag, value }
}

fn real_text(x: f64) -> String {
    if x.is_nan() {
        ".Nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { ".Inf" } else { "-.Inf" }.into()
    } else {
        format!("{x:?}")
    }
}

/// [`read_calibration`] from text; `path` is only used in error messages.
pub fn parse_calibration(text: &str, path: &Path) -> Result<CalibrationFile, CalibFileError> {
    let cx = Ctx { path };
    if is_opencv_dialect(text) {
        let depth = storage::nesting_depth(text);
        if depth > storage::MAX_NESTING {
            return Err(cx.err(
                None,
                None,
                format!(
                    "nested {depth} levels deep, more than the {} accepted",
                    storage::MAX_NESTING
                ),
            ));
        }
        if let Some((line, what)) = bad_base64(text) {
            return Err(cx.err(
                Some(line),
                None,
                format!("base64 data (a '!!binary' block) {what}"),
            ));
        }
        let root = storage::read_text(text).map_err(|e| {
            let (line, msg) = opencv_parse_error(&e.to_string());
            cx.err(
                line,
                None,
                format!("OpenCV FileStorage cannot read it: {msg}"),
            )
        })?;
        return interpret(&fs_to_node(&root, text, 0), path, FileFormat::OpenCv);
    }
    let root = filestorage::parse(text).map_err(|e| cx.err(Some(e.line), None, e.message))?;
    let format = if root.get("distortion_model").is_some() {
        FileFormat::Ros
    } else {
        FileFormat::OpenCv
    };
    interpret(&root, path, format)
}

/// The line number and message of an OpenCV persistence error. OpenCV 4.6 writes them as
/// "… (-212:Parsing error) parseValue in function '(10): Incorrect indentation'" (the function
/// name and the message exchanged); the "(<line>): <message>" part is looked for anywhere.
fn opencv_parse_error(msg: &str) -> (Option<usize>, String) {
    let b = msg.as_bytes();
    let mut i = 0;
    while let Some(off) = msg[i..].find('(') {
        let open = i + off;
        let digits = msg[open + 1..]
            .bytes()
            .take_while(|c| c.is_ascii_digit())
            .count();
        let close = open + 1 + digits;
        if digits > 0 && msg[close..].starts_with("): ") {
            let rest = &msg[close + 3..];
            let text = rest.split('\'').next().unwrap_or(rest).trim();
            return (msg[open + 1..close].parse().ok(), text.to_string());
        }
        i = open + 1;
        if i >= b.len() {
            break;
        }
    }
    (None, msg.to_string())
}

/// Accepted keys of the camera matrix, the distortion coefficients and the image size (first
/// the name tendon-bench writes, then the alternatives looked for).
const CAMERA_MATRIX_KEYS: &[&str] = &["camera_matrix", "cameraMatrix", "K"];
const DISTORTION_KEYS: &[&str] = &["distortion_coefficients", "dist_coeffs", "distCoeffs", "D"];
const WIDTH_KEYS: &[&str] = &["image_width", "width"];
const HEIGHT_KEYS: &[&str] = &["image_height", "height"];

/// The distortion coefficients as read, with their key and node for error messages.
struct Coefficients<'n> {
    key: &'n str,
    node: &'n Node,
    values: Vec<f64>,
}

/// The calibration in a parsed file's tree: every key checked, errors naming key and line.
fn interpret(
    root: &Node,
    path: &Path,
    format: FileFormat,
) -> Result<CalibrationFile, CalibFileError> {
    let cx = Ctx { path };
    if !matches!(root.value, Value::Map(_)) {
        return Err(cx.err(
            Some(root.line),
            None,
            "expected a mapping of keys at the top level",
        ));
    }
    let k = cx.camera_matrix(root)?;
    let d = cx.coefficients(root)?;
    let lens = cx.lens_model(root, &d)?;
    let distortion = cx.distortion(lens, &d)?;
    let (width_px, height_px) = cx.image_size(root)?;
    let camera = CameraModel {
        fx_px: k[0],
        fy_px: k[4],
        cx_px: k[2],
        cy_px: k[5],
        skew_px: k[1],
        distortion,
        width_px,
        height_px,
    };
    let warnings = plausibility(&camera).map_err(|m| cx.at(&d, m))?;
    let opt_real = |key: &str| root.get(key).map(|n| cx.real(key, n)).transpose();
    let opt_list = |key: &str| -> Result<Vec<f64>, CalibFileError> {
        root.get(key)
            .map(|n| cx.matrix(key, n).map(|(_, _, d)| d))
            .transpose()
            .map(Option::unwrap_or_default)
    };
    let board = cx.board(root)?;
    let flags = cx.flags(root)?;
    let extrinsics = cx.extrinsics(root)?;
    let view_names = cx.view_names(root)?;
    Ok(CalibrationFile {
        camera,
        rms_px: opt_real("avg_reprojection_error")?,
        board,
        square_size: opt_real("square_size")?,
        flags,
        per_view_rms_px: opt_list("per_view_reprojection_errors")?,
        view_names,
        extrinsics,
        std_intrinsics: opt_list("std_dev_intrinsics")?,
        format,
        camera_name: root
            .get("camera_name")
            .and_then(|n| n.as_str())
            .map(String::from),
        pattern: root
            .get("pattern")
            .and_then(|n| n.as_str())
            .map(String::from),
        warnings,
    })
}

impl Ctx<'_> {
    /// An error at the distortion coefficients' key and line.
    fn at(&self, d: &Coefficients, message: impl Into<String>) -> CalibFileError {
        self.err(Some(d.node.line), Some(d.key), message)
    }

    /// The camera matrix, row-major: a 3 × 3 `[fx skew cx; 0 fy cy; 0 0 1]` of finite values
    /// with positive focal lengths.
    fn camera_matrix(&self, root: &Node) -> Result<Vec<f64>, CalibFileError> {
        let (kk, kn) = self.required(root, CAMERA_MATRIX_KEYS)?;
        let (r, c, k) = self.matrix(kk, kn)?;
        if (r, c) != (3, 3) {
            return Err(self.err(
                Some(kn.line),
                Some(kk),
                format!("expected a 3 × 3 matrix, found {r} × {c}"),
            ));
        }
        if k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
            return Err(self.err(
                Some(kn.line),
                Some(kk),
                format!(
                    "not a camera matrix: last rows must be [0 fy cy; 0 0 1], found {:?}",
                    &k[3..]
                ),
            ));
        }
        const K_NAMES: [&str; 9] = ["fx", "skew", "cx", "0", "fy", "cy", "0", "0", "1"];
        if let Some(i) = k.iter().position(|v| !v.is_finite()) {
            return Err(self.err(
                Some(kn.line),
                Some(kk),
                format!(
                    "element ({}, {}) ({}) is {}: every value must be finite",
                    i / 3 + 1,
                    i % 3 + 1,
                    K_NAMES[i],
                    k[i]
                ),
            ));
        }
        if !(k[0] > 0.0 && k[4] > 0.0) {
            return Err(self.err(
                Some(kn.line),
                Some(kk),
                format!(
                    "focal lengths must be finite and > 0, found fx = {}, fy = {}",
                    k[0], k[4]
                ),
            ));
        }
        Ok(k)
    }

    /// The distortion coefficients: a 1 × N or N × 1 matrix of finite values.
    fn coefficients<'n>(&self, root: &'n Node) -> Result<Coefficients<'n>, CalibFileError> {
        let (dk, dn) = self.required(root, DISTORTION_KEYS)?;
        let (r, c, d) = self.matrix(dk, dn)?;
        if r != 1 && c != 1 {
            return Err(self.err(
                Some(dn.line),
                Some(dk),
                format!("expected 1 × N or N × 1, found {r} × {c}"),
            ));
        }
        if let Some(i) = d.iter().position(|v| !v.is_finite()) {
            return Err(self.err(
                Some(dn.line),
                Some(dk),
                format!(
                    "coefficient {} is {}: every coefficient must be finite",
                    i + 1,
                    d[i]
                ),
            ));
        }
        Ok(Coefficients {
            key: dk,
            node: dn,
            values: d,
        })
    }

    /// The lens model: ROS `distortion_model` (with its coefficient count checked), or OpenCV's
    /// sample's `fisheye_model`.
    fn lens_model(&self, root: &Node, d: &Coefficients) -> Result<LensModel, CalibFileError> {
        let mut lens = LensModel::RadialTangential;
        if let Some(m) = root.get("distortion_model") {
            let name = m.as_str().unwrap_or_default().trim().to_string();
            lens = match name.as_str() {
                "plumb_bob" | "rational_polynomial" => LensModel::RadialTangential,
                "equidistant" | "fisheye" => LensModel::Fisheye,
                other => {
                    return Err(self.err(
                        Some(m.line),
                        Some("distortion_model"),
                        format!("unknown or unsupported distortion model '{other}' (supported: plumb_bob, rational_polynomial, equidistant)"),
                    ))
                }
            };
            let n = d.values.len();
            let n_ok = match name.as_str() {
                "plumb_bob" => matches!(n, 4 | 5),
                "rational_polynomial" => n == 8,
                _ => n == 4,
            };
            if !n_ok {
                return Err(self.at(
                    d,
                    format!(
                        "distortion_model '{name}' takes {} coefficients, found {}",
                        match name.as_str() {
                            "plumb_bob" => "5",
                            "rational_polynomial" => "8",
                            _ => "4",
                        },
                        n
                    ),
                ));
            }
        }
        if let Some(m) = root.get("fisheye_model") {
            match m.as_i64() {
                Some(0) => {}
                Some(1) => lens = LensModel::Fisheye,
                _ => {
                    return Err(self.err(
                        Some(m.line),
                        Some("fisheye_model"),
                        format!("expected 0 or 1, found '{}'", show(m)),
                    ))
                }
            }
        }
        Ok(lens)
    }

    /// The distortion of `lens` from the coefficients (4 for fisheye; 4, 5 or 8 otherwise).
    fn distortion(&self, lens: LensModel, d: &Coefficients) -> Result<Distortion, CalibFileError> {
        let v = &d.values;
        if lens == LensModel::Fisheye {
            if v.len() != 4 {
                return Err(self.at(
                    d,
                    format!(
                        "the fisheye model takes 4 coefficients (k1 k2 k3 k4), found {}",
                        v.len()
                    ),
                ));
            }
            Ok(Distortion::fisheye([v[0], v[1], v[2], v[3]]))
        } else {
            Distortion::from_opencv(v).ok_or_else(|| {
                self.at(d, format!("expected 4, 5 or 8 coefficients, found {} (thin-prism/tilted models are not supported)", v.len()))
            })
        }
    }

    /// The image size (px): positive, at most 100000 each way.
    fn image_size(&self, root: &Node) -> Result<(u32, u32), CalibFileError> {
        let (wk, wn) = self.required(root, WIDTH_KEYS)?;
        let (hk, hn) = self.required(root, HEIGHT_KEYS)?;
        let (width_px, height_px) = (self.positive_int(wk, wn)?, self.positive_int(hk, hn)?);
        if width_px > 100_000 || height_px > 100_000 {
            return Err(self.err(
                Some(wn.line),
                Some(wk),
                format!("image size {width_px}×{height_px} px is beyond the 100000 px accepted"),
            ));
        }
        Ok((width_px, height_px))
    }

    /// The optional board size (`board_width`, `board_height`: inner corners).
    fn board(&self, root: &Node) -> Result<Option<(u32, u32)>, CalibFileError> {
        Ok(match (root.get("board_width"), root.get("board_height")) {
            (Some(w), Some(h)) => Some((
                self.positive_int("board_width", w)?,
                self.positive_int("board_height", h)?,
            )),
            _ => None,
        })
    }

    /// The optional OpenCV flag word (`flags`).
    fn flags(&self, root: &Node) -> Result<Option<i32>, CalibFileError> {
        Ok(match root.get("flags") {
            Some(n) => Some(
                n.as_i64()
                    .and_then(|v| i32::try_from(v).ok())
                    .ok_or_else(|| {
                        self.err(
                            Some(n.line),
                            Some("flags"),
                            format!("expected an integer, found '{}'", show(n)),
                        )
                    })?,
            ),
            None => None,
        })
    }

    /// The optional per-view extrinsics (`extrinsic_parameters`, N × 6).
    fn extrinsics(&self, root: &Node) -> Result<Vec<[f64; 6]>, CalibFileError> {
        Ok(match root.get("extrinsic_parameters") {
            Some(n) => {
                let (r, c, d) = self.matrix("extrinsic_parameters", n)?;
                if c != 6 {
                    return Err(self.err(
                        Some(n.line),
                        Some("extrinsic_parameters"),
                        format!("expected N × 6, found {r} × {c}"),
                    ));
                }
                d.chunks_exact(6)
                    .map(|x| [x[0], x[1], x[2], x[3], x[4], x[5]])
                    .collect()
            }
            None => Vec::new(),
        })
    }

    /// The optional view names (`view_names`).
    fn view_names(&self, root: &Node) -> Result<Vec<String>, CalibFileError> {
        Ok(match root.get("view_names") {
            Some(n) => n
                .as_seq()
                .ok_or_else(|| {
                    self.err(Some(n.line), Some("view_names"), "expected a list of names")
                })?
                .iter()
                .map(|x| x.as_str().unwrap_or_default().to_string())
                .collect(),
            None => Vec::new(),
        })
    }
}

/// Checks that the distortion is a lens (see the module docs): `Err` for an absurd model,
/// warnings for one that folds inside the image.
fn plausibility(c: &CameraModel) -> Result<Vec<String>, String> {
    let mut warnings = Vec::new();
    let (w, h) = (c.width_px as f64 - 1.0, c.height_px as f64 - 1.0);
    // A lens's optical axis meets the sensor inside the image; a principal point outside it is
    // a typing error or a matrix of another image size (calibrations put it within a few
    // percent of the centre).
    if !(0.0..=w).contains(&c.cx_px) || !(0.0..=h).contains(&c.cy_px) {
        warnings.push(format!(
            "the principal point ({:.1}, {:.1}) px lies outside the {}×{} px image: a typing error, or a camera matrix of another image size?",
            c.cx_px, c.cy_px, c.width_px, c.height_px
        ));
    }
    let mut border = Vec::new();
    for i in 0..=8 {
        let t = i as f64 / 8.0;
        border.extend([
            Point2::new(t * w, 0.0),
            Point2::new(t * w, h),
            Point2::new(0.0, t * h),
            Point2::new(w, t * h),
        ]);
    }
    let mut folds = None;
    for p in &border {
        let pin = c.pixel_to_distorted_normalized(*p);
        match c.pixel_to_normalized(*p) {
            Some(n) => {
                if c.distortion.is_fisheye() {
                    continue;
                }
                let (rd, ru) = (pin.norm(), n.norm());
                if rd > 1e-3 {
                    let f = ru / rd;
                    if !(0.1..=10.0).contains(&f) {
                        return Err(format!(
                            "implausible distortion: pixel ({:.0}, {:.0}) maps to a ray {:.2}° off the axis, where the pinhole part alone puts it at {:.2}° (factor {f:.3}; a lens stays within 0.1–10). Coefficients {:?}",
                            p.x,
                            p.y,
                            ru.atan().to_degrees(),
                            rd.atan().to_degrees(),
                            c.distortion.to_opencv()
                        ));
                    }
                }
            }
            None => {
                folds.get_or_insert(*p);
            }
        }
    }
    if let Some(p) = folds {
        warnings.push(format!(
            "the distortion model cannot be inverted at pixel ({:.0}, {:.0}) of the image border (it folds back inside the image): points there cannot be undistorted; coefficients {:?}",
            p.x,
            p.y,
            c.distortion.to_opencv()
        ));
    }
    Ok(warnings)
}

fn k_row_major(c: &CameraModel) -> [f64; 9] {
    [
        c.fx_px, c.skew_px, c.cx_px, 0.0, c.fy_px, c.cy_px, 0.0, 0.0, 1.0,
    ]
}

/// The top-level entries of a calibration's FileStorage document (see the module docs).
pub fn opencv_document(f: &CalibrationFile) -> Vec<(String, FsValue)> {
    let c = &f.camera;
    let mut e: Vec<(String, FsValue)> = Vec::new();
    let mut put = |k: &str, v: FsValue| e.push((k.to_string(), v));
    put(
        "tool",
        FsValue::Str(concat!("tendon-bench ", env!("CARGO_PKG_VERSION")).into()),
    );
    put("image_width", FsValue::Int(c.width_px as i64));
    put("image_height", FsValue::Int(c.height_px as i64));
    if let Some(p) = &f.pattern {
        put("pattern", FsValue::Str(p.clone()));
    }
    if let Some((bw, bh)) = f.board {
        put("board_width", FsValue::Int(bw as i64));
        put("board_height", FsValue::Int(bh as i64));
    }
    if let Some(sq) = f.square_size {
        put("square_size", FsValue::Real(sq));
    }
    if let Some(fl) = f.flags {
        put("flags", FsValue::Int(fl as i64));
    }
    put(
        "fisheye_model",
        FsValue::Int(c.distortion.is_fisheye() as i64),
    );
    if !f.per_view_rms_px.is_empty() {
        put("nr_of_frames", FsValue::Int(f.per_view_rms_px.len() as i64));
    }
    put(
        "camera_matrix",
        FsValue::Mat {
            rows: 3,
            cols: 3,
            data: k_row_major(c).to_vec(),
        },
    );
    let d = c.distortion.to_opencv();
    put(
        "distortion_coefficients",
        FsValue::Mat {
            rows: d.len(),
            cols: 1,
            data: d,
        },
    );
    if let Some(r) = f.rms_px {
        put("avg_reprojection_error", FsValue::Real(r));
    }
    if !f.per_view_rms_px.is_empty() {
        put(
            "per_view_reprojection_errors",
            FsValue::Mat {
                rows: f.per_view_rms_px.len(),
                cols: 1,
                data: f.per_view_rms_px.clone(),
            },
        );
    }
    if !f.extrinsics.is_empty() {
        put(
            "extrinsic_parameters",
            FsValue::Mat {
                rows: f.extrinsics.len(),
                cols: 6,
                data: f.extrinsics.iter().flatten().copied().collect(),
            },
        );
    }
    if !f.view_names.is_empty() {
        put(
            "view_names",
            FsValue::Seq(f.view_names.iter().cloned().map(FsValue::Str).collect()),
        );
    }
    if !f.std_intrinsics.is_empty() {
        put(
            "std_dev_intrinsics",
            FsValue::Mat {
                rows: f.std_intrinsics.len(),
                cols: 1,
                data: f.std_intrinsics.clone(),
            },
        );
    }
    if let Some(n) = &f.camera_name {
        put("camera_name", FsValue::Str(n.clone()));
    }
    e
}

/// The file bytes of a calibration for `path`, in the format its extension names (`.yml`,
/// `.yaml`, `.xml`, `.json`, each optionally `.gz`), written by OpenCV's FileStorage. Any other
/// extension is refused, naming it.
pub fn to_opencv_bytes(f: &CalibrationFile, path: &Path) -> Result<Vec<u8>, CalibFileError> {
    let cx = Ctx { path };
    let Some((format, gz)) = StorageFormat::from_path(path) else {
        return Err(cx.err(
            None,
            None,
            format!(
                "cannot write a calibration as '{}': OpenCV's FileStorage writes .yml, .yaml, .xml and .json files (each optionally .gz)",
                path.extension().map_or(String::new(), |e| format!(".{}", e.to_string_lossy()))
            ),
        ));
    };
    storage::write_document(&opencv_document(f), format, gz)
        .map_err(|e| cx.err(None, None, e.to_string()))
}

/// The OpenCV FileStorage YAML text of a calibration (see the module docs for the keys),
/// written by OpenCV's FileStorage (by the hand writer of [`super::filestorage`] should OpenCV
/// fail, which it does not for these values).
pub fn to_opencv_yaml(f: &CalibrationFile) -> String {
    match storage::write_document(&opencv_document(f), StorageFormat::Yaml, false)
        .ok()
        .and_then(|b| String::from_utf8(b).ok())
    {
        Some(t) => t,
        None => to_opencv_yaml_by_hand(f),
    }
}

fn to_opencv_yaml_by_hand(f: &CalibrationFile) -> String {
    let c = &f.camera;
    let mut w = Writer::new();
    w.string("tool", concat!("tendon-bench ", env!("CARGO_PKG_VERSION")));
    w.int("image_width", c.width_px as i64)
        .int("image_height", c.height_px as i64);
    if let Some(p) = &f.pattern {
        w.string("pattern", p);
    }
    if let Some((bw, bh)) = f.board {
        w.int("board_width", bw as i64)
            .int("board_height", bh as i64);
    }
    if let Some(s) = f.square_size {
        w.real("square_size", s);
    }
    if let Some(fl) = f.flags {
        w.int("flags", fl as i64);
    }
    w.int("fisheye_model", c.distortion.is_fisheye() as i64);
    if !f.per_view_rms_px.is_empty() {
        w.int("nr_of_frames", f.per_view_rms_px.len() as i64);
    }
    w.matrix("camera_matrix", 3, 3, &k_row_major(c));
    let d = c.distortion.to_opencv();
    w.matrix("distortion_coefficients", d.len(), 1, &d);
    if let Some(r) = f.rms_px {
        w.real("avg_reprojection_error", r);
    }
    if !f.per_view_rms_px.is_empty() {
        w.matrix(
            "per_view_reprojection_errors",
            f.per_view_rms_px.len(),
            1,
            &f.per_view_rms_px,
        );
    }
    if !f.extrinsics.is_empty() {
        let flat: Vec<f64> = f.extrinsics.iter().flatten().copied().collect();
        w.matrix("extrinsic_parameters", f.extrinsics.len(), 6, &flat);
    }
    if !f.view_names.is_empty() {
        w.strings("view_names", &f.view_names);
    }
    if !f.std_intrinsics.is_empty() {
        w.matrix(
            "std_dev_intrinsics",
            f.std_intrinsics.len(),
            1,
            &f.std_intrinsics,
        );
    }
    if let Some(n) = &f.camera_name {
        w.string("camera_name", n);
    }
    w.finish()
}

/// ROS's calibrator's alpha for the projection matrix P (0: only valid pixels).
pub const ROS_P_ALPHA: f64 = 0.0;

/// ROS `camera_info` YAML (camera_calibration_parsers' layout). Monocular: the rectification
/// is the identity and the projection matrix P = [K' | 0] with K' from
/// `getOptimalNewCameraMatrix(K, D, size, alpha = 0)` — as ROS's `camera_calibration`
/// calibrator writes it (its default alpha 0: the undistorted image holds only valid pixels);
/// for the fisheye model `fisheye::estimateNewCameraMatrixForUndistortRectify(balance = 0)`, as
/// ROS does. The distortion model is `plumb_bob` (5 coefficients), `rational_polynomial` (8) or
/// `equidistant` (fisheye, 4).
pub fn to_ros_yaml(c: &CameraModel, camera_name: &str) -> Result<String, crate::cv::CvError> {
    let list = |d: &[f64]| filestorage::format_list("  data: [", d, "]");
    let d = c.distortion.to_opencv();
    let model = c.distortion.model.ros_name(d.len() == 8);
    let k = k_row_major(c);
    let n = crate::cv::optimal_new_camera_matrix(c, ROS_P_ALPHA)?;
    let p = [
        n[(0, 0)],
        n[(0, 1)],
        n[(0, 2)],
        0.0,
        n[(1, 0)],
        n[(1, 1)],
        n[(1, 2)],
        0.0,
        0.0,
        0.0,
        1.0,
        0.0,
    ];
    Ok(format!(
        "image_width: {}\nimage_height: {}\ncamera_name: {}\ncamera_matrix:\n  rows: 3\n  cols: 3\n{}\n\
distortion_model: {model}\ndistortion_coefficients:\n  rows: 1\n  cols: {}\n{}\n\
rectification_matrix:\n  rows: 3\n  cols: 3\n{}\nprojection_matrix:\n  rows: 3\n  cols: 4\n{}\n",
        c.width_px,
        c.height_px,
        ros_name(camera_name),
        list(&k),
        d.len(),
        list(&d),
        list(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
        list(&p),
    ))
}

/// A camera name as a YAML plain scalar (quoted when it holds anything else).
fn ros_name(n: &str) -> String {
    if !n.is_empty()
        && n.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '/' || c == '.')
    {
        n.to_string()
    } else {
        format!("\"{}\"", n.replace('\\', "\\\\").replace('"', "\\\""))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> CameraModel {
        CameraModel {
            fx_px: 532.81,
            fy_px: 532.93,
            cx_px: 342.5,
            cy_px: 233.89,
            skew_px: 0.0,
            distortion: Distortion {
                k1: -0.28,
                k2: 0.029,
                p1: 0.0012,
                p2: -0.00014,
                k3: 0.155,
                ..Default::default()
            },
            width_px: 640,
            height_px: 480,
        }
    }

    /// A principal point outside the image is read with a warning that says so (cx = 5000 for a
    /// 640 px wide image was undistorted without a word); the file's own stays silent.
    #[test]
    fn a_principal_point_outside_the_image_is_warned_about() {
        let p = Path::new("c.yml");
        let good = to_opencv_yaml(&CalibrationFile::from_camera(cam()));
        assert!(parse_calibration(&good, p).unwrap().warnings.is_empty());
        let far = to_opencv_yaml(&CalibrationFile::from_camera(CameraModel {
            cx_px: 5000.0,
            ..cam()
        }));
        let w = parse_calibration(&far, p).unwrap().warnings;
        assert!(
            w.iter().any(|w| w
                .contains("principal point (5000.0, 233.9) px lies outside the 640×480 px image")),
            "{w:?}"
        );
    }

    /// A gzip file that inflates beyond the size limit is refused without inflating it all (a
    /// 1 KB bomb that states a small size in its trailer included).
    #[test]
    fn a_gzip_bomb_is_refused() {
        use std::io::Write as _;
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        gz.write_all(&vec![b' '; 64 << 20]).unwrap();
        let mut bomb = gz.finish().unwrap();
        let n = bomb.len();
        bomb[n - 4..].copy_from_slice(&100u32.to_le_bytes());
        let e = inflate(&bomb).unwrap_err();
        assert!(e.contains("more than the 1048576 bytes"), "{e}");
        assert!(inflate(&bomb[..n / 2]).is_err(), "a truncated stream");
    }

    /// OpenCV 4.6 loops for ever on a `!!binary` block whose header decodes to no element type
    /// (here 24 spaces, then data): refused before OpenCV, naming the block's line.
    #[test]
    fn a_base64_header_without_a_type_is_refused_with_its_line() {
        use base64::Engine as _;
        let good = include_str!("../../tests/calib_fixtures/opencv-files/left-base64.yml");
        let p = Path::new("left.yml");
        parse_calibration(good, p).expect("the fixture reads");
        let mut header = vec![b' '; 24];
        header.extend_from_slice(&[0u8; 72]);
        let blank = base64::engine::general_purpose::STANDARD.encode(&header);
        let mut lines: Vec<String> = good.lines().map(str::to_owned).collect();
        let at = lines.iter().position(|l| l.contains("!!binary |")).unwrap();
        lines[at + 1] = format!("      {}", &blank[..64]);
        lines[at + 2] = format!("      {}", &blank[64..]);
        let e = parse_calibration(&lines.join("\n"), p)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&format!("left.yml: line {}:", at + 1)), "{e}");
        assert!(e.contains("element type \"\""), "{e}");
        for (head, ok) in [
            ("1d", true),
            ("3f", true),
            ("d2", false),
            ("x", false),
            ("12345d", false),
        ] {
            let mut h = head.as_bytes().to_vec();
            h.resize(24, b' ');
            let enc = base64::engine::general_purpose::STANDARD.encode(&h);
            assert_eq!(bad_base64_header(&enc, 7).is_none(), ok, "{head}");
        }
    }

    #[test]
    fn opencv_and_ros_files_round_trip() {
        let f = CalibrationFile {
            rms_px: Some(0.196),
            board: Some((9, 6)),
            square_size: Some(25.0),
            flags: Some(0),
            per_view_rms_px: vec![0.1, 0.2, 0.3],
            view_names: vec!["a.jpg".into(), "b.jpg".into(), "c.jpg".into()],
            extrinsics: vec![[0.1, 0.2, 0.3, 1.0, 2.0, 300.0]; 3],
            std_intrinsics: vec![0.6; 18],
            ..CalibrationFile::from_camera(cam())
        };
        let back = parse_calibration(&to_opencv_yaml(&f), Path::new("x.yml")).unwrap();
        assert_eq!(back, f);
        let ros =
            parse_calibration(&to_ros_yaml(&cam(), "bench").unwrap(), Path::new("x.yaml")).unwrap();
        assert_eq!(ros.camera, cam());
        assert_eq!(ros.format, FileFormat::Ros);
        assert_eq!(ros.camera_name.as_deref(), Some("bench"));
        let mut rational = cam();
        rational.distortion.k4 = 0.01;
        assert!(to_ros_yaml(&rational, "c")
            .unwrap()
            .contains("rational_polynomial"));
        assert_eq!(
            parse_calibration(&to_ros_yaml(&rational, "c").unwrap(), Path::new("r"))
                .unwrap()
                .camera,
            rational
        );
        let mut fish = cam();
        fish.distortion = Distortion::fisheye([0.06, -0.01, 0.005, -0.001]);
        let t = to_ros_yaml(&fish, "f").unwrap();
        assert!(t.contains("distortion_model: equidistant"), "{t}");
        assert_eq!(parse_calibration(&t, Path::new("f")).unwrap().camera, fish);
        let back = parse_calibration(
            &to_opencv_yaml(&CalibrationFile::from_camera(fish)),
            Path::new("f.yml"),
        )
        .unwrap();
        assert_eq!(back.camera, fish);
    }

    #[test]
    fn accepts_sample_spellings_and_shapes() {
        let t = concat!(
            "%YAML:1.0\nimage_Width: 640\nimage_Height: 480\nCamera_Matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n",
            "   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\nDistortion_Coefficients: !!opencv-matrix\n",
            "   rows: 1\n   cols: 4\n   dt: d\n   data: [ -0.1, 0.01, 0., 0. ]\n"
        );
        let f = parse_calibration(t, Path::new("s.yml")).unwrap();
        assert_eq!(f.camera.distortion.k1, -0.1);
        assert_eq!(f.camera.width_px, 640);
    }

    /// Each malformed file names the line and key at fault.
    #[test]
    fn malformed_files_name_key_and_line() {
        let good = to_opencv_yaml(&CalibrationFile::from_camera(cam()));
        let cases: Vec<(String, &str)> = vec![
            (
                good.replace("   rows: 3\n   cols: 3", "   rows: 3\n   cols: 2"),
                "key 'camera_matrix': 3 × 2 matrix needs 6 values",
            ),
            (
                good.replace("image_width: 640", "image_width: -640"),
                "key 'image_width': expected a positive integer, found '-640'",
            ),
            (
                good.replace("image_height: 480\n", ""),
                "key 'image_height': missing",
            ),
            (
                good.replace("distortion_coefficients", "distortion"),
                "key 'distortion_coefficients': missing",
            ),
            (
                good.replace("   rows: 5\n   cols: 1", "   rows: 6\n   cols: 1")
                    .replace("1.5500000000000000e-01 ]", "1.5500000000000000e-01, 0. ]"),
                "expected 4, 5 or 8 coefficients, found 6",
            ),
            (
                good.replace("5.3280999999999995e+02", "abc"),
                "line 7: key 'camera_matrix': data value 1 is not a number: 'abc'",
            ),
            (
                good.replace("   dt: d\n", "  dt: d\n"),
                "line 10: OpenCV FileStorage cannot read it: Incorrect indentation",
            ),
            (
                good.replace("data: [ 5.3", "data: [ [5.3"),
                "line 13: OpenCV FileStorage cannot read it",
            ),
        ];
        for (text, needle) in cases {
            let e = match parse_calibration(&text, Path::new("bad.yml")) {
                Ok(_) => panic!("accepted a file that should fail with '{needle}':\n{text}"),
                Err(e) => e.to_string(),
            };
            assert!(e.starts_with("bad.yml"), "{e}");
            assert!(e.contains(needle), "'{e}' lacks '{needle}'\n{text}");
        }
    }
}
