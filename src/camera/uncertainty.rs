//! Parameter covariance of a calibration and the projection uncertainty it implies, in the
//! spirit of mrcal ("Projection uncertainty", mrcal docs).
//!
//! # Covariance
//! The calibration minimises Σ‖rᵢ‖² over θ = (free intrinsics, and each view's rvec, tvec).
//! With J = ∂r/∂θ at the optimum (from `projectPoints`' Jacobians, [`crate::cv::Projection`]) and
//! the residual variance σ² = Σ‖rᵢ‖² / (N − P) (N residual components, P parameters — OpenCV's
//! own estimate for `stdDeviationsIntrinsics`), Cov(θ) = σ²·(JᵀJ)⁻¹. JᵀJ has an intrinsic block
//! A, a 6 × 6 block Dᵥ per view and couplings Bᵥ (intrinsics × view v); the intrinsic block of
//! the inverse is S⁻¹ with the Schur complement S = A − Σᵥ Bᵥ Dᵥ⁻¹ Bᵥᵀ, so no P × P matrix is
//! formed.
//!
//! # Projection uncertainty
//! A point is fixed by a pixel q and a working distance z (depth along the optical axis, mm):
//! p = z·(x, y, 1) with (x, y) the ray of q through the calibrated model. Its position in each
//! view's board frame, bᵥ = Rᵥᵀ(p − tᵥ), is what the data pin down; a perturbed calibration θ'
//! sees it at p' = (1/n)·Σᵥ (Rᵥ' bᵥ + tᵥ') (mrcal's mean over the frames) and projects it to
//! q' = π(p'; intrinsics'). With G = ∂q'/∂θ, Var(q') = G·Cov(θ)·Gᵀ, computed as
//! σ²·(u S⁻¹ uᵀ + Σᵥ gᵥ Dᵥ⁻¹ gᵥᵀ) with gᵥ = ∂q'/∂poseᵥ and u = gᵢ − Σᵥ gᵥ Dᵥ⁻¹ Bᵥᵀ. The map
//! reports √λ_max of that 2 × 2 covariance (the 1σ uncertainty in the worst direction, px), and
//! in mm at the working distance (px · z / fx).
//!
//! Checked against the scatter of repeated calibrations on synthetic truth
//! (`tests/it/calibrate_uncertainty.rs`).

use super::calibrate::CalibrationOptions;
use super::region::ObservedRegion;
use super::CameraModel;
use crate::cv::{self, CvError};
use nalgebra::{DMatrix, DVector, Matrix2, Matrix6, Point2, Rotation3, Vector3};

/// σ²·(JᵀJ)⁻¹ of a calibration, kept in blocks (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Covariance {
    /// Names of the free intrinsic parameters (fx, fy, cx, cy, k1, …).
    pub names: Vec<&'static str>,
    /// Each free parameter as (column of [`crate::cv::Projection::jacobian`], weight) terms.
    combos: Vec<Vec<(usize, f64)>>,
    /// Residual variance σ² (px²).
    pub sigma2_px2: f64,
    /// Residual components N (x and y of every point used: 2 per point).
    pub residuals: usize,
    /// Parameters P estimated: the free intrinsics and 6 per view pose.
    pub parameters: usize,
    s_inv: DMatrix<f64>,
    d_inv: Vec<Matrix6<f64>>,
    b: Vec<DMatrix<f64>>,
    /// Columns of the distortion coefficients in the Projection Jacobian.
    n_dist: usize,
}

/// One free intrinsic as a combination of the Jacobian's columns: (column, factor) pairs.
type ColumnCombo = Vec<(usize, f64)>;

/// The free intrinsics of a calibration and how each maps to the Jacobian's columns.
fn free_intrinsics(
    camera: &CameraModel,
    opts: &CalibrationOptions,
) -> (Vec<&'static str>, Vec<ColumnCombo>, usize) {
    let f = &opts.flags;
    let mut names = Vec::new();
    let mut combos = Vec::new();
    let mut add = |n: &'static str, c: ColumnCombo| {
        names.push(n);
        combos.push(c);
    };
    let fisheye = camera.distortion.is_fisheye();
    if f.fix_aspect_ratio && !fisheye {
        add("fx", vec![(0, 1.0), (1, camera.fy_px / camera.fx_px)]);
    } else {
        add("fx", vec![(0, 1.0)]);
        add("fy", vec![(1, 1.0)]);
    }
    if !f.fix_principal_point {
        add("cx", vec![(2, 1.0)]);
        add("cy", vec![(3, 1.0)]);
    }
    let nd;
    if fisheye {
        nd = 4;
        for (i, n) in ["k1", "k2", "k3", "k4"].iter().enumerate() {
            add(n, vec![(4 + i, 1.0)]);
        }
    } else {
        nd = if camera.distortion.is_rational() || f.rational {
            8
        } else {
            5
        };
        add("k1", vec![(4, 1.0)]);
        add("k2", vec![(5, 1.0)]);
        if !f.zero_tangent {
            add("p1", vec![(6, 1.0)]);
            add("p2", vec![(7, 1.0)]);
        }
        if !f.fix_k3 {
            add("k3", vec![(8, 1.0)]);
        }
        if nd == 8 {
            add("k4", vec![(9, 1.0)]);
            add("k5", vec![(10, 1.0)]);
            add("k6", vec![(11, 1.0)]);
        }
    }
    (names, combos, nd)
}

