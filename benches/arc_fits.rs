//! Circle fits on one marker's centre line (120 points, a 6 mm arc bent 25°, σ = 0.005 mm):
//! the per-joint cost of each method in `measure`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Point2;
use tendon_bench::fit::{measure_arc, ArcSettings, Method};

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
criterion_main!(benches);
