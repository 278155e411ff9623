//! A joint's bend angle from the outlines of the two vertebrae it joins: a second reading,
//! independent of the marker's paint.
//!
//! A joint bends between two rigid vertebrae; its bend angle θ is the rotation of the distal
//! vertebra's axis against the proximal one's (with the constant curvature of Section 4.1.1 the
//! same angle as L / R of the joint's arc). A vertebra is a cylinder of diameter
//! `vertebra_diameter_mm` (rig.toml `[module]`); seen from above, its outline is two straight
//! edges parallel to its axis. Those edges are printed or moulded, not painted, so they carry
//! none of a hand-painted line's raggedness, and they run over the vertebra's whole length
//! (5 mm against a 3 mm marker), so they give the axis' direction far more precisely than the
//! marker's curvature gives the joint's.
//!
//! # How
//! 1. The marker's fitted arc gives the joint's two ends (the marker is centred on the joint,
//!    rig.toml's `length_mm` apart) and the tangents there: each vertebra's predicted axis.
//! 2. Along each predicted edge (offset ±d/2 from the axis), in every pixel column (every row
//!    for an edge nearer vertical) of the vertebra's length — `END_MARGIN_MM` left out at either
//!    end, where the tube overlaps the vertebra and its end face is — the pixels run outward
//!    from inside the vertebra, where the pattern is hidden, past the edge. The edge is the
//!    *first* strong luma step going outward, so a pattern edge beyond it is never taken
//!    instead, and a step with another one close beyond (a pattern edge within `GUARD_PX`,
//!    which the blur mixes in) is left out. Its position is the area under the step: the
//!    pixels' inside fractions between the inside level (carried on to the edge, for the
//!    vertebra's shading) and the outside level, summed. Unlike a derivative's peak, that does
//!    not lock onto the pixel grid, which tilts a slightly slanted edge.
//! 3. A camera's tone curve moves a blurred edge's steepest point toward its darker side: the
//!    points against white squares lie a fraction of a pixel from those against black ones. An
//!    edge's line therefore has one direction and one offset per kind of background. It is the
//!    consensus line (the direction through two points of a kind that most points lie within
//!    `TOLERANCE_PX` of), refitted by least squares on those points, so a stretch bent by a
//!    pattern corner is left out instead of tilting the line. The innermost such line counts.
//! 4. A vertebra is read when both edges hold over `MIN_EDGE_SHARE` of its pixels, each within
//!    `OFFSET_TOLERANCE_MM` of the radius from the predicted axis, d ± `DIAMETER_TOLERANCE`
//!    apart and parallel within 3σ + `PARALLEL_FLOOR_DEG`; or from one edge alone that holds
//!    over `SINGLE_EDGE_SHARE` (the other beside a parallel pattern edge, or hidden).
//! 5. θ is the angle between the two vertebrae's axis directions. Straight lines in the marker
//!    plane map to straight lines on the pattern plane, and a pattern-plane direction is a true
//!    direction in every plane parallel to it (central projection between parallel planes is a
//!    similarity), so the edges' height does not matter.
//!
//! σ comes from the line fits' residuals, their correlation along the edge (the image's blur)
//! counted by the variance inflation (1 + ρ) / (1 − ρ) of their lag-one correlation ρ, at least
//! `MIN_INFLATION`, plus half the two edges' disagreement in quadrature.
//!
//! # What it assumes, and when it gives no reading
//! The vertebrae are straight cylinders of rig.toml's diameter whose outline differs from the
//! background by at least `MIN_STEP_LEVELS` over most of their length; the marker is centred on
//! its joint. A diameter that is not the module's, a vertebra hidden (a clamp over the base) or
//! outside the frame, a blurred or low-contrast outline (the hard synthetic preset): no reading,
//! and the joint keeps the marker's. [`super::frame`] compares the two readings and flags a
//! joint where they disagree.
//!
//! # Conventions
//! Board millimetres on the marker plane as in [`super::board`]; directions along the joint's
//! arc coordinate (increasing `s`); angles in degrees, signed counter-clockwise in the board
//! frame (x, y). Written by hand: no library reads a known straight outline from a predicted
//! position.

use super::board::BoardMap;
use super::line_screen::LocalMap;
use crate::cv::imgproc::Frame;
use crate::fit::Circle;
use crate::numeric::stats::{from_total_key, total_key};
use nalgebra::{Point2, Vector2};

