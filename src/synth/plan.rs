//! The frame plan of a synthetic bench dataset as `synth` describes it: the presets
//! ([`Preset`]: photometry, JPEG quality, realism), the loading cases (case 2 runs the loads in
//! reverse order), the module's rotation in the image per frame, and the realism overrides.
//!
//! # Conventions
//! Angles in degrees (bend angles per joint, base first; rotation from the image's long axis),
//! tensions N, lamp offsets mm in the camera frame (x right, y down), lateral colour px at the
//! half diagonal. Everything is deterministic from the seed.

use super::bench::{hard_photometric, moderate_photometric, BenchFrame, Realism};
use super::{Colour, Illumination, Photometric};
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
