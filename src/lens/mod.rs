//! Pinhole camera with OpenCV's radial–tangential (optionally rational) distortion, or
//! OpenCV's fisheye model.
//!
//! # Lens models
//! - [`LensModel::RadialTangential`] (OpenCV's default; ROS `plumb_bob` with 5 coefficients,
//!   `rational_polynomial` with 8): for the normalised point (x, y) = (X/Z, Y/Z), r² = x² + y²,
//!   x_d = x·(1 + k₁r² + k₂r⁴ + k₃r⁶)/(1 + k₄r² + k₅r⁴ + k₆r⁶) + 2p₁xy + p₂(r² + 2x²), and y_d
//!   alike with p₁ and p₂ exchanged.
//! - [`LensModel::Fisheye`] (`cv::fisheye`; ROS `equidistant`; OpenCV's calibration sample writes
//!   `fisheye_model: 1`): θ = atan r, θ_d = θ(1 + k₁θ² + k₂θ⁴ + k₃θ⁶ + k₄θ⁸),
//!   (x_d, y_d) = (θ_d / r)·(x, y). The four coefficients are kept in `k1` … `k4`; `p1`, `p2`, `k5`,
//!   `k6` are 0.
//!
//! Both map the distorted point to pixels by K: u = fx·x_d + skew·y_d + cx, v = fy·y_d + cy.

use nalgebra::{Isometry3, Matrix2, Matrix3, Point2, Point3, Vector2};
use serde::{Deserialize, Serialize};

/// Which distortion formula the coefficients belong to (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum LensModel {
    /// OpenCV's radial–tangential model (5 or 8 coefficients).
    #[default]
    RadialTangential,
    /// OpenCV's fisheye (equidistant) model, 4 coefficients.
    Fisheye,
}

impl LensModel {
    /// The ROS `distortion_model` name.
    pub fn ros_name(self, rational: bool) -> &'static str {
        match (self, rational) {
            (LensModel::Fisheye, _) => "equidistant",
            (LensModel::RadialTangential, true) => "rational_polynomial",
            (LensModel::RadialTangential, false) => "plumb_bob",
        }
    }
}

/// Lens distortion coefficients in OpenCV's order (k₁, k₂, p₁, p₂, k₃, k₄, k₅, k₆); for the
/// fisheye model k₁ … k₄ of `cv::fisheye`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Distortion {
    /// The formula (radial–tangential unless a file or `--distortion fisheye` says fisheye).
    #[serde(default)]
    pub model: LensModel,
    /// Radial r² coefficient (fisheye: θ² coefficient).
    pub k1: f64,
    /// Radial r⁴ coefficient (fisheye: θ⁴ coefficient).
    pub k2: f64,
    /// Tangential coefficient p₁ (0 for fisheye).
    pub p1: f64,
    /// Tangential coefficient p₂ (0 for fisheye).
    pub p2: f64,
    /// Radial r⁶ coefficient (fisheye: θ⁶ coefficient).
    pub k3: f64,
    /// Rational-model denominator r² coefficient (0 for the 5-coefficient model; fisheye: θ⁸
    /// coefficient).
    pub k4: f64,
    /// Rational-model denominator r⁴ coefficient (0 for the 5-coefficient and fisheye models).
    pub k5: f64,
    /// Rational-model denominator r⁶ coefficient (0 for the 5-coefficient and fisheye models).
    pub k6: f64,
}

impl Distortion {
    /// From OpenCV's coefficient vector of length 4, 5 or 8 (None for other lengths).
    pub fn from_opencv(c: &[f64]) -> Option<Distortion> {
        let g = |i: usize| c.get(i).copied().unwrap_or(0.0);
        matches!(c.len(), 4 | 5 | 8).then(|| Distortion {
            k1: g(0),
            k2: g(1),
            p1: g(2),
            p2: g(3),
            k3: g(4),
            k4: g(5),
            k5: g(6),
            k6: g(7),
            model: LensModel::RadialTangential,
        })
    }

    /// The fisheye model with `cv::fisheye`'s coefficients (k₁, k₂, k₃, k₄).
    pub fn fisheye(k: [f64; 4]) -> Distortion {
        Distortion {
            model: LensModel::Fisheye,
            k1: k[0],
            k2: k[1],
            k3: k[2],
            k4: k[3],
            ..Default::default()
        }
    }

    /// True for OpenCV's fisheye model.
    pub fn is_fisheye(&self) -> bool {
        self.model == LensModel::Fisheye
    }

    /// True when the rational terms k₄…k₆ of the radial–tangential model are used.
    pub fn is_rational(&self) -> bool {
        !self.is_fisheye() && (self.k4 != 0.0 || self.k5 != 0.0 || self.k6 != 0.0)
    }

