//! Circle fits on one marker's centre line (120 points, a 6 mm arc bent 25°, σ = 0.005 mm):
//! the per-joint cost of each method in `measure`; and the vertebra chain refit of a
//! 3-joint module, its per-frame cost.

use criterion::{criterion_group, Criterion};
use nalgebra::{Point2, Vector2};
use tendon_bench::fit::{
    fit_chain, geometric, measure_arc, ArcSettings, ChainMarker, ChainSettings, MarkerTrace, Method,
};

fn points() -> Vec<Point2<f64>> {
    let (l, th, n) = (6.0f64, 25f64.to_radians(), 120);
    let r = l / th;
    (0..n)
        .map(|i| {
            let s = l * i as f64 / (n - 1) as f64;
            // Deterministic ±0.005 mm wobble in place of noise.
            let e = 0.005 * ((i as f64 * 2.399).sin());
            Point2::new(r * (1.0 - (s / r).cos()) + e, r * (s / r).sin() - e)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let p = points();
    let settings = ArcSettings::new(6.0);
    for m in [
        Method::Kasa,
        Method::Taubin,
        Method::Hyper,
        Method::Geometric,
    ] {
        c.bench_function(&format!("measure_arc/{}", m.name()), |b| {
            b.iter(|| measure_arc(&p, &[], m, &settings))
        });
    }
}

criterion_group!(benches, bench);

/// A 3-joint × 3 mm chain (60 centre-line points per marker, 5 mm vertebrae, 30°/25°/20°,
/// ±0.005 mm wobble): the per-frame cost of the vertebra chain refit in `measure`.
fn chain_data() -> Vec<MarkerTrace> {
    let rot = |v: Vector2<f64>, a: f64| {
        let (s, c) = a.sin_cos();
        Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
    };
    let arc = |s: f64, k: f64| Vector2::new((k * s).sin() / k, (1.0 - (k * s).cos()) / k);
    let (mut p, mut phi) = (Point2::new(0.0, 0.0), 0.3f64);
    let mut out = Vec::new();
    for (i, th) in [30f64, 25.0, 20.0].iter().enumerate() {
        let (l, k) = (3.0, th.to_radians() / 3.0);
        let pts = (0..60)
            .map(|j| {
                let s = l * j as f64 / 59.0;
                let n = rot(Vector2::new(0.0, 1.0), phi + k * s);
                p + rot(arc(s, k), phi) + n * (0.005 * ((j + 7 * i) as f64 * 2.399).sin())
            })
            .collect();
        let end = p + rot(arc(l, k), phi);
        out.push((pts, [p, end]));
        phi += k * l;
        p = end + Vector2::new(phi.cos(), phi.sin()) * 5.0;
    }
    out
}

fn bench_chain(c: &mut Criterion) {
    let data = chain_data();
    let starts: Vec<_> = data.iter().map(|d| geometric(&d.0).unwrap().0).collect();
    let markers: Vec<ChainMarker> = data
        .iter()
        .zip(&starts)
        .map(|(d, s)| ChainMarker {
            points: &d.0,
            ends: d.1,
            length_mm: 3.0,
            marker_length_mm: 3.0,
            start: *s,
        })
        .collect();
    for free_gap in [false, true] {
        let settings = ChainSettings {
            vertebra_length_mm: 5.0,
            along_sigma_mm: 0.025,
            free_gap,
        };
        let name = if free_gap { "free" } else { "fixed" };
        c.bench_function(&format!("fit_chain/3x3mm/{name}-vertebra"), |b| {
            b.iter(|| fit_chain(&markers, &settings).unwrap())
        });
    }
}

criterion_group!(chain, bench_chain);