/// Margin at either end of a vertebra left out (mm): the tube overlaps the vertebra near the
/// joint, and the vertebra's end face is not an edge along its axis.
const END_MARGIN_MM: f64 = 0.4;
/// Fewest edge points on each edge, as a share of the stations along the vertebra.
const MIN_EDGE_SHARE: f64 = 0.35;
/// A vertebra read from one edge only (the other hidden or beside a pattern edge) needs that
/// edge along this share of its pixels.
const SINGLE_EDGE_SHARE: f64 = 0.6;
/// Two edges may differ in direction by 3σ and this (deg).
const PARALLEL_FLOOR_DEG: f64 = 0.3;
/// One edge's offset from the predicted axis may differ from the radius by this (mm).
const OFFSET_TOLERANCE_MM: f64 = 0.12;
/// The two edges' separation may differ from the vertebra diameter by this share.
const DIAMETER_TOLERANCE: f64 = 0.2;
/// Profile: from this share of the radius inside the edge …
const INNER_SHARE: f64 = 0.4;
/// … to this share of the radius beyond it.
const OUTER_SHARE: f64 = 0.6;
/// Smallest luma step over the derivative's baseline counted as an edge (levels of 255).
const MIN_STEP_LEVELS: f64 = 12.0;
/// A step counts as the edge when it reaches this share of the profile's strongest step.
const FIRST_STEP_SHARE: f64 = 0.12;
/// Edge points within this distance of the consensus line count for it (px).
const TOLERANCE_PX: f64 = 0.35;
/// No other step within this distance beyond the edge (px) …
const GUARD_PX: f64 = 5.0;
/// … of this share of the edge's own step.
const GUARD_SHARE: f64 = 0.5;
/// A step above the limit over more pixels than this is two steps merged.
const MAX_RUN_PX: usize = 6;
/// Systematic shift of an edge's two ends against each other (px) that no residual shows: what
/// is left of the tone curve's and the pattern's pull after the per-kind offsets and the guard.
/// Each edge's direction carries it over the edge's span.
const EDGE_TILT_PX: f64 = 0.1;
/// Smallest variance inflation for the edge points' correlation: a one-pixel blur makes every
/// point share its neighbours' noise, seen or not in a short run of residuals.
const MIN_INFLATION: f64 = 2.0;

/// The bend angle read from the two vertebrae's outlines.
#[derive(Debug, Clone, Copy)]
pub struct VertebraeReading {
    /// Angle from the proximal (low-`s`) vertebra's axis to the distal one's (deg), positive
    /// when it turns the way the marker's arc turns over the joint (negative: the vertebrae
    /// turn a nearly straight joint the other way).
    pub bend_deg: f64,
    /// Its standard uncertainty (deg).
    pub sigma_deg: f64,
}

/// One vertebra's axis direction (rad, board frame) and its σ.
#[derive(Debug, Clone, Copy)]
struct Axis {
    angle_rad: f64,
    sigma_rad: f64,
}

/// Where to read vertebrae: the frame, its pattern mapping and the module's vertebrae.
pub struct Vertebrae<'a> {
    /// The pattern's mapping between pixels and board mm.
    pub board: &'a BoardMap,
    /// The frame.
    pub frame: &'a Frame,
    /// Height of the module's plane above the pattern (mm; rig.toml's marker height).
    pub height_mm: f64,
    /// Vertebra diameter (mm, rig.toml `[module]`).
    pub diameter_mm: f64,
    /// Vertebra length along the axis (mm, rig.toml `[module]`).
    pub length_mm: f64,
    /// The pattern's square size (mm): its lines lie at multiples of it in the board frame.
    pub square_mm: f64,
}

/// Reads a joint's bend from its two vertebrae: `circle` is the marker's fitted arc (mm),
/// `s_mid_mm` the joint's middle along it and `length_mm` the joint's length. `Err` says why
/// there is no reading.
pub fn vertebrae_bend(
    v: &Vertebrae,
    read: &mut VertebraeRead,
    circle: &Circle,
    s_mid_mm: f64,
    length_mm: f64,
) -> Result<VertebraeReading, String> {
    let look = Look {
        board: v.board,
        image: Luma::new(v.frame),
        height_mm: v.height_mm,
        radius_mm: v.diameter_mm / 2.0,
        length_mm: v.length_mm,
        square_mm: v.square_mm,
        scratch: Default::default(),
    };
    let (p0, t0) = circle.point_and_tangent_at(s_mid_mm - length_mm / 2.0);
    let (p1, t1) = circle.point_and_tangent_at(s_mid_mm + length_mm / 2.0);
    // The proximal vertebra runs from the joint's low end backwards, the distal one forwards.
    let a = read
        .axis(&look, p0, -t0)
        .map_err(|e| format!("proximal vertebra: {e}"))?;
    let b = read
        .axis(&look, p1, t1)
        .map_err(|e| format!("distal vertebra: {e}"))?;
    // `a` points away from the joint (backwards): turn it to the joint's direction.
    let a_fwd = a.angle_rad + std::f64::consts::PI;
    let d = wrap(b.angle_rad - a_fwd);
    // The marker's turn over the joint, to give both readings one sign.
    let turn = if t0.x * t1.y - t0.y * t1.x < 0.0 {
        -1.0
    } else {
        1.0
    };
    Ok(VertebraeReading {
        bend_deg: turn * d.to_degrees(),
        sigma_deg: (a.sigma_rad.powi(2) + b.sigma_rad.powi(2))
            .sqrt()
            .to_degrees(),
    })
}

