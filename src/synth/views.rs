//! Checkerboard calibration views at varied, seeded poses, with ground truth.

use super::{
    check, render_with, CameraRays, Checkerboard, Colour, PatternPlane, Photometric, RenderOptions,
    Scene, SynthError,
};
use crate::camera::CameraModel;
use image::GrayImage;
use nalgebra::{Isometry3, Point2, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How a set of calibration views is posed and rendered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewSetOptions {
    pub count: usize,
    /// Range of the squared area's width as a fraction of the image width (before tilt).
    pub board_fraction: (f64, f64),
    /// Range of the tilt (rotation about an in-plane axis of random direction), degrees.
    pub tilt_deg: (f64, f64),
    /// Roll about the board normal is uniform in ±this, degrees.
    pub max_roll_deg: f64,
    /// The board with its quiet zone stays this far inside the image (px).
    pub margin_px: f64,
    pub render: RenderOptions,
    /// Applied to every view; view k's noise seed is `photometric.seed + k`.
    pub photometric: Photometric,
    /// What is seen around the board.
    pub background: Colour,
    /// Seed of the poses.
    pub seed: u64,
}

impl Default for ViewSetOptions {
    fn default() -> ViewSetOptions {
        ViewSetOptions {
            count: 12,
            board_fraction: (0.45, 0.75),
            tilt_deg: (10.0, 40.0),
            max_roll_deg: 25.0,
            margin_px: 4.0,
            render: RenderOptions::default(),
            photometric: Photometric::default(),
            background: Colour::grey(0.45),
            seed: 1,
        }
    }
}

/// One rendered view and its truth.
#[derive(Debug, Clone)]
pub struct SyntheticView {
    pub image: GrayImage,
    /// Board frame → camera frame (OpenCV's rvec/tvec as an isometry), mm.
    pub board_to_camera: Isometry3<f64>,
    /// True pixel of every inner corner, in the board's corner order.
    pub corners_px: Vec<Point2<f64>>,
}

/// Renders `opts.count` views of `board` through `camera`.
///
/// Poses: view k aims the board centre at a jittered cell of a 3 × 3 grid over the image
/// (cycling, so the corners of the image are covered), picks the board's apparent width
/// uniformly in `board_fraction`, tilts it about a random in-plane axis by an angle uniform in
/// `tilt_deg` and rolls it by up to `max_roll_deg`. A pose whose board (with its quiet zone)
/// leaves the image is redrawn, smaller after 50 tries; 200 failed tries is an error.
pub fn calibration_views(
    camera: &CameraModel,
    board: &Checkerboard,
    opts: &ViewSetOptions,
) -> Result<Vec<SyntheticView>, SynthError> {
    let (f0, f1) = opts.board_fraction;
    check(
        "board_fraction.min",
        f0,
        f0 > 0.0 && f0 <= f1,
        "must satisfy 0 < min ≤ max",
    )?;
    check("board_fraction.max", f1, f1 <= 2.0, "must be ≤ 2")?;
    let (t0, t1) = opts.tilt_deg;
    check(
        "tilt_deg.min",
        t0,
        t0 >= 0.0 && t0 <= t1,
        "must satisfy 0 ≤ min ≤ max",
    )?;
    check("tilt_deg.max", t1, t1 < 85.0, "must be < 85")?;
    check(
        "max_roll_deg",
        opts.max_roll_deg,
        opts.max_roll_deg >= 0.0,
        "must be ≥ 0",
    )?;
    check(
        "margin_px",
        opts.margin_px,
        opts.margin_px >= 0.0,
        "must be ≥ 0",
    )?;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let scene = Scene::new(opts.background).with(PatternPlane::new(Isometry3::identity(), *board));
    let objects = board.board.object_points_mm();
    let outline = outline_samples(board);
    let rays = CameraRays::new(camera, &opts.render)?;
    let mut views = Vec::with_capacity(opts.count);
    for k in 0..opts.count {
        let pose = place(camera, board, opts, k, &outline, &mut rng)?;
        let lin = render_with(&scene, &rays, &pose);
        let ph = Photometric {
            seed: opts.photometric.seed.wrapping_add(k as u64),
            ..opts.photometric
        };
        let image = ph.develop_gray(&lin)?;
        let corners_px = objects
            .iter()
            .map(|p| {
                camera
                    .project(&pose, *p)
                    .expect("placed boards are in front of the camera")
            })
            .collect();
        views.push(SyntheticView {
            image,
            board_to_camera: pose,
            corners_px,
        });
    }
    Ok(views)
}

/// Points along the board's outer edge including its quiet zone (16 per side).
fn outline_samples(board: &Checkerboard) -> Vec<Point3<f64>> {
    let s = board.board.square_mm;
    let m = if board.margin_mm.is_finite() {
        board.margin_mm
    } else {
        0.0
    };
    let (x0, y0) = (-s - m, -s - m);
    let (x1, y1) = (
        board.board.inner_cols as f64 * s + m,
        board.board.inner_rows as f64 * s + m,
    );
    let mut pts = Vec::new();
    for i in 0..=16 {
        let a = i as f64 / 16.0;
        let (x, y) = (x0 + a * (x1 - x0), y0 + a * (y1 - y0));
        pts.extend([
            Point3::new(x, y0, 0.0),
            Point3::new(x, y1, 0.0),
            Point3::new(x0, y, 0.0),
            Point3::new(x1, y, 0.0),
        ]);
    }
    pts
}

fn place(
    camera: &CameraModel,
    board: &Checkerboard,
    opts: &ViewSetOptions,
    k: usize,
    outline: &[Point3<f64>],
    rng: &mut ChaCha8Rng,
) -> Result<Isometry3<f64>, SynthError> {
    const ATTEMPTS: usize = 200;
    let (w, h) = (camera.width_px as f64, camera.height_px as f64);
    let width_mm = (board.board.inner_cols + 1) as f64 * board.board.square_mm;
    let centre = board.board.centre_mm().coords;
    let (gx, gy) = ((k % 3) as f64, ((k / 3) % 3) as f64);
    for attempt in 0..ATTEMPTS {
        let shrink = if attempt < 50 {
            1.0
        } else {
            1.0 - 0.6 * (attempt - 50) as f64 / (ATTEMPTS - 50) as f64
        };
        let frac = rng.random_range(opts.board_fraction.0..=opts.board_fraction.1) * shrink;
        let target = Point2::new(
            w * (0.3 + 0.2 * gx + rng.random_range(-0.08..0.08)),
            h * (0.3 + 0.2 * gy + rng.random_range(-0.08..0.08)),
        );
        let xy = camera
            .pixel_to_normalized(target)
            .unwrap_or_else(|| camera.pixel_to_distorted_normalized(target));
        let z = camera.fx_px * width_mm / (frac * w);
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let tilt = rng
            .random_range(opts.tilt_deg.0..=opts.tilt_deg.1)
            .to_radians();
        let roll = rng
            .random_range(-opts.max_roll_deg..=opts.max_roll_deg)
            .to_radians();
        let axis = Unit::new_normalize(Vector3::new(phi.cos(), phi.sin(), 0.0));
        let r = UnitQuaternion::from_axis_angle(&axis, tilt)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
        let t = Vector3::new(xy.x * z, xy.y * z, z) - r * centre;
        let pose = Isometry3::from_parts(Translation3::from(t), r);
        let m = opts.margin_px;
        let inside = outline.iter().all(|p| {
            let pc = pose * p;
            pc.z > 0.0
                && camera
                    .project_camera(pc)
                    .is_some_and(|q| q.x >= m && q.y >= m && q.x <= w - 1.0 - m && q.y <= h - 1.0 - m)
                // the projection must also invert back (no fold-over of the distortion there)
                && camera.project_camera(pc).and_then(|q| camera.pixel_to_normalized(q)).is_some()
        });
        if inside {
            return Ok(pose);
        }
    }
    Err(SynthError::Placement {
        view: k,
        attempts: ATTEMPTS,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{BoardGeometry, Distortion};

    #[test]
    fn views_are_deterministic_and_truth_is_consistent() {
        let cam = CameraModel {
            fx_px: 150.0,
            fy_px: 150.0,
            cx_px: 80.0,
            cy_px: 60.0,
            skew_px: 0.0,
            distortion: Distortion {
                k1: -0.1,
                ..Default::default()
            },
            width_px: 160,
            height_px: 120,
        };
        let board = Checkerboard::new(BoardGeometry::new(5, 4, 10.0).unwrap());
        let opts = ViewSetOptions {
            count: 3,
            render: RenderOptions { supersampling: 2 },
            ..Default::default()
        };
        let a = calibration_views(&cam, &board, &opts).unwrap();
        let b = calibration_views(&cam, &board, &opts).unwrap();
        assert_eq!(a.len(), 3);
        for (va, vb) in a.iter().zip(&b) {
            assert_eq!(va.image, vb.image);
            assert_eq!(va.corners_px.len(), 20);
            for c in &va.corners_px {
                assert!(
                    c.x > 0.0 && c.y > 0.0 && c.x < 159.0 && c.y < 119.0,
                    "corner {c:?} inside"
                );
            }
        }
        let c = calibration_views(&cam, &board, &ViewSetOptions { seed: 2, ..opts }).unwrap();
        assert_ne!(a[0].board_to_camera, c[0].board_to_camera);
        let too_big = ViewSetOptions {
            margin_px: 61.0,
            ..opts
        };
        assert!(matches!(
            calibration_views(&cam, &board, &too_big),
            Err(SynthError::Placement { .. })
        ));
    }
}
