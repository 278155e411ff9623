//! Geometric rendering: adaptively supersampled ray casting through a distorted camera.

use super::{check, Colour, Ray, Scene, SynthError};
use crate::camera::CameraModel;
use nalgebra::{Isometry3, Point2, Vector2, Vector3};
use rayon::prelude::*;

/// Rendering settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Sub-samples per pixel along each axis on pixels where the scene changes (n² rays per
    /// such pixel, box-filtered); 1 = no anti-aliasing (one ray through the pixel centre).
    ///
    /// Rendering is **adaptive**: one ray is first cast through every pixel centre, and only a
    /// pixel whose 3 × 3 neighbourhood of centre colours is not that of smooth shading — an
    /// edge passes within about a pixel of it — is supersampled (the test: `is_edge` in
    /// render.rs, a second difference above half an 8-bit level or a step above 0.1 along a
    /// line through the pixel). Elsewhere the centre ray is the pixel's value: exact for
    /// piecewise-constant scenes with no feature narrower than a pixel, and within
    /// (f_uu + f_vv)/24 < 1/6000 of the box average for smooth shading. On the bench rig this
    /// supersamples the board's edges and the module's outlines and marker edges, ≈ 5–10 % of
    /// the pixels.
    ///
    /// For n ≥ 2 the samples are stratified and jittered: sample (i, j) lies at a uniformly
    /// random point of cell (i, j) of the pixel's n × n grid (a fixed hash of pixel and sample,
    /// so renders are deterministic). Each pixel's value is then an *unbiased* estimate of the
    /// exact box-filtered coverage; a regular grid instead rounds an edge's coverage to steps of
    /// 1/n along every pixel row it crosses, which for near-axis-aligned edges shifts the whole
    /// edge coherently by up to 1/(2n) px. The jitter's error is zero-mean, ≈ 0.3/n^1.5 of the
    /// contrast on an edge pixel, and averages out along an edge.
    pub supersampling: u32,
}

impl Default for RenderOptions {
    fn default() -> RenderOptions {
        RenderOptions { supersampling: 4 }
    }
}

/// A rendered picture before photometry: RGB in 0…1, row-major, `width × height`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearImage {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// The pixels, row-major (index v · width + u).
    pub pixels: Vec<Colour>,
}

impl LinearImage {
    /// A `width × height` picture filled with `fill`.
    pub fn new(width: u32, height: u32, fill: Colour) -> LinearImage {
        LinearImage {
            width,
            height,
            pixels: vec![fill; (width * height) as usize],
        }
    }

    /// The pixel at column `u`, row `v` (0-based, v down).
    pub fn get(&self, u: u32, v: u32) -> Colour {
        self.pixels[(v * self.width + u) as usize]
    }
}

/// The normalised ray (x, y) through every pixel centre of a camera, computed once (Newton
/// through the exact inverse distortion) and reused for any number of renders with the same
/// camera (calibration views, video frames). Sub-sample rays of supersampled pixels follow from
/// the centre ray by one Newton step of the projection (exact to ≈ 1e-9 px over a pixel).
/// Memory: 8 bytes × width × height.
#[derive(Debug, Clone)]
pub struct CameraRays {
    camera: CameraModel,
    n: u32,
    /// Row-major over (v, u); NaN where the distortion has no inverse.
    rays: Vec<[f32; 2]>,
    /// Lens blur applied before pixel integration (0 = none).
    blur_sigma_px: f64,
    /// Supersampled pixels average the sub-samples' linear radiance (sRGB-decoded scene
    /// colours) and hold the sRGB encoding of that mean ([`CameraRays::with_linear_light`]).
    linear_light: bool,
}

impl CameraRays {
    /// The undistorted ray of every (supersampled) pixel of `camera`; refuses a camera or options the renderer cannot use.
    pub fn new(camera: &CameraModel, opts: &RenderOptions) -> Result<CameraRays, SynthError> {
        validate(camera, opts)?;
        let w = camera.width_px as usize;
        let mut rays = vec![[f32::NAN; 2]; w * camera.height_px as usize];
        rays.par_chunks_mut(w).enumerate().for_each(|(v, out)| {
            let mut guess: Option<Vector2<f64>> = None;
            for (u, o) in out.iter_mut().enumerate() {
                let p = Point2::new(u as f64, v as f64);
                let r = match guess {
                    Some(g) => camera
                        .pixel_to_normalized_from(p, g)
                        .or_else(|| camera.pixel_to_normalized(p)),
                    None => camera.pixel_to_normalized(p),
                };
                guess = r;
                *o = r.map_or([f32::NAN; 2], |r| [r.x as f32, r.y as f32]);
            }
        });
        Ok(CameraRays {
            camera: *camera,
            n: opts.supersampling,
            rays,
            blur_sigma_px: 0.0,
            linear_light: false,
        })
    }

    /// These rays with pixel integration in **linear light** (`on`): a supersampled pixel is
    /// the sRGB encoding of the mean of its sub-samples' sRGB-decoded colours — what a sensor
    /// pixel collects, the photons of the whole pixel area — instead of the mean of the display
    /// colours. For pictures that are decoded to radiance afterwards (the sensor model, which
    /// blurs, mosaics and adds shot noise in radiance): with display-colour averaging an edge
    /// pixel's radiance is not its coverage, and a blur in radiance then moves an edge by a
    /// part of a pixel that changes where the edge crosses a pixel boundary — a 3 mm marker at
    /// 18 px/mm, seen through a 1 px defocus and measured, read 0.87° too much bend at 2.86°
    /// (0.003° when the same picture was blurred after encoding). Refused with an optical blur
    /// before pixel integration, whose filter works on display colours.
    pub fn with_linear_light(mut self, on: bool) -> Result<CameraRays, SynthError> {
        check(
            "linear_light",
            if on { 1.0 } else { 0.0 },
            !on || self.blur_sigma_px == 0.0,
            "needs rays without optical blur",
        )?;
        self.linear_light = on;
        Ok(self)
    }

