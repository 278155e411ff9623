//! Colour balance, per-colour segmentation and the marker's centre line, in pixels.
//!
//! # Method
//! 1. **Balance**: per-channel gains that map the median of the pattern's white squares to
//!    a neutral [`WHITE_TARGET`] (white balance and exposure at once).
//! 2. **Coarse search**: every [`COARSE_STRIDE`]-th pixel of the frame is classified; the
//!    connected clusters of hits of one colour give the marker's region of interest.
//! 3. **Ink**: in the region (lightly smoothed), the strict mask (hue in the colour's range,
//!    saturation and value above its minima) finds the band; each pixel's ink fraction is then
//!    its luma between the tube's luma beside the band and the band core's — linear in the
//!    pixel values, so weighted centroids are sub-pixel, and from the one plane JPEG keeps at
//!    full resolution (an ink with little luma contrast, yellow, uses its colour's projection
//!    on the RGB line from tube to core instead).
//! 4. **Centre line**: a first pass slices the strict-mask pixels across their principal axis
//!    and fits a circle (Hyper) to the slice centroids; then, at every pixel of arc length along
//!    that circle, the ink fraction is sampled bilinearly along the normal and its centroid is a
//!    centre-line point; a second profile pass uses the circle fitted to the first pass's
//!    points. Partial stations at the marker's ends are dropped.

use crate::dataset::HueRange;
use crate::fit::{hyper, Circle};
use crate::numeric::stats::{from_total_key, total_key};
use nalgebra::{Point2, Vector2};

/// Balanced white is mapped to this 8-bit level in every channel.
pub const WHITE_TARGET: f32 = 235.0;
/// Pixel stride of the coarse search; the marker band must be wider than this (≥ 0.25 mm at
/// 18 px/mm is 4.5 px).
pub const COARSE_STRIDE: usize = 4;
/// Largest gain a channel may get (a channel darker than 1/8 of white is noise).
const MAX_GAIN: f32 = 8.0;
/// Looser saturation for the ink weight near a strict band (edge pixels are part ink).
const LOOSE_SATURATION: f32 = 0.10;

/// A colour's saturation and value limits as `max − min ≥ s·max` and `max ≥ v·255` (balanced
/// 8-bit channels), relaxed by 1e-5 so that [`passes_relaxed`], without a division, passes
/// every pixel the exact HSV test passes (a superset: the exact test decides the rest).
#[inline]
fn relaxed_limits(c: &HueRange) -> (f32, f32) {
    (
        c.min_saturation as f32 * (1.0 - 1e-5),
        c.min_value as f32 * 255.0 * (1.0 - 1e-5),
    )
}

/// The largest balanced channel and the chroma (largest − smallest).
#[inline]
fn max_chroma(rr: f32, gg: f32, bb: f32) -> (f32, f32) {
    let max = rr.max(gg).max(bb);
    (max, max - rr.min(gg).min(bb))
}

/// [`max_chroma`] for values that are never NaN (the balanced table's), by plain comparisons:
/// the same result without `f32::max`'s NaN handling.
#[inline]
fn max_chroma_finite(rr: f32, gg: f32, bb: f32) -> (f32, f32) {
    let big = |a: f32, b: f32| if a >= b { a } else { b };
    let small = |a: f32, b: f32| if a <= b { a } else { b };
    let max = big(big(rr, gg), bb);
    (max, max - small(small(rr, gg), bb))
}

/// Whether a pixel of `(max, chroma)` ([`max_chroma`]) passes the relaxed limits
/// ([`relaxed_limits`]).
#[inline]
fn passes_relaxed((saturation, value): (f32, f32), (max, chroma): (f32, f32)) -> bool {
    (chroma >= saturation * max) & (max >= value)
}

/// Classifies balanced pixels by colour.
#[derive(Debug, Clone)]
pub struct Classifier {
    /// One hue range per marker colour, in rig order.
    pub ranges: Vec<HueRange>,
    /// Gains for (B, G, R).
    pub gains: [f32; 3],
}

