//! Complete synthetic bench datasets: frames rendered through a virtual camera, with
//! `manifest.csv`, `rig.toml`, `camera.yml`, `truth.csv` and calibration views — the input
//! format of `tendon-bench measure` with its ground truth beside it. Deterministic from the
//! seed (the renderer's noise is keyed by seed and row; poses and jitter by ChaCha8).
//!
//! Bend angles are given, or computed for the manifest's tensions from the mechanics models:
//! the quasi-static model (Eqs 3.21–3.23) for one joint, the virtual-work model (Eqs 3.25–3.28,
//! uncoupled joints, no friction) for several.

use super::rig::{ink, rig_scene, Gloss, PaintedMarker, RigJoint, RigModule};
use super::{
    calibration_views, render_over, Backdrop, CameraRays, Checkerboard, Colour, LinearImage,
    PatternPlane, Photometric, RenderOptions, Scene, SensorPipeline, SynthError, ViewSetOptions,
};
use crate::camera::{BoardGeometry, CameraModel, Distortion};
use crate::dataset::ModuleSpec;
use crate::mechanics::{
    Coupling, Friction, Loads, QuasiStatic, QuasiStaticOptions, VirtualWork, VwSolver,
};
use crate::output::OutDir;
use nalgebra::{Isometry3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use std::path::PathBuf;
use thiserror::Error;

/// A bench dataset could not be written.
#[derive(Debug, Error)]
pub enum BenchError {
    /// Rendering refused its inputs or failed.
    #[error(transparent)]
    Synth(#[from] SynthError),
    /// A parameter of the spec is out of range (or an image could not be encoded).
    #[error("invalid parameter {name} = {value}: {expected}")]
    Parameter {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: String,
        /// What a valid value is.
        expected: &'static str,
    },
    /// A file of the dataset could not be written.
    #[error("{0}")]
    Output(#[from] crate::output::OutputError),
    /// An OpenCV call (JPEG encoding, …) failed.
    #[error("{0}")]
    Cv(#[from] crate::cv::CvError),
    /// The mechanics model could not give the frames' bend angles; holds why.
    #[error("mechanics model: {0}")]
    Mechanics(String),
    /// The output folder already holds files.
    #[error("{path} exists and is not empty: refusing to write a dataset into it")]
    NotEmpty {
        /// The folder refused.
        path: PathBuf,
    },
}

/// One joint of the synthetic module.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchJoint {
    /// Joint length L (mm).
    pub length_mm: f64,
    /// Length of the joint's painted marker (mm).
    pub marker_length_mm: f64,
    /// A named colour of rig.toml (red, green, blue, …).
    pub colour: String,
}

/// One frame to render.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchFrame {
    /// Tendon tension written to the manifest (N).
    pub tension_n: f64,
    /// The manifest's case number.
    pub case: u32,
    /// Bend angle per joint (deg), base first.
    pub angles_deg: Vec<f64>,
    /// Rotation of the module in the pattern plane from the board's +x axis, the image's long
    /// axis (deg).
    pub rotation_deg: f64,
    /// An occluder over a joint's marker: (joint from 0, hidden fraction).
    pub occlude: Option<(usize, f64)>,
    /// Illumination, colour cast, blur and noise of the frame.
    pub photometric: Photometric,
    /// JPEG quality through libjpeg (4:2:0); `None` writes PNG.
    pub jpeg_quality: Option<u8>,
}

/// Everything a synthetic dataset is made from.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchSpec {
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
    /// Scale at the image centre (px per mm on the pattern plane).
    pub px_per_mm: f64,
    /// Lens distortion of the virtual camera (also written to `camera.yml`).
    pub distortion: Distortion,
    /// Camera tilt from the pattern's normal (deg).
    pub tilt_deg: f64,
    /// Side of the background checkerboard's squares (mm).
    pub square_mm: f64,
    /// The module's joints, base first.
    pub joints: Vec<BenchJoint>,
    /// Vertebra and tube dimensions of the module (rig.toml's `[module]`).
    pub module: ModuleSpec,
    /// Width of the painted markers (mm).
    pub marker_width_mm: f64,
    /// The frames to render, in manifest order.
    pub frames: Vec<BenchFrame>,
    /// Samples per pixel side at edges (n × n per pixel; see [`RenderOptions::supersampling`]).
    pub supersampling: u32,
    /// Calibration views of a checkerboard through the same camera (0 = none).
    pub calibration_views: usize,
    /// Seed of every random choice (camera pose, noise, paint): the same seed writes the same
    /// dataset.
    pub seed: u64,
    /// Effects of real photographs (sensor, glossy tube, hand-painted markers); `None` = the
    /// frames' [`Photometric`] alone.
    pub realism: Option<Realism>,
}

/// Physically modelled effects of real photographs of the rig. Each part is independent.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Realism {
    /// The camera pipeline ([`SensorPipeline`]: Bayer mosaic, shot and read noise, demosaicing,
    /// vignetting, lateral colour, tilted focus, phone processing). The frames' [`Photometric`]
    /// then contributes only its illumination, colour cast and noise seed.
    pub sensor: Option<SensorPipeline>,
    /// A glossy tube lit by a small lamp near the lens.
    pub gloss: Option<GlossSpec>,
    /// Hand-painted markers: the same paint in every frame of the dataset.
    pub paint: Option<PaintSpec>,
    /// Gaps painted into given markers on top of (or without) `paint`: (joint from 0, start
    /// along the marker from its base end, length), mm.
    pub gaps: Vec<(usize, f64, f64)>,
}