    /// Whether supersampled pixels integrate linear light ([`CameraRays::with_linear_light`]).
    pub fn linear_light(&self) -> bool {
        self.linear_light
    }

    /// Rays for renders seen through a lens with isotropic Gaussian blur of σ =
    /// `blur_sigma_px` acting *before* the pixels integrate, as in a camera: [`render_with`]
    /// then returns `(scene ∗ PSF ∗ pixel box)` at the pixel centres. It filters the
    /// sub-samples themselves (each the jittered estimate of its 1/n × 1/n cell) with the
    /// kernel PSF ∗ box, separably, over ±(½ + 4σ) px (clamped at the image border).
    ///
    /// A Gaussian blur of the finished picture ([`Photometric`](super::Photometric)'s
    /// `blur_sigma_px`) instead smooths an already box-sampled image: the aliasing of its
    /// sharp edges stays in it, and gradient-based corner refinement then locks onto the pixel
    /// grid. Use this for anything scored at the sub-pixel level. Needs supersampling ≥ 2
    /// when σ > 0.
    pub fn with_optical_blur(
        camera: &CameraModel,
        opts: &RenderOptions,
        blur_sigma_px: f64,
    ) -> Result<CameraRays, SynthError> {
        check(
            "blur_sigma_px",
            blur_sigma_px,
            (0.0..=50.0).contains(&blur_sigma_px)
                && (blur_sigma_px == 0.0 || opts.supersampling >= 2),
            "must lie in [0, 50], and be 0 with supersampling 1",
        )?;
        let mut r = CameraRays::new(camera, opts)?;
        r.blur_sigma_px = blur_sigma_px;
        Ok(r)
    }

    /// The camera the rays were computed for.
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// Sub-samples per axis on supersampled pixels.
    pub fn supersampling(&self) -> u32 {
        self.n
    }

    /// σ of the lens blur the rays render with (px; 0 = none).
    pub fn optical_blur_px(&self) -> f64 {
        self.blur_sigma_px
    }

    /// The ray through pixel centre (u, v).
    fn centre(&self, u: usize, v: usize) -> Option<Vector2<f64>> {
        let r = self.rays[v * self.camera.width_px as usize + u];
        (!r[0].is_nan()).then(|| Vector2::new(r[0] as f64, r[1] as f64))
    }

    /// A local inverse of the projection around pixel (u, v): rays of points near it.
    fn local(&self, u: usize, v: usize) -> LocalRays<'_> {
        let camera = &self.camera;
        let lin = self.centre(u, v).and_then(|r| {
            let (_, jd) = camera.distortion.distort_with_jacobian(r);
            let k = nalgebra::Matrix2::new(camera.fx_px, camera.skew_px, 0.0, camera.fy_px);
            (k * jd).try_inverse().map(|inv| (r, inv))
        });
        LocalRays { camera, lin }
    }
}

/// Rays of pixel positions near one pixel: the centre ray moved by the inverse Jacobian of the
/// projection, then one Newton step (for the real lenses' distortions the result agrees with a
/// full inverse to ≈ 1e-9 px within a pixel); a full Newton inverse where that is unavailable.
#[derive(Clone, Copy)]
struct LocalRays<'a> {
    camera: &'a CameraModel,
    lin: Option<(Vector2<f64>, nalgebra::Matrix2<f64>)>,
}

impl LocalRays<'_> {
    fn ray(&self, p: Point2<f64>) -> Option<Vector2<f64>> {
        match self.lin {
            Some((r0, inv)) => {
                let p0 = self.camera.normalized_to_pixel(r0);
                let r1 = r0 + inv * (p - p0);
                let p1 = self.camera.normalized_to_pixel(r1);
                Some(r1 + inv * (p - p1))
            }
            None => self.camera.pixel_to_normalized(p),
        }
    }
}

fn validate(camera: &CameraModel, opts: &RenderOptions) -> Result<(), SynthError> {
    let n = opts.supersampling;
    check(
        "supersampling",
        n as f64,
        (1..=16).contains(&n),
        "must be 1…16",
    )?;
    check(
        "width_px",
        camera.width_px as f64,
        camera.width_px > 0 && camera.height_px > 0,
        "image must be non-empty",
    )
}

/// Jitter (ξ, η) ∈ [0, 1)² of sample (dx, dy) of pixel (u, v): a fixed hash (SplitMix64) of
/// the four indices, so renders do not depend on threads or order. (½, ½) for n = 1.
fn jitter(u: usize, v: usize, dx: usize, dy: usize, n: usize) -> (f64, f64) {
    if n == 1 {
        return (0.5, 0.5);
    }
    let mut z = ((v as u64) << 40 ^ (u as u64) << 16 ^ (dy as u64) << 8 ^ dx as u64)
        .wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    let unit = |bits: u64| bits as f64 / (1u64 << 32) as f64;
    (unit(z >> 32), unit(z & 0xFFFF_FFFF))
}

/// Position of sub-sample (ix, iy) of pixel (u, v) on the n × n jittered grid.
fn sample_point(u: usize, v: usize, ix: usize, iy: usize, n: usize) -> Point2<f64> {
    let (jx, jy) = jitter(u, v, ix, iy, n);
    Point2::new(
        u as f64 + (ix as f64 + jx) / n as f64 - 0.5,
        v as f64 + (iy as f64 + jy) / n as f64 - 0.5,
    )
}

/// Renders `scene` through `camera` placed at `world_to_camera`.
///
/// Rays are cast through the exact inverse of the camera's distortion, adaptively supersampled
/// (see [`RenderOptions`]); sub-pixels whose inverse does not exist (far outside the field where
/// the distortion polynomial folds back) see the background. For many renders with one camera,
/// build [`CameraRays`] once and call [`render_with`].
pub fn render(
    scene: &Scene,
    camera: &CameraModel,
    world_to_camera: &Isometry3<f64>,
    opts: &RenderOptions,
) -> Result<LinearImage, SynthError> {
    Ok(render_with(
        scene,
        &CameraRays::new(camera, opts)?,
        world_to_camera,
    ))
}

