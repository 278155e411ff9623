//! Arc quantities from a fitted circle: bend angle, sector angle, arc length, status.

use super::{circle::fit_circle, geometric::geometric, FitError, Method};
use nalgebra::Point2;
use serde::Serialize;

/// Thresholds of the arc checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArcSettings {
    /// Known marker length L_cur (mm): what the measured arc length is checked against.
    pub marker_length_mm: f64,
    /// Joint length L (mm): the bend angle is θ = L / R, the joint's angle when it bends with
    /// constant curvature (the models' assumption). Section 4.1.1's θ_exp = L_cur / R_cur is
    /// the same angle, since there the marker covers the whole joint (L_cur = L); a marker
    /// shorter than its joint shows the joint's curvature over part of it only.
    pub joint_length_mm: f64,
    /// Fewest centre-line points for a fit.
    pub min_points: usize,
    /// Measured arc length below this fraction of L_cur: warning (marker partly hidden?).
    pub short_warning: f64,
    /// Below this fraction: failed (too little of the marker to trust R).
    pub short_failure: f64,
    /// Above this fraction: warning (something else of the marker's colour joined it).
    pub long_warning: f64,
    /// Fit RMS above this (mm): warning (the points are not on one circle).
    pub max_rmse_mm: f64,
    /// Estimated standard uncertainty of θ above this (deg): warning (too noisy to trust).
    /// Infinite = no check.
    pub max_bend_sigma_deg: f64,
    /// An uncertainty of θ (deg) the residuals cannot show — e.g. how much the angle depends on
    /// points whose ink was partly washed out — added in quadrature to the fit's own.
    pub extra_sigma_deg: f64,
    /// 1σ of a systematic shift of the whole centre line along its normal (mm) — the ink
    /// centroid's bias from shading across the band, asymmetric blur or demosaicing, which the
    /// residuals cannot show because it moves every point alike. It changes the radius, so θ
    /// by θ·κ·δ ([`edge_bias_sigma_deg`]); 0 = not modelled.
    pub edge_bias_mm: f64,
    /// Add the circle model's error ([`model_error_deg`]) to the uncertainty: on for a
    /// marker's own circle, off on a vertebra chain, whose model already holds what a single
    /// circle misses (the straight vertebra parts a marker may reach onto).
    pub model_error: bool,
    /// The chosen fit's own bias on these points (deg), added in quadrature: with `--method
    /// kasa`, |θ(Kåsa) − θ(geometric)|, the algebraic fit's pull toward small radii on short
    /// arcs (Section 4.1.1's fit, kept to reproduce it), which no residual of its own shows;
    /// 0 for the other fits.
    pub method_bias_deg: f64,
}

impl ArcSettings {
    /// Defaults: a marker's centre line normally spans L_cur less one band width at each end
    /// (≤ 5 % at the smallest 3 mm marker); 85 % / 40 % / 115 % leave margin for noise; an RMS of
    /// 0.05 mm is ≈ 1 px at 20 px/mm, an order of magnitude over a clean centre line.
    pub fn new(marker_length_mm: f64) -> Self {
        ArcSettings::for_joint(marker_length_mm, marker_length_mm)
    }

    /// [`ArcSettings::new`] for a joint of length `joint_length_mm` whose marker is
    /// `marker_length_mm` long.
    pub fn for_joint(joint_length_mm: f64, marker_length_mm: f64) -> Self {
        ArcSettings {
            marker_length_mm,
            joint_length_mm,
            min_points: 8,
            short_warning: 0.85,
            short_failure: 0.40,
            long_warning: 1.15,
            max_rmse_mm: 0.05,
            max_bend_sigma_deg: f64::INFINITY,
            extra_sigma_deg: 0.0,
            edge_bias_mm: 0.0,
            model_error: true,
            method_bias_deg: 0.0,
        }
    }
}

/// A fit RMS this many times `max_rmse_mm` fails the joint instead of flagging it.
pub const GROSS_FACTOR_RMSE: f64 = 3.0;
/// A bend uncertainty this many times `max_bend_sigma_deg` fails the joint.
pub const GROSS_FACTOR_SIGMA: f64 = 5.0;

/// Status of one joint's measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ArcStatus {
    /// Measured, within every check.
    Ok,
    /// Measured, with a flag to read (`reason`).
    Warning,
    /// No measurement (`reason` says why; `bend_deg` is NaN).
    Failed,
}

