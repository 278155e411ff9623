//! The calibration output set of `calibrate`: where each file goes beside the calibration file
//! `<dir>/<stem>.<ext>`, the checks before anything is written, the bytes of every file, the
//! overlay pictures, and the lines the command prints about a calibration.
//!
//! # Files
//! `<stem>.<ext>` (OpenCV FileStorage by extension: .yml/.yaml, .xml, .json, optionally .gz),
//! `<stem>.report.md`, `<stem>.views.csv`, `<stem>.per-view.svg`, `<stem>.coverage.svg`, with ROS
//! output `<stem>.camera_info.yaml`; the folders `<stem>.plots/` (residual pictures, the 1σ
//! projection-uncertainty map) and with overlays `<stem>.overlays/<view>.png`.
//!
//! Residuals and thresholds in the printed lines are image pixels (px); positions are pixel
//! coordinates, x right, y down, origin at the top-left pixel's centre (OpenCV's convention).

use super::calibfile::{to_opencv_bytes, to_ros_yaml, CalibFileError};
use super::calibrate::{Calibration, CalibrationOptions, DetectionSet, HoldOut, ViewStatus};
use super::images::load_gray;
use super::plots::{self, PlotError};
use super::settings::{CalibrateSettings, SettingsError};
use super::{report, BoardGeometry, CalibrationFile};
use crate::cv::{self, CvError};
use crate::output::{write_atomic, Format, OutDir, Policy};
use rayon::prelude::*;
use std::path::{Component, Path, PathBuf};
use thiserror::Error;

