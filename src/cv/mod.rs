//! The one OpenCV adapter. Every call into the `opencv` crate lives in this module folder;
//! everything it returns is plain Rust: `image` buffers (`GrayImage`, `RgbImage`) for pictures,
//! nalgebra types for points, vectors and matrices. The rest of the crate never sees a `Mat`,
//! so it can be tested without OpenCV-specific types. Of this crate it uses only the lens model
//! ([`crate::lens`]), which depends on nothing of ours: the adapter sits below every other module.
//!
//! Files in this folder group the calls by OpenCV module (conversions, calib3d, imgproc, …).
//!
//! # Conventions
//! - Images: row-major, 8-bit; colour images are **RGB** on this side of the adapter (OpenCV's
//!   BGR order is converted at the boundary).
//! - Points: `nalgebra::Point2<f64>` in pixels with (0, 0) at the centre of the top-left pixel,
//!   OpenCV's convention.

pub mod aruco;
mod calib;
mod codecs;
mod convert;
pub mod demosaic;
pub mod imgproc;
pub mod pattern;
pub mod storage;
pub mod video;

pub use calib::{
    calibrate_camera, corner_sub_pix, draw_calibration_overlay, find_chessboard_corners,
    find_chessboard_corners_sb, find_circles_grid, optimal_new_camera_matrix,
    project_points_jacobian, undistort_gray, undistort_points, undistort_rgb, CalibFlags,
    CvCalibration, Projection,
};
pub use codecs::{decode_any, decode_gray, decode_rgb, encode_gray, encode_rgb, Picture};
pub use convert::{gray_from_mat, mat_from_gray, mat_from_rgb, rgb_from_mat, CvError};

/// The version of the OpenCV library linked (e.g. "4.6.0").
pub fn opencv_version() -> String {
    opencv::core::get_version_string().unwrap_or_else(|_| "unknown".into())
}

/// Resets the calling thread's OpenCV random-number generator (`cv::theRNG()`) to the state a
/// new thread starts with. `findChessboardCornersSB` draws from it, so without this its corners
/// depend on every earlier call in the same thread: a dataset measured after another in one
/// `run` found a different set of pattern corners (248 instead of 247, the angles moving by up
/// to 0.002°) than the same dataset measured alone, and the views a rayon worker had detected
/// before changed the next one's. Called before each such detection, the result depends on the
/// image only. (`cv::RNG(0)` is the default state 0xffffffff.)
pub fn fresh_rng() {
    let _ = opencv::core::set_rng_seed(0);
}

/// Limits OpenCV's own worker threads (0: OpenCV's default); for single-core timings.
pub fn set_threads(n: i32) {
    let _ = opencv::core::set_num_threads(n);
}