/// Hue (deg), saturation, value (0…1) and chroma (0…1) of balanced BGR bytes.
#[inline]
fn hsv(gains: &[f32; 3], b: u8, g: u8, r: u8) -> (f32, f32, f32, f32) {
    let b = (b as f32 * gains[0]).min(255.0);
    let g = (g as f32 * gains[1]).min(255.0);
    let r = (r as f32 * gains[2]).min(255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let c = max - min;
    if c <= 0.0 {
        return (0.0, 0.0, max / 255.0, 0.0);
    }
    let h = if max == r {
        // (g − b)/c ∈ [−1, 1] here, so rem_euclid(6) is one conditional add (no fmod).
        let h = (g - b) / c;
        if h < 0.0 {
            h + 6.0
        } else {
            h
        }
    } else if max == g {
        (b - r) / c + 2.0
    } else {
        (r - g) / c + 4.0
    };
    (h * 60.0, c / max, max / 255.0, c / 255.0)
}

impl Classifier {
    /// Gains from the median white BGR of the pattern.
    pub fn new(ranges: Vec<HueRange>, white_bgr: [f64; 3]) -> Classifier {
        let g = |w: f64| {
            if w > 1.0 {
                (WHITE_TARGET / w as f32).min(MAX_GAIN)
            } else {
                1.0
            }
        };
        Classifier {
            ranges,
            gains: [g(white_bgr[0]), g(white_bgr[1]), g(white_bgr[2])],
        }
    }

    /// Index of the colour range a pixel strictly belongs to, if any.
    #[inline]
    pub fn strict(&self, b: u8, g: u8, r: u8) -> Option<usize> {
        // Saturation and value first: most pixels (pattern, tube, vertebrae) are grey and fail
        // every range without a hue (the coarse search runs this on every 4th pixel).
        let bb = (b as f32 * self.gains[0]).min(255.0);
        let gg = (g as f32 * self.gains[1]).min(255.0);
        let rr = (r as f32 * self.gains[2]).min(255.0);
        // Without the division, relaxed (the exact test below repeats the limits).
        let mc = max_chroma(rr, gg, bb);
        if !self
            .ranges
            .iter()
            .any(|c| passes_relaxed(relaxed_limits(c), mc))
        {
            return None;
        }
        let (h, s, v, _) = hsv(&self.gains, b, g, r);
        self.ranges.iter().position(|c| {
            s >= c.min_saturation as f32 && v >= c.min_value as f32 && c.contains_hue(h as f64)
        })
    }

    /// Ink weight (chroma, 0…1) of a pixel for colour `k` under the loose test, else 0.
    #[inline]
    pub fn ink(&self, k: usize, b: u8, g: u8, r: u8) -> f32 {
        let (h, s, v, c) = hsv(&self.gains, b, g, r);
        let range = &self.ranges[k];
        if s >= LOOSE_SATURATION
            && v >= 0.5 * range.min_value as f32
            && range.contains_hue(h as f64)
        {
            c
        } else {
            0.0
        }
    }
}

/// A rectangle (x, y, w, h) in pixels.
pub type Rect = (i32, i32, i32, i32);

/// Distance (px) of the neighbours that must share a strict pixel's colour for it to count as
/// the inside of a band of ink ([`interior`]): a marker band is ≥ 5 px wide at the bench's
/// scales (0.375 mm, a 0.5 mm marker 25 % thin, at 18 px/mm less blur), while the colour fringes
/// that demosaicing and lateral chromatic aberration put on every black/white edge of the
/// pattern are 1–3 px wide slivers.
pub const INTERIOR_PX: usize = 2;

/// True when the pixel at (x, y) of a `width × height` BGR buffer and its four neighbours
/// [`INTERIOR_PX`] away along both axes all strictly belong to colour `k`.
#[inline]
pub fn interior(
    cls: &Classifier,
    bgr: &[u8],
    width: usize,
    height: usize,
    x: usize,
    y: usize,
    k: usize,
) -> bool {
    interior_by(width, height, x, y, |i| {
        cls.strict(bgr[i * 3], bgr[i * 3 + 1], bgr[i * 3 + 2]) == Some(k)
    })
}

/// [`interior`] with `of_colour(i)` telling whether pixel `i` (row-major index) is of the
/// colour.
#[inline]
fn interior_by(
    width: usize,
    height: usize,
    x: usize,
    y: usize,
    of_colour: impl Fn(usize) -> bool,
) -> bool {
    let d = INTERIOR_PX;
    if x < d || y < d || x + d >= width || y + d >= height {
        return false;
    }
    [(x - d, y), (x + d, y), (x, y - d), (x, y + d), (x, y)]
        .iter()
        .all(|&(a, b)| of_colour(b * width + a))
}

/// Coarse search over BGR bytes: for each colour, the bounding box of its hit clusters (the
/// largest, and any other at least a third of it lying within `join_px[k]` of it — pieces of
/// a marker split by an occluder, not colour fringes elsewhere), grown by `margin` px. `None`
/// where a colour has fewer than `min_hits` hits. A hit is a grid point inside a band of its
/// colour ([`interior`]) that `on_pattern_edge` does not reject (a fringe on a visible edge of
/// the background pattern).
#[allow(clippy::too_many_arguments)]
pub fn coarse_regions(
    cls: &Classifier,
    bgr: &[u8],
    width: usize,
    height: usize,
    margin: i32,
    min_hits: usize,
    join_px: &[f64],
    on_pattern_edge: &dyn Fn(f64, f64) -> bool,
) -> Vec<Option<Rect>> {
    let gw = width.div_ceil(COARSE_STRIDE);
    let gh = height.div_ceil(COARSE_STRIDE);
    let n = cls.ranges.len();
    let (grid, hits) = coarse_grid(cls, bgr, width, height, on_pattern_edge);
    components(&grid, &hits, gw, gh, n)
        .into_iter()
        .enumerate()
        .map(|(k, cs)| {
            let join = join_px.get(k).copied().unwrap_or(f64::INFINITY) / COARSE_STRIDE as f64;
            marker_box(cs, join, min_hits, margin)
        })
        .collect()
}

/// The coarse grid (every [`COARSE_STRIDE`]-th pixel of a `width × height` BGR buffer): per
/// point, the colour of its hit, or `u8::MAX`; and the hits' grid indices, in increasing order.
fn coarse_grid(
    cls: &Classifier,
    bgr: &[u8],
    width: usize,
    height: usize,
    on_pattern_edge: &dyn Fn(f64, f64) -> bool,
) -> (Vec<u8>, Vec<usize>) {
    let gw = width.div_ceil(COARSE_STRIDE);
    let gh = height.div_ceil(COARSE_STRIDE);
    let mut grid = vec![u8::MAX; gw * gh];
    let mut hits = Vec::new();
    // `strict`'s saturation/value pre-test with the balanced byte values tabulated and
    // relaxed to a superset (see `limits`): grey pixels — nearly all of them — are rejected
    // here without the call (a branch that is almost never taken, so well predicted).
    let balanced: [[f32; 256]; 3] = std::array::from_fn(|c| {
        let g = cls.gains[c];
        std::array::from_fn(|x| (x as f32 * g).min(255.0))
    });
    // `strict` decides the candidates exactly.
    let limits: Vec<(f32, f32)> = cls.ranges.iter().map(relaxed_limits).collect();
    // One test for all colours: the smallest of their limits passes every pixel any of them
    // passes (still a superset of `strict`).
    let loosest = limits
        .iter()
        .fold((f32::INFINITY, f32::INFINITY), |l, &(ms, mv)| {
            (l.0.min(ms), l.1.min(mv))
        });
    let [t_b, t_g, t_r] = &balanced;
    // Per grid row: the balanced values gathered (table look-ups), then the test over whole
    // arrays (a loop the compiler vectorises), then the few candidates one by one.
    let (mut vb, mut vg, mut vr) = (vec![0f32; gw], vec![0f32; gw], vec![0f32; gw]);
    let mut pass = vec![false; gw];
    for gy in 0..gh {
        let y = gy * COARSE_STRIDE;
        let row = &bgr[y * width * 3..(y + 1) * width * 3];
        // Every grid point's pixel starts a chunk (a chunk holds at least that pixel).
        for (((p, b), g), r) in row
            .chunks(COARSE_STRIDE * 3)
            .zip(vb.iter_mut())
            .zip(vg.iter_mut())
            .zip(vr.iter_mut())
        {
            if let [pb, pg, pr, ..] = *p {
                (*b, *g, *r) = (t_b[pb as usize], t_g[pg as usize], t_r[pr as usize]);
            }
        }
        for (((ok, &b), &g), &r) in pass.iter_mut().zip(&vb).zip(&vg).zip(&vr) {
            *ok = passes_relaxed(loosest, max_chroma_finite(r, g, b));
        }
        // Most rows have none.
        if !pass.contains(&true) {
            continue;
        }
        for (gx, p) in row.chunks(COARSE_STRIDE * 3).enumerate() {
            if !pass[gx] {
                continue;
            }
            let x = gx * COARSE_STRIDE;
            if let Some(k) = cls.strict(p[0], p[1], p[2]) {
                if interior(cls, bgr, width, height, x, y, k)
                    && !on_pattern_edge(x as f64, y as f64)
                {
                    grid[gy * gw + gx] = k as u8;
                    hits.push(gy * gw + gx);
                }
            }
        }
    }
    (grid, hits)
}

/// A connected component of the coarse grid: its count of hits and bounding box (x0, y0, x1,
/// y1) in grid cells.
type Component = (usize, usize, usize, usize, usize);

/// Per colour of `n`, the connected components of its `hits` (grid indices, increasing) on
/// the `gw × gh` grid.
fn components(grid: &[u8], hits: &[usize], gw: usize, gh: usize, n: usize) -> Vec<Vec<Component>> {
    // Connected components per colour (8-connectivity, with one-cell gaps bridged), grown from
    // each hit not yet reached in index order. Hits are a few hundred of the grid's 10⁵ points:
    // the ones reached are kept in a set, not in a label per grid point.
    let mut reached = std::collections::HashSet::new();
    // Per colour, its components as (count, x0, y0, x1, y1).
    let mut comps: Vec<Vec<Component>> = vec![Vec::new(); n];
    let mut stack = Vec::new();
    for &start in hits {
        let k = grid[start];
        if !reached.insert(start) {
            continue;
        }
        stack.push(start);
        let (mut cnt, mut x0, mut y0, mut x1, mut y1) = (0, usize::MAX, usize::MAX, 0, 0);
        while let Some(i) = stack.pop() {
            let (x, y) = (i % gw, i / gw);
            cnt += 1;
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
            for dy in -2i32..=2 {
                for dx in -2i32..=2 {
                    let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                    if nx < 0 || ny < 0 || nx >= gw as i32 || ny >= gh as i32 {
                        continue;
                    }
                    let j = ny as usize * gw + nx as usize;
                    if grid[j] == k && reached.insert(j) {
                        stack.push(j);
                    }
                }
            }
        }
        comps[k as usize].push((cnt, x0, y0, x1, y1));
    }
    comps
}

/// The bounding box (frame px, grown by `margin`) of one colour's largest component and those
/// near it (at least a third of its size, within `join` grid cells); `None` when they have
/// fewer than `min_hits` hits.
fn marker_box(mut cs: Vec<Component>, join: f64, min_hits: usize, margin: i32) -> Option<Rect> {
    cs.sort_by_key(|c| std::cmp::Reverse(c.0));
    let first = *cs.first()?;
    let big = first.0;
    let near = |c: &Component| {
        let gx = (c.1 as f64 - first.3 as f64)
            .max(first.1 as f64 - c.3 as f64)
            .max(0.0);
        let gy = (c.2 as f64 - first.4 as f64)
            .max(first.2 as f64 - c.4 as f64)
            .max(0.0);
        c.0 * 3 >= big && gx.hypot(gy) <= join
    };
    let total: usize = cs.iter().filter(|c| near(c)).map(|c| c.0).sum();
    if total < min_hits {
        return None;
    }
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for c in cs.iter().filter(|c| near(c)) {
        x0 = x0.min(c.1);
        y0 = y0.min(c.2);
        x1 = x1.max(c.3);
        y1 = y1.max(c.4);
    }
    let s = COARSE_STRIDE as i32;
    let (ax, ay) = (x0 as i32 * s - margin, y0 as i32 * s - margin);
    let (bx, by) = (x1 as i32 * s + s + margin, y1 as i32 * s + s + margin);
    Some((ax, ay, bx - ax, by - ay))
}

/// Centre-line points (px) of colour `k` in a region's BGR bytes (`rect` gives its place in
/// the frame), the ends of the band along its arc, the gaps bridged and the share of the
/// marker washed out.
#[derive(Debug, Clone)]
pub struct CentreLine {
    /// The centre-line points in frame pixels (x right, y down).
    pub points_px: Vec<Point2<f64>>,
    /// Per point: its profile had washed-out pixels (saturated, or a highlight's white light)
    /// in the band, masked symmetrically about the centre.
    pub washed: Vec<bool>,
    /// Per point: the centre-line point with the washed-out samples taken at face value (not
    /// masked); equal to the point where nothing was washed out.
    pub raw_points_px: Vec<Point2<f64>>,
    /// First and last ink positions along the arc, on the centre line (px).
    pub ends_px: [Point2<f64>; 2],
    /// Strict-mask pixels inside the band (fringes and pattern edges excluded).
    pub mask_pixels: usize,
    /// Gaps in the ink that were bridged: the centre-line points at the half-ink crossings on
    /// either side (px). Their stations are not fitted.
    pub gaps_px: Vec<[Point2<f64>; 2]>,
    /// The shortest gap longer than the bridging limit (px of arc), when one split the marker:
    /// only the longest group of pieces is kept.
    pub split_gap_px: Option<f64>,
    /// Share of the marker's stations whose profile had washed-out pixels in the band.
    pub washed_fraction: f64,
}

/// Limits of the centre-line extraction.
#[derive(Debug, Clone, Copy)]
pub struct LineSettings {
    /// Fewest strict-mask pixels for the colour to count as present.
    pub min_pixels: usize,
    /// Pieces of ink along one circle separated by at most this (px of arc) are one marker.
    pub max_gap_px: f64,
    /// How far (px of arc) the profiles reach beyond the strict pixels' extent at each end:
    /// a highlight can wash the colour out of part of a marker, so that no strict pixel marks
    /// it, while its ink still shows in the profiles' known samples.
    pub reach_px: f64,
}

fn pca_axis(pts: &[(f64, f64)]) -> (Vector2<f64>, Vector2<f64>) {
    let n = pts.len() as f64;
    let (mx, my) = pts.iter().fold((0.0, 0.0), |s, p| (s.0 + p.0, s.1 + p.1));
    let (mx, my) = (mx / n, my / n);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p.0 - mx, p.1 - my);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    let ang = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    (Vector2::new(mx, my), Vector2::new(ang.cos(), ang.sin()))
}

