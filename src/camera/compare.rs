//! How far apart two camera models project, over the whole image.
//!
//! In the spirit of mrcal's `projection_diff` (mrcal docs, "Differencing"): a grid of pixels is
//! back-projected through model A to rays (points at infinity), the rays are projected through
//! model B, and the pixel distances are reported. Two calibrations of one camera may place
//! their camera frames a small rotation apart (a shift of the principal point traded against a
//! rotation of all board poses), which moves no physical measurement; with `fit_rotation` that
//! implied rotation is fitted first (Levenberg–Marquardt over 3 parameters), as mrcal does.

use super::CameraModel;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DVector, Dyn, OMatrix, Point2, Rotation3, Vector2, Vector3, U3};

/// Result of [`projection_difference`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionDiff {
    /// RMS of the pixel distances over the grid.
    pub rms_px: f64,
    /// Largest pixel distance over the grid.
    pub max_px: f64,
    /// Where the largest distance occurs (pixel of model A).
    pub max_at_px: Point2<f64>,
    /// Fitted rotation A → B as a rotation vector (rad); zero when not fitted.
    pub rotation_rad: Vector3<f64>,
    /// Grid points used (points where A's distortion has no inverse are skipped).
    pub points: usize,
}

/// Grid of `nx × ny` pixel-cell centres over a `w × h` image, corners included at half a
/// cell in.
fn grid(w: u32, h: u32, nx: u32, ny: u32) -> Vec<Point2<f64>> {
    let mut g = Vec::with_capacity((nx * ny) as usize);
    for j in 0..ny {
        for i in 0..nx {
            g.push(Point2::new(
                (i as f64 + 0.5) * w as f64 / nx as f64 - 0.5,
                (j as f64 + 0.5) * h as f64 / ny as f64 - 0.5,
            ));
        }
    }
    g
}

struct RotationFit<'a> {
    b: &'a CameraModel,
    rays: &'a [(Point2<f64>, Vector3<f64>)],
    w: Vector3<f64>,
}

impl RotationFit<'_> {
    fn residuals_at(&self, w: &Vector3<f64>) -> Option<DVector<f64>> {
        let r = Rotation3::new(*w);
        let mut out = DVector::zeros(self.rays.len() * 2);
        for (i, (px, ray)) in self.rays.iter().enumerate() {
            let q = self.b.project_camera((r * ray).into())?;
            out[2 * i] = q.x - px.x;
            out[2 * i + 1] = q.y - px.y;
        }
        Some(out)
    }
}

impl LeastSquaresProblem<f64, Dyn, U3> for RotationFit<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U3>;
    type ParameterStorage = Owned<f64, U3>;

    fn set_params(&mut self, x: &Vector3<f64>) {
        self.w = *x;
    }

    fn params(&self) -> Vector3<f64> {
        self.w
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.residuals_at(&self.w)
    }

    /// Central differences (step 1e-7 rad): the residuals are smooth and this is 3 columns.
    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U3>> {
        let h = 1e-7;
        let mut j = OMatrix::<f64, Dyn, U3>::zeros(self.rays.len() * 2);
        for c in 0..3 {
            let mut e = Vector3::zeros();
            e[c] = h;
            let d =
                (self.residuals_at(&(self.w + e))? - self.residuals_at(&(self.w - e))?) / (2.0 * h);
            j.set_column(c, &d);
        }
        Some(j)
    }
}

/// Compares `b` against `a` on an `nx × ny` grid over a's image. `None` if no grid point can be
/// back-projected through `a` and projected through `b`.
pub fn projection_difference(
    a: &CameraModel,
    b: &CameraModel,
    nx: u32,
    ny: u32,
    fit_rotation: bool,
) -> Option<ProjectionDiff> {
    let rays: Vec<(Point2<f64>, Vector3<f64>)> =
        grid(a.width_px, a.height_px, nx.max(1), ny.max(1))
            .into_iter()
            .filter_map(|p| {
                let n: Vector2<f64> = a.pixel_to_normalized(p)?;
                let ray = Vector3::new(n.x, n.y, 1.0);
                b.project_camera(ray.into()).map(|_| (p, ray))
            })
            .collect();
    if rays.is_empty() {
        return None;
    }
    let mut w = Vector3::zeros();
    if fit_rotation {
        let (fit, report) = LevenbergMarquardt::new().minimize(RotationFit { b, rays: &rays, w });
        if report.termination.was_successful() && fit.residuals().is_some() {
            w = fit.w;
        }
    }
    let r = Rotation3::new(w);
    let (mut sum2, mut max, mut at) = (0.0, 0.0, rays[0].0);
    let mut n = 0;
    for (px, ray) in &rays {
        let Some(q) = b.project_camera((r * ray).into()) else {
            continue;
        };
        let d = (q - px).norm();
        sum2 += d * d;
        n += 1;
        if d > max {
            max = d;
            at = *px;
        }
    }
    (n > 0).then(|| ProjectionDiff {
        rms_px: (sum2 / n as f64).sqrt(),
        max_px: max,
        max_at_px: at,
        rotation_rad: w,
        points: n,
    })
}

