//! `tendon-bench calibrate <images-dir>`: camera calibration from photos of a chessboard,
//! circle grid or ChArUco board.

use super::args::value_enum;
use super::ExitStatus;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;
use tendon_bench::camera::calibrate::{Detector, Refiner};
use tendon_bench::camera::outputs::{self, CalibrationJob};
use tendon_bench::camera::settings::{CalibrateSettings, DistortionKind, TargetKind};
use tendon_bench::camera::{calibrate, detect_folder};

value_enum!(DetectorArg => Detector {
    /// findChessboardCornersSB, falling back to the classic detector
    Auto => Auto,
    /// findChessboardCornersSB only
    Sb => SectorBased,
    /// findChessboardCorners + cornerSubPix only (OpenCV's test recipe)
    Classic => Classic,
});

value_enum!(RefineArg => Refiner {
    /// OpenCV's cornerSubPix
    Cornersubpix => CornerSubPix,
    /// Saddle refinement on the image's own pixels (tendon-bench)
    Saddle => Saddle,
});

value_enum!(DistortionArg => DistortionKind {
    /// 5 coefficients k1 k2 p1 p2 k3 (OpenCV's default, ROS plumb_bob)
    Five => Five,
    /// 8 coefficients k1…k6 p1 p2 (CALIB_RATIONAL_MODEL)
    Rational => Rational,
    /// OpenCV's fisheye model k1…k4 (cv::fisheye; ROS equidistant)
    Fisheye => Fisheye,
});

value_enum!(PatternArg => TargetKind {
    /// Chessboard; --board counts inner corners
    Chessboard => Chessboard,
    /// Symmetric circle grid; --board counts circles, --square-mm is the pitch
    Circles => Circles,
    /// Asymmetric circle grid (OpenCV's layout); --board is OpenCV's patternSize, --square-mm the row spacing
    Acircles => AsymmetricCircles,
    /// ChArUco board; --board counts squares, with --marker-mm and --dictionary
    Charuco => Charuco,
});

/// Calibrate the camera from a folder of photos of a chessboard, circle grid or ChArUco board.
///
/// Writes the calibration (--out; OpenCV FileStorage YAML, XML or JSON by its extension, .gz
/// compressed), and beside it <stem>.report.md, <stem>.views.csv, <stem>.per-view.svg,
/// <stem>.coverage.svg, and the folder <stem>.plots/ (residuals.svg of every view,
/// residuals-<view>.svg per view, uncertainty.svg: the 1σ projection-uncertainty map); with --ros
/// <stem>.camera_info.yaml; with --overlays <stem>.overlays/<view>.png. Every detected view is
/// used; only gross errors (flipped or mis-ordered boards, corners on glare) are left out, and
/// named. OpenCV's test recipe: --detector classic --subpix-window 5 --subpix-eps-px 0.1
/// --subpix-max-iter 30 --no-reject.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Folder of photos (.jpg, .png, …); other files are ignored. Nothing is written into it.
    pub images_dir: PathBuf,
    /// Chessboard: inner corners <cols>x<rows> (a board of 10 × 7 squares is 9x6); circle grids:
    /// circles per row x rows (OpenCV's patternSize); ChArUco: squares.
    #[arg(long)]
    pub board: String,
    /// Side of one square (mm); for circle grids the centre-to-centre pitch (asymmetric grids:
    /// the row spacing, OpenCV's layout).
    #[arg(long, allow_negative_numbers = true)]
    pub square_mm: f64,
    /// Calibration target.
    #[arg(long, value_enum, default_value = "chessboard")]
    pub pattern: PatternArg,
    /// ChArUco marker side (mm).
    #[arg(long, allow_negative_numbers = true)]
    pub marker_mm: Option<f64>,
    /// ChArUco dictionary, OpenCV's name (e.g. DICT_4X4_50, DICT_6X6_250).
    #[arg(long)]
    pub dictionary: Option<String>,
    /// Calibration file to write [default: calib/<folder name>.yml]; .yml/.yaml, .xml or .json
    /// (optionally .gz) choose the format.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace the output files of an earlier calibration.
    #[arg(long)]
    pub force: bool,
    /// Corner detector.
    #[arg(long, value_enum, default_value = "auto")]
    pub detector: DetectorArg,
    /// cornerSubPix half-width in px (window 2h+1), or "auto" (from the corner spacing: full
    /// window ≤ half the spacing).
    #[arg(
        long = "subpix-window-px",
        alias = "subpix-window",
        default_value = "auto"
    )]
    pub subpix_window: String,
    /// cornerSubPix stops when a step is below this (px); OpenCV's test recipe uses 0.1.
    #[arg(long, default_value_t = 0.001, allow_negative_numbers = true)]
    pub subpix_eps_px: f64,
    /// cornerSubPix iteration limit; OpenCV's test recipe uses 30.
    #[arg(long, default_value_t = 40)]
    pub subpix_max_iter: u32,
    /// Distortion model.
    #[arg(long, value_enum, default_value = "five")]
    pub distortion: DistortionArg,
    /// Keep fx/fy = 1 (CALIB_FIX_ASPECT_RATIO).
    #[arg(long)]
    pub fix_aspect_ratio: bool,
    /// No tangential distortion, p1 = p2 = 0 (CALIB_ZERO_TANGENT_DIST).
    #[arg(long)]
    pub zero_tangent: bool,
    /// Principal point fixed at the image centre (CALIB_FIX_PRINCIPAL_POINT).
    #[arg(long)]
    pub fix_principal_point: bool,
    /// k3 = 0 (CALIB_FIX_K3).
    #[arg(long)]
    pub fix_k3: bool,
    /// Also drop views by their RMS: while the worst exceeds max(median + K·1.4826·MAD,
    /// 1.5·median) (off by default: high-RMS views are flagged and kept).
    #[arg(long)]
    pub reject: bool,
    /// K of --reject.
    #[arg(long, default_value_t = 3.0, allow_negative_numbers = true)]
    pub reject_k: f64,
    /// Gross errors: a corner is left out when its residual exceeds max(K·σ̂, 0.5 px), σ̂ the
    /// robust residual scale.
    #[arg(long, default_value_t = 5.0, allow_negative_numbers = true)]
    pub gross_k: f64,
    /// Keep every detected view and corner (no gross-error check, no --reject): OpenCV's recipe.
    #[arg(long)]
    pub no_reject: bool,
    /// Depth (mm) of the projection-uncertainty map [default: the median board depth].
    #[arg(long, allow_negative_numbers = true)]
    pub uncertainty_distance_mm: Option<f64>,
    /// Camera name in the ROS camera_info file [default: the output's stem].
    #[arg(long)]
    pub camera_name: Option<String>,
    /// Keep findChessboardCornersSB's own corners (default: refine them).
    #[arg(long)]
    pub no_sb_refine: bool,
    /// Sub-pixel corner refinement: OpenCV's cornerSubPix, or tendon-bench's saddle refinement
    /// on the image's own pixels (no bilinear resampling, no pixel locking). Window and stopping
    /// rule from --subpix-window, --subpix-eps-px, --subpix-max-iter.
    #[arg(long, value_enum, default_value = "cornersubpix")]
    pub refine: RefineArg,
    /// Largest overall RMS reprojection error (px) accepted: above it the calibration is
    /// refused and nothing is written (the points do not fit the board as given; correct
    /// detections give 0.1–0.5 px).
    #[arg(long, default_value_t = tendon_bench::camera::calibrate::MAX_PLAUSIBLE_RMS_PX, allow_negative_numbers = true)]
    pub max_rms_px: f64,
    /// Skip the hold-out check (two half-calibrations compared).
    #[arg(long)]
    pub no_holdout: bool,
    /// Print the wall time of each stage (reading + detection + refinement, calibration,
    /// outlier rejection, hold-out, report and files) to stderr.
    #[arg(long)]
    pub timings: bool,
    /// Also write a ROS camera_info YAML.
    #[arg(long)]
    pub ros: bool,
    /// Write each kept view with its detected corners and reprojected points.
    #[arg(long)]
    pub overlays: bool,
}

