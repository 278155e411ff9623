//! The frame plan of a synthetic bench dataset as `synth` describes it: the presets
//! ([`Preset`]: photometry, JPEG quality, realism), the loading cases (case 2 runs the loads in
//! reverse order), the module's rotation in the image per frame, and the realism overrides;
//! [`bench_spec`] turns the whole request of `synth` ([`SynthRequest`], the flags as typed)
//! into a validated [`BenchSpec`].
//!
//! # Conventions
//! Angles in degrees (bend angles per joint, base first; rotation from the image's long axis),
//! tensions N, lamp offsets mm in the camera frame (x right, y down), lateral colour px at the
//! half diagonal. Everything is deterministic from the seed.

use super::bench::{
    hard_photometric, model_angles_deg, moderate_photometric, BenchError, BenchFrame, BenchJoint,
    BenchSpec, BenchWritten, Realism,
};
use super::{Colour, Illumination, Photometric};
use crate::camera::Distortion;
use crate::dataset::ModuleSpec;
use crate::input::values::{colon_fields, in_range, parse_values, per_item, ValueError};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

/// A plan that cannot be made.
#[derive(Debug, Error)]
#[error("{0}")]
pub struct PlanError(pub String);

/// The presets of `synth`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// No noise, no blur, no cast, PNG unless a JPEG quality is given.
    Clean,
    /// Mild gradient and cast, σ 2 levels noise, blur 0.5 px, JPEG 90.
    Moderate,
    /// Low light, strong colour cast, defocus blur, JPEG 35–55 (4:2:0), rig rotated 30–60°.
    Hard,
    /// A phone camera modelled physically (Bayer sensor, demosaicing, processing), JPEG 90.
    Sensor,
    /// Sensor + a glossy tube lit by a lamp near the lens.
    Glossy,
    /// Sensor + hand-painted markers.
    Painted,
    /// Sensor, glossy tube and hand-painted markers together.
    Real,
}

impl Preset {
    /// The preset's realism (sensor presets only).
    pub fn realism(self) -> Option<Realism> {
        match self {
            Preset::Sensor => Realism::preset("sensor"),
            Preset::Glossy => Realism::preset("glossy"),
            Preset::Painted => Realism::preset("painted"),
            Preset::Real => Realism::preset("real"),
            _ => None,
        }
    }
}

/// Illumination of the sensor presets (the lens's vignetting is the sensor model's cos⁴).
pub fn sensor_photometric(seed: u64) -> Photometric {
    Photometric {
        illumination: Illumination {
            gain: 0.95,
            gradient: 0.1,
            direction_deg: 30.0,
            vignetting: 0.0,
        },
        colour_cast: Colour::rgb(1.0, 0.97, 0.93),
        seed,
        ..Default::default()
    }
}

/// The loads and how the frames are taken.
#[derive(Debug, Clone, PartialEq)]
pub struct FramePlan {
    /// Tension of each load (N).
    pub tensions_n: Vec<f64>,
    /// Bend angles of each load, one per joint (°).
    pub angles_deg: Vec<Vec<f64>>,
    /// Loading cases (at least 1).
    pub cases: u32,
    /// Rotation in the image (°): one value, or a range `[lo, hi]` drawn per frame.
    pub rotation_deg: Vec<f64>,
    /// The preset.
    pub preset: Preset,
    /// JPEG quality override.
    pub jpeg_quality: Option<u8>,
    /// PNG frames instead of JPEG.
    pub png: bool,
    /// Seed.
    pub seed: u64,
}

