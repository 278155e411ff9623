//! Colours painted on a plane, as functions of plane coordinates in mm.

use super::Colour;
use crate::camera::BoardGeometry;
use nalgebra::Point2;

/// A colour as a function of plane coordinates (x, y) in mm; `None` where the plane is absent
/// (the ray passes on to what lies behind).
pub trait PlanePattern: Send + Sync {
    /// The colour at plane point `xy_mm`, or `None` where the plane is absent.
    fn colour_at(&self, xy_mm: Point2<f64>) -> Option<Colour>;
}

/// One colour over an axis-aligned rectangle, or over the whole plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uniform {
    /// The colour painted.
    pub colour: Colour,
    /// `(min, max)` corners in mm; `None` = unbounded.
    pub extent_mm: Option<(Point2<f64>, Point2<f64>)>,
}

impl Uniform {
    /// The whole plane in one colour.
    pub fn infinite(colour: Colour) -> Uniform {
        Uniform {
            colour,
            extent_mm: None,
        }
    }
}

impl PlanePattern for Uniform {
    fn colour_at(&self, p: Point2<f64>) -> Option<Colour> {
        match self.extent_mm {
            Some((a, b)) if !(p.x >= a.x && p.x <= b.x && p.y >= a.y && p.y <= b.y) => None,
            _ => Some(self.colour),
        }
    }
}

/// A closure as a pattern: `FnPattern(|p| ...)`.
pub struct FnPattern<F>(pub F);

impl<F> PlanePattern for FnPattern<F>
where
    F: Fn(Point2<f64>) -> Option<Colour> + Send + Sync,
{
    fn colour_at(&self, p: Point2<f64>) -> Option<Colour> {
        (self.0)(p)
    }
}

/// A printed checkerboard in its board frame ([`BoardGeometry`]'s conventions): squares span
/// x ∈ [−s, inner_cols·s], y ∈ [−s, inner_rows·s]; the square whose top-left corner is the
/// origin is `dark`. A `light` quiet zone of `margin_mm` surrounds the squares; beyond it the
/// pattern is absent (`None`), or `light` everywhere when `margin_mm` is infinite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checkerboard {
    /// The board's corner grid and square size.
    pub board: BoardGeometry,
    /// Width of the `light` quiet zone around the squares (mm; infinite = light everywhere).
    pub margin_mm: f64,
    /// Colour of the dark squares.
    pub dark: Colour,
    /// Colour of the light squares and the quiet zone.
    pub light: Colour,
}

impl Checkerboard {
    /// Black on white with a one-square white margin (what OpenCV's detectors expect).
    pub fn new(board: BoardGeometry) -> Checkerboard {
        Checkerboard {
            board,
            margin_mm: board.square_mm,
            dark: Colour::grey(0.08),
            light: Colour::grey(0.92),
        }
    }
}

impl PlanePattern for Checkerboard {
    fn colour_at(&self, p: Point2<f64>) -> Option<Colour> {
        let s = self.board.square_mm;
        let (x1, y1) = (
            self.board.inner_cols as f64 * s,
            self.board.inner_rows as f64 * s,
        );
        let m = self.margin_mm;
        if p.x < -s - m || p.y < -s - m || p.x > x1 + m || p.y > y1 + m {
            return None;
        }
        if p.x < -s || p.y < -s || p.x >= x1 || p.y >= y1 {
            return Some(self.light);
        }
        let a = (p.x / s).floor() as i64;
        let b = (p.y / s).floor() as i64;
        Some(if (a + b).rem_euclid(2) == 0 {
            self.dark
        } else {
            self.light
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkerboard_squares_and_margin() {
        let b = BoardGeometry::new(3, 2, 10.0).unwrap();
        let c = Checkerboard::new(b);
        let at = |x, y| c.colour_at(Point2::new(x, y));
        assert_eq!(at(5.0, 5.0), Some(c.dark));
        assert_eq!(at(15.0, 5.0), Some(c.light));
        assert_eq!(
            at(-5.0, -5.0),
            Some(c.dark),
            "outer square diagonal to the origin square"
        );
        assert_eq!(at(25.0, 5.0), Some(c.dark), "square (2, 0)");
        assert_eq!(at(25.0, 15.0), Some(c.light), "last square (2, 1)");
        assert_eq!(at(-15.0, 0.0), Some(c.light), "margin");
        assert_eq!(at(-25.0, 0.0), None, "beyond the margin");
        let u = Uniform {
            colour: Colour::WHITE,
            extent_mm: Some((Point2::new(0.0, 0.0), Point2::new(1.0, 1.0))),
        };
        assert!(
            u.colour_at(Point2::new(0.5, 0.5)).is_some()
                && u.colour_at(Point2::new(2.0, 0.5)).is_none()
        );
    }
}