/// A pixel is saturated (clipped: no longer a measurement of the ink) at or above this level in
/// any channel.
const SATURATED_LEVEL: u8 = 250;
/// A pixel is washed out by white light (a specular highlight) when, written as tube colour +
/// α·(ink − tube) + s·(1, 1, 1), its white excess s exceeds this share of the ink's luma
/// contrast to the tube, and [`MIN_WHITE_EXCESS_LEVELS`]: a phone's sharpening halo (≈ 12 % of
/// the contrast) and the tube's shading across the band (≈ 4 levels) stay below it.
const WHITE_EXCESS_SHARE: f32 = 0.25;
const MIN_WHITE_EXCESS_LEVELS: f32 = 15.0;
/// Mean-shift iterations of a station's centre.
const CENTRE_ITERATIONS: usize = 6;
/// The centroid window's half-width beyond the band's half-width at half ink (px): covers the
/// blur of the band's edges (σ ≤ 1.5 px) on both sides.
const WINDOW_MARGIN_PX: f64 = 2.5;
/// A station whose window has more than this share of washed-out samples has no usable ink
/// level (neither ink nor gap).
const MAX_WASHED_SHARE: f64 = 0.7;
/// Pieces of ink shorter than this (stations) at the ends of a marker are specks, not marker.
const MIN_PIECE_STATIONS: usize = 3;

/// One station of a profile pass: its point on the rough curve and normal (its samples are
/// in the pass's [`Samples`]).
struct Station {
    p: Point2<f64>,
    n: Vector2<f64>,
    /// Some sample is missing (most stations have none).
    any_missing: bool,
}

/// The ink weight and washed-out flag of each profile sample of a pass, station after station
/// (`per` samples each): one buffer per pass instead of two per station.
struct Samples {
    w: Vec<f64>,
    missing: Vec<bool>,
    per: usize,
}

impl Samples {
    /// Station `j`'s weights and washed-out flags.
    fn of(&self, j: usize) -> (&[f64], &[bool]) {
        let r = j * self.per..(j + 1) * self.per;
        (&self.w[r.clone()], &self.missing[r])
    }
}

/// A station's measured centre: offset along the normal, known ink and washed-out share.
#[derive(Clone, Copy)]
struct Centre {
    c: f64,
    /// Ink over the window, scaled up by the washed-out share; NaN when mostly washed out.
    ink: f64,
    washed: bool,
    miss: f64,
    /// The centre with the washed-out samples taken at face value (no masking): how far the
    /// highlight pulls the centroid when it is not masked, a scale of what the masking may
    /// leave of its bias.
    raw: f64,
}

/// The centroid of a profile (samples at `t_i = i·step`, i ∈ −m…m) in a window of half-width
/// `win` around its own centre (mean shift from `seed`), with washed-out samples masked
/// symmetrically about the centre so that an unbiased centroid of a symmetric band stays
/// unbiased.
fn station_centre(
    (w, missing, any_missing): (&[f64], &[bool], bool),
    step: f64,
    win: f64,
    seed: f64,
) -> Centre {
    let m = (w.len() / 2) as i64;
    // `step` is a power of two (PROFILE_STEP_PX), so × 1/step is exactly ÷ step.
    debug_assert!(step > 0.0 && (step.log2().fract() == 0.0));
    let per_step = 1.0 / step;
    let idx = |t: f64| -> Option<usize> {
        let i = round_half_away(t * per_step);
        (-m..=m).contains(&i).then(|| (i + m) as usize)
    };
    // The samples that can lie within `win` of `c`: every other one fails the window test.
    let near = |c: f64| -> std::ops::Range<usize> {
        debug_assert!(c.is_finite() && win.is_finite());
        let lo = (((c - win) / step).floor() as i64 - 1).clamp(-m, m + 1);
        let hi = (((c + win) / step).ceil() as i64 + 1).clamp(-m - 1, m);
        if hi < lo {
            return 0..0;
        }
        (lo + m) as usize..(hi + m + 1) as usize
    };
    let t_at = |i: usize| (i as i64 - m) as f64 * step;
    // The samples of `near(c)` not outside the window: one run, as t − c (rounded) is monotone
    // in i.
    let window = |c: f64| -> std::ops::Range<usize> {
        let out = |i: usize| (t_at(i) - c).abs() > win;
        let std::ops::Range { mut start, mut end } = near(c);
        while start < end && out(start) {
            start += 1;
        }
        while end > start && out(end - 1) {
            end -= 1;
        }
        start..end
    };
    let mut c = seed;
    for _ in 0..CENTRE_ITERATIONS {
        let (mut sw, mut swt) = (0.0, 0.0);
        // Without missing samples, and with every mirror image 2c − t (|t − c| ≤ win) inside
        // the profile, the mirror test passes every sample: the plain sums.
        if !any_missing && c.abs() + win <= m as f64 * step {
            for i in window(c) {
                sw += w[i];
                swt += w[i] * t_at(i);
            }
        } else {
            for i in window(c) {
                let t = t_at(i);
                if missing[i] {
                    continue;
                }
                match idx(2.0 * c - t) {
                    Some(j) if !missing[j] => {}
                    _ => continue,
                }
                sw += w[i];
                swt += w[i] * t;
            }
        }
        if sw.is_nan() || sw <= 0.0 {
            break;
        }
        let next = swt / sw;
        let done = (next - c).abs() < 1e-4;
        c = next;
        if done {
            break;
        }
    }
    let (mut ink, mut known, mut lost) = (0.0, 0usize, 0usize);
    for i in window(c) {
        if missing[i] {
            lost += 1;
        } else {
            ink += w[i];
            known += 1;
        }
    }
    let miss = lost as f64 / (known + lost).max(1) as f64;
    let mut raw = c;
    if lost > 0 {
        for _ in 0..CENTRE_ITERATIONS {
            let (mut sw, mut swt) = (0.0, 0.0);
            // The samples within the window: one run again (none for a NaN centre).
            let inside = |i: usize| (t_at(i) - raw).abs() <= win;
            let std::ops::Range { mut start, mut end } = near(raw);
            while start < end && !inside(start) {
                start += 1;
            }
            while end > start && !inside(end - 1) {
                end -= 1;
            }
            for (&wi, i) in w[start..end].iter().zip(start..) {
                sw += wi;
                swt += wi * t_at(i);
            }
            if sw.is_nan() || sw <= 0.0 {
                break;
            }
            raw = swt / sw;
        }
    }
    Centre {
        c,
        ink: if miss <= MAX_WASHED_SHARE {
            ink / (1.0 - miss)
        } else {
            f64::NAN
        },
        washed: lost > 0,
        miss,
        raw,
    }
}

