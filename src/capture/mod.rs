//! From the bench to a dataset: `init` writes a session skeleton, `capture` grabs frames from a
//! camera, a video or an image sequence into a dataset with their tensions, and measures each
//! frame at once so a bad one can be re-taken while the load still hangs.
//!
//! This module owns the capture loop and its inputs (plans, load-cell logs, the source); frames
//! come through [`crate::cv::video`], are measured by [`crate::measure::measure_frame`] against
//! the pattern found once on a reference frame, and the dataset format is
//! [`crate::dataset`]'s. Every file goes through the output guard ([`crate::output::OutDir`],
//! journal owner [`recorder::DATASET_OWNER`]): each frame and each manifest version is written
//! atomically, the frame first, so a killed capture loses at most the frame being written and
//! leaves a dataset `dataset check` accepts.
//!
//! # Modes
//! - **interactive**: each Enter grabs the current frame, asks for the tension (N) and the case,
//!   writes, measures and prints every joint's angle, σ and flags; `u` undoes the last capture
//!   (its manifest row, then its file), `q` quits.
//! - **plan** (`tension_n,case[,time_s]`): one capture per row — with a camera on Enter or every
//!   `interval_s`; with a video the frame nearest each `time_s` (or the next frame); with a
//!   sequence the next image.
//! - **tension log** (`time_s,tension_n`) with a video: one capture per steady stretch of the
//!   log ([`plan::plateaus`]), at the stretch's end, tension = its mean over `settle_s`; the
//!   frame's time and the tension's spread go into the manifest's extra columns
//!   `source_time_s`, `tension_spread_n`, `tension_samples`.
//!
//! # Units and conventions
//! Times in seconds from the first frame of the source (`_s`), tensions in newtons (`_n`).
//! A video frame *i* is at time *i*/fps.

pub mod init;
pub mod plan;
pub mod recorder;
pub mod source;

pub use plan::{parse_log, parse_plan, plateaus, LogSample, PlanRow, Plateau};
pub use recorder::{Captured, Recorder};
pub use source::{Source, SourceFrame, SourceSpec};

use std::io::{BufRead, Write};
use std::path::Path;
use thiserror::Error;