impl ArcStatus {
    /// The status as written in angles.csv (`ok`, `warning`, `failed`).
    pub fn name(self) -> &'static str {
        match self {
            ArcStatus::Ok => "ok",
            ArcStatus::Warning => "warning",
            ArcStatus::Failed => "failed",
        }
    }
}

/// The measurement of one marker arc.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArcMeasurement {
    /// The fit that produced `bend_deg`.
    pub method: Method,
    /// θ = L / R, L the joint's length (Section 4.1.1's L_cur / R_cur with the marker over the
    /// whole joint), degrees; 0 for a straight marker. NaN (an empty cell)
    /// whenever the status is failed: a failed joint has no measurement.
    pub bend_deg: f64,
    /// The angle the fit gave on a failed joint (degrees), kept only to diagnose the failure —
    /// never a measurement; NaN on every joint that did not fail.
    pub diagnostic_bend_deg: f64,
    /// Angle between the radii to the first and last centre-line point, degrees.
    pub sector_deg: f64,
    /// Fitted radius (mm); +∞ for a straight marker (written as `inf`); NaN when failed.
    pub radius_mm: f64,
    /// RMS orthogonal distance of the centre-line points to the fitted arc (mm).
    pub fit_rmse_mm: f64,
    /// Estimated standard uncertainty of `bend_deg` (degrees), in quadrature: the fit residuals
    /// with their correlation along the arc ([`curvature_sigma_per_mm`]), the circle model's
    /// error ([`model_error_deg`]), a systematic edge-position bias
    /// ([`ArcSettings::edge_bias_mm`]) and [`ArcSettings::extra_sigma_deg`] (the washed-out
    /// ink's share).
    pub bend_sigma_deg: f64,
    /// Length of the fitted arc between the extreme centre-line points (mm).
    pub arc_length_mm: f64,
    /// Centre-line points fitted.
    pub n_points: usize,
    /// Ok, warning or failed.
    pub status: ArcStatus,
    /// Why the status is not `ok` (empty when it is).
    pub reason: String,
    /// Centre (mm) when curved.
    #[serde(skip)]
    pub circle: Option<super::Circle>,
}

impl ArcMeasurement {
    /// A failed measurement with its reason and zero angles (never NaN).
    pub fn failed(method: Method, n_points: usize, reason: impl Into<String>) -> Self {
        ArcMeasurement {
            method,
            bend_deg: f64::NAN,
            diagnostic_bend_deg: f64::NAN,
            sector_deg: f64::NAN,
            radius_mm: f64::NAN,
            fit_rmse_mm: f64::NAN,
            bend_sigma_deg: f64::NAN,
            arc_length_mm: f64::NAN,
            n_points,
            status: ArcStatus::Failed,
            reason: reason.into(),
            circle: None,
        }
    }

    /// Removes the notes of the reason that start with `prefix`; an ok status comes back
    /// when no note is left (a failed measurement stays failed).
    pub fn lift(&mut self, prefix: &str) {
        let left: Vec<&str> = self
            .reason
            .split("; ")
            .filter(|n| !n.is_empty() && !n.starts_with(prefix))
            .collect();
        self.reason = left.join("; ");
        if self.reason.is_empty() && self.status == ArcStatus::Warning {
            self.status = ArcStatus::Ok;
        }
    }

    /// Appends `note` to the reason ("; " between notes), making an ok measurement a warning;
    /// a failed one stays failed.
    pub fn warn(&mut self, note: &str) {
        if self.status == ArcStatus::Ok {
            self.status = ArcStatus::Warning;
        }
        self.reason = if self.reason.is_empty() {
            note.to_string()
        } else {
            format!("{}; {note}", self.reason)
        };
    }
}