/// The frames of `plan`: every load once per case (even cases in reverse order), each with its
/// photometry, JPEG quality and rotation.
pub fn frames(plan: &FramePlan) -> Result<Vec<BenchFrame>, PlanError> {
    let mut rng = ChaCha8Rng::seed_from_u64(plan.seed ^ 0xf4a3e);
    let mut frames = Vec::new();
    let rot = &plan.rotation_deg;
    // The hard preset turns the whole rig by 30–60° in the image (once per dataset).
    let hard_rotation: f64 = rng.random_range(30.0..=60.0);
    for case in 1..=plan.cases.max(1) {
        let n = plan.tensions_n.len();
        let order: Vec<usize> = if case % 2 == 0 {
            (0..n).rev().collect()
        } else {
            (0..n).collect()
        };
        for i in order {
            let rotation_deg = match rot.as_slice() {
                [r] => *r,
                [lo, hi] => rng.random_range(lo.min(*hi)..=hi.max(*lo)),
                _ => return Err(PlanError("--rotation-deg: a value or a range a:b".into())),
            };
            let seed = rng.random::<u64>();
            let q = plan.jpeg_quality;
            let (photometric, jpeg): (Photometric, Option<u8>) = match plan.preset {
                Preset::Clean => (
                    Photometric {
                        seed,
                        ..Default::default()
                    },
                    q,
                ),
                Preset::Moderate => (moderate_photometric(seed), Some(q.unwrap_or(90))),
                Preset::Hard => (
                    hard_photometric(seed, &mut rng),
                    Some(q.unwrap_or_else(|| rng.random_range(35..=55))),
                ),
                Preset::Sensor | Preset::Glossy | Preset::Painted | Preset::Real => {
                    (sensor_photometric(seed), Some(q.unwrap_or(90)))
                }
            };
            let rotation_deg = if plan.preset == Preset::Hard && rot.len() == 1 && rot[0] == 0.0 {
                hard_rotation
            } else {
                rotation_deg
            };
            frames.push(BenchFrame {
                tension_n: plan.tensions_n[i],
                case,
                angles_deg: plan.angles_deg[i].clone(),
                rotation_deg,
                occlude: None,
                photometric,
                jpeg_quality: if plan.png { None } else { jpeg },
            });
        }
    }
    Ok(frames)
}

/// Changes to a preset's realism.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RealismOverrides {
    /// Lateral chromatic aberration (px at the half diagonal); sensor presets only.
    pub lateral_ca_px: Option<f32>,
    /// Lamp position relative to the lens (mm, camera frame): makes the tube glossy.
    pub light_offset_mm: Option<[f64; 3]>,
    /// Peak specular radiance of the glossy tube (linear, white = 1).
    pub specular: Option<f32>,
    /// Gaps in painted markers: (joint index from 0, start mm, length mm).
    pub gaps: Vec<(usize, f64, f64)>,
}

fn within(name: &str, v: f32, lo: f32, hi: f32) -> Result<(), PlanError> {
    if !(v.is_finite() && (lo..=hi).contains(&v)) {
        return Err(PlanError(format!(
            "invalid parameter {name} = {v}: must lie in [{lo}, {hi}]"
        )));
    }
    Ok(())
}

/// The realism of `preset` with the overrides applied.
pub fn realism(preset: Preset, o: &RealismOverrides) -> Result<Option<Realism>, PlanError> {
    let mut r = preset.realism();
    if let Some(ca) = o.lateral_ca_px {
        within("--lateral-ca-px", ca, -20.0, 20.0)?;
        let Some(sensor) = r.as_mut().and_then(|r| r.sensor.as_mut()) else {
            return Err(PlanError(
                "--lateral-ca-px needs a sensor preset (sensor, glossy, painted, real)".into(),
            ));
        };
        sensor.lateral_ca_px = ca;
    }
    if o.light_offset_mm.is_some() || o.specular.is_some() {
        let mut g = Realism::preset("glossy")
            .and_then(|g| g.gloss)
            .ok_or_else(|| PlanError("glossy preset".into()))?;
        if let Some(v) = o.light_offset_mm {
            g.light_offset_mm = v;
        }
        if let Some(k) = o.specular {
            within("--specular", k, 0.0, 100.0)?;
            g.specular = k;
        }
        r.get_or_insert_with(Realism::default).gloss = Some(g);
    }
    if !o.gaps.is_empty() {
        r.get_or_insert_with(Realism::default)
            .gaps
            .extend(o.gaps.iter().copied());
    }
    Ok(r)
}

