//! The `kinematics`, `pose-error` and `design-opt` subcommands through the real binary.

use crate::util;
use util::{assert_refused, csv_rows, run};

fn col(h: &[String], name: &str) -> usize {
    h.iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {h:?}"))
}

/// `pose-error` with no arguments prints Table 3.2's seven rows and the combined e_pose.
#[test]
fn pose_error_without_arguments_is_table_3_2() {
    let (code, out, err) = run(&["pose-error", "--format", "csv"]);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = csv_rows(&out);
    assert_eq!(rows.len(), 8);
    let (p, pp) = (col(&h, "position_error_mm"), col(&h, "paper_position_mm"));
    for r in &rows[..7] {
        let (a, b): (f64, f64) = (r[p].parse().unwrap(), r[pp].parse().unwrap());
        // 3 printed decimals.
        assert!((a - b).abs() <= 5e-4, "{r:?}");
        assert_eq!(r[col(&h, "status")], "reproduced");
    }
    let combined: f64 = rows[7][p].parse().unwrap();
    assert!((combined - 2.446).abs() <= 1e-3, "{combined}");
    assert!(
        err.contains("0.008°"),
        "note on the orientation part: {err}"
    );
}

/// `kinematics fk` with no arguments evaluates motions A–E and says where Table 3.4 is off.
#[test]
fn fk_without_arguments_is_table_3_4() {
    let (code, out, err) = run(&["kinematics", "fk", "--format", "csv"]);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = csv_rows(&out);
    let names: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(names, ["A", "B", "C", "D", "E"]);
    for r in &rows {
        let d: f64 = r[col(&h, "paper_diff_mm")].parse().unwrap();
        assert!(d <= 0.15, "{}: {d} mm", r[0]);
    }
    assert_eq!(rows[3][col(&h, "within_limits")], "no");
    assert!(
        err.contains("D_p = -0.54 mm")
            && err.contains("Z-Y-X Euler angles in radians")
            && err.contains("-40.9"),
        "{err}"
    );
}

#[test]
fn fk_with_joints_prints_rotation_and_euler_angles() {
    let (code, out, err) = run(&["kinematics", "fk", "--q", "10,0,0,0,0,0", "--format", "csv"]);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = csv_rows(&out);
    let z: f64 = rows[0][col(&h, "z_mm")].parse().unwrap();
    assert!((z - 9.0).abs() < 1e-9, "{z}");
    // Sensor axis straight up: r31 = 1 (x̂ = +z), ZYZ β = 90°.
    assert_eq!(rows[0][col(&h, "r31")], "1.000000");
    assert_eq!(rows[0][col(&h, "zyz_beta_deg")], "90.0000");
}

/// `kinematics ik` by motion name reaches the wall normal and compares with Table 3.4.
#[test]
fn ik_by_motion_name() {
    let (code, out, err) = run(&["kinematics", "ik", "--motion", "d,B", "--format", "csv"]);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = csv_rows(&out);
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert_eq!(r[col(&h, "converged")], "true", "{r:?}");
        let e: f64 = r[col(&h, "position_error_mm")].parse().unwrap();
        let a: f64 = r[col(&h, "axis_error_deg")].parse().unwrap();
        assert!(e <= 0.01 && a <= 0.01, "{r:?}");
        assert!(
            r[col(&h, "paper_meets_own_tolerance")].starts_with("no"),
            "{r:?}"
        );
    }
    assert!(
        err.contains("no motion of Table 3.4 meets its own tolerance"),
        "{err}"
    );
}

/// IK non-convergence is a report with exit code 3, never a panic.
#[test]
fn ik_non_convergence_is_partial() {
    let (code, out, err) = run(&[
        "kinematics",
        "ik",
        "--motion",
        "A",
        "--max-iterations",
        "5",
        "--format",
        "csv",
    ]);
    assert_eq!(code, 3, "{out}\n{err}");
    assert!(err.contains("A: not converged after 5 iterations"), "{err}");
    let (h, rows) = csv_rows(&out);
    assert_eq!(rows[0][col(&h, "converged")], "false");
}