    /// Coefficients in OpenCV's order: 5 values, or 8 for the rational model; the fisheye
    /// model's 4 (k₁, k₂, k₃, k₄).
    pub fn to_opencv(&self) -> Vec<f64> {
        if self.is_fisheye() {
            return vec![self.k1, self.k2, self.k3, self.k4];
        }
        let mut v = vec![self.k1, self.k2, self.p1, self.p2, self.k3];
        if self.is_rational() {
            v.extend([self.k4, self.k5, self.k6]);
        }
        v
    }

    /// Distorts a normalised image point (x, y) = (X/Z, Y/Z).
    pub fn distort(&self, p: Vector2<f64>) -> Vector2<f64> {
        self.distort_with_jacobian(p).0
    }

    /// Distorted point and its 2 × 2 Jacobian with respect to the undistorted point.
    pub fn distort_with_jacobian(&self, p: Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        if self.is_fisheye() {
            return self.fisheye_with_jacobian(p);
        }
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let r4 = r2 * r2;
        let r6 = r4 * r2;
        let num = 1.0 + self.k1 * r2 + self.k2 * r4 + self.k3 * r6;
        let den = 1.0 + self.k4 * r2 + self.k5 * r4 + self.k6 * r6;
        let radial = num / den;
        let dnum = self.k1 + 2.0 * self.k2 * r2 + 3.0 * self.k3 * r4; // d num / d r²
        let dden = self.k4 + 2.0 * self.k5 * r2 + 3.0 * self.k6 * r4;
        let dradial = (dnum * den - num * dden) / (den * den);
        let xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        // d r² / dx = 2x, d r² / dy = 2y.
        let j = Matrix2::new(
            radial + x * dradial * 2.0 * x + 2.0 * self.p1 * y + self.p2 * 6.0 * x,
            x * dradial * 2.0 * y + 2.0 * self.p1 * x + self.p2 * 2.0 * y,
            y * dradial * 2.0 * x + self.p1 * 2.0 * x + 2.0 * self.p2 * y,
            radial + y * dradial * 2.0 * y + self.p1 * 6.0 * y + 2.0 * self.p2 * x,
        );
        (Vector2::new(xd, yd), j)
    }

    /// Inverts [`Distortion::distort`] by Newton's method (to 1e-14 in normalised units), from
    /// the distorted point itself. `None` if it does not converge (far outside the calibrated
    /// field, where the polynomial folds back).
    pub fn undistort(&self, pd: Vector2<f64>) -> Option<Vector2<f64>> {
        self.undistort_from(pd, pd)
    }

    /// [`Distortion::undistort`] started from `guess` (e.g. the solution at a neighbouring
    /// pixel, which converges in one or two steps).
    ///
    /// A root is accepted only on the distortion's regular branch: positive radial factor and
    /// positive Jacobian determinant. (Past the fold a strongly barrel-distorted model maps far
    /// points back into the image, through the centre; such roots are not the ray seen.)
    pub fn undistort_from(&self, pd: Vector2<f64>, guess: Vector2<f64>) -> Option<Vector2<f64>> {
        if self.is_fisheye() {
            return self.fisheye_undistort(pd);
        }
        let regular = |p: Vector2<f64>, j: &Matrix2<f64>| {
            self.radial_factor(p) > 0.0 && j.determinant() > 0.0
        };
        let mut p = guess;
        for _ in 0..50 {
            let (d, j) = self.distort_with_jacobian(p);
            let r = d - pd;
            if r.norm() < 1e-14 {
                return regular(p, &j).then_some(p);
            }
            let step = j.try_inverse()? * r;
            p -= step;
            if !p.x.is_finite() || !p.y.is_finite() {
                return None;
            }
        }
        let (d, j) = self.distort_with_jacobian(p);
        ((d - pd).norm() < 1e-10 && regular(p, &j)).then_some(p)
    }

    /// θ_d(θ) of the fisheye model and its derivative dθ_d/dθ.
    fn fisheye_theta_d(&self, t: f64) -> (f64, f64) {
        let t2 = t * t;
        let (t4, t6, t8) = (t2 * t2, t2 * t2 * t2, t2 * t2 * t2 * t2);
        (
            t * (1.0 + self.k1 * t2 + self.k2 * t4 + self.k3 * t6 + self.k4 * t8),
            1.0 + 3.0 * self.k1 * t2 + 5.0 * self.k2 * t4 + 7.0 * self.k3 * t6 + 9.0 * self.k4 * t8,
        )
    }

