//! Joint-chain fit: the markers of one module's adjacent joints fitted together, joined by
//! the straight vertebrae between them.
//!
//! The module is a chain (Section 2.2, Fig. 2.3; the same chain the synthetic renderer
//! draws): joint i is a constant-curvature arc of length Lᵢ starting at Sᵢ in direction φᵢ,
//! the vertebra after it is a straight segment of length g, so
//! φᵢ₊₁ = φᵢ + κᵢ·Lᵢ and Sᵢ₊₁ = Eᵢ + g·(cos φᵢ₊₁, sin φᵢ₊₁) with Eᵢ the end of joint i.
//! Each marker lies centred on its joint (`marker_length_mm` of the `length_mm`, rig.toml).
//!
//! Why: a short marker fixes its own curvature poorly — for N points over a length L with
//! noise σ the bend angle θ = κL has σ_θ ≈ 26.8·σ/(L√N) but the direction of the tangent at the
//! marker's middle only ≈ 3.5·σ/(L√N). In the chain, the tangent at joint i's middle differs
//! from joint i+1's by (θᵢ + θᵢ₊₁)/2, and the middle of marker i+1 sits off marker i's tangent
//! by ≈ (Lᵢ/2 + g)·θᵢ, so the bend angles follow from the well-determined tangents and
//! positions, 5 mm of vertebra acting as a lever. On the 3-joint × 3 mm synthetic modules this
//! is what brings the hard conditions' error under 0.6° (scripts/bench_results.md).
//!
//! Parameters: S₁ (2), φ₁, κ₁…κₙ (signed: positive turns counter-clockwise in the points'
//! frame) and, when `free_gap`, g. Residuals: every centre-line point's signed orthogonal
//! distance to its joint's circle (Karimäki's form via [`Circle::distance`], finite for κ = 0),
//! and per marker the arc coordinate of the midpoint of its extracted ends minus the marker's
//! middle (Lᵢ/2 from Sᵢ), weighted by σ_points/`along_sigma_mm`. The along-arc term is what
//! ties a marker to its place on the chain; without it a marker could slide along its circle.
//! Minimised by Levenberg–Marquardt (`levenberg-marquardt` crate) with a forward-difference
//! Jacobian; written here because no crate fits kinematic chains of arcs.
//!
//! # Conventions
//! Points in mm in any right-handed planar frame; angles in radians; markers base → tip.

use super::{Circle, FitError};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn, Point2, Vector2, Vector4};

/// A marker's centre-line points and its two extracted ends (mm), owned: the data a
/// [`ChainMarker`] borrows.
pub type MarkerTrace = (Vec<Point2<f64>>, [Point2<f64>; 2]);

/// One marker of the chain, base first.
#[derive(Debug, Clone, Copy)]
pub struct ChainMarker<'a> {
    /// Centre-line points (mm), any order.
    pub points: &'a [Point2<f64>],
    /// The marker's two extracted ends (mm), any order.
    pub ends: [Point2<f64>; 2],
    /// Joint length L (mm).
    pub length_mm: f64,
    /// Marker length L_cur (mm), centred on the joint.
    pub marker_length_mm: f64,
    /// The marker's own circle fit (start values).
    pub start: Circle,
}

/// Settings of the chain fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainSettings {
    /// Vertebra length g between adjacent joints (mm); the start value when `free_gap`.
    pub vertebra_length_mm: f64,
    /// Standard uncertainty of a marker's middle along its arc, from its extracted ends (mm).
    pub along_sigma_mm: f64,
    /// Fit g as well (one value for the whole chain).
    pub free_gap: bool,
}

/// The result of a chain fit. Non-convergence is reported, not an error.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainFit {
    /// Signed curvature per joint (1/mm).
    pub kappa_per_mm: Vec<f64>,
    /// Standard uncertainty of each κ (1/mm), residual correlation along the arcs included.
    pub kappa_sigma_per_mm: Vec<f64>,
    /// Each joint's circle on the fitted chain.
    pub circles: Vec<Circle>,
    /// RMS orthogonal distance of each marker's points to its chain circle (mm).
    pub rms_mm: Vec<f64>,
    /// Each marker's middle (from its ends) minus its place on the chain, along the arc (mm).
    pub along_offset_mm: Vec<f64>,
    /// Vertebra length used or fitted (mm).
    pub gap_mm: f64,
    /// True when the Levenberg–Marquardt solve converged.
    pub converged: bool,
    /// How the solve ended (levenberg-marquardt's termination reason).
    pub termination: String,
}