/// The vertebrae read in one frame so far: the vertebra between two joints is read once, for
/// the first of them, and its axis reused (turned round) for the second.
#[derive(Default)]
pub struct VertebraeRead {
    /// Per vertebra read: its predicted middle (mm), the direction it was read along and the
    /// result.
    read: Vec<(Point2<f64>, Vector2<f64>, AxisRead)>,
}

/// A vertebra's axis, or why it could not be read.
type AxisRead = Result<Axis, String>;

/// Two predicted vertebrae whose middles lie within this (mm), along one line, are one.
const SAME_VERTEBRA_MM: f64 = 0.5;

impl VertebraeRead {
    /// The axis of the vertebra starting at `start` along `dir`, read or reused.
    fn axis(&mut self, look: &Look, start: Point2<f64>, dir: Vector2<f64>) -> Result<Axis, String> {
        let middle = start + dir * (look.length_mm / 2.0);
        let known = self
            .read
            .iter()
            .find(|(m, d, _)| (m - middle).norm() <= SAME_VERTEBRA_MM && d.dot(&dir).abs() >= 0.9);
        if let Some((_, d, result)) = known {
            let turn = if d.dot(&dir) < 0.0 {
                std::f64::consts::PI
            } else {
                0.0
            };
            return result.clone().map(|a| Axis {
                angle_rad: wrap(a.angle_rad + turn),
                sigma_rad: a.sigma_rad,
            });
        }
        let result = look.axis(start, dir);
        self.read.push((middle, dir, result.clone()));
        result
    }
}

/// An angle wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI {
        r - t
    } else {
        r
    }
}

/// The frame's luma (BT.601 weights, levels 0–255), read pixel by pixel.
struct Luma<'a> {
    w: usize,
    h: usize,
    bgr: &'a [u8],
}

impl<'a> Luma<'a> {
    fn new(frame: &'a Frame) -> Luma<'a> {
        Luma {
            w: frame.width() as usize,
            h: frame.height() as usize,
            bgr: frame.bgr(),
        }
    }

    /// The luma of pixel (x, y); `None` off the frame.
    fn at(&self, x: i64, y: i64) -> Option<f64> {
        if x < 0 || y < 0 || x >= self.w as i64 || y >= self.h as i64 {
            return None;
        }
        let i = 3 * (y as usize * self.w + x as usize);
        let p = self.bgr.get(i..i + 3)?;
        Some(0.114 * p[0] as f64 + 0.587 * p[1] as f64 + 0.299 * p[2] as f64)
    }
}

struct Look<'a> {
    board: &'a BoardMap,
    image: Luma<'a>,
    height_mm: f64,
    radius_mm: f64,
    length_mm: f64,
    square_mm: f64,
    /// A column's pixels and steps, kept from column to column.
    scratch: std::cell::RefCell<(Vec<f64>, Vec<f64>)>,
}