/// Extracts the centre line; `None` when too few pixels of the colour are present. Strict
/// pixels on a visible edge of the background pattern (`on_pattern_edge`, frame pixels) and
/// outside a band of ink ([`interior`]) are fringes, not marker.
pub fn centre_line(
    cls: &Classifier,
    k: usize,
    rect: Rect,
    bgr: &[u8],
    settings: &LineSettings,
    on_pattern_edge: &dyn Fn(f64, f64) -> bool,
) -> Option<CentreLine> {
    let (rx, ry, rw, _rh) = rect;
    let rw = rw as usize;
    let npx = bgr.len() / 3;
    if rw == 0 {
        return None;
    }
    let rh = npx / rw;
    let region = Region {
        x: rx,
        y: ry,
        w: rw,
        h: rh,
    };
    let (strict, of_colour) = band_pixels(cls, k, region, bgr, on_pattern_edge);
    if strict.len() < settings.min_pixels {
        return None;
    }
    // Pass 1: slices across the principal axis.
    let rough = axis_slices(&strict);
    if rough.len() < 5 {
        return None;
    }
    let circle = hyper(&rough).ok()?;
    let band = Band {
        strict: &strict,
        circle: &circle,
        half_width: band_half_width(&strict, &circle),
    };
    let map = InkMap::new(cls, k, region, bgr, &band);
    let profiler = Profiler {
        strict: &strict,
        of_colour: &of_colour,
        half_width: band.half_width,
        map: &map,
        extent: rough_extent(&rough),
        settings,
    };
    // Two passes: the second profiles along the normals of the circle fitted to the first
    // pass's centre line, so the profiles cross the band square-on.
    let first = profiler.pass(&circle)?;
    let refined = hyper(&first.points_px).ok()?;
    profiler.pass(&refined)
}

/// A region's place in the frame (its top-left pixel) and size (px).
#[derive(Debug, Clone, Copy)]
struct Region {
    x: i32,
    y: i32,
    w: usize,
    h: usize,
}

/// The strict pixels of colour `k` inside a band of it and off the pattern's edges (frame px),
/// and per pixel of the region whether it is of the colour (strict test alone).
fn band_pixels(
    cls: &Classifier,
    k: usize,
    region: Region,
    bgr: &[u8],
    on_pattern_edge: &dyn Fn(f64, f64) -> bool,
) -> (Vec<(f64, f64)>, Vec<bool>) {
    let (rx, ry, rw, rh) = (region.x, region.y, region.w, region.h);
    let npx = bgr.len() / 3;
    // Strict pixels inside a band of the colour and off the pattern's edges.
    let mut strict = Vec::new();
    // Pixels of the colour (strict test alone): what tells ink from other dark things (an
    // occluder, a vertebra, another joint's marker) beyond the strict band's extent.
    let of_colour: Vec<bool> = bgr
        .chunks_exact(3)
        .map(|p| cls.strict(p[0], p[1], p[2]) == Some(k))
        .collect();
    for i in (0..npx).filter(|&i| of_colour[i]) {
        let (lx, ly) = (i % rw, i / rw);
        // [`interior`] from the classified pixels, without classifying them again.
        if !interior_by(rw, rh, lx, ly, |j| of_colour[j]) {
            continue;
        }
        let (x, y) = ((rx as usize + lx) as f64, (ry as usize + ly) as f64);
        if !on_pattern_edge(x, y) {
            strict.push((x, y));
        }
    }
    (strict, of_colour)
}

/// Pass 1's rough centre line: the centroids of the strict pixels in 1 px slices across their
/// principal axis.
fn axis_slices(strict: &[(f64, f64)]) -> Vec<Point2<f64>> {
    let (mean, axis) = pca_axis(strict);
    let mut bins: std::collections::BTreeMap<i64, (f64, f64, f64)> =
        std::collections::BTreeMap::new();
    for &(x, y) in strict {
        let d = Vector2::new(x, y) - mean;
        let t = d.dot(&axis);
        let e = bins.entry(t.floor() as i64).or_insert((0.0, 0.0, 0.0));
        e.0 += x;
        e.1 += y;
        e.2 += 1.0;
    }
    bins.values()
        .map(|b| Point2::new(b.0 / b.2, b.1 / b.2))
        .collect()
}

/// The band's half-width (px) about `circle` from the strict pixels.
fn band_half_width(strict: &[(f64, f64)], circle: &Circle) -> f64 {
    // The band's half-width from the strict pixels (the interior test trimmed INTERIOR_PX off
    // each side), robust to the few stray pixels of the colour that remain.
    let mut dist: Vec<f64> = strict
        .iter()
        .map(|&(x, y)| circle.distance(&Point2::new(x, y)).abs())
        .collect();
    let k = (dist.len() as f64 * 0.95) as usize;
    order_statistic(&mut dist, k).max(1.0) + 1.5 + INTERIOR_PX as f64
}

/// The strict band of one colour: its pixels (frame px), pass 1's circle and its half-width.
struct Band<'a> {
    strict: &'a [(f64, f64)],
    circle: &'a Circle,
    half_width: f64,
}

/// True when a pixel is saturated in any channel ([`SATURATED_LEVEL`]).
fn saturated(p: &[u8]) -> bool {
    p.iter().any(|&v| v >= SATURATED_LEVEL)
}

/// The ink's colour against the tube's around the band: their medians (BGR), the difference,
/// its squared norm and its luma.
struct InkContrast {
    bg: Vec<f32>,
    dir: Vec<f32>,
    norm2: f32,
    contrast: f32,
}

