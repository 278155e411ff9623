//! `tendon-bench init DIR` and `tendon-bench capture DATASET --source SRC`.

use super::ExitStatus;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;
use tendon_bench::capture::init::{init, InitOptions};
use tendon_bench::capture::{
    parse_log, parse_plan, run_interactive, run_log, run_plan, set_reference, Recorder, Source,
    SourceSpec, Trigger,
};
use tendon_bench::measure::Settings;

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
    /// Marker colours, base first (red, orange, yellow, green, cyan, blue, magenta).
    #[arg(long, default_value = "red,green,blue")]
    pub colours: String,
    /// Background pattern: inner corners, columns x rows.
    #[arg(long, default_value = "19x11")]
    pub pattern: String,
    /// Side of a background pattern square (mm).
    #[arg(long, default_value_t = 2.0)]
    pub pattern_square_mm: f64,
    /// Marker plane above the pattern plane: the module's radius (mm).
    #[arg(long, default_value_t = 2.0)]
    pub marker_height_mm: f64,
    /// A calibration file (OpenCV or ROS) to copy into the dataset as camera.yml.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Calibration board of calibration/ (inner corners CxR), written into session.toml.
    #[arg(long)]
    pub board: Option<String>,
    /// Square size of --board (mm).
    #[arg(long, default_value_t = 25.0)]
    pub board_square_mm: f64,
}

fn list_f64(name: &str, s: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .with_context(|| format!("invalid parameter {name} = {s}: {x:?} is not a number"))
        })
        .collect()
}

pub fn run_init(a: InitArgs) -> Result<ExitStatus> {
    if !(1..=3).contains(&a.joints) {
        bail!("invalid parameter --joints = {}: 1 to 3 joints", a.joints);
    }
    let mut lengths = list_f64("--length-mm", &a.length_mm)?;
    if lengths.len() == 1 {
        lengths = vec![lengths[0]; a.joints];
    }
    let colours: Vec<String> = a
        .colours
        .split(',')
        .map(|c| c.trim().to_string())
        .take(a.joints)
        .collect();
    let (c, r) = a
        .pattern
        .split_once(['x', 'X'])
        .and_then(|(c, r)| Some((c.trim().parse().ok()?, r.trim().parse().ok()?)))
        .with_context(|| {
            format!(
                "invalid parameter --pattern = {}: expected CxR, e.g. 19x11",
                a.pattern
            )
        })?;
    let o = InitOptions {
        dataset: a.dataset,
        lengths_mm: lengths,
        colours,
        pattern_corners: [c, r],
        pattern_square_mm: a.pattern_square_mm,
        marker_height_mm: a.marker_height_mm,
        calibration: a.calibration,
        board: a.board.map(|b| (b, a.board_square_mm)),
    };
    let r = init(&a.dir, &o)?;
    for f in &r.written {
        println!("wrote {}", a.dir.join(f).display());
    }
    for f in &r.kept {
        println!(
            "kept  {} (exists; never overwritten)",
            a.dir.join(f).display()
        );
    }
    println!("next steps: {}", a.dir.join("README.txt").display());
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
    /// CSV tension_n,case[,time_s]: one capture per row (a video: the frame nearest time_s).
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
    /// Let capture rewrite a manifest.csv that was written by hand.
    #[arg(long)]
    pub force: bool,
}

pub fn run_capture(a: CaptureArgs) -> Result<ExitStatus> {
    if !(a.settle_s.is_finite() && a.settle_s > 0.0 && a.settle_s <= 600.0) {
        bail!("invalid parameter --settle-s = {}: (0, 600] s", a.settle_s);
    }
    if let Some(f) = a.fps {
        if !(f.is_finite() && f > 0.0 && f <= 10_000.0) {
            bail!("invalid parameter --fps = {f}: (0, 10000] frames/s");
        }
    }
    if let Some(s) = a.interval_s {
        if !(s.is_finite() && (0.0..=3600.0).contains(&s)) {
            bail!("invalid parameter --interval-s = {s}: [0, 3600] s");
        }
    }
    // Read every input before touching the dataset.
    let plan = match &a.plan {
        Some(p) => {
            let t = tendon_bench::input::read_text(
                p,
                "capture plan",
                tendon_bench::input::limits::TABLE_CSV,
            )?;
            Some(parse_plan(p, &t)?)
        }
        None => None,
    };
    let log = match &a.tension_log {
        Some(p) => {
            let t = tendon_bench::input::read_text(
                p,
                "tension log",
                tendon_bench::input::limits::TABLE_CSV,
            )?;
            Some(parse_log(p, &t)?)
        }
        None => None,
    };
    let spec = SourceSpec::parse(&a.source)?;
    let mut rec = Recorder::open(
        &a.dataset,
        Settings::default(),
        a.force,
        super::measure::read_calibration,
    )?;
    let mut source = Source::open(&spec, a.fps)?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let first = set_reference(&mut rec, &mut source, a.reference.as_deref(), &mut out)?;
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let n = if let (Some(plan), Some(p)) = (&plan, &a.plan) {
        let trigger = match a.interval_s {
            Some(s) => Trigger::Interval(s),
            None => Trigger::Enter,
        };
        run_plan(
            &mut rec,
            &mut source,
            first,
            plan,
            p,
            trigger,
            &mut input,
            &mut out,
        )?
    } else if let (Some(log), Some(p)) = (&log, &a.tension_log) {
        run_log(
            &mut rec,
            &mut source,
            first,
            log,
            p,
            a.settle_s,
            a.case,
            &mut out,
        )?
    } else {
        if !std::io::stdin().is_terminal() {
            eprintln!("capture: reading commands from stdin (not a terminal)");
        }
        run_interactive(&mut rec, &mut source, first, &mut input, &mut out)?
    };
    let flagged = rec.captured().iter().filter(|c| !c.ok()).count();
    eprintln!(
        "captured {n} frame(s) into {} ({flagged} flagged or failed)",
        a.dataset.display()
    );
    Ok(if flagged > 0 {
        ExitStatus::Partial
    } else {
        ExitStatus::Success
    })
}
