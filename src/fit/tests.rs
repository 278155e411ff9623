//! Synthetic round trips: points on a known arc with seeded Gaussian noise, recovered angles
//! asserted with the tolerance beside them.

use super::*;
use nalgebra::Point2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    // Box–Muller.
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// `n` points along an arc of length `len_mm` bent by `theta_deg`, rotated by `rot`, with
/// isotropic noise `sigma_mm`.
fn arc(
    len_mm: f64,
    theta_deg: f64,
    n: usize,
    sigma_mm: f64,
    rot: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<Point2<f64>> {
    let th = theta_deg.to_radians();
    (0..n)
        .map(|i| {
            let s = len_mm * i as f64 / (n - 1) as f64;
            let (x, y) = if th.abs() < 1e-12 {
                (0.0, s)
            } else {
                let r = len_mm / th;
                (r * (1.0 - (s / r).cos()), r * (s / r).sin())
            };
            let (sr, cr) = rot.sin_cos();
            let (x, y) = (cr * x - sr * y + 10.0, sr * x + cr * y - 4.0);
            Point2::new(x + sigma_mm * gauss(rng), y + sigma_mm * gauss(rng))
        })
        .collect()
}

/// A marker shorter than its joint (3 mm centred on a 6 mm joint) shows the joint's
/// curvature over half of it: the bend angle is the joint's, L·κ, to 1e-6°, the sector is the
/// marker's own, and the arc length is checked against the marker's length (no warning).
#[test]
fn a_marker_shorter_than_its_joint_gives_the_joint_angle() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for &theta in &[4.0, 30.0, 70.0] {
        let p = arc(3.0, theta / 2.0, 40, 0.0, 0.3, &mut rng);
        let a = measure_arc(
            &p,
            &[],
            Method::Geometric,
            &ArcSettings::for_joint(6.0, 3.0),
        );
        assert!(
            (a.bend_deg - theta).abs() < 1e-6,
            "θ {theta}: {}",
            a.bend_deg
        );
        assert!(
            (a.sector_deg - theta / 2.0).abs() < 1e-6,
            "{}",
            a.sector_deg
        );
        assert_eq!(a.status, ArcStatus::Ok, "{}", a.reason);
    }
}

#[test]
fn exact_points_recover_the_angle_with_every_method() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for &theta in &[2.0, 10.0, 40.0, 90.0] {
        let p = arc(6.0, theta, 60, 0.0, 0.7, &mut rng);
        for m in [
            Method::Kasa,
            Method::Taubin,
            Method::Hyper,
            Method::Geometric,
        ] {
            let a = measure_arc(&p, &[], m, &ArcSettings::new(6.0));
            assert!(
                (a.bend_deg - theta).abs() < 1e-6,
                "{m:?} θ {theta}: {} deg",
                a.bend_deg
            );
            assert!(
                (a.sector_deg - theta).abs() < 1e-6,
                "{m:?} sector {}",
                a.sector_deg
            );
            assert!(
                (a.arc_length_mm - 6.0).abs() < 1e-6,
                "{m:?} arc length {}",
                a.arc_length_mm
            );
            assert!((a.radius_mm - 6.0 / theta.to_radians()).abs() < 1e-6 * a.radius_mm);
            assert_eq!(a.status, ArcStatus::Ok, "{}", a.reason);
        }
    }
}

#[test]
fn straight_joint_gives_zero_never_nan() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for sigma in [0.0, 0.002] {
        let p = arc(3.0, 0.0, 50, sigma, 0.3, &mut rng);
        for m in [
            Method::Kasa,
            Method::Taubin,
            Method::Hyper,
            Method::Geometric,
        ] {
            let a = measure_arc(&p, &[], m, &ArcSettings::new(3.0));
            assert!(
                a.bend_deg.is_finite() && a.sector_deg.is_finite(),
                "{m:?}: {a:?}"
            );
            if m == Method::Kasa && sigma > 0.0 {
                // Kåsa's small-radius bias turns noise on a straight line into a bend (≈ 13°
                // here); it stays finite, which is all it promises.
                continue;
            }
            // Noise-only curvature: sd(θ) ≈ σ√(720/n)/L = 0.002·3.8/3 rad ≈ 0.15°; allow 4 sd.
            assert!(
                a.bend_deg.abs() < 0.6,
                "{m:?} σ {sigma}: {} deg",
                a.bend_deg
            );
            assert!(
                (a.arc_length_mm - 3.0).abs() < 0.01,
                "{m:?}: arc {}",
                a.arc_length_mm
            );
        }
    }
}