impl InkContrast {
    /// Medians of the band core's strict pixels and of the tube's pixels beside the band, over
    /// the strict pixels' extent along the arc (saturated pixels left out).
    fn new(cls: &Classifier, k: usize, region: Region, bgr: &[u8], band: &Band) -> InkContrast {
        let (rx, ry, rw) = (region.x, region.y, region.w);
        let npx = bgr.len() / 3;
        let (strict, circle, half_width) = (band.strict, band.circle, band.half_width);
        let core_d = 0.3 * half_width;
        let mut ink_c: [Vec<f32>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        let mut bg_c: [Vec<f32>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        let along = circle.arc_coordinates();
        let (smin0, smax0) =
            strict
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(x, y)| {
                    let s = along.at_mm(&Point2::new(x, y));
                    (a.min(s), b.max(s))
                });
        // Row by row (no division per pixel), in the same order as pixel index i.
        for (i, (lx, ly)) in (0..npx / rw.max(1))
            .flat_map(|ly| (0..rw).map(move |lx| (lx, ly)))
            .enumerate()
        {
            let (x, y) = ((rx as usize + lx) as f64, (ry as usize + ly) as f64);
            let q = Point2::new(x, y);
            let d = circle.distance(&q).abs();
            if d > half_width + 4.0 {
                continue;
            }
            let p = &bgr[i * 3..i * 3 + 3];
            if saturated(p) {
                continue;
            }
            let target = if d < core_d && cls.strict(p[0], p[1], p[2]) == Some(k) {
                &mut ink_c
            } else if d > half_width {
                &mut bg_c
            } else {
                continue;
            };
            // The arc coordinate (an atan2) last, for the pixels that count otherwise.
            let sq = along.at_mm(&q);
            if sq < smin0 || sq > smax0 {
                continue;
            }
            for c in 0..3 {
                target[c].push(p[c] as f32);
            }
        }
        let med = |v: &mut Vec<f32>| -> f32 {
            if v.is_empty() {
                return f32::NAN;
            }
            let k = v.len() / 2;
            order_statistic(v, k)
        };
        let ink: Vec<f32> = ink_c.iter_mut().map(med).collect();
        let bg: Vec<f32> = bg_c.iter_mut().map(med).collect();
        let dir: Vec<f32> = (0..3).map(|c| ink[c] - bg[c]).collect();
        let norm2: f32 = dir.iter().map(|x| x * x).sum();
        let contrast = luma_contrast(&ink, &bg);
        InkContrast {
            bg,
            dir,
            norm2,
            contrast,
        }
    }

    /// The ink fraction of every pixel of the region (see [`InkMap::new`]).
    fn weights(&self, cls: &Classifier, k: usize, bgr: &[u8]) -> Vec<f32> {
        let (bg, dir, norm2, contrast) = (&self.bg, &self.dir, self.norm2, self.contrast);
        if norm2.is_nan() || norm2 <= 100.0 {
            // No usable contrast to the surroundings: fall back to the chroma weight.
            ink_map(cls, k, bgr)
        } else if contrast.abs() >= (MIN_LUMA_SHARE * norm2.sqrt()).max(MIN_LUMA_LEVELS) {
            // Luma only: the same weight, without the chroma planes' half resolution and
            // their coarser JPEG quantisation (the chroma share of the RGB projection moved
            // 3 mm markers' angles by −0.1° at JPEG 90 and doubled the error at JPEG 35–55).
            let (yb, dy) = (luma(bg), contrast);
            bgr.chunks_exact(3)
                .map(|p| {
                    ((luma(&[p[0] as f32, p[1] as f32, p[2] as f32]) - yb) / dy).clamp(0.0, 1.5)
                })
                .collect()
        } else {
            bgr.chunks_exact(3)
                .map(|p| {
                    let a = ((p[0] as f32 - bg[0]) * dir[0]
                        + (p[1] as f32 - bg[1]) * dir[1]
                        + (p[2] as f32 - bg[2]) * dir[2])
                        / norm2;
                    a.clamp(0.0, 1.5)
                })
                .collect()
        }
    }

    /// Per pixel of the region: saturated, or washed out by white light.
    fn missing(&self, bgr: &[u8]) -> Vec<bool> {
        let (bg, dir, norm2, contrast) = (&self.bg, &self.dir, self.norm2, self.contrast);
        // White excess s of p − tube = α·dir + s·(1, 1, 1), least squares (2 unknowns, 3
        // channels); undefined for a grey ink (dir ∥ white).
        let de: f32 = dir.iter().sum();
        let det = 3.0 * norm2 - de * de;
        let limit = (WHITE_EXCESS_SHARE * contrast.abs()).max(MIN_WHITE_EXCESS_LEVELS);
        bgr.chunks_exact(3)
            .map(|p| {
                if saturated(p) {
                    return true;
                }
                if !(norm2 > 100.0 && det > 0.1 * norm2) {
                    return false;
                }
                let q = [
                    p[0] as f32 - bg[0],
                    p[1] as f32 - bg[1],
                    p[2] as f32 - bg[2],
                ];
                let dq = q[0] * dir[0] + q[1] * dir[1] + q[2] * dir[2];
                let eq = q[0] + q[1] + q[2];
                let s = (norm2 * eq - de * dq) / det;
                s > limit
            })
            .collect()
    }
}

/// Per pixel of a region: its ink fraction and whether it is missing (saturated or washed out).
struct InkMap {
    region: Region,
    /// The region's x, y, last column and last row (px), as f64.
    bounds: [f64; 4],
    weight: Vec<f32>,
    missing: Vec<bool>,
}

impl InkMap {
    /// The ink map of colour `k` in a region's BGR bytes around its strict `band`.
    fn new(cls: &Classifier, k: usize, region: Region, bgr: &[u8], band: &Band) -> InkMap {
        // Ink fraction of every pixel: its luma between the tube's luma around the band and the
        // marker core's — linear in the pixel values, so profiles of it are unbiased, and at full
        // resolution under JPEG's 4:2:0 chroma subsampling (chroma planes are half resolution and
        // more coarsely quantised: a weight with a chroma share picks up their 16 px blocks). For
        // inks with little luma contrast to the tube (yellow) the colour is projected on the RGB
        // line from the tube's colour to the core's instead. Saturated pixels and pixels washed out
        // by white light are missing (neither ink nor tube).
        let contrast = InkContrast::new(cls, k, region, bgr, band);
        let weight = contrast.weights(cls, k, bgr);
        let missing = contrast.missing(bgr);
        InkMap {
            region,
            bounds: [
                f64::from(region.x),
                f64::from(region.y),
                region.w.saturating_sub(1) as f64,
                region.h.saturating_sub(1) as f64,
            ],
            weight,
            missing,
        }
    }

    /// True when both frame points `a` and `b` lie beyond the same side of the region, so that
    /// every point of the segment between them does ([`InkMap::sample`]'s coordinate tests are
    /// monotone along a segment, in floating point too): each samples as (0, false).
    fn beyond(&self, a: Point2<f64>, b: Point2<f64>) -> bool {
        let [x_0, y_0, x_last, y_last] = self.bounds;
        let (ax, ay, bx, by) = (a.x - x_0, a.y - y_0, b.x - x_0, b.y - y_0);
        (ax < 0.0 && bx < 0.0)
            || (ay < 0.0 && by < 0.0)
            || (ax > x_last && bx > x_last)
            || (ay > y_last && by > y_last)
    }

    /// The ink fraction at frame point (x, y), bilinear, and whether any of its four pixels is
    /// missing; (0, false) outside the region.
    fn sample(&self, x: f64, y: f64) -> (f64, bool) {
        let (rw, rh) = (self.region.w, self.region.h);
        let (weight, missing) = (&self.weight, &self.missing);
        // The region's corner and last column and row as f64 (exact), computed once: the
        // integer ↔ float conversions were most of a sample's cost.
        let [x_0, y_0, x_last, y_last] = self.bounds;
        let (fx, fy) = (x - x_0, y - y_0);
        if fx < 0.0 || fy < 0.0 || fx > x_last || fy > y_last {
            return (0.0, false);
        }
        // fx, fy ≥ 0 here, so truncation is the floor (through i64: one instruction, and the
        // same integer as through usize for these values).
        let (xi, yi) = (fx as i64, fy as i64);
        let (x0, y0) = (xi as usize, yi as usize);
        let (x1, y1) = ((x0 + 1).min(rw - 1), (y0 + 1).min(rh - 1));
        let (ax, ay) = (fx - xi as f64, fy - yi as f64);
        let g = |xx: usize, yy: usize| weight[yy * rw + xx] as f64;
        let m = |xx: usize, yy: usize| missing[yy * rw + xx];
        let w = (1.0 - ay) * ((1.0 - ax) * g(x0, y0) + ax * g(x1, y0))
            + ay * ((1.0 - ax) * g(x0, y1) + ax * g(x1, y1));
        (w, m(x0, y0) | m(x1, y0) | m(x0, y1) | m(x1, y1))
    }
}

/// The rough curve of a profile pass: its circle, or the line of the circle's foot and tangent
/// where it is nearly straight over the marker's extent.
struct RoughCurve<'a> {
    circle: &'a Circle,
    foot: Point2<f64>,
    tangent: Vector2<f64>,
    centre: Option<Point2<f64>>,
}

