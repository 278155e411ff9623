//! Checkerboard calibration target geometry.
//!
//! # Conventions
//! - `inner_cols × inner_rows` counts **inner corners** (OpenCV's `patternSize`): a 9 × 6 board
//!   has 10 × 7 squares.
//! - Board frame: origin at the first inner corner, x along a row (towards increasing column),
//!   y along a column, z = 0 on the board; millimetres. Corner (c, r) is at
//!   (c·square_mm, r·square_mm, 0).
//! - Corner order is OpenCV's: row-major, `index = r · inner_cols + c`, the order of
//!   `findChessboardCorners` and of the object points in OpenCV's calibration samples.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// A board specification that cannot be used.
#[derive(Debug, Error, PartialEq)]
pub enum BoardError {
    /// The spec is not `<cols>x<rows>` (two integers separated by `x`, `X` or `×`).
    #[error("invalid board '{given}': expected <cols>x<rows> inner corners, e.g. 9x6")]
    Syntax {
        /// The spec as given.
        given: String,
    },
    /// A corner count is below 2 or above 1000.
    #[error("invalid board {cols}x{rows}: need at least 2 inner corners in each direction and at most 1000")]
    Size {
        /// Inner corners along a row, as given.
        cols: u32,
        /// Inner corners along a column, as given.
        rows: u32,
    },
    /// The square side (mm, the value carried) is not finite or not positive.
    #[error("invalid parameter square_mm = {0}: must be finite and > 0")]
    Square(f64),
}

/// A checkerboard: inner-corner counts and square side.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoardGeometry {
    /// Inner corners along a row (OpenCV's `patternSize.width`).
    pub inner_cols: u32,
    /// Inner corners along a column (OpenCV's `patternSize.height`).
    pub inner_rows: u32,
    /// Side of one square (mm).
    pub square_mm: f64,
}

impl BoardGeometry {
    /// Validated board.
    pub fn new(
        inner_cols: u32,
        inner_rows: u32,
        square_mm: f64,
    ) -> Result<BoardGeometry, BoardError> {
        if !(2..=1000).contains(&inner_cols) || !(2..=1000).contains(&inner_rows) {
            return Err(BoardError::Size {
                cols: inner_cols,
                rows: inner_rows,
            });
        }
        if !(square_mm.is_finite() && square_mm > 0.0) {
            return Err(BoardError::Square(square_mm));
        }
        Ok(BoardGeometry {
            inner_cols,
            inner_rows,
            square_mm,
        })
    }

    /// Parses `"<cols>x<rows>"` (inner corners; `x` or `X` or `×`).
    pub fn parse(spec: &str, square_mm: f64) -> Result<BoardGeometry, BoardError> {
        let (c, r) = BoardSize::from_str(spec)?.into();
        BoardGeometry::new(c, r, square_mm)
    }

    /// Number of inner corners.
    pub fn corner_count(&self) -> usize {
        (self.inner_cols * self.inner_rows) as usize
    }

    /// Inner-corner positions in the board frame (mm), OpenCV's order.
    pub fn object_points_mm(&self) -> Vec<Point3<f64>> {
        let s = self.square_mm;
        (0..self.inner_rows)
            .flat_map(|r| {
                (0..self.inner_cols).map(move |c| Point3::new(c as f64 * s, r as f64 * s, 0.0))
            })
            .collect()
    }

    /// Outer corners of the squared area (one square beyond the inner corners), board frame.
    pub fn outline_mm(&self) -> [Point3<f64>; 4] {
        let s = self.square_mm;
        let (x1, y1) = (self.inner_cols as f64 * s, self.inner_rows as f64 * s);
        [
            Point3::new(-s, -s, 0.0),
            Point3::new(x1, -s, 0.0),
            Point3::new(x1, y1, 0.0),
            Point3::new(-s, y1, 0.0),
        ]
    }

    /// Centre of the inner-corner grid, board frame.
    pub fn centre_mm(&self) -> Point3<f64> {
        let s = self.square_mm;
        Point3::new(
            (self.inner_cols - 1) as f64 * s / 2.0,
            (self.inner_rows - 1) as f64 * s / 2.0,
            0.0,
        )
    }
}

/// `<cols>x<rows>` as typed on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoardSize(pub u32, pub u32);

impl From<BoardSize> for (u32, u32) {
    fn from(b: BoardSize) -> (u32, u32) {
        (b.0, b.1)
    }
}

impl FromStr for BoardSize {
    type Err = BoardError;
    fn from_str(s: &str) -> Result<BoardSize, BoardError> {
        let err = || BoardError::Syntax {
            given: s.to_string(),
        };
        let t = s.trim().to_lowercase().replace('×', "x");
        let (a, b) = t.split_once('x').ok_or_else(err)?;
        let c: u32 = a.trim().parse().map_err(|_| err())?;
        let r: u32 = b.trim().parse().map_err(|_| err())?;
        Ok(BoardSize(c, r))
    }
}

impl fmt::Display for BoardSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.0, self.1)
    }
}

impl fmt::Display for BoardGeometry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}x{} inner corners, {} mm squares",
            self.inner_cols, self.inner_rows, self.square_mm
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_orders_corners_like_opencv() {
        let b = BoardGeometry::parse("9x6", 25.0).unwrap();
        let p = b.object_points_mm();
        assert_eq!(p.len(), 54);
        assert_eq!(
            p[1],
            Point3::new(25.0, 0.0, 0.0),
            "second corner is along the row"
        );
        assert_eq!(
            p[9],
            Point3::new(0.0, 25.0, 0.0),
            "second row starts at y = square"
        );
        assert_eq!(
            BoardGeometry::parse("4 X 3", 1.0).unwrap().corner_count(),
            12
        );
        assert!(matches!(
            BoardGeometry::parse("9by6", 1.0),
            Err(BoardError::Syntax { .. })
        ));
        assert_eq!(
            BoardGeometry::parse("1x6", 1.0),
            Err(BoardError::Size { cols: 1, rows: 6 })
        );
        assert_eq!(
            BoardGeometry::parse("9x6", -2.0),
            Err(BoardError::Square(-2.0))
        );
    }
}