/// The lamp of a glossy tube: its position relative to the camera's centre in the camera
/// frame (mm; x right, y down in the image, z forward), the peak specular radiance (linear,
/// white = 1) and the Blinn–Phong exponent (≈ 100–300 for a smooth silicone or latex tube).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlossSpec {
    /// Position of the lamp relative to the camera centre in the camera frame (mm; x right,
    /// y down, z forward).
    pub light_offset_mm: [f64; 3],
    /// Peak specular radiance (linear, white = 1).
    pub specular: f32,
    /// Blinn–Phong exponent (≈ 100–300 for a smooth tube).
    pub exponent: f32,
}

/// Imperfections of hand-painted markers (see [`super::rig::PaintedMarker`]): width within
/// ±`width_variation`, ragged edges of RMS `edge_roughness_mm` (correlation
/// `edge_correlation_mm`), ragged ends of `end_roughness_mm`, and per marker 0…`max_gaps` gaps
/// of lengths uniform in `gap_mm`, placed in the marker's middle 70 %.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaintSpec {
    /// Relative marker width variation: within ±this fraction.
    pub width_variation: f64,
    /// RMS raggedness of the marker's edges (mm).
    pub edge_roughness_mm: f64,
    /// Correlation length of the edge raggedness along the marker (mm).
    pub edge_correlation_mm: f64,
    /// Raggedness of the marker's ends (mm).
    pub end_roughness_mm: f64,
    /// Most gaps per marker (0…this many, uniformly).
    pub max_gaps: usize,
    /// Range of gap lengths (mm), drawn uniformly.
    pub gap_mm: (f64, f64),
}

impl Realism {
    /// The named presets: `sensor` (a phone camera, [`SensorPipeline::phone`], JPEG of the
    /// frame), `glossy` (sensor + a glossy tube lit by a lamp 25 mm right of and 15 mm above
    /// the lens, peak 1.0, exponent 150), `painted` (sensor + hand-painted markers: width
    /// ±25 %, edges ragged 0.015 mm RMS over 0.1 mm, ends 0.04 mm, up to two gaps of
    /// 0.05–0.35 mm), `real` (all of them).
    pub fn preset(name: &str) -> Option<Realism> {
        let gloss = GlossSpec {
            light_offset_mm: [25.0, -15.0, 0.0],
            specular: 1.0,
            exponent: 150.0,
        };
        let paint = PaintSpec {
            width_variation: 0.25,
            edge_roughness_mm: 0.015,
            edge_correlation_mm: 0.1,
            end_roughness_mm: 0.04,
            max_gaps: 2,
            gap_mm: (0.05, 0.35),
        };
        let sensor = Some(SensorPipeline::phone());
        Some(match name {
            "sensor" => Realism {
                sensor,
                ..Default::default()
            },
            "glossy" => Realism {
                sensor,
                gloss: Some(gloss),
                ..Default::default()
            },
            "painted" => Realism {
                sensor,
                paint: Some(paint),
                ..Default::default()
            },
            "real" => Realism {
                sensor,
                gloss: Some(gloss),
                paint: Some(paint),
                gaps: Vec::new(),
            },
            _ => return None,
        })
    }
}

/// The painted marker of joint `k` (from 0) of a dataset, or `None` for a perfect band.
fn painted_marker(
    realism: Option<&Realism>,
    k: usize,
    marker_length_mm: f64,
    seed: u64,
) -> Option<PaintedMarker> {
    let r = realism?;
    let mut gaps: Vec<(f64, f64)> = r
        .gaps
        .iter()
        .filter(|g| g.0 == k)
        .map(|g| (g.1, g.2))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x9a17 ^ ((k as u64) << 20));
    let p = r.paint.unwrap_or(PaintSpec {
        width_variation: 0.0,
        edge_roughness_mm: 0.0,
        edge_correlation_mm: 0.1,
        end_roughness_mm: 0.0,
        max_gaps: 0,
        gap_mm: (0.0, 0.0),
    });
    if r.paint.is_some() {
        let count = rng.random_range(0..=p.max_gaps);
        // One gap per equal slice of the middle 70 %, so gaps never overlap.
        for g in 0..count {
            let slice = 0.7 * marker_length_mm / count as f64;
            let len = rng.random_range(p.gap_mm.0..=p.gap_mm.1).min(0.8 * slice);
            let start =
                0.15 * marker_length_mm + g as f64 * slice + rng.random_range(0.0..=slice - len);
            gaps.push((start, len));
        }
    }
    if r.paint.is_none() && gaps.is_empty() {
        return None;
    }
    Some(PaintedMarker::new(
        marker_length_mm,
        p.width_variation,
        p.edge_roughness_mm,
        p.edge_correlation_mm,
        p.end_roughness_mm,
        gaps,
        rng.random(),
    ))
}

