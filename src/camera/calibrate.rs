//! Calibration from a folder of photos of a target — chessboard, symmetric or asymmetric circle
//! grid, or ChArUco board ([`Target`]): per-view detection (in parallel), OpenCV's
//! `calibrateCameraExtended` (or `cv::fisheye::calibrate`), gross-error rejection, and the
//! quality report (per-view RMS, parameter standard deviations, corner coverage, hold-out
//! cross-validation inside the observed region, projection uncertainty).
//!
//! # Corner detection (per view)
//! - Chessboards, [`Detector::Auto`] (default): `findChessboardCornersSB`; where it finds no
//!   board, the classic `findChessboardCorners` with `CALIB_CB_FAST_CHECK` (which returns at once
//!   on photos without a board; without it the classic search took seconds per board-less
//!   1920 × 1080 photo). Corners from either are refined with `cornerSubPix`.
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
//! - A fixed window is checked against each view's spacing s (of the refined corners, as the
//!   views table gives it): a full window 2h + 1 wider than s takes in the neighbouring squares'
//!   edges and is refused ([`CalibrationError::SubPixWindow`]; `--subpix-window-px 15` on
//!   `calib/opencv-left`, s 22–37 px, gave fx 533.99, cx 341.37 — 2.7σ off — and an RMS of
//!   0.170 px that looked better than the correct 0.196 px, with 89 corners dropped as gross);
//!   wider than s/2 is a warning (exit 3).
//! - The refinement itself is `cornerSubPix` by default; [`Refiner::Saddle`] uses
//!   [`super::subpix`] instead (same window and stopping rule). Measured: synthetic truth
//!   (16 designed views, pose seeds 1–10) projection error 0.010–0.077 px RMS with the saddle
//!   refiner, 0.017–0.110 px with `cornerSubPix`; real sample photos RMS 0.2045 px vs 0.1961 px.
//! - Circle grids: `findCirclesGrid` with OpenCV's blob detector; the centres are OpenCV's.
//! - ChArUco: `detectMarkers` + `interpolateCornersCharuco` ([`crate::cv::aruco`]); every view
//!   with at least [`MIN_CHARUCO_CORNERS`] corners is used, partial views included.
//! - A folder in which none of the first [`EARLY_STOP_VIEWS`] photos shows the board is not
//!   searched further: the run stops with an error naming the board (a wrong `--board` would
//!   otherwise cost the full search of every photo).
//!
//! # Timing
//! [`Calibration::timing`] holds the wall time of the first calibration (the only part of
//! OpenCV's recipe here), the gross-error / rejection loop's recalibrations and the hold-out
//! check, so that a comparison with OpenCV's own recipe can separate the report work
//! (`scripts/bench_calibrate.sh`).
//!
//! # Views are kept; gross errors are not
//! Every detected view is used. A view or corner is left out only for a *gross* error
//! ([`GrossRule`], on by default), each named in the report with its numbers:
//! - the robust residual scale σ̂ = 1.4826 · MAD of all residual components (x and y of every
//!   corner, about their median) gives the threshold t = max(k·σ̂, `min_px`), k = 5: for
//!   Gaussian residuals a corner's residual length exceeds 5σ with probability e^(−12.5) ≈ 4·10⁻⁶,
//!   so in a thousand corners a false flag is rare, while a corner on a glare spot or a
//!   reflection (typically 1–5 px off) stands out;
//! - a view is dropped when more than `view_fraction` (half) of its detected corners are gross
//!   — beyond t, or left out in an earlier round (the share is of the view's detected points, not
//!   of those left) — its
//!   residuals are structured, not noise: mis-ordered corners, another board — or when its
//!   board is seen from behind while most views see it from the front (the corner order is
//!   mirrored: a flipped board or a detector order flip; the plane fits either way, so this is
//!   found from the pose, (R·ẑ)·t < 0, not from the residuals);
//! - otherwise corners above t are left out (their view stays).
//!
//! The worst view is dropped first and the camera recalibrated, then corners, until nothing new
//! is found (at most [`MAX_GROSS_ROUNDS`] rounds of corners; a view the last of them takes past
//! the share is still dropped).
//! Views whose RMS is high (above the Hampel threshold below) are *flagged*, never dropped:
//! the views with the highest RMS are often the oblique ones that pin down the focal length.
//! (On OpenCV's 320 × 240 `chess*.png` sample, dropping the 2 highest-RMS of 7 views moved fx
//! by 4 %.)
//!
//! # `--reject`: the RMS rule (off by default)
//! Repeatedly: with the per-view RMS errors eᵢ of the current calibration, the threshold is
//! `max(median(e) + k · 1.4826 · MAD(e), ratio_guard · median(e))` — the Hampel identifier
//! (1.4826 · MAD estimates σ for Gaussian data; k = 3 by default) with a guard: per-view RMS
//! values cluster tightly when every view is good (relative s.d. ≈ 1/√(2n) ≈ 7 % for n = 54
//! corners), so a view below 1.5 × the median is never dropped. The single worst view above the
//! threshold is dropped and the camera recalibrated, until none is above, fewer than
//! [`MIN_VIEWS`] would remain, or a third of the views are gone. Every dropped view is
//! reported with its error, the threshold and the round.
//!
//! # Degenerate view sets
//! Near-duplicate views (every common corner within [`DUPLICATE_PX`] RMS of an earlier view's:
//! copies of one photo, or photos of an unmoved board) are not used and are named (exit 3).
//! A set whose boards all have nearly one orientation (largest angle between two views' board
//! normals below [`MIN_ORIENTATION_SPREAD_DEG`]) cannot determine the focal length (Zhang:
//! parallel planes add no constraint) and is an error, as is a set with fewer than
//! [`MIN_VIEWS`] distinct views.
//!
//! # Implausible results are refused
//! A calibration whose overall RMS exceeds [`CalibrationOptions::max_rms_px`]
//! ([`MAX_PLAUSIBLE_RMS_PX`] = 2 px by default, `--max-rms-px`) is an error
//! ([`CalibrationError::ImplausibleRms`]), not a result: nothing is written, the message names
//! the RMS, the numbers OpenCV returned and what to check for the target (`--board`; for ChArUco
//! that it counts squares, not inner corners). Correctly found points on a flat target fit to
//! 0.1–0.5 px; an RMS of several px means the points do not match the board as given (a wrong
//! ChArUco `--board` gave 40–80 px and fx 10–860 px on OpenCV's 5 × 7 set, presented as a result
//! before). ChArUco views in which more than [`STRAY_MARKERS`] detected markers have ids beyond
//! the board's ⌊cols · rows / 2⌋ show a larger board and are not used
//! ([`ViewStatus::WrongBoard`]); with fewer than [`MIN_VIEWS`] views left that is the error.
//!
//! # Hold-out check
//! The views kept are split into two interleaved halves (1st, 3rd, … and 2nd, 4th, …), each
//! calibrated alone with the same flags, and the two models are compared on a grid over the
//! image with [`projection_difference`] (rays at infinity, implied rotation fitted as in mrcal)
//! **inside the observed region** (the union of the kept views' corner hulls; the rotation is
//! fitted there) and, separately, outside it. The verdict: the halves agree when the largest
//! difference inside is at most [`HOLDOUT_LIMIT_PX`]; otherwise a warning on the terminal and in
//! the report. Needs 2 × [`MIN_VIEWS`] views.
//!
//! # Projection uncertainty
//! See [`super::uncertainty`]: the covariance of every parameter (intrinsics and each view's
//! pose) propagated to the projection of points at a working distance, mrcal's method.
//!
//! # Conventions
//! Pixels as in [`crate::camera`]; board frame and corner order as in [`BoardGeometry`];
//! poses board → camera as OpenCV's rvec (rad) / tvec (mm).

use super::compare::{projection_difference, projection_difference_split, ProjectionDiff};
use super::images::{list_photos, load_gray, ImageLoadError};
use super::model::LensModel;
use super::region::ObservedRegion;
use super::uncertainty::{self, Covariance, UncertaintyMap};
use super::{BoardGeometry, CameraModel};
use crate::cv::{self, CalibFlags, CvCalibration, CvError};
use nalgebra::{Isometry3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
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
/// The hold-out verdict: largest difference of the two half-calibrations inside the observed
/// region (px) above which the calibration is reported as not reproducible.
pub const HOLDOUT_LIMIT_PX: f64 = 1.0;
/// `cornerSubPix` half-width bounds for the automatic window (px).
pub const SUBPIX_HALF_MIN: u32 = 2;
/// Largest half-width of the automatic `cornerSubPix` window (px; window 11 × 11).
pub const SUBPIX_HALF_MAX: u32 = 5;
/// `cornerSubPix` termination by default: 40 iterations or a step below 0.001 px. (OpenCV's
/// test recipe stops at 30 / 0.1 px, which leaves an already sub-pixel start — SB's corners —
/// practically unrefined: on one synthetic set of 12 views the projection error against the
/// truth was 0.18 px RMS with 0.1 px and 0.10 px with 0.001 px.)
pub const SUBPIX_MAX_ITER: u32 = 40;
/// Default `cornerSubPix` stopping step (px), with [`SUBPIX_MAX_ITER`].
pub const SUBPIX_EPS_PX: f64 = 0.001;
/// Fewest ChArUco corners for a view to be used (OpenCV's `calibrateCameraCharuco` needs 4).
pub const MIN_CHARUCO_CORNERS: usize = 4;
/// Detection stops with an error when none of the first this many photos shows the board.
pub const EARLY_STOP_VIEWS: usize = 8;
/// Two views whose common corners lie within this RMS distance (px) are near-duplicates.
pub const DUPLICATE_PX: f64 = 0.5;
/// Fewest common corners (share of the smaller view) for two views to be compared as duplicates.
pub const DUPLICATE_OVERLAP: f64 = 0.8;
/// Smallest spread of board orientations (°, largest angle between two views' board normals)
/// accepted. Photos of an unmoved board spread by hundredths of a degree; OpenCV's published
/// ChArUco set (4 views) spreads by 3.9° and determines fx to about 1 %. Between this and a
/// well-determined focal length the relative σ of fx decides ([`FOCAL_REL_SIGMA_WARN`]).
pub const MIN_ORIENTATION_SPREAD_DEG: f64 = 2.0;
/// Rounds of the gross-error loop that leave out a batch of corners (each recalibrates); views
/// are dropped in rounds of their own, one per round, while more than [`MIN_VIEWS`] remain.
pub const MAX_GROSS_ROUNDS: usize = 8;
/// A focal length whose relative standard deviation exceeds this is flagged as poorly determined.
pub const FOCAL_REL_SIGMA_WARN: f64 = 0.01;
/// Default limit of a plausible overall RMS reprojection error (px); above it the calibration is
/// refused ([`CalibrationError::ImplausibleRms`]). Points detected on a flat target fit the
/// model to 0.1–0.5 px (OpenCV's samples: 0.196 px chessboard, 0.18 px ChArUco; this crate's
/// synthetic sets with blur and noise: ≤ 0.2 px); blurred or large images reach about 1 px, and
/// the gross-error rule already leaves out corners beyond max(5σ̂, 0.5 px). An RMS of several
/// px means the points do not match the board as given: a wrong `--board` gives 40–50 px on
/// OpenCV's ChArUco set, a 61 × 61 `cornerSubPix` window on 22 px squares 8.3 px.
pub const MAX_PLAUSIBLE_RMS_PX: f64 = 2.0;
/// The square side (or pitch) of the board as OpenCV's calibration is given it, in a unit of
/// its own: the board's points are (c·25, r·25, 0) whatever `--square-mm` says, and the
/// translations OpenCV returns are scaled by `square_mm / 25` into mm. Projection is invariant
/// to a common scale of points and translations, so the intrinsics cannot depend on the unit;
/// OpenCV's solver did (its initialisation and stopping rule are not scale-free): on
/// `calib/opencv-left` a square of 25000 gave fx 538.555 and cx 329.257 instead of 532.809 and
/// 342.501, squares of 1e-5 or 1e6 an RMS of 0.46–0.77 px instead of 0.196. 25 is the unit in
/// which the default board (25 mm squares) was always solved, so its result is unchanged.
pub const SOLVER_SQUARE: f64 = 25.0;
/// Markers whose id lies beyond a ChArUco board's tolerated per view (a stray marker elsewhere
/// in the scene, a false detection); more mean the board is not the one given.
pub const STRAY_MARKERS: usize = 1;

/// The calibration target. `board` ([`CalibrationOptions::board`]) holds the point grid:
/// inner corners for a chessboard and a ChArUco board (its squares − 1), circle counts
/// (OpenCV's patternSize) for circle grids; `square_mm` the square side or the circle pitch.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Target {
    /// Chessboard (the default); the grid counts inner corners.
    #[default]
    Chessboard,
    /// Symmetric circle grid: circle (c, r) at (c·s, r·s).
    Circles,
    /// Asymmetric circle grid, OpenCV's layout: circle (j, i) at ((2j + i mod 2)·s, i·s), so s
    /// is the distance between neighbouring rows (half the centre distance along a row).
    AsymmetricCircles,
    /// ChArUco board of (cols + 1) × (rows + 1) squares; marker side and OpenCV dictionary.
    Charuco {
        /// Side of an ArUco marker (mm).
        marker_mm: f64,
        /// OpenCV's predefined ArUco dictionary value ([`crate::cv::aruco::dictionary_name`] names
        /// it).
        dictionary: i32,
    },
}

