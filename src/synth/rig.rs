//! The bench rig as a scene: the background checkerboard, and the module lying over it —
//! vertebrae, the elastic tube over each joint, and each joint's coloured marker drawn along
//! the module's axis as a constant-curvature arc (Section 4.1.1: "a thin red coloured line of
//! known length L_cur … along the robot central axis").
//!
//! The module is drawn in its bending plane, parallel to the pattern, at the height of the
//! marker (the tube's top, `marker_height_mm` above the pattern, toward the camera), as one
//! [`PatternPlane`] in front of the board, so the marker geometry is exact and the module hides
//! the pattern behind it. The chain runs base vertebra, joint 1, vertebra, joint 2, …, tip
//! vertebra; joint i bends by θᵢ with constant curvature θᵢ/Lᵢ (the constant-curvature
//! assumption of the dissertation's models), vertebrae are straight.
//!
//! # Conventions
//! - Plane coordinates (x, y) in mm in the board frame; the module's base sits at `base_mm`
//!   and starts along `heading_deg` (0° = +x, 90° = +y); positive angles bend counter-clockwise
//!   seen from +z, `bend_sign = −1` mirrors.

use super::{Checkerboard, Colour, PatternPlane, PlanePattern, Scene};
use nalgebra::{Isometry3, Point2, Translation3, Vector2};

/// Ink colours (linear RGB) for the named marker colours of rig.toml.
pub fn ink(name: &str) -> Option<Colour> {
    Some(match name {
        "red" => Colour::rgb(0.80, 0.08, 0.10),
        "green" => Colour::rgb(0.10, 0.62, 0.20),
        "blue" => Colour::rgb(0.12, 0.25, 0.80),
        "yellow" => Colour::rgb(0.85, 0.78, 0.10),
        "magenta" => Colour::rgb(0.75, 0.10, 0.65),
        "cyan" => Colour::rgb(0.10, 0.65, 0.75),
        "orange" => Colour::rgb(0.90, 0.45, 0.08),
        _ => return None,
    })
}

/// One joint of the rendered module.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigJoint {
    pub length_mm: f64,
    pub marker_length_mm: f64,
    pub bend_rad: f64,
    pub ink: Colour,
}

/// The module's geometry and placement.
#[derive(Debug, Clone, PartialEq)]
pub struct RigModule {
    pub joints: Vec<RigJoint>,
    pub vertebra_length_mm: f64,
    pub vertebra_diameter_mm: f64,
    pub tube_outer_diameter_mm: f64,
    /// Width of the marker line (mm).
    pub marker_width_mm: f64,
    pub base_mm: Point2<f64>,
    pub heading_deg: f64,
    pub bend_sign: f64,
    /// An occluder (grey clip) over this joint's marker: (joint index from 0, fraction of the
    /// marker hidden from its tip end).
    pub occlude: Option<(usize, f64)>,
}

/// Colours of the module's parts.
pub const TUBE: Colour = Colour::rgb(0.74, 0.74, 0.71);
pub const VERTEBRA: Colour = Colour::rgb(0.86, 0.85, 0.80);
pub const OCCLUDER: Colour = Colour::rgb(0.35, 0.33, 0.30);

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Vertebra,
    Joint(usize),
}

/// A piece of the module's axis: starts at `start` heading `dir`, runs `length_mm` with signed
/// curvature `kappa` (0 = straight).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    start: Point2<f64>,
    dir: Vector2<f64>,
    length_mm: f64,
    kappa: f64,
    kind: Kind,
}

