//! Calibration from a folder of checkerboard photos: per-view corner detection (in parallel),
//! OpenCV's `calibrateCameraExtended`, outlier-view rejection, and the quality report
//! (per-view RMS, parameter standard deviations, corner coverage, hold-out cross-validation).
//!
//! # Corner detection (per view)
//! - [`Detector::Auto`] (default): `findChessboardCornersSB`; where it finds no board, the
//!   classic `findChessboardCorners`. Corners from either are refined with `cornerSubPix`.
//!   SB's own corners are sub-pixel already, but measured less accurate than `cornerSubPix`
//!   on both the OpenCV sample photos (RMS 0.258 vs 0.196 px) and synthetic truth (corner
//!   error per view 0.08–0.27 px vs 0.03–0.08 px on one set of 12 views, blur σ 0.8 px); `refine_sb = false` keeps them as is.
//! - The `cornerSubPix` window is chosen per view from the detected corner spacing: the
//!   smallest distance between grid-adjacent corners, s, gives half-width
//!   h = ⌊s/4 − ½⌋ clamped to [2, 5], so the full window 2h + 1 is never wider than s/2 and
//!   never reaches a neighbouring corner. (OpenCV's calibration sample's fixed half-width 11
//!   (23 × 23 window) exceeds that on `left02.jpg`, s = 21.7 px, and makes it a 1.2 px outlier.)
//!   [`SubPixWindow::HalfWidth`] fixes h instead (OpenCV's test recipe: 5). The cap of 5 is
//!   OpenCV's test window (11 × 11); a larger window reaches further along edges that
//!   perspective and lens distortion bend.
//! - The refinement itself is `cornerSubPix` by default; [`Refiner::Saddle`] uses
//!   [`super::subpix`] instead (same window and stopping rule). Measured: synthetic truth
//!   (16 designed views, pose seeds 1–10) projection error 0.010–0.077 px RMS with the saddle
//!   refiner, 0.017–0.110 px with `cornerSubPix`; real sample photos RMS 0.2045 px vs 0.1961 px.
//!
//! # Timing
//! [`Calibration::timing`] holds the wall time of the first calibration (the only part of
//! OpenCV's recipe here), the rejection loop's recalibrations and the hold-out check, so that
//! a comparison with OpenCV's own recipe can separate the report work
//! (`scripts/bench_calibrate.sh`).
//!
//! # Outlier-view rejection
//! Repeatedly: with the per-view RMS errors eᵢ of the current calibration, the threshold is
//! `max(median(e) + k · 1.4826 · MAD(e), ratio_guard · median(e))` — the Hampel identifier
//! (1.4826 · MAD estimates σ for Gaussian data; k = 3 by default) with a guard: per-view RMS
//! values cluster tightly when every view is good (relative s.d. ≈ 1/√(2n) ≈ 7 % for n = 54
//! corners), so a view below 1.5 × the median is never dropped. The single worst view above the
//! threshold is dropped and the camera recalibrated, until none is above, fewer than
//! [`MIN_VIEWS`] would remain, or a third of the views are gone. Every dropped view is
//! reported with its error, the threshold and the round.
//!
//! # Hold-out check
//! The views kept are split into two interleaved halves (1st, 3rd, … and 2nd, 4th, …), each
//! calibrated alone with the same flags, and the two models are compared over the image with
//! [`projection_difference`] (rays at infinity, implied rotation fitted as in mrcal; the raw
//! difference is reported too). Needs 2 × [`MIN_VIEWS`] views.
//!
//! # Conventions
//! Pixels as in [`crate::camera`]; board frame and corner order as in [`BoardGeometry`];
//! poses board → camera as OpenCV's rvec (rad) / tvec (mm).

