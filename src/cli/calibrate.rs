//! `tendon-bench calibrate <images-dir>`: camera calibration from checkerboard photos.

use super::ExitStatus;
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use rayon::prelude::*;
use std::path::{Component, Path, PathBuf};
use std::time::Instant;
use tendon_bench::camera::calibfile::{to_opencv_yaml, to_ros_yaml};
use tendon_bench::camera::calibrate::{Detector, Refiner, RejectionRule, SubPixWindow, ViewStatus};
use tendon_bench::camera::images::load_gray;
use tendon_bench::camera::{
    calibrate, detect_folder, plots, report, BoardGeometry, CalibrationFile, CalibrationOptions,
};
use tendon_bench::cv::{self, CalibFlags};
use tendon_bench::output::{write_atomic, Format, OutDir, Policy};

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum DetectorArg {
    /// findChessboardCornersSB, falling back to the classic detector
    Auto,
    /// findChessboardCornersSB only
    Sb,
    /// findChessboardCorners + cornerSubPix only (OpenCV's test recipe)
    Classic,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum RefineArg {
    /// OpenCV's cornerSubPix
    Cornersubpix,
    /// Saddle refinement on the image's own pixels (tendon-bench)
    Saddle,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum DistortionArg {
    /// 5 coefficients k1 k2 p1 p2 k3 (OpenCV's default, ROS plumb_bob)
    Five,
    /// 8 coefficients k1…k6 p1 p2 (CALIB_RATIONAL_MODEL)
    Rational,
}

/// Calibrate the camera from a folder of checkerboard photos.
///
/// Writes the OpenCV FileStorage YAML (--out), and beside it <stem>.report.md,
/// <stem>.views.csv, <stem>.per-view.svg, <stem>.coverage.svg; with --ros
/// <stem>.camera_info.yaml; with --overlays <stem>.overlays/<view>.png. OpenCV's test recipe:
/// --detector classic --subpix-window 5 --subpix-eps-px 0.1 --subpix-max-iter 30 --no-reject.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Folder of photos (.jpg, .png, …); other files are ignored. Nothing is written into it.
    pub images_dir: PathBuf,
    /// Inner corners <cols>x<rows> (a board of 10 × 7 squares is 9x6).
    #[arg(long)]
    pub board: String,
    /// Side of one square (mm).
    #[arg(long, allow_negative_numbers = true)]
    pub square_mm: f64,
    /// Calibration file to write [default: calib/<folder name>.yml].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
    /// Corner detector.
    #[arg(long, value_enum, default_value = "auto")]
    pub detector: DetectorArg,
    /// cornerSubPix half-width (window 2h+1), or "auto" (from the corner spacing: full window ≤ half the spacing).
    #[arg(long, default_value = "auto")]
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
    /// Outlier views: drop while the worst exceeds max(median + K·1.4826·MAD, 1.5·median).
    #[arg(long, default_value_t = 3.0, allow_negative_numbers = true)]
    pub reject_k: f64,
    /// Keep every usable view.
    #[arg(long)]
    pub no_reject: bool,
    /// Keep findChessboardCornersSB's own corners (default: refine them).
    #[arg(long)]
    pub no_sb_refine: bool,
    /// Sub-pixel corner refinement: OpenCV's cornerSubPix, or tendon-bench's saddle refinement
    /// on the image's own pixels (no bilinear resampling, no pixel locking). Window and stopping
    /// rule from --subpix-window, --subpix-eps-px, --subpix-max-iter.
    #[arg(long, value_enum, default_value = "cornersubpix")]
    pub refine: RefineArg,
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

/// `dir/stem<suffix>` beside `out`.
fn beside(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "calibration".into());
    out.with_file_name(format!("{stem}{suffix}"))
}

/// Absolute, lexically normalised path (no file-system access beyond the current directory).
pub fn absolute(p: &Path) -> PathBuf {
    let base = if p.is_absolute() {
        PathBuf::new()
    } else {
        std::env::current_dir().unwrap_or_default()
    };
    let mut out = PathBuf::new();
    for c in base.join(p).components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

/// True when `path` is `dir` or lies inside it, both resolved as the file system would
/// (`..` and symlinks applied; see [`tendon_bench::output::guard::resolve`]). Unresolvable
/// paths count as inside (refused).
pub fn is_inside(path: &Path, dir: &Path) -> bool {
    use tendon_bench::output::guard::resolve;
    match (resolve(path), resolve(dir)) {
        (Ok(p), Ok(d)) => p.starts_with(d),
        _ => true,
    }
}

struct Config {
    dir: PathBuf,
    opts: CalibrationOptions,
    out: PathBuf,
    outputs: Vec<PathBuf>,
    overlay_dir: Option<PathBuf>,
}

fn config(a: &CalibrateArgs) -> Result<Config> {
    let board = BoardGeometry::parse(&a.board, a.square_mm)?;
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
    if a.subpix_max_iter == 0 {
        bail!("invalid parameter subpix_max_iter = 0: must be ≥ 1");
    }
    if !a.no_reject && !(a.reject_k.is_finite() && a.reject_k > 0.0) {
        bail!(
            "invalid parameter reject_k = {}: must be finite and > 0",
            a.reject_k
        );
    }
    let dir = a.images_dir.clone();
    if !dir.is_dir() {
        bail!(
            "{}: not a folder (give the folder of calibration photos)",
            dir.display()
        );
    }
    let out = match &a.out {
        Some(o) => o.clone(),
        None => {
            let name = absolute(&dir)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "camera".into());
            PathBuf::from("calib").join(format!("{name}.yml"))
        }
    };
    if out.is_dir() {
        bail!(
            "--out {} is a folder; give a file name such as {}/camera.yml",
            out.display(),
            out.display()
        );
    }
    let mut outputs = vec![
        out.clone(),
        beside(&out, ".report.md"),
        beside(&out, ".views.csv"),
        beside(&out, ".per-view.svg"),
        beside(&out, ".coverage.svg"),
    ];
    if a.ros {
        outputs.push(beside(&out, ".camera_info.yaml"));
    }
    let overlay_dir = a.overlays.then(|| beside(&out, ".overlays"));
    for p in outputs.iter().chain(overlay_dir.iter()) {
        if is_inside(p, &dir) {
            bail!("output {} is inside the input folder {}; nothing is written there — choose another --out", p.display(), dir.display());
        }
        if p.exists() && !a.force {
            bail!("{} already exists (pass --force to overwrite)", p.display());
        }
    }
    let flags = CalibFlags {
        rational: matches!(a.distortion, DistortionArg::Rational),
        fix_aspect_ratio: a.fix_aspect_ratio,
        zero_tangent: a.zero_tangent,
        fix_principal_point: a.fix_principal_point,
        fix_k3: a.fix_k3,
    };
    let opts = CalibrationOptions {
        board,
        detector: match a.detector {
            DetectorArg::Auto => Detector::Auto,
            DetectorArg::Sb => Detector::SectorBased,
            DetectorArg::Classic => Detector::Classic,
        },
        subpix,
        flags,
        rejection: (!a.no_reject).then(|| RejectionRule {
            k: a.reject_k,
            ..RejectionRule::default()
        }),
        holdout: !a.no_holdout,
        refine_sb: !a.no_sb_refine,
        refiner: match a.refine {
            RefineArg::Cornersubpix => Refiner::CornerSubPix,
            RefineArg::Saddle => Refiner::Saddle,
        },
        subpix_criteria: (a.subpix_max_iter, a.subpix_eps_px),
    };
    Ok(Config {
        dir,
        opts,
        out,
        outputs,
        overlay_dir,
    })
}

pub fn run(a: CalibrateArgs) -> Result<ExitStatus> {
    let cfg = config(&a)?;
    let t_detect = Instant::now();
    let set = detect_folder(&cfg.dir, &cfg.opts)?;
    let detect_s = t_detect.elapsed().as_secs_f64();
    for v in set.failures() {
        eprintln!(
            "warning: {}: {} — {}",
            v.name,
            v.status.label(),
            v.status.detail(&cfg.opts.board)
        );
    }
    let cal = calibrate(&set, &cfg.opts)?;
    let t_out = Instant::now();
    for d in &cal.dropped {
        eprintln!(
            "note: {}: dropped as an outlier view ({:.3} px > threshold {:.3} px, round {})",
            d.name, d.rms_px, d.threshold_px, d.round
        );
    }
    let source = cfg.dir.display().to_string();
    let md = report::report_markdown(&cal, &set, &source);
    let file = CalibrationFile::from_calibration(&cal, &cfg.opts);
    let mut texts: Vec<(PathBuf, String)> = vec![
        (cfg.outputs[0].clone(), to_opencv_yaml(&file)),
        (cfg.outputs[1].clone(), md.clone()),
        (
            cfg.outputs[2].clone(),
            report::views_table(Some(&cal), &set).render(Format::Csv),
        ),
        (
            cfg.outputs[3].clone(),
            plots::per_view_chart_svg(&cal, &set)?,
        ),
        (cfg.outputs[4].clone(), plots::coverage_map_svg(&cal, &set)?),
    ];
    if a.ros {
        let name = cfg
            .out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "camera".into());
        texts.push((cfg.outputs[5].clone(), to_ros_yaml(&cal.camera, &name)));
    }
    for (p, t) in &texts {
        write_atomic(p, t.as_bytes())?;
    }
    let mut status = if set.failures().next().is_some() {
        ExitStatus::Partial
    } else {
        ExitStatus::Success
    };
    if let Some(overlay_dir) = &cfg.overlay_dir {
        let dir = OutDir::open(overlay_dir, &[&cfg.dir], "calibrate", Policy::Add, a.force)?;
        let failed: Vec<String> = cal
            .used
            .par_iter()
            .filter_map(|u| {
                let v = &set.views[u.view];
                let r = (|| -> Result<()> {
                    let img = load_gray(&v.path)?;
                    let pic = cv::draw_calibration_overlay(
                        &img,
                        (cfg.opts.board.inner_cols, cfg.opts.board.inner_rows),
                        &v.corners_px,
                        &cal.reprojected(u),
                    )?;
                    let stem = v
                        .path
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    let bytes = cv::encode_rgb(".png", &pic)?;
                    dir.write(&format!("{stem}.png"), &bytes)?;
                    Ok(())
                })();
                r.err()
                    .map(|e| format!("{}: overlay not written: {e:#}", v.name))
            })
            .collect();
        for f in &failed {
            eprintln!("warning: {f}");
            status = ExitStatus::Partial;
        }
        if failed.len() < cal.used.len() {
            eprintln!(
                "wrote {} overlays in {}",
                cal.used.len() - failed.len(),
                overlay_dir.display()
            );
        }
    }
    print!("{md}");
    if a.timings {
        let t = &cal.timing;
        eprintln!(
            "timings (wall, s): read+detect+refine {detect_s:.4} ({} files, {} threads); calibrate {:.4}; \
             recipe total {:.4}; rejection {:.4} ({} recalibrations); hold-out {:.4}; report+files {:.4}",
            set.views.len(),
            rayon::current_num_threads(),
            t.calibrate_s,
            detect_s + t.calibrate_s,
            t.rejection_s,
            t.rejection_calibrations,
            t.holdout_s,
            t_out.elapsed().as_secs_f64()
        );
    }
    for (p, _) in &texts {
        eprintln!("wrote {}", p.display());
    }
    let unusable = set
        .views
        .iter()
        .filter(|v| !matches!(v.status, ViewStatus::Ok))
        .count();
    if unusable > 0 {
        eprintln!(
            "{unusable} of {} files could not be used (listed above); exit code 3",
            set.views.len()
        );
    }
    Ok(status)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inside_checks_are_lexical_and_resolve_parents() {
        let d = tempfile::tempdir().unwrap();
        let input = d.path().join("in");
        std::fs::create_dir(&input).unwrap();
        assert!(is_inside(&input.join("x.yml"), &input));
        assert!(is_inside(&input.join("new/sub/x.yml"), &input));
        assert!(is_inside(&input.join("../in/x.yml"), &input));
        assert!(!is_inside(&d.path().join("out/x.yml"), &input));
        assert!(!is_inside(&d.path().join("in2/x.yml"), &input));
        assert_eq!(
            beside(Path::new("calib/a.yml"), ".report.md"),
            PathBuf::from("calib/a.report.md")
        );
    }
}
