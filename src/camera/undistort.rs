//! Undistortion. For the measurement pipeline: **points** — detected pixels to normalised rays
//! or to undistorted pixels — so frames need not be remapped whole ([`PointUndistorter`], pure
//! Rust, Newton inversion of the distortion in [`super::model`]). For `tendon-bench undistort`:
//! **whole images** through OpenCV's `initUndistortRectifyMap` + `remap` ([`undistort_picture`]).
//!
//! Undistorted pixels are those of an ideal pinhole camera with matrix `K'` (by default the
//! calibrated K itself; with `alpha`, OpenCV's `getOptimalNewCameraMatrix`): u' = K'·(x, y, 1)
//! for the ray (x, y, 1). Points agree with `cv::undistortPoints(…, P = K')` to 1e-6 px (tested).

use super::images::Picture;
use super::CameraModel;
use crate::cv::{self, CvError};
use nalgebra::{Matrix3, Point2, Vector2};
use thiserror::Error;

/// A pixel whose distortion cannot be inverted (far outside the calibrated field).
#[derive(Debug, Error, Clone, Copy, PartialEq)]
#[error("point {index} at ({u_px}, {v_px}) px cannot be undistorted: outside the field where the distortion model is invertible")]
pub struct UndistortError {
    /// Position of the point in the slice given (0 for a single point).
    pub index: usize,
    /// The pixel's column u (px, x right).
    pub u_px: f64,
    /// The pixel's row v (px, y down).
    pub v_px: f64,
}

/// Point undistortion with a fixed camera and output matrix K'.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointUndistorter {
    /// The calibrated camera (intrinsics and distortion).
    pub camera: CameraModel,
    /// The output camera matrix K' of the undistorted pixels.
    pub new_k: Matrix3<f64>,
}

impl PointUndistorter {
    /// Undistorted pixels keep the calibrated K.
    pub fn new(camera: CameraModel) -> PointUndistorter {
        PointUndistorter {
            camera,
            new_k: camera.k(),
        }
    }

    /// Undistorted pixels use the camera matrix `new_k` (e.g. from OpenCV's
    /// `getOptimalNewCameraMatrix`).
    pub fn with_camera_matrix(camera: CameraModel, new_k: Matrix3<f64>) -> PointUndistorter {
        PointUndistorter { camera, new_k }
    }

    /// Pixel → ray (x, y) with z = 1, in the camera frame.
    pub fn normalized(&self, px: Point2<f64>) -> Result<Vector2<f64>, UndistortError> {
        self.camera.pixel_to_normalized(px).ok_or(UndistortError {
            index: 0,
            u_px: px.x,
            v_px: px.y,
        })
    }

    /// Pixel → undistorted pixel (K' applied to the ray).
    pub fn undistorted_px(&self, px: Point2<f64>) -> Result<Point2<f64>, UndistortError> {
        let n = self.normalized(px)?;
        let k = &self.new_k;
        Ok(Point2::new(
            k[(0, 0)] * n.x + k[(0, 1)] * n.y + k[(0, 2)],
            k[(1, 1)] * n.y + k[(1, 2)],
        ))
    }

    /// Undistorted pixel → the pixel the real (distorting) camera records.
    pub fn distorted_px(&self, undistorted: Point2<f64>) -> Point2<f64> {
        let k = &self.new_k;
        let y = (undistorted.y - k[(1, 2)]) / k[(1, 1)];
        let x = (undistorted.x - k[(0, 2)] - k[(0, 1)] * y) / k[(0, 0)];
        self.camera.normalized_to_pixel(Vector2::new(x, y))
    }

    /// Many pixels → rays; the error names the first point that fails.
    pub fn normalized_all(&self, px: &[Point2<f64>]) -> Result<Vec<Vector2<f64>>, UndistortError> {
        px.iter()
            .enumerate()
            .map(|(i, p)| {
                self.normalized(*p)
                    .map_err(|e| UndistortError { index: i, ..e })
            })
            .collect()
    }

    /// Many pixels → undistorted pixels; the error names the first point that fails.
    pub fn undistorted_all(&self, px: &[Point2<f64>]) -> Result<Vec<Point2<f64>>, UndistortError> {
        px.iter()
            .enumerate()
            .map(|(i, p)| {
                self.undistorted_px(*p)
                    .map_err(|e| UndistortError { index: i, ..e })
            })
            .collect()
    }
}

/// The output camera matrix for whole-image undistortion: K itself (`alpha = None`) or
/// `getOptimalNewCameraMatrix(alpha)` (0 = only valid pixels, 1 = every source pixel kept).
pub fn output_camera_matrix(
    camera: &CameraModel,
    alpha: Option<f64>,
) -> Result<Matrix3<f64>, CvError> {
    match alpha {
        None => Ok(camera.k()),
        Some(a) => cv::optimal_new_camera_matrix(camera, a),
    }
}

/// Remaps a whole picture into the ideal camera `new_k` (bilinear; no-source pixels black).
pub fn undistort_picture(
    p: &Picture,
    camera: &CameraModel,
    new_k: &Matrix3<f64>,
) -> Result<Picture, CvError> {
    Ok(match p {
        Picture::Gray(g) => Picture::Gray(cv::undistort_gray(g, camera, new_k)?),
        Picture::Rgb(c) => Picture::Rgb(cv::undistort_rgb(c, camera, new_k)?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Distortion;

    fn cam() -> CameraModel {
        CameraModel {
            fx_px: 532.8,
            fy_px: 532.9,
            cx_px: 342.5,
            cy_px: 233.9,
            skew_px: 0.0,
            distortion: Distortion {
                k1: -0.281,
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

    /// Agrees with OpenCV's `undistortPoints(…, P = K)` (its iterative solver run to 1e-12).
    #[test]
    fn points_agree_with_opencv_undistort_points() {
        let u = PointUndistorter::new(cam());
        let pts: Vec<Point2<f64>> = (0..=8)
            .flat_map(|i| (0..=6).map(move |j| Point2::new(i as f64 * 79.875, j as f64 * 79.8333)))
            .collect();
        let ours = u.undistorted_all(&pts).unwrap();
        let theirs = cv::undistort_points(&cam(), &pts).unwrap();
        for ((a, b), p) in ours.iter().zip(&theirs).zip(&pts) {
            assert!((a - b).norm() < 1e-6, "at {p:?}: ours {a:?}, OpenCV {b:?}");
        }
        for (p, q) in pts.iter().zip(&ours) {
            assert!((u.distorted_px(*q) - p).norm() < 1e-9);
        }
    }

    #[test]
    fn failure_names_the_point() {
        let mut c = cam();
        c.distortion = Distortion {
            k1: -0.9,
            ..Default::default()
        };
        let e = PointUndistorter::new(c)
            .undistorted_all(&[Point2::new(320.0, 240.0), Point2::new(-5000.0, 0.0)])
            .unwrap_err();
        assert_eq!(e.index, 1);
        assert!(e.to_string().contains("point 1 at (-5000, 0) px"), "{e}");
    }
}
