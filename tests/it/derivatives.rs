//! Analytic derivatives checked against central finite differences, with proptest over a
//! realistic parameter box: L 1–15 mm, d 2–3.5 mm, wall 0.1–1.5 mm, θ 0.5–170°, μ 0.1–3 N/mm².
//! Tolerance: relative 1e-5 (central differences with h = 1e-6 rad are accurate to ~1e-8), plus
//! a central difference's rounding, ε·|value|/h, where the value is large beside its slope.

use proptest::prelude::*;
use tendon_bench::mechanics::virtual_work::VwOptions;
use tendon_bench::mechanics::{
    Coupling, Friction, Gravity, Loads, ModuleGeometry, MomentPrefactor, QuasiStatic,
    QuasiStaticOptions, TendonArm, TubeMoment, VirtualWork, VwJoint,
};

const H: f64 = 1e-6;
const REL_TOL: f64 = 1e-5;

fn geometry(l: f64, d: f64, wall: f64, r_frac: f64, split: f64) -> ModuleGeometry {
    ModuleGeometry {
        l1_mm: l * split,
        l2_mm: l * (1.0 - split),
        vertebra_length_mm: 5.0,
        vertebra_diameter_mm: d,
        tube_outer_diameter_mm: d + 2.0 * wall,
        tendon_offset_mm: r_frac * d / 2.0,
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= REL_TOL * a.abs().max(b.abs()).max(1e-3)
}

/// [`close`] for a central difference of a function whose value is `value`: its rounding error,
/// ≈ ε·|value|/H, is added to the tolerance. Near a minimum of a large tension (423.7 N at
/// slope −0.0019 N/rad) that rounding is 1e-7, over the relative tolerance, while the slope agrees
/// to 3e-9 with H = 1e-5.
fn close_fd(a: f64, b: f64, value: f64) -> bool {
    (a - b).abs() <= REL_TOL * a.abs().max(b.abs()).max(1e-3) + 8.0 * f64::EPSILON * value.abs() / H
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn tube_slope_matches_finite_difference(
        l in 1.0..15.0f64, d in 2.0..3.5f64, wall in 0.1..1.5f64,
        theta_deg in 0.5..170.0f64, mu in 0.1..3.0f64, tube_radius in any::<bool>(),
    ) {
        let g = geometry(l, d, wall, 0.5, 0.5);
        let p = if tube_radius { MomentPrefactor::TubeRadius } else { MomentPrefactor::JointLength };
        let m = TubeMoment::new(&g, p).unwrap();
        let th = theta_deg.to_radians();
        let fd = (m.moment_n_mm(th + H, mu) - m.moment_n_mm(th - H, mu)) / (2.0 * H);
        let (_, slope) = m.moment_and_slope(th, mu);
        prop_assert!(close(slope, fd), "slope {} vs fd {}", slope, fd);
    }

    #[test]
    fn quasi_static_slope_matches_finite_difference(
        l in 1.0..15.0f64, d in 2.0..3.5f64, wall in 0.1..1.5f64, r_frac in 0.2..1.0f64,
        theta_deg in 0.5..100.0f64, mu in 0.1..3.0f64, arm in 0usize..3, grav in 0usize..3,
        contact in 0.0..0.5f64,
    ) {
        let g = geometry(l, d, wall, r_frac, 0.5);
        let arm = [TendonArm::FullAngle, TendonArm::HalfAngle, TendonArm::Offset][arm];
        let gravity = [Gravity::Neglected, Gravity::Assisting, Gravity::Opposing][grav];
        let loads = Loads { vertebra_weight_n: 0.01, gravity, contact_force_n: contact };
        let opts = QuasiStaticOptions { prefactor: MomentPrefactor::JointLength, arm };
        let m = QuasiStatic::new(g, mu, loads, opts).unwrap();
        let th = theta_deg.to_radians();
        prop_assume!(th + H < m.max_angle_rad() * 0.99);
        let fd = (m.tension_and_slope(th + H).0 - m.tension_and_slope(th - H).0) / (2.0 * H);
        let (t, slope) = m.tension_and_slope(th);
        prop_assert!(close_fd(slope, fd, t), "dT/dθ {} vs fd {} at T {}", slope, fd, t);
    }

    #[test]
    fn virtual_work_jacobian_matches_finite_difference(
        n in 1usize..5, l in 2.0..12.0f64, mu in 0.2..2.0f64, tension in 0.5..15.0f64,
        th in proptest::collection::vec(-60.0..60.0f64, 5), coupled in any::<bool>(),
        grav in 0usize..3, mu_f in 0.0..0.5f64, mu_r in 0.0..1.0f64,
    ) {
        let gravity = [Gravity::Neglected, Gravity::Assisting, Gravity::Opposing][grav];
        let loads = Loads { vertebra_weight_n: 0.02, gravity, contact_force_n: 0.0 };
        let friction = Friction { mu_f, mu_r, tendon_normal_load_n: 0.1, ..Friction::default() };
        let coupling = if coupled { Coupling::Printed } else { Coupling::Uncoupled };
        let joints = (0..n)
            .map(|k| VwJoint { geometry: ModuleGeometry::nominal(l), mu: mu * (1.0 + 0.1 * k as f64) })
            .collect();
        let m = VirtualWork::new(joints, loads, friction, VwOptions { coupling, ..Default::default() }).unwrap();
        let theta: Vec<f64> = th[..n].iter().map(|d| d.to_radians()).collect();
        let mut j = nalgebra::DMatrix::zeros(n, n);
        m.jacobian(tension, &theta, &mut j);
        let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
        for c in 0..n {
            let mut tp = theta.clone();
            let mut tm = theta.clone();
            tp[c] += H;
            tm[c] -= H;
            m.residuals(tension, &tp, &mut rp);
            m.residuals(tension, &tm, &mut rm);
            for r in 0..n {
                let fd = (rp[r] - rm[r]) / (2.0 * H);
                prop_assert!(close(j[(r, c)], fd), "J[{},{}] = {} vs fd {}", r, c, j[(r, c)], fd);
            }
        }
    }
}