/// The moderate photometry of the acceptance sets: mild gradient and cast, 2 levels of noise.
pub fn moderate_photometric(seed: u64) -> Photometric {
    Photometric {
        illumination: super::Illumination {
            gain: 0.95,
            gradient: 0.12,
            direction_deg: 30.0,
            vignetting: 0.1,
        },
        colour_cast: Colour::rgb(1.0, 0.97, 0.92),
        blur_sigma_px: 0.5,
        noise_sigma_levels: 2.0,
        jpeg_quality: None,
        seed,
    }
}

/// The hard photometry: low light, a strong colour cast, defocus blur and more noise.
pub fn hard_photometric(seed: u64, rng: &mut ChaCha8Rng) -> Photometric {
    Photometric {
        illumination: super::Illumination {
            gain: rng.random_range(0.30..0.45),
            gradient: 0.3,
            direction_deg: rng.random_range(0.0..360.0),
            vignetting: 0.25,
        },
        colour_cast: Colour::rgb(
            1.0,
            rng.random_range(0.70..0.85),
            rng.random_range(0.45..0.60),
        ),
        blur_sigma_px: rng.random_range(1.2..2.0),
        noise_sigma_levels: 3.0,
        jpeg_quality: None,
        seed,
    }
}

impl BenchSpec {
    /// A spec with the acceptance defaults (1920×1080, 20 px/mm, moderate noise, JPEG 90) and
    /// no frames yet.
    pub fn new(joints: Vec<BenchJoint>, seed: u64) -> BenchSpec {
        BenchSpec {
            width_px: 1920,
            height_px: 1080,
            px_per_mm: 20.0,
            distortion: Distortion {
                k1: -0.08,
                k2: 0.05,
                p1: 0.0005,
                p2: -0.0003,
                ..Default::default()
            },
            tilt_deg: 6.0,
            square_mm: 2.0,
            joints,
            module: ModuleSpec::default(),
            marker_width_mm: 0.5,
            frames: Vec::new(),
            supersampling: 16,
            calibration_views: 0,
            seed,
            realism: None,
        }
    }

    /// The virtual camera: f = 1.2 × width, principal point near the centre.
    pub fn camera(&self) -> CameraModel {
        let f = 1.2 * self.width_px as f64;
        CameraModel {
            fx_px: f,
            fy_px: f * 1.0005,
            cx_px: (self.width_px as f64 - 1.0) / 2.0 + 7.3,
            cy_px: (self.height_px as f64 - 1.0) / 2.0 - 4.1,
            skew_px: 0.0,
            distortion: self.distortion,
            width_px: self.width_px,
            height_px: self.height_px,
        }
    }

    /// The background board: as many 2 mm squares as fill ~90 % of the field.
    pub fn board(&self) -> Result<BoardGeometry, BenchError> {
        let fw = self.width_px as f64 / self.px_per_mm;
        let fh = self.height_px as f64 / self.px_per_mm;
        let cols = ((0.90 * fw / self.square_mm).floor() as u32)
            .saturating_sub(1)
            .max(3);
        let rows = ((0.90 * fh / self.square_mm).floor() as u32)
            .saturating_sub(1)
            .max(3);
        BoardGeometry::new(cols, rows, self.square_mm).map_err(|e| BenchError::Parameter {
            name: "square_mm",
            value: self.square_mm.to_string(),
            expected: leak(e.to_string()),
        })
    }

    /// Board → camera pose: looking at the board centre from f/px_per_mm, tilted about an
    /// in-plane axis of seeded direction, camera on the board's −z side.
    pub fn pose(&self, board: &BoardGeometry) -> Isometry3<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ 0x5eed);
        let f = self.camera().fx_px;
        let dist = f / self.px_per_mm;
        let axis_ang: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let axis = nalgebra::Unit::new_normalize(Vector3::new(axis_ang.cos(), axis_ang.sin(), 0.0));
        let roll = Rotation3::from_axis_angle(&Vector3::z_axis(), rng.random_range(-0.05..0.05));
        let r_cw = Rotation3::from_axis_angle(&axis, self.tilt_deg.to_radians()) * roll;
        let s = board.square_mm;
        let target = Point3::new(
            (board.inner_cols - 1) as f64 * s / 2.0,
            (board.inner_rows - 1) as f64 * s / 2.0,
            0.0,
        );
        let z_c = r_cw * Vector3::z();
        let c = target - z_c * dist;
        let cam_to_world = Isometry3::from_parts(
            Translation3::from(c.coords),
            UnitQuaternion::from_rotation_matrix(&r_cw),
        );
        cam_to_world.inverse()
    }
}

/// Rounds to 1e-6 so `2.98 + 0.49·i` prints as typed.
fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

