//! Checkerboard calibration views at varied, seeded poses, with ground truth.

use super::{
    check, render_with, CameraRays, Checkerboard, Colour, PatternPlane, Photometric, RenderOptions,
    Scene, SynthError,
};
use crate::camera::CameraModel;
use image::GrayImage;
use nalgebra::{Isometry3, Point2, Point3, Translation3, Unit, UnitQuaternion, Vector2, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How the board poses of a view set are chosen (see [`calibration_views`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PoseLayout {
    /// Board centres aimed at the cells of a 3 × 3 grid (15 %–85 % of the image), random size,
    /// tilt and roll.
    #[default]
    Grid,
    /// A designed set, as a lab would take them: boards pushed into each image corner and
    /// against each edge until their quiet zone touches the image margin, and large centred
    /// views, each tilted about a different axis, so the corners of the image — where the
    /// distortion is largest and random poses rarely go — carry detected corners.
    Designed,
}

/// How a set of calibration views is posed and rendered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewSetOptions {
    /// Number of views to render (default 12).
    pub count: usize,
    /// How the poses are chosen.
    pub layout: PoseLayout,
    /// Range of the squared area's width as a fraction of the image width (before tilt).
    pub board_fraction: (f64, f64),
    /// Range of the tilt (rotation about an in-plane axis of random direction), degrees.
    pub tilt_deg: (f64, f64),
    /// Roll about the board normal is uniform in ±this, degrees.
    pub max_roll_deg: f64,
    /// The board with its quiet zone stays this far inside the image (px).
    pub margin_px: f64,
    /// Ray casting options (supersampling).
    pub render: RenderOptions,
    /// Applied to every view; view k's noise seed is `photometric.seed + k`. Its blur is the
    /// lens's: with supersampling ≥ 2 it is rendered before pixel integration
    /// ([`CameraRays::with_optical_blur`]), not applied to the finished picture.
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
            layout: PoseLayout::Grid,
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
    /// The rendered view, 8-bit grey.
    pub image: GrayImage,
    /// Board frame → camera frame (OpenCV's rvec/tvec as an isometry), mm.
    pub board_to_camera: Isometry3<f64>,
    /// True pixel of every inner corner, in the board's corner order.
    pub corners_px: Vec<Point2<f64>>,
}

/// Renders `opts.count` views of `board` through `camera`.
///
/// Poses, [`PoseLayout::Grid`]: view k aims the board centre at a cell of a 3 × 3 grid reaching
/// to 15 % of the image from its edges (corner cells first, then edges, then the centre,
/// cycling), picks the board's apparent width uniformly in `board_fraction`, tilts it about a
/// random in-plane axis by an angle uniform in `tilt_deg` and rolls it by up to
/// `max_roll_deg`. A pose whose board (with its quiet zone) leaves the image is redrawn with the
/// aim pulled towards the image centre and the board shrunk a little more each try (to half
/// size at the last); 200 failed tries is an error.
///
/// Poses, [`PoseLayout::Designed`]: a cycle of [`DESIGNED_CYCLE`] = 16 slots — the four image
/// corners, the four edge midpoints, two centred views, the four corners again and two more
/// centred views (so 16 views hold 8 in the corners, where the distortion is largest and
/// random poses rarely go). Corner boards are `board_fraction.min` wide, edge boards the mean
/// of min and max, centred boards uniform between the mean and `max`. Each board is tilted by
/// an angle uniform in `tilt_deg` about an in-plane axis whose direction turns by 67.5° from
/// view to view (± 15° at random, so the set holds tilts about every direction), rolled by up
/// to `max_roll_deg`, and then slid from the image centre towards its slot's corner or edge as
/// far as its quiet zone stays `margin_px` inside the image, then along u and along v towards
/// the slot's column and row (bisection on the aim each time); a corner board is then moved
/// until its quiet zone is `margin_px` from both edges of its corner (Newton on the two gaps).
/// The board is shrunk by 10 % when not even the centre fits, at most 10 times.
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
    // The lens blur acts before the pixels integrate (see CameraRays::with_optical_blur);
    // only without supersampling is it applied to the rendered picture instead.
    let optical = opts.render.supersampling >= 2;
    let rays = if optical {
        CameraRays::with_optical_blur(camera, &opts.render, opts.photometric.blur_sigma_px)?
    } else {
        CameraRays::new(camera, &opts.render)?
    };
    let mut views = Vec::with_capacity(opts.count);
    for k in 0..opts.count {
        let pose = place(camera, board, opts, k, &outline, &mut rng)?;
        let lin = render_with(&scene, &rays, &pose);
        let ph = Photometric {
            seed: opts.photometric.seed.wrapping_add(k as u64),
            blur_sigma_px: if optical {
                0.0
            } else {
                opts.photometric.blur_sigma_px
            },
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
    if opts.layout == PoseLayout::Designed {
        return place_designed(camera, board, opts, k, outline, rng);
    }
    const ATTEMPTS: usize = 200;
    let (w, h) = (camera.width_px as f64, camera.height_px as f64);
    // Corners first, then edges, then the centre, so a few views already span the image.
    const ORDER: [usize; 9] = [0, 8, 2, 6, 1, 7, 3, 5, 4];
    let cell = ORDER[k % 9];
    let (gx, gy) = ((cell % 3) as f64, (cell / 3) as f64);
    // Aim at a cell of a 3 × 3 grid reaching towards the image edges; on failure, pull the aim
    // towards the centre and shrink the board a little, so views hug the edges as far as fits.
    let aim = Point2::new(w * (0.15 + 0.35 * gx), h * (0.15 + 0.35 * gy));
    let centre_px = Point2::new(w / 2.0, h / 2.0);
    for attempt in 0..ATTEMPTS {
        let a = attempt as f64 / ATTEMPTS as f64;
        let frac =
            rng.random_range(opts.board_fraction.0..=opts.board_fraction.1) * (1.0 - 0.5 * a);
        let jitter = Vector2::new(
            rng.random_range(-0.04..0.04) * w,
            rng.random_range(-0.04..0.04) * h,
        );
        let target = centre_px + (aim - centre_px) * (1.0 - a) + jitter;
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let tilt = rng
            .random_range(opts.tilt_deg.0..=opts.tilt_deg.1)
            .to_radians();
        let roll = rng
            .random_range(-opts.max_roll_deg..=opts.max_roll_deg)
            .to_radians();
        let r = board_rotation(phi, tilt, roll);
        let pose = pose_at(camera, board, frac, target, r);
        if inside(camera, &pose, outline, opts.margin_px) {
            return Ok(pose);
        }
    }
    Err(SynthError::Placement {
        view: k,
        attempts: ATTEMPTS,
    })
}

/// Tilt by `tilt` about the in-plane axis at angle `phi`, after a roll about the normal.
fn board_rotation(phi: f64, tilt: f64, roll: f64) -> UnitQuaternion<f64> {
    let axis = Unit::new_normalize(Vector3::new(phi.cos(), phi.sin(), 0.0));
    UnitQuaternion::from_axis_angle(&axis, tilt)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll)
}

/// The pose with rotation `r` whose board centre is seen at pixel `target`, at the distance
/// where the squared area (before tilt) is `frac` of the image width.
fn pose_at(
    camera: &CameraModel,
    board: &Checkerboard,
    frac: f64,
    target: Point2<f64>,
    r: UnitQuaternion<f64>,
) -> Isometry3<f64> {
    let w = camera.width_px as f64;
    let width_mm = (board.board.inner_cols + 1) as f64 * board.board.square_mm;
    let centre = board.board.centre_mm().coords;
    let xy = camera
        .pixel_to_normalized(target)
        .unwrap_or_else(|| camera.pixel_to_distorted_normalized(target));
    let z = camera.fx_px * width_mm / (frac * w);
    let t = Vector3::new(xy.x * z, xy.y * z, z) - r * centre;
    Isometry3::from_parts(Translation3::from(t), r)
}

/// The whole outline in front of the camera, `margin` px inside the image, and where the
/// distortion is invertible (no fold-over).
fn inside(camera: &CameraModel, pose: &Isometry3<f64>, outline: &[Point3<f64>], m: f64) -> bool {
    let (w, h) = (camera.width_px as f64, camera.height_px as f64);
    outline.iter().all(|p| {
        let pc = pose * p;
        pc.z > 0.0
            && camera.project_camera(pc).is_some_and(|q| {
                q.x >= m
                    && q.y >= m
                    && q.x <= w - 1.0 - m
                    && q.y <= h - 1.0 - m
                    && camera.pixel_to_normalized(q).is_some()
            })
    })
}

/// The point farthest along the segment `from` → `to` where `ok` holds, given that it holds at
/// `from`: `to` itself, or the last feasible step of a 20-step scan refined by 20 bisections.
fn slide(from: Point2<f64>, to: Point2<f64>, ok: &impl Fn(Point2<f64>) -> bool) -> Point2<f64> {
    let at = |s: f64| from + (to - from) * s;
    if ok(to) {
        return to;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for i in 1..20 {
        let s = i as f64 / 20.0;
        if !ok(at(s)) {
            hi = s;
            break;
        }
        lo = s;
    }
    for _ in 0..20 {
        let m = 0.5 * (lo + hi);
        if ok(at(m)) {
            lo = m;
        } else {
            hi = m;
        }
    }
    at(lo)
}

/// Moves a feasible aim `at` of a corner slot (direction `dir`) until the board's outline is
/// `margin_px` from both edges of that corner: Newton's method on the two gaps (outline
/// extremes to the margin) as functions of the aim, Jacobian by forward differences, each step
/// cut back by [`slide`] where it would leave the image. (Sliding along one axis while touching
/// the other edge stalls: perspective and distortion change the outline as the aim moves.)
#[allow(clippy::too_many_arguments)]
fn into_corner(
    camera: &CameraModel,
    board: &Checkerboard,
    opts: &ViewSetOptions,
    frac: f64,
    r: UnitQuaternion<f64>,
    dir: (f64, f64),
    mut at: Point2<f64>,
    outline: &[Point3<f64>],
    ok: &impl Fn(Point2<f64>) -> bool,
) -> Point2<f64> {
    let (w, h) = (camera.width_px as f64, camera.height_px as f64);
    // Aim for 0.05 px inside the margin, so the solution itself is feasible.
    let m = opts.margin_px + 0.05;
    let gap = |t: Point2<f64>| -> Option<Vector2<f64>> {
        let pose = pose_at(camera, board, frac, t, r);
        let px: Option<Vec<Point2<f64>>> = outline
            .iter()
            .map(|p| camera.project_camera(pose * p))
            .collect();
        let px = px?;
        let ext = |f: fn(&Point2<f64>) -> f64, lo: bool| {
            px.iter().map(f).fold(
                if lo { f64::INFINITY } else { f64::NEG_INFINITY },
                if lo { f64::min } else { f64::max },
            )
        };
        Some(Vector2::new(
            if dir.0 < 0.0 {
                ext(|p| p.x, true) - m
            } else {
                (w - 1.0 - m) - ext(|p| p.x, false)
            },
            if dir.1 < 0.0 {
                ext(|p| p.y, true) - m
            } else {
                (h - 1.0 - m) - ext(|p| p.y, false)
            },
        ))
    };
    for _ in 0..12 {
        let Some(g) = gap(at) else { break };
        if g.norm() < 0.05 {
            break;
        }
        let e = 0.5;
        let (Some(gx), Some(gy)) = (
            gap(at + Vector2::new(e, 0.0)),
            gap(at + Vector2::new(0.0, e)),
        ) else {
            break;
        };
        let j = nalgebra::Matrix2::from_columns(&[(gx - g) / e, (gy - g) / e]);
        let Some(ji) = j.try_inverse() else { break };
        let next = at - ji * g;
        at = if ok(next) { next } else { slide(at, next, ok) };
    }
    at
}

/// Slots in one cycle of [`PoseLayout::Designed`].
pub const DESIGNED_CYCLE: usize = 16;

fn place_designed(
    camera: &CameraModel,
    board: &Checkerboard,
    opts: &ViewSetOptions,
    k: usize,
    outline: &[Point3<f64>],
    rng: &mut ChaCha8Rng,
) -> Result<Isometry3<f64>, SynthError> {
    const SHRINKS: usize = 10;
    let (w, h) = (camera.width_px as f64, camera.height_px as f64);
    let (f0, f1) = opts.board_fraction;
    let mid = 0.5 * (f0 + f1);
    // (direction from the centre in half-widths / half-heights, fraction range)
    const CORNERS: [(f64, f64); 4] = [(-1.0, -1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, 1.0)];
    const EDGES: [(f64, f64); 4] = [(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)];
    let slot = k % DESIGNED_CYCLE;
    let (dir, (fa, fb)) = match slot {
        0..=3 => (CORNERS[slot], (f0, f0)),
        4..=7 => (EDGES[slot - 4], (mid, mid)),
        8 | 9 | 14 | 15 => ((0.0, 0.0), (mid, f1)),
        _ => (CORNERS[slot - 10], (f0, f0)),
    };
    let centre_px = Point2::new((w - 1.0) / 2.0, (h - 1.0) / 2.0);
    let goal = Point2::new(
        centre_px.x + dir.0 * centre_px.x,
        centre_px.y + dir.1 * centre_px.y,
    );
    let phi = (k as f64 * 67.5 + rng.random_range(-15.0..=15.0)).to_radians();
    let tilt = rng
        .random_range(opts.tilt_deg.0..=opts.tilt_deg.1)
        .to_radians();
    let roll = rng
        .random_range(-opts.max_roll_deg..=opts.max_roll_deg)
        .to_radians();
    let r = board_rotation(phi, tilt, roll);
    let mut frac = rng.random_range(fa..=fb);
    let fits = |frac: f64, target: Point2<f64>| {
        let pose = pose_at(camera, board, frac, target, r);
        inside(camera, &pose, outline, opts.margin_px).then_some(pose)
    };
    for _ in 0..=SHRINKS {
        if fits(frac, centre_px).is_some() {
            // Slide from the centre towards the goal, then along u and along v to the goal's
            // column and row, each as far as the board fits: a board aimed at a corner ends
            // against both edges of it, not against the first edge it meets.
            let ok = |t: Point2<f64>| fits(frac, t).is_some();
            let mut at = slide(centre_px, goal, &ok);
            at = slide(at, Point2::new(goal.x, at.y), &ok);
            at = slide(at, Point2::new(at.x, goal.y), &ok);
            if dir.0 != 0.0 && dir.1 != 0.0 {
                at = into_corner(camera, board, opts, frac, r, dir, at, outline, &ok);
            }
            return Ok(fits(frac, at).expect("slide keeps a feasible aim"));
        }
        frac *= 0.9;
    }
    Err(SynthError::Placement {
        view: k,
        attempts: SHRINKS + 1,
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

    /// Designed corner slots end against both edges of their image corner (the board's quiet
    /// zone within 1 px of the margin on both axes), edge slots against their edge.
    #[test]
    fn designed_boards_reach_their_corner_or_edge() {
        let cam = CameraModel {
            fx_px: 530.0,
            fy_px: 531.5,
            cx_px: 322.0,
            cy_px: 241.0,
            skew_px: 0.0,
            distortion: Distortion {
                k1: -0.28,
                k2: 0.08,
                ..Default::default()
            },
            width_px: 640,
            height_px: 480,
        };
        let board = Checkerboard::new(BoardGeometry::new(9, 6, 25.0).unwrap());
        let opts = ViewSetOptions {
            layout: PoseLayout::Designed,
            ..Default::default()
        };
        let outline = outline_samples(&board);
        let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
        let (w, h, m) = (639.0, 479.0, opts.margin_px);
        for k in 0..8 {
            let pose = place(&cam, &board, &opts, k, &outline, &mut rng).unwrap();
            let px: Vec<Point2<f64>> = outline
                .iter()
                .map(|p| cam.project_camera(pose * p).unwrap())
                .collect();
            let lo_x = px.iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
            let lo_y = px.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
            let hi_x = px.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
            let hi_y = px.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max);
            let near = |gap: f64| (m - 1e-6..=m + 1.0).contains(&gap);
            let (left, top, right, bottom) =
                (near(lo_x), near(lo_y), near(w - hi_x), near(h - hi_y));
            let ok = match k {
                0 => left && top,
                1 => right && bottom,
                2 => right && top,
                3 => left && bottom,
                4 => top,
                5 => right,
                6 => bottom,
                _ => left,
            };
            assert!(
                ok,
                "slot {k}: outline spans ({lo_x:.1}, {lo_y:.1})–({hi_x:.1}, {hi_y:.1})"
            );
        }
    }
}