impl Look<'_> {
    /// The axis direction of the vertebra starting at `start` (mm) along unit `dir`.
    fn axis(&self, start: Point2<f64>, dir: Vector2<f64>) -> Result<Axis, String> {
        let step_mm = 1.0 / self.board.px_per_mm;
        let usable = self.length_mm - 2.0 * END_MARGIN_MM;
        if usable < 10.0 * step_mm {
            return Err("too short to read at this scale".into());
        }
        let left = Vector2::new(-dir.y, dir.x);
        let mut edges = Vec::new();
        let mut why = Vec::new();
        for side in [1.0, -1.0] {
            match self.edge(start, dir, left * side) {
                Ok(line) => edges.push(line),
                Err(e) => why.push(e),
            }
        }
        let angle = |l: &Line| l.dir.y.atan2(l.dir.x);
        match edges[..] {
            [] => Err(why.join("; ")),
            // One edge: its direction is the axis', when it holds along most of the vertebra.
            [ref e] if e.used as f64 >= SINGLE_EDGE_SHARE * e.stations as f64 => Ok(Axis {
                angle_rad: angle(e),
                sigma_rad: e.sigma_rad,
            }),
            [ref e] => Err(format!(
                "{}; the other edge was found along {} of {} pixels only (one edge alone needs {:.0} %)",
                why.join("; "),
                e.used,
                e.stations,
                100.0 * SINGLE_EDGE_SHARE
            )),
            [ref e0, ref e1, ..] => {
                let sep = (e1.point - e0.point).dot(&Vector2::new(-e0.dir.y, e0.dir.x)).abs();
                let d = 2.0 * self.radius_mm;
                if (sep - d).abs() > DIAMETER_TOLERANCE * d {
                    return Err(format!(
                        "its edges lie {sep:.2} mm apart, not the vertebra's diameter {d:.2} mm"
                    ));
                }
                let (a0, a1) = (angle(e0), angle(e1));
                let diff = wrap(a1 - a0);
                let both = (e0.sigma_rad.powi(2) + e1.sigma_rad.powi(2)).sqrt();
                if diff.abs() > 3.0 * both + PARALLEL_FLOOR_DEG.to_radians() {
                    return Err(format!(
                        "its edges are not parallel ({:.2}° apart)",
                        diff.to_degrees()
                    ));
                }
                Ok(Axis {
                    angle_rad: a0 + diff / 2.0,
                    sigma_rad: (0.25 * both * both + 0.25 * diff * diff).sqrt(),
                })
            }
        }
    }

    /// One edge of the vertebra starting at `start` along `dir`, on the side `out`: its
    /// consensus line, which must hold over `MIN_EDGE_SHARE` of the vertebra and lie within
    /// `OFFSET_TOLERANCE_MM` of the vertebra's radius from the predicted axis.
    fn edge(
        &self,
        start: Point2<f64>,
        dir: Vector2<f64>,
        out: Vector2<f64>,
    ) -> Result<Line, String> {
        let step_mm = 1.0 / self.board.px_per_mm;
        let (pts, n) = self.edge_points(start, dir, out);
        let need = ((MIN_EDGE_SHARE * n as f64).ceil() as usize).max(5);
        let pts = innermost_cluster(&pts, start, out, 2.0 * step_mm, need);
        let line = fit_line(&pts, dir, TOLERANCE_PX / self.board.px_per_mm)
            .filter(|l| l.used >= need)
            .ok_or_else(|| {
                format!("its outline was not found along {need} of {n} pixels of an edge")
            })?;
        let mut line = line;
        line.stations = n;
        line.sigma_rad = line
            .sigma_rad
            .hypot(EDGE_TILT_PX / self.board.px_per_mm / line.span_mm.max(step_mm));
        let offset = (line.point - start).dot(&out);
        if (offset - self.radius_mm).abs() > OFFSET_TOLERANCE_MM {
            return Err(format!(
                "an edge lies {offset:.2} mm from the axis, not at the radius {:.2} mm",
                self.radius_mm
            ));
        }
        Ok(line)
    }

    /// Points of the edge at `start + out·r` along `dir` (mm), one per pixel column (rows when
    /// the edge is nearer vertical), and the number of columns looked at. In each column the
    /// edge is the first strong luma step going outward; its position is the area under the
    /// step (the pixels' inside fractions summed between the inside and the outside level),
    /// which, unlike a derivative's peak, does not lock onto the pixel grid.
    fn edge_points(
        &self,
        start: Point2<f64>,
        dir: Vector2<f64>,
        out: Vector2<f64>,
    ) -> (Vec<EdgePoint>, usize) {
        let (r, h) = (self.radius_mm, self.height_mm);
        let px = |q: Point2<f64>| self.board.plane_to_pixel(q, h);
        let edge_at = |u: f64| start + dir * u + out * r;
        let (Some(p0), Some(p1)) = (
            px(edge_at(END_MARGIN_MM)),
            px(edge_at(self.length_mm - END_MARGIN_MM)),
        ) else {
            return (Vec::new(), 0);
        };
        let mid = edge_at(self.length_mm / 2.0);
        let (Some(m0), Some(m1)) = (px(mid), px(mid + out * 0.1)) else {
            return (Vec::new(), 0);
        };
        let out_px = (m1 - m0).normalize();
        // The pattern plane seen through the pixels near the edge, linearised at its middle: a
        // pixel or so off at its ends, plenty for the guard against pattern lines.
        let Some(seen) = LocalMap::at(self.board, m0, 0.0) else {
            return (Vec::new(), 0);
        };
        let Some(to_mm) = LineMap::new(self.board, p0, p1, h) else {
            return (Vec::new(), 0);
        };
        let d = p1 - p0;
        // Scan along y in columns for an edge nearer horizontal, along x in rows otherwise.
        let columns = d.x.abs() >= d.y.abs();
        let (a0, a1, along) = if columns {
            (p0.x, p1.x, d.y / d.x)
        } else {
            (p0.y, p1.y, d.x / d.y)
        };
        let scan_sign = if columns { out_px.y } else { out_px.x };
        let cos = scan_sign.abs().max(0.3);
        let ppmm = self.board.px_per_mm;
        let inner = INNER_SHARE * r * ppmm / cos;
        let outer = OUTER_SHARE * r * ppmm / cos;
        let (lo, hi) = (a0.min(a1).ceil() as i64, a0.max(a1).floor() as i64);
        let mut pts = Vec::with_capacity((hi - lo + 1).max(0) as usize);
        for a in lo..=hi {
            let pred = if columns { p0.y } else { p0.x } + (a as f64 - a0) * along;
            let Some((pos, brighter_outside)) =
                self.column_edge(a, columns, pred, scan_sign.signum(), inner, outer)
            else {
                continue;
            };
            let e = if columns {
                Point2::new(a as f64, pos)
            } else {
                Point2::new(pos, a as f64)
            };
            if self.near_pattern_line(seen.apply(e), out) {
                continue;
            }
            let t = (a as f64 - a0) / (a1 - a0);
            pts.push(EdgePoint {
                mm: to_mm.apply(t, e),
                brighter_outside,
            });
        }
        (pts, (hi - lo + 1).max(0) as usize)
    }

    /// True when a line of the pattern runs within `GUARD_PX` of the pattern point `q` (mm,
    /// seen through an edge pixel) along the edge's normal `out` (board frame), at less than 60°
    /// to the edge: the pattern's own step there shares the blur of the vertebra's and drags
    /// it. Lines crossing the edge steeply only touch a pixel or two, which the consensus line
    /// leaves out.
    fn near_pattern_line(&self, q: Point2<f64>, out: Vector2<f64>) -> bool {
        let s = self.square_mm;
        let reach_mm = GUARD_PX / self.board.px_per_mm;
        // Lines y = k·s are met along `out` after (k·s − q.y) / out.y, lines x = k·s likewise.
        [(q.y, out.y), (q.x, out.x)].iter().any(|&(c, n)| {
            if n.abs() < 0.5 {
                return false;
            }
            let below = (c / s).floor() * s;
            [below, below + s]
                .iter()
                .any(|line| ((line - c) / n).abs() < reach_mm)
        })
    }

    /// The edge in pixel column (or row) `a`: scanning from `pred − sign·inner` to
    /// `pred + sign·outer` (px), the first strong step, its position by area and whether the
    /// outside is brighter.
    fn column_edge(
        &self,
        a: i64,
        columns: bool,
        pred: f64,
        sign: f64,
        inner: f64,
        outer: f64,
    ) -> Option<(f64, bool)> {
        let from = (pred - sign * inner).round() as i64;
        let m = (inner + outer).round() as i64 + 1;
        let at = |i: i64| -> Option<f64> {
            let b = from + sign as i64 * i;
            let (x, y) = if columns { (a, b) } else { (b, a) };
            self.image.at(x, y)
        };
        let mut scratch = self.scratch.borrow_mut();
        let (v, der) = &mut *scratch;
        v.clear();
        for i in 0..m {
            v.push(at(i)?);
        }
        let m = v.len();
        if m < 12 {
            return None;
        }
        // Steps over two pixels, index i = between pixels i − 1 and i + 1.
        der.clear();
        der.extend((0..m).map(|i| {
            if i == 0 || i + 1 == m {
                0.0
            } else {
                (v[i + 1] - v[i - 1]).abs()
            }
        }));
        let strongest = der.iter().cloned().fold(0.0, f64::max);
        let limit = (FIRST_STEP_SHARE * strongest).max(MIN_STEP_LEVELS);
        let first = (5..m - 5).find(|&i| der[i] >= limit)?;
        let (mut j, mut i) = (first, first);
        while i + 1 < m - 5 && der[i + 1] >= limit {
            i += 1;
            if der[i] > der[j] {
                j = i;
            }
        }
        // One blurred step stays above the limit over a few pixels; a longer run is two steps
        // merged (a pattern edge just beyond).
        if i - first > MAX_RUN_PX {
            return None;
        }
        // No other step soon beyond: a pattern edge there would share the blur.
        let guard = GUARD_PX.round() as usize;
        if (i + 1..(j + guard).min(m)).any(|q| der[q] >= GUARD_SHARE * der[j]) {
            return None;
        }
        if j < 5 || j + 5 > m {
            return None;
        }
        // Inside level: a line through pixels j−5 … j−3, extrapolated; outside: j+3 … j+4.
        let inside: f64 = (v[j - 5] + v[j - 4] + v[j - 3]) / 3.0;
        let slope = (v[j - 3] - v[j - 5]) / 2.0;
        let b = (v[j + 3] + v[j + 4]) / 2.0;
        // Levels at the step: the inside one carried on to the edge.
        let a_lvl = |k: usize| inside + slope * (k as f64 - (j as f64 - 4.0));
        if (a_lvl(j) - b).abs() < MIN_STEP_LEVELS {
            return None;
        }
        // Inside fraction of pixels j−2 … j+2; the band starts at pixel j−2's inner side.
        let frac: f64 = (j - 2..=j + 2).map(|k| (v[k] - b) / (a_lvl(k) - b)).sum();
        let pos_idx = (j as f64 - 2.0) - 0.5 + frac;
        Some((from as f64 + sign * pos_idx, b > a_lvl(j)))
    }
}

