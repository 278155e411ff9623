//! Calibration files: OpenCV FileStorage YAML (read and write) and ROS `camera_info` YAML
//! (read and write), on top of [`super::filestorage`].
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
use super::{CameraModel, Distortion};
use std::fmt;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Which convention a file follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileFormat {
    OpenCv,
    Ros,
}

/// A camera calibration as stored in a file.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationFile {
    pub camera: CameraModel,
    pub rms_px: Option<f64>,
    /// Inner corners (cols, rows).
    pub board: Option<(u32, u32)>,
    /// Square side in the file's unit (mm in tendon-bench's files; OpenCV's samples often use m).
    pub square_size: Option<f64>,
    /// OpenCV `CALIB_*` flag word.
    pub flags: Option<i32>,
    pub per_view_rms_px: Vec<f64>,
    pub view_names: Vec<String>,
    /// Per view: rvec (rad) then tvec.
    pub extrinsics: Vec<[f64; 6]>,
    pub std_intrinsics: Vec<f64>,
    pub format: FileFormat,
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
            ..CalibrationFile::from_camera(cal.camera.clone())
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
        }
    }
}

/// A calibration file that cannot be read; names the file, and the line and key when known.
#[derive(Debug, Error, Clone, PartialEq)]
pub struct CalibFileError {
    pub path: PathBuf,
    pub line: Option<usize>,
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for CalibFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(l) = self.line {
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

/// Reads an OpenCV FileStorage YAML or ROS `camera_info` YAML calibration.
pub fn read_calibration(path: &Path) -> Result<CalibrationFile, CalibFileError> {
    let cx = Ctx { path };
    let text = std::fs::read_to_string(path)
        .map_err(|e| cx.err(None, None, format!("cannot read: {e}")))?;
    parse_calibration(&text, path)
}

/// [`read_calibration`] from text; `path` is only used in error messages.
pub fn parse_calibration(text: &str, path: &Path) -> Result<CalibrationFile, CalibFileError> {
    let cx = Ctx { path };
    let root = filestorage::parse(text).map_err(|e| cx.err(Some(e.line), None, e.message))?;
    if !matches!(root.value, Value::Map(_)) {
        return Err(cx.err(
            Some(root.line),
            None,
            "expected a mapping of keys at the top level",
        ));
    }
    let (kk, kn) = cx.required(&root, &["camera_matrix", "cameraMatrix", "K"])?;
    let (r, c, k) = cx.matrix(kk, kn)?;
    if (r, c) != (3, 3) {
        return Err(cx.err(
            Some(kn.line),
            Some(kk),
            format!("expected a 3 × 3 matrix, found {r} × {c}"),
        ));
    }
    if k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
        return Err(cx.err(
            Some(kn.line),
            Some(kk),
            format!(
                "not a camera matrix: last rows must be [0 fy cy; 0 0 1], found {:?}",
                &k[3..]
            ),
        ));
    }
    if !(k[0] > 0.0 && k[4] > 0.0 && k.iter().all(|v| v.is_finite())) {
        return Err(cx.err(
            Some(kn.line),
            Some(kk),
            format!(
                "focal lengths must be finite and > 0, found fx = {}, fy = {}",
                k[0], k[4]
            ),
        ));
    }
    let (dk, dn) = cx.required(
        &root,
        &["distortion_coefficients", "dist_coeffs", "distCoeffs", "D"],
    )?;
    let (r, c, d) = cx.matrix(dk, dn)?;
    if r != 1 && c != 1 {
        return Err(cx.err(
            Some(dn.line),
            Some(dk),
            format!("expected 1 × N or N × 1, found {r} × {c}"),
        ));
    }
    let distortion = Distortion::from_opencv(&d).ok_or_else(|| {
        cx.err(Some(dn.line), Some(dk), format!("expected 4, 5 or 8 coefficients, found {} (thin-prism/tilted models are not supported)", d.len()))
    })?;
    if d.iter().any(|v| !v.is_finite()) {
        return Err(cx.err(
            Some(dn.line),
            Some(dk),
            format!("coefficients must be finite, found {d:?}"),
        ));
    }
    let (wk, wn) = cx.required(&root, &["image_width", "width"])?;
    let (hk, hn) = cx.required(&root, &["image_height", "height"])?;
    let camera = CameraModel {
        fx_px: k[0],
        fy_px: k[4],
        cx_px: k[2],
        cy_px: k[5],
        skew_px: k[1],
        distortion,
        width_px: cx.positive_int(wk, wn)?,
        height_px: cx.positive_int(hk, hn)?,
    };
    let opt_real = |key: &str| root.get(key).map(|n| cx.real(key, n)).transpose();
    let opt_list = |key: &str| -> Result<Vec<f64>, CalibFileError> {
        root.get(key)
            .map(|n| cx.matrix(key, n).map(|(_, _, d)| d))
            .transpose()
            .map(Option::unwrap_or_default)
    };
    let board = match (root.get("board_width"), root.get("board_height")) {
        (Some(w), Some(h)) => Some((
            cx.positive_int("board_width", w)?,
            cx.positive_int("board_height", h)?,
        )),
        _ => None,
    };
    let flags = match root.get("flags") {
        Some(n) => Some(
            n.as_i64()
                .and_then(|v| i32::try_from(v).ok())
                .ok_or_else(|| {
                    cx.err(
                        Some(n.line),
                        Some("flags"),
                        format!("expected an integer, found '{}'", show(n)),
                    )
                })?,
        ),
        None => None,
    };
    let extrinsics = match root.get("extrinsic_parameters") {
        Some(n) => {
            let (r, c, d) = cx.matrix("extrinsic_parameters", n)?;
            if c != 6 {
                return Err(cx.err(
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
    };
    let view_names = match root.get("view_names") {
        Some(n) => n
            .as_seq()
            .ok_or_else(|| cx.err(Some(n.line), Some("view_names"), "expected a list of names"))?
            .iter()
            .map(|x| x.as_str().unwrap_or_default().to_string())
            .collect(),
        None => Vec::new(),
    };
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
        format: if root.get("distortion_model").is_some() {
            FileFormat::Ros
        } else {
            FileFormat::OpenCv
        },
    })
}

fn k_row_major(c: &CameraModel) -> [f64; 9] {
    [
        c.fx_px, c.skew_px, c.cx_px, 0.0, c.fy_px, c.cy_px, 0.0, 0.0, 1.0,
    ]
}

/// The OpenCV FileStorage YAML text of a calibration (see the module docs for the keys).
pub fn to_opencv_yaml(f: &CalibrationFile) -> String {
    let c = &f.camera;
    let mut w = Writer::new();
    w.string("tool", concat!("tendon-bench ", env!("CARGO_PKG_VERSION")));
    w.int("image_width", c.width_px as i64)
        .int("image_height", c.height_px as i64);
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
    w.finish()
}

/// ROS `camera_info` YAML (camera_calibration_parsers' layout). Monocular: the rectification
/// is the identity and the projection matrix is [K | 0] (rectified image = undistorted image
/// with the same K). The distortion model is `plumb_bob` (5 coefficients) or
/// `rational_polynomial` (8).
pub fn to_ros_yaml(c: &CameraModel, camera_name: &str) -> String {
    let list = |d: &[f64]| filestorage::format_list("  data: [", d, "]");
    let d = c.distortion.to_opencv();
    let model = if d.len() == 8 {
        "rational_polynomial"
    } else {
        "plumb_bob"
    };
    let k = k_row_major(c);
    let p = [
        k[0], k[1], k[2], 0.0, 0.0, k[4], k[5], 0.0, 0.0, 0.0, 1.0, 0.0,
    ];
    format!(
        "image_width: {}\nimage_height: {}\ncamera_name: {}\ncamera_matrix:\n  rows: 3\n  cols: 3\n{}\n\
distortion_model: {model}\ndistortion_coefficients:\n  rows: 1\n  cols: {}\n{}\n\
rectification_matrix:\n  rows: 3\n  cols: 3\n{}\nprojection_matrix:\n  rows: 3\n  cols: 4\n{}\n",
        c.width_px,
        c.height_px,
        camera_name,
        list(&k),
        d.len(),
        list(&d),
        list(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
        list(&p),
    )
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
        let ros = parse_calibration(&to_ros_yaml(&cam(), "bench"), Path::new("x.yaml")).unwrap();
        assert_eq!(ros.camera, cam());
        assert_eq!(ros.format, FileFormat::Ros);
        let mut rational = cam();
        rational.distortion.k4 = 0.01;
        assert!(to_ros_yaml(&rational, "c").contains("rational_polynomial"));
        assert_eq!(
            parse_calibration(&to_ros_yaml(&rational, "c"), Path::new("r"))
                .unwrap()
                .camera,
            rational
        );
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
                "line 10: key 'camera_matrix': data value 1 is not a number: 'abc'",
            ),
            (good.replace("   dt: d\n", "  dt: d\n"), "line 9"),
            (
                good.replace("data: [ 5.3", "data: [ [5.3"),
                "line 10: key 'data': unclosed '['",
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