/// Start point and direction of every joint, and the vertebra after the last.
fn chain_geometry(p: &DVector<f64>, joints: &[(f64, f64)], gap: f64) -> Vec<(Point2<f64>, f64)> {
    let mut s = Point2::new(p[0], p[1]);
    let mut phi = p[2];
    let mut out = Vec::with_capacity(joints.len());
    for (i, &(len, _)) in joints.iter().enumerate() {
        out.push((s, phi));
        let k = p[3 + i];
        let e = s + rotate(arc_local(len, k), phi);
        phi += k * len;
        s = e + Vector2::new(phi.cos(), phi.sin()) * gap;
    }
    out
}

/// Point at arc length `s` of an arc leaving the origin along +x with curvature `k`, finite
/// for k → 0: (sin ks / k, (1 − cos ks) / k) = s·(sinc ks, (ks/2)·sinc²(ks/2)).
fn arc_local(s: f64, k: f64) -> Vector2<f64> {
    let sinc = |a: f64| {
        if a.abs() < 1e-8 {
            1.0 - a * a / 6.0
        } else {
            a.sin() / a
        }
    };
    let a = k * s;
    let h = sinc(a / 2.0);
    Vector2::new(s * sinc(a), s * (a / 2.0) * h * h)
}

fn rotate(v: Vector2<f64>, phi: f64) -> Vector2<f64> {
    let (sn, cs) = phi.sin_cos();
    Vector2::new(cs * v.x - sn * v.y, sn * v.x + cs * v.y)
}

/// The circle through `s` tangent to direction `phi` with signed curvature `k`: in the
/// normalised algebraic form with origin `s`, A = k/2, (B, C) = (sin φ, −cos φ), D = 0.
fn joint_circle(s: Point2<f64>, phi: f64, k: f64) -> Circle {
    Circle {
        origin: s,
        coeffs: Vector4::new(0.5 * k, phi.sin(), -phi.cos(), 0.0),
    }
}

struct Problem {
    /// Per marker: points relative to `origin`.
    points: Vec<Vec<Point2<f64>>>,
    /// Per marker: midpoint of the ends, relative to `origin`.
    mids: Vec<Point2<f64>>,
    /// Per joint: (L, marker length).
    joints: Vec<(f64, f64)>,
    gap_fixed: f64,
    free_gap: bool,
    along_weight: f64,
    p: DVector<f64>,
    n_res: usize,
}

impl Problem {
    fn gap(&self, p: &DVector<f64>) -> f64 {
        if self.free_gap {
            p[3 + self.joints.len()]
        } else {
            self.gap_fixed
        }
    }

    fn circles(&self, p: &DVector<f64>) -> Vec<Circle> {
        chain_geometry(p, &self.joints, self.gap(p))
            .into_iter()
            .enumerate()
            .map(|(i, (s, phi))| joint_circle(s, phi, p[3 + i]))
            .collect()
    }

    fn eval(&self, p: &DVector<f64>) -> DVector<f64> {
        let circles = self.circles(p);
        let mut r = DVector::zeros(self.n_res);
        let mut k = 0;
        for (i, c) in circles.iter().enumerate() {
            for q in &self.points[i] {
                r[k] = c.distance(q);
                k += 1;
            }
        }
        for (i, c) in circles.iter().enumerate() {
            r[k] =
                self.along_weight * (c.arc_coordinate_mm(&self.mids[i]) - 0.5 * self.joints[i].0);
            k += 1;
        }
        r
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.p.copy_from(x);
    }
    fn params(&self) -> DVector<f64> {
        self.p.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        let r = self.eval(&self.p);
        r.iter().all(|v| v.is_finite()).then_some(r)
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        // Forward differences: half the evaluations of central ones (the fit's cost is these
        // evaluations), and an O(1e-6) relative error is far below what LM and the covariance
        // need.
        let np = self.p.len();
        let r0 = self.eval(&self.p);
        let mut j = DMatrix::zeros(self.n_res, np);
        for c in 0..np {
            let h = 1e-7 * (1.0 + self.p[c].abs());
            let mut a = self.p.clone();
            a[c] += h;
            let d = (self.eval(&a) - &r0) / h;
            j.set_column(c, &d);
        }
        j.iter().all(|v| v.is_finite()).then_some(j)
    }
}

