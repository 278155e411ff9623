//! The bundled default session, rendered by [`crate::synth`] on the fly (deterministic): a
//! calibration view set, single-module datasets of 3, 6, 9 and 12 mm whose bend angles are the
//! reconstructed Table 4.1 (`datasets/paper/table-4.1-reconstructed.csv`, built by
//! [`crate::modulus::synthetic::reconstruct_table_4_1`]), and 2- and 3-joint datasets whose
//! per-joint angles are the dissertation's measured Tables 4.3, 4.4 and 4.5 — so the whole chain
//! runs on a fresh machine with no lab data and every stage has ground truth (`truth.csv`).
//!
//! All datasets share one virtual camera (the same image size, px/mm and distortion as
//! [`BenchSpec::camera`]), which the calibration views are rendered through; the session's
//! `calibrate` stage recovers it and `measure` uses the recovered camera, not the truth file.

use super::error::SessionError;
use crate::camera::BoardGeometry;
use crate::modulus::data::bundled_tables;
use crate::modulus::synthetic::reconstruct_table_4_1;
use crate::output::OutDir;
use crate::synth::bench::{
    moderate_photometric, png_gray, write_bench_dataset, BenchFrame, BenchJoint, BenchSpec,
};
use crate::synth::{calibration_views, Checkerboard, RenderOptions, ViewSetOptions};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::fmt::Write as _;

/// How much of the default session to render.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum DefaultScale {
    /// Everything: 1280×720 frames at 24 px/mm, 12 calibration views, 4 single-module datasets with both
    /// loading cases, Tables 4.3, 4.4 and 4.5 as 2- and 3-joint datasets.
    Full,
    /// A reduced set for smoke tests: 960×540 frames at 24 px/mm, 6 calibration views, 5 loads in one case
    /// per single module, 3 loads of Table 4.3.
    Quick,
}

/// The rendering parameters of a default session.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DefaultParams {
    /// Which default session these parameters render.
    pub scale: DefaultScale,
    /// Frame width (px).
    pub width_px: u32,
    /// Frame height (px).
    pub height_px: u32,
    /// Nominal image scale on the marker plane (px/mm).
    pub px_per_mm: f64,
    /// Samples per pixel side at edges (3 = 3×3) when rendering.
    pub supersampling: u32,
    /// Calibration views rendered.
    pub calibration_views: usize,
    /// Loads per single-module dataset (first N of Table 4.1's) and cases rendered.
    pub single_loads: usize,
    /// Loads per multi-joint dataset (first N of its table's).
    pub multi_loads: usize,
    /// Loading cases rendered (1 or 2).
    pub cases: u32,
    /// Multi-joint tables rendered ("Table 4.3", …).
    pub tables: Vec<String>,
    /// The renderer's random seed (noise, marker imperfections).
    pub seed: u64,
}

impl DefaultParams {
    /// The parameters of `scale`.
    pub fn new(scale: DefaultScale) -> DefaultParams {
        match scale {
            DefaultScale::Full => DefaultParams {
                scale,
                width_px: 1280,
                height_px: 720,
                px_per_mm: 24.0,
                supersampling: 3,
                calibration_views: 12,
                single_loads: usize::MAX,
                multi_loads: usize::MAX,
                cases: 2,
                tables: vec!["Table 4.3".into(), "Table 4.4".into(), "Table 4.5".into()],
                seed: 2026,
            },
            DefaultScale::Quick => DefaultParams {
                scale,
                width_px: 960,
                height_px: 540,
                px_per_mm: 24.0,
                supersampling: 3,
                calibration_views: 6,
                single_loads: 5,
                multi_loads: 3,
                cases: 1,
                tables: vec!["Table 4.3".into()],
                seed: 2026,
            },
        }
    }
}

/// One dataset of the default session.
#[derive(Debug, Clone)]
pub struct DefaultDataset {
    /// The dataset's folder name in the session.
    pub name: String,
    /// What the renderer draws: rig, frames, tensions and true angles.
    pub spec: BenchSpec,
}

/// The calibration board of the default session (9 × 6 inner corners, squares sized so the
/// board spans about 55 % of the image width at the rig's distance).
pub fn calibration_board(p: &DefaultParams) -> BoardGeometry {
    let s = (0.55 * p.width_px as f64 / p.px_per_mm / 10.0).max(1.0);
    let s = (s * 1000.0).round() / 1000.0;
    BoardGeometry::new(9, 6, s).expect("9x6 board with squares ≥ 1 mm is valid")
}