fn intrinsic_part(j: &DMatrix<f64>, combos: &[Vec<(usize, f64)>]) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(j.nrows(), combos.len());
    for (c, terms) in combos.iter().enumerate() {
        for &(col, w) in terms {
            if col < j.ncols() {
                let add = j.column(col) * w;
                let mut dst = out.column_mut(c);
                dst += add;
            }
        }
    }
    out
}

fn pose_part(j: &DMatrix<f64>, n_dist: usize) -> DMatrix<f64> {
    j.columns(4 + n_dist, 6).into_owned()
}

/// The covariance of a calibration from each view's Jacobian rows and residuals of the points
/// used (as [`crate::cv::project_points_jacobian`] orders the columns). `None` when JᵀJ is
/// singular or there are no more residuals than parameters.
pub fn covariance(
    camera: &CameraModel,
    opts: &CalibrationOptions,
    jacobians: &[DMatrix<f64>],
    residuals: &[DVector<f64>],
) -> Option<Covariance> {
    let (names, combos, n_dist) = free_intrinsics(camera, opts);
    let m = names.len();
    let mut a = DMatrix::<f64>::zeros(m, m);
    let mut bs = Vec::with_capacity(jacobians.len());
    let mut d_inv = Vec::with_capacity(jacobians.len());
    let mut ss = 0.0;
    let mut n_res = 0;
    for (j, r) in jacobians.iter().zip(residuals) {
        let ji = intrinsic_part(j, &combos);
        let jp = pose_part(j, n_dist);
        a += ji.transpose() * &ji;
        let b = ji.transpose() * &jp;
        let d: Matrix6<f64> = Matrix6::from_iterator((jp.transpose() * &jp).iter().copied());
        d_inv.push(d.try_inverse()?);
        bs.push(b);
        ss += r.norm_squared();
        n_res += r.len();
    }
    let p = m + 6 * jacobians.len();
    if n_res <= p {
        return None;
    }
    let mut s = a;
    for (b, di) in bs.iter().zip(&d_inv) {
        let dm = DMatrix::from_iterator(6, 6, di.iter().copied());
        s -= b * dm * b.transpose();
    }
    let s_inv = s.try_inverse()?;
    if s_inv.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(Covariance {
        names,
        combos,
        sigma2_px2: ss / (n_res - p) as f64,
        residuals: n_res,
        parameters: p,
        s_inv,
        d_inv,
        b: bs,
        n_dist,
    })
}

impl Covariance {
    /// Standard deviation of a free intrinsic parameter by name (`None` if it was fixed).
    pub fn std_dev(&self, name: &str) -> Option<f64> {
        let i = self.names.iter().position(|n| *n == name)?;
        Some((self.sigma2_px2 * self.s_inv[(i, i)]).max(0.0).sqrt())
    }

    /// Covariance of the free intrinsics (σ²·S⁻¹), in [`Covariance::names`] order.
    pub fn intrinsics(&self) -> DMatrix<f64> {
        &self.s_inv * self.sigma2_px2
    }
}

/// A map of the 1σ projection uncertainty over the image.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertaintyMap {
    /// Grid points along the image width.
    pub nx: u32,
    /// Grid points along the image height.
    pub ny: u32,
    /// Depth of the points (mm).
    pub distance_mm: f64,
    /// Grid pixel centres, row-major.
    pub points_px: Vec<Point2<f64>>,
    /// √λ_max of the projection covariance at each grid point (px); NaN where the pixel cannot
    /// be back-projected.
    pub sigma_px: Vec<f64>,
    /// Whether each grid point is inside the observed region.
    pub inside: Vec<bool>,
    /// Worst value inside the observed region, and where.
    pub worst_inside_px: f64,
    /// Where the worst value inside the observed region is (px).
    pub worst_inside_at_px: Point2<f64>,
    /// Worst value over the whole grid.
    pub worst_px: f64,
    /// mm per px at the working distance (z / fx).
    pub mm_per_px: f64,
}

impl UncertaintyMap {
    /// The value at the grid point nearest `q`.
    pub fn at(&self, q: Point2<f64>) -> f64 {
        let i = self
            .points_px
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - q).norm().total_cmp(&(b.1 - q).norm()))
            .map_or(0, |(i, _)| i);
        self.sigma_px[i]
    }
}