pub fn run(a: CalibrateArgs) -> Result<ExitStatus> {
    let settings = CalibrateSettings {
        target: a.pattern.into(),
        board: a.board.clone(),
        square_mm: a.square_mm,
        marker_mm: a.marker_mm,
        dictionary: a.dictionary.clone(),
        detector: a.detector.into(),
        refiner: a.refine.into(),
        subpix_window: a.subpix_window.clone(),
        subpix_eps_px: a.subpix_eps_px,
        subpix_max_iter: a.subpix_max_iter,
        distortion: a.distortion.into(),
        fix_aspect_ratio: a.fix_aspect_ratio,
        zero_tangent: a.zero_tangent,
        fix_principal_point: a.fix_principal_point,
        fix_k3: a.fix_k3,
        reject: a.reject,
        reject_k: a.reject_k,
        gross_k: a.gross_k,
        no_reject: a.no_reject,
        uncertainty_distance_mm: a.uncertainty_distance_mm,
        holdout: !a.no_holdout,
        refine_sb: !a.no_sb_refine,
        max_rms_px: a.max_rms_px,
    };
    let out = a.out.as_deref();
    let cfg = CalibrationJob::prepare(&settings, &a.images_dir, out, a.ros, a.overlays, a.force)?;
    let t_detect = Instant::now();
    let set = detect_folder(&cfg.dir, &cfg.opts)?;
    let detect_s = t_detect.elapsed().as_secs_f64();
    for m in outputs::detection_messages(&set, &cfg.opts.board) {
        eprintln!("{m}");
    }
    let cal = calibrate(&set, &cfg.opts)?;
    let t_out = Instant::now();
    for m in outputs::calibration_messages(&cal) {
        eprintln!("{m}");
    }
    let w = outputs::write_outputs(
        &cfg.plan,
        &cal,
        &set,
        &cfg.opts,
        &cfg.dir,
        a.camera_name.as_deref(),
        a.force,
    )?;
    w.warnings.iter().for_each(|m| eprintln!("{m}"));
    print!("{}", w.report_md);
    if a.timings {
        let files_s = t_out.elapsed().as_secs_f64();
        let threads = rayon::current_num_threads();
        eprintln!(
            "{}",
            outputs::timings_message(&cal, &set, detect_s, files_s, threads)
        );
    }
    w.wrote.iter().for_each(|m| eprintln!("{m}"));
    for m in outputs::closing_messages(&cal, &set, w.partial) {
        eprintln!("{m}");
    }
    Ok(ExitStatus::partial_if(w.partial))
}