/// Fits `points` (mm, any order) with `method` and derives the arc quantities. The arc
/// length spans `points` and `extent` (e.g. the band's end points, which are not fitted).
pub fn measure_arc(
    points: &[Point2<f64>],
    extent: &[Point2<f64>],
    method: Method,
    settings: &ArcSettings,
) -> ArcMeasurement {
    let n = points.len();
    if n < settings.min_points {
        return ArcMeasurement::failed(
            method,
            n,
            format!("only {n} centre-line points (need {})", settings.min_points),
        );
    }
    let fitted: Result<(super::Circle, Option<super::GeometricReport>), FitError> = match method {
        Method::Geometric => geometric(points).map(|(c, r)| (c, Some(r))),
        m => fit_circle(m, points).map(|c| (c, None)),
    };
    let (circle, report) = match fitted {
        Ok(x) => x,
        Err(e) => return ArcMeasurement::failed(method, n, e.to_string()),
    };
    let nonconvergence = report.as_ref().filter(|r| !r.converged).map(|r| {
        format!(
            "geometric fit did not converge ({}); best point kept",
            r.termination
        )
    });
    let bend_sigma_deg =
        (settings.joint_length_mm * curvature_sigma_per_mm(&circle, points)).to_degrees();
    assess_arc(
        circle,
        points,
        extent,
        method,
        settings,
        bend_sigma_deg,
        nonconvergence,
    )
}

/// How the note of a measurement flagged for its uncertainty begins.
pub const UNCERTAIN_PREFIX: &str = "bend angle uncertain:";

/// What `bend_sigma_deg` covers, for the "bend angle uncertain" message.
fn sigma_covers(settings: &ArcSettings, model_deg: f64) -> String {
    let mut parts = vec!["the fit residuals with their correlation along the arc"];
    if model_deg > 0.0 {
        parts.push("the departure of the centre line from a circle");
    }
    if settings.edge_bias_mm > 0.0 {
        parts.push("an edge-position bias");
    }
    if settings.extra_sigma_deg > 0.0 {
        parts.push("the washed-out ink");
    }
    if settings.method_bias_deg > 0.0 {
        parts.push("the Kåsa fit's bias against the geometric fit");
    }
    match parts.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
        _ => parts.join(""),
    }
}

/// The arc quantities and status of `points` (mm) on a given `circle` — a marker's own fit
/// ([`measure_arc`]) or its joint's circle on a fitted chain — with the bend angle's standard
/// uncertainty `bend_sigma_deg` from the fit (the circle model's error, the edge-position bias
/// and `settings.extra_sigma_deg` are added to it in quadrature) and, when the fit did not
/// converge, why. Only the fit's own uncertainty can fail a joint ("not a measurement of the
/// marker"); the added terms make it uncertain (a warning) at most, since they describe a
/// marker that was found.
pub fn assess_arc(
    circle: super::Circle,
    points: &[Point2<f64>],
    extent: &[Point2<f64>],
    method: Method,
    settings: &ArcSettings,
    bend_sigma_deg: f64,
    nonconvergence: Option<String>,
) -> ArcMeasurement {
    let n = points.len();
    let fit_sigma_deg = bend_sigma_deg;
    let kappa = circle.curvature_per_mm();
    let model_deg = if settings.model_error {
        model_error_deg(points, settings.joint_length_mm)
    } else {
        0.0
    };
    let bend_sigma_deg = fit_sigma_deg
        .hypot(settings.extra_sigma_deg)
        .hypot(settings.method_bias_deg)
        .hypot(model_deg)
        .hypot(edge_bias_sigma_deg(
            settings.joint_length_mm,
            kappa,
            settings.edge_bias_mm,
        ));
    let arc_length_mm = arc_span_mm(&circle, points, extent);
    let sector_rad = arc_length_mm * kappa;
    let bend_rad = settings.joint_length_mm * kappa;
    let fit_rmse_mm = circle.rms_mm(points);
    let mut verdict = Verdict::of_length(arc_length_mm, settings);
    if fit_rmse_mm > settings.max_rmse_mm {
        verdict.warn(format!(
            "fit RMS {fit_rmse_mm:.3} mm > {:.3} mm",
            settings.max_rmse_mm
        ));
    }
    if bend_sigma_deg > settings.max_bend_sigma_deg {
        verdict.warn(format!(
            "{UNCERTAIN_PREFIX} ±{bend_sigma_deg:.2}° (1σ: {}) > {:.2}°",
            sigma_covers(settings, model_deg),
            settings.max_bend_sigma_deg
        ));
    }
    if let Some(why) = nonconvergence {
        verdict.warn(why);
    }
    verdict.fail_gross(fit_rmse_mm, fit_sigma_deg, settings);
    let Verdict { status, reasons } = verdict;
    // A failed joint carries no angle: its fitted value moves to the diagnostic field, so no
    // reader of `bend_deg` (a table, a fit, a spreadsheet that ignores the status) can take
    // it for a measurement.
    let failed = status == ArcStatus::Failed;
    let hide = |v: f64| if failed { f64::NAN } else { v };
    ArcMeasurement {
        method,
        bend_deg: hide(bend_rad.to_degrees()),
        diagnostic_bend_deg: if failed {
            bend_rad.to_degrees()
        } else {
            f64::NAN
        },
        sector_deg: hide(sector_rad.to_degrees()),
        radius_mm: hide(circle.radius_mm()),
        fit_rmse_mm,
        // An uncertainty of no angle: empty too (the reason names the σ that failed it).
        bend_sigma_deg: hide(bend_sigma_deg),
        arc_length_mm,
        n_points: n,
        status,
        reason: reasons.join("; "),
        circle: Some(circle),
    }
}

