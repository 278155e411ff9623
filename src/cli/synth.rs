//! `tendon-bench synth`: render a complete bench dataset with ground truth.

use super::args::{parse_values, value_enum, ForceArgs};
use super::ExitStatus;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;
use tendon_bench::camera::Distortion;
use tendon_bench::dataset::ModuleSpec;
use tendon_bench::input::values::{colon_fields, per_item};
use tendon_bench::output::{OutDir, Policy};
use tendon_bench::synth::bench::{model_angles_deg, write_bench_dataset, BenchJoint, BenchSpec};
use tendon_bench::synth::plan;

value_enum!(Preset => plan::Preset {
    /// No noise, no blur, no cast, PNG unless --jpeg-quality.
    Clean => Clean,
    /// Acceptance conditions: mild gradient and cast, σ 2 levels noise, blur 0.5 px, JPEG 90.
    Moderate => Moderate,
    /// Low light, strong colour cast, defocus blur, JPEG 35–55 (4:2:0), rig rotated 30–60°.
    Hard => Hard,
    /// A phone camera modelled physically: RGGB Bayer sensor with shot and read noise,
    /// demosaicing, natural vignetting with partial shading correction, lateral colour,
    /// tilted focus, chroma denoise, tone curve and sharpening, JPEG 90.
    Sensor => Sensor,
    /// Sensor + a glossy tube lit by a lamp near the lens (specular highlight, clipped).
    Glossy => Glossy,
    /// Sensor + hand-painted markers (width ±25 %, ragged edges and ends, gaps).
    Painted => Painted,
    /// Sensor, glossy tube and hand-painted markers together.
    Real => Real,
});

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Output dataset folder (created; must be empty or absent, or hold an earlier synth
    /// dataset and --force).
    #[arg(long, alias = "out-dir")]
    pub out: PathBuf,
    #[command(flatten)]
    pub force: ForceArgs,
    /// Number of joints (1–3).
    #[arg(long, default_value_t = 1)]
    pub joints: usize,
    /// Joint length(s) L (mm): one for all joints or one per joint, base first.
    #[arg(long, default_value = "6")]
    pub length_mm: String,
    /// Marker length(s) L_cur (mm); default the joint length.
    #[arg(long)]
    pub marker_length_mm: Option<String>,
    /// Marker colours, base first (default red,green,blue).
    #[arg(long, default_value = "red,green,blue")]
    pub colours: String,
    /// Bend angles (°) of the frames: list a,b,c, range start:stop:step or start:stop@n; each
    /// frame bends joint j by value × --joint-ratio[j].
    #[arg(long, allow_hyphen_values = true)]
    pub angles_deg: Option<String>,
    /// Per-joint multipliers of --angles-deg (default 1 for all).
    #[arg(long)]
    pub joint_ratio: Option<String>,
    /// Tendon tensions (N) written to the manifest; with --mu-n-per-mm2 and no --angles-deg the angles are
    /// computed from the mechanics models (quasi-static for one joint, uncoupled virtual work for
    /// several). Default with --angles-deg: 2.98 + 0.49·i, the dissertation's load steps.
    #[arg(long, allow_hyphen_values = true)]
    pub tensions_n: Option<String>,
    /// Tube shear modulus μ (N/mm²) for model angles.
    #[arg(long = "mu-n-per-mm2", alias = "mu")]
    pub mu: Option<f64>,
    /// Loading cases: every load once per case; case 2 runs the loads in reverse order.
    #[arg(long, default_value_t = 2)]
    pub cases: u32,
    /// Module rotation in the image (°) from the long axis: a value, or a range a:b drawn per
    /// frame (the hard preset's default is one value in 30–60 for the dataset).
    #[arg(long, default_value = "0", allow_hyphen_values = true)]
    pub rotation_deg: String,
    #[arg(long, value_enum, default_value = "moderate")]
    pub preset: Preset,
    /// JPEG quality (libjpeg, 4:2:0); default 90 (hard: 35–55 per frame, clean: PNG).
    #[arg(long)]
    pub jpeg_quality: Option<u8>,
    /// Write PNG frames instead of JPEG.
    #[arg(long)]
    pub png: bool,
    /// Frame width (px).
    #[arg(long = "width-px", alias = "width", default_value_t = 1920)]
    pub width: u32,
    /// Frame height (px).
    #[arg(long = "height-px", alias = "height", default_value_t = 1080)]
    pub height: u32,
    /// Scale on the pattern plane at the image centre (px/mm).
    #[arg(long, default_value_t = 20.0)]
    pub px_per_mm: f64,
    /// Camera tilt from the pattern's normal (°).
    #[arg(long, default_value_t = 6.0)]
    pub tilt_deg: f64,
    /// Radial distortion k1 of the virtual camera (k2 = −0.6·k1, small tangential terms).
    #[arg(long, default_value_t = -0.08, allow_negative_numbers = true)]
    pub k1: f64,
    /// Sub-samples per pixel along each axis (anti-aliasing).
    #[arg(long, default_value_t = 4)]
    pub supersampling: u32,
    /// Calibration views of a checkerboard through the same camera, in DIR/calibration/.
    #[arg(long, default_value_t = 0)]
    pub calibration_views: usize,
    /// Hide part of a marker: FRAME:JOINT:FRACTION (1-based frame and joint; repeatable).
    #[arg(long)]
    pub occlude: Vec<String>,
    /// Leave a gap in a painted marker: JOINT:START_MM:LENGTH_MM (1-based joint, start along
    /// the marker from its base end; repeatable; every frame).
    #[arg(long)]
    pub marker_gap: Vec<String>,
    /// Lateral chromatic aberration (px at the half diagonal, red outward, blue inward) of the
    /// sensor presets' lens (default 0.8).
    #[arg(long, allow_hyphen_values = true)]
    pub lateral_ca_px: Option<f32>,
    /// Lamp position relative to the lens, x,y,z mm in the camera frame (x right, y down):
    /// makes the tube glossy with a specular highlight (default of the glossy presets
    /// 25,-15,0).
    #[arg(long, allow_hyphen_values = true)]
    pub light_offset_mm: Option<String>,
    /// Peak specular radiance of the glossy tube (linear, white = 1; default 1).
    #[arg(long)]
    pub specular: Option<f32>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// The realism overrides of the command line (`joints`: for the marker-gap bounds).
fn overrides(a: &SynthArgs, joints: usize) -> Result<plan::RealismOverrides> {
    let mut o = plan::RealismOverrides {
        lateral_ca_px: a.lateral_ca_px,
        specular: a.specular,
        ..Default::default()
    };
    if let Some(s) = &a.light_offset_mm {
        let v = parse_values("--light-offset-mm", s)?;
        if v.len() != 3 || v.iter().any(|x| x.abs() > 1e4) {
            bail!("--light-offset-mm '{s}': expected x,y,z in mm, each within ±10000");
        }
        o.light_offset_mm = Some([v[0], v[1], v[2]]);
    }
    for g in &a.marker_gap {
        let usage = "JOINT:START_MM:LENGTH_MM";
        let v = colon_fields("--marker-gap", g, 3, usage)?;
        let (j, s0, len) = (v[0], v[1], v[2]);
        if j.fract() != 0.0
            || j < 1.0
            || j > joints as f64
            || !(s0 >= 0.0 && len > 0.0 && len < 100.0)
        {
            bail!("--marker-gap '{g}': expected {usage}");
        }
        o.gaps.push((j as usize - 1, s0, len));
    }
    Ok(o)
}

/// `spec` with one value for every joint, or one per joint.
fn per_joint(name: &str, spec: &str, n: usize) -> Result<Vec<f64>> {
    Ok(per_item(name, spec, n, "joint")?)
}

/// The joints: lengths, marker lengths and colours.
fn joints(a: &SynthArgs, n: usize) -> Result<Vec<BenchJoint>> {
    let lengths = per_joint("--length-mm", &a.length_mm, n)?;
    let markers = match &a.marker_length_mm {
        Some(s) => per_joint("--marker-length-mm", s, n)?,
        None => lengths.clone(),
    };
    let colours: Vec<String> = a.colours.split(',').map(|s| s.trim().to_string()).collect();
    if colours.len() < n {
        bail!("--colours: {} colour(s) for {n} joints", colours.len());
    }
    Ok((0..n)
        .map(|k| BenchJoint {
            length_mm: lengths[k],
            marker_length_mm: markers[k],
            colour: colours[k].clone(),
        })
        .collect())
}

/// The loads and their angles per joint: given, or from the mechanics models.
fn loads(a: &SynthArgs, joints: &[BenchJoint]) -> Result<(Vec<f64>, Vec<Vec<f64>>)> {
    let n = joints.len();
    Ok(match (&a.angles_deg, &a.tensions_n, a.mu) {
        (Some(ang), t, _) => {
            let vals = parse_values("--angles-deg", ang)?;
            let ratio = match &a.joint_ratio {
                Some(r) => per_joint("--joint-ratio", r, n)?,
                None => vec![1.0; n],
            };
            let tensions = match t {
                Some(t) => parse_values("--tensions-n", t)?,
                None => (0..vals.len()).map(|i| 2.98 + 0.49 * i as f64).collect(),
            };
            if tensions.len() != vals.len() {
                bail!(
                    "--tensions-n has {} values but --angles-deg {}",
                    tensions.len(),
                    vals.len()
                );
            }
            (
                tensions,
                vals.iter()
                    .map(|v| ratio.iter().map(|r| v * r).collect())
                    .collect(),
            )
        }
        (None, Some(t), Some(mu)) => {
            let tensions = parse_values("--tensions-n", t)?;
            let ang = model_angles_deg(joints, &ModuleSpec::default(), mu, &tensions)?;
            (tensions, ang)
        }
        _ => bail!("give --angles-deg, or --tensions-n with --mu-n-per-mm2 for model angles"),
    })
}

pub fn run(a: SynthArgs) -> Result<ExitStatus> {
    let n = a.joints;
    if !(1..=3).contains(&n) {
        bail!("invalid parameter --joints = {n}: 1 to 3 joints");
    }
    let joints = joints(&a, n)?;
    let (tensions, angles) = loads(&a, &joints)?;
    let rot: Vec<f64> = a
        .rotation_deg
        .split(':')
        .map(|s| s.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .with_context(|| format!("--rotation-deg '{}'", a.rotation_deg))?;
    let mut frames = plan::frames(&plan::FramePlan {
        tensions_n: tensions,
        angles_deg: angles,
        cases: a.cases,
        rotation_deg: rot,
        preset: a.preset.into(),
        jpeg_quality: a.jpeg_quality,
        png: a.png,
        seed: a.seed,
    })?;
    for o in &a.occlude {
        let usage = "FRAME:JOINT:FRACTION";
        let v = colon_fields("--occlude", o, 3, usage)?;
        let (f, j, fr) = (v[0], v[1], v[2]);
        let whole = |x: f64, max: usize| x.fract() == 0.0 && x >= 1.0 && x <= max as f64;
        if !whole(f, frames.len()) || !whole(j, n) || !(0.0..=1.0).contains(&fr) {
            bail!("--occlude '{o}': expected {usage}");
        }
        frames[f as usize - 1].occlude = Some((j as usize - 1, fr));
    }
    // The renderer's physical bounds: a pattern square spans at least a few pixels, the camera
    // looks at the pattern, the distortion stays invertible over the frame.
    super::args::in_range("--px-per-mm", a.px_per_mm, 1.0, 500.0, "px/mm")?;
    super::args::in_range(
        "--tilt-deg",
        a.tilt_deg,
        0.0,
        60.0,
        "° from the pattern's normal",
    )?;
    super::args::in_range("--k1", a.k1, -1.0, 1.0, "(radial distortion)")?;
    let mut spec = BenchSpec::new(joints, a.seed);
    spec.width_px = a.width;
    spec.height_px = a.height;
    spec.px_per_mm = a.px_per_mm;
    spec.tilt_deg = a.tilt_deg;
    spec.distortion = Distortion {
        k1: a.k1,
        k2: -0.6 * a.k1,
        p1: 0.0005,
        p2: -0.0003,
        ..Default::default()
    };
    spec.supersampling = a.supersampling;
    spec.calibration_views = a.calibration_views;
    spec.frames = frames;
    spec.realism = plan::realism(a.preset.into(), &overrides(&a, n)?)?;
    // A new dataset goes into an empty (or new) folder only.
    let dir = OutDir::open(&a.out, &[], "synth", Policy::Fresh, a.force.force)?;
    if a.force.force {
        dir.clear();
    }
    let w = write_bench_dataset(&spec, &dir)?;
    eprintln!(
        "wrote {}: {} frames, {}×{} inner-corner pattern of {} mm squares, truth.csv, rig.toml, camera.yml{}",
        w.dir.display(),
        w.frames,
        w.board.inner_cols,
        w.board.inner_rows,
        w.board.square_mm,
        if a.calibration_views > 0 { ", calibration/" } else { "" }
    );
    Ok(ExitStatus::Success)
}