use super::compare::{projection_difference, ProjectionDiff};
use super::images::{list_images, load_gray, ImageLoadError};
use super::{BoardGeometry, CameraModel};
use crate::cv::{self, CalibFlags, CvCalibration, CvError};
use nalgebra::{Isometry3, Point2, Rotation3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;
use thiserror::Error;

/// Fewest views OpenCV's calibration is asked to use (and the size of each hold-out half).
pub const MIN_VIEWS: usize = 3;
/// Scale from the median absolute deviation to σ for Gaussian data.
pub const MAD_TO_SIGMA: f64 = 1.4826;
/// Cells of the coverage grid along the image width (rows follow the aspect ratio).
pub const COVERAGE_CELLS_X: u32 = 8;
/// Grid of the hold-out projection comparison.
pub const HOLDOUT_GRID: (u32, u32) = (32, 24);
/// `cornerSubPix` half-width bounds for the automatic window (px).
pub const SUBPIX_HALF_MIN: u32 = 2;
pub const SUBPIX_HALF_MAX: u32 = 5;
/// `cornerSubPix` termination by default: 40 iterations or a step below 0.001 px. (OpenCV's
/// test recipe stops at 30 / 0.1 px, which leaves an already sub-pixel start — SB's corners —
/// practically unrefined: on one synthetic set of 12 views the projection error against the
/// truth was 0.18 px RMS with 0.1 px and 0.10 px with 0.001 px.)
pub const SUBPIX_MAX_ITER: u32 = 40;
pub const SUBPIX_EPS_PX: f64 = 0.001;

/// Which chessboard detector runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Detector {
    /// Sector-based detector, falling back to the classic one.
    #[default]
    Auto,
    /// `findChessboardCornersSB` only.
    SectorBased,
    /// `findChessboardCorners` + `cornerSubPix` only (OpenCV's test recipe).
    Classic,
}

/// The `cornerSubPix` window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SubPixWindow {
    /// From the detected corner spacing (see the module docs).
    #[default]
    Auto,
    /// Fixed half-width h (window (2h + 1)²).
    HalfWidth(u32),
}

/// How detected corners are refined to sub-pixel positions (the window and stopping rule are
/// shared: [`SubPixWindow`], [`CalibrationOptions::subpix_criteria`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Refiner {
    /// OpenCV's `cornerSubPix` (the default, and OpenCV's own recipe).
    #[default]
    CornerSubPix,
    /// [`super::subpix::refine_corners`]: the same saddle estimator on the image's own pixels,
    /// without `cornerSubPix`'s bilinear resampling (no pixel locking; see the module docs).
    Saddle,
}

impl Refiner {
    pub fn name(self) -> &'static str {
        match self {
            Refiner::CornerSubPix => "cornerSubPix",
            Refiner::Saddle => "saddle refinement (tendon-bench, no resampling)",
        }
    }

    pub fn short(self) -> &'static str {
        match self {
            Refiner::CornerSubPix => "cornerSubPix",
            Refiner::Saddle => "saddle",
        }
    }
}

/// The outlier-view rule (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RejectionRule {
    /// Multiple of the robust σ above the median.
    pub k: f64,
    /// Views below this multiple of the median are never dropped.
    pub ratio_guard: f64,
    /// At most this fraction of the usable views is dropped.
    pub max_drop_fraction: f64,
}

impl Default for RejectionRule {
    fn default() -> RejectionRule {
        RejectionRule {
            k: 3.0,
            ratio_guard: 1.5,
            max_drop_fraction: 1.0 / 3.0,
        }
    }
}

/// Everything that shapes a calibration run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationOptions {
    pub board: BoardGeometry,
    pub detector: Detector,
    pub subpix: SubPixWindow,
    pub flags: CalibFlags,
    /// `None` keeps every usable view.
    pub rejection: Option<RejectionRule>,
    pub holdout: bool,
    /// Refine `findChessboardCornersSB`'s corners (see the module docs).
    pub refine_sb: bool,
    /// The sub-pixel refinement of every detector's corners.
    pub refiner: Refiner,
    /// Refinement termination: (max iterations, step in px).
    pub subpix_criteria: (u32, f64),
}

impl CalibrationOptions {
    pub fn new(board: BoardGeometry) -> CalibrationOptions {
        CalibrationOptions {
            board,
            detector: Detector::Auto,
            subpix: SubPixWindow::Auto,
            flags: CalibFlags::default(),
            rejection: Some(RejectionRule::default()),
            holdout: true,
            refine_sb: true,
            refiner: Refiner::CornerSubPix,
            subpix_criteria: (SUBPIX_MAX_ITER, SUBPIX_EPS_PX),
        }
    }