/// Mean and RMS error (deg) of `method` over `trials` noisy arcs.
fn error_stats(
    method: Method,
    len: f64,
    theta: f64,
    n: usize,
    sigma: f64,
    trials: usize,
) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut e = Vec::new();
    for t in 0..trials {
        let p = arc(len, theta, n, sigma, t as f64 * 0.37, &mut rng);
        // The fits' statistics, not the limits: no RMS check (σ here is ≫ its default).
        let mut settings = ArcSettings::new(len);
        settings.max_rmse_mm = f64::INFINITY;
        e.push(measure_arc(&p, &[], method, &settings).bend_deg - theta);
    }
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
    (mean, rms)
}

#[test]
fn kasa_is_biased_high_on_short_arcs_and_the_others_are_not() {
    // paper-facts "Circle fits on short arcs": a 10° arc 200 px long with 1 px noise gives
    // Kåsa ≈ +56 % bias. In px units: L = 200, σ = 1, 200 points.
    let (kasa_mean, _) = error_stats(Method::Kasa, 200.0, 10.0, 200, 1.0, 300);
    assert!(
        kasa_mean > 3.0,
        "Kåsa bias {kasa_mean} deg should be ≫ 0 (paper-facts: ≈ +5.6°)"
    );
    // Predicted spread of the unbiased fits: sd(θ) ≈ σ√(720/n)/L = 1·√3.6/200 rad = 0.54°;
    // their mean over 300 trials must be within 4·0.54/√300 ≈ 0.13° of the truth (plus the
    // small residual bias of a 10° arc), so 0.2°.
    for m in [Method::Taubin, Method::Hyper, Method::Geometric] {
        let (mean, rms) = error_stats(m, 200.0, 10.0, 200, 1.0, 300);
        assert!(mean.abs() < 0.2, "{m:?} bias {mean} deg");
        assert!(rms < 0.54 * 1.3, "{m:?} rms {rms} deg vs predicted 0.54");
    }
}

#[test]
fn geometric_spread_matches_the_predicted_variance() {
    // 6 mm marker, 120 centre points (20 px/mm), σ = 0.005 mm (0.1 px):
    // sd(θ) ≈ 0.005·√(720/120)/6 rad = 0.117°.
    let (mean, rms) = error_stats(Method::Geometric, 6.0, 25.0, 120, 0.005, 400);
    assert!(mean.abs() < 0.03, "bias {mean} deg");
    assert!(
        (rms / 0.117 - 1.0).abs() < 0.25,
        "rms {rms} deg vs predicted 0.117"
    );
}

#[test]
fn short_arcs_are_flagged() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let p = arc(4.0, 20.0, 60, 0.0, 0.0, &mut rng); // only 4 of the 6 mm visible
    let a = measure_arc(&p, &[], Method::Geometric, &ArcSettings::new(6.0));
    assert_eq!(a.status, ArcStatus::Warning);
    assert!(a.reason.contains("partly hidden"), "{}", a.reason);
    // θ = L/R still uses the known (joint = marker) length: 20° over 4 mm → 30° over 6 mm.
    assert!((a.bend_deg - 30.0).abs() < 1e-6);
    let p = arc(1.0, 5.0, 20, 0.0, 0.0, &mut rng);
    assert_eq!(
        measure_arc(&p, &[], Method::Geometric, &ArcSettings::new(6.0)).status,
        ArcStatus::Failed
    );
    let failed = measure_arc(&p, &[], Method::Geometric, &ArcSettings::new(6.0));
    assert!(failed.bend_deg.is_nan() && failed.radius_mm.is_nan() && failed.sector_deg.is_nan());
    // No uncertainty of an angle it does not have (the fit ran: its σ would be finite).
    assert!(failed.bend_sigma_deg.is_nan(), "{}", failed.bend_sigma_deg);
    // 5° over 1 mm visible → 30° over the 6 mm marker, kept only as a diagnostic.
    assert!(
        (failed.diagnostic_bend_deg - 30.0).abs() < 1e-6,
        "{}",
        failed.diagnostic_bend_deg
    );
    let few = measure_arc(&p[..3], &[], Method::Geometric, &ArcSettings::new(6.0));
    assert_eq!(few.status, ArcStatus::Failed);
    assert!(few.reason.contains("only 3"), "{}", few.reason);
}