/// Length (mm) along `circle` spanned by `points` and `extent`.
fn arc_span_mm(circle: &super::Circle, points: &[Point2<f64>], extent: &[Point2<f64>]) -> f64 {
    let (mut smin, mut smax) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in points.iter().chain(extent) {
        let s = circle.arc_coordinate_mm(p);
        smin = smin.min(s);
        smax = smax.max(s);
    }
    smax - smin
}

/// An arc's status so far and the reasons for it.
struct Verdict {
    status: ArcStatus,
    reasons: Vec<String>,
}

impl Verdict {
    /// The verdict on an arc's length against the marker's: too short to be a measurement,
    /// short (partly hidden) or long (other pixels joined it).
    fn of_length(arc_length_mm: f64, settings: &ArcSettings) -> Verdict {
        let mut reasons = Vec::new();
        let mut status = ArcStatus::Ok;
        let frac = arc_length_mm / settings.marker_length_mm;
        if frac < settings.short_failure {
            status = ArcStatus::Failed;
            reasons.push(format!(
                "arc length {arc_length_mm:.2} mm is {:.0} % of the marker's {:.2} mm: too little of it is visible",
                frac * 100.0,
                settings.marker_length_mm
            ));
        } else if frac < settings.short_warning {
            status = ArcStatus::Warning;
            reasons.push(format!(
                "arc length {arc_length_mm:.2} mm is {:.0} % of the marker's {:.2} mm: marker partly hidden?",
                frac * 100.0,
                settings.marker_length_mm
            ));
        } else if frac > settings.long_warning {
            status = ArcStatus::Warning;
            reasons.push(format!(
                "arc length {arc_length_mm:.2} mm is {:.0} % of the marker's {:.2} mm: other pixels of its colour joined it?",
                frac * 100.0,
                settings.marker_length_mm
            ));
        }
        Verdict { status, reasons }
    }

    /// Adds `reason`, making an arc that was Ok a warning.
    fn warn(&mut self, reason: String) {
        if self.status == ArcStatus::Ok {
            self.status = ArcStatus::Warning;
        }
        self.reasons.push(reason);
    }

    /// Fails the arc, with the reason first, when its fit RMS or the fit's own uncertainty is
    /// far beyond its limit.
    fn fail_gross(&mut self, fit_rmse_mm: f64, fit_sigma_deg: f64, settings: &ArcSettings) {
        // Far beyond the limits the number is not a measurement of the marker (stray pixels of its
        // colour joined it, the centre line left the band): failed, so tables and fits skip it.
        let gross_rmse = fit_rmse_mm > GROSS_FACTOR_RMSE * settings.max_rmse_mm;
        let gross_sigma = fit_sigma_deg > GROSS_FACTOR_SIGMA * settings.max_bend_sigma_deg;
        if gross_rmse || gross_sigma {
            self.status = ArcStatus::Failed;
            let which = match (gross_rmse, gross_sigma) {
                (true, true) => format!(
                    "fit RMS over {GROSS_FACTOR_RMSE}× its limit and uncertainty over \
                     {GROSS_FACTOR_SIGMA}× its limit"
                ),
                (true, false) => format!("fit RMS over {GROSS_FACTOR_RMSE}× its limit"),
                _ => format!("uncertainty over {GROSS_FACTOR_SIGMA}× its limit"),
            };
            self.reasons
                .insert(0, format!("not a measurement of the marker ({which})"));
        }
    }
}

