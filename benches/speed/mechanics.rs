//! Criterion benchmarks of the mechanics models (the models' speed targets, 2-core machine):
//! one M_R evaluation ≤ 20 µs; one 3-module virtual-work solve ≤ 200 µs; a 100-tension sweep of
//! the 3-module model ≤ 20 ms.

use criterion::{black_box, criterion_group, Criterion};
use tendon_bench::mechanics::virtual_work::VwOptions;
use tendon_bench::mechanics::{
    Friction, Gravity, Loads, ModuleGeometry, MomentPrefactor, QuasiStatic, TubeMoment,
    VirtualWork, VwSolver,
};

fn bench(c: &mut Criterion) {
    let g = ModuleGeometry::nominal(6.0);
    let tube = TubeMoment::new(&g, MomentPrefactor::JointLength).unwrap();
    c.bench_function("tube moment M_R (one evaluation)", |b| {
        b.iter(|| tube.moment_n_mm(black_box(0.7), black_box(0.91)))
    });

    let qs = QuasiStatic::new(g, 0.91, Loads::default(), Default::default()).unwrap();
    c.bench_function("quasi-static θ(T) inverse", |b| {
        b.iter(|| qs.bend_angle_rad(black_box(8.0)).unwrap())
    });

    let model = VirtualWork::uniform(
        3,
        g,
        0.91,
        Loads::default(),
        Friction::none(),
        VwOptions::default(),
    )
    .unwrap();
    let solver = VwSolver::default();
    c.bench_function("virtual work, 3 modules, one solve", |b| {
        b.iter(|| solver.solve(&model, black_box(8.0), None))
    });

    let loads = Loads {
        vertebra_weight_n: 0.02,
        gravity: Gravity::Assisting,
        ..Loads::default()
    };
    let heavy = VirtualWork::uniform(
        3,
        g,
        0.91,
        loads,
        Friction {
            mu_f: 0.25,
            mu_r: 0.25,
            ..Friction::default()
        },
        VwOptions::default(),
    )
    .unwrap();
    c.bench_function(
        "virtual work, 3 modules, one solve with gravity (LM)",
        |b| b.iter(|| solver.solve(&heavy, black_box(8.0), None)),
    );

    let tensions: Vec<f64> = (0..100).map(|i| 0.1 + 14.9 * i as f64 / 99.0).collect();
    c.bench_function("virtual work, 3 modules, 100-tension sweep", |b| {
        b.iter(|| solver.sweep(&model, black_box(&tensions)))
    });
    c.bench_function(
        "virtual work, 3 modules, 100-tension sweep with gravity (LM)",
        |b| b.iter(|| solver.sweep(&heavy, black_box(&tensions))),
    );
}

criterion_group!(benches, bench);