impl Target {
    /// The command-line name.
    pub fn name(&self) -> &'static str {
        match self {
            Target::Chessboard => "chessboard",
            Target::Circles => "circles",
            Target::AsymmetricCircles => "acircles",
            Target::Charuco { .. } => "charuco",
        }
    }

    /// What is counted in the grid size.
    pub fn points_name(&self) -> &'static str {
        match self {
            Target::Chessboard | Target::Charuco { .. } => "inner corners",
            _ => "circles",
        }
    }

    /// How `--board` counts this target's grid, for the message when no view shows it.
    pub fn counting_hint(&self) -> &'static str {
        match self {
            Target::Chessboard => {
                "a chessboard counts its inner corners, e.g. a chessboard of 10 × 7 squares is 9x6"
            }
            Target::Circles => {
                "a symmetric circle grid counts circles per row x rows (OpenCV's patternSize), e.g. 7x7 for 7 rows of 7 circles"
            }
            Target::AsymmetricCircles => {
                "an asymmetric circle grid counts circles per row x rows as OpenCV's patternSize does, e.g. 4x11 for OpenCV's acircles pattern (11 rows of 4 circles)"
            }
            Target::Charuco { .. } => {
                "a ChArUco board counts squares (OpenCV's sample board is 5x7), and --dictionary must be the board's"
            }
        }
    }

    /// Point positions in the board frame (mm), in the detector's order (ChArUco: by id).
    pub fn object_points_mm(&self, b: &BoardGeometry) -> Vec<Point3<f64>> {
        match self {
            Target::AsymmetricCircles => (0..b.inner_rows)
                .flat_map(|i| {
                    (0..b.inner_cols).map(move |j| {
                        Point3::new(
                            (2 * j + i % 2) as f64 * b.square_mm,
                            i as f64 * b.square_mm,
                            0.0,
                        )
                    })
                })
                .collect(),
            _ => b.object_points_mm(),
        }
    }

    /// "9x6 chessboard (inner corners)"-style description.
    pub fn describe(&self, b: &BoardGeometry) -> String {
        match self {
            Target::Charuco {
                marker_mm,
                dictionary,
            } => format!(
                "ChArUco {}x{} squares ({}x{} inner corners), {} mm squares, {} mm markers, {}",
                b.inner_cols + 1,
                b.inner_rows + 1,
                b.inner_cols,
                b.inner_rows,
                b.square_mm,
                marker_mm,
                cv::aruco::dictionary_name(*dictionary)
            ),
            Target::Chessboard => format!(
                "chessboard {}x{} inner corners, {} mm squares",
                b.inner_cols, b.inner_rows, b.square_mm
            ),
            Target::Circles => format!(
                "symmetric circle grid {}x{}, pitch {} mm",
                b.inner_cols, b.inner_rows, b.square_mm
            ),
            Target::AsymmetricCircles => format!(
                "asymmetric circle grid {}x{}, row spacing {} mm",
                b.inner_cols, b.inner_rows, b.square_mm
            ),
        }
    }
}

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
    /// The refiner's name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Refiner::CornerSubPix => "cornerSubPix",
            Refiner::Saddle => "saddle refinement (tendon-bench, no resampling)",
        }
    }

    /// The refiner's short name (table columns, file names).
    pub fn short(self) -> &'static str {
        match self {
            Refiner::CornerSubPix => "cornerSubPix",
            Refiner::Saddle => "saddle",
        }
    }
}

/// The RMS outlier-view rule of `--reject` (see the module docs).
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

/// The gross-error rule (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrossRule {
    /// Multiple of the robust residual σ̂ beyond which a corner is a gross error.
    pub k: f64,
    /// The threshold is never below this (px): a perfect synthetic set has σ̂ ≈ 0.02 px.
    pub min_px: f64,
    /// A view with more than this share of its corners beyond the threshold is dropped whole.
    pub view_fraction: f64,
}

impl Default for GrossRule {
    fn default() -> GrossRule {
        GrossRule {
            k: 5.0,
            min_px: 0.5,
            view_fraction: 0.5,
        }
    }
}

/// Everything that shapes a calibration run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationOptions {
    /// The target's point grid and its square side or pitch (mm); see [`Target`].
    pub board: BoardGeometry,
    /// The calibration target.
    pub target: Target,
    /// The chessboard detector.
    pub detector: Detector,
    /// The `cornerSubPix` window.
    pub subpix: SubPixWindow,
    /// OpenCV `CALIB_*` flags passed to the calibration.
    pub flags: CalibFlags,
    /// The lens model calibrated (OpenCV's radial–tangential or fisheye).
    pub lens: LensModel,
    /// The RMS outlier-view rule (`--reject`); `None` (default) drops no view for its RMS.
    pub rejection: Option<RejectionRule>,
    /// The gross-error rule; `None` keeps every detected corner (OpenCV's own recipe).
    pub gross: Option<GrossRule>,
    /// Run the hold-out check (two interleaved half-calibrations; see the module docs).
    pub holdout: bool,
    /// Refine `findChessboardCornersSB`'s corners (see the module docs).
    pub refine_sb: bool,
    /// The sub-pixel refinement of every detector's corners.
    pub refiner: Refiner,
    /// Refinement termination: (max iterations, step in px).
    pub subpix_criteria: (u32, f64),
    /// Working distance (mm, depth along the optical axis) of the projection-uncertainty map;
    /// `None`: the median depth of the kept boards.
    pub uncertainty_distance_mm: Option<f64>,
    /// Stop detection when none of the first [`EARLY_STOP_VIEWS`] photos shows the board.
    pub early_stop: bool,
    /// The calibration is refused when its overall RMS exceeds this (px);
    /// [`MAX_PLAUSIBLE_RMS_PX`] by default.
    pub max_rms_px: f64,
}

impl CalibrationOptions {
    /// Tendon-bench's defaults for `board`: chessboard, automatic detector and window, default
    /// flags, radial–tangential lens, gross-error rule on, `--reject` off, hold-out check on.
    pub fn new(board: BoardGeometry) -> CalibrationOptions {
        CalibrationOptions {
            board,
            target: Target::Chessboard,
            detector: Detector::Auto,
            subpix: SubPixWindow::Auto,
            flags: CalibFlags::default(),
            lens: LensModel::RadialTangential,
            rejection: None,
            gross: Some(GrossRule::default()),
            holdout: true,
            refine_sb: true,
            refiner: Refiner::CornerSubPix,
            subpix_criteria: (SUBPIX_MAX_ITER, SUBPIX_EPS_PX),
            uncertainty_distance_mm: None,
            early_stop: true,
            max_rms_px: MAX_PLAUSIBLE_RMS_PX,
        }
    }

    /// OpenCV's own test recipe (`modules/calib3d/misc/python/test/test_calibration.py`):
    /// classic detector, `cornerSubPix` 11 × 11 (half-width 5), flags 0, every view and corner
    /// kept.
    pub fn opencv_test_recipe(board: BoardGeometry) -> CalibrationOptions {
        CalibrationOptions {
            detector: Detector::Classic,
            subpix: SubPixWindow::HalfWidth(5),
            subpix_criteria: (30, 0.1),
            rejection: None,
            gross: None,
            ..CalibrationOptions::new(board)
        }
    }

    /// Board-frame positions of the target's points (mm).
    pub fn object_points_mm(&self) -> Vec<Point3<f64>> {
        self.target.object_points_mm(&self.board)
    }
}

/// How the points of a view were found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DetectMethod {
    /// `findChessboardCornersSB`, then `cornerSubPix` with this half-width if refined.
    SectorBased {
        /// `cornerSubPix` half-width (px); `None` when SB's corners were kept unrefined.
        half_window: Option<u32>,
    },
    /// Classic detector + `cornerSubPix` with this half-width; `fallback` when SB failed first.
    Classic {
        /// `cornerSubPix` half-width (px).
        half_window: u32,
        /// The sector-based detector ran first and found no board.
        fallback: bool,
    },
    /// `findCirclesGrid` (blob centres).
    CirclesGrid,
    /// `detectMarkers` + `interpolateCornersCharuco` with this many markers.
    Charuco {
        /// Number of ArUco markers detected in the view.
        markers: usize,
    },
}