/// Why a capture could not start or go on.
#[derive(Debug, Error)]
pub enum CaptureError {
    /// An option's value is out of range.
    #[error("invalid parameter {name} = {value}: {expected}")]
    Parameter {
        /// The option (e.g. `--fps`).
        name: &'static str,
        /// The value given.
        value: String,
        /// What is accepted (e.g. "(0, 600] s").
        expected: String,
    },
    /// The source cannot be opened or read, or gave no frame; the message names it.
    #[error("{0}")]
    Source(String),
    /// The dataset cannot be opened or its manifest is unusable.
    #[error("{0}")]
    Dataset(String),
    /// The pattern was not found on the reference frame, or no reference was set.
    #[error("pattern: {0}")]
    Pattern(String),
    /// The plan or tension log cannot be used (the message names the file and line).
    #[error(transparent)]
    Plan(#[from] plan::PlanError),
    /// A frame or the manifest could not be written.
    #[error("cannot write: {0}")]
    Write(String),
    /// Reading commands or writing to the terminal failed.
    #[error("terminal: {0}")]
    Io(std::io::Error),
    /// An input file (plan, log) could not be read.
    #[error(transparent)]
    Input(#[from] crate::input::InputError),
}

impl From<std::io::Error> for CaptureError {
    // Not `#[from]`: that would make the error its own source, and the message would be
    // printed twice in an error chain.
    fn from(e: std::io::Error) -> Self {
        CaptureError::Io(e)
    }
}

/// `n` and `noun`, the noun plural unless `n` is 1: "1 capture", "2 captures".
pub fn count(n: u64, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// When a plan row is captured from a camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger {
    /// On Enter.
    Enter,
    /// Every this many seconds.
    Interval(f64),
}

/// Finds the pattern on the reference: `reference` (an image file) or the source's first frame.
/// Returns the first frame when it was read from `source` (so it is not lost).
pub fn set_reference(
    rec: &mut Recorder,
    source: &mut Source,
    reference: Option<&Path>,
    out: &mut dyn Write,
) -> Result<Option<SourceFrame>, CaptureError> {
    let (frame, name, first) = match reference {
        Some(p) => {
            let bytes = std::fs::read(p)
                .map_err(|e| CaptureError::Source(format!("{}: cannot read: {e}", p.display())))?;
            let f = crate::cv::imgproc::decode(&bytes)
                .map_err(|e| CaptureError::Source(format!("{}: {e}", p.display())))?;
            (f, p.display().to_string(), None)
        }
        None => {
            let first = source.next_frame()?.ok_or_else(|| {
                CaptureError::Source(format!("{}: no frame to find the pattern on", source.name))
            })?;
            let f = clone_frame(&first.frame)?;
            (f, first.name.clone(), Some(first))
        }
    };
    let r = rec.set_reference(&frame, &name)?;
    writeln!(
        out,
        "pattern: {} corners, residual {:.3} px rms, {:.2} px/mm (found once, reused for every frame)",
        r.corners_used, r.residual_rms_px, r.px_per_mm
    )?;
    Ok(first)
}

fn clone_frame(f: &crate::cv::imgproc::Frame) -> Result<crate::cv::imgproc::Frame, CaptureError> {
    let png = f
        .encode(".png")
        .map_err(|e| CaptureError::Source(e.to_string()))?;
    crate::cv::imgproc::decode(&png).map_err(|e| CaptureError::Source(e.to_string()))
}

fn report(out: &mut dyn Write, c: &Captured) -> Result<(), CaptureError> {
    writeln!(out, "{} ({} N, case {}):", c.frame, c.tension_n, c.case)?;
    for l in c.lines() {
        writeln!(out, "{l}")?;
    }
    Ok(())
}

fn grab_one(
    rec: &mut Recorder,
    f: &SourceFrame,
    tension_n: f64,
    case: u32,
    extra: &[(&str, String)],
    out: &mut dyn Write,
) -> Result<Captured, CaptureError> {
    rec.check_size(f.frame.width(), f.frame.height(), &f.name)?;
    let original = f.original.as_ref().map(|(b, e)| (b.as_slice(), e.as_str()));
    let c = rec.grab(&f.frame, original, tension_n, case, extra)?;
    report(out, &c)?;
    Ok(c)
}

/// Captures one frame per plan row (see the module docs). Every `time_s` is checked against the
/// video's length before anything is written.
// Each argument is a distinct role (recorder, source and the frame already read from it, plan
// and its file for messages, trigger, console in/out); a struct would be built once per call.
#[allow(clippy::too_many_arguments)]
pub fn run_plan(
    rec: &mut Recorder,
    source: &mut Source,
    mut first: Option<SourceFrame>,
    plan: &[PlanRow],
    plan_file: &Path,
    trigger: Trigger,
    input: &mut dyn BufRead,
    out: &mut dyn Write,
) -> Result<usize, CaptureError> {
    if source.is_camera() {
        first = None; // the reference picture is not a capture of the first load
    }
    let fps = source.fps();
    let mut last_index: Option<u64> = None;
    for row in plan {
        if let Some(t) = row.time_s {
            if source.is_camera() {
                return Err(plan::PlanError::Row {
                    path: plan_file.to_path_buf(),
                    line: row.line,
                    message: "time_s picks a frame of a video or sequence, not of a camera".into(),
                }
                .into());
            }
            let i = (t * fps).round() as u64;
            if let Some(n) = source.frame_count() {
                if i >= n {
                    return Err(plan::PlanError::Row {
                        path: plan_file.to_path_buf(),
                        line: row.line,
                        message: format!(
                            "time_s = {t} is beyond the video's end ({} at {fps} frames/s = {:.3} s)",
                            count(n, "frame"),
                            n as f64 / fps
                        ),
                    }
                    .into());
                }
            }
            if last_index.is_some_and(|l| i < l) {
                return Err(plan::PlanError::Row {
                    path: plan_file.to_path_buf(),
                    line: row.line,
                    message: format!(
                        "time_s = {t} is earlier than the row before: times must increase"
                    ),
                }
                .into());
            }
            last_index = Some(i);
        }
    }
    let mut n = 0;
    for row in plan {
        if source.is_camera() {
            match trigger {
                Trigger::Enter => {
                    write!(
                        out,
                        "load {} N (case {}): press Enter to capture, q to stop > ",
                        row.tension_n, row.case
                    )?;
                    out.flush()?;
                    let mut line = String::new();
                    if input.read_line(&mut line)? == 0 || line.trim() == "q" {
                        break;
                    }
                }
                Trigger::Interval(s) => std::thread::sleep(std::time::Duration::from_secs_f64(s)),
            }
        }
        let frame = match row.time_s {
            Some(t) => {
                let i = (t * fps).round() as u64;
                match first.take() {
                    Some(f0) if i == 0 => Some(f0),
                    _ => {
                        source.skip_to(i)?;
                        source.next_frame()?
                    }
                }
            }
            None => match first.take() {
                Some(f0) => Some(f0),
                None => source.next_frame()?,
            },
        };
        let Some(f) = frame else {
            return Err(CaptureError::Source(format!(
                "{}: the source ended before {}:{} (after {})",
                source.name,
                plan_file.display(),
                row.line,
                count(n as u64, "capture")
            )));
        };
        let extra = vec![("source_time_s", format!("{:.4}", f.time_s))];
        grab_one(rec, &f, row.tension_n, row.case, &extra, out)?;
        n += 1;
    }
    Ok(n)
}

/// Captures one frame per steady stretch of a load-cell log (see the module docs).
// Each argument is a distinct role (recorder, source and the frame already read from it, log
// and its file for messages, settling time, loading case, console out), as for `run_plan`.
#[allow(clippy::too_many_arguments)]
pub fn run_log(
    rec: &mut Recorder,
    source: &mut Source,
    mut first: Option<SourceFrame>,
    log: &[LogSample],
    log_file: &Path,
    settle_s: f64,
    case: u32,
    out: &mut dyn Write,
) -> Result<usize, CaptureError> {
    if source.is_camera() {
        return Err(CaptureError::Parameter {
            name: "--tension-log",
            value: log_file.display().to_string(),
            expected: "a video or an image sequence (the log's times are the video's)".into(),
        });
    }
    let fps = source.fps();
    let n_frames = source.frame_count().ok_or_else(|| {
        CaptureError::Source(format!(
            "{}: frame count unknown: cannot match the log's times",
            source.name
        ))
    })?;
    let duration_s = n_frames as f64 / fps;
    let (t0, t1) = (log[0].time_s, log[log.len() - 1].time_s);
    let period = 1.0 / fps;
    if t0 > settle_s || t1 < duration_s - period - settle_s {
        return Err(plan::PlanError::File {
            path: log_file.to_path_buf(),
            message: format!(
                "the log covers {t0:.3}–{t1:.3} s but the video {} runs 0–{duration_s:.3} s: the log must cover the video to within --settle-s = {settle_s} s at each end",
                source.name
            ),
        }
        .into());
    }
    let stretches = plateaus(log, settle_s);
    if stretches.is_empty() {
        return Err(plan::PlanError::File {
            path: log_file.to_path_buf(),
            message: format!("no stretch where the tension was steady for {settle_s} s"),
        }
        .into());
    }
    let mut n = 0;
    for p in &stretches {
        // The last frame whose exposure [i/fps, (i+1)/fps) ends inside the stretch, but not
        // one before the stretch began.
        let last = ((p.capture_s * fps + 1e-9).floor() as i64 - 1).max(0) as u64;
        let first_in = (p.start_s * fps - 1e-9).ceil().max(0.0) as u64;
        let i = last.max(first_in).min(n_frames - 1);
        let f = match first.take() {
            Some(f0) if i == 0 => Some(f0),
            _ => {
                source.skip_to(i)?;
                source.next_frame()?
            }
        };
        let Some(f) = f else {
            break;
        };
        let extra = vec![
            ("source_time_s", format!("{:.4}", f.time_s)),
            ("tension_spread_n", format!("{:.5}", p.spread_n)),
            ("tension_samples", p.samples.to_string()),
        ];
        let t = (p.tension_n * 1e5).round() / 1e5;
        grab_one(rec, &f, t, case, &extra, out)?;
        n += 1;
    }
    Ok(n)
}

fn ask(
    input: &mut dyn BufRead,
    out: &mut dyn Write,
    prompt: &str,
) -> Result<Option<String>, CaptureError> {
    write!(out, "{prompt}")?;
    out.flush()?;
    let mut line = String::new();
    if input.read_line(&mut line)? == 0 {
        return Ok(None);
    }
    Ok(Some(line.trim().to_string()))
}

/// The interactive loop (see the module docs); `input` and `out` are the terminal.
pub fn run_interactive(
    rec: &mut Recorder,
    source: &mut Source,
    mut first: Option<SourceFrame>,
    input: &mut dyn BufRead,
    out: &mut dyn Write,
) -> Result<usize, CaptureError> {
    if source.is_camera() {
        first = None; // a grab takes the picture of the moment Enter is pressed
    }
    let mut case = 1u32;
    loop {
        let n = rec.captured().len();
        let Some(cmd) = ask(
            input,
            out,
            &format!("[{n} captured] Enter: grab · u: undo · q: quit > "),
        )?
        else {
            break;
        };
        match cmd.as_str() {
            "q" | "quit" => break,
            "u" | "undo" => match rec.undo()? {
                Some(f) => writeln!(out, "undone: {f} (file and manifest row removed)")?,
                None => writeln!(out, "nothing to undo")?,
            },
            "" => {
                let f = match first.take() {
                    Some(f) => Some(f),
                    None => source.next_frame()?,
                };
                let Some(f) = f else {
                    writeln!(out, "{}: no more frames", source.name)?;
                    break;
                };
                let tension = loop {
                    let Some(t) = ask(input, out, "tension (N): ")? else {
                        return Ok(rec.captured().len());
                    };
                    match t.parse::<f64>() {
                        Ok(v) if v.is_finite() && (0.0..=plan::MAX_TENSION_N).contains(&v) => {
                            break v
                        }
                        _ => writeln!(
                            out,
                            "invalid tension {t:?}: a number of newtons in [0, {}]",
                            plan::MAX_TENSION_N
                        )?,
                    }
                };
                let Some(c) = ask(input, out, &format!("case [{case}]: "))? else {
                    return Ok(rec.captured().len());
                };
                if !c.is_empty() {
                    match c.parse::<u32>() {
                        Ok(v) if (1..=1000).contains(&v) => case = v,
                        _ => {
                            writeln!(
                                out,
                                "invalid case {c:?}: a whole number 1…1000; frame not taken"
                            )?;
                            continue;
                        }
                    }
                }
                let extra = vec![("source_time_s", format!("{:.4}", f.time_s))];
                grab_one(rec, &f, tension, case, &extra, out)?;
            }
            other => writeln!(out, "unknown command {other:?}: Enter, u or q")?,
        }
    }
    Ok(rec.captured().len())
}

/// What `capture` was asked: the dataset, the source, the plan or tension log (files; `-`:
/// stdin), their settings, the reference image and whether a hand-written manifest may be
/// rewritten.
#[derive(Debug, Clone)]
pub struct CaptureOptions {
    /// The dataset folder captured into.
    pub dataset: std::path::PathBuf,
    /// The source as given: `/dev/videoN` or an index (camera), a `%d` pattern (image sequence) or
    /// a video file ([`SourceSpec::parse`]).
    pub source: String,
    /// The capture plan (`tension_n,case[,time_s]`; `-`: stdin).
    pub plan: Option<std::path::PathBuf>,
    /// The load-cell log (`time_s,tension_n`; `-`: stdin), with a video source.
    pub tension_log: Option<std::path::PathBuf>,
    /// The time (s) before a capture over which the log's tension is averaged, (0, 600].
    pub settle_s: f64,
    /// The case number given to every capture of a tension log (the manifest's `case` column).
    pub case: u32,
    /// With a plan and a camera: capture every this many seconds (0…3600) instead of on Enter.
    pub interval_s: Option<f64>,
    /// Frame rate overriding the source's (frames/s, (0, 10000]); needed for a sequence's times.
    pub fps: Option<f64>,
    /// An image to find the pattern on; `None`: the source's first frame.
    pub reference: Option<std::path::PathBuf>,
    /// Let capture rewrite a hand-written `manifest.csv`.
    pub force: bool,
}

/// What a capture did: the captures kept (the recorder holds them), and the error that stopped
/// it after some frames had been written (they stay, each listed in the manifest).
pub struct CaptureRun {
    /// The dataset and this run's captures ([`Recorder::captured`]).
    pub recorder: Recorder,
    /// Why the capture stopped early, when it did after writing a frame.
    pub stopped: Option<CaptureError>,
}

fn param(name: &'static str, value: f64, expected: &str) -> CaptureError {
    CaptureError::Parameter {
        name,
        value: value.to_string(),
        expected: expected.into(),
    }
}

/// Checks the options, reads every input before touching the dataset, opens the dataset and
/// the source, and runs the capture loop of the mode asked for (plan, tension log, or
/// interactive on `input`), printing on `out`. An error before any frame was kept is returned
/// as such; one after is [`CaptureRun::stopped`], beside the frames captured.
pub fn capture(
    o: &CaptureOptions,
    read_calibration: impl Fn(&Path) -> Result<crate::camera::CameraModel, String>,
    input: &mut dyn BufRead,
    out: &mut dyn Write,
) -> Result<CaptureRun, CaptureError> {
    if !(o.settle_s.is_finite() && o.settle_s > 0.0 && o.settle_s <= 600.0) {
        return Err(param("--settle-s", o.settle_s, "(0, 600] s"));
    }
    if let Some(f) = o
        .fps
        .filter(|f| !(f.is_finite() && *f > 0.0 && *f <= 10_000.0))
    {
        return Err(param("--fps", f, "(0, 10000] frames/s"));
    }
    if let Some(s) = o
        .interval_s
        .filter(|s| !(s.is_finite() && (0.0..=3600.0).contains(s)))
    {
        return Err(param("--interval-s", s, "[0, 3600] s"));
    }
    let read = |p: &Path, kind| crate::input::read_text(p, kind, crate::input::limits::TABLE_CSV);
    let plan = match &o.plan {
        Some(p) => Some((parse_plan(p, &read(p, "capture plan")?)?, p)),
        None => None,
    };
    let log = match &o.tension_log {
        Some(p) => Some((parse_log(p, &read(p, "tension log")?)?, p)),
        None => None,
    };
    let spec = SourceSpec::parse(&o.source)?;
    let settings = crate::measure::MeasureSettings::default();
    let mut rec = Recorder::open(&o.dataset, settings, o.force, read_calibration)?;
    let mut source = Source::open(&spec, o.fps)?;
    let first = set_reference(&mut rec, &mut source, o.reference.as_deref(), out)?;
    if let Some(f) = rec.unlisted_frames().first() {
        let n = rec.unlisted_frames().len() as u64;
        writeln!(
            out,
            "note: frames/ holds {} that manifest.csv does not list (e.g. {f}): kept; new frames are numbered from f{:04}",
            count(n, "frame file"),
            rec.next_number()
        )?;
    }
    let ran = if let Some((plan, p)) = &plan {
        let trigger = o.interval_s.map_or(Trigger::Enter, Trigger::Interval);
        run_plan(&mut rec, &mut source, first, plan, p, trigger, input, out)
    } else if let Some((log, p)) = &log {
        run_log(
            &mut rec,
            &mut source,
            first,
            log,
            p,
            o.settle_s,
            o.case,
            out,
        )
    } else {
        if !std::io::IsTerminal::is_terminal(&std::io::stdin()) {
            eprintln!("capture: reading commands from stdin (not a terminal)");
        }
        run_interactive(&mut rec, &mut source, first, input, out)
    };
    match ran {
        Ok(_) => Ok(CaptureRun {
            recorder: rec,
            stopped: None,
        }),
        Err(e) if !rec.captured().is_empty() => Ok(CaptureRun {
            recorder: rec,
            stopped: Some(e),
        }),
        Err(e) => Err(e),
    }
}