    /// OpenCV's own test recipe (`modules/calib3d/misc/python/test/test_calibration.py`):
    /// classic detector, `cornerSubPix` 11 × 11 (half-width 5), flags 0, every view kept.
    pub fn opencv_test_recipe(board: BoardGeometry) -> CalibrationOptions {
        CalibrationOptions {
            detector: Detector::Classic,
            subpix: SubPixWindow::HalfWidth(5),
            subpix_criteria: (30, 0.1),
            rejection: None,
            ..CalibrationOptions::new(board)
        }
    }
}

/// How the corners of a view were found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DetectMethod {
    /// `findChessboardCornersSB`, then `cornerSubPix` with this half-width if refined.
    SectorBased { half_window: Option<u32> },
    /// Classic detector + `cornerSubPix` with this half-width; `fallback` when SB failed first.
    Classic { half_window: u32, fallback: bool },
}

/// What happened to one file.
#[derive(Debug, Clone, PartialEq)]
pub enum ViewStatus {
    Ok,
    NoBoard,
    Unreadable(ImageLoadError),
    WrongSize {
        found: (u32, u32),
        expected: (u32, u32),
    },
    DetectorFailed(String),
}

impl ViewStatus {
    /// Short label: ok / no board / unreadable / wrong size / detector error.
    pub fn label(&self) -> &'static str {
        match self {
            ViewStatus::Ok => "ok",
            ViewStatus::NoBoard => "no board",
            ViewStatus::Unreadable(_) => "unreadable",
            ViewStatus::WrongSize { .. } => "wrong size",
            ViewStatus::DetectorFailed(_) => "detector error",
        }
    }

    /// One-line explanation.
    pub fn detail(&self, board: &BoardGeometry) -> String {
        match self {
            ViewStatus::Ok => "board found".into(),
            ViewStatus::NoBoard => {
                format!("no {}x{} board found", board.inner_cols, board.inner_rows)
            }
            ViewStatus::Unreadable(e) => e.to_string(),
            ViewStatus::WrongSize { found, expected } => {
                format!(
                    "image is {}×{} px, the other views are {}×{} px",
                    found.0, found.1, expected.0, expected.1
                )
            }
            ViewStatus::DetectorFailed(m) => m.clone(),
        }
    }
}

/// Detection result for one file.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewDetection {
    pub path: PathBuf,
    pub name: String,
    pub size_px: Option<(u32, u32)>,
    pub status: ViewStatus,
    /// Inner corners in the board's order (empty unless the status is ok).
    pub corners_px: Vec<Point2<f64>>,
    pub method: Option<DetectMethod>,
    /// Smallest distance between grid-adjacent corners.
    pub min_spacing_px: Option<f64>,
}

/// Detections for a folder.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectionSet {
    pub views: Vec<ViewDetection>,
    /// The common image size (the most frequent among readable files).
    pub image_size_px: Option<(u32, u32)>,
    /// Files without an image extension, not looked at.
    pub ignored_files: usize,
}

impl DetectionSet {
    pub fn usable(&self) -> usize {
        self.views
            .iter()
            .filter(|v| v.status == ViewStatus::Ok)
            .count()
    }

    /// Views that are not ok.
    pub fn failures(&self) -> impl Iterator<Item = &ViewDetection> {
        self.views.iter().filter(|v| v.status != ViewStatus::Ok)
    }
}