    /// The fisheye model's distorted point and Jacobian: d = s(r)·p with s = θ_d/r, so
    /// ∂d/∂p = s·I + (s'(r)/r)·p·pᵀ.
    fn fisheye_with_jacobian(&self, p: Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        let r = p.norm();
        if r < 1e-10 {
            return (p, Matrix2::identity());
        }
        let t = r.atan();
        let (td, dtd) = self.fisheye_theta_d(t);
        let s = td / r;
        let ds_dr = (dtd / (1.0 + r * r) * r - td) / (r * r);
        let j = Matrix2::identity() * s + p * p.transpose() * (ds_dr / r);
        (p * s, j)
    }

    /// Inverts the fisheye model: θ from θ_d = |p_d| by Newton's method (to 1e-14 rad) on the
    /// regular branch (dθ_d/dθ > 0, 0 ≤ θ < π/2), then p = p_d·tan θ / θ_d.
    ///
    /// Points with θ_d ≥ π/2 are refused: OpenCV's `fisheye::undistortPoints` clamps θ_d to π/2
    /// there and returns a point on another ray, so every OpenCV tool reading the same file
    /// would disagree with any value given (and no calibration observes rays that far out).
    fn fisheye_undistort(&self, pd: Vector2<f64>) -> Option<Vector2<f64>> {
        let td = pd.norm();
        if !td.is_finite() || td >= std::f64::consts::FRAC_PI_2 {
            return None;
        }
        if td < 1e-14 {
            return Some(pd);
        }
        let mut t = td.min(1.5);
        for _ in 0..60 {
            let (f, df) = self.fisheye_theta_d(t);
            if df.is_nan() || df <= 0.0 {
                return None;
            }
            let step = (f - td) / df;
            t -= step;
            if !t.is_finite() || t < 0.0 {
                return None;
            }
            t = t.min(std::f64::consts::FRAC_PI_2 - 1e-9);
            if step.abs() < 1e-14 {
                break;
            }
        }
        let (f, df) = self.fisheye_theta_d(t);
        ((f - td).abs() < 1e-10 && df > 0.0 && t < std::f64::consts::FRAC_PI_2 - 1e-9)
            .then(|| pd * (t.tan() / td))
    }

    /// The radial factor (1 + k₁r² + k₂r⁴ + k₃r⁶) / (1 + k₄r² + k₅r⁴ + k₆r⁶) at p (for the
    /// fisheye model θ_d / r).
    pub fn radial_factor(&self, p: Vector2<f64>) -> f64 {
        if self.is_fisheye() {
            let r = p.norm();
            return if r < 1e-10 {
                1.0
            } else {
                self.fisheye_theta_d(r.atan()).0 / r
            };
        }
        let r2 = p.norm_squared();
        let (r4, r6) = (r2 * r2, r2 * r2 * r2);
        (1.0 + self.k1 * r2 + self.k2 * r4 + self.k3 * r6)
            / (1.0 + self.k4 * r2 + self.k5 * r4 + self.k6 * r6)
    }
}

/// A calibrated camera: intrinsics, distortion and image size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraModel {
    /// Focal length along x (px).
    pub fx_px: f64,
    /// Focal length along y (px).
    pub fy_px: f64,
    /// Principal point, x (px; x right).
    pub cx_px: f64,
    /// Principal point, y (px; y down).
    pub cy_px: f64,
    /// Skew term of the camera matrix (0 for OpenCV's calibrations).
    pub skew_px: f64,
    /// The lens distortion.
    pub distortion: Distortion,
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
}

