//! The settings of `calibrate` as plain values, validated into [`CalibrationOptions`]: the
//! target and its board, the detector and sub-pixel refinement, the lens model and OpenCV's
//! calibration flags, and the gross-error and rejection rules.
//!
//! # Conventions
//! Board sizes count inner corners (chessboard), circles (circle grids) or squares (ChArUco,
//! OpenCV's layout); lengths mm, sub-pixel windows and tolerances px. Every refusal names the
//! command-line parameter and the value given.

use super::calibrate::{
    CalibrationOptions, Detector, GrossRule, Refiner, RejectionRule, SubPixWindow, Target,
};
use super::{BoardError, BoardGeometry, BoardSize, LensModel};
use crate::cv::CalibFlags;
use thiserror::Error;

/// A calibration setting that is refused.
#[derive(Debug, Error)]
pub enum SettingsError {
    /// A parameter is out of range or contradicts another.
    #[error("{0}")]
    Invalid(String),
    /// The board does not parse or is not a usable geometry.
    #[error(transparent)]
    Board(#[from] BoardError),
}

type Result<T> = std::result::Result<T, SettingsError>;

macro_rules! bail {
    ($($t:tt)*) => {
        return Err(SettingsError::Invalid(format!($($t)*)))
    };
}

/// Calibration targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TargetKind {
    /// Chessboard; the board counts inner corners.
    Chessboard,
    /// Symmetric circle grid; the board counts circles, the square is the pitch.
    Circles,
    /// Asymmetric circle grid (OpenCV's layout); the square is the row spacing.
    AsymmetricCircles,
    /// ChArUco board; the board counts squares, with a marker side and a dictionary.
    Charuco,
}

/// Lens distortion models.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DistortionKind {
    /// 5 coefficients k1 k2 p1 p2 k3 (OpenCV's default, ROS plumb_bob).
    Five,
    /// 8 coefficients k1…k6 p1 p2 (CALIB_RATIONAL_MODEL).
    Rational,
    /// OpenCV's fisheye model k1…k4 (cv::fisheye; ROS equidistant).
    Fisheye,
}

/// Everything `calibrate` is told, before validation.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrateSettings {
    /// The target.
    pub target: TargetKind,
    /// Board size `<cols>x<rows>` (see [`TargetKind`] for what is counted).
    pub board: String,
    /// Square side, circle pitch or row spacing (mm).
    pub square_mm: f64,
    /// ChArUco marker side (mm).
    pub marker_mm: Option<f64>,
    /// ChArUco dictionary, OpenCV's name.
    pub dictionary: Option<String>,
    /// Corner detector.
    pub detector: Detector,
    /// Sub-pixel refinement.
    pub refiner: Refiner,
    /// `auto` or a cornerSubPix half-width 1…50 (px).
    pub subpix_window: String,
    /// Sub-pixel stopping step (px).
    pub subpix_eps_px: f64,
    /// Sub-pixel iteration limit.
    pub subpix_max_iter: u32,
    /// Lens model.
    pub distortion: DistortionKind,
    /// CALIB_FIX_ASPECT_RATIO.
    pub fix_aspect_ratio: bool,
    /// CALIB_ZERO_TANGENT_DIST.
    pub zero_tangent: bool,
    /// CALIB_FIX_PRINCIPAL_POINT.
    pub fix_principal_point: bool,
    /// CALIB_FIX_K3.
    pub fix_k3: bool,
    /// Drop views by their RMS.
    pub reject: bool,
    /// K of the view rejection.
    pub reject_k: f64,
    /// K of the gross-error rule.
    pub gross_k: f64,
    /// Keep every view and corner (no gross-error rule, no rejection).
    pub no_reject: bool,
    /// Depth of the projection-uncertainty map (mm); default the median board depth.
    pub uncertainty_distance_mm: Option<f64>,
    /// Run the hold-out check.
    pub holdout: bool,
    /// Refine findChessboardCornersSB's corners.
    pub refine_sb: bool,
    /// Largest overall RMS (px) accepted as a calibration.
    pub max_rms_px: f64,
}

/// The calibration target of `--pattern` (ChArUco: with its marker side and dictionary).
fn target(a: &CalibrateSettings) -> Result<Target> {
    let t = match a.target {
        TargetKind::Chessboard => Target::Chessboard,
        TargetKind::Circles => Target::Circles,
        TargetKind::AsymmetricCircles => Target::AsymmetricCircles,
        TargetKind::Charuco => {
            let Some(m) = a.marker_mm else {
                bail!("--pattern charuco needs --marker-mm (the marker side, mm)");
            };
            if !(m.is_finite() && m > 0.0 && m < a.square_mm) {
                bail!(
                    "invalid parameter marker_mm = {m}: must be finite, > 0 and smaller than square_mm = {}",
                    a.square_mm
                );
            }
            let Some(d) = &a.dictionary else {
                bail!("--pattern charuco needs --dictionary (OpenCV's name, e.g. DICT_6X6_250)");
            };
            let Some(dictionary) = crate::cv::aruco::dictionary_by_name(d) else {
                let names: Vec<&str> = crate::cv::aruco::DICTIONARIES
                    .iter()
                    .map(|(n, _)| *n)
                    .collect();
                bail!(
                    "invalid parameter dictionary = {d}: not one of OpenCV's dictionaries ({})",
                    names.join(", ")
                );
            };
            Target::Charuco {
                marker_mm: m,
                dictionary,
            }
        }
    };
    if a.target != TargetKind::Charuco && (a.marker_mm.is_some() || a.dictionary.is_some()) {
        bail!("--marker-mm and --dictionary apply to --pattern charuco only");
    }
    Ok(t)
}

