//! The background pattern's mapping: pixels ⇄ millimetres on the pattern plane and on the
//! marker plane above it, from the visible part of a partly occluded checkerboard.
//!
//! A seed patch found by `findChessboardCornersSB` (`CALIB_CB_LARGER`) is grown one ring of
//! corners at a time: the plane homography fitted to the corners found so far (in undistorted,
//! normalised camera coordinates, where a plane maps by an exact homography) predicts each
//! neighbouring corner, `cornerSubPix` refines it, and it is kept only if it moved little and
//! the four squares around it show the checkerboard's light/dark order with enough contrast
//! (which rejects points on the module lying over the pattern). The pose of the plane follows
//! from the homography and the intrinsics (Zhang 2000, Sec. 3.1).

use super::MeasureError;
use crate::camera::CameraModel;
use crate::cv::pattern::{find_seed_patch, homography, CornerRefiner};
use crate::dataset::PatternSpec;
use image::GrayImage;
use nalgebra::{
    Isometry3, Matrix3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3,
};
use serde::Serialize;
use std::collections::{BTreeMap, HashSet};

/// A square-centre sample point for colour balance and the per-frame pattern check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SquareSample {
    /// The square's centre in the image (px).
    pub px: Point2<f64>,
    /// True for a light square of the checkerboard.
    pub light: bool,
}

/// Mapping of one dataset's pattern (found once per dataset, or per frame when asked).
#[derive(Debug, Clone)]
pub struct BoardMap {
    camera: CameraModel,
    /// The pattern's square size (mm), from rig.toml.
    pub square_mm: f64,
    /// Accepted corners: grid index (column, row) relative to the seed, and pixel position.
    pub corners: Vec<((i32, i32), Point2<f64>)>,
    /// Board mm → undistorted normalised camera coordinates.
    h_norm: Matrix3<f64>,
    /// Board → camera pose (mm).
    pub pose: Isometry3<f64>,
    /// +1 when the camera lies on the board frame's +z side.
    camera_side: f64,
    /// RMS distance (px) of the accepted corners from the fitted plane mapping; see
    /// [`MAX_RESIDUAL_RMS_PX`].
    pub residual_rms_px: f64,
    /// Largest distance (px) of an accepted corner from the fitted plane mapping.
    pub residual_max_px: f64,
    /// Image scale on the pattern: median corner spacing (px) over the square size (mm).
    pub px_per_mm: f64,
    /// Square-centre samples (squares with all four corners found), sorted by row then column.
    pub squares: Vec<SquareSample>,
    /// Median luma contrast light − dark of the square samples when the pattern was found.
    pub contrast: f64,
}

/// Summary written to the run record.
#[derive(Debug, Clone, Serialize)]
pub struct BoardReport {
    /// Number of corners accepted.
    pub corners_used: usize,
    /// RMS distance (px) of the corners from the fitted plane mapping.
    pub residual_rms_px: f64,
    /// Largest distance (px) of a corner from the fitted plane mapping.
    pub residual_max_px: f64,
    /// `residual_rms_px` converted to mm on the pattern plane.
    pub residual_rms_mm: f64,
    /// Image scale on the pattern (px per mm).
    pub px_per_mm: f64,
    /// Distance from the camera centre to the board frame's origin (mm).
    pub camera_distance_mm: f64,
    /// Angle between the pattern plane's normal and the camera's optical axis (°).
    pub tilt_deg: f64,
}

fn apply_h(h: &Matrix3<f64>, p: Point2<f64>) -> Vector2<f64> {
    let v = h * Vector3::new(p.x, p.y, 1.0);
    Vector2::new(v.x / v.z, v.y / v.z)
}

