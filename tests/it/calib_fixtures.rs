//! Small synthetic calibration views for the calibrate/undistort integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use tendon_bench::camera::{BoardGeometry, CameraModel, Distortion};
use tendon_bench::synth::{
    calibration_views, Checkerboard, Photometric, RenderOptions, SyntheticView, ViewSetOptions,
};

/// A small camera (320 × 240) with barrel distortion.
pub fn small_camera() -> CameraModel {
    CameraModel {
        fx_px: 300.0,
        fy_px: 301.0,
        cx_px: 161.0,
        cy_px: 119.0,
        skew_px: 0.0,
        distortion: Distortion {
            k1: -0.2,
            k2: 0.05,
            p1: 0.0005,
            p2: -0.0003,
            k3: 0.0,
            ..Default::default()
        },
        width_px: 320,
        height_px: 240,
    }
}

/// 7 × 5 inner corners, 20 mm squares.
pub fn small_board() -> BoardGeometry {
    BoardGeometry::new(7, 5, 20.0).unwrap()
}

/// `n` views through [`small_camera`], mild blur and noise.
pub fn small_views(n: usize, seed: u64) -> Vec<SyntheticView> {
    let opts = ViewSetOptions {
        count: n,
        render: RenderOptions { supersampling: 3 },
        photometric: Photometric {
            blur_sigma_px: 0.6,
            noise_sigma_levels: 1.5,
            seed,
            ..Default::default()
        },
        seed,
        ..Default::default()
    };
    calibration_views(&small_camera(), &Checkerboard::new(small_board()), &opts).unwrap()
}

/// Writes views as `view00.png`, … into `dir`.
pub fn write_views(dir: &Path, views: &[SyntheticView]) -> Vec<PathBuf> {
    std::fs::create_dir_all(dir).unwrap();
    views
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let p = dir.join(format!("view{i:02}.png"));
            v.image.save(&p).unwrap();
            p
        })
        .collect()
}

/// Board → camera poses of a careful calibration set for a 9 × 6, 25 mm board seen by a
/// 640 × 480 camera (fx ≈ 530 px): `n` views at 350–650 mm, tilted 15–40° about axes turning
/// from view to view, boards pushed towards the image corners and edges.
pub fn synthetic_poses(n: usize) -> Vec<nalgebra::Isometry3<f64>> {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
    (0..n)
        .map(|i| {
            let a = i as f64 * 2.399_963; // golden angle: axes and offsets spread evenly
            let tilt = (15.0 + 25.0 * ((i * 7) % 11) as f64 / 10.0).to_radians();
            let axis = Vector3::new(a.cos(), a.sin(), 0.0);
            let spin = (i as f64 * 37.0 % 30.0 - 15.0).to_radians();
            let rot = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), tilt)
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), spin);
            let z = 350.0 + 300.0 * ((i * 5) % 7) as f64 / 6.0;
            let r = 0.18 * z * ((i % 3) as f64 / 2.0);
            let centre = Vector3::new(r * (1.7 * a).cos(), 0.75 * r * (1.7 * a).sin(), z);
            // Board origin so that the board's centre (100, 62.5) mm lands at `centre`.
            let c_board = rot * Vector3::new(100.0, 62.5, 0.0);
            Isometry3::from_parts(Translation3::from(centre - c_board), rot)
        })
        .collect()
}

/// The 640 × 480 camera of [`synthetic_poses`].
pub fn synthetic_camera() -> CameraModel {
    CameraModel {
        fx_px: 530.0,
        fy_px: 531.5,
        cx_px: 322.0,
        cy_px: 241.0,
        skew_px: 0.0,
        distortion: Distortion {
            k1: -0.28,
            k2: 0.08,
            p1: 0.001,
            p2: -0.0005,
            k3: -0.01,
            ..Default::default()
        },
        width_px: 640,
        height_px: 480,
    }
}

/// Exact projections of the board's corners through `camera` and `poses`, plus Gaussian noise
/// of `sigma_px` (seeded), as a detection set (views named v00.png, …).
pub fn corner_set(
    camera: &CameraModel,
    board: &BoardGeometry,
    poses: &[nalgebra::Isometry3<f64>],
    sigma_px: f64,
    seed: u64,
) -> tendon_bench::camera::DetectionSet {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use tendon_bench::camera::calibrate::{ViewDetection, ViewStatus};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sigma_px.max(1e-12)).unwrap();
    let obj = board.object_points_mm();
    let views = poses
        .iter()
        .enumerate()
        .map(|(i, pose)| {
            let corners: Vec<nalgebra::Point2<f64>> = obj
                .iter()
                .map(|p| {
                    let q = camera.project(pose, *p).expect("in front of the camera");
                    nalgebra::Point2::new(
                        q.x + noise.sample(&mut rng),
                        q.y + noise.sample(&mut rng),
                    )
                })
                .collect();
            ViewDetection {
                path: PathBuf::from(format!("v{i:02}.png")),
                name: format!("v{i:02}.png"),
                size_px: Some((camera.width_px, camera.height_px)),
                status: ViewStatus::Ok,
                ids: (0..corners.len()).collect(),
                corners_px: corners,
                method: None,
                min_spacing_px: None,
            }
        })
        .collect();
    tendon_bench::camera::DetectionSet {
        views,
        image_size_px: Some((camera.width_px, camera.height_px)),
        ignored_files: 0,
    }
}