/// Variance inflation of a marker's residuals about its chain circle, ordered along the arc
/// ([`super::arc::correlation_inflation`]).
fn inflation(circle: &Circle, points: &[Point2<f64>]) -> f64 {
    let mut sr: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (circle.arc_coordinate_mm(p), circle.distance(p)))
        .collect();
    sr.sort_by(|a, b| a.0.total_cmp(&b.0));
    let r: Vec<f64> = sr.iter().map(|x| x.1).collect();
    super::arc::correlation_inflation(&r)
}

/// Start values: each marker's middle and tangent from its own circle, oriented base → tip,
/// and the signed curvature from the side its centre lies on.
fn start_values(markers: &[ChainMarker], origin: Point2<f64>, gap: f64) -> DVector<f64> {
    let n = markers.len();
    let mids: Vec<Point2<f64>> = markers
        .iter()
        .map(|m| Point2::from((m.ends[0].coords + m.ends[1].coords) / 2.0))
        .collect();
    // Tangent of marker 1 at its middle, pointing toward marker 2.
    let c0 = &markers[0].start;
    let s_mid = c0.arc_coordinate_mm(&mids[0]);
    let (m1, mut t1) = c0.point_and_tangent_at(s_mid);
    if t1.dot(&(mids[1] - mids[0])) < 0.0 {
        t1 = -t1;
    }
    let mut p = DVector::zeros(3 + n + 1);
    for (i, m) in markers.iter().enumerate() {
        let k = m.start.curvature_per_mm();
        let sign = match m.start.centre() {
            Some(cc) if k > 1e-9 => {
                // Direction of travel at this marker: toward the next marker (or away from
                // the previous one).
                let dir = if i + 1 < n {
                    mids[i + 1] - mids[i]
                } else {
                    mids[i] - mids[i - 1]
                };
                let v = cc - mids[i];
                if dir.x * v.y - dir.y * v.x >= 0.0 {
                    1.0
                } else {
                    -1.0
                }
            }
            _ => 1.0,
        };
        p[3 + i] = sign * k;
    }
    let (l1, k1) = (markers[0].length_mm, p[3]);
    let phi_mid = t1.y.atan2(t1.x);
    let phi1 = phi_mid - k1 * l1 / 2.0;
    // Back from the middle by L/2: S₁ = M₁ − R(φ₁)·arc(L/2) with the arc leaving S₁ along φ₁.
    let s1 = m1 - rotate(arc_local(l1 / 2.0, k1), phi1);
    p[0] = s1.x - origin.x;
    p[1] = s1.y - origin.y;
    p[2] = phi1;
    p[3 + n] = gap;
    p
}

