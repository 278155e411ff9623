//! Checkerboard calls: a seed patch by `findChessboardCornersSB` with `CALIB_CB_LARGER`,
//! corner refinement by `cornerSubPix`, and homographies by `findHomography`.
//! The growth of the seed around occluders is plain Rust in `crate::measure::board`.

use super::CvError;
use image::GrayImage;
use nalgebra::{Matrix3, Point2};
use opencv::calib3d;
use opencv::core::{Mat, Point2f, Size, TermCriteria, TermCriteria_Type, Vector};
use opencv::prelude::*;

/// Inner corners found by the detector, in pixels. With `CALIB_CB_LARGER` OpenCV 4.6 does
/// not return them in a documented row-major order, so callers index them by geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct CornerGrid {
    /// Inner corners along a row of the patch found.
    pub cols: usize,
    /// Inner corners along a column of the patch found.
    pub rows: usize,
    /// The corners (px), `cols · rows` of them, in the detector's order (index them by
    /// geometry).
    pub corners_px: Vec<Point2<f64>>,
}

/// Finds the largest visible rectangular patch of a checkerboard at least `min_cols × min_rows`
/// inner corners (`findChessboardCornersSB` with `CALIB_CB_EXHAUSTIVE`, and `CALIB_CB_LARGER`
/// when `larger`).
/// `None` when no such patch is visible.
///
/// Without `CALIB_CB_ACCURACY`: that flag only up-samples the image for the detector's own
/// sub-pixel step, and the caller refines every corner with `cornerSubPix` at full size anyway.
/// On a 960 × 540 half-size bench frame it made the call 0.40 s instead of 0.09 s — the largest
/// fixed cost of a `measure` run — and the refined mapping differs by ≈ 1e-5 px per mm.
pub fn find_seed_patch(
    gray: &GrayImage,
    min_cols: usize,
    min_rows: usize,
    larger: bool,
) -> Result<Option<CornerGrid>, CvError> {
    let m = super::mat_from_gray(gray)?;
    let mut corners = Mat::default();
    let mut meta = Mat::default();
    super::fresh_rng();
    let flags = if larger { calib3d::CALIB_CB_LARGER } else { 0 } | calib3d::CALIB_CB_EXHAUSTIVE;
    let found = calib3d::find_chessboard_corners_sb_with_meta(
        &m,
        Size::new(min_cols as i32, min_rows as i32),
        &mut corners,
        flags,
        &mut meta,
    )
    .map_err(CvError::wrap("findChessboardCornersSB"))?;
    if !found || corners.empty() {
        return Ok(None);
    }
    let (rows, cols) = (meta.rows().max(0) as usize, meta.cols().max(0) as usize);
    let pts = points_from(&corners, "findChessboardCornersSB")?;
    // With CALIB_CB_LARGER the detected size comes in `meta`; fall back to the requested one.
    let (cols, rows) = if rows * cols == pts.len() {
        (cols, rows)
    } else {
        (min_cols, min_rows)
    };
    if rows * cols != pts.len() {
        return Err(CvError::Unexpected {
            operation: "findChessboardCornersSB",
            detail: format!("{} corners for a {cols}×{rows} grid", pts.len()),
        });
    }
    Ok(Some(CornerGrid {
        cols,
        rows,
        corners_px: pts,
    }))
}

fn points_from(m: &Mat, op: &'static str) -> Result<Vec<Point2<f64>>, CvError> {
    let n = m.total();
    let m = m.reshape(2, n as i32).map_err(CvError::wrap(op))?;
    let mut out = Vec::with_capacity(n);
    for i in 0..n as i32 {
        let p = m.at::<Point2f>(i).map_err(CvError::wrap(op))?;
        out.push(Point2::new(p.x as f64, p.y as f64));
    }
    Ok(out)
}

/// `cornerSubPix` on a grey image kept as a `Mat`, for repeated refinement.
pub struct CornerRefiner {
    mat: Mat,
}

impl CornerRefiner {
    /// Keeps a copy of `gray` as an OpenCV `Mat`.
    pub fn new(gray: &GrayImage) -> Result<Self, CvError> {
        Ok(CornerRefiner {
            mat: super::mat_from_gray(gray)?,
        })
    }

    /// Refines `points` with a (2·half_window + 1)² search window (EPS + COUNT 40 / 0.01).
    pub fn refine(
        &self,
        points: &[Point2<f64>],
        half_window: i32,
    ) -> Result<Vec<Point2<f64>>, CvError> {
        if points.is_empty() {
            return Ok(Vec::new());
        }
        let mut v: Vector<Point2f> = points
            .iter()
            .map(|p| Point2f::new(p.x as f32, p.y as f32))
            .collect();
        let crit = TermCriteria::new(
            TermCriteria_Type::COUNT as i32 + TermCriteria_Type::EPS as i32,
            40,
            0.01,
        )
        .map_err(CvError::wrap("TermCriteria"))?;
        opencv::imgproc::corner_sub_pix(
            &self.mat,
            &mut v,
            Size::new(half_window, half_window),
            Size::new(-1, -1),
            crit,
        )
        .map_err(CvError::wrap("cornerSubPix"))?;
        Ok(v.iter()
            .map(|p| Point2::new(p.x as f64, p.y as f64))
            .collect())
    }
}

/// Least-squares homography `dst ~ H·src` (`findHomography`, method 0, all points).
pub fn homography(src: &[Point2<f64>], dst: &[Point2<f64>]) -> Result<Matrix3<f64>, CvError> {
    let a: Vector<opencv::core::Point2d> = src
        .iter()
        .map(|p| opencv::core::Point2d::new(p.x, p.y))
        .collect();
    let b: Vector<opencv::core::Point2d> = dst
        .iter()
        .map(|p| opencv::core::Point2d::new(p.x, p.y))
        .collect();
    let mut mask = Mat::default();
    let h = calib3d::find_homography(&a, &b, &mut mask, 0, 3.0)
        .map_err(CvError::wrap("findHomography"))?;
    if h.rows() != 3 || h.cols() != 3 {
        return Err(CvError::Unexpected {
            operation: "findHomography",
            detail: "no homography (degenerate points)".into(),
        });
    }
    let mut out = Matrix3::zeros();
    for r in 0..3 {
        for c in 0..3 {
            out[(r, c)] = *h
                .at_2d::<f64>(r as i32, c as i32)
                .map_err(CvError::wrap("findHomography"))?;
        }
    }
    Ok(out)
}
