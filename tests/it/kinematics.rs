//! Kinematics against the dissertation's tables (3.2, 3.4), finite differences and seeded
//! synthetic round trips; bad descriptions and targets.

use nalgebra::Vector3;
use proptest::prelude::*;
use rand::{rngs::StdRng, RngExt, SeedableRng};
use tendon_bench::kinematics::ik::{default_starts, solve_multistart, IkSettings};
use tendon_bench::kinematics::motions::INITIAL_Q_DISPLAY;
use tendon_bench::kinematics::pose_error::{
    combined_tolerances, pose_error, table_3_2, PAPER_COMBINED_POSITION_MM, TABLE_3_2_DELTAS_MM,
};
use tendon_bench::kinematics::robot::BUNDLED_ROBOT_TOML;
use tendon_bench::kinematics::rotation::angle_between;
use tendon_bench::kinematics::{solve, Ellipsoid, IkGoal, Orientation, Robot, TABLE_3_4};

/// Table 3.2, every row, to its 3 printed decimals (|ours − paper| ≤ 0.0005 mm and °).
#[test]
fn table_3_2_every_row_to_three_decimals() {
    let r = Robot::bundled();
    let rows = table_3_2(&r, &[0.0; 6], TABLE_3_2_DELTAS_MM).unwrap();
    assert_eq!(rows.len(), 7);
    for row in rows {
        let e = row.error;
        assert!(
            (e.position_error_mm - row.paper_position_mm).abs() <= 5e-4,
            "{}: {} mm vs {}",
            row.label,
            e.position_error_mm,
            row.paper_position_mm
        );
        assert!(
            (e.orientation_error_deg - row.paper_orientation_deg).abs() <= 5e-4,
            "{}: {}°",
            row.label,
            e.orientation_error_deg
        );
    }
}

/// Combined e_pose position 2.446 mm ± 0.001 (Section 3.1.2).
#[test]
fn combined_pose_error_is_2_446_mm() {
    let r = Robot::bundled();
    let e = pose_error(&r, &[0.0; 6], &combined_tolerances(&r, TABLE_3_2_DELTAS_MM)).unwrap();
    assert!(
        (e.position_error_mm - PAPER_COMBINED_POSITION_MM).abs() <= 1e-3,
        "{} mm",
        e.position_error_mm
    );
    // The dissertation prints 0.008°; five 0.002° joints give 0.006° (reported, not forced).
    assert!(
        (e.orientation_error_deg - 0.006).abs() < 1e-4,
        "{}°",
        e.orientation_error_deg
    );
}

/// The influence of a vertebra dimension equals a finite difference of FK with the module
/// pitch changed (bent configuration, where the links are not collinear).
#[test]
fn vertebra_influence_matches_finite_difference() {
    let r = Robot::bundled();
    let q = r
        .q_from_display(&[30.0, 20.0, 10.0, -15.0, 40.0, 90.0])
        .unwrap();
    let h = 1e-6;
    let fd = (r.with_module_pitch_delta(h).fk(&q).position_mm
        - r.with_module_pitch_delta(-h).fk(&q).position_mm)
        / (2.0 * h);
    let an = pose_error(
        &r,
        &q,
        &[tendon_bench::kinematics::pose_error::Tolerance::VertebraLength(1.0)],
    )
    .unwrap();
    assert!(
        (fd.norm() - an.position_error_mm).abs() < 1e-6,
        "{} vs {}",
        fd.norm(),
        an.position_error_mm
    );
}

/// Table 3.4's evaluated positions from its computed joints within 0.15 mm (the acceptance tolerance).
#[test]
fn table_3_4_positions_within_0_15_mm() {
    let r = Robot::bundled();
    for m in TABLE_3_4.iter() {
        let q = r.q_from_display(&m.q_display).unwrap();
        let d = (r.fk(&q).position_mm - Vector3::from(m.evaluated_mm)).norm();
        assert!(d <= 0.15, "motion {}: {d} mm", m.name);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]
    /// The analytic Jacobian against central differences of FK (1e-6 step; tolerance 1e-5 in
    /// mm/rad and rad/rad) over the joint box.
    #[test]
    fn jacobian_matches_finite_differences(
        dp in 0.0f64..130.0, r1 in -3.1f64..3.1, p in -1.5f64..1.5, y in -1.5f64..1.5,
        r2 in -3.1f64..3.1, th in -7.8f64..7.8,
    ) {
        let r = Robot::bundled();
        let q = [dp, r1, p, y, r2, th];
        let (p0, j) = r.jacobian(&q);
        let h = 1e-6;
        for c in 0..6 {
            let (mut a, mut b) = (q, q);
            a[c] += h;
            b[c] -= h;
            let (pa, pb) = (r.fk(&a), r.fk(&b));
            let dv = (pa.position_mm - pb.position_mm) / (2.0 * h);
            let dr = (pa.rotation - pb.rotation) / (2.0 * h) * p0.rotation.transpose();
            let dw = Vector3::new(dr[(2, 1)], dr[(0, 2)], dr[(1, 0)]);
            for k in 0..3 {
                prop_assert!((dv[k] - j[(k, c)]).abs() < 1e-5, "v{} col {}: {} vs {}", k, c, dv[k], j[(k, c)]);
                prop_assert!((dw[k] - j[(k + 3, c)]).abs() < 1e-5, "w{} col {}", k, c);
            }
        }
    }
}

