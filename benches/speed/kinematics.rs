//! Kinematics speed targets: one FK ≤ 2 µs, one IK solve ≤ 5 ms, the 600-point wall
//! grid (≥ 500 required) ≤ 5 s on 2 cores.
//!
//! Inputs: the bundled Table 3.1 robot and bladder; FK and Jacobian at Table 3.4 motion A's
//! computed joints; IK to motion A's desired point (the slowest of A–E from Table 3.4's initial
//! pose, ≈ 260 iterations) and to motion D's (15 iterations); the grid is 25 elevations × 24
//! azimuths with the default 9-start list, in parallel on rayon's global pool.
//!
//! Run: `cargo bench --bench speed -- 'fk_|ik_|jacobian|grid'` (add `-- --quick` for a short run).

use criterion::{black_box, criterion_group, Criterion};
use nalgebra::Vector3;
use std::time::Duration;
use tendon_bench::kinematics::grid::wall_grid;
use tendon_bench::kinematics::ik::{default_starts, IkSettings};
use tendon_bench::kinematics::motions::INITIAL_Q_DISPLAY;
use tendon_bench::kinematics::{solve, Ellipsoid, IkGoal, Robot, TABLE_3_4};

fn bench(c: &mut Criterion) {
    let robot = Robot::bundled();
    let bladder = Ellipsoid::bundled();
    let qa = robot.q_from_display(&TABLE_3_4[0].q_display).unwrap();
    c.bench_function("fk_motion_a", |b| b.iter(|| robot.fk(black_box(&qa))));
    c.bench_function("jacobian_motion_a", |b| {
        b.iter(|| robot.jacobian(black_box(&qa)))
    });
    let q0 = robot.q_from_display(&INITIAL_Q_DISPLAY).unwrap();
    let settings = IkSettings::default();
    for m in [&TABLE_3_4[0], &TABLE_3_4[3]] {
        let goal = IkGoal::on_wall(&bladder, Vector3::from(m.desired_mm)).unwrap();
        let s = solve(&robot, &goal, &q0, &settings).unwrap();
        assert!(s.report.converged);
        c.bench_function(
            &format!(
                "ik_motion_{}_{}_iterations",
                m.name.to_lowercase(),
                s.report.iterations
            ),
            |b| b.iter(|| solve(&robot, black_box(&goal), &q0, &settings).unwrap()),
        );
    }
    let starts = default_starts(&robot);
    let mut g = c.benchmark_group("grid");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    g.bench_function("wall_grid_600_points", |b| {
        b.iter(|| wall_grid(&robot, &bladder, 25, 24, &settings, &starts).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