#[test]
fn ik_target_off_the_wall_and_nan_are_errors() {
    let (code, _, err) = run(&["kinematics", "ik", "--target", "0,0,0"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("target (0, 0, 0) mm") && err.contains("inside the bladder wall"),
        "{err}"
    );
    let (code, _, err) = run(&["kinematics", "ik", "--target", "1,nan,2"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("target") && err.contains("not finite"),
        "{err}"
    );
    let (code, _, err) = run(&["kinematics", "fk", "--motion", "F"]);
    assert_eq!(code, 1);
    assert!(err.contains("unknown motion 'F'"), "{err}");
}

/// A robot file with inverted limits: the error names the file, line, key and value.
#[test]
fn bad_robot_file_names_file_line_key_value() {
    let dir = tempfile::tempdir().unwrap();
    let text = tendon_bench::kinematics::robot::BUNDLED_ROBOT_TOML.replacen(
        "limits_mm = [0.0, 130.0]",
        "limits_mm = [130.0, 0.0]",
        1,
    );
    let line = text[..text.find("limits_mm = [130.0").unwrap()]
        .matches('\n')
        .count()
        + 1;
    let path = dir.path().join("robot.toml");
    std::fs::write(&path, &text).unwrap();
    let p = path.to_str().unwrap();
    let (code, _, err) = run(&["kinematics", "fk", "--robot", p]);
    assert_eq!(code, 1);
    assert!(
        err.contains(&format!("{p} line {line}: row 6: limits_mm = [130, 0]"))
            && err.contains("inverted"),
        "{err}"
    );
    let text = tendon_bench::kinematics::robot::BUNDLED_ROBOT_TOML.replacen(
        "type = \"fixed\"",
        "type = \"spherical\"",
        1,
    );
    std::fs::write(&path, &text).unwrap();
    let (code, _, err) = run(&["pose-error", "--robot", p]);
    assert_eq!(code, 1);
    assert!(err.contains("spherical") && err.contains(" line "), "{err}");
}

/// A small grid through the binary writes grid.csv and map.svg; nothing in the input folder.
#[test]
fn grid_writes_csv_and_map() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("grid");
    let (code, stdout, err) = run(&[
        "kinematics",
        "grid",
        "--elevations",
        "4",
        "--azimuths",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--format",
        "csv",
    ]);
    assert_eq!(code, 0, "{err}");
    let (_, rows) = csv_rows(&stdout);
    assert_eq!(rows[0], ["points", "12"]);
    let (h, g) = csv_rows(&std::fs::read_to_string(out.join("grid.csv")).unwrap());
    assert_eq!(g.len(), 12);
    // The ring next to the entrance (elevation −67.5°) and above are reachable.
    for r in g
        .iter()
        .filter(|r| r[col(&h, "elevation_deg")].parse::<f64>().unwrap() > -60.0)
    {
        assert_eq!(r[col(&h, "reachable")], "true", "{r:?}");
    }
    let svg = std::fs::read_to_string(out.join("map.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("azimuth (deg)"));
    // A second grid into the same folder replaces the first only with --force; the old
    // spelling --out-dir still works.
    let again = |extra: &[&str]| {
        let mut a = vec![
            "kinematics",
            "grid",
            "--elevations",
            "2",
            "--azimuths",
            "2",
            "--out-dir",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        run(&a)
    };
    let (code, _, err) = again(&[]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("--force"), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("grid.csv"))
            .unwrap()
            .lines()
            .count(),
        13,
        "the refused run left the first grid alone"
    );
    let (code, _, err) = again(&["--force"]);
    assert_eq!(code, 0, "{err}");
    let (_, g) = csv_rows(&std::fs::read_to_string(out.join("grid.csv")).unwrap());
    assert_eq!(g.len(), 4);
}

#[test]
fn draw_and_ik_write_svg_and_path() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("a.svg");
    let (code, _, err) = run(&[
        "kinematics",
        "draw",
        "--motion",
        "A",
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("front (x–z)") && text.contains("top (x–y)"));
    let path = dir.path().join("path.csv");
    let (code, _, err) = run(&[
        "kinematics",
        "ik",
        "--motion",
        "E",
        "--path",
        path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = csv_rows(&std::fs::read_to_string(&path).unwrap());
    assert!(rows.len() > 2);
    let last = rows.last().unwrap();
    assert!(last[col(&h, "position_error_mm")].parse::<f64>().unwrap() <= 0.01);
    assert!(last[col(&h, "task_yoshikawa_w")].parse::<f64>().unwrap() > 1.0);
}

#[test]
fn jacobian_reports_rank_5() {
    let (code, out, err) = run(&["kinematics", "jacobian", "--motion", "C", "--format", "csv"]);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = csv_rows(&out);
    assert_eq!(rows.len(), 6);
    assert_eq!(rows[0][col(&h, "rank")], "5");
    assert!(err.contains("rank 5 everywhere"), "{err}");
}

/// `design-opt` with no arguments: as-designed matches Table 2.8; the optimum is reported with
/// its active constraints; the printed optimum is flagged.
#[test]
fn design_opt_compares_with_table_2_8() {
    let (code, out, err) = run(&["design-opt", "--format", "csv"]);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = csv_rows(&out);
    assert_eq!(rows.len(), 8);
    let t = col(&h, "tension_n");
    let as_designed: f64 = rows[0][t].parse().unwrap();
    assert!((as_designed / 11.38 - 1.0).abs() < 0.005, "{as_designed}");
    assert!(
        rows[1][col(&h, "status")].contains("l1_mm = 1.55 < 2.5"),
        "{:?}",
        rows[1]
    );
    let opt = &rows[2];
    assert!(opt[col(&h, "status")].starts_with("converged"), "{opt:?}");
    assert!(
        opt[col(&h, "active")].contains("g2 D - d - t_min")
            && opt[col(&h, "active")].contains("l2_mm <= 10"),
        "{opt:?}"
    );
    let red: f64 = opt[col(&h, "reduction_vs_as_designed")].parse().unwrap();
    assert!(red > 4.58, "{red}");
    assert!(err.contains("does not reproduce"), "{err}");
}

/// `pose-error` and `kinematics` refuse non-finite numbers, variations beyond ±10 mm and
/// unbounded iteration counts or grids, naming flag, value and bound.
#[test]
fn kinematics_inputs_are_bounded_with_the_bound_in_the_message() {
    assert_refused(
        &["pose-error", "--deltas-mm", "1e308,0,0"],
        "--deltas-mm",
        "1e308",
        "[-10, 10] mm",
    );
    assert_refused(
        &["kinematics", "ik", "--motion", "A", "--tol-mm", "NaN"],
        "--tol-mm",
        "NaN",
        "not a finite number",
    );
    assert_refused(
        &[
            "kinematics",
            "ik",
            "--motion",
            "A",
            "--max-iterations",
            "100000000",
        ],
        "--max-iterations",
        "100000000",
        "at most 1000000",
    );
    assert_refused(
        &[
            "kinematics",
            "grid",
            "--elevations",
            "18446744073709551615",
            "--azimuths",
            "2",
        ],
        "grid",
        "18446744073709551615",
        "1,000,000 points",
    );
}