/// Fits the chain. Needs at least two markers with at least 3 points each.
pub fn fit_chain(markers: &[ChainMarker], settings: &ChainSettings) -> Result<ChainFit, FitError> {
    let n = markers.len();
    check_markers(markers)?;
    let origin = Point2::from((markers[0].ends[0].coords + markers[0].ends[1].coords) / 2.0);
    // σ of the points: pooled RMS of the markers' own fits.
    let (sigma_pts, np) = pooled_sigma(markers);
    let start = start_values(markers, origin, settings.vertebra_length_mm);
    let np_params = 3 + n + usize::from(settings.free_gap);
    let problem = Problem::new(
        markers,
        settings,
        origin,
        sigma_pts,
        start.rows(0, np_params).into_owned(),
    );
    let (problem, converged, termination) = solve(problem, &start, np_params);
    let p = problem.p.clone();
    let circles_rel = problem.circles(&p);
    let kappa_sigma_per_mm = kappa_sigmas(&problem, &p, &circles_rel, np_params, np);
    let rms_mm = circles_rel
        .iter()
        .zip(&problem.points)
        .map(|(c, pts)| c.rms_mm(pts))
        .collect();
    let along_offset_mm = circles_rel
        .iter()
        .enumerate()
        .map(|(i, c)| c.arc_coordinate_mm(&problem.mids[i]) - 0.5 * problem.joints[i].0)
        .collect();
    let circles = circles_rel
        .into_iter()
        .map(|c| Circle {
            origin: Point2::from(c.origin.coords + origin.coords),
            coeffs: c.coeffs,
        })
        .collect();
    Ok(ChainFit {
        kappa_per_mm: (0..n).map(|i| p[3 + i]).collect(),
        kappa_sigma_per_mm,
        circles,
        rms_mm,
        along_offset_mm,
        gap_mm: problem.gap(&p),
        converged,
        termination,
    })
}

/// At least two markers, each with at least 3 points, all finite.
fn check_markers(markers: &[ChainMarker]) -> Result<(), FitError> {
    let n = markers.len();
    if n < 2 {
        return Err(FitError::TooFewPoints { needed: 2, got: n });
    }
    for m in markers {
        if m.points.len() < 3 {
            return Err(FitError::TooFewPoints {
                needed: 3,
                got: m.points.len(),
            });
        }
        if let Some(index) = m
            .points
            .iter()
            .position(|p| !p.x.is_finite() || !p.y.is_finite())
        {
            return Err(FitError::NonFinite { index });
        }
    }
    Ok(())
}

/// The pooled RMS distance of the markers' points to their own fits' circles, at least 1e-6,
/// and the number of points.
fn pooled_sigma(markers: &[ChainMarker]) -> (f64, usize) {
    let (ss, np): (f64, usize) = markers.iter().fold((0.0, 0), |(s, c), m| {
        (
            s + m
                .points
                .iter()
                .map(|p| m.start.distance(p).powi(2))
                .sum::<f64>(),
            c + m.points.len(),
        )
    });
    ((ss / np as f64).sqrt().max(1e-6), np)
}

impl Problem {
    /// The chain problem of `markers` relative to `origin`, at parameters `p`, with the points'
    /// σ `sigma_pts`.
    fn new(
        markers: &[ChainMarker],
        settings: &ChainSettings,
        origin: Point2<f64>,
        sigma_pts: f64,
        p: DVector<f64>,
    ) -> Problem {
        let n = markers.len();
        let np: usize = markers.iter().map(|m| m.points.len()).sum();
        let rel = |p: &Point2<f64>| Point2::from(p - origin);
        Problem {
            points: markers
                .iter()
                .map(|m| m.points.iter().map(rel).collect())
                .collect(),
            mids: markers
                .iter()
                .map(|m| rel(&Point2::from((m.ends[0].coords + m.ends[1].coords) / 2.0)))
                .collect(),
            joints: markers
                .iter()
                .map(|m| (m.length_mm, m.marker_length_mm))
                .collect(),
            gap_fixed: settings.vertebra_length_mm,
            free_gap: settings.free_gap,
            along_weight: sigma_pts / settings.along_sigma_mm.max(1e-9),
            p,
            n_res: np + n,
        }
    }
}

/// Minimises `problem` by Levenberg–Marquardt: the solved problem, whether it converged and
/// the termination reason.
fn solve(problem: Problem, start: &DVector<f64>, np_params: usize) -> (Problem, bool, String) {
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(100)
        .minimize(problem);
    let mut converged = report.termination.was_successful();
    // LM stops on a trial point whose residuals are not finite (the problem returned None):
    // that point is not a fit, so fall back to the start values, reported as not converged.
    let mut problem = problem;
    if !problem.eval(&problem.p).iter().all(|v| v.is_finite()) {
        problem.p = start.rows(0, np_params).into_owned();
        converged = false;
    }
    let termination = match &report.termination {
        TerminationReason::Converged { ftol, xtol } => {
            format!("converged (ftol {ftol}, xtol {xtol})")
        }
        other => format!("{other:?}"),
    };
    (problem, converged, termination)
}