/// Compares `b` against `a` on an `nx × ny` grid over a's image, separately for the grid
/// points where `inside` holds and for the others: the implied rotation is fitted on the
/// inside points only, and both parts are measured with it. `None` when no inside point can be
/// compared; the outside part is `None` when no outside point can.
pub fn projection_difference_split(
    a: &CameraModel,
    b: &CameraModel,
    nx: u32,
    ny: u32,
    inside: &dyn Fn(Point2<f64>) -> bool,
) -> Option<(ProjectionDiff, Option<ProjectionDiff>)> {
    let rays: Vec<(Point2<f64>, Vector3<f64>)> =
        grid(a.width_px, a.height_px, nx.max(1), ny.max(1))
            .into_iter()
            .filter_map(|p| {
                let n: Vector2<f64> = a.pixel_to_normalized(p)?;
                let ray = Vector3::new(n.x, n.y, 1.0);
                b.project_camera(ray.into()).map(|_| (p, ray))
            })
            .collect();
    let (inn, out): (Vec<_>, Vec<_>) = rays.into_iter().partition(|(p, _)| inside(*p));
    if inn.is_empty() {
        return None;
    }
    let mut w = Vector3::zeros();
    let (fit, report) = LevenbergMarquardt::new().minimize(RotationFit { b, rays: &inn, w });
    if report.termination.was_successful() && fit.residuals().is_some() {
        w = fit.w;
    }
    let measure = |set: &[(Point2<f64>, Vector3<f64>)]| -> Option<ProjectionDiff> {
        let r = Rotation3::new(w);
        let (mut sum2, mut max, mut at, mut n) = (0.0, 0.0, set.first()?.0, 0);
        for (px, ray) in set {
            let Some(q) = b.project_camera((r * ray).into()) else {
                continue;
            };
            let d = (q - px).norm();
            sum2 += d * d;
            n += 1;
            if d > max {
                max = d;
                at = *px;
            }
        }
        (n > 0).then(|| ProjectionDiff {
            rms_px: (sum2 / n as f64).sqrt(),
            max_px: max,
            max_at_px: at,
            rotation_rad: w,
            points: n,
        })
    };
    Some((measure(&inn)?, measure(&out)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Distortion;

    fn cam() -> CameraModel {
        CameraModel {
            fx_px: 500.0,
            fy_px: 500.0,
            cx_px: 320.0,
            cy_px: 240.0,
            skew_px: 0.0,
            distortion: Distortion {
                k1: -0.2,
                k2: 0.05,
                ..Default::default()
            },
            width_px: 640,
            height_px: 480,
        }
    }

    #[test]
    fn identical_models_differ_by_nothing() {
        let d = projection_difference(&cam(), &cam(), 16, 12, true).unwrap();
        assert!(d.max_px < 1e-9 && d.points == 192, "{d:?}");
    }

    /// A principal-point shift of 1 px is a 1 px difference everywhere without the rotation
    /// fit; with it most is absorbed. A rotation moves a ray by θ(1 + x²) in normalised units,
    /// so over x ∈ [−0.64, 0.64] about 0.11 px RMS remains (the x² term).
    #[test]
    fn principal_point_shift_is_absorbed_by_rotation() {
        let mut b = cam();
        b.cx_px += 1.0;
        b.distortion = Distortion::default();
        let mut a = cam();
        a.distortion = Distortion::default();
        let raw = projection_difference(&a, &b, 16, 12, false).unwrap();
        assert!(
            (raw.rms_px - 1.0).abs() < 1e-9 && (raw.max_px - 1.0).abs() < 1e-9,
            "{raw:?}"
        );
        let fit = projection_difference(&a, &b, 16, 12, true).unwrap();
        assert!(
            fit.rms_px < 0.15 && fit.rms_px > 0.05,
            "fitted rms {} px",
            fit.rms_px
        );
        // θ ≈ −(1 px / fx) / (1 + mean x²) ≈ −0.0018 rad about the y axis.
        assert!(
            fit.rotation_rad.y < -0.0015 && fit.rotation_rad.y > -0.0020,
            "rotation {:?}",
            fit.rotation_rad
        );
    }
}