/// (arc coordinate (mm), signed distance (mm)) of each of `points` about `circle`, sorted along
/// the arc, and the mean arc coordinate.
fn residuals_along_arc(circle: &super::Circle, points: &[Point2<f64>]) -> (Vec<(f64, f64)>, f64) {
    let mut sr: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (circle.arc_coordinate_mm(p), circle.distance(p)))
        .collect();
    sr.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mean_s = sr.iter().map(|x| x.0).sum::<f64>() / points.len().max(1) as f64;
    (sr, mean_s)
}

/// Standard uncertainty of the fitted curvature (1/mm) from the residuals of `points` about
/// `circle`.
///
/// To first order a perturbation of a circle moves the curve along its normal by
/// δn(s) = a + b·s + ½·δκ·s² in the arc coordinate s (exact for a line, within O(φ²) for a
/// sector φ), so δκ is the quadratic coefficient of a linear least-squares fit of the
/// residuals on [1, s, s²/2]: var(δκ) = σ²·τ·[(AᵀA)⁻¹]₂₂ with σ² = Σr²/(n − 3). Centre-line
/// points of an image are not independent (blur and JPEG blocks correlate neighbours), so the
/// variance is inflated by τ = 1 + 2·Σₖ (1 − k/n)·ρₖ over the residuals' autocorrelations ρₖ
/// along the arc, summed while they stay positive (Geyer's initial positive sequence, the
/// usual effective-sample-size estimate of MCMC output). The residuals of a 3-parameter fit
/// have lost their slowest components, so this is a lower estimate for strongly correlated
/// noise; `scripts/bench_results.md` compares it with the errors on synthetic truth.
pub fn curvature_sigma_per_mm(circle: &super::Circle, points: &[Point2<f64>]) -> f64 {
    let n = points.len();
    if n < 4 {
        return f64::INFINITY;
    }
    let (sr, mean_s) = residuals_along_arc(circle, points);
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    for &(s, _) in &sr {
        let s = s - mean_s;
        let row = nalgebra::Vector3::new(1.0, s, 0.5 * s * s);
        ata += row * row.transpose();
    }
    let Some(inv) = ata.try_inverse() else {
        return f64::INFINITY;
    };
    let r: Vec<f64> = sr.iter().map(|x| x.1).collect();
    let ss: f64 = r.iter().map(|x| x * x).sum();
    let var = ss / (n - 3) as f64;
    (var * correlation_inflation(&r) * inv[(2, 2)])
        .max(0.0)
        .sqrt()
}

/// The bend angle's change θ·κ·δ (deg) when the whole centre line of a marker on a joint of
/// length `length_mm` and curvature `kappa_per_mm` shifts by `shift_mm` along its normal: the
/// radius changes by δ, so κ by −κ²·δ and θ = L·κ by −L·κ²·δ.
pub fn edge_bias_sigma_deg(length_mm: f64, kappa_per_mm: f64, shift_mm: f64) -> f64 {
    (length_mm * kappa_per_mm * kappa_per_mm * shift_mm)
        .abs()
        .to_degrees()
}

/// Two-sided 1 % point of the normal distribution: the test for a centre line that is not a
/// circle.
const MODEL_ERROR_Z: f64 = 2.576;

