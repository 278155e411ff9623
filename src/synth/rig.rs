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
#[derive(Debug, Clone, PartialEq)]
pub struct RigJoint {
    /// Joint length L (mm).
    pub length_mm: f64,
    /// Length of the marker, centred on the joint (mm).
    pub marker_length_mm: f64,
    /// Bend angle θ (rad); positive bends counter-clockwise seen from +z (times `bend_sign`).
    pub bend_rad: f64,
    /// The marker's ink colour (linear RGB, see [`ink`]).
    pub ink: Colour,
    /// A hand-painted marker's imperfections; `None` = a perfect band of `marker_width_mm`.
    pub paint: Option<PaintedMarker>,
}

/// How a hand-painted marker departs from a perfect band: its width varies smoothly along the
/// arc within ±`width_variation` (a fraction of the nominal width), each edge is ragged by a
/// smooth random offset of RMS `edge_roughness_mm` with correlation length
/// `edge_correlation_mm`, each end is ragged across the width by up to `end_roughness_mm`, and
/// the paint skipped over `gaps` (start along the marker from its first end, length; mm).
#[derive(Debug, Clone, PartialEq)]
pub struct PaintedMarker {
    /// Width varies within ±this fraction of the nominal width.
    pub width_variation: f64,
    /// RMS offset of each ragged edge (mm).
    pub edge_roughness_mm: f64,
    /// Correlation length of the edge raggedness along the marker (mm).
    pub edge_correlation_mm: f64,
    /// Largest raggedness of each end across the width (mm).
    pub end_roughness_mm: f64,
    /// Unpainted stretches: (start along the marker from its first end, length), mm.
    pub gaps: Vec<(f64, f64)>,
    /// Phases and wavelengths of the smooth random functions (width, left and right edges,
    /// each end), drawn from the seed.
    waves: [[(f64, f64); WAVES]; 5],
    /// Normalisation of the width function to a maximum |f| of 1 over the marker.
    width_norm: f64,
}

const WAVES: usize = 6;

impl PaintedMarker {
    /// A painted marker of length `marker_length_mm`, with `gaps` given, the smooth random
    /// functions drawn from `seed`. The width's correlation length is 1 mm.
    pub fn new(
        marker_length_mm: f64,
        width_variation: f64,
        edge_roughness_mm: f64,
        edge_correlation_mm: f64,
        end_roughness_mm: f64,
        gaps: Vec<(f64, f64)>,
        seed: u64,
    ) -> PaintedMarker {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut waves = [[(0.0, 1.0); WAVES]; 5];
        for (f, set) in waves.iter_mut().enumerate() {
            // Wavelengths spread over ½…2 correlation lengths (log-uniform), random phases.
            let corr = match f {
                0 => 1.0,
                1 | 2 => edge_correlation_mm.max(1e-3),
                _ => 0.3,
            };
            for w in set.iter_mut() {
                let lambda = corr * 2f64.powf(rng.random_range(-1.0..1.0));
                *w = (rng.random_range(0.0..std::f64::consts::TAU), lambda);
            }
        }
        let mut p = PaintedMarker {
            width_variation,
            edge_roughness_mm,
            edge_correlation_mm,
            end_roughness_mm,
            gaps,
            waves,
            width_norm: 1.0,
        };
        let peak = (0..=200)
            .map(|k| p.wave(0, marker_length_mm * k as f64 / 200.0).abs())
            .fold(0.0, f64::max);
        p.width_norm = if peak > 0.0 { 1.0 / peak } else { 1.0 };
        p
    }

    /// Smooth random function `f` of unit RMS at position x (mm).
    fn wave(&self, f: usize, x: f64) -> f64 {
        let a = (2.0 / WAVES as f64).sqrt();
        self.waves[f]
            .iter()
            .map(|(phase, lambda)| a * (std::f64::consts::TAU * x / lambda + phase).sin())
            .sum()
    }

    /// Whether (s along the marker from its first end, offset to the left) is painted, for a
    /// marker of `length_mm` and nominal `width_mm`.
    fn painted(&self, s: f64, off: f64, length_mm: f64, width_mm: f64) -> bool {
        let half = 0.5
            * width_mm
            * (1.0 + self.width_variation * self.width_norm * self.wave(0, s)).max(0.1);
        let left = half + self.edge_roughness_mm * self.wave(1, s);
        let right = -half + self.edge_roughness_mm * self.wave(2, s);
        if off > left || off < right {
            return false;
        }
        let start = self.end_roughness_mm * self.wave(3, off).clamp(-1.0, 1.0);
        let end = length_mm + self.end_roughness_mm * self.wave(4, off).clamp(-1.0, 1.0);
        if s < start || s > end {
            return false;
        }
        !self.gaps.iter().any(|&(g0, gl)| s >= g0 && s < g0 + gl)
    }
}