/// A synthetic dataset that cannot be specified: a value refused (named with the flag and the
/// value given), a plan that cannot be made, or model angles that cannot be computed.
#[derive(Debug, Error)]
pub enum SpecError {
    /// A value refused, naming the flag and the value given.
    #[error(transparent)]
    Value(#[from] ValueError),
    /// The frame plan cannot be made.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The spec is invalid or the model angles cannot be computed.
    #[error(transparent)]
    Bench(#[from] BenchError),
}

/// The settings of a synthetic bench dataset as `synth` takes them: numbers, and the value
/// lists and compound values as typed (the syntax of `synth`'s flags, which every error names).
#[derive(Debug, Clone, PartialEq)]
pub struct SynthRequest {
    /// Number of joints (1–3).
    pub joints: usize,
    /// Joint length(s) L (mm): one value for all joints or one per joint, base first.
    pub length_mm: String,
    /// Marker length(s) L_cur (mm), as `length_mm`; `None`: the joint lengths.
    pub marker_length_mm: Option<String>,
    /// Marker colours, comma-separated, base first.
    pub colours: String,
    /// Bend angles (°) of the loads as a value list; each joint bends by value × its ratio.
    pub angles_deg: Option<String>,
    /// Per-joint multipliers of `angles_deg` (default 1 for all).
    pub joint_ratio: Option<String>,
    /// Tendon tensions (N) as a value list (default with `angles_deg`: 2.98 + 0.49·i).
    pub tensions_n: Option<String>,
    /// Tube shear modulus μ (N/mm²) for model angles (with `tensions_n`, no `angles_deg`).
    pub mu_n_per_mm2: Option<f64>,
    /// Loading cases.
    pub cases: u32,
    /// Rotation in the image (°): a value, or a range `a:b` drawn per frame.
    pub rotation_deg: String,
    /// The preset.
    pub preset: Preset,
    /// JPEG quality override.
    pub jpeg_quality: Option<u8>,
    /// PNG frames instead of JPEG.
    pub png: bool,
    /// Frame width (px).
    pub width_px: u32,
    /// Frame height (px).
    pub height_px: u32,
    /// Scale on the pattern plane at the image centre (px/mm), in [1, 500].
    pub px_per_mm: f64,
    /// Camera tilt from the pattern's normal (°), in [0, 60].
    pub tilt_deg: f64,
    /// Radial distortion k1 (k2 = −0.6·k1, small tangential terms), in [−1, 1].
    pub k1: f64,
    /// Sub-samples per pixel along each axis.
    pub supersampling: u32,
    /// Calibration views of a checkerboard through the same camera.
    pub calibration_views: usize,
    /// Occlusions `FRAME:JOINT:FRACTION` (1-based frame and joint).
    pub occlude: Vec<String>,
    /// Marker gaps `JOINT:START_MM:LENGTH_MM` (1-based joint).
    pub marker_gap: Vec<String>,
    /// Lateral chromatic aberration (px at the half diagonal).
    pub lateral_ca_px: Option<f32>,
    /// Lamp position relative to the lens `x,y,z` (mm, camera frame).
    pub light_offset_mm: Option<String>,
    /// Peak specular radiance of the glossy tube (linear, white = 1).
    pub specular: Option<f32>,
    /// Seed.
    pub seed: u64,
}

/// The realism overrides of `r` (`joints`: for the marker-gap bounds).
fn overrides(r: &SynthRequest, joints: usize) -> Result<RealismOverrides, ValueError> {
    let mut o = RealismOverrides {
        lateral_ca_px: r.lateral_ca_px,
        specular: r.specular,
        ..Default::default()
    };
    if let Some(s) = &r.light_offset_mm {
        let v = parse_values("--light-offset-mm", s)?;
        if v.len() != 3 || v.iter().any(|x| x.abs() > 1e4) {
            return Err(ValueError(format!(
                "--light-offset-mm '{s}': expected x,y,z in mm, each within ±10000"
            )));
        }
        o.light_offset_mm = Some([v[0], v[1], v[2]]);
    }
    for g in &r.marker_gap {
        let usage = "JOINT:START_MM:LENGTH_MM";
        let v = colon_fields("--marker-gap", g, 3, usage)?;
        let (j, s0, len) = (v[0], v[1], v[2]);
        if j.fract() != 0.0
            || j < 1.0
            || j > joints as f64
            || !(s0 >= 0.0 && len > 0.0 && len < 100.0)
        {
            return Err(ValueError(format!("--marker-gap '{g}': expected {usage}")));
        }
        o.gaps.push((j as usize - 1, s0, len));
    }
    Ok(o)
}

/// The joints of `r` (`n` of them): lengths, marker lengths and colours.
fn joints(r: &SynthRequest, n: usize) -> Result<Vec<BenchJoint>, ValueError> {
    let lengths = per_item("--length-mm", &r.length_mm, n, "joint")?;
    let markers = match &r.marker_length_mm {
        Some(s) => per_item("--marker-length-mm", s, n, "joint")?,
        None => lengths.clone(),
    };
    let colours: Vec<String> = r.colours.split(',').map(|s| s.trim().to_string()).collect();
    if colours.len() < n {
        return Err(ValueError(format!(
            "--colours: {} colour(s) for {n} joints",
            colours.len()
        )));
    }
    Ok((0..n)
        .map(|k| BenchJoint {
            length_mm: lengths[k],
            marker_length_mm: markers[k],
            colour: colours[k].clone(),
        })
        .collect())
}

/// The loads of `r` (N) and their angles per joint (°): given, or from the mechanics models.
fn loads(r: &SynthRequest, joints: &[BenchJoint]) -> Result<(Vec<f64>, Vec<Vec<f64>>), SpecError> {
    let n = joints.len();
    Ok(match (&r.angles_deg, &r.tensions_n, r.mu_n_per_mm2) {
        (Some(ang), t, _) => {
            let vals = parse_values("--angles-deg", ang)?;
            let ratio = match &r.joint_ratio {
                Some(j) => per_item("--joint-ratio", j, n, "joint")?,
                None => vec![1.0; n],
            };
            let tensions = match t {
                Some(t) => parse_values("--tensions-n", t)?,
                None => (0..vals.len()).map(|i| 2.98 + 0.49 * i as f64).collect(),
            };
            if tensions.len() != vals.len() {
                return Err(PlanError(format!(
                    "--tensions-n has {} values but --angles-deg {}",
                    tensions.len(),
                    vals.len()
                ))
                .into());
            }
            let angles = vals
                .iter()
                .map(|v| ratio.iter().map(|r| v * r).collect())
                .collect();
            (tensions, angles)
        }
        (None, Some(t), Some(mu)) => {
            let tensions = parse_values("--tensions-n", t)?;
            let ang = model_angles_deg(joints, &ModuleSpec::default(), mu, &tensions)?;
            (tensions, ang)
        }
        _ => {
            return Err(PlanError(
                "give --angles-deg, or --tensions-n with --mu-n-per-mm2 for model angles".into(),
            )
            .into())
        }
    })
}

/// The validated spec of the dataset `r` describes: joints, loads (given or from the models),
/// frames with their occlusions, camera and realism. Every refusal names the flag and the value.
pub fn bench_spec(r: &SynthRequest) -> Result<BenchSpec, SpecError> {
    let n = r.joints;
    if !(1..=3).contains(&n) {
        return Err(PlanError(format!("invalid parameter --joints = {n}: 1 to 3 joints")).into());
    }
    let joints = joints(r, n)?;
    let (tensions, angles) = loads(r, &joints)?;
    let rot: Vec<f64> = r
        .rotation_deg
        .split(':')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| PlanError(format!("--rotation-deg '{}': {e}", r.rotation_deg)))?;
    let mut frames = frames(&FramePlan {
        tensions_n: tensions,
        angles_deg: angles,
        cases: r.cases,
        rotation_deg: rot,
        preset: r.preset,
        jpeg_quality: r.jpeg_quality,
        png: r.png,
        seed: r.seed,
    })?;
    for o in &r.occlude {
        let usage = "FRAME:JOINT:FRACTION";
        let v = colon_fields("--occlude", o, 3, usage)?;
        let (f, j, fr) = (v[0], v[1], v[2]);
        let whole = |x: f64, max: usize| x.fract() == 0.0 && x >= 1.0 && x <= max as f64;
        if !whole(f, frames.len()) || !whole(j, n) || !(0.0..=1.0).contains(&fr) {
            return Err(ValueError(format!("--occlude '{o}': expected {usage}")).into());
        }
        frames[f as usize - 1].occlude = Some((j as usize - 1, fr));
    }
    // The renderer's physical bounds: a pattern square spans at least a few pixels, the camera
    // looks at the pattern, the distortion stays invertible over the frame.
    in_range("--px-per-mm", r.px_per_mm, 1.0, 500.0, "px/mm")?;
    let normal = "° from the pattern's normal";
    in_range("--tilt-deg", r.tilt_deg, 0.0, 60.0, normal)?;
    in_range("--k1", r.k1, -1.0, 1.0, "(radial distortion)")?;
    let mut spec = BenchSpec::new(joints, r.seed);
    spec.width_px = r.width_px;
    spec.height_px = r.height_px;
    spec.px_per_mm = r.px_per_mm;
    spec.tilt_deg = r.tilt_deg;
    spec.distortion = Distortion {
        k1: r.k1,
        k2: -0.6 * r.k1,
        p1: 0.0005,
        p2: -0.0003,
        ..Default::default()
    };
    spec.supersampling = r.supersampling;
    spec.calibration_views = r.calibration_views;
    spec.frames = frames;
    spec.realism = realism(r.preset, &overrides(r, n)?)?;
    Ok(spec)
}

/// The line `synth` prints about a dataset written from `spec`.
pub fn written_message(w: &BenchWritten, spec: &BenchSpec) -> String {
    format!(
        "wrote {}: {} frames, {}×{} inner-corner pattern of {} mm squares, truth.csv, rig.toml, camera.yml{}",
        w.dir.display(),
        w.frames,
        w.board.inner_cols,
        w.board.inner_rows,
        w.board.square_mm,
        if spec.calibration_views > 0 { ", calibration/" } else { "" }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(preset: Preset, cases: u32) -> FramePlan {
        FramePlan {
            tensions_n: vec![1.0, 2.0, 3.0],
            angles_deg: vec![vec![0.0], vec![5.0], vec![10.0]],
            cases,
            rotation_deg: vec![0.0],
            preset,
            jpeg_quality: None,
            png: false,
            seed: 7,
        }
    }

    #[test]
    fn the_second_case_runs_the_loads_in_reverse() {
        let f = frames(&plan(Preset::Moderate, 2)).unwrap();
        let t: Vec<f64> = f.iter().map(|f| f.tension_n).collect();
        assert_eq!(t, [1.0, 2.0, 3.0, 3.0, 2.0, 1.0]);
        assert!(f.iter().all(|f| f.jpeg_quality == Some(90)));
    }

    #[test]
    fn the_hard_preset_turns_the_rig_once_per_dataset() {
        let f = frames(&plan(Preset::Hard, 1)).unwrap();
        let r = f[0].rotation_deg;
        assert!((30.0..=60.0).contains(&r), "{r}");
        assert!(f.iter().all(|x| x.rotation_deg == r));
    }
}