/// The edge points that lie on the innermost line parallel to the predicted axis (offsets along
/// `out` from the axis through `start`, within `half_mm` of each other) and hold at least
/// `need` points: a pattern edge beyond a faint stretch of the vertebra's outline lies farther
/// out, never inside (the vertebra hides the pattern).
fn innermost_cluster(
    pts: &[EdgePoint],
    start: Point2<f64>,
    out: Vector2<f64>,
    half_mm: f64,
    need: usize,
) -> Vec<EdgePoint> {
    let mut off: Vec<(f64, EdgePoint)> =
        pts.iter().map(|p| ((p.mm - start).dot(&out), *p)).collect();
    off.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut j = 0;
    for i in 0..off.len() {
        while off[j].0 < off[i].0 - 2.0 * half_mm {
            j += 1;
        }
        // Window (off[i] − 2h, off[i]]: when it first holds `need`, its centre is the line.
        if i + 1 - j >= need {
            let centre = 0.5 * (off[j].0 + off[i].0);
            return off
                .iter()
                .filter(|(o, _)| (o - centre).abs() <= 1.5 * half_mm)
                .map(|(_, p)| *p)
                .collect();
        }
    }
    Vec::new()
}

/// Pixels near the straight pixel segment p0 → p1 → mm on the plane `height_mm` up, without
/// undistorting every pixel: the segment's points by a quadratic through the exact mappings of
/// its ends and middle (the lens bends it only smoothly: the error is of third order, well
/// below 0.001 px over a vertebra), a point off it by the Jacobian interpolated between the
/// ends' (a few pixels off, its change along the segment matters less still).
struct LineMap {
    p0: Point2<f64>,
    p1: Point2<f64>,
    q: [Point2<f64>; 3],
    ends: [LocalMap; 2],
}

