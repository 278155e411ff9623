//! Colour balance, per-colour segmentation and the marker's centre line, in pixels.
//!
//! # Method
//! 1. **Balance**: per-channel gains that map the median of the pattern's white squares to
//!    a neutral [`WHITE_TARGET`] (white balance and exposure at once).
//! 2. **Coarse search**: every [`COARSE_STRIDE`]-th pixel of the frame is classified; the
//!    connected clusters of hits of one colour give the marker's region of interest.
//! 3. **Ink**: in the region (lightly smoothed), each pixel's chroma max − min of the balanced
//!    RGB is its ink weight when its hue lies in the colour's range — chroma is linear in the
//!    ink fraction of a pixel mixing ink and a grey tube, so weighted centroids are sub-pixel.
//! 4. **Centre line**: a first pass slices the strict-mask pixels across their principal axis
//!    and fits a circle (Hyper) to the slice centroids; the second pass bins all ink pixels of
//!    the band by arc coordinate along that circle (1 px bins, so each bin is a radial slice,
//!    clean at the marker's ends) and takes per bin the ink-weighted mean angle and the
//!    1/ρ-weighted mean radius (which removes the wedge's area bias toward the outer edge).

use crate::dataset::HueRange;
use crate::fit::hyper;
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

/// Classifies balanced pixels by colour.
#[derive(Debug, Clone)]
pub struct Classifier {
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
        ((g - b) / c).rem_euclid(6.0)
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
        let g = |w: f64| if w > 1.0 { (WHITE_TARGET / w as f32).min(MAX_GAIN) } else { 1.0 };
        Classifier { ranges, gains: [g(white_bgr[0]), g(white_bgr[1]), g(white_bgr[2])] }
    }

    /// Index of the colour range a pixel strictly belongs to, if any.
    #[inline]
    pub fn strict(&self, b: u8, g: u8, r: u8) -> Option<usize> {
        let (h, s, v, _) = hsv(&self.gains, b, g, r);
        self.ranges.iter().position(|c| s >= c.min_saturation as f32 && v >= c.min_value as f32 && c.contains_hue(h as f64))
    }

    /// Ink weight (chroma, 0…1) of a pixel for colour `k` under the loose test, else 0.
    #[inline]
    pub fn ink(&self, k: usize, b: u8, g: u8, r: u8) -> f32 {
        let (h, s, v, c) = hsv(&self.gains, b, g, r);
        let range = &self.ranges[k];
        if s >= LOOSE_SATURATION && v >= 0.5 * range.min_value as f32 && range.contains_hue(h as f64) {
            c
        } else {
            0.0
        }
    }
}

/// A rectangle (x, y, w, h) in pixels.
pub type Rect = (i32, i32, i32, i32);

/// Coarse search over BGR bytes: for each colour, the bounding box of its hit clusters (the
/// largest, and any other at least a third of it), grown by `margin` px. `None` where a colour
/// has fewer than `min_hits` hits.
pub fn coarse_regions(cls: &Classifier, bgr: &[u8], width: usize, height: usize, margin: i32, min_hits: usize) -> Vec<Option<Rect>> {
    let gw = width.div_ceil(COARSE_STRIDE);
    let gh = height.div_ceil(COARSE_STRIDE);
    let n = cls.ranges.len();
    let mut grid = vec![u8::MAX; gw * gh];
    for gy in 0..gh {
        let y = gy * COARSE_STRIDE;
        let row = &bgr[y * width * 3..(y + 1) * width * 3];
        for gx in 0..gw {
            let x = gx * COARSE_STRIDE;
            let p = &row[x * 3..x * 3 + 3];
            if let Some(k) = cls.strict(p[0], p[1], p[2]) {
                grid[gy * gw + gx] = k as u8;
            }
        }
    }
    // Connected components per colour (8-connectivity, with one-cell gaps bridged).
    let mut label = vec![u32::MAX; gw * gh];
    let mut comps: Vec<Vec<(usize, usize, usize, usize, usize)>> = vec![Vec::new(); n]; // (count, x0, y0, x1, y1)
    let mut stack = Vec::new();
    for start in 0..gw * gh {
        let k = grid[start];
        if k == u8::MAX || label[start] != u32::MAX {
            continue;
        }
        let id = start as u32;
        label[start] = id;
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
                    if grid[j] == k && label[j] == u32::MAX {
                        label[j] = id;
                        stack.push(j);
                    }
                }
            }
        }
        comps[k as usize].push((cnt, x0, y0, x1, y1));
    }
    comps
        .into_iter()
        .map(|mut cs| {
            cs.sort_by(|a, b| b.0.cmp(&a.0));
            let big = cs.first()?.0;
            let total: usize = cs.iter().filter(|c| c.0 * 3 >= big).map(|c| c.0).sum();
            if total < min_hits {
                return None;
            }
            let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
            for c in cs.iter().filter(|c| c.0 * 3 >= big) {
                x0 = x0.min(c.1);
                y0 = y0.min(c.2);
                x1 = x1.max(c.3);
                y1 = y1.max(c.4);
            }
            let s = COARSE_STRIDE as i32;
            let (ax, ay) = (x0 as i32 * s - margin, y0 as i32 * s - margin);
            let (bx, by) = (x1 as i32 * s + s + margin, y1 as i32 * s + s + margin);
            Some((ax, ay, bx - ax, by - ay))
        })
        .collect()
}