/// 1σ of each joint's curvature (1/mm) at the solution `p` (the problem's own parameters):
/// from the normal matrix, scaled by the residual variance and the points' mean variance
/// inflation; +∞ where it is not determined.
fn kappa_sigmas(
    problem: &Problem,
    p: &DVector<f64>,
    circles_rel: &[Circle],
    np_params: usize,
    np: usize,
) -> Vec<f64> {
    let n = problem.points.len();
    let r = problem.eval(p);
    let m_res = r.len();
    let dof = m_res.saturating_sub(np_params).max(1);
    let s2 = r.norm_squared() / dof as f64;
    let taus: Vec<f64> = circles_rel
        .iter()
        .zip(&problem.points)
        .map(|(c, pts)| inflation(c, pts))
        .collect();
    let tau = taus
        .iter()
        .zip(&problem.points)
        .map(|(t, pts)| t * pts.len() as f64)
        .sum::<f64>()
        / np as f64;
    let j = problem.jacobian();
    let cov = j.and_then(|j| (j.transpose() * j).try_inverse());
    (0..n)
        .map(|i| {
            // Not finite or negative (singular normal matrix): not determined, +∞.
            let v = cov
                .as_ref()
                .map_or(f64::NAN, |c| s2 * tau * c[(3 + i, 3 + i)]);
            if v.is_finite() && v >= 0.0 {
                v.sqrt()
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::geometric;

    /// Points of a rendered-like chain: base at `s0` heading `phi0`, joints (L, θ), gap g,
    /// `per_mm` points per mm along each marker, with deterministic pseudo-noise `noise_mm`.
    fn chain_points(
        joints: &[(f64, f64)],
        gap: f64,
        per_mm: f64,
        noise_mm: f64,
        end_noise_mm: f64,
        seed: u64,
    ) -> Vec<MarkerTrace> {
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        let mut rnd = move || {
            // Sum of uniforms: roughly normal, σ = 1.
            let mut s = 0.0;
            for _ in 0..12 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                s += (state >> 11) as f64 / (1u64 << 53) as f64;
            }
            s - 6.0
        };
        let mut s = Point2::new(3.0, -2.0);
        let mut phi: f64 = 0.4;
        let mut out = Vec::new();
        for &(len, theta) in joints {
            let k = theta / len;
            let n = (len * per_mm) as usize;
            let pts: Vec<Point2<f64>> = (0..=n)
                .map(|i| {
                    let t = len * i as f64 / n as f64;
                    let q = s + rotate(arc_local(t, k), phi);
                    let nrm = Vector2::new(-(phi + k * t).sin(), (phi + k * t).cos());
                    q + nrm * (noise_mm * rnd())
                })
                .collect();
            // Ends displaced along the arc by `end_noise_mm`.
            let t0 = Vector2::new(phi.cos(), phi.sin());
            let t1 = Vector2::new((phi + k * len).cos(), (phi + k * len).sin());
            let ends = [
                s + t0 * (end_noise_mm * rnd()),
                s + rotate(arc_local(len, k), phi) + t1 * (end_noise_mm * rnd()),
            ];
            out.push((pts, ends));
            let e = s + rotate(arc_local(len, k), phi);
            phi += k * len;
            s = e + Vector2::new(phi.cos(), phi.sin()) * gap;
        }
        out
    }

    fn fit(joints: &[(f64, f64)], data: &[MarkerTrace], settings: &ChainSettings) -> ChainFit {
        let starts: Vec<Circle> = data.iter().map(|d| geometric(&d.0).unwrap().0).collect();
        let markers: Vec<ChainMarker> = data
            .iter()
            .zip(joints)
            .zip(&starts)
            .map(|((d, j), c)| ChainMarker {
                points: &d.0,
                ends: d.1,
                length_mm: j.0,
                marker_length_mm: j.0,
                start: *c,
            })
            .collect();
        fit_chain(&markers, settings).unwrap()
    }

    #[test]
    fn noise_free_chain_is_recovered_exactly() {
        // Tolerance 1e-7 rad: the LM tolerances, far below any measurement effect.
        let joints = [(3.0, 0.6), (3.0, 0.45), (3.0, 0.0)];
        let data = chain_points(&joints, 5.0, 20.0, 0.0, 0.0, 1);
        for free_gap in [false, true] {
            let f = fit(
                &joints,
                &data,
                &ChainSettings {
                    vertebra_length_mm: if free_gap { 4.6 } else { 5.0 },
                    along_sigma_mm: 0.02,
                    free_gap,
                },
            );
            assert!(f.converged, "{}", f.termination);
            for (i, &(l, th)) in joints.iter().enumerate() {
                assert!(
                    (f.kappa_per_mm[i] * l - th).abs() < 1e-7,
                    "joint {i}: {} vs {th} (free gap {free_gap})",
                    f.kappa_per_mm[i] * l
                );
            }
            assert!((f.gap_mm - 5.0).abs() < 1e-6, "gap {}", f.gap_mm);
        }
    }

    /// Fits noise-free points of `joints` (seed `seed`) with the rendered 5 mm vertebrae and
    /// asserts every bend angle within 1e-7 rad.
    fn assert_exact(joints: &[(f64, f64)], seed: u64) {
        let data = chain_points(joints, 5.0, 20.0, 0.0, 0.0, seed);
        let settings = ChainSettings {
            vertebra_length_mm: 5.0,
            along_sigma_mm: 0.02,
            free_gap: false,
        };
        let f = fit(joints, &data, &settings);
        for (i, &(l, th)) in joints.iter().enumerate() {
            assert!(
                (f.kappa_per_mm[i] * l - th).abs() < 1e-7,
                "joint {i}: {:?} for {joints:?}",
                f.kappa_per_mm
            );
        }
    }

    #[test]
    fn mirrored_chain_gives_negative_curvatures() {
        assert_exact(&[(6.0, -0.5), (6.0, -0.3)], 2);
    }

    #[test]
    fn s_shaped_chain_with_a_straight_joint_keeps_each_sign() {
        // Opposite bends either side of a straight joint; the start signs come from each
        // marker's own circle.
        assert_exact(&[(6.0, 0.5), (3.0, 0.0), (6.0, -0.4)], 3);
    }

    #[test]
    fn chain_beats_independent_fits_on_short_noisy_markers() {
        // 3 joints × 3 mm at 20 points/mm with 0.02 mm noise (≈ 0.4 px at 20 px/mm) and ends
        // 0.01 mm off along the arc (each marker's middle: 0.0071 mm, the along-arc σ given):
        // over 40 seeds the chain's RMS bend error must be under half the independent fits'.
        let joints = [(3.0, 0.5), (3.0, 0.42), (3.0, 0.35)];
        let settings = ChainSettings {
            vertebra_length_mm: 5.0,
            along_sigma_mm: 0.01 / 2f64.sqrt(),
            free_gap: false,
        };
        let (mut e_chain, mut e_single, mut z2) = (0.0, 0.0, 0.0);
        let mut count = 0.0;
        for seed in 0..40 {
            let data = chain_points(&joints, 5.0, 20.0, 0.02, 0.01, seed);
            let f = fit(&joints, &data, &settings);
            for (i, &(l, th)) in joints.iter().enumerate() {
                let single = geometric(&data[i].0).unwrap().0.curvature_per_mm() * l;
                e_single += (single - th).powi(2);
                let e = f.kappa_per_mm[i] * l - th;
                e_chain += e * e;
                z2 += (e / (f.kappa_sigma_per_mm[i] * l)).powi(2);
                count += 1.0;
            }
        }
        let (rc, rs) = ((e_chain / count).sqrt(), (e_single / count).sqrt());
        eprintln!(
            "chain {rc:.5} rad, independent {rs:.5} rad, RMS z {:.3}",
            (z2 / count).sqrt()
        );
        assert!(rc < 0.5 * rs, "chain {rc} rad vs independent {rs} rad");
        // The uncertainty estimate: RMS z within 0.6–1.6 (40 × 3 samples).
        let z = (z2 / count).sqrt();
        assert!((0.6..1.6).contains(&z), "RMS z {z}");
    }
}