impl LineMap {
    fn new(board: &BoardMap, p0: Point2<f64>, p1: Point2<f64>, h: f64) -> Option<LineMap> {
        let mid = Point2::from((p0.coords + p1.coords) / 2.0);
        Some(LineMap {
            p0,
            p1,
            q: [
                board.pixel_to_plane_mm(p0, h)?,
                board.pixel_to_plane_mm(mid, h)?,
                board.pixel_to_plane_mm(p1, h)?,
            ],
            ends: [LocalMap::at(board, p0, h)?, LocalMap::at(board, p1, h)?],
        })
    }

    /// Pixel `e`, whose foot on the segment lies at fraction `t` from p0 to p1 (its column's).
    fn apply(&self, t: f64, e: Point2<f64>) -> Point2<f64> {
        // Lagrange weights for nodes 0, ½, 1.
        let w = [
            2.0 * (t - 0.5) * (t - 1.0),
            -4.0 * t * (t - 1.0),
            2.0 * t * (t - 0.5),
        ];
        let on = Point2::from(
            self.q[0].coords * w[0] + self.q[1].coords * w[1] + self.q[2].coords * w[2],
        );
        let foot = self.p0 + (self.p1 - self.p0) * t;
        let jac = self.ends[0].per_px * (1.0 - t) + self.ends[1].per_px * t;
        on + jac * (e - foot)
    }
}

/// A point of a vertebra's edge and which way its luma steps.
#[derive(Debug, Clone, Copy)]
struct EdgePoint {
    mm: Point2<f64>,
    /// The background beyond the edge is brighter than the vertebra (a white square) rather
    /// than darker. A camera's tone curve moves a blurred edge's steepest point toward its
    /// darker side, so the two kinds lie on two parallel lines a fraction of a pixel apart:
    /// each kind gets its own offset, the direction is common.
    brighter_outside: bool,
}