/// A calibration that cannot be made; each variant says which input and value is at fault.
#[derive(Debug, Error)]
pub enum CalibrationError {
    #[error("{path}: not a folder")]
    NotADirectory { path: PathBuf },
    #[error("{path}: cannot list: {message}")]
    Io { path: PathBuf, message: String },
    #[error("{dir}: no image files (.jpg, .png, …) in the folder{}", if *ignored > 0 { format!(" ({ignored} other files ignored)") } else { String::new() })]
    NoImages { dir: PathBuf, ignored: usize },
    #[error("board {cols}x{rows} (inner corners) was not found in any of the {readable} readable views; check --board: count the inner corners, e.g. a board of 10 × 7 squares is 9x6")]
    NoBoard {
        cols: u32,
        rows: u32,
        readable: usize,
    },
    #[error("only {usable} usable views, at least {required} are needed:\n{summary}")]
    TooFewViews {
        usable: usize,
        required: usize,
        summary: String,
    },
    #[error("OpenCV calibration of {views} views failed: {source}")]
    OpenCv { views: usize, source: CvError },
    #[error(
        "calibration of {views} views gave non-finite parameters (degenerate views?): {detail}"
    )]
    Degenerate { views: usize, detail: String },
}

/// Lists and detects every image of `dir` (in parallel).
pub fn detect_folder(
    dir: &Path,
    opts: &CalibrationOptions,
) -> Result<DetectionSet, CalibrationError> {
    if !dir.is_dir() {
        return Err(CalibrationError::NotADirectory {
            path: dir.to_path_buf(),
        });
    }
    let (paths, ignored) = list_images(dir).map_err(|e| CalibrationError::Io {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    if paths.is_empty() {
        return Err(CalibrationError::NoImages {
            dir: dir.to_path_buf(),
            ignored,
        });
    }
    let mut set = detect_paths(&paths, opts);
    set.ignored_files = ignored;
    Ok(set)
}

/// Detects the board in each file (in parallel) and marks files whose size differs from the
/// most frequent one.
pub fn detect_paths(paths: &[PathBuf], opts: &CalibrationOptions) -> DetectionSet {
    let mut views: Vec<ViewDetection> = paths.par_iter().map(|p| detect_one(p, opts)).collect();
    let mut sizes: Vec<((u32, u32), usize)> = Vec::new();
    for s in views.iter().filter_map(|v| v.size_px) {
        match sizes.iter_mut().find(|(k, _)| *k == s) {
            Some((_, n)) => *n += 1,
            None => sizes.push((s, 1)),
        }
    }
    // Most frequent; ties go to the size seen first (file order).
    let common = sizes.iter().fold(
        None,
        |best: Option<((u32, u32), usize)>, &(s, n)| match best {
            Some((_, bn)) if bn >= n => best,
            _ => Some((s, n)),
        },
    );
    let image_size_px = common.map(|(s, _)| s);
    if let Some(expected) = image_size_px {
        for v in &mut views {
            if let Some(found) = v.size_px.filter(|s| *s != expected) {
                v.status = ViewStatus::WrongSize { found, expected };
                v.corners_px.clear();
                v.method = None;
            }
        }
    }
    DetectionSet {
        views,
        image_size_px,
        ignored_files: 0,
    }
}

/// Smallest distance between row- or column-adjacent corners of a grid in OpenCV's order.
pub fn min_corner_spacing_px(corners: &[Point2<f64>], cols: u32, rows: u32) -> Option<f64> {
    let (c, r) = (cols as usize, rows as usize);
    if corners.len() != c * r {
        return None;
    }
    let mut m = f64::INFINITY;
    for i in 0..r {
        for j in 0..c {
            let p = corners[i * c + j];
            if j + 1 < c {
                m = m.min((corners[i * c + j + 1] - p).norm());
            }
            if i + 1 < r {
                m = m.min((corners[(i + 1) * c + j] - p).norm());
            }
        }
    }
    m.is_finite().then_some(m)
}

/// Automatic `cornerSubPix` half-width for a corner spacing (see the module docs).
pub fn auto_half_window(min_spacing_px: f64) -> u32 {
    let h = (min_spacing_px / 4.0 - 0.5).floor();
    (h.max(0.0) as u32).clamp(SUBPIX_HALF_MIN, SUBPIX_HALF_MAX)
}

fn detect_one(path: &Path, opts: &CalibrationOptions) -> ViewDetection {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut v = ViewDetection {
        path: path.to_path_buf(),
        name,
        size_px: None,
        status: ViewStatus::NoBoard,
        corners_px: Vec::new(),
        method: None,
        min_spacing_px: None,
    };
    let img = match load_gray(path) {
        Ok(i) => i,
        Err(e) => {
            v.status = ViewStatus::Unreadable(e);
            return v;
        }
    };
    v.size_px = Some(img.dimensions());
    let b = opts.board;
    let pattern = (b.inner_cols, b.inner_rows);
    let half_window = |c: &[Point2<f64>]| match opts.subpix {
        SubPixWindow::HalfWidth(h) => h,
        SubPixWindow::Auto => {
            auto_half_window(min_corner_spacing_px(c, b.inner_cols, b.inner_rows).unwrap_or(0.0))
        }
    };
    let refine = |c: &[Point2<f64>], h: u32| -> Result<Vec<Point2<f64>>, CvError> {
        let (max_iter, eps_px) = opts.subpix_criteria;
        match opts.refiner {
            Refiner::CornerSubPix => cv::corner_sub_pix(&img, c, h, max_iter, eps_px),
            Refiner::Saddle => Ok(super::subpix::refine_corners(
                &img,
                c,
                h,
                super::subpix::RefineCriteria { max_iter, eps_px },
            )),
        }
    };
    let result: Result<Option<(Vec<Point2<f64>>, DetectMethod)>, CvError> = (|| {
        if opts.detector != Detector::Classic {
            if let Some(c) = cv::find_chessboard_corners_sb(&img, pattern, false, false)? {
                if !opts.refine_sb {
                    return Ok(Some((c, DetectMethod::SectorBased { half_window: None })));
                }
                let h = half_window(&c);
                let fine = refine(&c, h)?;
                return Ok(Some((
                    fine,
                    DetectMethod::SectorBased {
                        half_window: Some(h),
                    },
                )));
            }
            if opts.detector == Detector::SectorBased {
                return Ok(None);
            }
        }
        let Some(coarse) = cv::find_chessboard_corners(&img, pattern)? else {
            return Ok(None);
        };
        let h = half_window(&coarse);
        let fine = refine(&coarse, h)?;
        Ok(Some((
            fine,
            DetectMethod::Classic {
                half_window: h,
                fallback: opts.detector == Detector::Auto,
            },
        )))
    })();
    match result {
        Ok(Some((c, m))) => {
            v.min_spacing_px = min_corner_spacing_px(&c, b.inner_cols, b.inner_rows);
            v.corners_px = c;
            v.method = Some(m);
            v.status = ViewStatus::Ok;
        }
        Ok(None) => v.status = ViewStatus::NoBoard,
        Err(e) => v.status = ViewStatus::DetectorFailed(e.to_string()),
    }
    v
}

/// A view in the final calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct UsedView {
    /// Index into [`DetectionSet::views`].
    pub view: usize,
    pub name: String,
    pub rms_px: f64,
    /// Board → camera: Rodrigues vector (rad) and translation (mm).
    pub rvec: Vector3<f64>,
    pub tvec_mm: Vector3<f64>,
}

impl UsedView {
    pub fn board_to_camera(&self) -> Isometry3<f64> {
        let r = Rotation3::new(self.rvec);
        Isometry3::from_parts(
            Translation3::from(self.tvec_mm),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }
}

/// A view removed by the outlier rule.
#[derive(Debug, Clone, PartialEq)]
pub struct DroppedView {
    pub view: usize,
    pub name: String,
    /// Its RMS in the calibration it was dropped from.
    pub rms_px: f64,
    pub median_px: f64,
    pub threshold_px: f64,
    /// 1 for the first view dropped.
    pub round: usize,
}

/// Standard deviations of the intrinsics (OpenCV's `stdDeviationsIntrinsics`).
#[derive(Debug, Clone, PartialEq)]
pub struct StdDevs {
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    /// (name, σ) of each estimated distortion coefficient, OpenCV's order.
    pub distortion: Vec<(&'static str, f64)>,
    /// The raw 18 values.
    pub raw: Vec<f64>,
}

/// Corner coverage of the image by the views kept.
#[derive(Debug, Clone, PartialEq)]
pub struct Coverage {
    pub cells_x: u32,
    pub cells_y: u32,
    /// Corner count per cell, row-major.
    pub counts: Vec<u32>,
    /// Share of cells holding at least one corner.
    pub fraction: f64,
}

/// The hold-out comparison.
#[derive(Debug, Clone, PartialEq)]
pub enum HoldOut {
    Done {
        halves: [Vec<String>; 2],
        cameras: [CameraModel; 2],
        rms_px: [f64; 2],
        /// With the implied rotation fitted (headline number).
        diff: ProjectionDiff,
        /// Without any fit.
        diff_raw: ProjectionDiff,
    },
    Skipped(String),
}

/// Wall time of the stages of [`calibrate`] (s). Only `calibrate_s` is the work of OpenCV's
/// recipe (one `calibrateCameraExtended`); the rest is tendon-bench's report work.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CalibrationTiming {
    /// The first calibration, of every usable view.
    pub calibrate_s: f64,
    /// The recalibrations of the outlier-rejection loop.
    pub rejection_s: f64,
    pub rejection_calibrations: usize,
    /// The two half-calibrations of the hold-out check and their comparison.
    pub holdout_s: f64,
}

/// A finished calibration and its report data.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub camera: CameraModel,
    /// OpenCV's overall RMS reprojection error over the views kept (px).
    pub rms_px: f64,
    pub options: CalibrationOptions,
    pub used: Vec<UsedView>,
    pub dropped: Vec<DroppedView>,
    /// Why the rejection loop stopped with a view still above the threshold, if it did.
    pub rejection_note: Option<String>,
    pub std_devs: StdDevs,
    pub coverage: Coverage,
    pub holdout: HoldOut,
    pub timing: CalibrationTiming,
}

fn run_cv(
    set: &DetectionSet,
    views: &[usize],
    opts: &CalibrationOptions,
) -> Result<CvCalibration, CalibrationError> {
    let size = set.image_size_px.expect("usable views imply an image size");
    let objects = vec![opts.board.object_points_mm(); views.len()];
    let points: Vec<Vec<Point2<f64>>> = views
        .iter()
        .map(|&i| set.views[i].corners_px.clone())
        .collect();
    let c = cv::calibrate_camera(&objects, &points, size, opts.flags, None).map_err(|source| {
        CalibrationError::OpenCv {
            views: views.len(),
            source,
        }
    })?;
    let k = &c.camera;
    let finite = [k.fx_px, k.fy_px, k.cx_px, k.cy_px, c.rms_px]
        .iter()
        .chain(k.distortion.to_opencv().iter())
        .all(|v| v.is_finite());
    if !finite || k.fx_px <= 0.0 || k.fy_px <= 0.0 {
        return Err(CalibrationError::Degenerate {
            views: views.len(),
            detail: format!("{k:?}, rms {}", c.rms_px),
        });
    }
    Ok(c)
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// The rejection threshold for per-view errors `e` (see the module docs): (median, threshold).
pub fn rejection_threshold(e: &[f64], rule: &RejectionRule) -> (f64, f64) {
    let m = median(e);
    let dev: Vec<f64> = e.iter().map(|x| (x - m).abs()).collect();
    let mad = median(&dev);
    (
        m,
        (m + rule.k * MAD_TO_SIGMA * mad).max(rule.ratio_guard * m),
    )
}

fn summary(set: &DetectionSet, board: &BoardGeometry) -> String {
    set.views
        .iter()
        .map(|v| {
            format!(
                "  {}: {} ({})",
                v.name,
                v.status.label(),
                v.status.detail(board)
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Calibrates from detections: OpenCV calibration, outlier rejection, report data.
pub fn calibrate(
    set: &DetectionSet,
    opts: &CalibrationOptions,
) -> Result<Calibration, CalibrationError> {
    let ok: Vec<usize> = (0..set.views.len())
        .filter(|&i| set.views[i].status == ViewStatus::Ok)
        .collect();
    let readable = set
        .views
        .iter()
        .filter(|v| matches!(v.status, ViewStatus::Ok | ViewStatus::NoBoard))
        .count();
    if ok.is_empty() && readable > 0 {
        return Err(CalibrationError::NoBoard {
            cols: opts.board.inner_cols,
            rows: opts.board.inner_rows,
            readable,
        });
    }
    if ok.len() < MIN_VIEWS {
        return Err(CalibrationError::TooFewViews {
            usable: ok.len(),
            required: MIN_VIEWS,
            summary: summary(set, &opts.board),
        });
    }
    let mut active = ok.clone();
    let mut timing = CalibrationTiming::default();
    let t0 = Instant::now();
    let mut result = run_cv(set, &active, opts)?;
    timing.calibrate_s = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let mut dropped = Vec::new();
    let mut rejection_note = None;
    if let Some(rule) = opts.rejection {
        let max_drop = (rule.max_drop_fraction * ok.len() as f64).floor() as usize;
        loop {
            let e = &result.per_view_rms_px;
            let (med, thr) = rejection_threshold(e, &rule);
            let (worst, &ew) = e
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .expect("≥ 3 views");
            if ew <= thr {
                break;
            }
            let name = &set.views[active[worst]].name;
            if active.len() <= MIN_VIEWS {
                rejection_note = Some(format!("{name} ({ew:.3} px) is above the threshold {thr:.3} px but only {} views remain", active.len()));
                break;
            }
            if dropped.len() >= max_drop {
                rejection_note = Some(format!(
                    "{name} ({ew:.3} px) is above the threshold {thr:.3} px but {} of {} views were dropped already (limit {:.0} %)",
                    dropped.len(),
                    ok.len(),
                    rule.max_drop_fraction * 100.0
                ));
                break;
            }
            dropped.push(DroppedView {
                view: active[worst],
                name: name.clone(),
                rms_px: ew,
                median_px: med,
                threshold_px: thr,
                round: dropped.len() + 1,
            });
            active.remove(worst);
            result = run_cv(set, &active, opts)?;
            timing.rejection_calibrations += 1;
        }
    }
    timing.rejection_s = t0.elapsed().as_secs_f64();
    let used: Vec<UsedView> = active
        .iter()
        .enumerate()
        .map(|(j, &i)| UsedView {
            view: i,
            name: set.views[i].name.clone(),
            rms_px: result.per_view_rms_px[j],
            rvec: result.rvecs[j],
            tvec_mm: result.tvecs[j],
        })
        .collect();
    let coverage = coverage(set, &active);
    let t0 = Instant::now();
    let holdout = if !opts.holdout {
        HoldOut::Skipped("not requested".into())
    } else if active.len() < 2 * MIN_VIEWS {
        HoldOut::Skipped(format!(
            "needs {} views, {} kept",
            2 * MIN_VIEWS,
            active.len()
        ))
    } else {
        let halves: [Vec<usize>; 2] = [
            active.iter().copied().step_by(2).collect(),
            active.iter().copied().skip(1).step_by(2).collect(),
        ];
        let (a, b) = rayon::join(
            || run_cv(set, &halves[0], opts),
            || run_cv(set, &halves[1], opts),
        );
        let (a, b) = (a?, b?);
        let (nx, ny) = HOLDOUT_GRID;
        match (
            projection_difference(&a.camera, &b.camera, nx, ny, true),
            projection_difference(&a.camera, &b.camera, nx, ny, false),
        ) {
            (Some(diff), Some(diff_raw)) => HoldOut::Done {
                halves: halves.map(|h| h.iter().map(|&i| set.views[i].name.clone()).collect()),
                cameras: [a.camera, b.camera],
                rms_px: [a.rms_px, b.rms_px],
                diff,
                diff_raw,
            },
            _ => HoldOut::Skipped("the two half-calibrations cannot be compared (distortion not invertible over the image)".into()),
        }
    };
    timing.holdout_s = t0.elapsed().as_secs_f64();
    Ok(Calibration {
        camera: result.camera,
        rms_px: result.rms_px,
        options: *opts,
        used,
        dropped,
        rejection_note,
        std_devs: std_devs(&result, opts.flags.rational),
        coverage,
        holdout,
        timing,
    })
}

fn std_devs(c: &CvCalibration, rational: bool) -> StdDevs {
    let g = |i: usize| c.std_intrinsics.get(i).copied().unwrap_or(f64::NAN);
    let names: &[(&str, usize)] = if rational {
        &[
            ("k1", 4),
            ("k2", 5),
            ("p1", 6),
            ("p2", 7),
            ("k3", 8),
            ("k4", 9),
            ("k5", 10),
            ("k6", 11),
        ]
    } else {
        &[("k1", 4), ("k2", 5), ("p1", 6), ("p2", 7), ("k3", 8)]
    };
    StdDevs {
        fx_px: g(0),
        fy_px: g(1),
        cx_px: g(2),
        cy_px: g(3),
        distortion: names.iter().map(|&(n, i)| (n, g(i))).collect(),
        raw: c.std_intrinsics.clone(),
    }
}

fn coverage(set: &DetectionSet, views: &[usize]) -> Coverage {
    let (w, h) = set.image_size_px.unwrap_or((1, 1));
    let cells_x = COVERAGE_CELLS_X;
    let cells_y = ((cells_x as f64 * h as f64 / w as f64).round() as u32).max(1);
    let mut counts = vec![0u32; (cells_x * cells_y) as usize];
    for &i in views {
        for p in &set.views[i].corners_px {
            let cx = ((p.x + 0.5) / w as f64 * cells_x as f64)
                .floor()
                .clamp(0.0, cells_x as f64 - 1.0) as u32;
            let cy = ((p.y + 0.5) / h as f64 * cells_y as f64)
                .floor()
                .clamp(0.0, cells_y as f64 - 1.0) as u32;
            counts[(cy * cells_x + cx) as usize] += 1;
        }
    }
    let fraction = counts.iter().filter(|&&n| n > 0).count() as f64 / counts.len() as f64;
    Coverage {
        cells_x,
        cells_y,
        counts,
        fraction,
    }
}

impl Calibration {
    /// Reprojection of the board's corners in a kept view through the final model.
    pub fn reprojected(&self, used: &UsedView) -> Vec<Point2<f64>> {
        let pose = used.board_to_camera();
        self.options
            .board
            .object_points_mm()
            .iter()
            .map(|p| {
                self.camera
                    .project(&pose, *p)
                    .unwrap_or(Point2::new(f64::NAN, f64::NAN))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threshold_is_hampel_with_ratio_guard() {
        let rule = RejectionRule::default();
        // Tight cluster: the guard (1.5 × median) decides.
        let e = [0.19, 0.2, 0.21, 0.2, 0.25];
        let (m, t) = rejection_threshold(&e, &rule);
        assert_eq!(m, 0.2);
        assert!((t - 0.3).abs() < 1e-12, "threshold {t}");
        // Wide spread: Hampel decides. MAD of [0.1, 0.2, 0.3, 0.4, 0.5] about 0.3 is 0.1.
        let (_, t) = rejection_threshold(&[0.1, 0.2, 0.3, 0.4, 0.5], &rule);
        assert!((t - (0.3 + 3.0 * 1.4826 * 0.1)).abs() < 1e-12);
    }

    #[test]
    fn subpix_window_never_exceeds_half_the_spacing() {
        assert_eq!(auto_half_window(21.7), 4); // 9 px ≤ 10.85
        for s in [8.0, 12.0, 21.7, 40.0, 44.0, 90.0, 400.0] {
            let h = auto_half_window(s);
            assert!(
                (2 * h + 1) as f64 <= s / 2.0 || h == SUBPIX_HALF_MIN,
                "spacing {s}: half {h}"
            );
        }
        assert_eq!(auto_half_window(400.0), SUBPIX_HALF_MAX);
        let g: Vec<Point2<f64>> = (0..2)
            .flat_map(|r| (0..3).map(move |c| Point2::new(c as f64 * 10.0, r as f64 * 7.0)))
            .collect();
        assert_eq!(min_corner_spacing_px(&g, 3, 2), Some(7.0));
    }
}