/// Mean grey in a (2r+1)² patch around `p` (clipped to the image).
fn patch_mean(img: &GrayImage, p: Point2<f64>, r: i32) -> Option<f64> {
    let (w, h) = (img.width() as i32, img.height() as i32);
    let (cx, cy) = (p.x.round() as i32, p.y.round() as i32);
    if cx - r < 0 || cy - r < 0 || cx + r >= w || cy + r >= h {
        return None;
    }
    let mut s = 0u32;
    for y in cy - r..=cy + r {
        for x in cx - r..=cx + r {
            s += img.get_pixel(x as u32, y as u32)[0] as u32;
        }
    }
    Some(s as f64 / ((2 * r + 1) * (2 * r + 1)) as f64)
}

use crate::numeric::stats::upper_median as median;

/// Largest RMS (px) of the pattern's corners about the plane mapping fitted to them that is
/// measured through. Through a correct calibration a plane maps by an exact homography and the
/// residual is the corners' localisation noise: 0.02–0.1 px on the bench's renders, ≲ 0.3 px
/// under blur 2 px, noise and JPEG 35, and the few tenths of a pixel of a real lens' residual
/// distortion. A wrong distortion model bends the straight grid lines: k1 ten times too large
/// (−0.8 for −0.08) leaves ≈ 10 px, and the millimetres on the marker plane — hence every angle
/// — are then wrong by an amount no later check sees.
pub const MAX_RESIDUAL_RMS_PX: f64 = 1.0;

/// Smallest seed patch tried (inner corners); smaller patches are too easily found in clutter.
const SEED_SIZES: [(usize, usize); 4] = [(6, 4), (5, 4), (4, 3), (3, 3)];
/// A grown corner must land within this fraction of a square of its prediction.
const MAX_SHIFT_SQUARES: f64 = 0.2;
/// Quadrant contrast needed, as a fraction of the seed's light − dark contrast.
const MIN_QUADRANT_CONTRAST: f64 = 0.35;

/// Checkerboard corners (px) by their integer lattice indices (i, j), iterated in index order
/// (a hash map's order changes from run to run, and with it the last bits of every fit through
/// the corners: the mapping's pose then varied by ≈ 1e-13 mm and a radius in angles.csv by its
/// last printed digit between two runs on the same frames).
type LatticeCorners = BTreeMap<(i32, i32), Point2<f64>>;

/// Integer grid indices for an unordered set of checkerboard corners, by walking the lattice
/// from the corner nearest their centroid (neighbour steps predicted from the local lattice
/// vectors, matched within 30 % of a square). Returns the indexed corners and the median
/// corner spacing (px); `None` without two independent lattice directions.
fn index_lattice(pts: &[Point2<f64>]) -> Option<(LatticeCorners, f64)> {
    if pts.len() < 4 {
        return None;
    }
    let n = pts.len() as f64;
    let c = pts.iter().fold(Vector2::zeros(), |s, p| s + p.coords) / n;
    let start = (0..pts.len()).min_by(|&a, &b| {
        (pts[a].coords - c)
            .norm()
            .total_cmp(&(pts[b].coords - c).norm())
    })?;
    let mut near: Vec<Vector2<f64>> = pts
        .iter()
        .map(|p| p - pts[start])
        .filter(|d| d.norm() > 1e-9)
        .collect();
    near.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let u = near[0];
    let v = *near
        .iter()
        .find(|d| (d.normalize().dot(&u.normalize())).abs() < 0.7)?;
    // A bench camera looks roughly square-on: lattice steps of very different length mean the
    // detector locked onto a wrong lattice (e.g. every other row).
    // OpenCV 4.6's SB detector sometimes returns every other row of a board seen square-on:
    // then the second step spans two squares and the rows get even indices.
    let ratio = v.norm() / u.norm();
    let jmul = if (1.8..=2.2).contains(&ratio) {
        2
    } else if (0.7..=1.43).contains(&ratio) {
        1
    } else {
        return None;
    };
    let spacing = 0.5 * (u.norm() + v.norm() / jmul as f64);
    let tol = 0.3 * spacing;
    let find = |q: Point2<f64>| -> Option<usize> {
        (0..pts.len())
            .filter(|&k| (pts[k] - q).norm() < tol)
            .min_by(|&a, &b| (pts[a] - q).norm().total_cmp(&(pts[b] - q).norm()))
    };
    let mut grid: LatticeCorners = BTreeMap::new();
    let mut used = vec![false; pts.len()];
    let mut queue = std::collections::VecDeque::new();
    grid.insert((0, 0), pts[start]);
    used[start] = true;
    queue.push_back(((0i32, 0i32), u, v));
    while let Some(((i, j), lu, lv)) = queue.pop_front() {
        let p = grid[&(i, j)];
        for (di, dj, step) in [(1, 0, lu), (-1, 0, -lu), (0, jmul, lv), (0, -jmul, -lv)] {
            let key = (i + di, j + dj);
            if grid.contains_key(&key) {
                continue;
            }
            if let Some(k) = find(p + step) {
                if used[k] {
                    continue;
                }
                used[k] = true;
                grid.insert(key, pts[k]);
                let d = pts[k] - p;
                let (nu, nv) = if di != 0 {
                    (d * di as f64, lv)
                } else {
                    (lu, d * dj.signum() as f64)
                };
                queue.push_back((key, nu, nv));
            }
        }
    }
    // Most of the detector's corners must fall on the lattice, or it is not one.
    (grid.len() >= 6 && grid.len() as f64 >= 0.7 * pts.len() as f64).then_some((grid, spacing))
}

