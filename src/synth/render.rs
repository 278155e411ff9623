//! Geometric rendering: supersampled ray casting through a distorted camera.

use super::{check, Colour, Ray, Scene, SynthError};
use crate::camera::CameraModel;
use nalgebra::{Isometry3, Point2, Vector2, Vector3};
use rayon::prelude::*;

/// Rendering settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Sub-samples per pixel along each axis (n² rays per pixel, box-filtered). 1 = no
    /// anti-aliasing. Edges are then placed to about 1/(n·√(edge length in px)) px.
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
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Colour>,
}

impl LinearImage {
    pub fn new(width: u32, height: u32, fill: Colour) -> LinearImage {
        LinearImage {
            width,
            height,
            pixels: vec![fill; (width * height) as usize],
        }
    }

    pub fn get(&self, u: u32, v: u32) -> Colour {
        self.pixels[(v * self.width + u) as usize]
    }
}

/// The normalised ray (x, y) of every sub-pixel sample of a camera, computed once and reused
/// for any number of renders with the same camera (calibration views, video frames).
/// Memory: 8 bytes × width × height × supersampling².
#[derive(Debug, Clone)]
pub struct CameraRays {
    camera: CameraModel,
    n: u32,
    /// Row-major over (v, dy, u, dx); NaN where the distortion has no inverse.
    rays: Vec<[f32; 2]>,
}

impl CameraRays {
    pub fn new(camera: &CameraModel, opts: &RenderOptions) -> Result<CameraRays, SynthError> {
        validate(camera, opts)?;
        let n = opts.supersampling;
        let offsets = offsets(n);
        let per_row = camera.width_px as usize * (n * n) as usize;
        let mut rays = vec![[f32::NAN; 2]; per_row * camera.height_px as usize];
        rays.par_chunks_mut(per_row)
            .enumerate()
            .for_each(|(v, out)| {
                let mut i = 0;
                row_rays(camera, v, &offsets, |r| {
                    out[i] = r.map_or([f32::NAN; 2], |r| [r.x as f32, r.y as f32]);
                    i += 1;
                });
            });
        Ok(CameraRays {
            camera: *camera,
            n,
            rays,
        })
    }

    pub fn camera(&self) -> &CameraModel {
        &self.camera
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

fn offsets(n: u32) -> Vec<f64> {
    (0..n).map(|i| (i as f64 + 0.5) / n as f64 - 0.5).collect()
}

/// Calls `f` with the normalised ray of each sub-sample of pixel row `v`, in (dy, u, dx) order.
/// Newton is warm-started from the previous sample along the sub-row.
fn row_rays(
    camera: &CameraModel,
    v: usize,
    offsets: &[f64],
    mut f: impl FnMut(Option<Vector2<f64>>),
) {
    for dy in offsets {
        let mut guess: Option<Vector2<f64>> = None;
        for u in 0..camera.width_px as usize {
            for dx in offsets {
                let p = Point2::new(u as f64 + dx, v as f64 + dy);
                let r = match guess {
                    Some(g) => camera
                        .pixel_to_normalized_from(p, g)
                        .or_else(|| camera.pixel_to_normalized(p)),
                    None => camera.pixel_to_normalized(p),
                };
                guess = r;
                f(r);
            }
        }
    }
}

/// Renders `scene` through `camera` placed at `world_to_camera`.
///
/// Each pixel averages `supersampling²` rays cast through the exact inverse of the camera's
/// distortion; sub-pixels whose inverse does not exist (far outside the field where the
/// distortion polynomial folds back) see the background. For many renders with one camera,
/// build [`CameraRays`] once and call [`render_with`].
pub fn render(
    scene: &Scene,
    camera: &CameraModel,
    world_to_camera: &Isometry3<f64>,
    opts: &RenderOptions,
) -> Result<LinearImage, SynthError> {
    validate(camera, opts)?;
    let offsets = offsets(opts.supersampling);
    Ok(shade(
        scene,
        camera,
        opts.supersampling,
        world_to_camera,
        |v, f| row_rays(camera, v, &offsets, f),
    ))
}

/// Renders with precomputed rays (same result as [`render`] with that camera).
pub fn render_with(
    scene: &Scene,
    rays: &CameraRays,
    world_to_camera: &Isometry3<f64>,
) -> LinearImage {
    let per_row = rays.camera.width_px as usize * (rays.n * rays.n) as usize;
    shade(scene, &rays.camera, rays.n, world_to_camera, |v, f| {
        for r in &rays.rays[v * per_row..(v + 1) * per_row] {
            f((!r[0].is_nan()).then(|| Vector2::new(r[0] as f64, r[1] as f64)));
        }
    })
}

fn shade<R>(
    scene: &Scene,
    camera: &CameraModel,
    n: u32,
    world_to_camera: &Isometry3<f64>,
    rays_of_row: R,
) -> LinearImage
where
    R: Fn(usize, &mut dyn FnMut(Option<Vector2<f64>>)) + Sync,
{
    let cam_to_world = world_to_camera.inverse();
    let origin = cam_to_world.translation.vector.into();
    let rot = cam_to_world.rotation.to_rotation_matrix().into_inner();
    let weight = 1.0 / (n * n) as f32;
    let w = camera.width_px as usize;
    let n = n as usize;
    let mut img = LinearImage::new(camera.width_px, camera.height_px, Colour::BLACK);
    img.pixels
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(v, row)| {
            let mut i = 0usize;
            rays_of_row(v, &mut |r| {
                let c = match r {
                    Some(xy) => scene.trace(&Ray {
                        origin,
                        direction: rot * Vector3::new(xy.x, xy.y, 1.0),
                    }),
                    None => scene.background,
                };
                // sample i is (dy, u, dx) = (i / (w n), (i / n) % w, i % n)
                let u = (i / n) % w;
                row[u] = row[u] + c * weight;
                i += 1;
            });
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
    /// matching fractional coverage in the pixels it crosses (box filter, 8×8 sub-samples).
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
        let cover = img.get(31, 20).r;
        // Pixel 31 spans [30.5, 31.5]; white from 31.3: true coverage 0.2; the 8 sub-sample
        // columns at 31.3125 and 31.4375 are white → 2/8.
        assert!((cover - 0.25).abs() < 1e-6, "coverage {cover}");
        assert_eq!(img.get(30, 20).r, 0.0);
        assert_eq!(img.get(32, 20).r, 1.0);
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