/// A robust straight line through edge points.
struct Line {
    /// Pixels along the edge looked at (set by the caller).
    stations: usize,
    /// Extent of the fitted points along the line (mm).
    span_mm: f64,
    /// The largest distance of a fitted point from its kind's line (mm).
    max_residual_mm: f64,
    point: Point2<f64>,
    dir: Vector2<f64>,
    sigma_rad: f64,
    used: usize,
}

/// The line through most of `pts` (direction near `dir`, one offset per kind of point): every
/// direction through two points of one kind a third, a half or two thirds of the edge apart is
/// tried, each
/// kind's offset is its points' median, and the direction with the most points within `tol_mm`
/// wins; then a least-squares fit of those points. A stretch where a pattern corner or the
/// tube's end bends the found edge is left out instead of tilting the line. When every point
/// lies within `tol_mm` of the least-squares line through all, that line is the answer.
fn fit_line(pts: &[EdgePoint], dir: Vector2<f64>, tol_mm: f64) -> Option<Line> {
    let n = pts.len();
    if n < 5 {
        return None;
    }
    // Every point already within the tolerance of the least-squares line: that is the line.
    let all = ls_line(pts, dir)?;
    if all.max_residual_mm <= tol_mm {
        return Some(all);
    }
    let gap = n / 3;
    let mut best: (usize, Vector2<f64>) = (0, dir);
    let mut kinds = Kinds::default();
    // Partners a third, a half and two thirds of the edge on.
    for a in 0..n {
        for b in [a + gap.max(1), a + n / 2, a + 2 * gap] {
            if b >= n || pts[a].brighter_outside != pts[b].brighter_outside {
                continue;
            }
            let d = pts[b].mm - pts[a].mm;
            if d.norm() == 0.0 {
                continue;
            }
            let t = d.normalize();
            let count = kinds.inliers(pts, t, tol_mm).count();
            if count > best.0 {
                best = (count, t);
            }
        }
    }
    let keep: Vec<EdgePoint> = kinds.inliers(pts, best.1, tol_mm).map(|k| pts[k]).collect();
    ls_line(&keep, dir)
}

/// The residuals from a direction's lines and each kind's median, in buffers kept across the
/// consensus search's many candidate directions.
#[derive(Default)]
struct Kinds {
    res: Vec<f64>,
    /// One kind's residuals as [`total_key`]s.
    scratch: Vec<i64>,
}

impl Kinds {
    /// Indices of the points within `tol` of the line of direction `t` through their kind's
    /// median offset.
    fn inliers<'a>(
        &'a mut self,
        pts: &'a [EdgePoint],
        t: Vector2<f64>,
        tol: f64,
    ) -> impl Iterator<Item = usize> + 'a {
        let normal = Vector2::new(-t.y, t.x);
        self.res.clear();
        self.res
            .extend(pts.iter().map(|p| p.mm.coords.dot(&normal)));
        // Selected on the residuals' total-order keys: the element `total_cmp` would give.
        let mut median = |bright: bool| {
            self.scratch.clear();
            self.scratch.extend(
                pts.iter()
                    .zip(&self.res)
                    .filter(|(p, _)| p.brighter_outside == bright)
                    .map(|(_, r)| total_key(*r)),
            );
            let k = self.scratch.len() / 2;
            if self.scratch.is_empty() {
                0.0
            } else {
                from_total_key(*self.scratch.select_nth_unstable(k).1)
            }
        };
        let (mb, md) = (median(true), median(false));
        let res = &self.res;
        (0..pts.len()).filter(move |&k| {
            let m = if pts[k].brighter_outside { mb } else { md };
            (res[k] - m).abs() <= tol
        })
    }
}