impl RoughCurve<'_> {
    /// Point and unit normal of the rough curve at arc coordinate s.
    fn at(&self, s: f64) -> (Point2<f64>, Vector2<f64>) {
        let (foot, tangent, circle) = (self.foot, self.tangent, self.circle);
        match self.centre {
            Some(c) => {
                let r0 = foot - c;
                let sign = if r0.x * tangent.y - r0.y * tangent.x >= 0.0 {
                    1.0
                } else {
                    -1.0
                };
                let a = sign * s * circle.curvature_per_mm();
                let (sa, ca) = a.sin_cos();
                let v = Vector2::new(r0.x * ca - r0.y * sa, r0.x * sa + r0.y * ca);
                (c + v, v.normalize())
            }
            None => (foot + tangent * s, Vector2::new(-tangent.y, tangent.x)),
        }
    }
}

/// What the profile passes of one marker share: its strict band, ink map and limits.
struct Profiler<'a> {
    strict: &'a [(f64, f64)],
    /// Per pixel of the region: of the colour (strict test alone).
    of_colour: &'a [bool],
    half_width: f64,
    map: &'a InkMap,
    /// Distance between the rough centre line's ends (px).
    extent: f64,
    settings: &'a LineSettings,
}

/// A profile pass's stations, the range of them over the strict pixels' extent, and the
/// profiles' half-length (samples and px).
struct Profiles {
    stations: Vec<Station>,
    samples: Samples,
    core: (usize, usize),
    steps: i64,
    reach: f64,
}

impl Profiler<'_> {
    /// One profile pass along `circle`: the centre line, or `None` when too little ink is found.
    fn pass(&self, circle: &Circle) -> Option<CentreLine> {
        let track = Track::new(self, self.profiles(circle)?)?;
        let pieces = track.pieces();
        let (group, split_gap_px) = track.marker_group(&pieces)?;
        let group = track.trim_group(group)?;
        track.centre_line(&group, split_gap_px)
    }

    /// The profiles across `circle`, one station per pixel of arc over the strict pixels'
    /// extent and the reach beyond it.
    fn profiles(&self, circle: &Circle) -> Option<Profiles> {
        let (strict, half_width, settings) = (self.strict, self.half_width, self.settings);
        let (mut smin, mut smax) = (f64::INFINITY, f64::NEG_INFINITY);
        let along = circle.arc_coordinates();
        for &(x, y) in strict {
            let q = Point2::new(x, y);
            if circle.distance(&q).abs() <= half_width {
                let s = along.at_mm(&q);
                smin = smin.min(s);
                smax = smax.max(s);
            }
        }
        let (foot, tangent) = circle.foot_and_tangent();
        let centre = circle
            .centre()
            .filter(|_| circle.curvature_per_mm() * self.extent > 1e-3);
        let curve = RoughCurve {
            circle,
            foot,
            tangent,
            centre,
        };
        // Profiles one station per pixel of arc (the interior test trimmed the strict
        // pixels' extent by INTERIOR_PX), sampled bilinearly every PROFILE_STEP_PX.
        let reach = half_width + WINDOW_MARGIN_PX;
        let steps = (reach / PROFILE_STEP_PX).ceil() as i64;
        let margin = 2.0 + INTERIOR_PX as f64;
        let ext = settings.reach_px.max(0.0).ceil();
        let mut stations = Vec::new();
        let per = (2 * steps + 1) as usize;
        let mut samples = Samples {
            w: Vec::new(),
            missing: Vec::new(),
            per,
        };
        let mut s = (smin - margin - ext).floor();
        // Stations over the strict pixels' extent: the band's profile, the start and the ink
        // level come from them; the rest only extend the marker's pieces.
        let (core_s0, core_s1) = (smin - margin, smax + margin);
        let mut core = (usize::MAX, 0);
        while s <= smax + margin + ext {
            if s >= core_s0 - 0.5 && s <= core_s1 + 0.5 {
                core = (core.0.min(stations.len()), stations.len());
            }
            let (p, n) = curve.at(s);
            let mut any_missing = false;
            let at = |i: i64| p + n * (i as f64 * PROFILE_STEP_PX);
            if self.map.beyond(at(-steps), at(steps)) {
                // Every sample lies outside the region: (0, false) each, without sampling.
                samples.w.extend(std::iter::repeat_n(0.0, per));
                samples.missing.extend(std::iter::repeat_n(false, per));
            } else {
                for i in -steps..=steps {
                    let q = at(i);
                    let (a, m) = self.map.sample(q.x, q.y);
                    samples.w.push(a);
                    samples.missing.push(m);
                    any_missing |= m;
                }
            }
            stations.push(Station { p, n, any_missing });
            s += 1.0;
        }
        if stations.len() < 5 || core.0 > core.1 {
            return None;
        }
        Some(Profiles {
            stations,
            samples,
            core,
            steps,
            reach,
        })
    }
}

/// The centroid window of a pass: the band's half-width at half ink, the window's half-width
/// and the band's middle (px along the normal).
struct Window {
    band_half: f64,
    win: f64,
    seed0: f64,
}

/// The band's profile across the arc over the core stations, and the centroid window it sets.
fn band_window(samples: &Samples, core: (usize, usize), steps: i64) -> Option<Window> {
    // The band's profile across the arc: median over the stations of each sample (washed
    // samples left out); its half-width at half height sets the centroid window.
    let m = samples.per;
    // Each sample's known values over the core stations, in station order, gathered station
    // by station into one buffer (sample i's run starts at i · ncore).
    // The values as total-order keys: the selection finds the element `total_cmp` would.
    let ncore = core.1 + 1 - core.0;
    let mut keys = vec![0i64; m * ncore];
    let mut counts = vec![0usize; m];
    for j in core.0..=core.1 {
        let (w, missing) = samples.of(j);
        for (i, (&w, &missing)) in w.iter().zip(missing).enumerate() {
            if !missing {
                keys[i * ncore + counts[i]] = total_key(w);
                counts[i] += 1;
            }
        }
    }
    let med_profile: Vec<f64> = keys
        .chunks_mut(ncore.max(1))
        .zip(&counts)
        .map(|(run, &n)| {
            let v = &mut run[..n];
            if v.is_empty() {
                return 0.0;
            }
            let k = v.len() / 2;
            from_total_key(*v.select_nth_unstable(k).1)
        })
        .collect();
    let peak = med_profile.iter().cloned().fold(0.0, f64::max);
    if peak.is_nan() || peak <= 0.0 {
        return None;
    }
    let above: Vec<usize> = (0..m).filter(|&i| med_profile[i] >= 0.5 * peak).collect();
    let (lo, hi) = (*above.first()?, *above.last()?);
    let t_of = |i: usize| (i as f64 - steps as f64) * PROFILE_STEP_PX;
    let band_half = 0.5 * (t_of(hi) - t_of(lo) + PROFILE_STEP_PX);
    let win = band_half + WINDOW_MARGIN_PX;
    let seed0 = 0.5 * (t_of(hi) + t_of(lo));
    Some(Window {
        band_half,
        win,
        seed0,
    })
}

/// Every station's centre, tracked from the core station with the most ink (returned with
/// them) outwards, with seeds clamped to ±`limit`.
fn track_centres(
    (stations, samples): (&[Station], &Samples),
    core: (usize, usize),
    window: &Window,
    limit: f64,
) -> Option<(Vec<Centre>, usize)> {
    let (win, seed0) = (window.win, window.seed0);
    // Mean shift along the arc from the station with the most ink, each station seeded by
    // its neighbour's centre: the centre line follows the band's ridge continuously.
    let first_ink: Vec<f64> = (core.0..=core.1)
        .map(|j| samples.of(j).0.iter().sum::<f64>())
        .collect();
    let start = (core.0..=core.1)
        .max_by(|&a, &b| first_ink[a - core.0].total_cmp(&first_ink[b - core.0]))?;
    let centre_at = |i: usize, seed: f64| {
        let (w, missing) = samples.of(i);
        station_centre(
            (w, missing, stations[i].any_missing),
            PROFILE_STEP_PX,
            win,
            seed.clamp(-limit, limit),
        )
    };
    let mut centres: Vec<Option<Centre>> = vec![None; stations.len()];
    let mut seed = seed0;
    for (i, slot) in centres.iter_mut().enumerate().skip(start) {
        let c = centre_at(i, seed);
        if c.ink.is_finite() && c.ink > 0.0 {
            seed = c.c;
        }
        *slot = Some(c);
    }
    let mut seed = centres[start].map_or(seed0, |c| c.c);
    for i in (0..start).rev() {
        let c = centre_at(i, seed);
        if c.ink.is_finite() && c.ink > 0.0 {
            seed = c.c;
        }
        centres[i] = Some(c);
    }
    let centres: Vec<Centre> = centres.into_iter().collect::<Option<Vec<_>>>()?;
    Some((centres, start))
}