/// The circle model's error of θ = L·κ (deg, L = `length_mm`, the joint's length): 0 unless the
/// centre line `points` (mm) departs significantly from a circle, else |θ(circle) − θ(curvature
/// varying along the arc)|.
///
/// About the points' own circle (Hyper fit), in the arc coordinate s (scaled to u = s/h, h the half-span) the residuals are fitted by
/// the normal displacement of a circle's perturbation, r = c₀ + c₁u + c₂u², and by one whose
/// curvature varies quadratically along the arc, r = c₀ + … + c₄u⁴ (δκ(s) = r''(s)). The bend
/// angle θ = L·κ̄ differs between the two by Δ = L·(mean δκ over the marker − the circle's δκ).
/// Under a circle with noise, Δ is noise of variance var(θ₄) − var(θ₂) (nested least squares:
/// the larger model's estimate is the smaller's plus an uncorrelated part), each from
/// σ²·τ·gᵀ(AᵀA)⁻¹g with the residual variance of the larger fit and the inflation τ of their
/// correlation along the arc ([`correlation_inflation`]). When |Δ| exceeds 2.576 of its standard
/// deviations (a 1 % test), the marker is not on one circle (a hand-painted line that wanders,
/// a tube bent unevenly) and the model's error is the part of Δ beyond that noise,
/// √(Δ² − 2.576²·var Δ) (≈ |Δ| far beyond it); otherwise 0. With fewer than 12 points
/// there is no test and it is 0.
pub fn model_error_deg(points: &[Point2<f64>], length_mm: f64) -> f64 {
    let n = points.len();
    if n < 12 {
        return 0.0;
    }
    // The points' own circle (Hyper), not the one the angle came from: on a vertebra chain
    // the joint's circle is constrained by its neighbours, and its residuals would mix that
    // constraint with a departure from a circle.
    let Ok(own) = fit_circle(Method::Hyper, points) else {
        return 0.0;
    };
    let circle = &own;
    let (sr, mean_s) = residuals_along_arc(circle, points);
    let (lo, hi) = (sr[0].0 - mean_s, sr[n - 1].0 - mean_s);
    let h = 0.5 * (hi - lo);
    if h.is_nan() || h <= 0.0 {
        return 0.0;
    }
    let u: Vec<f64> = sr.iter().map(|x| (x.0 - mean_s) / h).collect();
    let r = nalgebra::DVector::from_iterator(n, sr.iter().map(|x| x.1));
    // Coefficients, residuals and (AᵀA)⁻¹ of the polynomial fit of degree `order`.
    type Fit = (
        nalgebra::DVector<f64>,
        nalgebra::DVector<f64>,
        nalgebra::DMatrix<f64>,
    );
    let fit = |order: usize| -> Option<Fit> {
        let a = nalgebra::DMatrix::from_fn(n, order + 1, |i, j| u[i].powi(j as i32));
        let inv = (a.transpose() * &a).try_inverse()?;
        let c = &inv * (a.transpose() * &r);
        let res = &r - &a * &c;
        Some((c, res, inv))
    };
    let (Some((c2, _, inv2)), Some((c4, res4, inv4))) = (fit(2), fit(4)) else {
        return 0.0;
    };
    // Mean over the span of u and u² (uniform along the arc), for the mean of δκ(s).
    let (a, b) = (lo / h, hi / h);
    let (m1, m2) = (0.5 * (a + b), (a * a + a * b + b * b) / 3.0);
    let scale = length_mm / (h * h);
    let g4 = nalgebra::DVector::from_vec(vec![0.0, 0.0, 2.0, 6.0 * m1, 12.0 * m2]) * scale;
    let g2 = nalgebra::DVector::from_vec(vec![0.0, 0.0, 2.0]) * scale;
    let delta = g4.dot(&c4) - g2.dot(&c2);
    let var_r =
        res4.norm_squared() / (n - 5) as f64 * correlation_inflation(res4.as_slice()).max(1.0);
    let var_delta = var_r * (g4.dot(&(&inv4 * &g4)) - g2.dot(&(&inv2 * &g2)));
    if var_delta.is_nan() || var_delta <= 0.0 {
        return 0.0;
    }
    // The part of Δ beyond its noise at the test's level: 0 up to the critical value, ≈ |Δ|
    // far beyond it (the noise is already in the fit's own σ).
    (delta * delta - MODEL_ERROR_Z * MODEL_ERROR_Z * var_delta)
        .max(0.0)
        .sqrt()
        .to_degrees()
}

/// Variance inflation τ = 1 + 2·Σₖ (1 − k/n)·ρₖ of residuals `r` ordered along the arc, summed
/// while the autocorrelations ρₖ stay positive (Geyer's initial positive sequence); 1 for
/// all-zero residuals.
pub(super) fn correlation_inflation(r: &[f64]) -> f64 {
    let n = r.len();
    let ss: f64 = r.iter().map(|x| x * x).sum();
    let mut tau = 1.0;
    if ss > 0.0 {
        for k in 1..n / 2 {
            let rho = r.iter().zip(&r[k..]).map(|(a, b)| a * b).sum::<f64>() / ss;
            if rho <= 0.0 {
                break;
            }
            tau += 2.0 * (1.0 - k as f64 / n as f64) * rho;
        }
    }
    tau
}