/// Mean predicted σ(θ) and the observed RMS error (deg) over `trials` noisy arcs whose normal
/// noise is white (`smooth` = 1) or a moving average of `smooth` neighbours (correlated along
/// the arc, as blur and JPEG blocks make image centre lines).
fn sigma_vs_spread(smooth: usize, sigma_mm: f64, trials: usize) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(11 + smooth as u64);
    let (len, theta, n) = (6.0, 25.0, 120);
    let (mut pred, mut err2) = (0.0, 0.0);
    for _ in 0..trials {
        let clean = arc(len, theta, n, 0.0, 0.4, &mut rng);
        let white: Vec<f64> = (0..n + smooth).map(|_| gauss(&mut rng)).collect();
        // Unit-variance moving average, applied along the local normal (toward the centre).
        let noise: Vec<f64> = (0..n)
            .map(|i| white[i..i + smooth].iter().sum::<f64>() / (smooth as f64).sqrt())
            .collect();
        let centre = {
            let c = fit_circle(Method::Hyper, &clean).unwrap();
            c.centre().unwrap()
        };
        let pts: Vec<Point2<f64>> = clean
            .iter()
            .zip(&noise)
            .map(|(p, e)| p + (centre - p).normalize() * (sigma_mm * e))
            .collect();
        let a = measure_arc(&pts, &[], Method::Geometric, &ArcSettings::new(len));
        pred += a.bend_sigma_deg;
        err2 += (a.bend_deg - theta).powi(2);
    }
    (pred / trials as f64, (err2 / trials as f64).sqrt())
}

#[test]
fn bend_uncertainty_predicts_the_spread_of_white_and_correlated_noise() {
    // White: the analytic sd(θ) ≈ 0.117° of the test above.
    let (pred, rms) = sigma_vs_spread(1, 0.005, 300);
    assert!(
        (pred / 0.117 - 1.0).abs() < 0.15,
        "predicted {pred}° vs 0.117°"
    );
    assert!(
        (pred / rms - 1.0).abs() < 0.2,
        "predicted {pred}° vs observed {rms}°"
    );
    // Correlated over 6 points: the spread grows ≈ √6×; the estimate follows within 35 %
    // (the residuals of the fit lose part of the slow noise, so it runs low).
    let (pred6, rms6) = sigma_vs_spread(6, 0.005, 300);
    assert!(
        rms6 > 1.8 * rms,
        "correlated spread {rms6}° vs white {rms}°"
    );
    assert!(
        (pred6 / rms6 - 1.0).abs() < 0.35,
        "predicted {pred6}° vs observed {rms6}°"
    );
}

#[test]
fn uncertain_angles_are_flagged_with_their_uncertainty() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let p = arc(3.0, 10.0, 55, 0.006, 0.0, &mut rng);
    let mut s = ArcSettings::new(3.0);
    s.max_rmse_mm = 1.0;
    let a = measure_arc(&p, &[], Method::Geometric, &s);
    assert_eq!(a.status, ArcStatus::Ok, "no limit by default: {}", a.reason);
    assert!(a.bend_sigma_deg > 0.05 && a.bend_sigma_deg.is_finite());
    s.max_bend_sigma_deg = a.bend_sigma_deg / 2.0;
    let b = measure_arc(&p, &[], Method::Geometric, &s);
    assert_eq!(b.status, ArcStatus::Warning);
    assert!(b.reason.contains("bend angle uncertain"), "{}", b.reason);
    assert_eq!(b.bend_deg, a.bend_deg, "the angle is still reported");
    assert!(
        b.diagnostic_bend_deg.is_nan(),
        "only failed joints carry a diagnostic"
    );
    // Beyond 5× the limit the joint fails: no angle in bend_deg, the fitted one in the
    // diagnostic field.
    s.max_bend_sigma_deg = a.bend_sigma_deg / 6.0;
    let c = measure_arc(&p, &[], Method::Geometric, &s);
    assert_eq!(c.status, ArcStatus::Failed, "{}", c.reason);
    assert!(c.bend_deg.is_nan() && c.radius_mm.is_nan());
    assert_eq!(c.diagnostic_bend_deg, a.bend_deg);
    // Exact points: zero uncertainty, straight or curved.
    for theta in [0.0, 30.0] {
        let q = arc(6.0, theta, 40, 0.0, 0.3, &mut rng);
        let c = measure_arc(&q, &[], Method::Geometric, &ArcSettings::new(6.0));
        assert!(c.bend_sigma_deg < 1e-6, "{theta}°: {}", c.bend_sigma_deg);
    }
}