/// Total least squares: one direction (oriented like `dir`) for both kinds of point, each kind
/// through its own centroid.
fn ls_line(pts: &[EdgePoint], dir: Vector2<f64>) -> Option<Line> {
    if pts.len() < 5 {
        return None;
    }
    let centroid = |bright: bool| {
        let (sum, n) = pts
            .iter()
            .filter(|p| p.brighter_outside == bright)
            .fold((Vector2::zeros(), 0usize), |(s, n), p| {
                (s + p.mm.coords, n + 1)
            });
        (n > 0).then(|| Point2::from(sum / n as f64))
    };
    let (cb, cd) = (centroid(true), centroid(false));
    let at = |p: &EdgePoint| {
        if p.brighter_outside {
            cb.unwrap()
        } else {
            cd.unwrap()
        }
    };
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let d = p.mm - at(p);
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let mut t = Vector2::new(theta.cos(), theta.sin());
    if t.dot(&dir) < 0.0 {
        t = -t;
    }
    let normal = Vector2::new(-t.y, t.x);
    let (mut ss, mut su) = (0.0, 0.0);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut worst: f64 = 0.0;
    for p in pts {
        let d = p.mm - at(p);
        worst = worst.max(d.dot(&normal).abs());
        ss += d.dot(&normal).powi(2);
        su += d.dot(&t).powi(2);
        let u = p.mm.coords.dot(&t);
        lo = lo.min(u);
        hi = hi.max(u);
    }
    let groups = cb.is_some() as usize + cd.is_some() as usize;
    let n = pts.len() as f64;
    let resid_var = ss / (n - 1.0 - groups as f64).max(1.0);
    // Neighbouring points share the image's blur: their residuals are correlated, and the
    // slope's variance grows by (1 + ρ) / (1 − ρ) for a lag-one correlation ρ (AR(1)).
    let mut along: Vec<(f64, f64)> = pts
        .iter()
        .map(|p| {
            let d = p.mm - at(p);
            ((p.mm.coords).dot(&t), d.dot(&normal))
        })
        .collect();
    along.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (num, den) = along.windows(2).fold((0.0, 0.0), |(nu, de), w| {
        (nu + w[0].1 * w[1].1, de + w[0].1 * w[0].1)
    });
    let rho = if den > 0.0 {
        (num / den).clamp(0.0, 0.9)
    } else {
        0.0
    };
    let inflation = ((1.0 + rho) / (1.0 - rho)).max(MIN_INFLATION);
    let sigma = (inflation * resid_var / su).sqrt();
    // Both kinds' centroids, for the edge's position: their mean.
    let mid = match (cb, cd) {
        (Some(a), Some(b)) => Point2::from((a.coords + b.coords) / 2.0),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => return None,
    };
    Some(Line {
        stations: 0,
        span_mm: hi - lo,
        max_residual_mm: worst,
        point: mid,
        dir: t,
        sigma_rad: sigma,
        used: pts.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points along a line at `angle_rad`: the white-background kind 0.03 mm farther out than
    /// the black kind (a tone curve's shift), alternating in 2 mm stretches as a checkerboard
    /// does, with every fifth point of one stretch pulled 0.2 mm out (a pattern corner).
    fn edge(angle_rad: f64) -> Vec<EdgePoint> {
        let t = Vector2::new(angle_rad.cos(), angle_rad.sin());
        let n = Vector2::new(-t.y, t.x);
        (0..80)
            .map(|i| {
                let u = i as f64 * 0.055;
                let bright = (u / 2.0).floor() as i64 % 2 == 0;
                let mut off = if bright { 0.03 } else { 0.0 };
                if (20..40).contains(&i) && i % 5 == 0 {
                    off += 0.2;
                }
                // A deterministic ±0.002 mm wiggle, so the residuals are not zero.
                off += 0.002 * ((i * 7919) % 13) as f64 / 13.0 - 0.001;
                EdgePoint {
                    mm: Point2::new(1.0, 2.0) + t * u + n * off,
                    brighter_outside: bright,
                }
            })
            .collect()
    }

    #[test]
    fn the_edge_line_has_one_direction_and_an_offset_per_kind() {
        for angle_deg in [0.0, 3.7, 41.0, 97.3] {
            let a = f64::to_radians(angle_deg);
            let pts = edge(a);
            let line = fit_line(&pts, Vector2::new(a.cos(), a.sin()), 0.35 / 18.0).unwrap();
            let got = line.dir.y.atan2(line.dir.x);
            // The wiggle alone moves the direction by < 0.005°; the 0.03 mm offsets between
            // kinds, fitted as one line, tilt it by ≈ 0.1°, the pulled points by more.
            assert!(
                wrap(got - a).abs().to_degrees() < 0.01,
                "{angle_deg}°: fitted {}°",
                got.to_degrees()
            );
            assert_eq!(line.used, 76, "the four pulled points left out");
            assert!(
                line.sigma_rad.to_degrees() < 0.01,
                "{}",
                line.sigma_rad.to_degrees()
            );
        }
    }

    #[test]
    fn an_angle_wraps_into_the_half_open_circle() {
        let pi = std::f64::consts::PI;
        assert!((wrap(3.0 * pi / 2.0) + pi / 2.0).abs() < 1e-12);
        assert!((wrap(-3.0 * pi / 2.0) - pi / 2.0).abs() < 1e-12);
        assert!((wrap(pi) - pi).abs() < 1e-12);
        assert!(wrap(0.25).eq(&0.25));
    }
}
