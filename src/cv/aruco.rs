//! ArUco / ChArUco calls (OpenCV 4.6's `aruco` contrib module): marker detection and ChArUco
//! corner interpolation.
//!
//! A ChArUco board of `squares_x × squares_y` squares has (squares_x − 1)·(squares_y − 1) inner
//! chessboard corners; corner id `i` is column `i mod (squares_x − 1)`, row
//! `i div (squares_x − 1)`, at ((c + 1)·square, (r + 1)·square) from the board's outer corner
//! (OpenCV's `CharucoBoard::chessboardCorners`). Only the corners next to detected markers are
//! returned, so partly occluded boards give partial views.

use super::convert::mat_from_gray;
use super::CvError;
use image::GrayImage;
use nalgebra::Point2;
use opencv::aruco;
use opencv::core::{Mat, Point2f, Vector};

/// OpenCV's predefined dictionaries: (name, `PREDEFINED_DICTIONARY_NAME` value).
pub const DICTIONARIES: &[(&str, i32)] = &[
    ("DICT_4X4_50", 0),
    ("DICT_4X4_100", 1),
    ("DICT_4X4_250", 2),
    ("DICT_4X4_1000", 3),
    ("DICT_5X5_50", 4),
    ("DICT_5X5_100", 5),
    ("DICT_5X5_250", 6),
    ("DICT_5X5_1000", 7),
    ("DICT_6X6_50", 8),
    ("DICT_6X6_100", 9),
    ("DICT_6X6_250", 10),
    ("DICT_6X6_1000", 11),
    ("DICT_7X7_50", 12),
    ("DICT_7X7_100", 13),
    ("DICT_7X7_250", 14),
    ("DICT_7X7_1000", 15),
    ("DICT_ARUCO_ORIGINAL", 16),
    ("DICT_APRILTAG_16h5", 17),
    ("DICT_APRILTAG_25h9", 18),
    ("DICT_APRILTAG_36h10", 19),
    ("DICT_APRILTAG_36h11", 20),
];

/// The dictionary value of an OpenCV name (case-insensitive, `DICT_` optional).
pub fn dictionary_by_name(name: &str) -> Option<i32> {
    let n = name.trim().to_uppercase();
    let n = if n.starts_with("DICT_") {
        n
    } else {
        format!("DICT_{n}")
    };
    DICTIONARIES
        .iter()
        .find(|(d, _)| d.to_uppercase() == n)
        .map(|(_, v)| *v)
}

/// The OpenCV name of a dictionary value.
pub fn dictionary_name(value: i32) -> &'static str {
    DICTIONARIES
        .iter()
        .find(|(_, v)| *v == value)
        .map_or("?", |(n, _)| n)
}

/// A ChArUco board's specification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CharucoSpec {
    /// Squares along the board's width (x).
    pub squares_x: u32,
    /// Squares along the board's height (y).
    pub squares_y: u32,
    /// Side of a chessboard square (mm).
    pub square_mm: f64,
    /// Side of a marker (mm).
    pub marker_mm: f64,
    /// OpenCV's `PREDEFINED_DICTIONARY_NAME` value (see [`DICTIONARIES`]).
    pub dictionary: i32,
}

/// What was found in one image.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CharucoDetection {
    /// Markers detected (of the board's dictionary).
    pub markers: usize,
    /// The dictionary id of each marker detected (a board of `squares_x · squares_y` squares
    /// holds the ids below ⌊squares_x · squares_y / 2⌋).
    pub marker_ids: Vec<usize>,
    /// Interpolated chessboard corners and their ids (see the module docs).
    pub corners_px: Vec<Point2<f64>>,
    /// The ChArUco corner id of each corner (see the module docs), same order as `corners_px`.
    pub ids: Vec<usize>,
}

/// `detectMarkers` (default `DetectorParameters`) and `interpolateCornersCharuco` (no camera
/// model, at least 2 adjacent markers per corner, OpenCV's default); the corners are refined by
/// OpenCV's own `cornerSubPix` inside the interpolation.
pub fn detect_charuco(img: &GrayImage, spec: &CharucoSpec) -> Result<CharucoDetection, CvError> {
    let m = mat_from_gray(img)?;
    let dict = aruco::get_predefined_dictionary_i32(spec.dictionary)
        .map_err(CvError::wrap("aruco::getPredefinedDictionary"))?;
    let board = aruco::CharucoBoard::create(
        spec.squares_x as i32,
        spec.squares_y as i32,
        spec.square_mm as f32,
        spec.marker_mm as f32,
        &dict,
    )
    .map_err(CvError::wrap("aruco::CharucoBoard::create"))?;
    let params =
        aruco::DetectorParameters::create().map_err(CvError::wrap("aruco::DetectorParameters"))?;
    let mut corners = Vector::<Vector<Point2f>>::new();
    let mut ids = Vector::<i32>::new();
    let mut rejected = Vector::<Vector<Point2f>>::new();
    aruco::detect_markers(&m, &dict, &mut corners, &mut ids, &params, &mut rejected)
        .map_err(CvError::wrap("aruco::detectMarkers"))?;
    let mut out = CharucoDetection {
        markers: ids.len(),
        marker_ids: ids.iter().map(|i| i.max(0) as usize).collect(),
        ..Default::default()
    };
    if ids.is_empty() {
        return Ok(out);
    }
    let mut cc = Vector::<Point2f>::new();
    let mut ci = Vector::<i32>::new();
    let n = aruco::interpolate_corners_charuco(
        &corners,
        &ids,
        &m,
        &board,
        &mut cc,
        &mut ci,
        &Mat::default(),
        &Mat::default(),
        2,
    )
    .map_err(CvError::wrap("aruco::interpolateCornersCharuco"))?;
    if n > 0 {
        out.corners_px = cc
            .iter()
            .map(|p| Point2::new(p.x as f64, p.y as f64))
            .collect();
        out.ids = ci.iter().map(|i| i.max(0) as usize).collect();
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dictionary_names_are_opencvs() {
        assert_eq!(dictionary_by_name("DICT_6X6_250"), Some(10));
        assert_eq!(dictionary_by_name("6x6_250"), Some(10));
        assert_eq!(dictionary_by_name("DICT_APRILTAG_36h11"), Some(20));
        assert_eq!(dictionary_by_name("DICT_9X9_50"), None);
        assert_eq!(dictionary_name(2), "DICT_4X4_250");
    }
}