#[test]
fn point_and_tangent_at_inverts_the_arc_coordinate() {
    // Two circles of either orientation and a line (origins at their points' centroid, where
    // the foot point is defined); s from −3 to 3 mm. Tolerance 1e-9 mm.
    let on_r4 = |a: f64| Point2::new(2.0 + 4.0 * a.cos(), -1.0 + 4.0 * a.sin());
    let circles = [
        kasa(&[on_r4(0.2), on_r4(0.5), on_r4(0.9), on_r4(1.1)]).unwrap(),
        kasa(&[
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 0.3),
            Point2::new(2.0, 0.0),
        ])
        .unwrap(),
        hyper(&[
            Point2::new(0.0, 1.0),
            Point2::new(1.0, 1.0),
            Point2::new(2.0, 1.0),
            Point2::new(3.0, 1.0),
        ])
        .unwrap(),
    ];
    for c in circles {
        for s in [-3.0, -0.7, 0.0, 1.2, 3.0] {
            let (p, t) = c.point_and_tangent_at(s);
            assert!(c.distance(&p).abs() < 1e-9, "off the curve at s = {s}");
            assert!((c.arc_coordinate_mm(&p) - s).abs() < 1e-9, "s = {s}");
            let (q, _) = c.point_and_tangent_at(s + 1e-6);
            let fd = (q - p) / 1e-6;
            assert!((fd - t).norm() < 1e-5, "tangent {t:?} vs {fd:?} at s = {s}");
        }
    }
}

/// `n` points along a curve of length `len_mm` whose curvature varies along it as
/// κ(s) = κ₀ + k₂·(s − L/2)², integrated exactly enough (10⁴ steps per point), with noise.
fn varying_curve(
    len_mm: f64,
    kappa0: f64,
    k2: f64,
    n: usize,
    sigma_mm: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<Point2<f64>> {
    let (mut x, mut y, mut h) = (0.0_f64, 0.0_f64, 0.0_f64);
    let steps = 10_000;
    let ds = len_mm / ((n - 1) * steps) as f64;
    let mut out = vec![Point2::new(x, y)];
    for i in 0..(n - 1) * steps {
        let s = (i as f64 + 0.5) * ds;
        h += (kappa0 + k2 * (s - 0.5 * len_mm).powi(2)) * ds;
        x += h.cos() * ds;
        y += h.sin() * ds;
        if (i + 1) % steps == 0 {
            out.push(Point2::new(x, y));
        }
    }
    out.iter()
        .map(|p| Point2::new(p.x + sigma_mm * gauss(rng), p.y + sigma_mm * gauss(rng)))
        .collect()
}

#[test]
fn model_error_is_zero_on_a_noisy_circle_and_covers_a_curve_that_is_not_one() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    // A circle with white noise: the test finds no departure in ≥ 95 of 100 trials (1 % level).
    let mut alarms = 0;
    for _ in 0..100 {
        let p = arc(3.0, 30.0, 60, 0.005, 0.3, &mut rng);
        if model_error_deg(&p, 3.0) > 0.0 {
            alarms += 1;
        }
    }
    assert!(alarms <= 5, "{alarms} false alarms in 100");
    // κ(s) = κ₀ + k₂(s − L/2)²: true θ = L·κ₀ + k₂·L³/12; the circle's θ differs from it, and
    // the model error accounts for that difference within 25 %.
    let (len, k0, k2) = (3.0, 0.15, 0.08);
    let p = varying_curve(len, k0, k2, 60, 0.0005, &mut rng);
    let (c, _) = geometric(&p).unwrap();
    let theta_true = (len * k0 + k2 * len.powi(3) / 12.0).to_degrees();
    let theta_circle = (len * c.curvature_per_mm()).to_degrees();
    let miss = (theta_circle - theta_true).abs();
    let model = model_error_deg(&p, len);
    assert!(miss > 0.05, "the circle misses by {miss}°");
    assert!(
        (model - miss).abs() <= 0.25 * miss,
        "model error {model}° vs the circle's miss {miss}°"
    );
}

#[test]
fn an_added_uncertainty_makes_a_found_marker_uncertain_not_failed() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let p = arc(6.0, 20.0, 80, 0.002, 0.0, &mut rng);
    let mut s = ArcSettings::new(6.0);
    s.max_bend_sigma_deg = 0.4;
    s.extra_sigma_deg = 3.0; // e.g. a highlight over most of the marker
    let m = measure_arc(&p, &[], Method::Geometric, &s);
    assert_eq!(m.status, ArcStatus::Warning, "{}", m.reason);
    assert!(m.bend_sigma_deg >= 3.0 && m.reason.contains("washed-out ink"));
    assert!((m.bend_deg - 20.0).abs() < 0.1, "{}", m.bend_deg);
    // The edge-position term: θ·κ·δ (20° on R = 6 mm / 0.349 rad, δ = 0.01 mm → 0.0333°).
    let k = 20f64.to_radians() / 6.0;
    assert!((edge_bias_sigma_deg(6.0, k, 0.01) - 20.0 * k * 0.01).abs() < 1e-12);
}