/// A pass's stations with their centres and the ink level that tells ink from gaps.
struct Track<'a> {
    prof: &'a Profiler<'a>,
    stations: Vec<Station>,
    centres: Vec<Centre>,
    core: (usize, usize),
    band_half: f64,
    /// The station with the most ink.
    start: usize,
    /// Median known ink of the core stations, and half of it.
    med: f64,
    level: f64,
}

/// A run of consecutive inked stations (first, last).
type Piece = (usize, usize);

impl<'a> Track<'a> {
    /// Centres of every station of `profiles` and their ink level; `None` when fewer than 5
    /// core stations have a known ink level.
    fn new(prof: &'a Profiler<'a>, profiles: Profiles) -> Option<Track<'a>> {
        let Profiles {
            stations,
            samples,
            core,
            steps,
            reach,
        } = profiles;
        let window = band_window(&samples, core, steps)?;
        let limit = (reach - window.win).max(0.0);
        let (centres, start) = track_centres((&stations, &samples), core, &window, limit)?;
        let mut ink: Vec<f64> = (core.0..=core.1)
            .map(|i| centres[i].ink)
            .filter(|v| v.is_finite())
            .collect();
        if ink.len() < 5 {
            return None;
        }
        let k = ink.len() / 2;
        let med = order_statistic(&mut ink, k);
        let level = 0.5 * med;
        Some(Track {
            prof,
            stations,
            centres,
            core,
            band_half: window.band_half,
            start,
            med,
            level,
        })
    }

    /// True when station `i`'s band shows the colour at some sample.
    fn coloured(&self, i: usize) -> bool {
        let Region {
            x: rx,
            y: ry,
            w: rw,
            h: rh,
        } = self.prof.map.region;
        let of_colour = self.prof.of_colour;
        let (st, c) = (&self.stations[i], self.centres[i].c);
        let n = (self.band_half / PROFILE_STEP_PX).ceil() as i64;
        (-n..=n).any(|j| {
            let q = st.p + st.n * (c + j as f64 * PROFILE_STEP_PX);
            let (fx, fy) = ((q.x - rx as f64).round(), (q.y - ry as f64).round());
            fx >= 0.0
                && fy >= 0.0
                && (fx as usize) < rw
                && (fy as usize) < rh
                && of_colour[fy as usize * rw + fx as usize]
        })
    }

    /// True when station `i` lies beyond the strict band's extent.
    fn beyond_core(&self, i: usize) -> bool {
        i < self.core.0 || i > self.core.1
    }

    /// True when station `i` has ink, or is washed out (unknown).
    fn inked(&self, i: usize) -> bool {
        let (centres, level) = (&self.centres, self.level);
        // A station beyond the strict band's extent is marker only where its band shows the
        // colour or was washed out (the luma weight alone also sees an occluder, a vertebra or
        // another joint's marker there).
        (centres[i].ink.is_nan() || level.is_nan() || centres[i].ink >= level)
            && (!self.beyond_core(i) || centres[i].washed || self.coloured(i))
    }

    /// The runs of inked stations.
    fn pieces(&self) -> Vec<Piece> {
        // Stations with ink, or washed out (unknown): pieces of the marker; the rest: no ink.
        // (Each station's test once: a piece's last station was tested twice before.)
        let inked: Vec<bool> = (0..self.centres.len()).map(|i| self.inked(i)).collect();
        let mut pieces: Vec<Piece> = Vec::new();
        let mut i = 0;
        while i < inked.len() {
            if !inked[i] {
                i += 1;
                continue;
            }
            let a = i;
            while i + 1 < inked.len() && inked[i + 1] {
                i += 1;
            }
            pieces.push((a, i));
            i += 1;
        }
        pieces
    }

    /// Station `i`'s centre-line point (px).
    fn point(&self, i: usize) -> Point2<f64> {
        self.stations[i].p + self.stations[i].n * self.centres[i].c
    }

    /// Where the ink crosses half its level between station `inner` (ink) and its
    /// neighbour `outer` (1 px away), as a fraction of the way and the point there.
    fn crossing(&self, inner: usize, outer: Option<usize>) -> (f64, Point2<f64>) {
        let (centres, level) = (&self.centres, self.level);
        match outer {
            Some(o) if centres[o].ink < level && centres[inner].ink > centres[o].ink => {
                let f = ((centres[inner].ink - level) / (centres[inner].ink - centres[o].ink))
                    .clamp(0.0, 1.0);
                (
                    f,
                    self.point(inner) + (self.point(o) - self.point(inner)) * f,
                )
            }
            _ => (0.0, self.point(inner)),
        }
    }

    /// The gap (px of arc) between piece `a` and the next piece `b`, from crossing to crossing.
    fn gap_between(&self, a: Piece, b: Piece) -> f64 {
        let (fa, _) = self.crossing(a.1, Some(a.1 + 1));
        let (fb, _) = self.crossing(b.0, b.0.checked_sub(1));
        (b.0 - a.1) as f64 - fa - fb
    }

    /// The marker's group of pieces, and the shortest unbridged gap that split it from a
    /// neighbouring group of at least a fifth of its size.
    fn marker_group(&self, pieces: &[Piece]) -> Option<(Vec<Piece>, Option<f64>)> {
        let start = self.start;
        // Group pieces across gaps up to the limit; keep the group with the most ink stations.
        let mut groups: Vec<Vec<Piece>> = Vec::new();
        let mut unbridged: Vec<f64> = Vec::new();
        for &p in pieces {
            match groups.last_mut() {
                Some(g) if self.gap_between(*g.last()?, p) <= self.prof.settings.max_gap_px => {
                    g.push(p)
                }
                Some(g) => {
                    unbridged.push(self.gap_between(*g.last()?, p));
                    groups.push(vec![p]);
                }
                None => groups.push(vec![p]),
            }
        }
        // The marker: the group holding the station with the most ink (else the largest); a
        // gap to a neighbouring group of at least a fifth of its size split it.
        let size = |g: &Vec<Piece>| g.iter().map(|p| p.1 - p.0 + 1).sum::<usize>();
        let gi = groups
            .iter()
            .position(|g| g.iter().any(|p| p.0 <= start && start <= p.1))
            .or_else(|| (0..groups.len()).max_by_key(|&j| size(&groups[j])))?;
        let big = |j: usize| 5 * size(&groups[j]) >= size(&groups[gi]);
        let split_gap_px = [
            (gi > 0 && big(gi - 1)).then(|| unbridged[gi - 1]),
            (gi + 1 < groups.len() && big(gi + 1)).then(|| unbridged[gi]),
        ]
        .into_iter()
        .flatten()
        .reduce(f64::min);
        Some((groups.swap_remove(gi), split_gap_px))
    }

    /// `group` without washed-out stations at its ends and specks at the marker's ends; `None`
    /// when nothing is left.
    fn trim_group(&self, mut group: Vec<Piece>) -> Option<Vec<Piece>> {
        let centres = &self.centres;
        // A group's ends are known ink, not washed-out stations beyond it.
        while let Some(p) = group.first_mut() {
            while p.0 < p.1 && !centres[p.0].ink.is_finite() {
                p.0 += 1;
            }
            if centres[p.0].ink.is_finite() {
                break;
            }
            group.remove(0);
        }
        while let Some(p) = group.last_mut() {
            while p.1 > p.0 && !centres[p.1].ink.is_finite() {
                p.1 -= 1;
            }
            if centres[p.1].ink.is_finite() {
                break;
            }
            group.pop();
        }
        if group.is_empty() {
            return None;
        }
        // Specks at the ends of the marker are not marker.
        while group.len() > 1 && group[0].1 - group[0].0 + 1 < MIN_PIECE_STATIONS {
            group.remove(0);
        }
        while group.len() > 1
            && group[group.len() - 1].1 - group[group.len() - 1].0 + 1 < MIN_PIECE_STATIONS
        {
            group.pop();
        }
        Some(group)
    }

    /// The centre line of the marker's `group` of pieces: its ends, bridged gaps and kept
    /// points; `None` when fewer than 5 points are kept.
    fn centre_line(&self, group: &[Piece], split_gap_px: Option<f64>) -> Option<CentreLine> {
        let (stations, centres, med) = (&self.stations, &self.centres, self.med);
        let (first, last) = (group[0].0, group[group.len() - 1].1);
        let ends_px = [
            self.crossing(first, first.checked_sub(1)).1,
            self.crossing(last, (last + 1 < centres.len()).then_some(last + 1))
                .1,
        ];
        let gaps_px: Vec<[Point2<f64>; 2]> = group
            .windows(2)
            .map(|w| {
                [
                    self.crossing(w[0].1, Some(w[0].1 + 1)).1,
                    self.crossing(w[1].0, Some(w[1].0 - 1)).1,
                ]
            })
            .collect();
        // Kept points: full stations (known ink ≥ 0.8 of the typical), not washed out over
        // half their window, away from every piece's ends (whose centroids see the end cap
        // through the bilinear samples, ≈ 0.2 px off the line).
        let mut points_px = Vec::new();
        let mut washed = Vec::new();
        let mut raw_points_px = Vec::new();
        for &(a, b) in group {
            if b < a + 2 * END_TRIM {
                continue;
            }
            for i in a + END_TRIM..=b - END_TRIM {
                let c = &centres[i];
                if c.ink >= 0.8 * med && c.miss <= 0.5 {
                    points_px.push(self.point(i));
                    washed.push(c.washed);
                    raw_points_px.push(stations[i].p + stations[i].n * c.raw);
                }
            }
        }
        if points_px.len() < 5 {
            return None;
        }
        let in_group = (first..=last).count().max(1);
        let washed_fraction =
            (first..=last).filter(|&i| centres[i].washed).count() as f64 / in_group as f64;
        Some(CentreLine {
            points_px,
            washed,
            raw_points_px,
            ends_px,
            mask_pixels: self.prof.strict.len(),
            gaps_px,
            split_gap_px,
            washed_fraction,
        })
    }
}