/// Renders with precomputed rays (same result as [`render`] with that camera).
pub fn render_with(
    scene: &Scene,
    rays: &CameraRays,
    world_to_camera: &Isometry3<f64>,
) -> LinearImage {
    let tracer = Tracer::new(scene, world_to_camera);
    let centres = trace_centres(&tracer, rays);
    if rays.blur_sigma_px > 0.0 {
        shade_blurred(&tracer, rays, &centres)
    } else {
        shade(&tracer, rays, &centres)
    }
}

/// Rays in the camera frame → colours.
struct Tracer<'a> {
    scene: &'a Scene,
    origin: nalgebra::Point3<f64>,
    rot: nalgebra::Matrix3<f64>,
}

impl<'a> Tracer<'a> {
    fn new(scene: &'a Scene, world_to_camera: &Isometry3<f64>) -> Tracer<'a> {
        let cam_to_world = world_to_camera.inverse();
        Tracer {
            scene,
            origin: cam_to_world.translation.vector.into(),
            rot: cam_to_world.rotation.to_rotation_matrix().into_inner(),
        }
    }

    fn trace(&self, xy: Option<Vector2<f64>>) -> Colour {
        match xy {
            Some(xy) => self.scene.trace(&Ray {
                origin: self.origin,
                direction: self.rot * Vector3::new(xy.x, xy.y, 1.0),
            }),
            None => self.scene.background,
        }
    }
}

/// The colour at every pixel centre and whether the pixel needs supersampling (`is_edge`).
#[derive(Debug, Clone)]
struct Centres {
    colour: Vec<Colour>,
    edge: Vec<bool>,
}

fn trace_centres(tracer: &Tracer, rays: &CameraRays) -> Centres {
    let (w, h) = (
        rays.camera.width_px as usize,
        rays.camera.height_px as usize,
    );
    let mut colour = vec![Colour::BLACK; w * h];
    colour.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
        for (u, c) in row.iter_mut().enumerate() {
            *c = tracer.trace(rays.centre(u, v));
        }
    });
    let mut edge = vec![false; w * h];
    if rays.n > 1 {
        edge.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
            for (u, e) in row.iter_mut().enumerate() {
                *e = is_edge(&colour, w, h, u, v);
            }
        });
    }
    Centres { colour, edge }
}

/// Second differences of the centre colours (any channel) up to which a pixel is taken as
/// smoothly shaded: half an 8-bit level.
const SMOOTH_CURVATURE: f32 = 0.5 / 255.0;

/// A step between neighbouring centre colours (any channel) above which a pixel is always
/// supersampled, however the colours line up: steeper than any smooth shading of the rig (its
/// tube's shading changes by ≈ 0.01 per pixel at 24 px/mm).
const SMOOTH_STEP: f32 = 0.1;

/// Whether pixel (u, v) needs supersampling: along one of the four lines through it
/// (horizontal, vertical, both diagonals) the centre colours of the pixel and its two
/// neighbours are not those of smooth shading — their second difference exceeds
/// [`SMOOTH_CURVATURE`], or a step exceeds [`SMOOTH_STEP`]; at the image border, where a line
/// has one neighbour, any difference above [`SMOOTH_CURVATURE`].
///
/// An edge between two pixel centres makes the second difference equal its contrast (or
/// twice it), so both pixels beside it are supersampled, exactly as when any differing
/// neighbour counts (the two agree on scenes of piecewise-constant colours whose regions are
/// wider than a pixel and never a step of equal colour differences, as the board and its
/// margin). Smooth shading is not supersampled: there the centre colour differs from the
/// pixel's box average by (f_uu + f_vv)/24 ≤ [`SMOOTH_CURVATURE`]/12, less than the jittered
/// samples' own scatter on a shading gradient.
fn is_edge(colour: &[Colour], w: usize, h: usize, u: usize, v: usize) -> bool {
    let c = colour[v * w + u];
    // Most pixels: inside the image, all 8 neighbours of the same colour.
    if u > 0 && v > 0 && u + 1 < w && v + 1 < h {
        let i = v * w + u;
        let same = |r: usize| colour[r - 1..=r + 1].iter().all(|x| *x == c);
        if same(i - w) && same(i) && same(i + w) {
            return false;
        }
    }
    let at = |du: isize, dv: isize| -> Option<Colour> {
        let (p, q) = (u as isize + du, v as isize + dv);
        (p >= 0 && q >= 0 && (p as usize) < w && (q as usize) < h)
            .then(|| colour[q as usize * w + p as usize])
    };
    let sub = |a: Colour, b: Colour| Colour::rgb(a.r - b.r, a.g - b.g, a.b - b.b);
    let max_abs = |d: Colour| d.r.abs().max(d.g.abs()).max(d.b.abs());
    for (du, dv) in [(1, 0), (0, 1), (1, 1), (1, -1)] {
        match (at(-du, -dv), at(du, dv)) {
            (Some(a), Some(b)) => {
                let (da, db) = (sub(a, c), sub(b, c));
                if max_abs(da + db) > SMOOTH_CURVATURE
                    || max_abs(da) > SMOOTH_STEP
                    || max_abs(db) > SMOOTH_STEP
                {
                    return true;
                }
            }
            (Some(a), None) | (None, Some(a)) => {
                if max_abs(sub(a, c)) > SMOOTH_CURVATURE {
                    return true;
                }
            }
            (None, None) => {}
        }
    }
    false
}