/// Why the output set cannot be planned or assembled.
#[derive(Debug, Error)]
pub enum OutputSetError {
    /// An output path lies inside the folder of photos.
    #[error("output {output} is inside the input folder {input}; nothing is written there — choose another --out")]
    InsideInput {
        /// The output path.
        output: String,
        /// The input folder.
        input: String,
    },
    /// An output exists and overwriting was not asked for.
    #[error("{0} already exists (pass --force to overwrite)")]
    Exists(String),
    /// The calibration file cannot be encoded.
    #[error(transparent)]
    File(#[from] CalibFileError),
    /// A chart cannot be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// OpenCV refused (ROS file, overlay).
    #[error(transparent)]
    Cv(#[from] CvError),
    /// A file or folder could not be written, or the output guard refused it.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// The output guard refused a folder.
    #[error(transparent)]
    Guard(#[from] crate::output::GuardError),
    /// `--out` is not a calibration file name.
    #[error("{0}")]
    OutPath(String),
}

/// The calibration file to write: `out`, or calib/<name of the photo folder>.yml; a folder
/// or an extension OpenCV's FileStorage does not write is refused.
pub fn calibration_path(out: Option<&Path>, photos: &Path) -> Result<PathBuf, OutputSetError> {
    let out = match out {
        Some(o) => o.to_path_buf(),
        None => {
            let name = absolute(photos)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "camera".into());
            PathBuf::from("calib").join(format!("{name}.yml"))
        }
    };
    if out.is_dir() {
        return Err(OutputSetError::OutPath(format!(
            "--out {} is a folder; give a file name such as {}/camera.yml",
            out.display(),
            out.display()
        )));
    }
    if crate::cv::storage::StorageFormat::from_path(&out).is_none() {
        return Err(OutputSetError::OutPath(format!(
            "--out {}: OpenCV's FileStorage writes .yml, .yaml, .xml and .json files (each optionally .gz); choose one of these extensions",
            out.display()
        )));
    }
    Ok(out)
}

/// The output's name without its extension (and without `.gz`).
pub fn stem(out: &Path) -> String {
    let name = out
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "calibration".into());
    let base = name.strip_suffix(".gz").unwrap_or(&name).to_string();
    match base.rsplit_once('.') {
        Some((s, _)) if !s.is_empty() => s.to_string(),
        _ => base,
    }
}

/// `dir/stem<suffix>` beside `out`.
pub fn beside(out: &Path, suffix: &str) -> PathBuf {
    out.with_file_name(format!("{}{suffix}", stem(out)))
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
/// (`..` and symlinks applied; see [`crate::output::guard::resolve`]). Unresolvable paths count
/// as inside (refused).
pub fn is_inside(path: &Path, dir: &Path) -> bool {
    use crate::output::guard::resolve;
    match (resolve(path), resolve(dir)) {
        (Ok(p), Ok(d)) => p.starts_with(d),
        _ => true,
    }
}

/// Why a calibration cannot start: a setting refused, the photos not a folder, or an output
/// that may not be written.
#[derive(Debug, Error)]
pub enum JobError {
    /// A setting is refused.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The photos path is not a folder.
    #[error("{0}: not a folder (give the folder of calibration photos)")]
    NotAFolder(String),
    /// An output may not be written.
    #[error(transparent)]
    Output(#[from] OutputSetError),
}

/// A calibration ready to run: the folder of photos, the validated options and where every
/// file goes (checked: nothing inside the photo folder, nothing replaced without `force`).
pub struct CalibrationJob {
    /// The folder of photos.
    pub dir: PathBuf,
    /// The validated options.
    pub opts: CalibrationOptions,
    /// The output files.
    pub plan: OutputPlan,
}

impl CalibrationJob {
    /// The job of calibrating the photos in `images_dir` with `settings`, writing `out`
    /// (default: calib/<folder name>.yml) and its companions (`ros`: camera_info, `overlays`:
    /// the overlay folder); earlier outputs are replaced only with `force`.
    pub fn prepare(
        settings: &CalibrateSettings,
        images_dir: &Path,
        out: Option<&Path>,
        ros: bool,
        overlays: bool,
        force: bool,
    ) -> Result<CalibrationJob, JobError> {
        let opts = settings.options()?;
        let dir = images_dir.to_path_buf();
        if !dir.is_dir() {
            return Err(JobError::NotAFolder(dir.display().to_string()));
        }
        let out = calibration_path(out, &dir)?;
        let plan = OutputPlan::new(&out, ros, overlays);
        plan.check(&dir, force)?;
        Ok(CalibrationJob { dir, opts, plan })
    }
}

/// The `--timings` line: wall seconds of reading + detection + refinement (`detect_s`, on
/// `threads` threads), calibration, rejection, hold-out, uncertainty, and report + files
/// (`files_s`).
pub fn timings_message(
    cal: &Calibration,
    set: &DetectionSet,
    detect_s: f64,
    files_s: f64,
    threads: usize,
) -> String {
    let t = &cal.timing;
    format!(
        "timings (wall, s): read+detect+refine {detect_s:.4} ({} files, {threads} threads); calibrate {:.4}; \
         recipe total {:.4}; rejection {:.4} ({} recalibrations); hold-out {:.4}; uncertainty {:.4}; report+files {:.4}",
        set.views.len(),
        t.calibrate_s,
        detect_s + t.calibrate_s,
        t.rejection_s,
        t.rejection_calibrations,
        t.holdout_s,
        t.uncertainty_s,
        files_s
    )
}

/// Where every file of one calibration goes.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputPlan {
    /// The calibration file.
    pub out: PathBuf,
    /// The calibration file, report, views table, the two charts and (ROS) camera_info.
    pub files: Vec<PathBuf>,
    /// `<stem>.overlays/` when overlays are asked for.
    pub overlay_dir: Option<PathBuf>,
    /// `<stem>.plots/`: the residual pictures and the uncertainty map.
    pub plots_dir: PathBuf,
}

impl OutputPlan {
    /// The files beside `out`; `ros`: also camera_info, `overlays`: the overlay folder.
    pub fn new(out: &Path, ros: bool, overlays: bool) -> OutputPlan {
        let mut files = vec![
            out.to_path_buf(),
            beside(out, ".report.md"),
            beside(out, ".views.csv"),
            beside(out, ".per-view.svg"),
            beside(out, ".coverage.svg"),
        ];
        if ros {
            files.push(beside(out, ".camera_info.yaml"));
        }
        OutputPlan {
            out: out.to_path_buf(),
            files,
            overlay_dir: overlays.then(|| beside(out, ".overlays")),
            plots_dir: beside(out, ".plots"),
        }
    }

    /// Refuses an output inside the photo folder `input`, or one that exists unless `force`.
    pub fn check(&self, input: &Path, force: bool) -> Result<(), OutputSetError> {
        for p in self
            .files
            .iter()
            .chain(self.overlay_dir.iter())
            .chain(std::iter::once(&self.plots_dir))
        {
            if is_inside(p, input) {
                return Err(OutputSetError::InsideInput {
                    output: p.display().to_string(),
                    input: input.display().to_string(),
                });
            }
            if p.exists() && !force {
                return Err(OutputSetError::Exists(p.display().to_string()));
            }
        }
        Ok(())
    }

    /// The bytes of every file of [`OutputPlan::files`], in order; `camera_name` names the
    /// camera in the ROS file (default: the output's stem).
    pub fn contents(
        &self,
        cal: &Calibration,
        set: &DetectionSet,
        opts: &CalibrationOptions,
        source: &str,
        camera_name: Option<&str>,
    ) -> Result<Vec<(PathBuf, Vec<u8>)>, OutputSetError> {
        let o = OutputSet::new(cal, set, opts, source, camera_name)?;
        let mut bodies = vec![
            to_opencv_bytes(&o.file, &self.out)?,
            o.report_md.into_bytes(),
            o.views_csv.into_bytes(),
            o.per_view_svg.into_bytes(),
            o.coverage_svg.into_bytes(),
        ];
        if self.files.len() > bodies.len() {
            let name = camera_name.map_or_else(|| stem(&self.out), String::from);
            bodies.push(to_ros_yaml(&cal.camera, &name)?.into_bytes());
        }
        Ok(self.files.iter().cloned().zip(bodies).collect())
    }
}

/// The contents of a calibration's output set, by role — the one place they are assembled:
/// `calibrate` writes them beside its calibration file (`<stem>.report.md`, …, see
/// [`OutputPlan`]), the session's calibrate stage into its folder (`camera.yml`, `report.md`,
/// `views.csv`, `per-view.svg`, `coverage.svg`).
pub struct OutputSet {
    /// The calibration file (encoded by the output's extension).
    pub file: CalibrationFile,
    /// The calibration report (Markdown).
    pub report_md: String,
    /// The per-view table (CSV).
    pub views_csv: String,
    /// The per-view RMS chart (SVG).
    pub per_view_svg: String,
    /// The coverage map of the detected points (SVG).
    pub coverage_svg: String,
}

impl OutputSet {
    /// Assembles the set for `cal` from the views `set`; `source` names the photos in the report,
    /// `camera_name` names the camera in the file.
    pub fn new(
        cal: &Calibration,
        set: &DetectionSet,
        opts: &CalibrationOptions,
        source: &str,
        camera_name: Option<&str>,
    ) -> Result<OutputSet, OutputSetError> {
        let mut file = CalibrationFile::from_calibration(cal, opts);
        file.camera_name = camera_name.map(String::from);
        Ok(OutputSet {
            file,
            report_md: report::report_markdown(cal, set, source),
            views_csv: report::views_table(Some(cal), set).render(Format::Csv),
            per_view_svg: plots::per_view_chart_svg(cal, set)?,
            coverage_svg: plots::coverage_map_svg(cal, set)?,
        })
    }
}

/// An error and its sources, `outer: inner: …`.
pub(crate) fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(c) = src {
        s.push_str(&format!(": {c}"));
        src = c.source();
    }
    s
}

/// Writes `<view>.png` with the detected corners and the reprojected points of every kept view
/// into `dir`; returns one `name: overlay not written: why` line per view that failed.
pub fn write_overlays(
    cal: &Calibration,
    set: &DetectionSet,
    board: &BoardGeometry,
    dir: &OutDir,
) -> Vec<String> {
    cal.used
        .par_iter()
        .filter_map(|u| {
            let v = &set.views[u.view];
            let r = (|| -> Result<(), Box<dyn std::error::Error>> {
                let img = load_gray(&v.path)?;
                let pic = cv::draw_calibration_overlay(
                    &img,
                    (board.inner_cols, board.inner_rows),
                    &v.corners_px,
                    &cal.reprojected(u, set),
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
                .map(|e| format!("{}: overlay not written: {}", v.name, chain(e.as_ref())))
        })
        .collect()
}

/// One `warning:` line per file of `set` without a usable board.
pub fn detection_messages(set: &DetectionSet, board: &BoardGeometry) -> Vec<String> {
    set.failures()
        .map(|v| {
            format!(
                "warning: {}: {} — {}",
                v.name,
                v.status.label(),
                v.status.detail(board)
            )
        })
        .collect()
}

/// The lines printed to stderr after a calibration: dropped views, corners left out as gross
/// errors, flagged views (`note:`), near-duplicates and warnings (`warning:`).
pub fn calibration_messages(cal: &Calibration) -> Vec<String> {
    let mut m: Vec<String> = cal
        .dropped
        .iter()
        .map(|d| format!("note: {}", d.describe()))
        .collect();
    m.extend(cal.rejected_corners.iter().map(|r| format!(
        "note: {}: point {} (id {}) at ({:.1}, {:.1}) px left out as a gross error: residual {:.3} px > {:.3} px",
        r.name, r.index, r.id, r.at_px.x, r.at_px.y, r.residual_px, r.threshold_px
    )));
    m.extend(cal.flagged.iter().map(|f| {
        format!(
            "note: {}: high RMS {:.3} px (> {:.3} px): flagged, kept",
            f.name, f.rms_px, f.threshold_px
        )
    }));
    m.extend(cal.duplicates.iter().map(|d| {
        format!(
            "warning: {}: near-duplicate of {} (points within {:.3} px RMS): not used",
            d.name, d.of, d.rms_px
        )
    }));
    m.extend(cal.warnings.iter().map(|w| format!("warning: {w}")));
    m
}

/// True when the run is partial: an unusable file, a near-duplicate or a warning.
pub fn is_partial(cal: &Calibration, set: &DetectionSet) -> bool {
    set.failures().next().is_some() || !cal.duplicates.is_empty() || !cal.warnings.is_empty()
}

/// The closing lines: the summary, the hold-out comparison and the count of unusable files
/// (`partial`: the run's exit code is 3).
pub fn closing_messages(cal: &Calibration, set: &DetectionSet, partial: bool) -> Vec<String> {
    let mut m = vec![cal.summary_line()];
    if let HoldOut::Done { inside, agrees, .. } = &cal.holdout {
        m.push(format!(
            "hold-out: the two half-calibrations differ by at most {:.3} px inside the observed region ({})",
            inside.max_px,
            if *agrees { "agree" } else { "DISAGREE" }
        ));
    }
    let unusable = set
        .views
        .iter()
        .filter(|v| !matches!(v.status, ViewStatus::Ok))
        .count();
    if unusable > 0 {
        m.push(format!(
            "{unusable} of {} files could not be used (listed above); exit code 3",
            set.views.len()
        ));
    } else if partial {
        m.push("exit code 3: see the warnings above".into());
    }
    m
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

    #[test]
    fn the_plan_names_every_file_beside_the_calibration() {
        let p = OutputPlan::new(Path::new("out/cam.yml.gz"), true, true);
        let names: Vec<String> = p.files.iter().map(|f| f.display().to_string()).collect();
        assert_eq!(
            names,
            [
                "out/cam.yml.gz",
                "out/cam.report.md",
                "out/cam.views.csv",
                "out/cam.per-view.svg",
                "out/cam.coverage.svg",
                "out/cam.camera_info.yaml"
            ]
        );
        assert_eq!(p.overlay_dir, Some(PathBuf::from("out/cam.overlays")));
        assert_eq!(p.plots_dir, PathBuf::from("out/cam.plots"));
    }
}

/// What [`write_outputs`] wrote: warnings (pictures, overlays), the report to print, the
/// `wrote …` lines, and whether the run is partial (see [`is_partial`]; a failed overlay too).
#[derive(Debug, Clone)]
pub struct Written {
    /// Warning lines for the terminal (pictures, overlays).
    pub warnings: Vec<String>,
    /// The Markdown report, as written beside the calibration.
    pub report_md: String,
    /// One `wrote …` line per file or folder written.
    pub wrote: Vec<String>,
    /// The run is partial ([`is_partial`], or an overlay failed).
    pub partial: bool,
}

/// Writes the whole output set of `plan` for a calibration of the photos in `input`: the
/// files beside the calibration (atomically), the pictures into `<stem>.plots/` and the
/// overlays into `<stem>.overlays/` (both opened through the output guard).
pub fn write_outputs(
    plan: &OutputPlan,
    cal: &Calibration,
    set: &DetectionSet,
    opts: &CalibrationOptions,
    input: &Path,
    camera_name: Option<&str>,
    force: bool,
) -> Result<Written, OutputSetError> {
    let source = input.display().to_string();
    let files = plan.contents(cal, set, opts, &source, camera_name)?;
    for (p, t) in &files {
        write_atomic(p, t)?;
    }
    let mut warnings = Vec::new();
    let (pictures, no_map) = plots::picture_files(cal, set)?;
    let plots = OutDir::open(&plan.plots_dir, &[input], "calibrate", Policy::Add, force)?;
    for (name, svg) in &pictures {
        plots.write(name, svg.as_bytes())?;
    }
    warnings.extend(no_map.iter().map(|why| format!("warning: {why}")));
    let mut partial = is_partial(cal, set);
    let mut wrote: Vec<String> = Vec::new();
    if let Some(overlay_dir) = &plan.overlay_dir {
        let dir = OutDir::open(overlay_dir, &[input], "calibrate", Policy::Add, force)?;
        let failed = write_overlays(cal, set, &opts.board, &dir);
        partial |= !failed.is_empty();
        warnings.extend(failed.iter().map(|f| format!("warning: {f}")));
        if failed.len() < cal.used.len() {
            warnings.push(format!(
                "wrote {} overlays in {}",
                cal.used.len() - failed.len(),
                overlay_dir.display()
            ));
        }
    }
    wrote.extend(files.iter().map(|(p, _)| format!("wrote {}", p.display())));
    wrote.push(format!(
        "wrote {} pictures in {} (residuals of every view, one per view{})",
        pictures.len(),
        plan.plots_dir.display(),
        if no_map.is_none() {
            ", the uncertainty map"
        } else {
            ""
        }
    ));
    Ok(Written {
        warnings,
        report_md: String::from_utf8_lossy(&files[1].1).into_owned(),
        wrote,
        partial,
    })
}