/// Luma (BT.601, JPEG's Y) of BGR values.
#[inline]
fn luma(bgr: &[f32]) -> f32 {
    0.114 * bgr[0] + 0.587 * bgr[1] + 0.299 * bgr[2]
}

fn luma_contrast(ink: &[f32], bg: &[f32]) -> f32 {
    luma(ink) - luma(bg)
}

/// The luma-only ink weight is used when the band's luma contrast to the tube is at least
/// this share of its RGB contrast (Euclidean) and [`MIN_LUMA_LEVELS`]; a grey difference has
/// share 1/√3 ≈ 0.58, red/green/blue inks on the grey tube 0.45–0.5, yellow ≈ 0.03 (nearly
/// iso-luminant: it keeps the RGB projection).
const MIN_LUMA_SHARE: f32 = 0.25;
/// Least luma contrast (8-bit levels) for the luma-only ink weight.
const MIN_LUMA_LEVELS: f32 = 8.0;

/// Stations trimmed at each end of the marker (px of arc).
const END_TRIM: usize = 2;

/// Step of the profile samples along a normal (px).
const PROFILE_STEP_PX: f64 = 0.25;

/// `v.round() as i64` (halves away from zero) without the library call: `v − trunc(v)` is
/// exact for every finite `v`, so the comparison with ½ decides as `round` does (for
/// |v| < 2^63; NaN gives 0 as the cast does).
#[inline]
fn round_half_away(v: f64) -> i64 {
    let i = v as i64;
    let f = v - i as f64;
    if f >= 0.5 {
        i + 1
    } else if f <= -0.5 {
        i - 1
    } else {
        i
    }
}

/// Element `k` of `v` in ascending (total) order, as a sort would place it; reorders `v`
/// (a selection, not a sort).
fn order_statistic<T: Copy + TotalOrder>(v: &mut [T], k: usize) -> T {
    *v.select_nth_unstable_by(k, |a, b| a.total_order(b)).1
}

/// The total order of floating-point samples (`total_cmp`).
trait TotalOrder {
    fn total_order(&self, other: &Self) -> std::cmp::Ordering;
}

impl TotalOrder for f32 {
    fn total_order(&self, other: &Self) -> std::cmp::Ordering {
        self.total_cmp(other)
    }
}

impl TotalOrder for f64 {
    fn total_order(&self, other: &Self) -> std::cmp::Ordering {
        self.total_cmp(other)
    }
}

/// Ink weight of every pixel of a region for colour `k`.
fn ink_map(cls: &Classifier, k: usize, bgr: &[u8]) -> Vec<f32> {
    bgr.chunks_exact(3)
        .map(|p| cls.ink(k, p[0], p[1], p[2]))
        .collect()
}

fn rough_extent(p: &[Point2<f64>]) -> f64 {
    (p[0] - p[p.len() - 1]).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::ColourSpec;
    use crate::fit::{geometric, Circle};

    /// An anti-aliased band of radius `r` px and width `w` px around `c`, spanning angles
    /// [a0, a1], red on a grey tube, as BGR bytes of a `size`² region at the origin.
    fn band(size: usize, c: (f64, f64), r: f64, w: f64, a0: f64, a1: f64) -> Vec<u8> {
        let n = 8;
        let mut out = vec![0u8; size * size * 3];
        for y in 0..size {
            for x in 0..size {
                let mut ink = 0.0;
                for sy in 0..n {
                    for sx in 0..n {
                        let px = x as f64 + (sx as f64 + 0.5) / n as f64 - 0.5;
                        let py = y as f64 + (sy as f64 + 0.5) / n as f64 - 0.5;
                        let (dx, dy) = (px - c.0, py - c.1);
                        let rho = (dx * dx + dy * dy).sqrt();
                        let a = dy.atan2(dx);
                        if (rho - r).abs() <= w / 2.0 && a >= a0 && a <= a1 {
                            ink += 1.0;
                        }
                    }
                }
                let f = ink / (n * n) as f64;
                let (r8, g8, b8) = (
                    190.0 * (1.0 - f) + 204.0 * f,
                    190.0 * (1.0 - f) + 20.0 * f,
                    182.0 * (1.0 - f) + 25.0 * f,
                );
                let i = (y * size + x) * 3;
                out[i] = b8.round() as u8;
                out[i + 1] = g8.round() as u8;
                out[i + 2] = r8.round() as u8;
            }
        }
        out
    }

    #[test]
    fn centre_line_of_a_clean_arc_lies_on_its_circle() {
        let red = ColourSpec::Named("red".into()).range().unwrap();
        let cls = Classifier {
            ranges: vec![red],
            gains: [1.0, 1.0, 1.0],
        };
        let size = 200;
        // 30° of a 230 px radius arc (6 mm at 20 px/mm), and 40° of an 86 px one (3 mm).
        for (c, r, half_angle) in [((-120.0, 100.0), 230.0, 0.26), ((10.0, 100.0), 86.0, 0.35)] {
            let bytes = band(size, c, r, 10.0, -half_angle, half_angle);
            let settings = LineSettings {
                min_pixels: 30,
                max_gap_px: 10.0,
                reach_px: 20.0,
            };
            let line = centre_line(
                &cls,
                0,
                (0, 0, size as i32, size as i32),
                &bytes,
                &settings,
                &|_, _| false,
            )
            .unwrap();
            let (fit, _) = geometric(&line.points_px).unwrap();
            let truth = Circle::from_centre_radius(Point2::new(c.0, c.1), r);
            let rms = truth.rms_mm(&line.points_px);
            assert!(
                rms < 0.04,
                "centre points {rms} px rms from the true circle"
            );
            assert!(
                (fit.radius_mm() / r - 1.0).abs() < 7e-3,
                "radius {} px vs {r}",
                fit.radius_mm()
            );
            let span = (line.ends_px[0] - line.ends_px[1]).norm();
            let chord = 2.0 * r * half_angle.sin();
            assert!(
                (span - chord).abs() < 2.5,
                "ends {span} px apart vs chord {chord}"
            );
        }
    }
}