/// Box-filtered pixel (u, v): the centre colour, or the mean of n² jittered samples on an edge
/// pixel (of their linear radiance, sRGB-encoded, with linear-light rays).
fn shade_pixel(
    tracer: &Tracer,
    rays: &CameraRays,
    centres: &Centres,
    u: usize,
    v: usize,
) -> Colour {
    let i = v * rays.camera.width_px as usize + u;
    if !centres.edge[i] {
        return centres.colour[i];
    }
    let n = rays.n as usize;
    let weight = 1.0 / (n * n) as f32;
    let local = rays.local(u, v);
    let mut acc = Colour::BLACK;
    for iy in 0..n {
        for ix in 0..n {
            let c = tracer.trace(local.ray(sample_point(u, v, ix, iy, n)));
            acc = acc
                + if rays.linear_light {
                    super::sensor::colour_to_linear(c)
                } else {
                    c
                } * weight;
        }
    }
    if rays.linear_light {
        super::sensor::colour_from_linear(acc)
    } else {
        acc
    }
}

/// Box-filtered pixels: the centre colour, or the mean of n² jittered samples on edge pixels.
fn shade(tracer: &Tracer, rays: &CameraRays, centres: &Centres) -> LinearImage {
    let camera = &rays.camera;
    let w = camera.width_px as usize;
    let mut img = LinearImage::new(camera.width_px, camera.height_px, Colour::BLACK);
    img.pixels
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(v, row)| {
            for (u, o) in row.iter_mut().enumerate() {
                *o = shade_pixel(tracer, rays, centres, u, v);
            }
        });
    img
}

/// The render of a scene's static part, kept with its pixel-centre colours and edge flags so
/// that renders of the same camera and pose which add something in a small region
/// ([`render_over`]) recompute only that region. Memory: 25 bytes per pixel.
#[derive(Debug, Clone)]
pub struct Backdrop {
    world_to_camera: Isometry3<f64>,
    centres: Centres,
    image: LinearImage,
}

impl Backdrop {
    /// Renders `scene` (the part that does not change between the frames) with `rays` from
    /// `world_to_camera`. Needs rays without optical blur.
    pub fn new(
        scene: &Scene,
        rays: &CameraRays,
        world_to_camera: &Isometry3<f64>,
    ) -> Result<Backdrop, SynthError> {
        check(
            "blur_sigma_px",
            rays.blur_sigma_px,
            rays.blur_sigma_px == 0.0,
            "a backdrop needs rays without optical blur",
        )?;
        let tracer = Tracer::new(scene, world_to_camera);
        let centres = trace_centres(&tracer, rays);
        let image = shade(&tracer, rays, &centres);
        Ok(Backdrop {
            world_to_camera: *world_to_camera,
            centres,
            image,
        })
    }

    /// The backdrop's own render ([`render_with`] of its scene).
    pub fn image(&self) -> &LinearImage {
        &self.image
    }
}

/// Renders `scene` — the backdrop's scene plus surfaces that are seen only inside the pixels
/// marked in `dirty` — reusing the backdrop everywhere else; the result is **identical** to
/// [`render_with`]`(scene, rays, world_to_camera)` of the backdrop's pose.
///
/// `dirty` (row-major, one flag per pixel) must mark every pixel whose box `[u ± ½] × [v ± ½]`
/// may see a colour other than the backdrop scene's there. A pixel's value depends only on the
/// samples inside its box and on the centre colours of its 8 neighbours (the edge test), so
/// the centres of the dirty pixels are traced again, and the dirty pixels and their neighbours
/// are shaded again; all other pixels are the backdrop's.
pub fn render_over(
    backdrop: &Backdrop,
    scene: &Scene,
    rays: &CameraRays,
    dirty: &[bool],
) -> Result<LinearImage, SynthError> {
    let (w, h) = (
        rays.camera.width_px as usize,
        rays.camera.height_px as usize,
    );
    check(
        "dirty",
        dirty.len() as f64,
        dirty.len() == w * h && backdrop.image.pixels.len() == w * h,
        "one flag per pixel of the backdrop's camera",
    )?;
    let tracer = Tracer::new(scene, &backdrop.world_to_camera);
    // Rows holding a dirty pixel, and rows to shade again (those and their neighbours).
    let dirty_row: Vec<bool> = dirty.par_chunks(w).map(|r| r.contains(&true)).collect();
    let shade_row: Vec<bool> = (0..h)
        .map(|v| dirty_row[v.saturating_sub(1)..=(v + 1).min(h - 1)].contains(&true))
        .collect();
    let mut colour = backdrop.centres.colour.clone();
    colour
        .par_chunks_mut(w)
        .enumerate()
        .filter(|(v, _)| dirty_row[*v])
        .for_each(|(v, row)| {
            for (u, c) in row.iter_mut().enumerate() {
                if dirty[v * w + u] {
                    *c = tracer.trace(rays.centre(u, v));
                }
            }
        });
    // Pixel (u, v) is shaded again when a pixel of its 3 × 3 neighbourhood is dirty.
    let near_dirty = |u: usize, v: usize| {
        (v.saturating_sub(1)..=(v + 1).min(h - 1)).any(|q| {
            dirty[q * w + u.saturating_sub(1)..=q * w + (u + 1).min(w - 1)].contains(&true)
        })
    };
    let mut edge = backdrop.centres.edge.clone();
    if rays.n > 1 {
        edge.par_chunks_mut(w)
            .enumerate()
            .filter(|(v, _)| shade_row[*v])
            .for_each(|(v, row)| {
                for (u, e) in row.iter_mut().enumerate() {
                    if near_dirty(u, v) {
                        *e = is_edge(&colour, w, h, u, v);
                    }
                }
            });
    }
    let centres = Centres { colour, edge };
    let mut img = backdrop.image.clone();
    img.pixels
        .par_chunks_mut(w)
        .enumerate()
        .filter(|(v, _)| shade_row[*v])
        .for_each(|(v, row)| {
            for (u, o) in row.iter_mut().enumerate() {
                if near_dirty(u, v) {
                    *o = shade_pixel(&tracer, rays, &centres, u, v);
                }
            }
        });
    Ok(img)
}