/// What happened to one file.
#[derive(Debug, Clone, PartialEq)]
pub enum ViewStatus {
    /// The board was found.
    Ok,
    /// The image was read but the board was not found in it.
    NoBoard,
    /// The file could not be read as an image.
    Unreadable(ImageLoadError),
    /// The image size differs from the set's most frequent one.
    WrongSize {
        /// This image's size (width, height) in px.
        found: (u32, u32),
        /// The set's common size (width, height) in px.
        expected: (u32, u32),
    },
    /// The detector raised an error (its message).
    DetectorFailed(String),
    /// Not examined: detection stopped after the first photos showed no board.
    NotExamined,
    /// The view shows a target that is not the board given (ChArUco markers whose ids lie
    /// beyond the board's); why.
    WrongBoard(String),
}

impl ViewStatus {
    /// Short label: ok / no board / unreadable / wrong size / detector error / not examined.
    pub fn label(&self) -> &'static str {
        match self {
            ViewStatus::Ok => "ok",
            ViewStatus::NoBoard => "no board",
            ViewStatus::Unreadable(_) => "unreadable",
            ViewStatus::WrongSize { .. } => "wrong size",
            ViewStatus::DetectorFailed(_) => "detector error",
            ViewStatus::NotExamined => "not examined",
            ViewStatus::WrongBoard(_) => "wrong board",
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
            ViewStatus::DetectorFailed(m) | ViewStatus::WrongBoard(m) => m.clone(),
            ViewStatus::NotExamined => format!(
                "detection stopped: none of the first {EARLY_STOP_VIEWS} photos showed the board"
            ),
        }
    }
}

/// Detection result for one file.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewDetection {
    /// The image file.
    pub path: PathBuf,
    /// The file name (no folder), as the report names the view.
    pub name: String,
    /// Image size (width, height) in px; `None` when the file could not be read.
    pub size_px: Option<(u32, u32)>,
    /// Whether the board was found, or why not.
    pub status: ViewStatus,
    /// Detected points (empty unless the status is ok).
    pub corners_px: Vec<Point2<f64>>,
    /// Index of each detected point in [`CalibrationOptions::object_points_mm`] (0, 1, … for
    /// complete grids; ChArUco corner ids).
    pub ids: Vec<usize>,
    /// How the points were found (`None` unless the status is ok).
    pub method: Option<DetectMethod>,
    /// Smallest distance between grid-adjacent corners (complete grids only).
    pub min_spacing_px: Option<f64>,
}

/// Detections for a folder.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectionSet {
    /// One detection per file, in the order of the listed files.
    pub views: Vec<ViewDetection>,
    /// The common image size (the most frequent among readable files).
    pub image_size_px: Option<(u32, u32)>,
    /// Files without an image extension, not looked at.
    pub ignored_files: usize,
}

impl DetectionSet {
    /// Number of views with the board found ([`ViewStatus::Ok`]).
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
    /// The input path is not a folder.
    #[error("{path}: not a folder")]
    NotADirectory {
        /// The path given.
        path: PathBuf,
    },
    /// The folder could not be listed.
    #[error("{path}: cannot list: {message}")]
    Io {
        /// The folder.
        path: PathBuf,
        /// The I/O error.
        message: String,
    },
    /// The folder holds no image file.
    #[error("{dir}: no image files (.jpg, .png, …) in the folder{}", if *ignored > 0 { format!(" ({ignored} other files ignored)") } else { String::new() })]
    NoImages {
        /// The folder.
        dir: PathBuf,
        /// Files without an image extension that were skipped.
        ignored: usize,
    },
    /// No readable view shows the board.
    #[error("board {cols}x{rows} ({what}) was not found in {}{}; check --board and --pattern: {hint}", if *readable == 1 { "the 1 readable view".to_string() } else { format!("any of the {readable} readable views") }, if *not_examined > 0 { format!(" (detection stopped there: {} not examined)", plural(*not_examined, "more photo")) } else { String::new() })]
    NoBoard {
        /// Points of the grid along a row, as given (`--board`).
        cols: u32,
        /// Points of the grid along a column, as given.
        rows: u32,
        /// What the grid counts ("inner corners" or "circles").
        what: &'static str,
        /// Views read successfully (with or without the board).
        readable: usize,
        /// Photos not examined after the early stop ([`EARLY_STOP_VIEWS`]).
        not_examined: usize,
        /// How to count the grid of the target given ([`Target::counting_hint`]).
        hint: &'static str,
    },
    /// Fewer than [`MIN_VIEWS`] views show the board.
    #[error("only {}, at least {required} are needed:\n{summary}", plural(*usable, "usable view"))]
    TooFewViews {
        /// Views with the board found.
        usable: usize,
        /// Views needed ([`MIN_VIEWS`]).
        required: usize,
        /// One line per file: its name, status and detail.
        summary: String,
    },
    /// After removing near-duplicate views, fewer than [`MIN_VIEWS`] remain.
    #[error("only {}, at least {required} are needed: {detail}. Identical views leave the focal length undetermined; take photos with the board moved and tilted between them", plural(*distinct, "distinct view"))]
    Duplicates {
        /// Views left after removing near-duplicates.
        distinct: usize,
        /// Views needed ([`MIN_VIEWS`]).
        required: usize,
        /// Which views repeat which, and the duplicate distance used.
        detail: String,
    },
    /// The board orientations spread less than [`MIN_ORIENTATION_SPREAD_DEG`].
    #[error("the views cannot determine the focal length: the board orientations differ by at most {spread_deg:.2}° (need ≥ {MIN_ORIENTATION_SPREAD_DEG}°; parallel boards add no constraint). Tilt the board 20–40° in different directions between photos")]
    NoTiltVariety {
        /// Largest angle between two views' board normals (°).
        spread_deg: f64,
    },
    /// The views show another board than the one given (ChArUco marker ids beyond its count).
    #[error("{detail}")]
    WrongBoard {
        /// Which views, which ids, and what the board given holds.
        detail: String,
    },
    /// The calibration's RMS exceeds [`CalibrationOptions::max_rms_px`]: the points do not fit
    /// the board as given. Nothing is written.
    #[error("calibration refused: RMS reprojection error {rms_px:.3} px over {views} views ({points} points) is above {limit_px} px (--max-rms-px): implausible for a flat target whose points were found correctly (sharp photos give 0.1–0.5 px). The points do not fit the board as given — {hint}. Its numbers (fx {fx_px:.2} px, fy {fy_px:.2} px, views {view_rms}) are not a calibration; nothing was written")]
    ImplausibleRms {
        /// The overall RMS (px).
        rms_px: f64,
        /// The limit (px).
        limit_px: f64,
        /// Views in the calibration.
        views: usize,
        /// Points in the calibration.
        points: usize,
        /// The focal lengths returned (px).
        fx_px: f64,
        /// See `fx_px`.
        fy_px: f64,
        /// The range of the per-view RMS, "0.1–0.3 px RMS".
        view_rms: String,
        /// What to check, for the target given.
        hint: String,
    },
    /// A fixed `cornerSubPix` window wider than the corner spacing of some views.
    #[error("invalid parameter subpix_window = {half}: the {w} × {w} px cornerSubPix window is wider than the corner spacing in {n} of {of} views ({list}; the refined corners' smallest spacing, as the views table gives it): it takes in the neighbouring squares' edges and pulls the corners off them; use auto, which keeps the full window within half the spacing{fit}", w = 2 * half + 1, n = views.len())]
    SubPixWindow {
        /// The half-width given (px).
        half: u32,
        /// "name spacing px" of each view concerned (at most 5 named).
        list: String,
        /// The views concerned.
        views: Vec<String>,
        /// Views with a measured spacing.
        of: usize,
        /// ", or at most --subpix-window-px h" when a fixed window fits.
        fit: String,
    },
    /// OpenCV's calibration returned an error.
    #[error("OpenCV calibration of {views} views failed: {source}")]
    OpenCv {
        /// Views given to the calibration.
        views: usize,
        /// OpenCV's error.
        source: CvError,
    },
    /// The calibration returned non-finite parameters.
    #[error(
        "calibration of {views} views gave non-finite parameters (degenerate views?): {detail}"
    )]
    Degenerate {
        /// Views given to the calibration.
        views: usize,
        /// The camera model and RMS returned.
        detail: String,
    },
}