fn base_spec(p: &DefaultParams, joints: Vec<BenchJoint>, seed: u64) -> BenchSpec {
    let mut s = BenchSpec::new(joints, seed);
    s.width_px = p.width_px;
    s.height_px = p.height_px;
    s.px_per_mm = p.px_per_mm;
    s.supersampling = p.supersampling;
    s.calibration_views = 0;
    s
}

/// Loads in the dissertation's order: case 1 ascending, case 2 descending.
fn frames_of(loads: &[(f64, Vec<Vec<f64>>)], cases: u32, rng: &mut ChaCha8Rng) -> Vec<BenchFrame> {
    let mut out = Vec::new();
    for case in 1..=cases {
        let order: Vec<usize> = if case % 2 == 0 {
            (0..loads.len()).rev().collect()
        } else {
            (0..loads.len()).collect()
        };
        for i in order {
            let (t, per_case) = &loads[i];
            let angles = per_case[((case - 1) as usize).min(per_case.len() - 1)].clone();
            out.push(BenchFrame {
                tension_n: *t,
                case,
                angles_deg: angles,
                rotation_deg: 0.0,
                occlude: None,
                photometric: moderate_photometric(rng.random::<u64>()),
                jpeg_quality: Some(90),
            });
        }
    }
    out
}

/// The datasets of the default session.
pub fn default_datasets(p: &DefaultParams) -> Result<Vec<DefaultDataset>, SessionError> {
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let mut out = Vec::new();
    let points = reconstruct_table_4_1(&Default::default()).map_err(|e| e.to_string())?;
    let mut lengths: Vec<f64> = points.iter().map(|q| q.length_mm).collect();
    lengths.sort_by(f64::total_cmp);
    lengths.dedup();
    for l in lengths {
        let mut tensions: Vec<f64> = points
            .iter()
            .filter(|q| q.length_mm == l)
            .map(|q| q.tension_n)
            .collect();
        tensions.sort_by(f64::total_cmp);
        tensions.dedup();
        tensions.truncate(p.single_loads);
        let loads: Vec<(f64, Vec<Vec<f64>>)> = tensions
            .iter()
            .map(|&t| {
                let per_case: Vec<Vec<f64>> = (1..=2)
                    .map(|c| {
                        points
                            .iter()
                            .find(|q| q.length_mm == l && q.tension_n == t && q.case == Some(c))
                            .map(|q| vec![q.bend_deg])
                            .unwrap_or_default()
                    })
                    .filter(|v| !v.is_empty())
                    .collect();
                (t, per_case)
            })
            .collect();
        let joints = vec![BenchJoint {
            length_mm: l,
            marker_length_mm: l,
            colour: "red".into(),
        }];
        let mut spec = base_spec(p, joints, p.seed + l as u64);
        spec.frames = frames_of(&loads, p.cases, &mut rng);
        out.push(DefaultDataset {
            name: format!("single-{l}mm"),
            spec,
        });
    }
    let colours = ["red", "green", "blue"];
    for t in bundled_tables().map_err(|e| e.to_string())? {
        if !p.tables.contains(&t.name) {
            continue;
        }
        let loads: Vec<(f64, Vec<Vec<f64>>)> = t
            .rows
            .iter()
            .take(p.multi_loads)
            .map(|r| (r.tension_n, r.cases_deg.clone()))
            .collect();
        let joints = (0..t.joints)
            .map(|k| BenchJoint {
                length_mm: t.length_mm,
                marker_length_mm: t.length_mm,
                colour: colours[k % 3].into(),
            })
            .collect();
        let mut spec = base_spec(p, joints, p.seed + 100 + out.len() as u64);
        spec.frames = frames_of(&loads, p.cases, &mut rng);
        let words = ["", "one", "two", "three"];
        out.push(DefaultDataset {
            name: format!(
                "{}-joint-{}mm",
                words.get(t.joints).copied().unwrap_or("multi"),
                t.length_mm
            ),
            spec,
        });
    }
    Ok(out)
}