/// Weights of the 1-D kernel box[−½, ½] ∗ N(0, σ²) for the n sub-samples of each pixel at
/// offsets d = −r…r pixels: `w[(d + r)·n + i]` is the weight of sub-sample i (centre at
/// (i + ½)/n − ½) of pixel u + d in output pixel u, i.e. the kernel's density there × 1/n.
fn box_gauss_weights(sigma: f64, n: usize) -> (usize, Vec<f32>) {
    use statrs::function::erf::erfc;
    let cdf = |z: f64| 0.5 * erfc(-z / (sigma * std::f64::consts::SQRT_2));
    let r = (0.5 + 4.0 * sigma).ceil() as usize;
    let mut w = Vec::with_capacity((2 * r + 1) * n);
    for d in -(r as isize)..=r as isize {
        for i in 0..n {
            let t = d as f64 + (i as f64 + 0.5) / n as f64 - 0.5;
            w.push(((cdf(t + 0.5) - cdf(t - 0.5)) / n as f64) as f32);
        }
    }
    let sum: f32 = w.iter().sum();
    w.iter_mut().for_each(|x| *x /= sum);
    (r, w)
}

/// Sub-samples per axis inside a sub-pixel cell that an edge crosses, in [`shade_blurred`].
const EDGE_CELL_SAMPLES: usize = 4;

/// Pixel rows per parallel task of [`shade_blurred`] (each band traces one pixel row above and
/// below it again for the edge test, so larger bands waste less: 6 % at 32 rows).
const BAND_ROWS: usize = 32;

/// The n sub-rows (each `w·n` cells) of pixel row `v`: each cell the jittered sample of its
/// 1/n × 1/n cell on edge pixels, the pixel's centre colour elsewhere.
/// Also returns, per pixel of the row, its local rays when it is an edge pixel (`None`
/// elsewhere), for the edge cells' re-sampling.
fn cell_rows<'a>(
    tracer: &Tracer,
    rays: &'a CameraRays,
    centres: &Centres,
    v: usize,
) -> (Vec<Vec<Colour>>, Vec<Option<LocalRays<'a>>>) {
    let w = rays.camera.width_px as usize;
    let n = rays.n as usize;
    let mut out = vec![vec![Colour::BLACK; w * n]; n];
    let mut locals = vec![None; w];
    for u in 0..w {
        let i = v * w + u;
        if !centres.edge[i] {
            for row in out.iter_mut() {
                row[u * n..(u + 1) * n].fill(centres.colour[i]);
            }
            continue;
        }
        let local = rays.local(u, v);
        for (iy, row) in out.iter_mut().enumerate() {
            for ix in 0..n {
                row[u * n + ix] = tracer.trace(local.ray(sample_point(u, v, ix, iy, n)));
            }
        }
        locals[u] = Some(local);
    }
    (out, locals)
}

/// Box-filtered pixels seen through a lens blur acting before pixel integration. Each
/// sub-sample stands for its 1/n × 1/n cell; on edge pixels (see [`RenderOptions`]) a cell whose
/// colour differs from a 4-neighbour's (an edge crosses it or passes close) is re-sampled with
/// [`EDGE_CELL_SAMPLES`]² stratified, jittered rays, so edge cells carry their coverage to
/// ≈ 1/(n·m) instead of 0 or 1. The cells are then filtered horizontally into pixel columns and
/// the sub-rows vertically into pixel rows, both with [`box_gauss_weights`] (renormalised where
/// the image border cuts the kernel).
fn shade_blurred(tracer: &Tracer, rays: &CameraRays, centres: &Centres) -> LinearImage {
    let camera = &rays.camera;
    let n = rays.n as usize;
    let m = EDGE_CELL_SAMPLES;
    let (w, h) = (camera.width_px as usize, camera.height_px as usize);
    let sub_w = w * n;
    let (r, k) = box_gauss_weights(rays.blur_sigma_px, n);
    let blur = Blur {
        tracer,
        rays,
        centres,
        n,
        m,
        w,
        h,
        sub_w,
        r,
        k,
    };
    // Horizontal pass: sub-row sr = v·n + dy → w pixel columns, in bands of BAND_ROWS rows.
    let mut sub_rows = vec![Colour::BLACK; h * n * w];
    sub_rows
        .par_chunks_mut(BAND_ROWS * n * w)
        .enumerate()
        .for_each(|(band, out)| blur.band(band, out));
    // Vertical pass: sub-rows → pixel rows.
    blur.vertical(&sub_rows)
}

/// What the passes of [`shade_blurred`] share: the scene, the sampling and the kernel.
struct Blur<'a> {
    tracer: &'a Tracer<'a>,
    rays: &'a CameraRays,
    centres: &'a Centres,
    /// Sub-samples per pixel and axis, and per edge cell and axis.
    n: usize,
    m: usize,
    w: usize,
    h: usize,
    /// Cells per sub-row (w·n).
    sub_w: usize,
    /// The kernel's radius (px) and weights ([`box_gauss_weights`]).
    r: usize,
    k: Vec<f32>,
}

/// The traced cells of a band's pixel rows `first`…=last and the one beside it on each side.
struct TracedRows<'a> {
    /// Cells of pixel rows first…=last, as sub-rows (the neighbours' for the edge test).
    traced: Vec<Vec<Colour>>,
    /// Per pixel row of the band, the edge pixels' local rays (one per pixel).
    locals: Vec<Vec<Option<LocalRays<'a>>>>,
    first: usize,
    /// The first and last sub-rows of `traced`.
    sr_first: usize,
    sr_last: usize,
}

