//! Scenes: surfaces in the world frame, and ray casting against them.

use super::{Colour, PlanePattern};
use nalgebra::{Isometry3, Matrix3, Point2, Point3, Vector3};

/// A ray in the world frame (mm). `direction` need not be unit length; hit distances `t` are in
/// units of it, so they compare between surfaces for the same ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Start of the ray (mm, world frame).
    pub origin: Point3<f64>,
    /// Direction of the ray (any length).
    pub direction: Vector3<f64>,
}

impl Ray {
    /// The point at parameter `t`: origin + t·direction.
    pub fn at(&self, t: f64) -> Point3<f64> {
        self.origin + self.direction * t
    }
}

/// The nearest opaque intersection of a ray with a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter (> 0) of the hit.
    pub t: f64,
    /// The surface's colour at the hit.
    pub colour: Colour,
}

/// Anything a ray can hit. Implement this for new shapes (the rig renderer's vertebrae, …).
pub trait Surface: Send + Sync {
    /// Nearest opaque hit with `t > 0`, or `None`.
    fn intersect(&self, ray: &Ray) -> Option<Hit>;
}

/// A plane carrying a pattern. `plane_to_world` maps plane coordinates (x, y, 0) in mm to the
/// world frame. Visible from both sides.
pub struct PatternPlane {
    plane_to_world: Isometry3<f64>,
    world_to_plane_r: Matrix3<f64>,
    world_to_plane_t: Vector3<f64>,
    pattern: Box<dyn PlanePattern>,
}

impl PatternPlane {
    /// A plane with pose `plane_to_world` painted with `pattern`.
    pub fn new(
        plane_to_world: Isometry3<f64>,
        pattern: impl PlanePattern + 'static,
    ) -> PatternPlane {
        let inv = plane_to_world.inverse();
        PatternPlane {
            plane_to_world,
            world_to_plane_r: inv.rotation.to_rotation_matrix().into_inner(),
            world_to_plane_t: inv.translation.vector,
            pattern: Box::new(pattern),
        }
    }

    /// The pose mapping plane coordinates (x, y, 0) in mm to the world.
    pub fn plane_to_world(&self) -> &Isometry3<f64> {
        &self.plane_to_world
    }

    /// The pattern painted on the plane.
    pub fn pattern(&self) -> &dyn PlanePattern {
        self.pattern.as_ref()
    }

    /// Plane coordinates (mm) and ray parameter where the ray meets the plane (`t > 0`).
    pub fn plane_point(&self, ray: &Ray) -> Option<(Point2<f64>, f64)> {
        let o = self.world_to_plane_r * ray.origin.coords + self.world_to_plane_t;
        let d = self.world_to_plane_r * ray.direction;
        if d.z.abs() < 1e-15 {
            return None;
        }
        let t = -o.z / d.z;
        (t > 0.0).then(|| (Point2::new(o.x + t * d.x, o.y + t * d.y), t))
    }
}

impl Surface for PatternPlane {
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let (p, t) = self.plane_point(ray)?;
        self.pattern.colour_at(p).map(|colour| Hit { t, colour })
    }
}

/// A background colour and the surfaces in front of it.
pub struct Scene {
    /// Colour of rays that hit nothing.
    pub background: Colour,
    /// The surfaces, in no particular order (the nearest hit wins).
    pub surfaces: Vec<Box<dyn Surface>>,
}

impl Scene {
    /// An empty scene of `background` colour.
    pub fn new(background: Colour) -> Scene {
        Scene {
            background,
            surfaces: Vec::new(),
        }
    }

    /// Adds a surface (builder style).
    pub fn with(mut self, s: impl Surface + 'static) -> Scene {
        self.surfaces.push(Box::new(s));
        self
    }

    /// Adds a surface.
    pub fn add(&mut self, s: impl Surface + 'static) {
        self.surfaces.push(Box::new(s));
    }

    /// Colour seen along a ray: the nearest hit, or the background.
    pub fn trace(&self, ray: &Ray) -> Colour {
        self.surfaces
            .iter()
            .filter_map(|s| s.intersect(ray))
            .min_by(|a, b| a.t.total_cmp(&b.t))
            .map_or(self.background, |h| h.colour)
    }
}