/// Bend angles (deg) per tension from the mechanics models, for joints of `spec` with tube
/// modulus `mu` (N/mm²).
pub fn model_angles_deg(
    joints: &[BenchJoint],
    module: &ModuleSpec,
    mu: f64,
    tensions_n: &[f64],
) -> Result<Vec<Vec<f64>>, BenchError> {
    let err = |e: crate::mechanics::MechanicsError| BenchError::Mechanics(e.to_string());
    if joints.len() == 1 {
        let qs = QuasiStatic::new(
            module.geometry(joints[0].length_mm),
            mu,
            Loads::default(),
            QuasiStaticOptions::default(),
        )
        .map_err(err)?;
        return tensions_n
            .iter()
            .map(|&t| Ok(vec![qs.bend_angle_rad(t).map_err(err)?.to_degrees()]))
            .collect();
    }
    let vw_joints: Vec<crate::mechanics::VwJoint> = joints
        .iter()
        .map(|j| crate::mechanics::VwJoint {
            geometry: module.geometry(j.length_mm),
            mu,
        })
        .collect();
    let opts = crate::mechanics::virtual_work::VwOptions {
        coupling: Coupling::Uncoupled,
        ..Default::default()
    };
    let model =
        VirtualWork::new(vw_joints, Loads::default(), Friction::none(), opts).map_err(err)?;
    let solver = VwSolver::default();
    tensions_n
        .iter()
        .map(|&t| {
            let s = solver.solve(&model, t, None);
            if !s.report.converged {
                return Err(BenchError::Mechanics(format!(
                    "virtual-work solve at {t} N did not converge: {}",
                    s.report.termination
                )));
            }
            Ok(s.theta_rad.iter().map(|x| x.to_degrees()).collect())
        })
        .collect()
}

/// What was written.
#[derive(Debug, Clone)]
pub struct BenchWritten {
    /// The dataset folder written.
    pub dir: PathBuf,
    /// Frames written.
    pub frames: usize,
    /// The background checkerboard rendered.
    pub board: BoardGeometry,
    /// The virtual camera (as written to `camera.yml`).
    pub camera: CameraModel,
}

/// A grey image as PNG bytes (calibration views).
pub fn png_gray(img: &image::GrayImage) -> Result<Vec<u8>, BenchError> {
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::L8,
        )
        .map_err(|e| BenchError::Parameter {
            name: "png",
            value: e.to_string(),
            expected: "encodable image",
        })?;
    Ok(png)
}

fn frame_name(i: usize, jpeg: bool) -> String {
    format!("frames/f{:04}.{}", i + 1, if jpeg { "jpg" } else { "png" })
}

/// Pixels per side of the tiles in which [`BenchRenderer`] finds the module's footprint.
const TILE_PX: usize = 8;

/// The frames of a dataset, rendered one at a time (what [`write_bench_dataset`] writes).
///
/// The board does not move between frames, so it is rendered once ([`Backdrop`]) and each
/// frame renders again only the tiles of [`TILE_PX`]² pixels that the module can be seen in
/// ([`render_over`]): a tile is redrawn when a disc around its footprint on the module plane,
/// covering the boxes of its pixels, comes within the module's largest radius (tube or
/// vertebra) of a point of the module's axis — which contains every pixel whose box sees the
/// module, so the frames are identical to full renders of the scene.
pub struct BenchRenderer<'a> {
    spec: &'a BenchSpec,
    camera: CameraModel,
    board: BoardGeometry,
    pose: Isometry3<f64>,
    checkerboard: Checkerboard,
    rays: std::sync::Arc<CameraRays>,
    backdrop: std::sync::Arc<Backdrop>,
    /// Per tile (row-major, `tiles_x` per row): centre on the module plane and the radius of a
    /// disc there covering the tile's pixel boxes (mm); `None` when its rays miss the plane.
    tiles: Vec<Option<(Point2<f64>, f64)>>,
    tiles_x: usize,
    paints: Vec<Option<PaintedMarker>>,
    gloss: Option<Gloss>,
    centre: Point2<f64>,
    mean_angles: Vec<f64>,
    marker_height_mm: f64,
}