impl<'a> Blur<'a> {
    /// The horizontal pass over band `band` of [`BAND_ROWS`] pixel rows: its sub-rows filtered
    /// into pixel columns, into `out`.
    fn band(&self, band: usize, out: &mut [Colour]) {
        let (n, w, h, sub_w) = (self.n, self.w, self.h, self.sub_w);
        let v0 = band * BAND_ROWS;
        let v1 = v0 + out.len() / (w * n); // exclusive
        let first = v0.saturating_sub(1);
        let last = v1.min(h - 1);
        let rows = self.trace_rows(first, last);
        let mut cells = vec![Colour::BLACK; sub_w];
        // run_end[j]: the last cell of the run of equal colours holding cell j.
        let mut run_end = vec![0usize; sub_w];
        // The filtered value of a span of one colour (most of a board's cells): the same
        // dot product every time, so computed once per colour and band.
        let mut uniform: Vec<(Colour, Colour)> = Vec::new();
        for sr in v0 * n..v1 * n {
            self.sub_row_cells(&rows, sr, &mut cells);
            let o = &mut out[(sr - v0 * n) * w..(sr - v0 * n + 1) * w];
            self.filter_sub_row(&cells, &mut run_end, &mut uniform, o);
        }
    }

    /// The cells of pixel rows `first`…=`last` ([`cell_rows`]).
    fn trace_rows(&self, first: usize, last: usize) -> TracedRows<'a> {
        let n = self.n;
        let mut traced: Vec<Vec<Colour>> = Vec::with_capacity((last + 1 - first) * n);
        let mut locals = Vec::with_capacity(last + 1 - first);
        for v in first..=last {
            let (cells, l) = cell_rows(self.tracer, self.rays, self.centres, v);
            traced.extend(cells);
            locals.push(l);
        }
        let (sr_first, sr_last) = (first * n, last * n + n - 1);
        TracedRows {
            traced,
            locals,
            first,
            sr_first,
            sr_last,
        }
    }

    /// Sub-row `sr`'s cells into `cells`, the edge pixels' cells that differ from a
    /// 4-neighbour re-sampled ([`edge_cell`]).
    fn sub_row_cells(&self, rows: &TracedRows, sr: usize, cells: &mut [Colour]) {
        let (n, m, w, sub_w) = (self.n, self.m, self.w, self.sub_w);
        let (traced, locals, first) = (&rows.traced, &rows.locals, rows.first);
        let (sr_first, sr_last) = (rows.sr_first, rows.sr_last);
        let row = &traced[sr - sr_first];
        let v = sr / n;
        for j in 0..sub_w {
            let c = row[j];
            cells[j] = c;
            if !self.centres.edge[v * w + j / n] {
                continue;
            }
            let differs = (j > 0 && row[j - 1] != c)
                || (j + 1 < sub_w && row[j + 1] != c)
                || (sr > sr_first && traced[sr - 1 - sr_first][j] != c)
                || (sr < sr_last && traced[sr + 1 - sr_first][j] != c);
            if differs {
                // The local rays cell_rows computed for this edge pixel.
                if let Some(l) = &locals[v - first][j / n] {
                    cells[j] = edge_cell(self.tracer, l, sr, j, n, m);
                }
            }
        }
    }

    /// One sub-row's `cells` filtered horizontally into the pixel columns `o` (the kernel
    /// renormalised where the image border cuts it); `run_end` and `uniform` are scratch
    /// shared by the band's sub-rows.
    fn filter_sub_row(
        &self,
        cells: &[Colour],
        run_end: &mut [usize],
        uniform: &mut Vec<(Colour, Colour)>,
        o: &mut [Colour],
    ) {
        let (n, w, sub_w, r, k) = (self.n, self.w, self.sub_w, self.r, &self.k);
        for j in (0..sub_w).rev() {
            run_end[j] = if j + 1 < sub_w && cells[j + 1] == cells[j] {
                run_end[j + 1]
            } else {
                j
            };
        }
        let dot = |span: &[Colour]| {
            span.iter()
                .zip(k)
                .fold(Colour::BLACK, |acc, (c, &kw)| acc + *c * kw)
        };
        for (u, o) in o.iter_mut().enumerate() {
            if u >= r && u + r < w {
                // Interior: one contiguous dot product (the kernel sums to 1).
                let (a, b) = ((u - r) * n, (u + r + 1) * n);
                let span = &cells[a..b];
                if run_end[a] + 1 >= b {
                    let c = cells[a];
                    *o = match uniform.iter().find(|x| x.0 == c) {
                        Some(x) => x.1,
                        None => {
                            let f = dot(span);
                            if uniform.len() < 8 {
                                uniform.push((c, f));
                            }
                            f
                        }
                    };
                } else {
                    *o = dot(span);
                }
                continue;
            }
            let (mut acc, mut wsum) = (Colour::BLACK, 0.0f32);
            let lo = u.saturating_sub(r);
            let hi = (u + r).min(w - 1);
            for p in lo..=hi {
                let base = (p + r - u) * n;
                for (i, c) in cells[p * n..(p + 1) * n].iter().enumerate() {
                    acc = acc + *c * k[base + i];
                    wsum += k[base + i];
                }
            }
            *o = acc * (1.0 / wsum);
        }
    }

    /// The vertical pass: the horizontally filtered `sub_rows` into pixel rows.
    fn vertical(&self, sub_rows: &[Colour]) -> LinearImage {
        let camera = &self.rays.camera;
        let (n, w, h, r, k) = (self.n, self.w, self.h, self.r, &self.k);
        let mut img = LinearImage::new(camera.width_px, camera.height_px, Colour::BLACK);
        img.pixels
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(v, row)| {
                let lo = v.saturating_sub(r);
                let hi = (v + r).min(h - 1);
                let mut wsum = 0.0f32;
                for q in lo..=hi {
                    for dy in 0..n {
                        let kw = k[(q + r - v) * n + dy];
                        wsum += kw;
                        let src = &sub_rows[(q * n + dy) * w..(q * n + dy + 1) * w];
                        for (o, c) in row.iter_mut().zip(src) {
                            *o = *o + *c * kw;
                        }
                    }
                }
                row.iter_mut().for_each(|o| *o = *o * (1.0 / wsum));
            });
        img
    }
}