/// A pattern-finding error with its message.
fn pattern_err(m: String) -> MeasureError {
    MeasureError::Pattern(m)
}

/// The seed patch: `findChessboardCornersSB` on the largest patch it finds (tried with and
/// without `CALIB_CB_LARGER`), refined at full size and indexed on its lattice; the indexed
/// corners and the corner spacing (px).
fn find_seed(
    gray: &GrayImage,
    refiner: &CornerRefiner,
    spec: &PatternSpec,
) -> Result<(LatticeCorners, f64), MeasureError> {
    let err = pattern_err;
    let (cols, rows) = (
        spec.inner_corners[0] as usize,
        spec.inner_corners[1] as usize,
    );
    // The SB detector is run on a half-size image when the frame is large (squares are
    // ≥ 30 px at the bench's scale, ≥ 15 px after halving), then refined at full size.
    let half = gray.width() > 1200;
    let small = if half {
        image::imageops::resize(
            gray,
            gray.width() / 2,
            gray.height() / 2,
            image::imageops::FilterType::Triangle,
        )
    } else {
        gray.clone()
    };
    let scale = if half { 2.0 } else { 1.0 };
    for larger in [true, false] {
        for (c, r) in SEED_SIZES {
            let (c, r) = (c.min(cols), r.min(rows));
            let Some(g) = find_seed_patch(&small, c, r, larger).map_err(|e| err(e.to_string()))?
            else {
                continue;
            };
            let px: Vec<Point2<f64>> = g
                .corners_px
                .iter()
                .map(|p| {
                    Point2::new(
                        p.x * scale + (scale - 1.0) * 0.5,
                        p.y * scale + (scale - 1.0) * 0.5,
                    )
                })
                .collect();
            let px = refiner.refine(&px, 3).map_err(|e| err(e.to_string()))?;
            if let Some(l) = index_lattice(&px) {
                return Ok(l);
            }
        }
    }
    Err(err(
        "no checkerboard patch of at least 3×3 inner corners is visible".into(),
    ))
}

/// Which squares are light, and the seed's light − dark contrast (grey levels).
#[derive(Clone, Copy)]
struct Parity {
    /// The square right-below corner (0, 0) is light.
    light00: bool,
    contrast0: f64,
}

impl Parity {
    /// True when square (a, b) (its top-left corner's indices) is light.
    fn is_light(&self, a: i32, b: i32) -> bool {
        ((a + b).rem_euclid(2) == 0) == self.light00
    }
}

/// What the steps of growing the pattern from its seed share: the image, the camera, the
/// square's size and the corner spacing's windows.
struct Grower<'a> {
    gray: &'a GrayImage,
    camera: &'a CameraModel,
    refiner: CornerRefiner,
    square_mm: f64,
    spacing_px: f64,
    /// Half-window of `cornerSubPix` (px).
    half_win: i32,
    /// Radius of the grey-level patches sampled in the squares (px).
    patch_r: i32,
}

