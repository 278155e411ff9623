//! The `model` and `reproduce` subcommands through the real binary.

use crate::util;
use util::{assert_refused, csv_rows, run};

#[test]
fn tension_at_90_degrees_matches_table_2_8() {
    let (code, out, err) = run(&["model", "tension", "--theta-deg", "90", "--mu", "0.22"]);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = csv_rows(&out);
    assert_eq!(h, ["theta_deg", "tension_n", "status"]);
    let t: f64 = rows[0][1].parse().unwrap();
    // Table 2.8: 11.38 N, tolerance 0.5 %.
    assert!((t / 11.38 - 1.0).abs() < 0.005, "{t} N");
}

#[test]
fn angle_inverts_tension() {
    let (code, out, err) = run(&[
        "model",
        "angle",
        "--tension-n",
        "11.385933",
        "--mu",
        "0.22",
        "--format",
        "csv",
    ]);
    assert_eq!(code, 0, "{err}");
    let (_, rows) = csv_rows(&out);
    let th: f64 = rows[0][1].parse().unwrap();
    assert!((th - 90.0).abs() < 1e-4, "{th}°");
}

#[test]
fn vw_sweep_writes_csv_file_atomically() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("vw.csv");
    let (code, out, err) = run(&[
        "model",
        "vw",
        "--joints",
        "3",
        "--length-mm",
        "6",
        "--tension-n",
        "1:10@5",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let file = std::fs::read_to_string(&path).unwrap();
    assert_eq!(file, out, "file and stdout carry the same CSV");
    let (h, rows) = csv_rows(&file);
    assert_eq!(
        &h[..4],
        ["tension_n", "theta1_deg", "theta2_deg", "theta3_deg"]
    );
    assert_eq!(rows.len(), 5);
    for r in &rows {
        assert_eq!(r[5], "true", "converged: {r:?}");
        let th: Vec<f64> = r[1..4].iter().map(|v| v.parse().unwrap()).collect();
        assert!(
            th[0] > th[1] && th[1] > th[2],
            "printed coupling orders the joints: {th:?}"
        );
    }
}

#[test]
fn unreachable_tension_is_partial_with_named_parameter() {
    let (code, out, err) = run(&[
        "model",
        "angle",
        "--tension-n",
        "1,1000000",
        "--arm",
        "offset",
    ]);
    assert_eq!(code, 3, "{out}\n{err}");
    assert!(
        err.contains("tension_n = 1000000") && err.contains("cannot be reached"),
        "{err}"
    );
    let (_, rows) = csv_rows(&out);
    assert_eq!(rows[0][2], "ok");
    assert!(rows[1][2].contains("cannot be reached"));
}

/// A virtual-work solve that did not converge (1 MN on three 6 mm joints: the tendon crosses
/// the joint axis) leaves its angle cells empty (NaN) instead of the point it stopped at, which
/// is no solution; the converged row beside it keeps its numbers, and the run is partial.
#[test]
fn an_unconverged_virtual_work_row_has_no_angles() {
    let (code, out, err) = run(&[
        "model",
        "vw",
        "--joints",
        "3",
        "--length-mm",
        "6",
        "--tension-n",
        "1e6,5",
        "--mu-n-per-mm2",
        "0.91",
    ]);
    assert_eq!(code, 3, "{out}\n{err}");
    let (h, rows) = csv_rows(&out);
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    assert_eq!(rows[0][col("converged")], "false", "{out}");
    for c in ["theta1_deg", "theta2_deg", "theta3_deg", "total_deg"] {
        assert!(
            !rows[0][col(c)].parse::<f64>().is_ok_and(f64::is_finite),
            "{out}"
        );
        assert!(
            rows[1][col(c)].parse::<f64>().is_ok_and(f64::is_finite),
            "{out}"
        );
    }
}

#[test]
fn expfit_reports_radians_and_r_squared() {
    let (code, out, err) = run(&["model", "expfit", "--length-mm", "3", "--mu", "0.91"]);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = csv_rows(&out);
    let i = h.iter().position(|c| c == "r_squared").unwrap();
    let r2: f64 = rows[0][i].parse().unwrap();
    assert!(r2 > 0.9999, "R² {r2}");
    assert!(rows[0].contains(&"rad".to_string()));
}

/// Each bad parameter gives exit 1 and an error naming the parameter and its value.
#[test]
fn bad_parameters_are_named() {
    let cases: &[(&[&str], &str)] = &[
        (&["model", "tension", "--length-mm", "0"], "length_mm = 0"),
        (&["model", "tension", "--length-mm", "-3"], "length_mm = -3"),
        (&["model", "tension", "--l2-mm", "-1"], "l2_mm = -1"),
        (
            &["model", "tension", "--tube-outer-diameter-mm", "2.5"],
            "tube_outer_diameter_mm = 2.5",
        ),
        (&["model", "tension", "--mu", "0"], "--mu-n-per-mm2 = 0"),
        (
            &["model", "tension", "--mu", "-0.5"],
            "--mu-n-per-mm2 = -0.5",
        ),
        // Non-finite numbers are refused by the argument parser (usage error, exit 2).
        (
            &["model", "tension", "--mu", "NaN"],
            "invalid value 'NaN' for '--mu",
        ),
        (
            &["model", "moment", "--mu", "inf"],
            "invalid value 'inf' for '--mu",
        ),
        (
            &["model", "tension", "--tendon-offset-mm", "2"],
            "tendon_offset_mm = 2",
        ),
        (
            &["model", "tension", "--theta-deg", "200"],
            "theta_deg = 200",
        ),
        (&["model", "moment", "--theta-deg", "-5"], "theta_deg = -5"),
        (&["model", "angle", "--tension-n", "-2"], "tension_n = -2"),
        (&["model", "vw", "--tension-n", "-2"], "tension_n = -2"),
        (&["model", "vw", "--joints", "0"], "joints = 0"),
        (
            &["model", "vw", "--joints", "2", "--mu", "1,2,3"],
            "--mu-n-per-mm2 has 3 values",
        ),
        (&["model", "vw", "--mu-r", "-1"], "mu_r = -1"),
        (
            &["model", "tension", "--vertebra-weight-n", "-1"],
            "vertebra_weight_n = -1",
        ),
        (
            &["model", "tension", "--theta-deg", "abc"],
            "'abc' is not a number",
        ),
    ];
    for (args, needle) in cases {
        let (code, out, err) = run(args);
        assert!(
            code == 1 || code == 2 || code == 3,
            "{args:?}: exit {code}\n{out}\n{err}"
        );
        assert!(
            err.contains(needle),
            "{args:?}: stderr lacks '{needle}':\n{err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn theta_at_arm_limit_is_partial_not_panic() {
    // 150° is beyond the quasi-static arm's zero, 180° − atan(r_T/l₂) = 146.31° for the nominal
    // 3 mm module.
    let (code, out, err) = run(&["model", "tension", "--theta-deg", "10,150"]);
    assert_eq!(code, 3, "{out}\n{err}");
    assert!(
        err.contains("theta_deg = 150") && err.contains("146.31"),
        "{err}"
    );
}

/// Angles between the former limit 90° + atan(r_T/l₂) and the arm's real zero
/// 180° − atan(r_T/l₂) are evaluated. Reference values: the independent quadrature of
/// `quasi_static::tests::tension_near_the_arm_limit_matches_direct_quadrature` (43.5945 N at 130°,
/// 3 mm, μ 0.22) and its inverse at 12 mm (109.8°, 0.1° as the issue gives it).
#[test]
fn large_angles_below_the_arm_zero_are_evaluated() {
    let (code, out, err) = run(&["model", "tension", "--theta-deg", "130", "--mu", "0.22"]);
    assert_eq!(code, 0, "{out}\n{err}");
    let (_, rows) = csv_rows(&out);
    let t: f64 = rows[0][1].parse().unwrap();
    assert!((t - 43.5945).abs() < 1e-3, "{t} N");
    let (code, out, err) = run(&[
        "model",
        "angle",
        "--length-mm",
        "12",
        "--tension-n",
        "5.92",
        "--mu",
        "0.22",
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    let (_, rows) = csv_rows(&out);
    let th: f64 = rows[0][1].parse().unwrap();
    assert!((th - 109.8).abs() < 0.05, "{th}°");
}

/// Joint friction resists motion and cannot drive it: below the break-away moment
/// M_f = (W + F_C)·r_f·sin(atan μ_R) = 0.378 N·mm (T·r_T = 0.001 N·mm here) the joint stays at 0°,
/// and the output says it is held by friction (it bent −0.195° before).
#[test]
fn joint_friction_holds_the_joint_instead_of_bending_it_backwards() {
    let (code, out, err) = run(&[
        "model",
        "vw",
        "--joints",
        "1",
        "--length-mm",
        "6",
        "--tension-n",
        "0.001",
        "--mu-r",
        "1",
        "--contact-force-n",
        "1",
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    let (h, rows) = csv_rows(&out);
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let th: f64 = rows[0][col("theta1_deg")].parse().unwrap();
    assert_eq!(th, 0.0, "{out}");
    assert_eq!(rows[0][col("converged")], "true");
    assert_eq!(rows[0][col("held_by_friction")], "1");
    assert!(
        rows[0][col("notes")].contains("joint 1: held straight by joint friction")
            && err.contains("held straight"),
        "{out}\n{err}"
    );
}

/// A tendon tension floored at 0 by channel friction is reported per joint: μ_f = 2 with a 0.75 N
/// normal load removes 1.5 N per channel, so at 1 N joints 2 and 3 are slack.
#[test]
fn floored_tension_is_reported_per_joint() {
    let (code, out, err) = run(&[
        "model",
        "vw",
        "--joints",
        "3",
        "--length-mm",
        "6",
        "--tension-n",
        "1,4",
        "--mu-f",
        "2",
        "--tendon-normal-load-n",
        "0.75",
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    let (h, rows) = csv_rows(&out);
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    assert_eq!(rows[0][col("tension_floored")], "2;3");
    assert!(rows[0][col("notes")].contains("joint 2: tendon tension floored at 0 N"));
    assert!(
        err.contains("joint 3: tendon tension floored at 0 N"),
        "{err}"
    );
    assert_eq!(rows[1][col("tension_floored")], "");
    assert_eq!(rows[1][col("notes")], "");
}

#[test]
fn usage_errors_exit_2_and_help_lists_exit_codes() {
    let (code, _, _) = run(&["model", "tension", "--no-such-flag"]);
    assert_eq!(code, 2);
    let (code, out, _) = run(&["--help"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("Exit codes:") && out.contains("3  partial"),
        "{out}"
    );
}

#[test]
fn reproduce_writes_its_tables() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, err) = run(&["reproduce", "--out", dir.path().to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("Table 2.8") && out.contains("Table 3.6"));
    let csv = std::fs::read_to_string(dir.path().join("reproduce.csv")).unwrap();
    let (h, rows) = csv_rows(&csv);
    assert_eq!(
        h,
        [
            "source",
            "quantity",
            "paper",
            "computed",
            "as stated",
            "deviation",
            "status",
            "note"
        ]
    );
    let status = |src: &str, q: &str| -> String {
        rows.iter()
            .find(|r| r[0] == src && r[1].contains(q))
            .map(|r| r[6].clone())
            .unwrap()
    };
    assert_eq!(status("Table 2.8", "as designed, μ = 0.22"), "reproduced");
    assert_eq!(status("Table 2.8", "optimised, μ = 2"), "not reproducible");
    assert_eq!(
        status("Table 3.6", "μ_R = 0, T = 15.00 N"),
        "consistent by construction"
    );
    assert_eq!(
        status("Table 3.4", "motion A: E_ζ"),
        "reproduced, claim fails"
    );
    assert!(
        err.contains("consistent by construction") && err.contains("claim fails"),
        "summary line: {err}"
    );
    assert!(std::fs::read_to_string(dir.path().join("reproduce.md"))
        .unwrap()
        .contains("| Table 3.6 |"));
}

/// Every numeric input of `model` that controls work or is bounded by physics is range-checked,
/// the bound in the message: joints (≤ 20), sweep sizes (≤ 10⁶ values, ≤ 10⁴ VW tensions), μ
/// (≤ 10⁵ N/mm²), and NaN/inf in any number flag.
#[test]
fn model_inputs_are_bounded_with_the_bound_in_the_message() {
    assert_refused(
        &["model", "vw", "--joints", "1000"],
        "--joints",
        "1000",
        "at most 20",
    );
    assert_refused(
        &["model", "tension", "--theta-deg", "1:10@100000000"],
        "theta_deg",
        "100000000",
        "at most 1000000",
    );
    assert_refused(
        &["model", "vw", "--tension-n", "0:1@20000"],
        "--tension-n",
        "20000",
        "at most 10000",
    );
    assert_refused(
        &["model", "tension", "--mu", "1e308"],
        "--mu",
        "1e308",
        "100000",
    );
    assert_refused(
        &["model", "vw", "--mu", "0.91,1e308", "--joints", "2"],
        "--mu",
        "1e308",
        "100000",
    );
    assert_refused(
        &["model", "tension", "--mu", "NaN"],
        "--mu",
        "NaN",
        "not a finite number",
    );
    assert_refused(
        &["model", "angle", "--length-mm", "inf"],
        "--length-mm",
        "inf",
        "not a finite number",
    );
    assert_refused(
        &["model", "vw", "--contact-force-n=-inf"],
        "--contact-force-n",
        "-inf",
        "not a finite number",
    );
    // Friction coefficients and loads are bounded by the physics they model.
    assert_refused(
        &["model", "vw", "--mu-f", "60000"],
        "mu_f",
        "60000",
        "between 0 and 5",
    );
    assert_refused(
        &["model", "vw", "--mu-r", "12"],
        "mu_r",
        "12",
        "between 0 and 5",
    );
    assert_refused(
        &["model", "vw", "--contact-force-n", "1e6"],
        "contact_force_n",
        "1000000",
        "between 0 and 100 N",
    );
    assert_refused(
        &["model", "vw", "--vertebra-weight-n", "500"],
        "vertebra_weight_n",
        "500",
        "between 0 and 100 N",
    );
    assert_refused(
        &["model", "vw", "--tendon-normal-load-n", "1e4"],
        "tendon_normal_load_n",
        "10000",
        "between 0 and 100 N",
    );
    // The geometry bound lives in the library: every command that builds a module gets it.
    assert_refused(
        &["model", "moment", "--l1-mm", "2000"],
        "l1_mm",
        "2000",
        "≤ 1000 mm",
    );
}
