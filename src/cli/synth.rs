//! `tendon-bench synth`: render a complete bench dataset with ground truth.

use super::args::{value_enum, ForceArgs};
use super::ExitStatus;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use tendon_bench::output::{OutDir, Policy};
use tendon_bench::synth::bench::write_bench_dataset;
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
    /// Sub-samples per pixel along each axis on the pixels an edge crosses (anti-aliasing,
    /// stratified and jittered). The default 16 keeps the renderer's own sampling error below
    /// what `measure` resolves: a 3 mm marker at 18 px/mm measured 0.10° RMS off its truth at
    /// 4 (clean PNG frames), 0.055° at 8 and 0.03° at 16. At most 16; calibration views
    /// (`--calibration-views`) render with at most 4, since their lens blur acts before the
    /// pixels integrate and filters every sub-sample (at 16 its buffers come to ≈ 0.8 GB per
    /// 1920×1080 view).
    #[arg(long, default_value_t = 16)]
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

pub fn run(a: SynthArgs) -> Result<ExitStatus> {
    let spec = plan::bench_spec(&plan::SynthRequest {
        joints: a.joints,
        length_mm: a.length_mm,
        marker_length_mm: a.marker_length_mm,
        colours: a.colours,
        angles_deg: a.angles_deg,
        joint_ratio: a.joint_ratio,
        tensions_n: a.tensions_n,
        mu_n_per_mm2: a.mu,
        cases: a.cases,
        rotation_deg: a.rotation_deg,
        preset: a.preset.into(),
        jpeg_quality: a.jpeg_quality,
        png: a.png,
        width_px: a.width,
        height_px: a.height,
        px_per_mm: a.px_per_mm,
        tilt_deg: a.tilt_deg,
        k1: a.k1,
        supersampling: a.supersampling,
        calibration_views: a.calibration_views,
        occlude: a.occlude,
        marker_gap: a.marker_gap,
        lateral_ca_px: a.lateral_ca_px,
        light_offset_mm: a.light_offset_mm,
        specular: a.specular,
        seed: a.seed,
    })?;
    // A new dataset goes into an empty (or new) folder only.
    let dir = OutDir::open(&a.out, &[], "synth", Policy::Fresh, a.force.force)?;
    if a.force.force {
        dir.clear();
    }
    let w = write_bench_dataset(&spec, &dir)?;
    eprintln!("{}", plan::written_message(&w, &spec));
    Ok(ExitStatus::Success)
}
