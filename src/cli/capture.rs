//! `tendon-bench init DIR` and `tendon-bench capture DATASET --source SRC`.

use super::ExitStatus;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use tendon_bench::capture::init::{init, options_from_text, InitOptions};
use tendon_bench::capture::{capture, count, CaptureOptions};

/// Write a session skeleton to edit: session.toml, a dataset folder with a commented rig.toml
/// and an empty manifest.csv, calibration/, README.txt with the next steps. Never overwrites.
#[derive(Debug, Args)]
pub struct InitArgs {
    /// The session folder (created when absent).
    pub dir: PathBuf,
    /// Name of the dataset folder inside the session.
    #[arg(long, default_value = "module-1")]
    pub dataset: String,
    /// Number of joints (1–3).
    #[arg(long, default_value_t = 1)]
    pub joints: usize,
    /// Joint length(s) (mm): one for all joints or one per joint, base first.
    #[arg(long, default_value = "6")]
    pub length_mm: String,
    /// Marker colours, one per joint, base first (red, orange, yellow, green, cyan, blue,
    /// magenta) [default: the first --joints of red,green,blue].
    #[arg(long)]
    pub colours: Option<String>,
    /// Background pattern: inner corners, columns x rows.
    #[arg(long, default_value = "19x11")]
    pub pattern: String,
    /// Side of a background pattern square (mm).
    #[arg(long, default_value_t = 2.0)]
    pub pattern_square_mm: f64,
    /// Marker plane above the pattern plane: the module's radius (mm).
    #[arg(long, default_value_t = 2.0)]
    pub marker_height_mm: f64,
    /// A calibration file (OpenCV or ROS) to copy into the dataset as camera.yml (camera.xml,
    /// camera.json, with .gz when compressed: named by its format, which OpenCV goes by).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Calibration board of calibration/ (inner corners CxR), written into session.toml.
    #[arg(long)]
    pub board: Option<String>,
    /// Square size of --board (mm).
    #[arg(long, default_value_t = 25.0)]
    pub board_square_mm: f64,
}

pub fn run_init(a: InitArgs) -> Result<ExitStatus> {
    let rest = InitOptions {
        dataset: a.dataset,
        pattern_square_mm: a.pattern_square_mm,
        marker_height_mm: a.marker_height_mm,
        calibration: a.calibration,
        board: a.board.map(|b| (b, a.board_square_mm)),
        ..InitOptions::default()
    };
    let o = options_from_text(
        a.joints,
        &a.length_mm,
        a.colours.as_deref(),
        &a.pattern,
        rest,
    )?;
    let r = init(&a.dir, &o)?;
    r.lines(&a.dir).iter().for_each(|l| println!("{l}"));
    Ok(ExitStatus::Success)
}

/// Grab frames into a dataset from a camera, a video or an image sequence, with their tensions,
/// and measure each at once (angles, σ, flags) so a bad frame can be re-taken.
///
/// Without --plan or --tension-log: interactive — Enter grabs the current frame and asks for the
/// tension and the case; u undoes the last capture; q quits.
#[derive(Debug, Args)]
pub struct CaptureArgs {
    /// The dataset folder (rig.toml naming the calibration; see `tendon-bench init`).
    pub dataset: PathBuf,
    /// /dev/videoN or a camera index (V4L2), a video file, or an image-sequence pattern
    /// such as frames/%04d.png.
    #[arg(long)]
    pub source: String,
    /// CSV tension_n,case[,time_s]: one capture per row (a video: the frame nearest time_s;
    /// '-': stdin).
    #[arg(long, conflicts_with = "tension_log")]
    pub plan: Option<PathBuf>,
    /// CSV time_s,tension_n from a load cell, with a video: one capture per steady load.
    #[arg(long)]
    pub tension_log: Option<PathBuf>,
    /// With --tension-log: the tension must have been steady this long (s).
    #[arg(long, default_value_t = 1.0)]
    pub settle_s: f64,
    /// With --tension-log: the loading case written for every capture.
    #[arg(long, default_value_t = 1)]
    pub case: u32,
    /// With --plan and a camera: capture every this many seconds instead of on Enter.
    #[arg(long)]
    pub interval_s: Option<f64>,
    /// Frame rate of the source (s⁻¹): needed for an image sequence's time_s (default 1);
    /// overrides a video's.
    #[arg(long)]
    pub fps: Option<f64>,
    /// Find the pattern on this image instead of the source's first frame.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Let capture rewrite a manifest.csv that was written by hand (adding its rows). Frame
    /// files are never replaced, with or without --force: new frames are numbered after every
    /// frame on disk and in the manifest.
    #[arg(long)]
    pub force: bool,
}

pub fn run_capture(a: CaptureArgs) -> Result<ExitStatus> {
    let o = CaptureOptions {
        dataset: a.dataset,
        source: a.source,
        plan: a.plan,
        tension_log: a.tension_log,
        settle_s: a.settle_s,
        case: a.case,
        interval_s: a.interval_s,
        fps: a.fps,
        reference: a.reference,
        force: a.force,
    };
    let (mut input, mut out) = (std::io::stdin().lock(), std::io::stdout().lock());
    let run = capture(&o, tendon_bench::camera::read_camera, &mut input, &mut out)?;
    drop(out);
    let done = run.recorder.captured();
    let n = done.len() as u64;
    let flagged = done.iter().filter(|c| !c.ok()).count();
    if let Some(e) = run.stopped {
        eprintln!("error: {:#}", anyhow::Error::from(e));
        eprintln!(
            "capture stopped after writing {} into {} (listed in manifest.csv; {flagged} flagged or failed)",
            count(n, "frame"),
            o.dataset.display()
        );
        return Ok(ExitStatus::Partial);
    }
    eprintln!(
        "captured {} into {} ({flagged} flagged or failed)",
        count(n, "frame"),
        o.dataset.display()
    );
    Ok(ExitStatus::partial_if(flagged > 0))
}