/// "1 view", "2 views": `n` and `noun`, plural with an "s" unless `n` is 1.
pub fn plural(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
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
    let (paths, ignored) = list_photos(dir).map_err(|e| CalibrationError::Io {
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
/// most frequent one. With [`CalibrationOptions::early_stop`], the first
/// [`EARLY_STOP_VIEWS`] files are detected first; when none of them shows the board (and at
/// least one could be read), the rest are marked [`ViewStatus::NotExamined`].
pub fn detect_paths(paths: &[PathBuf], opts: &CalibrationOptions) -> DetectionSet {
    let first = if opts.early_stop {
        EARLY_STOP_VIEWS.min(paths.len())
    } else {
        paths.len()
    };
    let mut views: Vec<ViewDetection> = paths[..first]
        .par_iter()
        .map(|p| detect_one(p, opts))
        .collect();
    let none_found = !views.iter().any(|v| v.status == ViewStatus::Ok)
        && views.iter().any(|v| v.status == ViewStatus::NoBoard);
    if none_found {
        views.extend(paths[first..].iter().map(|p| ViewDetection {
            status: ViewStatus::NotExamined,
            ..empty_detection(p)
        }));
    } else {
        views.extend(
            paths[first..]
                .par_iter()
                .map(|p| detect_one(p, opts))
                .collect::<Vec<_>>(),
        );
    }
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
                v.ids.clear();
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

fn empty_detection(path: &Path) -> ViewDetection {
    ViewDetection {
        path: path.to_path_buf(),
        name: path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        size_px: None,
        status: ViewStatus::NoBoard,
        corners_px: Vec::new(),
        ids: Vec::new(),
        method: None,
        min_spacing_px: None,
    }
}

fn detect_one(path: &Path, opts: &CalibrationOptions) -> ViewDetection {
    let mut v = empty_detection(path);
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

    let all = |c: Vec<Point2<f64>>, m: DetectMethod| -> Found {
        let n = c.len();
        Some((c, (0..n).collect(), m))
    };
    let result: Result<Found, Failure> = (|| match opts.target {
        Target::Circles | Target::AsymmetricCircles => {
            let symmetric = opts.target == Target::Circles;
            Ok(cv::find_circles_grid(&img, pattern, symmetric)?
                .and_then(|c| all(c, DetectMethod::CirclesGrid)))
        }
        Target::Charuco {
            marker_mm,
            dictionary,
        } => detect_charuco_view(&img, &b, marker_mm, dictionary),
        Target::Chessboard => {
            if opts.detector != Detector::Classic {
                if let Some(c) = cv::find_chessboard_corners_sb(&img, pattern, false, false)? {
                    if !opts.refine_sb {
                        return Ok(all(c, DetectMethod::SectorBased { half_window: None }));
                    }
                    let h = half_window(&c);
                    let fine = refine(&c, h)?;
                    return Ok(all(
                        fine,
                        DetectMethod::SectorBased {
                            half_window: Some(h),
                        },
                    ));
                }
                if opts.detector == Detector::SectorBased {
                    return Ok(None);
                }
            }
            let fallback = opts.detector == Detector::Auto;
            let Some(coarse) = cv::find_chessboard_corners(&img, pattern, fallback)? else {
                return Ok(None);
            };
            let h = half_window(&coarse);
            let fine = refine(&coarse, h)?;
            Ok(all(
                fine,
                DetectMethod::Classic {
                    half_window: h,
                    fallback,
                },
            ))
        }
    })();
    match result {
        Ok(Some((c, ids, m))) => {
            v.min_spacing_px = min_corner_spacing_px(&c, b.inner_cols, b.inner_rows);
            v.corners_px = c;
            v.ids = ids;
            v.method = Some(m);
            v.status = ViewStatus::Ok;
        }
        Ok(None) => v.status = ViewStatus::NoBoard,
        Err(Failure::Cv(e)) => {
            // OpenCV's messages end in a line break; one line each in the report and on stderr.
            let m = e
                .to_string()
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ");
            v.status = ViewStatus::DetectorFailed(m)
        }
        Err(Failure::WrongBoard(why)) => v.status = ViewStatus::WrongBoard(why),
    }
    v
}

/// A view's points, their object-point ids and how they were found; `None`: no board.
type Found = Option<(Vec<Point2<f64>>, Vec<usize>, DetectMethod)>;

/// Why a view's detection failed: OpenCV's error, or another board in the view.
enum Failure {
    Cv(CvError),
    WrongBoard(String),
}

impl From<CvError> for Failure {
    fn from(e: CvError) -> Failure {
        Failure::Cv(e)
    }
}

/// ChArUco detection of a board of (cols + 1) × (rows + 1) squares.
fn detect_charuco_view(
    img: &image::GrayImage,
    b: &BoardGeometry,
    marker_mm: f64,
    dictionary: i32,
) -> Result<Found, Failure> {
    let spec = cv::aruco::CharucoSpec {
        squares_x: b.inner_cols + 1,
        squares_y: b.inner_rows + 1,
        square_mm: b.square_mm,
        marker_mm,
        dictionary,
    };
    let d = cv::aruco::detect_charuco(img, &spec)?;
    if let Some(why) = foreign_markers(&d.marker_ids, &spec) {
        return Err(Failure::WrongBoard(why));
    }
    let n = b.corner_count();
    if d.ids.len() < MIN_CHARUCO_CORNERS || d.ids.iter().any(|&i| i >= n) {
        return Ok(None);
    }
    Ok(Some((
        d.corners_px,
        d.ids,
        DetectMethod::Charuco { markers: d.markers },
    )))
}

/// Markers a ChArUco board of `squares_x × squares_y` squares holds: one on every other square,
/// ids 0 … ⌊squares_x · squares_y / 2⌋ − 1 (OpenCV's `CharucoBoard::create`).
pub fn charuco_marker_count(squares_x: u32, squares_y: u32) -> usize {
    (squares_x * squares_y / 2) as usize
}

/// Why detected marker ids show another board than `spec`, when more than [`STRAY_MARKERS`]
/// lie beyond its ids.
fn foreign_markers(ids: &[usize], spec: &cv::aruco::CharucoSpec) -> Option<String> {
    let n = charuco_marker_count(spec.squares_x, spec.squares_y);
    let beyond: Vec<usize> = ids.iter().copied().filter(|&i| i >= n).collect();
    if beyond.len() <= STRAY_MARKERS {
        return None;
    }
    let top = beyond.iter().max().copied().unwrap_or(0);
    Some(format!(
        "{} of {} markers have ids beyond the board's (up to {top}), but a ChArUco board of --board {}x{} squares holds {n} markers, ids 0–{}: the board is larger than given. --board counts squares (OpenCV's sample board is 5x7), not inner corners as for a chessboard",
        beyond.len(),
        ids.len(),
        spec.squares_x,
        spec.squares_y,
        n.saturating_sub(1)
    ))
}

/// A view in the final calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct UsedView {
    /// Index into [`DetectionSet::views`].
    pub view: usize,
    /// File name of the view.
    pub name: String,
    /// RMS reprojection error over the view's corners used (px).
    pub rms_px: f64,
    /// Board → camera rotation as a Rodrigues vector (rad), with `tvec_mm`.
    pub rvec: Vector3<f64>,
    /// Board → camera translation (mm).
    pub tvec_mm: Vector3<f64>,
    /// Positions (into the view's detected points) of the points used; the others were gross
    /// errors ([`Calibration::rejected_corners`]).
    pub points: Vec<usize>,
    /// Residual (detected − reprojected, px) of every detected point of the view, used or not.
    pub residuals_px: Vec<nalgebra::Vector2<f64>>,
}

impl UsedView {
    /// The view's pose as an isometry, board → camera (mm).
    pub fn board_to_camera(&self) -> Isometry3<f64> {
        let r = Rotation3::new(self.rvec);
        Isometry3::from_parts(
            Translation3::from(self.tvec_mm),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }
}

/// Why a view was left out.
#[derive(Debug, Clone, PartialEq)]
pub enum DropReason {
    /// More than the rule's share of its detected points gross: beyond the gross threshold, or
    /// left out as gross corners in an earlier round.
    Structured {
        /// Points of the view used in the round and beyond its gross threshold.
        gross: usize,
        /// Points of the view left out in earlier rounds.
        earlier: usize,
        /// Points detected in the view.
        points: usize,
    },
    /// Board seen from behind while most views see its front (mirrored corner order).
    SeenFromBehind,
    /// `--reject`: RMS above the Hampel threshold.
    RmsOutlier,
}

/// A view removed by the gross-error rule or by `--reject`.
#[derive(Debug, Clone, PartialEq)]
pub struct DroppedView {
    /// Index into [`DetectionSet::views`].
    pub view: usize,
    /// File name of the view.
    pub name: String,
    /// Its RMS in the calibration it was dropped from.
    pub rms_px: f64,
    /// Median per-view RMS of that calibration.
    pub median_px: f64,
    /// The threshold applied: the per-corner gross threshold, or `--reject`'s RMS threshold.
    pub threshold_px: f64,
    /// 1 for the first view dropped.
    pub round: usize,
    /// Why it was dropped.
    pub reason: DropReason,
}

impl DroppedView {
    /// One line naming the error and its numbers.
    pub fn describe(&self) -> String {
        match &self.reason {
            DropReason::Structured {
                gross,
                earlier,
                points,
            } => format!(
                "{}: dropped (gross error, round {}): {} of its {points} points gross{} (RMS {:.3} px, median view {:.3} px) — mis-ordered corners or another board",
                self.name,
                self.round,
                gross + earlier,
                gross_split(*gross, *earlier, self.threshold_px),
                self.rms_px,
                self.median_px
            ),
            DropReason::SeenFromBehind => format!(
                "{}: dropped (gross error, round {}): the board is seen from behind while the other views see its front — the corner order is mirrored (flipped board or detector order flip); RMS {:.3} px",
                self.name, self.round, self.rms_px
            ),
            DropReason::RmsOutlier => format!(
                "{}: dropped by --reject (round {}): RMS {:.3} px > threshold {:.3} px (median {:.3} px)",
                self.name, self.round, self.rms_px, self.threshold_px, self.median_px
            ),
        }
    }
}

/// How a dropped view's gross points divide: ` (off by more than t px)`, or with points left
/// out in earlier rounds ` (n off by more than t px, m left out in earlier rounds)`.
fn gross_split(now: usize, earlier: usize, threshold_px: f64) -> String {
    if earlier == 0 {
        format!(" (off by more than {threshold_px:.3} px)")
    } else {
        format!(
            " ({now} off by more than {threshold_px:.3} px, {earlier} left out in earlier rounds)"
        )
    }
}

/// A point left out as a gross error (its view stays).
#[derive(Debug, Clone, PartialEq)]
pub struct RejectedCorner {
    /// Index into [`DetectionSet::views`].
    pub view: usize,
    /// File name of the view.
    pub name: String,
    /// Position in the view's detected points.
    pub index: usize,
    /// The point's object-point id (index into [`CalibrationOptions::object_points_mm`]).
    pub id: usize,
    /// The detected position (px).
    pub at_px: Point2<f64>,
    /// Residual length when it was rejected (px).
    pub residual_px: f64,
    /// The gross threshold it exceeded (px).
    pub threshold_px: f64,
}

/// A view kept but pointed out in the report.
#[derive(Debug, Clone, PartialEq)]
pub struct FlaggedView {
    /// Index into [`DetectionSet::views`].
    pub view: usize,
    /// File name of the view.
    pub name: String,
    /// The view's RMS reprojection error in the final calibration (px).
    pub rms_px: f64,
    /// The Hampel threshold `max(median + 3·1.4826·MAD, 1.5·median)` of the final per-view RMS.
    pub threshold_px: f64,
}

/// A view not used because it repeats an earlier one.
#[derive(Debug, Clone, PartialEq)]
pub struct DuplicateView {
    /// Index into [`DetectionSet::views`].
    pub view: usize,
    /// File name of the view.
    pub name: String,
    /// The earlier view it repeats.
    pub of: String,
    /// RMS distance between their common points (px).
    pub rms_px: f64,
}

/// The gross-error summary of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct GrossSummary {
    /// The rule applied.
    pub rule: GrossRule,
    /// Robust residual σ̂ (px) of the final calibration (1.4826 · MAD of all components).
    pub sigma_px: f64,
    /// The threshold of the final round (px).
    pub threshold_px: f64,
    /// Rounds run (each dropped a view or a batch of corners; at most [`MAX_GROSS_ROUNDS`] of
    /// corners).
    pub rounds: usize,
}

/// Standard deviations of the intrinsics, from tendon-bench's covariance
/// ([`super::uncertainty`]; residual variance Σ‖r‖²/(2N − P) over the N points' 2N coordinates).
/// OpenCV's `stdDeviationsIntrinsics` divide by N − P instead and are ≈ √2 larger; they are kept
/// in [`StdDevs::opencv`].
#[derive(Debug, Clone, PartialEq)]
pub struct StdDevs {
    /// σ of fx (px).
    pub fx_px: f64,
    /// σ of fy (px).
    pub fy_px: f64,
    /// σ of cx (px).
    pub cx_px: f64,
    /// σ of cy (px).
    pub cy_px: f64,
    /// (name, σ) of each estimated distortion coefficient, OpenCV's order.
    pub distortion: Vec<(&'static str, f64)>,
    /// In OpenCV's `stdDeviationsIntrinsics` layout: (fx, fy, cx, cy, k₁, k₂, p₁, p₂, k₃, k₄, k₅,
    /// k₆, s₁…s₄, τx, τy), 0 for fixed parameters; for fisheye (fx, fy, cx, cy, k₁ … k₄).
    pub raw: Vec<f64>,
    /// OpenCV's own `stdDeviationsIntrinsics` (empty for fisheye, which returns none).
    pub opencv: Vec<f64>,
    /// Where the values come from: `"OpenCV"` or tendon-bench's covariance formula.
    pub source: &'static str,
}

/// Corner coverage of the image by the views kept.
#[derive(Debug, Clone, PartialEq)]
pub struct Coverage {
    /// Grid cells along the image width ([`COVERAGE_CELLS_X`]).
    pub cells_x: u32,
    /// Grid cells along the image height (from the aspect ratio).
    pub cells_y: u32,
    /// Corner count per cell, row-major.
    pub counts: Vec<u32>,
    /// Share of cells holding at least one corner.
    pub fraction: f64,
}

/// The hold-out comparison.
#[derive(Debug, Clone, PartialEq)]
// One value per calibration (`Calibration::holdout`), never stored in bulk: boxing `Done` to
// shrink `Skipped` would save nothing and cost every reader a `Box` in its patterns.
#[allow(clippy::large_enum_variant)]
pub enum HoldOut {
    /// Both halves were calibrated and compared.
    Done {
        /// The view names of each half (1st, 3rd, … and 2nd, 4th, …).
        halves: [Vec<String>; 2],
        /// The camera calibrated from each half.
        cameras: [CameraModel; 2],
        /// Each half-calibration's RMS reprojection error (px).
        rms_px: [f64; 2],
        /// Inside the observed region, the implied rotation fitted there (the verdict's number).
        inside: ProjectionDiff,
        /// Outside the observed region, with the same rotation (`None` when the region covers
        /// the whole grid).
        outside: Option<ProjectionDiff>,
        /// Whole image, rotation fitted over the whole image.
        diff: ProjectionDiff,
        /// Whole image, without any fit.
        diff_raw: ProjectionDiff,
        /// `inside.max_px ≤ limit_px`.
        agrees: bool,
        /// The verdict's limit ([`HOLDOUT_LIMIT_PX`], px).
        limit_px: f64,
    },
    /// Not run, or the halves could not be compared; the reason.
    Skipped(String),
}

/// Wall time of the stages of [`calibrate`] (s). Only `calibrate_s` is the work of OpenCV's
/// recipe (one `calibrateCameraExtended`); the rest is tendon-bench's report work.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CalibrationTiming {
    /// The first calibration, of every usable view.
    pub calibrate_s: f64,
    /// The recalibrations of the gross-error loop and of `--reject`.
    pub rejection_s: f64,
    /// Recalibrations run by the gross-error loop and `--reject`.
    pub rejection_calibrations: usize,
    /// The two half-calibrations of the hold-out check and their comparison.
    pub holdout_s: f64,
    /// Covariance and projection-uncertainty map.
    pub uncertainty_s: f64,
}

/// A finished calibration and its report data.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The calibrated camera.
    pub camera: CameraModel,
    /// OpenCV's overall RMS reprojection error over the points kept (px).
    pub rms_px: f64,
    /// The options the calibration ran with.
    pub options: CalibrationOptions,
    /// The views in the final calibration.
    pub used: Vec<UsedView>,
    /// Views dropped by the gross-error rule or `--reject`, in order.
    pub dropped: Vec<DroppedView>,
    /// Points left out as gross errors.
    pub rejected_corners: Vec<RejectedCorner>,
    /// Views kept but with a high RMS (Hampel threshold).
    pub flagged: Vec<FlaggedView>,
    /// Views not used because they repeat an earlier one.
    pub duplicates: Vec<DuplicateView>,
    /// The gross-error summary; `None` when the rule is off.
    pub gross: Option<GrossSummary>,
    /// Why the rejection loop stopped with a view still above the threshold, if it did.
    pub rejection_note: Option<String>,
    /// Warnings about the result (poorly determined focal length, …).
    pub warnings: Vec<String>,
    /// Largest angle between two kept views' board normals (°).
    pub orientation_spread_deg: f64,
    /// Standard deviations of the intrinsics.
    pub std_devs: StdDevs,
    /// Corner coverage of the image by the kept views.
    pub coverage: Coverage,
    /// The observed region: union of the kept views' corner hulls (px).
    pub region: ObservedRegion,
    /// The hold-out check's result.
    pub holdout: HoldOut,
    /// Covariance of the intrinsics and view poses; `None` when JᵀJ is singular or there are no
    /// more residuals than parameters.
    pub covariance: Option<Covariance>,
    /// Projection-uncertainty map at the working distance ([`super::uncertainty`]); `None` without
    /// a covariance or when it cannot be computed.
    pub uncertainty: Option<UncertaintyMap>,
    /// Wall time of the stages.
    pub timing: CalibrationTiming,
}

/// One view's points as given to OpenCV: (view index, positions into its detected points).
type Selection = Vec<(usize, Vec<usize>)>;

fn run_cv(
    set: &DetectionSet,
    sel: &Selection,
    opts: &CalibrationOptions,
) -> Result<CvCalibration, CalibrationError> {
    let size = set.image_size_px.expect("usable views imply an image size");
    // OpenCV solves with the board in a fixed unit (see [`SOLVER_SQUARE`]); only the
    // translations carry the square's size, scaled back to mm below.
    let internal = BoardGeometry {
        square_mm: SOLVER_SQUARE,
        ..opts.board
    };
    let grid = opts.target.object_points_mm(&internal);
    let objects: Vec<Vec<Point3<f64>>> = sel
        .iter()
        .map(|(v, pts)| pts.iter().map(|&k| grid[set.views[*v].ids[k]]).collect())
        .collect();
    let points: Vec<Vec<Point2<f64>>> = sel
        .iter()
        .map(|(v, pts)| pts.iter().map(|&k| set.views[*v].corners_px[k]).collect())
        .collect();
    let mut c = cv::calibrate_camera(&objects, &points, size, opts.flags, opts.lens, None)
        .map_err(|source| CalibrationError::OpenCv {
            views: sel.len(),
            source,
        })?;
    let to_mm = opts.board.square_mm / SOLVER_SQUARE;
    c.tvecs.iter_mut().for_each(|t| *t *= to_mm);
    for pose in c.std_extrinsics.chunks_mut(6) {
        pose.iter_mut().skip(3).for_each(|t| *t *= to_mm);
    }
    let k = &c.camera;
    let finite = [k.fx_px, k.fy_px, k.cx_px, k.cy_px, c.rms_px]
        .iter()
        .chain(k.distortion.to_opencv().iter())
        .all(|v| v.is_finite());
    if !finite || k.fx_px <= 0.0 || k.fy_px <= 0.0 {
        return Err(CalibrationError::Degenerate {
            views: sel.len(),
            detail: format!("{k:?}, rms {}", c.rms_px),
        });
    }
    Ok(c)
}

/// Residuals (detected − reprojected) of every detected point of the selected views, and the
/// projection Jacobians of the points used.
struct Evaluation {
    /// Per selected view: residual of each detected point.
    residuals: Vec<Vec<nalgebra::Vector2<f64>>>,
    /// Per selected view: RMS over the points used.
    rms: Vec<f64>,
    /// Per selected view: the Jacobian rows of the points used.
    jacobians: Vec<nalgebra::DMatrix<f64>>,
    /// Per selected view: residuals of the points used, as a flat vector (u, v, …).
    used_residuals: Vec<nalgebra::DVector<f64>>,
}

fn evaluate(
    set: &DetectionSet,
    sel: &Selection,
    opts: &CalibrationOptions,
    c: &CvCalibration,
) -> Result<Evaluation, CalibrationError> {
    let grid = opts.object_points_mm();
    let mut ev = Evaluation {
        residuals: Vec::new(),
        rms: Vec::new(),
        jacobians: Vec::new(),
        used_residuals: Vec::new(),
    };
    for (j, (vi, pts)) in sel.iter().enumerate() {
        let v = &set.views[*vi];
        let obj: Vec<Point3<f64>> = v.ids.iter().map(|&i| grid[i]).collect();
        let p = cv::project_points_jacobian(&c.camera, &obj, &c.rvecs[j], &c.tvecs[j]).map_err(
            |source| CalibrationError::OpenCv {
                views: sel.len(),
                source,
            },
        )?;
        let res: Vec<nalgebra::Vector2<f64>> = v
            .corners_px
            .iter()
            .zip(&p.points_px)
            .map(|(d, q)| d - q)
            .collect();
        let ss: f64 = pts.iter().map(|&k| res[k].norm_squared()).sum();
        ev.rms.push((ss / pts.len().max(1) as f64).sqrt());
        let cols = p.jacobian.ncols();
        let mut jac = nalgebra::DMatrix::zeros(2 * pts.len(), cols);
        let mut r = nalgebra::DVector::zeros(2 * pts.len());
        for (row, &k) in pts.iter().enumerate() {
            jac.row_mut(2 * row).copy_from(&p.jacobian.row(2 * k));
            jac.row_mut(2 * row + 1)
                .copy_from(&p.jacobian.row(2 * k + 1));
            r[2 * row] = res[k].x;
            r[2 * row + 1] = res[k].y;
        }
        ev.residuals.push(res);
        ev.jacobians.push(jac);
        ev.used_residuals.push(r);
    }
    Ok(ev)
}

fn median(v: &[f64]) -> f64 {
    crate::numeric::stats::median(&mut v.to_vec())
}

/// Robust σ of residual components: 1.4826 · MAD about the median.
pub fn robust_sigma(components: &[f64]) -> f64 {
    let m = median(components);
    let dev: Vec<f64> = components.iter().map(|x| (x - m).abs()).collect();
    MAD_TO_SIGMA * median(&dev)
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

/// Near-duplicates among `ok` (file order): a view whose common points with an earlier kept
/// view are within [`DUPLICATE_PX`] RMS repeats it.
fn find_duplicates(set: &DetectionSet, ok: &[usize]) -> Vec<DuplicateView> {
    let mut kept: Vec<usize> = Vec::new();
    let mut dups = Vec::new();
    for &i in ok {
        let a = &set.views[i];
        let mut dup = None;
        for &j in &kept {
            let b = &set.views[j];
            let mut ss = 0.0;
            let mut n = 0usize;
            for (ka, ida) in a.ids.iter().enumerate() {
                if let Some(kb) = b.ids.iter().position(|x| x == ida) {
                    ss += (a.corners_px[ka] - b.corners_px[kb]).norm_squared();
                    n += 1;
                }
            }
            let need = (DUPLICATE_OVERLAP * a.ids.len().min(b.ids.len()) as f64).ceil() as usize;
            if n >= need.max(MIN_CHARUCO_CORNERS) {
                let rms = (ss / n as f64).sqrt();
                if rms < DUPLICATE_PX {
                    dup = Some((j, rms));
                    break;
                }
            }
        }
        match dup {
            Some((j, rms)) => dups.push(DuplicateView {
                view: i,
                name: a.name.clone(),
                of: set.views[j].name.clone(),
                rms_px: rms,
            }),
            None => kept.push(i),
        }
    }
    dups
}

/// Board normal R·ẑ of a pose in the camera frame, and whether the board's front faces the
/// camera (OpenCV's board frame: z = x × y points away from the camera for a front view).
fn normal_and_front(rvec: &Vector3<f64>, tvec: &Vector3<f64>) -> (Vector3<f64>, bool) {
    let n = Rotation3::new(*rvec) * Vector3::z();
    (n, n.dot(tvec) > 0.0)
}

/// Largest angle (°) between two board normals (orientation taken up to sign).
fn orientation_spread_deg(normals: &[Vector3<f64>]) -> f64 {
    let mut m: f64 = 0.0;
    for (i, a) in normals.iter().enumerate() {
        for b in &normals[i + 1..] {
            let c = a.dot(b).abs().clamp(0.0, 1.0);
            m = m.max(c.acos().to_degrees());
        }
    }
    m
}

/// Calibrates from detections: OpenCV calibration, gross-error rejection (and `--reject`),
/// degeneracy checks, uncertainty and report data.
pub fn calibrate(
    set: &DetectionSet,
    opts: &CalibrationOptions,
) -> Result<Calibration, CalibrationError> {
    let ok = usable_views(set, opts)?;
    let (duplicates, active) = distinct_views(set, &ok)?;
    let window_warning = subpix_window_check(set, &active, opts)?;
    let sel: Selection = active
        .iter()
        .map(|&i| (i, (0..set.views[i].corners_px.len()).collect()))
        .collect();
    let mut timing = CalibrationTiming::default();
    let t0 = Instant::now();
    let result = run_cv(set, &sel, opts)?;
    timing.calibrate_s = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let ev = evaluate(set, &sel, opts, &result)?;
    let mut rej = Rejection {
        set,
        opts,
        sel,
        result,
        ev,
        dropped: Vec::new(),
        rejected_corners: Vec::new(),
        calibrations: 0,
    };
    let gross = match opts.gross {
        Some(rule) => Some(rej.gross_errors(rule)?),
        None => None,
    };
    let rejection_note = match opts.rejection {
        Some(rule) => rej.rms_outliers(rule)?,
        None => None,
    };
    timing.rejection_s = t0.elapsed().as_secs_f64();
    timing.rejection_calibrations = rej.calibrations;
    let Rejection {
        sel,
        result,
        ev,
        dropped,
        rejected_corners,
        ..
    } = rej;
    plausible(set, &sel, opts, &result, &ev)?;
    // Orientation variety.
    let normals: Vec<Vector3<f64>> = (0..sel.len())
        .map(|j| normal_and_front(&result.rvecs[j], &result.tvecs[j]).0)
        .collect();
    let spread = orientation_spread_deg(&normals);
    if spread < MIN_ORIENTATION_SPREAD_DEG {
        return Err(CalibrationError::NoTiltVariety { spread_deg: spread });
    }
    let used = used_views(set, &sel, &result, &ev);
    let flagged = flag_views(&used, &ev.rms);
    let region = ObservedRegion::from_views(used.iter().map(|u| {
        u.points
            .iter()
            .map(|&k| set.views[u.view].corners_px[k])
            .collect()
    }));
    let coverage = coverage(set, &used);
    // Covariance and projection uncertainty.
    let t0 = Instant::now();
    let (covariance, uncertainty_map) = uncertainty_of(&result, opts, &ev, &used, &region);
    timing.uncertainty_s = t0.elapsed().as_secs_f64();
    let std_devs = match covariance.as_ref() {
        Some(c) => std_devs_from(c, &result),
        None => std_devs_opencv(&result, opts.flags.rational),
    };
    let mut warnings: Vec<String> = window_warning.into_iter().collect();
    warnings.extend(focal_warning(&std_devs, &result.camera));
    let t0 = Instant::now();
    let holdout = hold_out(set, &sel, opts, &region)?;
    timing.holdout_s = t0.elapsed().as_secs_f64();
    warnings.extend(holdout_warning(&holdout));
    Ok(Calibration {
        camera: result.camera,
        rms_px: result.rms_px,
        options: *opts,
        used,
        dropped,
        rejected_corners,
        flagged,
        duplicates,
        gross,
        rejection_note,
        warnings,
        orientation_spread_deg: spread,
        std_devs,
        coverage,
        region,
        holdout,
        covariance,
        uncertainty: uncertainty_map,
        timing,
    })
}

/// The `cornerSubPix` window against each view's corner spacing s (the refined corners'): a
/// full window 2h + 1 wider than s is refused when the half-width was given
/// ([`SubPixWindow::HalfWidth`]); wider than s/2 (what [`auto_half_window`] keeps, except at its
/// lower bound on boards with corners under 10 px apart) is the returned warning.
fn subpix_window_check(
    set: &DetectionSet,
    active: &[usize],
    opts: &CalibrationOptions,
) -> Result<Option<String>, CalibrationError> {
    let windows: Vec<(&ViewDetection, u32, f64)> = active
        .iter()
        .map(|&i| &set.views[i])
        .filter_map(|v| {
            let h = match v.method? {
                DetectMethod::SectorBased {
                    half_window: Some(h),
                }
                | DetectMethod::Classic { half_window: h, .. } => h,
                _ => return None,
            };
            Some((v, h, v.min_spacing_px?))
        })
        .collect();
    let list = |over: &[&(&ViewDetection, u32, f64)]| {
        let mut l: Vec<String> = over
            .iter()
            .take(5)
            .map(|(v, _, s)| format!("{} {s:.1} px", v.name))
            .collect();
        if over.len() > 5 {
            l.push(format!("{} more", over.len() - 5));
        }
        l.join(", ")
    };
    let smallest = windows.iter().map(|w| w.2).fold(f64::INFINITY, f64::min);
    let fit = (smallest / 4.0 - 0.5).floor();
    let fit_text = if fit >= 1.0 {
        format!(", or at most --subpix-window-px {fit}")
    } else {
        String::new()
    };
    let wide = |limit: f64| -> Vec<&(&ViewDetection, u32, f64)> {
        windows
            .iter()
            .filter(|(_, h, s)| (2 * h + 1) as f64 > limit * s)
            .collect()
    };
    if let SubPixWindow::HalfWidth(half) = opts.subpix {
        let over = wide(1.0);
        if !over.is_empty() {
            return Err(CalibrationError::SubPixWindow {
                half,
                list: list(&over),
                views: over.iter().map(|w| w.0.name.clone()).collect(),
                of: windows.len(),
                fit: fit_text,
            });
        }
    }
    let over = wide(0.5);
    if over.is_empty() {
        return Ok(None);
    }
    let what = match opts.subpix {
        SubPixWindow::HalfWidth(h) => {
            format!("--subpix-window-px {h}: the {0} × {0} px", 2 * h + 1)
        }
        SubPixWindow::Auto => "the smallest automatic".to_string(),
    };
    let advice = match opts.subpix {
        SubPixWindow::HalfWidth(_) => {
            format!("auto keeps the window within half the spacing{fit_text}")
        }
        SubPixWindow::Auto => "photograph the board larger".to_string(),
    };
    Ok(Some(format!(
        "{what} cornerSubPix window is wider than half the corner spacing in {} of {} views ({}): corners may be pulled towards the neighbouring squares' edges; {advice}",
        over.len(),
        windows.len(),
        list(&over)
    )))
}

/// The refusal of a calibration whose RMS exceeds [`CalibrationOptions::max_rms_px`].
fn plausible(
    set: &DetectionSet,
    sel: &Selection,
    opts: &CalibrationOptions,
    result: &CvCalibration,
    ev: &Evaluation,
) -> Result<(), CalibrationError> {
    if result.rms_px <= opts.max_rms_px {
        return Ok(());
    }
    let lo = ev.rms.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ev.rms.iter().copied().fold(0.0, f64::max);
    Err(CalibrationError::ImplausibleRms {
        rms_px: result.rms_px,
        limit_px: opts.max_rms_px,
        views: sel.len(),
        points: sel.iter().map(|(_, p)| p.len()).sum(),
        fx_px: result.camera.fx_px,
        fy_px: result.camera.fy_px,
        view_rms: format!("{lo:.2}–{hi:.2} px RMS"),
        hint: board_hint(set, opts),
    })
}

/// What to check when the points do not fit the board given.
fn board_hint(set: &DetectionSet, opts: &CalibrationOptions) -> String {
    let b = &opts.board;
    let given = format!("--board {}x{}", b.inner_cols, b.inner_rows);
    match opts.target {
        Target::Charuco { .. } => format!(
            "check --board {}x{}: for ChArUco it counts squares (OpenCV's sample board is 5x7), not inner corners as for a chessboard, along the board's x then y (a transposed size fails too); and the ratio --marker-mm / --square-mm",
            b.inner_cols + 1,
            b.inner_rows + 1
        ),
        Target::Circles | Target::AsymmetricCircles => format!(
            "check {given} (circles per row x rows, OpenCV's patternSize) and --pattern (circles or acircles)"
        ),
        Target::Chessboard => {
            let spacing = set
                .views
                .iter()
                .filter_map(|v| v.min_spacing_px)
                .fold(f64::INFINITY, f64::min);
            let window = match opts.subpix {
                SubPixWindow::HalfWidth(h) if spacing.is_finite() => format!(
                    "; --subpix-window-px {h} ({0} × {0} px window): the smallest corner spacing is {spacing:.1} px, and a window wider than half of it reaches the neighbouring corners (auto keeps it within)",
                    2 * h + 1
                ),
                _ => String::new(),
            };
            format!(
                "check {given} (inner corners: a board of 10 × 7 squares is 9x6){window}; or the lens model (--distortion)"
            )
        }
    }
}

/// The views with a detected board, or the error when there are none or too few.
fn usable_views(
    set: &DetectionSet,
    opts: &CalibrationOptions,
) -> Result<Vec<usize>, CalibrationError> {
    let ok: Vec<usize> = (0..set.views.len())
        .filter(|&i| set.views[i].status == ViewStatus::Ok)
        .collect();
    let readable = set
        .views
        .iter()
        .filter(|v| matches!(v.status, ViewStatus::Ok | ViewStatus::NoBoard))
        .count();
    let wrong: Vec<&ViewDetection> = set
        .views
        .iter()
        .filter(|v| matches!(v.status, ViewStatus::WrongBoard(_)))
        .collect();
    if ok.len() < MIN_VIEWS && !wrong.is_empty() {
        return Err(CalibrationError::WrongBoard {
            detail: format!(
                "{} of {} views show another board than {}: {}: {}",
                wrong.len(),
                set.views.len(),
                opts.target.describe(&opts.board),
                wrong[0].name,
                wrong[0].status.detail(&opts.board)
            ),
        });
    }
    if ok.is_empty() && readable > 0 {
        return Err(CalibrationError::NoBoard {
            cols: opts.board.inner_cols,
            rows: opts.board.inner_rows,
            what: opts.target.points_name(),
            hint: opts.target.counting_hint(),
            readable,
            not_examined: set
                .views
                .iter()
                .filter(|v| v.status == ViewStatus::NotExamined)
                .count(),
        });
    }
    if ok.len() < MIN_VIEWS {
        return Err(CalibrationError::TooFewViews {
            usable: ok.len(),
            required: MIN_VIEWS,
            summary: summary(set, &opts.board),
        });
    }
    Ok(ok)
}

/// The near-duplicates among `ok` and the distinct views left, or the error when too few are.
fn distinct_views(
    set: &DetectionSet,
    ok: &[usize],
) -> Result<(Vec<DuplicateView>, Vec<usize>), CalibrationError> {
    let duplicates = find_duplicates(set, ok);
    let active: Vec<usize> = ok
        .iter()
        .copied()
        .filter(|i| !duplicates.iter().any(|d| d.view == *i))
        .collect();
    if active.len() < MIN_VIEWS {
        let mut of: Vec<(String, usize)> = Vec::new();
        for d in &duplicates {
            match of.iter_mut().find(|(n, _)| *n == d.of) {
                Some((_, c)) => *c += 1,
                None => of.push((d.of.clone(), 1)),
            }
        }
        let detail = of
            .iter()
            .map(|(n, c)| format!("{c} near-duplicate(s) of {n}"))
            .collect::<Vec<_>>()
            .join(", ");
        return Err(CalibrationError::Duplicates {
            distinct: active.len(),
            required: MIN_VIEWS,
            detail: format!(
                "{} views with the board, {detail} (points within {DUPLICATE_PX} px RMS)",
                ok.len()
            ),
        });
    }
    Ok((duplicates, active))
}

/// The state of the rejection loops: the selection, its latest calibration and residuals, and
/// what was left out so far.
struct Rejection<'a> {
    set: &'a DetectionSet,
    opts: &'a CalibrationOptions,
    sel: Selection,
    result: CvCalibration,
    ev: Evaluation,
    dropped: Vec<DroppedView>,
    rejected_corners: Vec<RejectedCorner>,
    /// Recalibrations done ([`CalibrationTiming::rejection_calibrations`]).
    calibrations: usize,
}

impl Rejection<'_> {
    /// Recalibrates the current selection and evaluates its residuals.
    fn recalibrate(&mut self) -> Result<(), CalibrationError> {
        self.result = run_cv(self.set, &self.sel, self.opts)?;
        self.ev = evaluate(self.set, &self.sel, self.opts, &self.result)?;
        self.calibrations += 1;
        Ok(())
    }

    /// The gross-error loop ([`GrossRule`]): drops the worst structured or seen-from-behind
    /// view, else the gross corners, and recalibrates, until nothing new is found.
    fn gross_errors(&mut self, rule: GrossRule) -> Result<GrossSummary, CalibrationError> {
        let (mut rounds, mut corner_rounds) = (0, 0);
        let (mut sigma, mut thr);
        loop {
            (sigma, thr) = self.gross_threshold(&rule);
            let med = median(&self.ev.rms);
            if let Some((j, reason)) = self.gross_view(&rule, thr) {
                if self.sel.len() <= MIN_VIEWS {
                    break;
                }
                let vi = self.sel[j].0;
                self.dropped.push(DroppedView {
                    view: vi,
                    name: self.set.views[vi].name.clone(),
                    rms_px: self.ev.rms[j],
                    median_px: med,
                    threshold_px: thr,
                    round: rounds + 1,
                    reason,
                });
                self.sel.remove(j);
                // Its corners left out earlier are counted in the drop, not as a kept view's.
                self.rejected_corners.retain(|c| c.view != vi);
            } else if corner_rounds >= MAX_GROSS_ROUNDS || !self.reject_gross_corners(thr) {
                break;
            } else {
                corner_rounds += 1;
            }
            rounds += 1;
            self.recalibrate()?;
        }
        Ok(GrossSummary {
            rule,
            sigma_px: sigma,
            threshold_px: thr,
            rounds,
        })
    }

    /// Robust residual σ̂ of the points used and the gross threshold max(k·σ̂, `min_px`) (px).
    fn gross_threshold(&self, rule: &GrossRule) -> (f64, f64) {
        let ev = &self.ev;
        let comps: Vec<f64> = self
            .sel
            .iter()
            .enumerate()
            .flat_map(|(j, (_, pts))| {
                let r = &ev.residuals[j];
                pts.iter().flat_map(move |&k| [r[k].x, r[k].y])
            })
            .collect();
        let sigma = robust_sigma(&comps);
        (sigma, (rule.k * sigma).max(rule.min_px))
    }

    /// The view to drop this round (position in the selection) and why, if any.
    fn gross_view(&self, rule: &GrossRule, thr: f64) -> Option<(usize, DropReason)> {
        let (sel, ev, result) = (&self.sel, &self.ev, &self.result);
        // Views seen from behind, when most are seen from the front.
        let fronts: Vec<bool> = (0..sel.len())
            .map(|j| normal_and_front(&result.rvecs[j], &result.tvecs[j]).1)
            .collect();
        let n_front = fronts.iter().filter(|f| **f).count();
        let behind = if 2 * n_front > sel.len() {
            fronts.iter().position(|f| !*f)
        } else {
            None
        };
        // Views whose points are mostly gross: beyond the threshold now or left out in an
        // earlier round, as a share of the view's detected points.
        let structured = (0..sel.len())
            .map(|j| {
                let pts = &sel[j].1;
                let n = self.set.views[sel[j].0].corners_px.len();
                let now = pts
                    .iter()
                    .filter(|&&k| ev.residuals[j][k].norm() > thr)
                    .count();
                (j, now, n - pts.len(), n)
            })
            .filter(|&(_, now, earlier, n)| (now + earlier) as f64 > rule.view_fraction * n as f64)
            .max_by(|a, b| {
                let share = |v: &(usize, usize, usize, usize)| (v.1 + v.2) as f64 / v.3 as f64;
                share(a).total_cmp(&share(b))
            });
        match (behind, structured) {
            (Some(j), _) => Some((j, DropReason::SeenFromBehind)),
            (None, Some((j, now, earlier, n))) => Some((
                j,
                DropReason::Structured {
                    gross: now,
                    earlier,
                    points: n,
                },
            )),
            _ => None,
        }
    }

    /// Leaves out the corners beyond `thr` of every view that keeps enough; whether any was.
    fn reject_gross_corners(&mut self, thr: f64) -> bool {
        let mut any = false;
        for (j, (vi, pts)) in self.sel.iter_mut().enumerate() {
            let v = &self.set.views[*vi];
            let bad: Vec<usize> = pts
                .iter()
                .copied()
                .filter(|&k| self.ev.residuals[j][k].norm() > thr)
                .collect();
            if bad.is_empty() || pts.len() - bad.len() < MIN_CHARUCO_CORNERS {
                continue;
            }
            for &k in &bad {
                self.rejected_corners.push(RejectedCorner {
                    view: *vi,
                    name: v.name.clone(),
                    index: k,
                    id: v.ids[k],
                    at_px: v.corners_px[k],
                    residual_px: self.ev.residuals[j][k].norm(),
                    threshold_px: thr,
                });
            }
            pts.retain(|k| !bad.contains(k));
            any = true;
        }
        any
    }

    /// `--reject`: drops the worst view while its RMS is above the Hampel threshold, within the
    /// rule's limits; returns why it stopped with a view still above, if it did.
    fn rms_outliers(&mut self, rule: RejectionRule) -> Result<Option<String>, CalibrationError> {
        let set = self.set;
        let n0 = self.sel.len();
        let max_drop = (rule.max_drop_fraction * n0 as f64).floor() as usize;
        let mut n_dropped = 0;
        loop {
            let e = &self.ev.rms;
            let (med, thr) = rejection_threshold(e, &rule);
            let (worst, &ew) = e
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .expect("≥ 3 views");
            if ew <= thr {
                return Ok(None);
            }
            let name = &set.views[self.sel[worst].0].name;
            if self.sel.len() <= MIN_VIEWS {
                return Ok(Some(format!("{name} ({ew:.3} px) is above the threshold {thr:.3} px but only {} views remain", self.sel.len())));
            }
            if n_dropped >= max_drop {
                return Ok(Some(format!(
                    "{name} ({ew:.3} px) is above the threshold {thr:.3} px but {n_dropped} of {n0} views were dropped already (limit {:.0} %)",
                    rule.max_drop_fraction * 100.0
                )));
            }
            self.dropped.push(DroppedView {
                view: self.sel[worst].0,
                name: name.clone(),
                rms_px: ew,
                median_px: med,
                threshold_px: thr,
                round: self.dropped.len() + 1,
                reason: DropReason::RmsOutlier,
            });
            n_dropped += 1;
            self.sel.remove(worst);
            self.recalibrate()?;
        }
    }
}

/// The views kept, with their poses and residuals from the final calibration.
fn used_views(
    set: &DetectionSet,
    sel: &Selection,
    result: &CvCalibration,
    ev: &Evaluation,
) -> Vec<UsedView> {
    sel.iter()
        .enumerate()
        .map(|(j, (i, pts))| UsedView {
            view: *i,
            name: set.views[*i].name.clone(),
            rms_px: ev.rms[j],
            rvec: result.rvecs[j],
            tvec_mm: result.tvecs[j],
            points: pts.clone(),
            residuals_px: ev.residuals[j].clone(),
        })
        .collect()
}

/// The kept views whose RMS is above the default Hampel threshold of the per-view RMS `rms_px`.
fn flag_views(used: &[UsedView], rms_px: &[f64]) -> Vec<FlaggedView> {
    let (_, flag_thr) = rejection_threshold(rms_px, &RejectionRule::default());
    used.iter()
        .filter(|u| u.rms_px > flag_thr)
        .map(|u| FlaggedView {
            view: u.view,
            name: u.name.clone(),
            rms_px: u.rms_px,
            threshold_px: flag_thr,
        })
        .collect()
}

/// The intrinsics' covariance and, from it, the projection-uncertainty map over the region.
fn uncertainty_of(
    result: &CvCalibration,
    opts: &CalibrationOptions,
    ev: &Evaluation,
    used: &[UsedView],
    region: &ObservedRegion,
) -> (Option<Covariance>, Option<UncertaintyMap>) {
    let covariance =
        uncertainty::covariance(&result.camera, opts, &ev.jacobians, &ev.used_residuals);
    let distance_mm = opts
        .uncertainty_distance_mm
        .unwrap_or_else(|| median(&used.iter().map(|u| u.tvec_mm.z).collect::<Vec<_>>()));
    let uncertainty_map = covariance.as_ref().and_then(|cov| {
        uncertainty::projection_uncertainty_map(
            &result.camera,
            cov,
            &used.iter().map(|u| (u.rvec, u.tvec_mm)).collect::<Vec<_>>(),
            distance_mm,
            HOLDOUT_GRID,
            region,
        )
        .ok()
    });
    (covariance, uncertainty_map)
}

/// The warning when the focal length's relative σ exceeds [`FOCAL_REL_SIGMA_WARN`].
fn focal_warning(std_devs: &StdDevs, camera: &CameraModel) -> Option<String> {
    let rel = std_devs.fx_px / camera.fx_px;
    if rel.is_nan() || rel > FOCAL_REL_SIGMA_WARN {
        Some(format!(
            "the focal length is poorly determined: σ(fx) = {:.2} px is {:.1} % of fx (limit {:.0} %); add views tilted 20–40° in different directions",
            std_devs.fx_px,
            rel * 100.0,
            FOCAL_REL_SIGMA_WARN * 100.0
        ))
    } else {
        None
    }
}

/// The warning when the hold-out halves disagree inside the observed region.
fn holdout_warning(holdout: &HoldOut) -> Option<String> {
    match holdout {
        HoldOut::Done {
            agrees: false,
            inside,
            ..
        } => Some(format!(
            "the hold-out halves disagree by up to {:.2} px inside the observed region (limit {HOLDOUT_LIMIT_PX} px): the views do not pin the model down; add views, especially tilted ones and ones reaching the image corners",
            inside.max_px
        )),
        _ => None,
    }
}

/// The hold-out check: calibrates alternate halves of the kept views and compares them.
fn hold_out(
    set: &DetectionSet,
    sel: &Selection,
    opts: &CalibrationOptions,
    region: &ObservedRegion,
) -> Result<HoldOut, CalibrationError> {
    let active_views: Vec<usize> = sel.iter().map(|(i, _)| *i).collect();
    if !opts.holdout {
        return Ok(HoldOut::Skipped("not requested".into()));
    }
    if active_views.len() < 2 * MIN_VIEWS {
        return Ok(HoldOut::Skipped(format!(
            "needs {} views, {} kept",
            2 * MIN_VIEWS,
            active_views.len()
        )));
    }
    let halves: [Selection; 2] = [
        sel.iter().cloned().step_by(2).collect(),
        sel.iter().skip(1).cloned().step_by(2).collect(),
    ];
    let (a, b) = rayon::join(
        || run_cv(set, &halves[0], opts),
        || run_cv(set, &halves[1], opts),
    );
    let (a, b) = (a?, b?);
    let (nx, ny) = HOLDOUT_GRID;
    Ok(match (
        projection_difference_split(&a.camera, &b.camera, nx, ny, &|p| region.contains(p)),
        projection_difference(&a.camera, &b.camera, nx, ny, true),
        projection_difference(&a.camera, &b.camera, nx, ny, false),
    ) {
        (Some((inside, outside)), Some(diff), Some(diff_raw)) => HoldOut::Done {
            halves: halves.map(|h| h.iter().map(|(i, _)| set.views[*i].name.clone()).collect()),
            cameras: [a.camera, b.camera],
            rms_px: [a.rms_px, b.rms_px],
            agrees: inside.max_px <= HOLDOUT_LIMIT_PX,
            limit_px: HOLDOUT_LIMIT_PX,
            inside,
            outside,
            diff,
            diff_raw,
        },
        _ => HoldOut::Skipped("the two half-calibrations cannot be compared inside the observed region (distortion not invertible there)".into()),
    })
}

fn std_devs_opencv(c: &CvCalibration, rational: bool) -> StdDevs {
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
        opencv: c.std_intrinsics.clone(),
        source: "OpenCV",
    }
}