impl Grower<'_> {
    /// The plane homography (board mm → normalised camera coordinates) of the corners.
    fn fit_h(&self, g: &LatticeCorners) -> Result<Matrix3<f64>, MeasureError> {
        let s = self.square_mm;
        let mut src = Vec::new();
        let mut dst = Vec::new();
        for (&(i, j), p) in g {
            if let Some(n) = self.camera.pixel_to_normalized(*p) {
                src.push(Point2::new(i as f64 * s, j as f64 * s));
                dst.push(Point2::from(n));
            }
        }
        if src.len() < 4 {
            return Err(pattern_err("fewer than 4 usable corners".into()));
        }
        homography(&src, &dst).map_err(|e| pattern_err(e.to_string()))
    }

    /// The pixel of lattice position (i, j) (fractional: square centres) under `h`.
    fn project(&self, h: &Matrix3<f64>, i: f64, j: f64) -> Point2<f64> {
        let s = self.square_mm;
        self.camera
            .normalized_to_pixel(apply_h(h, Point2::new(i * s, j * s)))
    }

    /// `cornerSubPix` at the grower's window.
    fn refine(&self, pts: &[Point2<f64>]) -> Result<Vec<Point2<f64>>, MeasureError> {
        self.refiner
            .refine(pts, self.half_win)
            .map_err(|e| pattern_err(e.to_string()))
    }

    /// Parity and contrast from the seed's squares.
    fn seed_parity(&self, grid: &LatticeCorners, h: &Matrix3<f64>) -> Result<Parity, MeasureError> {
        let mut lights = Vec::new();
        let mut darks = Vec::new();
        // Squares of the seed; parity by the majority of them.
        let mut seed_squares: Vec<((i32, i32), f64)> = Vec::new();
        for &(c, r) in grid.keys() {
            // Squares along found rows (the homography places their centres; the row below may
            // not be indexed yet when the detector skipped it).
            if grid.contains_key(&(c + 1, r)) {
                if let Some(v) = patch_mean(
                    self.gray,
                    self.project(h, c as f64 + 0.5, r as f64 + 0.5),
                    self.patch_r,
                ) {
                    seed_squares.push(((c, r), v));
                }
            }
        }
        let mut even: Vec<f64> = seed_squares
            .iter()
            .filter(|x| (x.0 .0 + x.0 .1).rem_euclid(2) == 0)
            .map(|x| x.1)
            .collect();
        let mut odd: Vec<f64> = seed_squares
            .iter()
            .filter(|x| (x.0 .0 + x.0 .1).rem_euclid(2) != 0)
            .map(|x| x.1)
            .collect();
        if even.is_empty() || odd.is_empty() {
            return Err(pattern_err(format!(
                "the seed patch has no complete squares ({} corners)",
                grid.len()
            )));
        }
        let light00 = median(&mut even) > median(&mut odd);
        let parity = Parity {
            light00,
            contrast0: f64::NAN,
        };
        for ((c, r), v) in &seed_squares {
            if parity.is_light(*c, *r) {
                lights.push(*v)
            } else {
                darks.push(*v)
            }
        }
        let contrast0 = median(&mut lights) - median(&mut darks);
        if contrast0.is_nan() || contrast0 <= 20.0 {
            return Err(pattern_err(format!(
                "seed patch contrast {contrast0:.0} grey levels is too low"
            )));
        }
        Ok(Parity { light00, contrast0 })
    }

    /// True when the four squares around corner (i, j) show the checkerboard's light/dark order
    /// with enough contrast.
    fn quadrant_ok(&self, parity: &Parity, h: &Matrix3<f64>, i: i32, j: i32) -> bool {
        // The four squares around the corner, sampled at their centres and again close to
        // the corner (a quarter square along the diagonals), must alternate light/dark.
        for (off, r) in [(0.5, self.patch_r), (0.25, 1)] {
            let mut lo_light = f64::INFINITY;
            let mut hi_dark = f64::NEG_INFINITY;
            for (a, b) in [(i - 1, j - 1), (i, j - 1), (i - 1, j), (i, j)] {
                let (x, y) = (
                    i as f64 + if a < i { -off } else { off },
                    j as f64 + if b < j { -off } else { off },
                );
                let Some(v) = patch_mean(self.gray, self.project(h, x, y), r) else {
                    return false;
                };
                if parity.is_light(a, b) {
                    lo_light = lo_light.min(v);
                } else {
                    hi_dark = hi_dark.max(v);
                }
            }
            let (quad_margin, needed) =
                (lo_light - hi_dark, MIN_QUADRANT_CONTRAST * parity.contrast0);
            if quad_margin.is_nan() || needed.is_nan() || quad_margin <= needed {
                return false;
            }
        }
        true
    }

    /// Grows `grid` one ring of corners at a time (each predicted by `h`, refined, kept when it
    /// moved little and its quadrants pass), refitting the homography after each ring; returns
    /// the last homography.
    fn grow(
        &self,
        grid: &mut LatticeCorners,
        mut h: Matrix3<f64>,
        parity: &Parity,
    ) -> Result<Matrix3<f64>, MeasureError> {
        let (w, hh) = (self.gray.width() as f64, self.gray.height() as f64);
        let margin = (self.half_win + 2) as f64;
        let mut rejected: HashSet<(i32, i32)> = HashSet::new();
        for _round in 0..200 {
            let mut cand: Vec<(i32, i32)> = Vec::new();
            for &(i, j) in grid.keys() {
                for n in [(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)] {
                    if !grid.contains_key(&n) && !rejected.contains(&n) && !cand.contains(&n) {
                        cand.push(n);
                    }
                }
            }
            let pred: Vec<((i32, i32), Point2<f64>)> = cand
                .into_iter()
                .filter_map(|(i, j)| {
                    let p = self.project(&h, i as f64, j as f64);
                    let inside = p.x > margin
                        && p.y > margin
                        && p.x < w - 1.0 - margin
                        && p.y < hh - 1.0 - margin;
                    if inside {
                        Some(((i, j), p))
                    } else {
                        rejected.insert((i, j));
                        None
                    }
                })
                .collect();
            if pred.is_empty() {
                break;
            }
            let pts: Vec<Point2<f64>> = pred.iter().map(|x| x.1).collect();
            let refined = self.refine(&pts)?;
            let mut added = 0;
            for ((ij, p), q) in pred.iter().zip(refined) {
                if (q - p).norm() < MAX_SHIFT_SQUARES * self.spacing_px
                    && self.quadrant_ok(parity, &h, ij.0, ij.1)
                {
                    grid.insert(*ij, q);
                    added += 1;
                } else {
                    rejected.insert(*ij);
                }
            }
            if added == 0 {
                break;
            }
            h = self.fit_h(grid)?;
        }
        Ok(h)
    }

    /// Outlier pass: drops corners far from the fitted plane mapping and refits (twice at
    /// most); returns the last homography.
    fn drop_outliers(
        &self,
        grid: &mut LatticeCorners,
        mut h: Matrix3<f64>,
    ) -> Result<Matrix3<f64>, MeasureError> {
        for _ in 0..2 {
            let res: Vec<((i32, i32), f64)> = grid
                .iter()
                .map(|(&(i, j), p)| ((i, j), (self.project(&h, i as f64, j as f64) - p).norm()))
                .collect();
            let mut r: Vec<f64> = res.iter().map(|x| x.1).collect();
            let med = median(&mut r);
            let limit = (4.0 * 1.4826 * med).max(0.5);
            let bad: Vec<(i32, i32)> = res.iter().filter(|x| x.1 > limit).map(|x| x.0).collect();
            if bad.is_empty() || grid.len() - bad.len() < 9 {
                break;
            }
            for b in bad {
                grid.remove(&b);
            }
            h = self.fit_h(grid)?;
        }
        Ok(h)
    }

    /// Square samples: squares whose four corners were all found, sorted by row then column,
    /// and the median light − dark contrast of their centres.
    fn square_samples(
        &self,
        grid: &LatticeCorners,
        h: &Matrix3<f64>,
        parity: &Parity,
    ) -> (Vec<SquareSample>, f64) {
        let mut squares = Vec::new();
        let mut lights = Vec::new();
        let mut darks = Vec::new();
        for &(i, j) in grid.keys() {
            if grid.contains_key(&(i + 1, j))
                && grid.contains_key(&(i, j + 1))
                && grid.contains_key(&(i + 1, j + 1))
            {
                let px = self.project(h, i as f64 + 0.5, j as f64 + 0.5);
                let light = parity.is_light(i, j);
                if let Some(v) = patch_mean(self.gray, px, self.patch_r) {
                    if light {
                        lights.push(v)
                    } else {
                        darks.push(v)
                    }
                }
                squares.push(SquareSample { px, light });
            }
        }
        squares.sort_by(|a, b| {
            (a.px.y, a.px.x)
                .partial_cmp(&(b.px.y, b.px.x))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let contrast = median(&mut lights) - median(&mut darks);
        (squares, contrast)
    }
}

impl BoardMap {
    /// Finds the pattern in `gray`.
    pub fn find(
        gray: &GrayImage,
        camera: &CameraModel,
        spec: &PatternSpec,
    ) -> Result<BoardMap, MeasureError> {
        let err = pattern_err;
        let refiner = CornerRefiner::new(gray).map_err(|e| err(e.to_string()))?;
        let (seed, spacing) = find_seed(gray, &refiner, spec)?;
        let half_win = ((0.3 * spacing).round() as i32).clamp(3, 12);
        let grower = Grower {
            gray,
            camera,
            refiner,
            square_mm: spec.square_mm,
            spacing_px: spacing,
            half_win,
            patch_r: ((0.12 * spacing).round() as i32).max(1),
        };
        let mut grid: LatticeCorners = {
            let keys: Vec<(i32, i32)> = seed.keys().copied().collect();
            let pts: Vec<Point2<f64>> = keys.iter().map(|k| seed[k]).collect();
            let refined: Vec<((i32, i32), Point2<f64>)> =
                keys.into_iter().zip(grower.refine(&pts)?).collect();
            refined.into_iter().collect()
        };
        let s = spec.square_mm;
        let h = grower.fit_h(&grid)?;
        let parity = grower.seed_parity(&grid, &h)?;
        let h = grower.grow(&mut grid, h, &parity)?;
        let h = grower.drop_outliers(&mut grid, h)?;
        let res: Vec<f64> = grid
            .iter()
            .map(|(&(i, j), p)| (grower.project(&h, i as f64, j as f64) - p).norm())
            .collect();
        let residual_rms_px = (res.iter().map(|x| x * x).sum::<f64>() / res.len() as f64).sqrt();
        let residual_max_px = res.iter().cloned().fold(0.0, f64::max);
        let (pose, camera_side) = pose_from_homography(&h)
            .ok_or_else(|| err("the pattern's homography gives no valid pose".into()))?;
        let (squares, contrast) = grower.square_samples(&grid, &h, &parity);
        let mut corners: Vec<((i32, i32), Point2<f64>)> = grid.into_iter().collect();
        corners.sort_by_key(|c| (c.0 .1, c.0 .0));
        Ok(BoardMap {
            camera: *camera,
            square_mm: s,
            corners,
            h_norm: h,
            pose,
            camera_side,
            residual_rms_px,
            residual_max_px,
            px_per_mm: spacing / s,
            squares,
            contrast,
        })
    }

    /// Pixel → (x, y) mm on the plane `height_mm` above the pattern (toward the camera);
    /// `None` when the pixel cannot be undistorted or its ray misses the plane.
    pub fn pixel_to_plane_mm(&self, px: Point2<f64>, height_mm: f64) -> Option<Point2<f64>> {
        let n = self.camera.pixel_to_normalized(px)?;
        let ray_cam = Vector3::new(n.x, n.y, 1.0);
        let r_inv = self.pose.rotation.inverse();
        let d = r_inv * ray_cam;
        let o = r_inv * (-self.pose.translation.vector);
        let z = height_mm * self.camera_side;
        if d.z.abs() < 1e-12 {
            return None;
        }
        let lambda = (z - o.z) / d.z;
        if lambda.is_nan() || lambda <= 0.0 {
            return None;
        }
        let p = o + d * lambda;
        Some(Point2::new(p.x, p.y))
    }

    /// +1 when the camera lies on the board frame's +z side, else −1: turns counter-clockwise
    /// in the board's (x, y) are counter-clockwise seen from the camera times this.
    pub fn camera_side(&self) -> f64 {
        self.camera_side
    }

    /// (x, y) mm on the plane `height_mm` above the pattern → pixel.
    pub fn plane_to_pixel(&self, xy_mm: Point2<f64>, height_mm: f64) -> Option<Point2<f64>> {
        self.camera.project(
            &self.pose,
            Point3::new(xy_mm.x, xy_mm.y, height_mm * self.camera_side),
        )
    }

    /// The camera the mapping was made with.
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// Summary of the fit for the run record.
    pub fn report(&self) -> BoardReport {
        let c = self.pose.inverse().translation.vector;
        let axis = self.pose.rotation * Vector3::z();
        BoardReport {
            corners_used: self.corners.len(),
            residual_rms_px: self.residual_rms_px,
            residual_max_px: self.residual_max_px,
            residual_rms_mm: self.residual_rms_px / self.px_per_mm,
            px_per_mm: self.px_per_mm,
            camera_distance_mm: c.norm(),
            tilt_deg: axis.z.abs().min(1.0).acos().to_degrees(),
        }
    }

    /// `Err` naming `calibration` when the corners' residual about the fitted plane mapping
    /// exceeds [`MAX_RESIDUAL_RMS_PX`]: the calibration, not the frame, is then the likely cause.
    pub fn check_residual(&self, calibration: &std::path::Path) -> Result<(), MeasureError> {
        if self.residual_rms_px <= MAX_RESIDUAL_RMS_PX {
            return Ok(());
        }
        Err(MeasureError::PatternResidual {
            rms_px: self.residual_rms_px,
            limit_px: MAX_RESIDUAL_RMS_PX,
            calibration: calibration.to_path_buf(),
        })
    }

    /// Homography board mm → normalised coordinates (for tests).
    pub fn homography_norm(&self) -> Matrix3<f64> {
        self.h_norm
    }
}

/// Board → camera pose from a homography into normalised coordinates: H ∝ [r₁ r₂ t]
/// (Zhang 2000, Sec. 3.1), with t_z > 0 and R orthonormalised by SVD. Also returns on which
/// side of the board plane (±z) the camera lies.
fn pose_from_homography(h: &Matrix3<f64>) -> Option<(Isometry3<f64>, f64)> {
    let h1 = h.column(0).into_owned();
    let h2 = h.column(1).into_owned();
    let h3 = h.column(2).into_owned();
    let mut lambda = 2.0 / (h1.norm() + h2.norm());
    if h3.z * lambda < 0.0 {
        lambda = -lambda;
    }
    let r1 = h1 * lambda;
    let r2 = h2 * lambda;
    let r3 = r1.cross(&r2);
    let m = Matrix3::from_columns(&[r1, r2, r3]);
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut r = u * vt;
    if r.determinant() < 0.0 {
        r = -r;
    }
    let t = h3 * lambda;
    if !t.iter().all(|v| v.is_finite()) {
        return None;
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let pose = Isometry3::from_parts(Translation3::from(t), rot);
    let cam_in_board = pose.inverse().translation.vector;
    Some((pose, if cam_in_board.z >= 0.0 { 1.0 } else { -1.0 }))
}