/// A digest of everything the default session is rendered from (parameters and every frame's
/// specification), for the synth stage's run record.
pub fn fingerprint(p: &DefaultParams) -> Result<String, SessionError> {
    let ds = default_datasets(p)?;
    let mut h = Sha256::new();
    h.update(format!("{p:?}").as_bytes());
    for d in &ds {
        h.update(format!("{}{:?}", d.name, d.spec).as_bytes());
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// Renders the default session into `dir` (which must be empty or absent): `session.toml`,
/// `calibration/`, one folder per dataset. `tick(name)` is called after each part.
pub fn write_default_session(
    p: &DefaultParams,
    dir: &OutDir,
    tick: &dyn Fn(&str),
) -> Result<Vec<String>, SessionError> {
    let datasets = default_datasets(p)?;
    let board = calibration_board(p);
    let camera = datasets
        .first()
        .map(|d| d.spec.camera())
        .ok_or("the default session has no datasets")?;
    let views = calibration_views(
        &camera,
        &Checkerboard::new(board),
        &ViewSetOptions {
            count: p.calibration_views,
            seed: p.seed,
            render: RenderOptions {
                supersampling: p.supersampling,
            },
            photometric: moderate_photometric(p.seed),
            ..Default::default()
        },
    )
    .map_err(|e| e.to_string())?;
    for (k, v) in views.iter().enumerate() {
        let png = png_gray(&v.image).map_err(|e| e.to_string())?;
        dir.write(&format!("calibration/view_{:02}.png", k + 1), &png)
            .map_err(|e| e.to_string())?;
    }
    tick("calibration");
    let mut names = Vec::new();
    for d in &datasets {
        let sub = dir.sub(&d.name).map_err(|e| format!("{}: {e}", d.name))?;
        write_bench_dataset(&d.spec, &sub).map_err(|e| format!("{}: {e}", d.name))?;
        names.push(d.name.clone());
        tick(&d.name);
    }
    let mut toml = String::new();
    let _ = writeln!(
        toml,
        "# The default session of tendon-bench, rendered by `synth` ({:?} scale, seed {}).",
        p.scale, p.seed
    );
    let _ = writeln!(
        toml,
        "# Single modules: the reconstructed Table 4.1 angles; multi-joint: Tables 4.3–4.5 angles.\ntitle = \"Default session (synthetic, with ground truth)\"\n"
    );
    let _ = writeln!(
        toml,
        "[calibration]\nfolder = \"calibration\"\nboard = \"{}x{}\"\nsquare_mm = {}\n",
        board.inner_cols, board.inner_rows, board.square_mm
    );
    let _ = writeln!(
        toml,
        "[measure]\nmethod = \"geometric\"\noverlays = 3\n\n[fit]\nexclude_length_mm = [12.0]\n\n[validate]\nbootstrap = 200\nseed = 1"
    );
    dir.write("session.toml", toml.as_bytes())
        .map_err(|e| e.to_string())?;
    Ok(names)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_session_follows_the_tables() {
        let p = DefaultParams::new(DefaultScale::Full);
        let ds = default_datasets(&p).unwrap();
        let names: Vec<&str> = ds.iter().map(|d| d.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "single-3mm",
                "single-6mm",
                "single-9mm",
                "single-12mm",
                "two-joint-6mm",
                "three-joint-3mm",
                "three-joint-6mm"
            ]
        );
        // Table 4.1 reconstructed: 7 loads × 2 cases; Tables 4.3–4.5: 7 loads × 2 cases.
        assert_eq!(ds[0].spec.frames.len(), 14);
        assert_eq!(ds[4].spec.frames.len(), 14);
        // Table 4.3's first row, case 1: 7.19°, 7.22° at 4.94 N.
        let f = &ds[4].spec.frames[0];
        assert_eq!((f.tension_n, f.case), (4.94, 1));
        assert_eq!(f.angles_deg, vec![7.19, 7.22]);
        // Case 2 runs the loads in reverse: its first frame is the last load.
        assert_eq!(ds[4].spec.frames[7].case, 2);
        assert_eq!(
            ds[4].spec.frames[7].tension_n,
            ds[4].spec.frames[6].tension_n
        );
        assert_eq!(ds[4].spec.frames[7].angles_deg.len(), 2);
        assert_ne!(
            ds[4].spec.frames[7].angles_deg,
            ds[4].spec.frames[6].angles_deg
        );
        assert_eq!(fingerprint(&p).unwrap(), fingerprint(&p).unwrap());
        assert_ne!(
            fingerprint(&p).unwrap(),
            fingerprint(&DefaultParams::new(DefaultScale::Quick)).unwrap()
        );
    }
}