/// Mean colour over sub-pixel cell (sub-row `sr`, sub-column `j`) from m × m stratified,
/// jittered rays (rays from `local`, the local inverse of the projection at the cell's pixel).
fn edge_cell(
    tracer: &Tracer,
    local: &LocalRays,
    sr: usize,
    j: usize,
    n: usize,
    m: usize,
) -> Colour {
    let nm = (n * m) as f64;
    let mut acc = Colour::BLACK;
    for a in 0..m {
        for b in 0..m {
            // Hash on the fine grid's indices, so it differs from the cell's own jitter.
            let (jx, jy) = jitter(j * m + b, sr * m + a, 0xA5, 0x5A, 2);
            let p = Point2::new(
                (j * m + b) as f64 / nm + jx / nm - 0.5,
                (sr * m + a) as f64 / nm + jy / nm - 0.5,
            );
            acc = acc + tracer.trace(local.ray(p));
        }
    }
    acc * (1.0 / (m * m) as f32)
}

/// Every pixel supersampled, every sample ray by a full Newton inverse: the renderer before
/// adaptive sampling, kept as the reference the adaptive renders are tested against.
#[cfg(test)]
fn render_full(
    scene: &Scene,
    camera: &CameraModel,
    world_to_camera: &Isometry3<f64>,
    n: usize,
) -> LinearImage {
    let tracer = Tracer::new(scene, world_to_camera);
    let w = camera.width_px as usize;
    let mut img = LinearImage::new(camera.width_px, camera.height_px, Colour::BLACK);
    img.pixels
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(v, row)| {
            for (u, o) in row.iter_mut().enumerate() {
                let mut acc = Colour::BLACK;
                for iy in 0..n {
                    for ix in 0..n {
                        let p = sample_point(u, v, ix, iy, n);
                        acc = acc + tracer.trace(camera.pixel_to_normalized(p));
                    }
                }
                *o = acc * (1.0 / (n * n) as f32);
            }
        });
    img
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{BoardGeometry, Distortion};
    use crate::synth::{Checkerboard, PatternPlane, Uniform};
    use nalgebra::{Point3, Translation3, UnitQuaternion};

    fn cam() -> CameraModel {
        CameraModel {
            fx_px: 200.0,
            fy_px: 200.0,
            cx_px: 31.5,
            cy_px: 23.5,
            skew_px: 0.0,
            distortion: Distortion::default(),
            width_px: 64,
            height_px: 48,
        }
    }

    /// A half-plane edge through the image centre at a known sub-pixel position gives the
    /// matching fractional coverage in the pixels it crosses (box filter, 8×8 stratified,
    /// jittered sub-samples): each pixel's value is an unbiased estimate, so the mean along the
    /// edge is the true coverage.
    #[test]
    fn anti_aliased_edge_has_the_right_coverage() {
        let c = cam();
        // Plane at z = 100 mm facing the camera; white for x > x0.
        let x0_px = 0.3; // edge 0.3 px right of pixel 31's centre … in pixel 31
        let x0_mm = (31.0 + x0_px - c.cx_px) / c.fx_px * 100.0;
        let pat = crate::synth::FnPattern(move |p: Point2<f64>| {
            Some(if p.x > x0_mm {
                Colour::WHITE
            } else {
                Colour::BLACK
            })
        });
        let plane = PatternPlane::new(Isometry3::translation(0.0, 0.0, 100.0), pat);
        let scene = Scene::new(Colour::BLACK).with(plane);
        let img = render(
            &scene,
            &c,
            &Isometry3::identity(),
            &RenderOptions { supersampling: 8 },
        )
        .unwrap();
        // Pixel 31 spans [30.5, 31.5]; white from 31.3: true coverage 0.2. Column stratum
        // [31.375, 31.5) is always white, [31.25, 31.375) partly: each pixel lies in
        // [1/8, 2/8]; the mean over 48 rows has s.d. ≈ 0.003, tolerance 0.015.
        let col: Vec<f32> = (0..48).map(|v| img.get(31, v).r).collect();
        assert!(col.iter().all(|&x| (0.125..=0.25).contains(&x)), "{col:?}");
        let mean = col.iter().sum::<f32>() / col.len() as f32;
        assert!((mean - 0.2).abs() < 0.015, "mean coverage {mean}");
        assert_eq!(img.get(30, 20).r, 0.0);
        assert_eq!(img.get(32, 20).r, 1.0);
    }

    /// With linear-light rays an edge pixel holds the sRGB encoding of its coverage-weighted
    /// radiance (what a sensor pixel collects); with display-colour averaging it holds the
    /// coverage-weighted display value, whose radiance is not the coverage. Edge at 0.3 px
    /// right of pixel 31's centre between display greys 0.1 and 0.9: coverage 0.2 of 0.9.
    #[test]
    fn linear_light_edge_pixel_collects_radiance_by_coverage() {
        use crate::synth::sensor::{srgb_decode, srgb_encode};
        let c = cam();
        let x0_mm = (31.0 + 0.3 - c.cx_px) / c.fx_px * 100.0;
        let (dark, light) = (0.1f32, 0.9f32);
        let pat = crate::synth::FnPattern(move |p: Point2<f64>| {
            Some(Colour::grey(if p.x > x0_mm { light } else { dark }))
        });
        let plane = PatternPlane::new(Isometry3::translation(0.0, 0.0, 100.0), pat);
        let scene = Scene::new(Colour::BLACK).with(plane);
        let opts = RenderOptions { supersampling: 16 };
        let rays = CameraRays::new(&c, &opts).unwrap();
        let mean_col = |rays: &CameraRays, decode: bool| {
            let img = render_with(&scene, rays, &Isometry3::identity());
            let v: Vec<f32> = (0..48)
                .map(|v| img.get(31, v).r)
                .map(|x| if decode { srgb_decode(x) } else { x })
                .collect();
            v.iter().sum::<f32>() / v.len() as f32
        };
        let (ld, ll) = (srgb_decode(dark), srgb_decode(light));
        // Linear light: mean radiance 0.8·L(dark) + 0.2·L(light); jitter s.d. of the mean over
        // 48 rows ≈ 0.3/16^1.5/√48 of the contrast ≈ 0.0007 · 0.78, tolerance 0.005.
        let linear = mean_col(&rays.clone().with_linear_light(true).unwrap(), true);
        assert!(
            (linear - (0.8 * ld + 0.2 * ll)).abs() < 0.005,
            "radiance {linear}"
        );
        // Display averaging: the display value is the coverage mix (0.26), its radiance 0.055,
        // 0.11 below the coverage-weighted 0.165.
        let display = mean_col(&rays, false);
        assert!(
            (display - (0.8 * dark + 0.2 * light)).abs() < 0.005,
            "display {display}"
        );
        assert!(srgb_encode(0.8 * ld + 0.2 * ll) - display > 0.05);
        // Linear light refuses an optical blur before integration (its filter is on display
        // colours).
        let blurred = CameraRays::with_optical_blur(&c, &opts, 1.0).unwrap();
        assert!(blurred.with_linear_light(true).is_err());
    }

    /// A rendered board's corner projects where the camera model says: the dark square's
    /// centre pixel is dark and its neighbour light, through a distorted, rotated camera.
    #[test]
    fn board_lands_where_the_model_projects_it() {
        let mut c = cam();
        c.distortion.k1 = -0.2;
        let b = BoardGeometry::new(3, 2, 10.0).unwrap();
        let pose = Isometry3::from_parts(
            Translation3::new(-10.0, -5.0, 400.0),
            UnitQuaternion::from_euler_angles(0.2, -0.1, 0.3),
        );
        let scene = Scene::new(Colour::grey(0.5)).with(PatternPlane::new(
            Isometry3::identity(),
            Checkerboard::new(b),
        ));
        let img = render(&scene, &c, &pose, &RenderOptions { supersampling: 2 }).unwrap();
        let centre_dark = c.project(&pose, Point3::new(5.0, 5.0, 0.0)).unwrap();
        let centre_light = c.project(&pose, Point3::new(15.0, 5.0, 0.0)).unwrap();
        let at = |p: Point2<f64>| img.get(p.x.round() as u32, p.y.round() as u32).r;
        assert!(at(centre_dark) < 0.2 && at(centre_light) > 0.8);
        let bg = Uniform::infinite(Colour::WHITE);
        assert!(bg.extent_mm.is_none());
    }

    /// The adaptive renderer supersamples only where an edge is near; on a scene of regions
    /// wider than a pixel (a distorted, tilted checkerboard with a shaded disc over it) it
    /// gives the full supersampled render's pixels there — the same jittered samples, their
    /// rays by one Newton step from the pixel centre's instead of a full inverse — and the
    /// centre colour on the disc's smooth shading, while casting a fraction of the rays.
    #[test]
    fn adaptive_render_equals_full_supersampling() {
        let mut c = cam();
        c.distortion.k1 = -0.2;
        c.distortion.p1 = 0.002;
        let b = BoardGeometry::new(7, 5, 4.0).unwrap();
        let pose = Isometry3::from_parts(
            Translation3::new(-12.0, -8.0, 150.0),
            UnitQuaternion::from_euler_angles(0.25, -0.15, 0.4),
        );
        let disc = crate::synth::FnPattern(|p: Point2<f64>| {
            let r = (p - Point2::new(12.0, 8.0)).norm();
            (r < 5.0).then(|| Colour::rgb(0.8, 0.1, 0.1) * (1.0 - 0.3 * (r / 5.0).powi(2) as f32))
        });
        let scene = Scene::new(Colour::grey(0.45))
            .with(PatternPlane::new(
                Isometry3::translation(0.0, 0.0, -2.0),
                disc,
            ))
            .with(PatternPlane::new(
                Isometry3::identity(),
                Checkerboard::new(b),
            ));
        for n in [3, 4] {
            let adaptive = render(&scene, &c, &pose, &RenderOptions { supersampling: n }).unwrap();
            let full = render_full(&scene, &c, &pose, n as usize);
            let diffs: Vec<f32> = adaptive
                .pixels
                .iter()
                .zip(&full.pixels)
                .map(|(a, b)| {
                    (a.r - b.r)
                        .abs()
                        .max((a.g - b.g).abs())
                        .max((a.b - b.b).abs())
                })
                .collect();
            let tracer = Tracer::new(&scene, &pose);
            let rays = CameraRays::new(&c, &RenderOptions { supersampling: n }).unwrap();
            let centres = trace_centres(&tracer, &rays);
            // Supersampled pixels: the same samples; elsewhere the centre colour, which on
            // smooth shading differs from the full render's jittered samples by their scatter
            // on the shading gradient (≲ 0.005 here). A sample within ≈ 1e-9 px of an edge may
            // fall on the other side, and an edge may clip a pixel's box without passing
            // between two pixel centres (unseen by the adaptive test): a handful of pixels.
            let off = diffs
                .iter()
                .zip(&centres.edge)
                .filter(|(d, e)| **d > if **e { 1e-6 } else { 0.01 })
                .count();
            assert!(off <= 3, "n = {n}: {off} pixels differ");
            let mean = diffs.iter().sum::<f32>() / diffs.len() as f32;
            assert!(mean < 1e-4, "n = {n}: mean difference {mean}");
            let share = centres.edge.iter().filter(|e| **e).count() as f64 / diffs.len() as f64;
            assert!(share < 0.5, "n = {n}: {share} of the pixels supersampled");
        }
    }

    #[test]
    fn bad_supersampling_is_named() {
        let e = render(
            &Scene::new(Colour::BLACK),
            &cam(),
            &Isometry3::identity(),
            &RenderOptions { supersampling: 0 },
        );
        assert!(e.unwrap_err().to_string().contains("supersampling = 0"));
    }
}