/// The 2 × 2 covariance of the projection of the points `pixels` at depth `distance_mm`,
/// for a calibration with `poses` (board → camera rvec, tvec in mm) and covariance `cov`.
/// `None` entries: pixels that cannot be back-projected.
pub fn projection_covariances(
    camera: &CameraModel,
    cov: &Covariance,
    poses: &[(Vector3<f64>, Vector3<f64>)],
    distance_mm: f64,
    pixels: &[Point2<f64>],
) -> Result<Vec<Option<Matrix2<f64>>>, CvError> {
    let n = poses.len();
    let valid: Vec<Option<Vector3<f64>>> = pixels
        .iter()
        .map(|q| {
            camera
                .pixel_to_normalized(*q)
                .map(|r| Vector3::new(r.x, r.y, 1.0) * distance_mm)
        })
        .collect();
    let pts: Vec<Vector3<f64>> = valid.iter().flatten().copied().collect();
    let m = cov.names.len();
    // u accumulates gᵢ − Σ gᵥ Dᵥ⁻¹ Bᵥᵀ (2 × m per point), w accumulates Σ gᵥ Dᵥ⁻¹ gᵥᵀ.
    let mut u: Vec<DMatrix<f64>> = vec![DMatrix::zeros(2, m); pts.len()];
    let mut w: Vec<Matrix2<f64>> = vec![Matrix2::zeros(); pts.len()];
    for (v, (rvec, tvec)) in poses.iter().enumerate() {
        let r = Rotation3::new(*rvec);
        let board: Vec<nalgebra::Point3<f64>> = pts
            .iter()
            .map(|p| (r.inverse() * (p - tvec)).into())
            .collect();
        let proj = cv::project_points_jacobian(camera, &board, rvec, tvec)?;
        let ji = intrinsic_part(&proj.jacobian, &cov.combos);
        let jp = pose_part(&proj.jacobian, cov.n_dist) / n as f64;
        let dm = DMatrix::from_iterator(6, 6, cov.d_inv[v].iter().copied());
        let h_all = &jp * &dm * cov.b[v].transpose(); // 2N × m
        let g_d = &jp * &dm; // 2N × 6
        for k in 0..pts.len() {
            let rows = 2 * k..2 * k + 2;
            if v == 0 {
                u[k] += ji.rows(rows.start, 2);
            }
            u[k] -= h_all.rows(rows.start, 2);
            let gd = g_d.rows(rows.start, 2);
            let g = jp.rows(rows.start, 2);
            let c = gd * g.transpose();
            w[k] += Matrix2::new(c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]);
        }
    }
    let mut out = Vec::with_capacity(pixels.len());
    let mut k = 0;
    for v in &valid {
        if v.is_some() {
            let c = &u[k] * &cov.s_inv * u[k].transpose();
            let total =
                (Matrix2::new(c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]) + w[k]) * cov.sigma2_px2;
            out.push(Some(total));
            k += 1;
        } else {
            out.push(None);
        }
    }
    Ok(out)
}

/// √ of the largest eigenvalue of a symmetric 2 × 2 matrix.
pub fn worst_sigma(c: &Matrix2<f64>) -> f64 {
    let (a, b, d) = (c[(0, 0)], 0.5 * (c[(0, 1)] + c[(1, 0)]), c[(1, 1)]);
    let tr = 0.5 * (a + d);
    let disc = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    (tr + disc).max(0.0).sqrt()
}

/// The uncertainty map on an `nx × ny` grid of cell centres over the image.
pub fn projection_uncertainty_map(
    camera: &CameraModel,
    cov: &Covariance,
    poses: &[(Vector3<f64>, Vector3<f64>)],
    distance_mm: f64,
    (nx, ny): (u32, u32),
    region: &ObservedRegion,
) -> Result<UncertaintyMap, CvError> {
    let (w, h) = (camera.width_px as f64, camera.height_px as f64);
    let points_px: Vec<Point2<f64>> = (0..ny)
        .flat_map(|j| {
            (0..nx).map(move |i| {
                Point2::new(
                    (i as f64 + 0.5) * w / nx as f64 - 0.5,
                    (j as f64 + 0.5) * h / ny as f64 - 0.5,
                )
            })
        })
        .collect();
    let covs = projection_covariances(camera, cov, poses, distance_mm, &points_px)?;
    let sigma_px: Vec<f64> = covs
        .iter()
        .map(|c| c.as_ref().map_or(f64::NAN, worst_sigma))
        .collect();
    let inside: Vec<bool> = points_px.iter().map(|p| region.contains(*p)).collect();
    let (mut wi, mut wat) = (0.0f64, points_px[0]);
    let mut worst = 0.0f64;
    for ((s, p), ins) in sigma_px.iter().zip(&points_px).zip(&inside) {
        if !s.is_finite() {
            continue;
        }
        worst = worst.max(*s);
        if *ins && *s > wi {
            wi = *s;
            wat = *p;
        }
    }
    Ok(UncertaintyMap {
        nx,
        ny,
        distance_mm,
        points_px,
        sigma_px,
        inside,
        worst_inside_px: wi,
        worst_inside_at_px: wat,
        worst_px: worst,
        mm_per_px: distance_mm / camera.fx_px,
    })
}