/// A glossy tube lit by a small light near the lens: a Blinn–Phong specular term
/// `specular · max(0, n·h)^exponent` of white light added to the tube's linear radiance (and
/// [`INK_SPECULAR_SHARE`] of it to its marker's), n the tube's surface normal, h the half vector between the directions to
/// the camera and to the light. Positions in the module plane's frame (mm; the plane at z = 0,
/// the tube's top lying in it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gloss {
    /// The camera centre (mm, module plane's frame).
    pub camera_mm: nalgebra::Point3<f64>,
    /// The light's position (mm, module plane's frame).
    pub light_mm: nalgebra::Point3<f64>,
    /// Peak specular radiance (linear, white = 1).
    pub specular: f32,
    /// Blinn–Phong exponent (larger = a tighter highlight).
    pub exponent: f32,
}

/// Share of the tube's specular term that a marker's ink reflects. The markers are painted
/// with paint markers or acrylic, which dry matte: their surface reflection is diffuse (part
/// of the ink's colour), so the lamp's highlight shows on the smooth tube around the marker,
/// not on the ink. (With glossy ink, 1, a lamp within a few degrees of the lens puts the
/// clipped stripe over the whole marker in every frame, since the marker lies on the tube's
/// top line where the normal faces the camera: a person sees a white stripe, not the ink.)
pub const INK_SPECULAR_SHARE: f32 = 0.0;

/// The module's geometry and placement.
#[derive(Debug, Clone, PartialEq)]
pub struct RigModule {
    /// The joints, base first.
    pub joints: Vec<RigJoint>,
    /// Vertebra length along the axis (mm).
    pub vertebra_length_mm: f64,
    /// Vertebra diameter (mm).
    pub vertebra_diameter_mm: f64,
    /// Outer diameter of the elastic tube over each joint (mm).
    pub tube_outer_diameter_mm: f64,
    /// Width of the marker line (mm).
    pub marker_width_mm: f64,
    /// Where the base of the module's axis sits (mm, board frame).
    pub base_mm: Point2<f64>,
    /// Direction the module starts along (°; 0° = +x, 90° = +y).
    pub heading_deg: f64,
    /// +1, or −1 to mirror every bend.
    pub bend_sign: f64,
    /// An occluder (grey clip) over this joint's marker: (joint index from 0, fraction of the
    /// marker hidden from its tip end).
    pub occlude: Option<(usize, f64)>,
    /// A glossy tube with a specular highlight; `None` = matte.
    pub gloss: Option<Gloss>,
}