/// FK → IK round trip on seeded random configurations inside the limits: IK recovers the
/// position within 0.1 mm and the orientation within 0.1° (sensor-axis goal and full-frame goal).
#[test]
fn fk_ik_round_trip_on_random_configurations() {
    let r = Robot::bundled();
    let mut rng = StdRng::seed_from_u64(20260512);
    let starts = default_starts(&r);
    let settings = IkSettings::default();
    for i in 0..30 {
        let qd = [
            rng.random_range(5.0..70.0),
            rng.random_range(-180.0..180.0),
            rng.random_range(-60.0..60.0),
            rng.random_range(-60.0..60.0),
            rng.random_range(-180.0..180.0),
            rng.random_range(-200.0..200.0),
        ];
        let q = r.q_from_display(&qd).unwrap();
        let pose = r.fk(&q);
        for (kind, orientation) in [
            ("axis", Orientation::Axis(pose.tool_axis())),
            ("frame", Orientation::Frame(pose.rotation)),
        ] {
            let goal = IkGoal {
                position_mm: pose.position_mm,
                orientation,
            };
            let s = solve_multistart(&r, &goal, &starts, &settings)
                .unwrap()
                .solution;
            assert!(
                s.report.converged,
                "config {i} {qd:?} ({kind}): {:?}",
                s.report
            );
            let got = r.fk(&s.q);
            let dp = (got.position_mm - pose.position_mm).norm();
            let da = match orientation {
                Orientation::Frame(_) => angle_between(&got.rotation, &pose.rotation),
                _ => got.tool_axis().angle(&pose.tool_axis()),
            }
            .to_degrees();
            assert!(
                dp <= 0.1 && da <= 0.1,
                "config {i} ({kind}): {dp} mm, {da}°"
            );
            assert!(r.check_limits(&s.q).is_ok());
        }
    }
}

/// Every Table 3.4 desired point is reached normal to the wall from the table's initial pose.
#[test]
fn table_3_4_targets_are_reached_normal_to_the_wall() {
    let r = Robot::bundled();
    let b = Ellipsoid::bundled();
    let q0 = r.q_from_display(&INITIAL_Q_DISPLAY).unwrap();
    for m in TABLE_3_4.iter() {
        let goal = IkGoal::on_wall(&b, Vector3::from(m.desired_mm)).unwrap();
        let s = solve(&r, &goal, &q0, &IkSettings::default()).unwrap();
        assert!(s.report.converged, "motion {}: {:?}", m.name, s.report);
        let axis_err = s
            .pose
            .tool_axis()
            .angle(&b.outward_normal(&goal.position_mm))
            .to_degrees();
        assert!(
            s.report.position_error_mm <= 0.01 && axis_err <= 0.01,
            "motion {}: {axis_err}°",
            m.name
        );
    }
}

/// Non-convergence is a report: an iteration budget of 3 cannot reach motion A.
#[test]
fn non_convergence_is_a_report() {
    let r = Robot::bundled();
    let b = Ellipsoid::bundled();
    let q0 = r.q_from_display(&INITIAL_Q_DISPLAY).unwrap();
    let goal = IkGoal::on_wall(&b, Vector3::from(TABLE_3_4[0].desired_mm)).unwrap();
    let s = solve(
        &r,
        &goal,
        &q0,
        &IkSettings {
            max_iterations: 3,
            ..IkSettings::default()
        },
    )
    .unwrap();
    assert!(!s.report.converged);
    assert_eq!(s.report.iterations, 3);
    assert!(s.report.position_error_mm > 1.0, "{:?}", s.report);
}

fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).expect("needle")]
        .matches('\n')
        .count()
        + 1
}