fn perp(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

impl Segment {
    fn point_at(&self, s: f64) -> (Point2<f64>, Vector2<f64>) {
        if self.kappa.abs() < 1e-12 {
            return (self.start + self.dir * s, self.dir);
        }
        let a = self.kappa * s;
        let (sa, ca) = a.sin_cos();
        let n = perp(self.dir);
        let p = self.start + (self.dir * sa + n * (1.0 - ca)) / self.kappa;
        let d = self.dir * ca + n * sa;
        (p, d)
    }

    /// (arc coordinate s, signed offset to the left) of `q`, when its projection falls on the
    /// segment.
    fn local(&self, q: Point2<f64>) -> Option<(f64, f64)> {
        if self.kappa.abs() < 1e-12 {
            let d = q - self.start;
            let s = d.dot(&self.dir);
            return (0.0..=self.length_mm)
                .contains(&s)
                .then(|| (s, d.dot(&perp(self.dir))));
        }
        let r = 1.0 / self.kappa; // signed
        let c = self.start + perp(self.dir) * r;
        let v0 = self.start - c;
        let v = q - c;
        let mut ang = (v0.x * v.y - v0.y * v.x).atan2(v0.dot(&v));
        if self.kappa < 0.0 {
            ang = -ang;
        }
        let s = ang * r.abs();
        if !(0.0..=self.length_mm).contains(&s) {
            return None;
        }
        // Offset to the left of the direction of travel: toward the centre when κ > 0.
        let off = (r.abs() - v.norm()) * self.kappa.signum();
        Some((s, off))
    }
}

impl RigModule {
    fn segments(&self) -> Vec<Segment> {
        let mut segs = Vec::new();
        let h = self.heading_deg.to_radians();
        let mut p = self.base_mm;
        let mut d = Vector2::new(h.cos(), h.sin());
        let push = |segs: &mut Vec<Segment>,
                    len: f64,
                    kappa: f64,
                    kind: Kind,
                    p: &mut Point2<f64>,
                    d: &mut Vector2<f64>| {
            let s = Segment {
                start: *p,
                dir: *d,
                length_mm: len,
                kappa,
                kind,
            };
            let (q, e) = s.point_at(len);
            *p = q;
            *d = e;
            segs.push(s);
        };
        push(
            &mut segs,
            self.vertebra_length_mm,
            0.0,
            Kind::Vertebra,
            &mut p,
            &mut d,
        );
        for (i, j) in self.joints.iter().enumerate() {
            let kappa = self.bend_sign * j.bend_rad / j.length_mm;
            push(
                &mut segs,
                j.length_mm,
                kappa,
                Kind::Joint(i),
                &mut p,
                &mut d,
            );
            push(
                &mut segs,
                self.vertebra_length_mm,
                0.0,
                Kind::Vertebra,
                &mut p,
                &mut d,
            );
        }
        segs
    }

    /// Points along the module's axis (mm), for placement.
    pub fn axis_points(&self) -> Vec<Point2<f64>> {
        let mut out = Vec::new();
        for s in self.segments() {
            for k in 0..=20 {
                out.push(s.point_at(s.length_mm * k as f64 / 20.0).0);
            }
        }
        out
    }

    /// Moves the module so the centre of its axis' bounding box lies at `centre`.
    pub fn centred_at(mut self, centre: Point2<f64>) -> RigModule {
        let pts = self.axis_points();
        let (mut lo, mut hi) = (
            Vector2::repeat(f64::INFINITY),
            Vector2::repeat(f64::NEG_INFINITY),
        );
        for p in &pts {
            lo = lo.inf(&p.coords);
            hi = hi.sup(&p.coords);
        }
        let c = (lo + hi) / 2.0;
        self.base_mm += centre.coords - c;
        self
    }

    /// The module's pattern in its plane.
    pub fn pattern(&self) -> ModulePattern {
        ModulePattern {
            module: self.clone(),
            segments: self.segments(),
        }
    }
}

/// The module drawn on its plane: `None` off the module, so the board shows around it.
pub struct ModulePattern {
    module: RigModule,
    segments: Vec<Segment>,
}

impl PlanePattern for ModulePattern {
    fn colour_at(&self, q: Point2<f64>) -> Option<Colour> {
        let m = &self.module;
        let tube_r = m.tube_outer_diameter_mm / 2.0;
        let vert_r = m.vertebra_diameter_mm / 2.0;
        let mut best: Option<Colour> = None;
        for seg in &self.segments {
            // Cheap reject: farther than the segment's length + radius from its start.
            if (q - seg.start).norm() > seg.length_mm + tube_r + 0.5 {
                continue;
            }
            let Some((s, off)) = seg.local(q) else {
                continue;
            };
            match seg.kind {
                Kind::Joint(i) => {
                    if off.abs() > tube_r {
                        continue;
                    }
                    let j = &m.joints[i];
                    // Cylinder-like shading across the tube.
                    let shade = 1.0 - 0.35 * (off / tube_r).powi(2) as f32;
                    let lead = (j.length_mm - j.marker_length_mm) / 2.0;
                    let on_marker = off.abs() <= m.marker_width_mm / 2.0
                        && s >= lead
                        && s <= lead + j.marker_length_mm;
                    if let Some((oj, frac)) = m.occlude {
                        let hidden_from = lead + j.marker_length_mm * (1.0 - frac);
                        if oj == i && s >= hidden_from && off.abs() <= tube_r * 0.9 {
                            return Some(OCCLUDER);
                        }
                    }
                    return Some(if on_marker {
                        j.ink * shade
                    } else {
                        TUBE * shade
                    });
                }
                Kind::Vertebra => {
                    if off.abs() <= vert_r {
                        let shade = 1.0 - 0.25 * (off / vert_r).powi(2) as f32;
                        best = Some(VERTEBRA * shade);
                    }
                }
            }
        }
        best
    }
}

/// The rig scene: `board` in the world's z = 0 plane (world = board frame) and the module's
/// plane at z = `plane_z_mm` (negative = toward a camera on the −z side).
pub fn rig_scene(
    board: Checkerboard,
    module: &RigModule,
    plane_z_mm: f64,
    background: Colour,
) -> Scene {
    let module_plane = PatternPlane::new(
        Isometry3::from_parts(Translation3::new(0.0, 0.0, plane_z_mm), Default::default()),
        module.pattern(),
    );
    Scene::new(background)
        .with(module_plane)
        .with(PatternPlane::new(Isometry3::identity(), board))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn module(theta_deg: f64) -> RigModule {
        RigModule {
            joints: vec![RigJoint {
                length_mm: 6.0,
                marker_length_mm: 6.0,
                bend_rad: theta_deg.to_radians(),
                ink: ink("red").unwrap(),
            }],
            vertebra_length_mm: 5.0,
            vertebra_diameter_mm: 3.0,
            tube_outer_diameter_mm: 4.0,
            marker_width_mm: 0.5,
            base_mm: Point2::origin(),
            heading_deg: 90.0,
            bend_sign: 1.0,
            occlude: None,
        }
    }

    #[test]
    fn chain_ends_where_constant_curvature_puts_it() {
        let m = module(30.0);
        let s = m.segments();
        // End of the joint: start (0, 5) heading +y, κ = θ/L, bending left (−x).
        let (p, d) = s[1].point_at(6.0);
        let _ = (p, d);
        let r = 6.0 / 30f64.to_radians();
        assert!(
            (p.x + r * (1.0 - 30f64.to_radians().cos())).abs() < 1e-12,
            "{p:?}"
        );
        assert!((p.y - 5.0 - r * 30f64.to_radians().sin()).abs() < 1e-12);
        assert!((d.y.atan2(d.x).to_degrees() - 120.0).abs() < 1e-9);
        // Local coordinates invert point_at, with the offset to the left.
        let (p5, d5) = s[1].point_at(5.0);
        let q = p5 + perp(d5) * 0.2;
        let (ss, off) = s[1].local(Point2::new(q.x, q.y)).unwrap();
        assert!(
            (ss - 5.0).abs() < 1e-9 && (off - 0.2).abs() < 1e-9,
            "{ss} {off}"
        );
    }

    #[test]
    fn marker_tube_and_vertebra_colours() {
        let m = module(20.0);
        let pat = m.pattern();
        let s = m.segments();
        let (mid, d) = s[1].point_at(3.0);
        assert_eq!(pat.colour_at(mid), Some(ink("red").unwrap()));
        let side = mid + perp(d) * 1.0;
        let c = pat.colour_at(side).unwrap();
        assert!((c.g - c.r).abs() < 0.05, "tube is grey: {c:?}");
        assert_eq!(pat.colour_at(Point2::new(0.0, 2.0)), Some(VERTEBRA));
        assert_eq!(pat.colour_at(Point2::new(10.0, -3.0)), None);
    }
}