impl<'a> BenchRenderer<'a> {
    /// Checks `spec` and renders its backdrop.
    pub fn new(spec: &'a BenchSpec) -> Result<BenchRenderer<'a>, BenchError> {
        check_spec(spec)?;
        let camera = spec.camera();
        let board = spec.board()?;
        let pose = spec.pose(&board);
        let checkerboard = Checkerboard {
            board,
            margin_mm: 2.0 * spec.square_mm,
            dark: Colour::grey(0.08),
            light: Colour::grey(0.92),
        };
        // The sensor model works in radiance, so its pixels integrate linear light.
        let linear_light = spec.realism.as_ref().is_some_and(|r| r.sensor.is_some());
        let rays = shared_rays(&camera, spec.supersampling, linear_light)?;
        let marker_height_mm = spec.module.tube_outer_diameter_mm / 2.0;
        let backdrop_scene =
            Scene::new(BACKGROUND).with(PatternPlane::new(Isometry3::identity(), checkerboard));
        let backdrop = shared_backdrop(&backdrop_scene, checkerboard, &rays, &pose)?;
        let (tiles, tiles_x) = module_plane_tiles(&camera, &pose, -marker_height_mm);
        let s = spec.square_mm;
        let centre = Point2::new(
            (board.inner_cols - 1) as f64 * s / 2.0,
            (board.inner_rows - 1) as f64 * s / 2.0,
        );
        let paints: Vec<Option<PaintedMarker>> = spec
            .joints
            .iter()
            .enumerate()
            .map(|(k, j)| painted_marker(spec.realism.as_ref(), k, j.marker_length_mm, spec.seed))
            .collect();
        let gloss = spec.realism.as_ref().and_then(|r| r.gloss).map(|g| {
            // Camera and lamp in the module plane's frame (the plane at world z = −h).
            let cam_to_world = pose.inverse();
            let c = cam_to_world.translation.vector;
            let o = g.light_offset_mm;
            let l = cam_to_world * Point3::new(o[0], o[1], o[2]);
            let h = spec.module.tube_outer_diameter_mm / 2.0;
            Gloss {
                camera_mm: Point3::new(c.x, c.y, c.z + h),
                light_mm: Point3::new(l.x, l.y, l.z + h),
                specular: g.specular,
                exponent: g.exponent,
            }
        });
        // The rig does not move between frames: the base is placed once (per rotation) so that
        // the module at the frames' mean bend is centred on the board.
        let mean_angles: Vec<f64> = (0..spec.joints.len())
            .map(|k| {
                spec.frames.iter().map(|f| f.angles_deg[k]).sum::<f64>()
                    / spec.frames.len().max(1) as f64
            })
            .collect();
        Ok(BenchRenderer {
            spec,
            camera,
            board,
            pose,
            checkerboard,
            rays,
            backdrop,
            tiles,
            tiles_x,
            paints,
            gloss,
            centre,
            mean_angles,
            marker_height_mm,
        })
    }

    /// The virtual camera the frames are rendered through.
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// The background checkerboard.
    pub fn board(&self) -> BoardGeometry {
        self.board
    }

    /// Board → camera pose of every frame.
    pub fn pose(&self) -> &Isometry3<f64> {
        &self.pose
    }

    /// The camera's rays (for full renders of [`BenchRenderer::scene`]).
    pub fn rays(&self) -> &CameraRays {
        &self.rays
    }

    /// The module of frame `i` (from 0), placed on the board.
    pub fn module(&self, i: usize) -> RigModule {
        let spec = self.spec;
        let f = &spec.frames[i];
        let mut module = RigModule {
            joints: spec
                .joints
                .iter()
                .zip(&f.angles_deg)
                .zip(&self.paints)
                .map(|((j, a), paint)| RigJoint {
                    length_mm: j.length_mm,
                    marker_length_mm: j.marker_length_mm,
                    bend_rad: a.to_radians(),
                    ink: ink(&j.colour).unwrap_or(Colour::BLACK),
                    paint: paint.clone(),
                })
                .collect(),
            vertebra_length_mm: spec.module.vertebra_length_mm,
            vertebra_diameter_mm: spec.module.vertebra_diameter_mm,
            tube_outer_diameter_mm: spec.module.tube_outer_diameter_mm,
            marker_width_mm: spec.marker_width_mm,
            base_mm: Point2::origin(),
            heading_deg: f.rotation_deg,
            bend_sign: 1.0,
            occlude: f.occlude,
            gloss: self.gloss,
        };
        let mut placed = module.clone();
        for (j, a) in placed.joints.iter_mut().zip(&self.mean_angles) {
            j.bend_rad = a.to_radians();
        }
        module.base_mm = placed.centred_at(self.centre).base_mm;
        module
    }

    /// The whole scene of frame `i`: the module on its plane at z = −h in front of the board
    /// (the camera is on the board's −z side).
    pub fn scene(&self, i: usize) -> Scene {
        rig_scene(
            self.checkerboard,
            &self.module(i),
            -self.marker_height_mm,
            BACKGROUND,
        )
    }

    /// Pixels whose box may see the module of frame `i` (whole tiles, see [`BenchRenderer`]).
    pub fn module_pixels(&self, i: usize) -> Vec<bool> {
        let module = self.module(i);
        let radius_mm = module
            .tube_outer_diameter_mm
            .max(module.vertebra_diameter_mm)
            / 2.0;
        // Axis samples, 21 per segment: every point of the axis lies within half the largest
        // spacing of one.
        let pts = module.axis_points();
        let spacing_mm = pts
            .windows(2)
            .map(|p| (p[1] - p[0]).norm())
            .fold(0.0, f64::max);
        let reach_mm = radius_mm + spacing_mm / 2.0 + 0.01;
        let (w, h) = (
            self.camera.width_px as usize,
            self.camera.height_px as usize,
        );
        let mut dirty = vec![false; w * h];
        for (t, tile) in self.tiles.iter().enumerate() {
            let near = match tile {
                // A tile whose rays miss the plane is redrawn (never on the bench's camera).
                None => true,
                Some((c, r)) => {
                    let limit = reach_mm + r;
                    let limit2 = limit * limit;
                    pts.iter().any(|p| (p - c).norm_squared() < limit2)
                }
            };
            if near {
                let (tx, ty) = (t % self.tiles_x, t / self.tiles_x);
                for v in ty * TILE_PX..((ty + 1) * TILE_PX).min(h) {
                    dirty[v * w + tx * TILE_PX..v * w + ((tx + 1) * TILE_PX).min(w)].fill(true);
                }
            }
        }
        dirty
    }

    /// The linear render of frame `i`: identical to `render_with(&self.scene(i), …)`.
    pub fn linear(&self, i: usize) -> Result<LinearImage, BenchError> {
        Ok(render_over(
            &self.backdrop,
            &self.scene(i),
            &self.rays,
            &self.module_pixels(i),
        )?)
    }

    /// The 8-bit picture of frame `i` from its linear render (sensor model or photometry).
    pub fn develop(&self, i: usize, lin: &LinearImage) -> Result<image::RgbImage, BenchError> {
        let f = &self.spec.frames[i];
        Ok(match self.spec.realism.as_ref().and_then(|r| r.sensor) {
            Some(sensor) => sensor.develop(lin, &self.camera, &f.photometric)?,
            None => Photometric {
                jpeg_quality: None,
                ..f.photometric
            }
            .develop_rgb(lin)?,
        })
    }

    /// The file of frame `i` (JPEG through libjpeg, or PNG), and its name.
    pub fn encode(&self, i: usize, rgb: &image::RgbImage) -> Result<(String, Vec<u8>), BenchError> {
        let f = &self.spec.frames[i];
        let name = frame_name(i, f.jpeg_quality.is_some());
        let bytes = match f.jpeg_quality {
            Some(q) => crate::cv::imgproc::encode_jpeg_rgb(rgb, q as i32)?,
            None => {
                let mut v = Vec::new();
                image::codecs::png::PngEncoder::new(&mut v)
                    .write_image(
                        rgb.as_raw(),
                        rgb.width(),
                        rgb.height(),
                        image::ExtendedColorType::Rgb8,
                    )
                    .map_err(|e| BenchError::Parameter {
                        name: "png",
                        value: e.to_string(),
                        expected: "encodable image",
                    })?;
                v
            }
        };
        Ok((name, bytes))
    }

    /// Frame `i` from scratch: its file name and bytes.
    pub fn frame(&self, i: usize) -> Result<(String, Vec<u8>), BenchError> {
        let lin = self.linear(i)?;
        let rgb = self.develop(i, &lin)?;
        self.encode(i, &rgb)
    }
}

/// The camera's rays, shared by the datasets of one process that use the same camera and
/// sampling (the default session's seven): the last one built is kept (8 bytes per pixel).
fn shared_rays(
    camera: &CameraModel,
    supersampling: u32,
    linear_light: bool,
) -> Result<std::sync::Arc<CameraRays>, SynthError> {
    use std::sync::{Arc, Mutex};
    static LAST: Mutex<Option<Arc<CameraRays>>> = Mutex::new(None);
    let mut last = LAST.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(r) = last.as_ref() {
        if r.camera() == camera
            && r.supersampling() == supersampling
            && r.optical_blur_px() == 0.0
            && r.linear_light() == linear_light
        {
            return Ok(Arc::clone(r));
        }
    }
    let r = Arc::new(
        CameraRays::new(camera, &RenderOptions { supersampling })?
            .with_linear_light(linear_light)?,
    );
    *last = Some(Arc::clone(&r));
    Ok(r)
}

/// The backdrop of a board seen by `rays` from `pose`, shared by the datasets of one process
/// with the same board, camera and pose (the default session's seven): the last one built is
/// kept (25 bytes per pixel). `scene` is the board on [`BACKGROUND`].
fn shared_backdrop(
    scene: &Scene,
    board: Checkerboard,
    rays: &std::sync::Arc<CameraRays>,
    pose: &Isometry3<f64>,
) -> Result<std::sync::Arc<Backdrop>, SynthError> {
    use std::sync::{Arc, Mutex};
    type Cached = (Checkerboard, Isometry3<f64>, Arc<CameraRays>, Arc<Backdrop>);
    static LAST: Mutex<Option<Cached>> = Mutex::new(None);
    let mut last = LAST.lock().unwrap_or_else(|e| e.into_inner());
    // The rays are shared (`shared_rays`): the same camera has the same Arc, kept alive here.
    if let Some((b, p, r, backdrop)) = last.as_ref() {
        if *b == board && p == pose && Arc::ptr_eq(r, rays) {
            return Ok(Arc::clone(backdrop));
        }
    }
    let backdrop = Arc::new(Backdrop::new(scene, rays, pose)?);
    *last = Some((board, *pose, Arc::clone(rays), Arc::clone(&backdrop)));
    Ok(backdrop)
}

/// Most samples per pixel side of the calibration views (they were rendered with 4 before
/// the frames' default rose to 16; their corners are scored by OpenCV, not by `measure`).
const CALIBRATION_VIEW_SUPERSAMPLING: u32 = 4;

/// The background around the board.
const BACKGROUND: Colour = Colour::grey(0.3);

/// The tiles of [`BenchRenderer`] on the plane z = `plane_z_mm`: per tile the plane point of
/// its centre and the radius of a disc covering its pixels' boxes (the corners of the tile
/// grown by ½ px of the boxes and ½ px of margin, × 1.02 for the distortion's curvature
/// inside a tile).
#[allow(clippy::type_complexity)]
fn module_plane_tiles(
    camera: &CameraModel,
    world_to_camera: &Isometry3<f64>,
    plane_z_mm: f64,
) -> (Vec<Option<(Point2<f64>, f64)>>, usize) {
    use rayon::prelude::*;
    let cam_to_world = world_to_camera.inverse();
    let on_plane = |u: f64, v: f64| -> Option<Point2<f64>> {
        let n = camera.pixel_to_normalized(Point2::new(u, v))?;
        let o = cam_to_world.translation.vector;
        let d = cam_to_world.rotation * Vector3::new(n.x, n.y, 1.0);
        let t = (plane_z_mm - o.z) / d.z;
        (d.z.abs() > 1e-12 && t > 0.0).then(|| Point2::new(o.x + t * d.x, o.y + t * d.y))
    };
    let (w, h) = (camera.width_px as usize, camera.height_px as usize);
    let (tx, ty) = (w.div_ceil(TILE_PX), h.div_ceil(TILE_PX));
    let tiles = (0..tx * ty)
        .into_par_iter()
        .map(|t| {
            let (u0, v0) = ((t % tx) * TILE_PX, (t / tx) * TILE_PX);
            let (u1, v1) = ((u0 + TILE_PX).min(w) - 1, (v0 + TILE_PX).min(h) - 1);
            let c = on_plane((u0 + u1) as f64 / 2.0, (v0 + v1) as f64 / 2.0)?;
            let mut r = 0.0f64;
            for (u, v) in [
                (u0 as f64 - 1.0, v0 as f64 - 1.0),
                (u1 as f64 + 1.0, v0 as f64 - 1.0),
                (u0 as f64 - 1.0, v1 as f64 + 1.0),
                (u1 as f64 + 1.0, v1 as f64 + 1.0),
            ] {
                r = r.max((on_plane(u, v)? - c).norm());
            }
            Some((c, 1.02 * r))
        })
        .collect();
    (tiles, tx)
}

fn check_spec(spec: &BenchSpec) -> Result<(), BenchError> {
    if spec.joints.is_empty() || spec.joints.len() > 3 {
        return Err(BenchError::Parameter {
            name: "joints",
            value: spec.joints.len().to_string(),
            expected: "1 to 3 joints",
        });
    }
    for j in &spec.joints {
        if ink(&j.colour).is_none() {
            return Err(BenchError::Parameter {
                name: "colour",
                value: j.colour.clone(),
                expected: "red, green, blue, yellow, magenta, cyan or orange",
            });
        }
        if !(j.length_mm > 0.0 && j.marker_length_mm > 0.0 && j.marker_length_mm <= j.length_mm) {
            return Err(BenchError::Parameter {
                name: "length_mm",
                value: format!("{} / marker {}", j.length_mm, j.marker_length_mm),
                expected: "0 < marker_length_mm ≤ length_mm",
            });
        }
    }
    for (i, f) in spec.frames.iter().enumerate() {
        if f.angles_deg.len() != spec.joints.len()
            || f.angles_deg
                .iter()
                .any(|a| !a.is_finite() || a.abs() > 120.0)
        {
            return Err(BenchError::Parameter {
                name: "angles_deg",
                value: format!("frame {}: {:?}", i + 1, f.angles_deg),
                expected: "one finite angle per joint, |θ| ≤ 120°",
            });
        }
    }
    Ok(())
}

/// Renders and writes the dataset into `dir` (a guarded output folder that must be empty).
/// Frames are rendered by [`BenchRenderer`], as many at a time as rayon has threads.
pub fn write_bench_dataset(spec: &BenchSpec, dir: &OutDir) -> Result<BenchWritten, BenchError> {
    use rayon::prelude::*;
    // The folder holds nothing but, after `--force` cleared it, the tool's own file journal.
    if std::fs::read_dir(dir.dir())
        .map(|mut d| d.any(|e| e.is_ok_and(|e| e.file_name() != crate::output::guard::JOURNAL)))
        .unwrap_or(false)
    {
        return Err(BenchError::NotEmpty { path: dir.shown() });
    }
    let renderer = BenchRenderer::new(spec)?;
    let camera = renderer.camera;
    let board = renderer.board;
    let s = spec.square_mm;
    let marker_height_mm = renderer.marker_height_mm;
    let mut manifest = String::from("frame,tension_n,case\n");
    let mut truth: Vec<super::truth::TruthRow> = Vec::new();
    let batch = rayon::current_num_threads().max(1);
    let indices: Vec<usize> = (0..spec.frames.len()).collect();
    for chunk in indices.chunks(batch) {
        let files: Vec<(String, Vec<u8>)> = chunk
            .par_iter()
            .map(|&i| renderer.frame(i))
            .collect::<Result<_, _>>()?;
        for (&i, (name, bytes)) in chunk.iter().zip(files) {
            let f = &spec.frames[i];
            dir.write(&name, &bytes)?;
            let _ = writeln!(manifest, "{name},{},{}", round6(f.tension_n), f.case);
            for (k, (j, a)) in spec.joints.iter().zip(&f.angles_deg).enumerate() {
                let occ = match f.occlude {
                    Some((oj, fr)) if oj == k => fr,
                    _ => 0.0,
                };
                let gap_mm: f64 = renderer.paints[k]
                    .as_ref()
                    .map_or(0.0, |p| p.gaps.iter().map(|g| g.1).sum());
                truth.push(super::truth::TruthRow {
                    frame: name.clone(),
                    case: f.case,
                    tension_n: round6(f.tension_n),
                    joint: k + 1,
                    length_mm: j.length_mm,
                    marker_length_mm: j.marker_length_mm,
                    colour: j.colour.to_string(),
                    bend_deg: *a,
                    rotation_deg: f.rotation_deg,
                    occluded_fraction: occ,
                    px_per_mm: spec.px_per_mm,
                    gap_mm,
                });
            }
        }
    }
    dir.write("manifest.csv", manifest.as_bytes())?;
    dir.write(super::truth::FILE, super::truth::to_csv(&truth).as_bytes())?;
    let yml = crate::camera::calibfile::to_opencv_yaml(
        &crate::camera::CalibrationFile::from_camera(camera),
    );
    dir.write("camera.yml", yml.as_bytes())?;
    let mut rig = format!(
        "# Synthetic bench dataset (tendon-bench synth, seed {}).\n[pattern]\ninner_corners = [{}, {}]\nsquare_mm = {}\nmarker_height_mm = {}\n[camera]\ncalibration = \"camera.yml\"\n",
        spec.seed, board.inner_cols, board.inner_rows, s, marker_height_mm
    );
    for j in &spec.joints {
        let _ = write!(
            rig,
            "[[joint]]\nlength_mm = {}\nmarker_length_mm = {}\ncolour = \"{}\"\n",
            j.length_mm, j.marker_length_mm, j.colour
        );
    }
    let m = &spec.module;
    let _ = write!(
        rig,
        "[module]\nvertebra_length_mm = {}\nvertebra_diameter_mm = {}\ntube_outer_diameter_mm = {}\ntendon_offset_mm = {}\n",
        m.vertebra_length_mm, m.vertebra_diameter_mm, m.tube_outer_diameter_mm, m.tendon_offset_mm
    );
    dir.write("rig.toml", rig.as_bytes())?;
    if spec.calibration_views > 0 {
        let cal_board = BoardGeometry::new(
            9,
            6,
            (0.55 * spec.width_px as f64 / spec.px_per_mm / 10.0).max(1.0),
        )
        .map_err(|e| BenchError::Parameter {
            name: "calibration board",
            value: e.to_string(),
            expected: "valid board",
        })?;
        let views = calibration_views(
            &camera,
            &Checkerboard::new(cal_board),
            &ViewSetOptions {
                count: spec.calibration_views,
                seed: spec.seed,
                // The views' lens blur acts before pixel integration and filters every
                // sub-sample: its buffers grow as n² and come to ≈ 0.8 GB per 1920×1080 view at 16.
                render: RenderOptions {
                    supersampling: spec.supersampling.min(CALIBRATION_VIEW_SUPERSAMPLING),
                },
                photometric: moderate_photometric(spec.seed),
                ..Default::default()
            },
        )?;
        let mut note = format!("Calibration views of a {}×{} inner-corner board with {:.3} mm squares, rendered through camera.yml's camera (seed {}).\n", cal_board.inner_cols, cal_board.inner_rows, cal_board.square_mm, spec.seed);
        for (k, v) in views.iter().enumerate() {
            let png = png_gray(&v.image)?;
            dir.write(&format!("calibration/view_{:02}.png", k + 1), &png)?;
            let _ = writeln!(note, "view_{:02}.png", k + 1);
        }
        dir.write("calibration/README.txt", note.as_bytes())?;
    }
    Ok(BenchWritten {
        dir: dir.dir(),
        frames: spec.frames.len(),
        board,
        camera,
    })
}

use image::ImageEncoder as _;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::render_with;