fn bad(text: &str) -> String {
    Robot::from_toml_str(text, "bad.toml")
        .unwrap_err()
        .to_string()
}

#[test]
fn robot_file_with_a_missing_row_names_the_index() {
    let start = BUNDLED_ROBOT_TOML.find("[[row]]\nindex = 9\n").unwrap();
    let end = start + BUNDLED_ROBOT_TOML[start + 1..].find("[[row]]").unwrap() + 1;
    let text = format!(
        "{}{}",
        &BUNDLED_ROBOT_TOML[..start],
        &BUNDLED_ROBOT_TOML[end..]
    );
    let e = bad(&text);
    let line = line_of(&text, "index = 10");
    assert!(
        e.contains("bad.toml")
            && e.contains("row index 9 is missing")
            && e.contains(&format!("line {line}")),
        "{e}"
    );
}

#[test]
fn robot_file_with_a_missing_key_names_file_line_and_key() {
    let text = BUNDLED_ROBOT_TOML.replacen("d_mm = -41.0\n", "", 1);
    let e = bad(&text);
    assert!(e.starts_with("bad.toml line ") && e.contains("d_mm"), "{e}");
}

#[test]
fn unknown_joint_type_names_line_and_value() {
    let text = BUNDLED_ROBOT_TOML.replacen("type = \"prismatic\"", "type = \"helical\"", 1);
    let e = bad(&text);
    let line = line_of(&text, "type = \"helical\"");
    assert!(
        e.contains(&format!("bad.toml line {line}"))
            && e.contains("helical")
            && e.contains("prismatic"),
        "{e}"
    );
}

#[test]
fn inverted_limits_name_line_key_and_value() {
    let text = BUNDLED_ROBOT_TOML.replacen(
        "limits_deg = [-90.0, 90.0]",
        "limits_deg = [90.0, -90.0]",
        1,
    );
    let e = bad(&text);
    let line = line_of(&text, "limits_deg = [90.0, -90.0]");
    assert!(
        e.contains(&format!("bad.toml line {line}"))
            && e.contains("row 2: limits_deg = [90, -90]")
            && e.contains("inverted"),
        "{e}"
    );
}

#[test]
fn nan_and_count_mismatch_and_unknown_symbol_are_rejected() {
    let e = bad(&BUNDLED_ROBOT_TOML.replacen("d_mm = -41.0", "d_mm = nan", 1));
    assert!(e.contains("row 1: d_mm = NaN"), "{e}");
    let e = bad(&BUNDLED_ROBOT_TOML.replacen("joints = 5", "joints = 4", 1));
    assert!(
        e.contains("joints = 4") && e.contains("5 rows have type = \"continuum\""),
        "{e}"
    );
    let e = bad(&BUNDLED_ROBOT_TOML.replacen("a_mm = \"L2\"\nd_mm", "a_mm = \"L3\"\nd_mm", 1));
    assert!(e.contains("a_mm = \"L3\""), "{e}");
    let r = Robot::bundled();
    let e = r
        .q_from_display(&[1.0, 2.0, f64::NAN, 0.0, 0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("theta_P = NaN"), "{e}");
    assert!(r
        .q_from_display(&[1.0, 2.0])
        .unwrap_err()
        .to_string()
        .contains("has 2 values"));
}

#[test]
fn target_off_the_ellipsoid_is_an_error() {
    let b = Ellipsoid::bundled();
    let e = IkGoal::on_wall(&b, Vector3::new(10.0, 5.0, 0.0))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("(10, 5, 0)") && e.contains("inside the bladder wall"),
        "{e}"
    );
    let e = IkGoal::on_wall(&b, Vector3::new(0.0, 0.0, 60.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("19.000 mm outside"), "{e}");
    let e = IkGoal::on_wall(&b, Vector3::new(0.0, f64::NAN, 41.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("finite"), "{e}");
}

#[test]
fn bad_bladder_file_and_missing_file() {
    let text = tendon_bench::kinematics::bladder::BUNDLED_BLADDER_TOML.replacen(
        "width_mm = 96.0",
        "width_mm = -96.0",
        1,
    );
    let e = Ellipsoid::from_toml_str(&text, "b.toml")
        .unwrap_err()
        .to_string();
    let line = line_of(&text, "width_mm = -96.0");
    assert!(
        e.contains(&format!("b.toml line {line}: width_mm = -96")),
        "{e}"
    );
    let e = Robot::from_file(std::path::Path::new("/nonexistent/robot.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("/nonexistent/robot.toml: cannot read"), "{e}");
}
