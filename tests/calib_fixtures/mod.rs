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
