//! `tendon-bench measure DATASET`: bend angles of every frame of a dataset.

use super::args::value_enum;
use super::ExitStatus;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use tendon_bench::camera::read_camera;
use tendon_bench::dataset::check;
use tendon_bench::fit::Method;
use tendon_bench::measure::{default_out, run as run_measure, MeasureSettings};
use tendon_bench::output::{GuardError, OutDir, Policy};

value_enum!(
    /// Circle-fit method (the command line's names of [`Method`]).
    MethodArg => Method {
    /// Kåsa algebraic fit, Eqs 4.1–4.4 (the dissertation's method).
    Kasa => Kasa,
    /// Taubin algebraic fit (1991).
    Taubin => Taubin,
    /// Hyper algebraic fit (Al-Sharadqah & Chernov 2009).
    Hyper => Hyper,
    /// Geometric least squares by Levenberg–Marquardt, started from Hyper.
    Geometric => Geometric,
});

/// Exit code 3 when any frame failed, any joint was flagged (warning) or the dataset check
/// found problems; each is listed on stderr and in angles.csv / run.json.
#[derive(Debug, Args)]
pub struct MeasureArgs {
    /// The dataset folder (frames, manifest.csv, rig.toml).
    pub dataset: PathBuf,
    /// Output folder (default: DATASET-measure beside the dataset). Never inside the dataset,
    /// never around it.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace the results of an earlier run in --out (only files tendon-bench wrote are
    /// removed; other files there are kept).
    #[arg(long)]
    pub force: bool,
    /// Write one overlay PNG per frame (centre line, fitted arcs, angles) into OUT/overlays.
    #[arg(long)]
    pub overlays: bool,
    /// Circle fit: geometric (Levenberg–Marquardt, default), hyper, taubin, or kasa (the
    /// dissertation's Eqs 4.1–4.4). angles.csv always carries kasa_bend_deg beside.
    #[arg(long, value_enum, default_value = "geometric")]
    pub method: MethodArg,
    /// Find the background pattern in every frame (default: once per dataset; the rig does not
    /// move between frames).
    #[arg(long)]
    pub pattern_per_frame: bool,
    /// Gaussian σ (px) of the light denoise on marker regions.
    #[arg(long, default_value_t = 0.5)]
    pub denoise_sigma_px: f64,
    /// Flag a joint (warning "bend angle uncertain") when the 1σ uncertainty of its angle,
    /// estimated from the fit residuals and their correlation along the arc, exceeds this (°);
    /// over 5× this the joint fails (its number is not a measurement of the marker).
    #[arg(long, default_value_t = 0.4)]
    pub max_sigma_deg: f64,
    /// Fit every joint's marker on its own. By default (geometric method) adjacent joints of
    /// the module are also fitted together, joined by their straight vertebrae (rig.toml's
    /// [module] vertebra_length_mm, markers centred on their joints), which pins short markers'
    /// angles far better; a chain that does not fit is rejected with a warning.
    #[arg(long)]
    pub independent_joints: bool,
    /// Read each joint's bend from its marker only. By default the outlines of the two
    /// vertebrae it joins (straight edges, rig.toml's [module] vertebra_diameter_mm apart) are
    /// read too, and combined with the marker's reading when the two agree within 3σ; when they
    /// disagree the marker's reading stands and the joint is flagged.
    #[arg(long)]
    pub no_vertebrae: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Benchmark baseline: only read and decode the frames, write nothing.
    #[arg(long, hide = true)]
    pub decode_only: bool,
}

pub fn run(a: MeasureArgs) -> Result<ExitStatus> {
    let settings = MeasureSettings {
        method: a.method.into(),
        pattern_per_frame: a.pattern_per_frame,
        denoise_sigma_px: a.denoise_sigma_px,
        overlays: a.overlays,
        max_bend_sigma_deg: a.max_sigma_deg,
        chain: !a.independent_joints,
        vertebrae: !a.no_vertebrae,
    };
    settings.validate()?;
    if let Some(n) = a.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .context("thread pool")?;
    }
    let (ds, problems) = check(&a.dataset, read_camera);
    for p in &problems {
        eprintln!("{p}");
    }
    let Some(ds) = ds else {
        bail!(
            "{}: dataset cannot be measured (problems listed above)",
            a.dataset.display()
        );
    };
    let out = a.out.clone().unwrap_or_else(|| default_out(&a.dataset));
    // Every file the dataset check read (rig.toml, manifest.csv, the calibration file,
    // wherever rig.toml points) is an input too.
    let mut inputs: Vec<&Path> = vec![&a.dataset];
    inputs.extend(ds.inputs.iter().map(|p| p.as_path()));
    let policy = if a.decode_only {
        None
    } else {
        Some(
            OutDir::open(&out, &inputs, "measure", Policy::Fresh, a.force).map_err(|e| match e {
                GuardError::InsideInput { .. } => anyhow::anyhow!(
                    "{e}\n(output folder {} is inside the dataset folder {}: nothing may be written there)",
                    out.display(),
                    a.dataset.display()
                ),
                e => e.into(),
            })?,
        )
    };
    let bar = super::args::progress_bar(
        ds.frames.len() as u64,
        "{bar:40} {pos}/{len} frames  {per_sec}  eta {eta}",
    );
    let tick = || bar.inc(1);
    if a.decode_only {
        let (n, secs) = tendon_bench::measure::decode_only(&ds, &tick);
        bar.finish_and_clear();
        eprintln!(
            "decode-only: {n} frames in {secs:.3} s: {:.2} ms/frame, {:.1} frames/s",
            1e3 * secs / n.max(1) as f64,
            n as f64 / secs
        );
        return Ok(ExitStatus::Success);
    }
    let started = std::time::Instant::now();
    let Some(out_dir) = policy else {
        bail!("no output folder");
    };
    let outcome = run_measure(&ds, &problems, &settings, &out_dir, &tick)
        .with_context(|| format!("measuring {}", a.dataset.display()))?;
    bar.finish_and_clear();
    outcome
        .messages(problems.len())
        .iter()
        .for_each(|m| eprintln!("{m}"));
    let secs = started.elapsed().as_secs_f64();
    eprintln!(
        "measured {} frames in {secs:.3} s: {:.2} ms/frame, {:.1} frames/s",
        outcome.frames,
        1e3 * secs / outcome.frames.max(1) as f64,
        outcome.frames as f64 / secs
    );
    eprintln!(
        "{} frames: {} failed, {} joint(s) failed, {} warning(s); wrote {}/angles.csv, summary.csv, run.json{}",
        outcome.frames,
        outcome.failed_frames,
        outcome.failed_joints,
        outcome.warning_joints,
        out.display(),
        if a.overlays { ", overlays/" } else { "" }
    );
    Ok(ExitStatus::partial_if(outcome.partial))
}