impl CameraModel {
    /// The 3 × 3 camera matrix K.
    pub fn k(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.fx_px,
            self.skew_px,
            self.cx_px,
            0.0,
            self.fy_px,
            self.cy_px,
            0.0,
            0.0,
            1.0,
        )
    }

    /// Normalised (undistorted) image point → pixel, applying distortion.
    pub fn normalized_to_pixel(&self, p: Vector2<f64>) -> Point2<f64> {
        let d = self.distortion.distort(p);
        Point2::new(
            self.fx_px * d.x + self.skew_px * d.y + self.cx_px,
            self.fy_px * d.y + self.cy_px,
        )
    }

    /// Pixel → distorted normalised point (K⁻¹ only).
    pub fn pixel_to_distorted_normalized(&self, px: Point2<f64>) -> Vector2<f64> {
        let y = (px.y - self.cy_px) / self.fy_px;
        let x = (px.x - self.cx_px - self.skew_px * y) / self.fx_px;
        Vector2::new(x, y)
    }

    /// Pixel → undistorted normalised point (the ray direction (x, y, 1)).
    pub fn pixel_to_normalized(&self, px: Point2<f64>) -> Option<Vector2<f64>> {
        self.distortion
            .undistort(self.pixel_to_distorted_normalized(px))
    }

    /// [`CameraModel::pixel_to_normalized`] with Newton started from `guess` (a nearby
    /// solution); same result, fewer iterations.
    pub fn pixel_to_normalized_from(
        &self,
        px: Point2<f64>,
        guess: Vector2<f64>,
    ) -> Option<Vector2<f64>> {
        self.distortion
            .undistort_from(self.pixel_to_distorted_normalized(px), guess)
    }

    /// Pixel → the pixel an ideal (distortion-free) camera with the same K would see.
    pub fn undistort_pixel(&self, px: Point2<f64>) -> Option<Point2<f64>> {
        let n = self.pixel_to_normalized(px)?;
        Some(Point2::new(
            self.fx_px * n.x + self.skew_px * n.y + self.cx_px,
            self.fy_px * n.y + self.cy_px,
        ))
    }

    /// Projects a point in the camera frame (mm); `None` behind the camera.
    pub fn project_camera(&self, p: Point3<f64>) -> Option<Point2<f64>> {
        (p.z > 0.0).then(|| self.normalized_to_pixel(Vector2::new(p.x / p.z, p.y / p.z)))
    }

    /// Projects a world point through the world → camera pose.
    pub fn project(&self, world_to_camera: &Isometry3<f64>, p: Point3<f64>) -> Option<Point2<f64>> {
        self.project_camera(world_to_camera * p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> CameraModel {
        CameraModel {
            fx_px: 1400.0,
            fy_px: 1390.0,
            cx_px: 955.0,
            cy_px: 545.0,
            skew_px: 0.0,
            distortion: Distortion {
                k1: -0.28,
                k2: 0.09,
                p1: 0.001,
                p2: -0.0005,
                k3: -0.01,
                ..Default::default()
            },
            width_px: 1920,
            height_px: 1080,
        }
    }

    #[test]
    fn undistort_inverts_distort_over_the_image() {
        let c = cam();
        for i in 0..=20 {
            for j in 0..=12 {
                let px = Point2::new(i as f64 * 96.0, j as f64 * 90.0);
                let n = c.pixel_to_normalized(px).unwrap();
                let back = c.normalized_to_pixel(n);
                assert!((back - px).norm() < 1e-9, "{px:?} → {back:?}");
            }
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let d = Distortion {
            k4: 0.1,
            k5: -0.02,
            k6: 0.003,
            ..cam().distortion
        };
        let p = Vector2::new(0.31, -0.22);
        let (_, j) = d.distort_with_jacobian(p);
        let h = 1e-7;
        for c in 0..2 {
            let mut e = Vector2::zeros();
            e[c] = h;
            let fd = (d.distort(p + e) - d.distort(p - e)) / (2.0 * h);
            assert!((j.column(c) - fd).norm() < 1e-7, "column {c}");
        }
    }

    #[test]
    fn fisheye_inverts_and_jacobian_matches_finite_differences() {
        let d = Distortion::fisheye([0.061, -0.014, 0.0052, -0.0011]);
        assert!(!d.is_rational() && d.to_opencv().len() == 4);
        for p in [
            Vector2::new(0.31, -0.22),
            Vector2::new(1.4, 0.9),
            Vector2::new(-2.5, 0.1),
            Vector2::new(1e-12, 0.0),
        ] {
            let back = d.undistort(d.distort(p)).unwrap();
            assert!(
                (back - p).norm() < 1e-9 * (1.0 + p.norm()),
                "{p:?} → {back:?}"
            );
            let (_, j) = d.distort_with_jacobian(p);
            let h = 1e-7;
            for c in 0..2 {
                let mut e = Vector2::zeros();
                e[c] = h;
                let fd = (d.distort(p + e) - d.distort(p - e)) / (2.0 * h);
                assert!((j.column(c) - fd).norm() < 1e-6, "column {c} at {p:?}");
            }
        }
        // θ = atan r: a ray at 60° off axis (r = tan 60°) lands at θ_d ≈ π/3 (1 + k₁θ² …).
        let p = Vector2::new(3f64.sqrt(), 0.0);
        let t = std::f64::consts::FRAC_PI_3;
        let want =
            t * (1.0 + 0.061 * t * t - 0.014 * t.powi(4) + 0.0052 * t.powi(6) - 0.0011 * t.powi(8));
        assert!((d.distort(p).x - want).abs() < 1e-12);
    }

    #[test]
    fn opencv_coefficient_order_round_trips() {
        let d = Distortion::from_opencv(&[1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        assert_eq!((d.p1, d.k3), (3.0, 5.0));
        assert_eq!(d.to_opencv(), vec![1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(
            Distortion::from_opencv(&[1.0; 8])
                .unwrap()
                .to_opencv()
                .len(),
            8
        );
        assert!(Distortion::from_opencv(&[1.0; 6]).is_none());
        assert_eq!(Distortion::from_opencv(&[1.0; 4]).unwrap().k3, 0.0);
    }
}