    /// Each frame rendered over the backdrop is the full render of its scene, pixel for pixel:
    /// one and three joints, bent both ways, rotated, with a glossy tube, painted markers and an
    /// occluder; and the redrawn tiles are a minority of the image.
    #[test]
    fn frames_over_the_backdrop_equal_full_renders() {
        let joint = |c: &str| BenchJoint {
            length_mm: 6.0,
            marker_length_mm: 5.0,
            colour: c.into(),
        };
        let frame = |angles: Vec<f64>, rotation_deg: f64, occlude| BenchFrame {
            tension_n: 3.0,
            case: 1,
            angles_deg: angles,
            rotation_deg,
            occlude,
            photometric: moderate_photometric(1),
            jpeg_quality: Some(90),
        };
        let mut one = BenchSpec::new(vec![joint("red")], 3);
        (one.width_px, one.height_px, one.px_per_mm) = (400, 240, 5.0);
        one.frames = vec![
            frame(vec![35.0], 0.0, None),
            frame(vec![-80.0], 40.0, Some((0, 0.3))),
        ];
        let mut three = one.clone();
        three.joints = vec![joint("red"), joint("green"), joint("blue")];
        three.frames = vec![frame(vec![20.0, -30.0, 45.0], 15.0, None)];
        three.realism = Realism::preset("real");
        for spec in [&one, &three] {
            let r = BenchRenderer::new(spec).unwrap();
            for i in 0..spec.frames.len() {
                let over = r.linear(i).unwrap();
                let full = render_with(&r.scene(i), r.rays(), r.pose());
                let differ = over
                    .pixels
                    .iter()
                    .zip(&full.pixels)
                    .filter(|(a, b)| a != b)
                    .count();
                assert_eq!(differ, 0, "frame {i}: {differ} pixels differ");
                let share = r.module_pixels(i).iter().filter(|d| **d).count() as f64
                    / over.pixels.len() as f64;
                assert!(share < 0.5, "frame {i}: {share} of the image redrawn");
            }
        }
    }
}