/// Centre-line points (px) of colour `k` in a region's BGR bytes (`rect` gives its place in
/// the frame), and the extreme points of the band along its arc (px) for the arc length.
pub struct CentreLine {
    pub points_px: Vec<Point2<f64>>,
    /// First and last ink positions along the arc, on the centre line (px).
    pub ends_px: [Point2<f64>; 2],
    /// Strict-mask pixels found.
    pub mask_pixels: usize,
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

/// Extracts the centre line; `None` when too few pixels of the colour are present.
pub fn centre_line(cls: &Classifier, k: usize, rect: Rect, bgr: &[u8], min_pixels: usize) -> Option<CentreLine> {
    let (rx, ry, rw, _rh) = rect;
    let rw = rw as usize;
    let npx = bgr.len() / 3;
    // Strict pixels (pass 1) and ink weights (pass 2).
    let mut strict = Vec::new();
    let mut ink = Vec::new();
    for i in 0..npx {
        let p = &bgr[i * 3..i * 3 + 3];
        let (x, y) = ((rx as usize + i % rw) as f64, (ry as usize + i / rw) as f64);
        if cls.strict(p[0], p[1], p[2]) == Some(k) {
            strict.push((x, y));
        }
        let w = cls.ink(k, p[0], p[1], p[2]);
        if w > 0.0 {
            ink.push((x, y, w as f64));
        }
    }
    if strict.len() < min_pixels {
        return None;
    }
    // Pass 1: slices across the principal axis.
    let (mean, axis) = pca_axis(&strict);
    let mut bins: std::collections::BTreeMap<i64, (f64, f64, f64)> = std::collections::BTreeMap::new();
    for &(x, y) in &strict {
        let d = Vector2::new(x, y) - mean;
        let t = d.dot(&axis);
        let e = bins.entry(t.floor() as i64).or_insert((0.0, 0.0, 0.0));
        e.0 += x;
        e.1 += y;
        e.2 += 1.0;
    }
    let rough: Vec<Point2<f64>> = bins.values().map(|b| Point2::new(b.0 / b.2, b.1 / b.2)).collect();
    if rough.len() < 5 {
        return None;
    }
    let circle = hyper(&rough).ok()?;
    // Drop gross outliers of pass 1 (stray pixels of the colour) before the band width.
    let mut dist: Vec<f64> = strict.iter().map(|&(x, y)| circle.distance(&Point2::new(x, y)).abs()).collect();
    dist.sort_by(|a, b| a.total_cmp(b));
    let half_width = dist[(dist.len() as f64 * 0.98) as usize].max(1.0) + 1.5;
    // Pass 2: radial bins along the rough circle.
    let centre = circle.centre().filter(|_| circle.curvature_per_mm() * rough_extent(&rough) > 1e-3);
    let mut bins2: std::collections::BTreeMap<i64, [f64; 5]> = std::collections::BTreeMap::new();
    let (foot, tangent) = circle.foot_and_tangent();
    for &(x, y, w) in &ink {
        let p = Point2::new(x, y);
        let d = circle.distance(&p);
        if d.abs() > half_width {
            continue;
        }
        let s = circle.arc_coordinate_mm(&p);
        let e = bins2.entry(s.floor() as i64).or_insert([0.0; 5]);
        match centre {
            Some(c) => {
                let v = p - c;
                let rho = v.norm();
                // Angle relative to the foot direction, so it does not wrap.
                let r0 = foot - c;
                let ang = (r0.x * v.y - r0.y * v.x).atan2(r0.dot(&v));
                e[0] += w * ang;
                // Radius weighted by w/ρ: Σ(w/ρ)·ρ / Σ(w/ρ) = Σw / Σ(w/ρ).
                e[1] += w;
                e[2] += w / rho;
                e[3] += w;
            }
            None => {
                e[0] += w * (p - foot).dot(&tangent);
                e[1] += w * (p - foot).dot(&Vector2::new(-tangent.y, tangent.x));
                e[3] += w;
            }
        }
        e[4] += 1.0;
    }
    if bins2.len() < 5 {
        return None;
    }
    let mut weights: Vec<f64> = bins2.values().map(|b| b[3]).collect();
    weights.sort_by(|a, b| a.total_cmp(b));
    let med = weights[weights.len() / 2];
    let to_point = |b: &[f64; 5]| -> Point2<f64> {
        match centre {
            Some(c) => {
                let ang = b[0] / b[3];
                let rho = b[1] / b[2];
                let r0 = (foot - c).normalize();
                let (s, co) = ang.sin_cos();
                let dir = Vector2::new(r0.x * co - r0.y * s, r0.x * s + r0.y * co);
                c + dir * rho
            }
            None => {
                let n = Vector2::new(-tangent.y, tangent.x);
                foot + tangent * (b[0] / b[3]) + n * (b[1] / b[3])
            }
        }
    };
    let all: Vec<&[f64; 5]> = bins2.values().collect();
    let ends_px = [to_point(all[0]), to_point(all[all.len() - 1])];
    // Keep full bins: partial ones at the ends (and where something hides the band) have a
    // biased centroid.
    let points_px: Vec<Point2<f64>> = bins2.values().filter(|b| b[3] >= 0.6 * med).map(to_point).collect();
    Some(CentreLine { points_px, ends_px, mask_pixels: strict.len() })
}

fn rough_extent(p: &[Point2<f64>]) -> f64 {
    (p[0] - p[p.len() - 1]).norm()
}