fn std_devs_from(cov: &Covariance, c: &CvCalibration) -> StdDevs {
    let camera = &c.camera;
    let sd = |name: &str| cov.std_dev(name).unwrap_or(0.0);
    let names: Vec<&'static str> = if camera.distortion.is_fisheye() {
        vec!["k1", "k2", "k3", "k4"]
    } else if camera.distortion.is_rational() {
        vec!["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"]
    } else {
        vec!["k1", "k2", "p1", "p2", "k3"]
    };
    let fx = sd("fx");
    // With a fixed aspect ratio fy follows fx.
    let fy = cov
        .std_dev("fy")
        .unwrap_or(fx * camera.fy_px / camera.fx_px);
    let distortion: Vec<(&'static str, f64)> = names.iter().map(|n| (*n, sd(n))).collect();
    let mut raw = vec![fx, fy, sd("cx"), sd("cy")];
    if camera.distortion.is_fisheye() {
        raw.extend(distortion.iter().map(|d| d.1));
    } else {
        for n in ["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"] {
            raw.push(sd(n));
        }
        raw.extend([0.0; 6]);
    }
    StdDevs {
        fx_px: fx,
        fy_px: fy,
        cx_px: sd("cx"),
        cy_px: sd("cy"),
        distortion,
        raw,
        opencv: c.std_intrinsics.clone(),
        source: "covariance, σ² = Σr²/(2N − P)",
    }
}