/// Colours of the module's parts.
pub const TUBE: Colour = Colour::rgb(0.74, 0.74, 0.71);
/// Colour of the vertebrae.
pub const VERTEBRA: Colour = Colour::rgb(0.86, 0.85, 0.80);
/// Colour of the occluder (grey clip).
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
                    let on_marker = match &j.paint {
                        None => {
                            off.abs() <= m.marker_width_mm / 2.0
                                && s >= lead
                                && s <= lead + j.marker_length_mm
                        }
                        Some(p) => p.painted(s - lead, off, j.marker_length_mm, m.marker_width_mm),
                    };
                    if let Some((oj, frac)) = m.occlude {
                        let hidden_from = lead + j.marker_length_mm * (1.0 - frac);
                        if oj == i && s >= hidden_from && off.abs() <= tube_r * 0.9 {
                            return Some(OCCLUDER);
                        }
                    }
                    let diffuse = if on_marker {
                        j.ink * shade
                    } else {
                        TUBE * shade
                    };
                    return Some(match &m.gloss {
                        None => diffuse,
                        Some(g) => {
                            let dir = seg.point_at(s).1;
                            let share = if on_marker { INK_SPECULAR_SHARE } else { 1.0 };
                            with_highlight(diffuse, g, share, q, perp(dir), off / tube_r)
                        }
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

/// `diffuse` (a display colour) plus `share` of the specular term of `g` at plane point `q` of the tube,
/// whose cross-section there has the in-plane left normal `left` and the point at relative
/// offset `rel` = offset / radius: added in linear radiance (sRGB-decoded) and encoded back,
/// so that values above white survive for the sensor to clip.
fn with_highlight(
    diffuse: Colour,
    g: &Gloss,
    share: f32,
    q: Point2<f64>,
    left: Vector2<f64>,
    rel: f64,
) -> Colour {
    use super::sensor::{srgb_decode, srgb_encode};
    use nalgebra::Vector3;
    let rel = rel.clamp(-1.0, 1.0);
    let up = Vector3::new(0.0, 0.0, g.camera_mm.z.signum());
    let n = Vector3::new(left.x, left.y, 0.0) * rel + up * (1.0 - rel * rel).sqrt();
    let p = nalgebra::Point3::new(q.x, q.y, 0.0);
    let v = (g.camera_mm - p).normalize();
    let l = (g.light_mm - p).normalize();
    let h = (v + l).normalize();
    let spec = share * g.specular * (n.dot(&h).max(0.0) as f32).powf(g.exponent);
    let add = |c: f32| srgb_encode(srgb_decode(c) + spec);
    Colour::rgb(add(diffuse.r), add(diffuse.g), add(diffuse.b))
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
                paint: None,
            }],
            vertebra_length_mm: 5.0,
            vertebra_diameter_mm: 3.0,
            tube_outer_diameter_mm: 4.0,
            marker_width_mm: 0.5,
            base_mm: Point2::origin(),
            heading_deg: 90.0,
            bend_sign: 1.0,
            occlude: None,
            gloss: None,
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

    /// A painted marker: a gap is unpainted over exactly its length, the width stays within
    /// ±25 % (plus the edge roughness), and the ends stay within their roughness.
    #[test]
    fn painted_marker_has_its_gap_and_bounded_width() {
        let p = PaintedMarker::new(6.0, 0.25, 0.01, 0.08, 0.04, vec![(2.0, 0.3)], 9);
        let w = 0.5;
        assert!(p.painted(1.9, 0.0, 6.0, w) && !p.painted(2.1, 0.0, 6.0, w));
        assert!(!p.painted(2.29, 0.0, 6.0, w) && p.painted(2.31, 0.0, 6.0, w));
        for k in 0..600 {
            let s = 0.1 + 5.8 * k as f64 / 600.0;
            if (2.0..2.3).contains(&s) {
                continue;
            }
            // Width from the painted extent across the band (0.001 mm steps).
            let across: Vec<f64> = (-500..=500)
                .map(|i| i as f64 * 0.001)
                .filter(|o| p.painted(s, *o, 6.0, w))
                .collect();
            let width = across.last().unwrap() - across.first().unwrap();
            assert!(
                width >= 0.75 * w - 0.06 && width <= 1.25 * w + 0.06,
                "width {width} mm at s = {s}"
            );
        }
        assert!(!p.painted(-0.05, 0.0, 6.0, w) && !p.painted(6.05, 0.0, 6.0, w));
        assert!(p.painted(0.05, 0.0, 6.0, w) && p.painted(5.95, 0.0, 6.0, w));
    }

    /// The highlight of a light beside the camera sits where the tube's normal bisects the
    /// directions to the camera and to the light: for a camera straight above the axis and
    /// a light offset across it, on the light's side, at sin⁻¹ of half the angle; saturating
    /// above white there.
    #[test]
    fn specular_highlight_sits_on_the_bisecting_normal() {
        let mut m = module(0.0);
        // No marker (its matte ink shows no highlight), so only the shading and the highlight vary.
        m.joints[0].ink = TUBE;
        m.marker_width_mm = 0.0;
        // Heading +y, left normal −x. Camera 100 mm above the joint's middle (z < 0 side),
        // light 20 mm toward −x: half angle atan(20/100)/2 = 5.65°, offset r·sin = 0.197 mm.
        let mid = Point2::new(0.0, 8.0);
        m.gloss = Some(Gloss {
            camera_mm: nalgebra::Point3::new(0.0, 8.0, -100.0),
            light_mm: nalgebra::Point3::new(-20.0, 8.0, -100.0),
            specular: 2.0,
            exponent: 200.0,
        });
        let pat = m.pattern();
        let value = |x: f64| pat.colour_at(Point2::new(x, mid.y)).unwrap().g;
        let peak = (-300..=300)
            .map(|i| i as f64 * 0.002)
            .max_by(|a, b| value(*a).total_cmp(&value(*b)))
            .unwrap();
        let want = -2.0 * (0.5 * (20.0f64 / 100.0).atan()).sin();
        assert!(
            (peak - want).abs() < 0.01,
            "peak at x = {peak} mm, expected {want}"
        );
        assert!(
            value(peak) > 1.0,
            "the highlight exceeds white: {}",
            value(peak)
        );
        assert!(
            value(1.5) < 0.8,
            "away from it the tube is diffuse: {}",
            value(1.5)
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
