//! A quick, conservative test of "this pixel is nowhere near a grid line of the pattern" for the
//! pixels of one marker region, so that the exact test (undistort the pixel, intersect its ray
//! with the pattern plane: ≈ 0.2 µs) runs only for the pixels it cannot clear.
//!
//! Over a region of a few hundred pixels the pixel → pattern-plane mapping (lens distortion,
//! then a homography) is smooth: it is replaced by its affine map at the region's centre, and
//! the map's departure from that over the region is bounded from its exact values at the
//! region's corners and edge middles (where a smooth map departs most from its tangent map at
//! the centre), doubled, plus 1e-6 mm. A pixel whose affine position lies farther than the
//! test's distance plus that bound from every grid line is certainly not within the distance
//! of one; every other pixel goes to the exact test, whose answer is then the only one used.
//! The result is therefore the exact test's for every pixel — the screen only skips work.
//!
//! [`LocalMap`], the linearised mapping at one pixel, is also what the vertebra outlines' reading
//! maps its pattern-line guard and edge points with.
//!
//! Conventions: pixels (x right, y down, px), pattern-plane coordinates in mm, grid lines at
//! integer multiples of the square size along both plane axes.

use super::board::BoardMap;
use nalgebra::{Matrix2, Point2, Vector2};

/// Pixels → pattern-plane mm near one pixel, linearised: the point there and the Jacobian
/// (by forward differences of one pixel).
#[derive(Debug, Clone)]
pub(super) struct LocalMap {
    at_px: Point2<f64>,
    at_mm: Point2<f64>,
    pub(super) per_px: Matrix2<f64>,
}

impl LocalMap {
    /// The linearisation of `to_mm` (pixel → plane mm) at `px`.
    pub(super) fn of(
        to_mm: impl Fn(Point2<f64>) -> Option<Point2<f64>>,
        px: Point2<f64>,
    ) -> Option<LocalMap> {
        let q = to_mm(px)?;
        let qx = to_mm(px + Vector2::new(1.0, 0.0))?;
        let qy = to_mm(px + Vector2::new(0.0, 1.0))?;
        Some(LocalMap {
            at_px: px,
            at_mm: q,
            per_px: Matrix2::from_columns(&[qx - q, qy - q]),
        })
    }

    /// The linearisation of the board's mapping onto the plane `height_mm` up, at `px`.
    pub(super) fn at(board: &BoardMap, px: Point2<f64>, height_mm: f64) -> Option<LocalMap> {
        LocalMap::of(|p| board.pixel_to_plane_mm(p, height_mm), px)
    }

    pub(super) fn apply(&self, px: Point2<f64>) -> Point2<f64> {
        self.at_mm + self.per_px * (px - self.at_px)
    }
}

/// The affine map of one region and the bound on its error there.
#[derive(Debug, Clone)]
pub(super) struct LineScreen {
    map: LocalMap,
    /// Largest distance (mm) of the exact mapping from the affine one over the region.
    err_mm: f64,
}

impl LineScreen {
    /// The screen of the pixel rectangle (x, y, w, h) under `to_mm` (pixel → plane mm);
    /// `None` when the mapping fails at any of the points it is built from.
    pub(super) fn new(
        to_mm: impl Fn(Point2<f64>) -> Option<Point2<f64>>,
        (x, y, w, h): (i32, i32, i32, i32),
    ) -> Option<LineScreen> {
        let (x0, y0) = (f64::from(x), f64::from(y));
        let (x1, y1) = (f64::from(x + w.max(1) - 1), f64::from(y + h.max(1) - 1));
        let at_px = Point2::new(0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let map = LocalMap::of(&to_mm, at_px)?;
        let (xm, ym) = (at_px.x, at_px.y);
        let mut err: f64 = 0.0;
        for (px, py) in [
            (x0, y0),
            (xm, y0),
            (x1, y0),
            (x0, ym),
            (x1, ym),
            (x0, y1),
            (xm, y1),
            (x1, y1),
        ] {
            let p = Point2::new(px, py);
            err = err.max((to_mm(p)? - map.apply(p)).norm());
        }
        if !err.is_finite() {
            return None;
        }
        Some(LineScreen {
            map,
            err_mm: 2.0 * err + 1e-6,
        })
    }

    /// True when pixel (x, y) certainly lies more than `near` squares (of `square_mm`) from
    /// every grid line, along both plane axes.
    pub(super) fn clear(&self, x: f64, y: f64, square_mm: f64, near: f64) -> bool {
        let q = self.map.apply(Point2::new(x, y));
        let margin = near + self.err_mm / square_mm;
        let (u, v) = (q.x / square_mm, q.y / square_mm);
        (u - u.round()).abs() > margin && (v - v.round()).abs() > margin
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A barrel-distorted, rotated and tilted pixel → mm mapping, far from affine.
    fn warped(p: Point2<f64>) -> Option<Point2<f64>> {
        let (cx, cy) = (960.0, 540.0);
        let (dx, dy) = ((p.x - cx) / 1500.0, (p.y - cy) / 1500.0);
        let r2 = dx * dx + dy * dy;
        let f = 1.0 - 0.25 * r2 + 0.05 * r2 * r2;
        let (ux, uy) = (dx * f, dy * f);
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let w = 1.0 + 0.08 * ux - 0.05 * uy;
        Some(Point2::new(
            80.0 * (c * ux - s * uy) / w,
            80.0 * (s * ux + c * uy) / w,
        ))
    }

    #[test]
    fn a_pixel_the_screen_clears_is_never_near_a_line() {
        // Marker-sized regions across the frame, the corner ones where the warp is strongest;
        // every pixel the screen clears must be farther than `near` from every line under the
        // exact map.
        let (square_mm, near) = (2.0, 0.08);
        let (w, h) = (120, 70);
        let (mut cleared, mut total) = (0usize, 0usize);
        for &(x, y) in &[(0, 0), (900, 500), (1790, 1000), (300, 800)] {
            let rect = (x, y, w, h);
            let screen = LineScreen::new(warped, rect).expect("screen");
            for py in y..y + h {
                for px in x..x + w {
                    let (fx, fy) = (f64::from(px), f64::from(py));
                    total += 1;
                    if !screen.clear(fx, fy, square_mm, near) {
                        continue;
                    }
                    cleared += 1;
                    let q = warped(Point2::new(fx, fy)).expect("mapped");
                    let (u, v) = (q.x / square_mm, q.y / square_mm);
                    assert!(
                        (u - u.round()).abs() >= near && (v - v.round()).abs() >= near,
                        "pixel ({px}, {py}) cleared but within {near} squares of a line"
                    );
                }
            }
        }
        // The screen must also do its job: with no error bound it would clear (1 − 2·0.08)² ≈
        // 71 % of the pixels; most of those must still be cleared.
        eprintln!("cleared {cleared} of {total}");
        assert!(
            cleared as f64 > 0.5 * total as f64,
            "only {cleared} of {total} cleared"
        );
    }

    #[test]
    fn a_failing_mapping_gives_no_screen() {
        let fails_right = |p: Point2<f64>| (p.x < 100.0).then_some(Point2::new(p.x, p.y));
        assert!(LineScreen::new(fails_right, (50, 0, 100, 10)).is_none());
    }
}