fn coverage(set: &DetectionSet, used: &[UsedView]) -> Coverage {
    let (w, h) = set.image_size_px.unwrap_or((1, 1));
    let cells_x = COVERAGE_CELLS_X;
    let cells_y = ((cells_x as f64 * h as f64 / w as f64).round() as u32).max(1);
    let mut counts = vec![0u32; (cells_x * cells_y) as usize];
    for u in used {
        for &k in &u.points {
            let p = set.views[u.view].corners_px[k];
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
    /// Reprojection of every detected point of a kept view through the final model (in the
    /// view's detection order).
    pub fn reprojected(&self, used: &UsedView, set: &DetectionSet) -> Vec<Point2<f64>> {
        let pose = used.board_to_camera();
        let grid = self.options.object_points_mm();
        set.views[used.view]
            .ids
            .iter()
            .map(|&i| {
                self.camera
                    .project(&pose, grid[i])
                    .unwrap_or(Point2::new(f64::NAN, f64::NAN))
            })
            .collect()
    }

    /// Points used in the final calibration.
    pub fn points_used(&self) -> usize {
        self.used.iter().map(|u| u.points.len()).sum()
    }

    /// The summary line: views kept, flagged, dropped, corners rejected, and why.
    pub fn summary_line(&self) -> String {
        let mut s = format!(
            "calibrated: RMS {:.4} px over {} views ({} points)",
            self.rms_px,
            self.used.len(),
            self.points_used()
        );
        if !self.dropped.is_empty() {
            let d: Vec<String> = self
                .dropped
                .iter()
                .map(|d| {
                    format!(
                        "{} ({})",
                        d.name,
                        match d.reason {
                            DropReason::SeenFromBehind =>
                                "gross error: board seen from behind, corner order mirrored"
                                    .to_string(),
                            DropReason::Structured {
                                gross,
                                earlier,
                                points,
                            } => format!(
                                "gross error: {} of its {points} points gross{}, mis-ordered corners or another board",
                                gross + earlier,
                                gross_split(gross, earlier, d.threshold_px)
                            ),
                            DropReason::RmsOutlier => format!(
                                "--reject: RMS {:.3} px > {:.3} px",
                                d.rms_px, d.threshold_px
                            ),
                        }
                    )
                })
                .collect();
            s += &format!("; dropped {}", d.join(", "));
        }
        if !self.rejected_corners.is_empty() {
            let mut per: Vec<(String, usize)> = Vec::new();
            for c in &self.rejected_corners {
                match per.iter_mut().find(|(n, _)| *n == c.name) {
                    Some((_, k)) => *k += 1,
                    None => per.push((c.name.clone(), 1)),
                }
            }
            let p: Vec<String> = per.iter().map(|(n, k)| format!("{k} in {n}")).collect();
            s += &format!(
                "; {} gross corner(s) left out, residual > {:.3} px ({})",
                self.rejected_corners.len(),
                self.rejected_corners
                    .iter()
                    .map(|c| c.threshold_px)
                    .fold(f64::INFINITY, f64::min),
                p.join(", ")
            );
        }
        if !self.flagged.is_empty() {
            let f: Vec<String> = self
                .flagged
                .iter()
                .map(|f| format!("{} {:.3} px", f.name, f.rms_px))
                .collect();
            s += &format!(
                "; flagged high RMS (> {:.3} px), kept: {}",
                self.flagged[0].threshold_px,
                f.join(", ")
            );
        }
        if !self.duplicates.is_empty() {
            let d: Vec<String> = self
                .duplicates
                .iter()
                .map(|d| format!("{} = {}", d.name, d.of))
                .collect();
            s += &format!("; near-duplicates not used: {}", d.join(", "));
        }
        if self.dropped.is_empty()
            && self.rejected_corners.is_empty()
            && self.flagged.is_empty()
            && self.duplicates.is_empty()
        {
            s += "; every view and point kept, none flagged";
        }
        s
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