/// The numeric settings: refused unless finite and within their ranges.
fn check_numbers(a: &CalibrateSettings) -> Result<SubPixWindow> {
    if let Some(z) = a.uncertainty_distance_mm {
        if !(z.is_finite() && z > 0.0) {
            bail!("invalid parameter uncertainty_distance_mm = {z}: must be finite and > 0");
        }
    }
    if !(a.gross_k.is_finite() && a.gross_k >= 2.0) {
        bail!(
            "invalid parameter gross_k = {}: must be finite and ≥ 2",
            a.gross_k
        );
    }
    if a.no_reject && a.reject {
        bail!("--reject and --no-reject contradict each other");
    }
    let subpix = match a.subpix_window.trim() {
        "auto" => SubPixWindow::Auto,
        s => match s.parse::<u32>() {
            Ok(h) if (1..=50).contains(&h) => SubPixWindow::HalfWidth(h),
            _ => bail!(
                "invalid parameter subpix_window = {s}: expected 'auto' or a half-width 1…50 px"
            ),
        },
    };
    if !(a.subpix_eps_px.is_finite() && a.subpix_eps_px > 0.0) {
        bail!(
            "invalid parameter subpix_eps_px = {}: must be finite and > 0",
            a.subpix_eps_px
        );
    }
    if !(a.max_rms_px.is_finite() && a.max_rms_px > 0.0) {
        bail!(
            "invalid parameter max_rms_px = {}: must be finite and > 0",
            a.max_rms_px
        );
    }
    if a.subpix_max_iter == 0 {
        bail!("invalid parameter subpix_max_iter = 0: must be ≥ 1");
    }
    if a.reject && !(a.reject_k.is_finite() && a.reject_k > 0.0) {
        bail!(
            "invalid parameter reject_k = {}: must be finite and > 0",
            a.reject_k
        );
    }
    Ok(subpix)
}

/// The board geometry of `a` (ChArUco boards count squares: inner corners are one less).
fn board(a: &CalibrateSettings, target: &Target) -> Result<BoardGeometry> {
    Ok(if let Target::Charuco { .. } = target {
        let (sx, sy): (u32, u32) = a.board.parse::<BoardSize>()?.into();
        if sx < 3 || sy < 3 {
            bail!("invalid board {sx}x{sy} for ChArUco: --board counts squares, at least 3x3");
        }
        BoardGeometry::new(sx - 1, sy - 1, a.square_mm)?
    } else {
        let (c, r): (u32, u32) = a.board.parse::<BoardSize>()?.into();
        if c < MIN_GRID || r < MIN_GRID {
            let (what, why) = if *target == Target::Chessboard {
                (
                    "inner corners",
                    "OpenCV's chessboard detectors need more than 2 in each direction; a board of 4 × 4 squares is 3x3",
                )
            } else {
                (
                    "circles per row x rows",
                    "a grid 2 wide is found anywhere inside a larger one: 2x2 on OpenCV's 7 × 7 circle photos gave a calibration from 4 points per view",
                )
            };
            bail!(
                "invalid board {c}x{r} for --pattern {}: --board counts {what}, at least {MIN_GRID}x{MIN_GRID} ({why})",
                target.name()
            );
        }
        BoardGeometry::parse(&a.board, a.square_mm)?
    })
}

/// Fewest points of a chessboard or circle grid in each direction (`--board`): OpenCV's
/// chessboard detectors refuse fewer ("Both width and height of the pattern should have bigger
/// than 2").
pub const MIN_GRID: u32 = 3;

impl CalibrateSettings {
    /// The target, board and numeric settings validated; the options of
    /// [`super::calibrate::calibrate`].
    pub fn options(&self) -> Result<CalibrationOptions> {
        let a = self;
        let target = target(a)?;
        let board = board(a, &target)?;
        let subpix = check_numbers(a)?;
        Ok(CalibrationOptions {
            board,
            target,
            lens: self.lens()?,
            gross: (!a.no_reject).then(|| GrossRule {
                k: a.gross_k,
                ..GrossRule::default()
            }),
            uncertainty_distance_mm: a.uncertainty_distance_mm,
            early_stop: true,
            detector: a.detector,
            subpix,
            flags: CalibFlags {
                rational: a.distortion == DistortionKind::Rational,
                fix_aspect_ratio: a.fix_aspect_ratio,
                zero_tangent: a.zero_tangent,
                fix_principal_point: a.fix_principal_point,
                fix_k3: a.fix_k3,
            },
            rejection: a.reject.then(|| RejectionRule {
                k: a.reject_k,
                ..RejectionRule::default()
            }),
            holdout: a.holdout,
            refine_sb: a.refine_sb,
            refiner: a.refiner,
            subpix_criteria: (a.subpix_max_iter, a.subpix_eps_px),
            max_rms_px: a.max_rms_px,
        })
    }

    /// The lens model; the radial–tangential flags are refused with the fisheye model.
    pub fn lens(&self) -> Result<LensModel> {
        if self.distortion != DistortionKind::Fisheye {
            return Ok(LensModel::RadialTangential);
        }
        if self.fix_aspect_ratio || self.zero_tangent || self.fix_k3 {
            bail!("--fix-aspect-ratio, --zero-tangent and --fix-k3 do not apply to --distortion fisheye");
        }
        Ok(LensModel::Fisheye)
    }
}
