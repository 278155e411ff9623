//! Modulus identification and validation, on synthetic truth, the paper's tables and bad
//! input.

use crate::util;
use std::path::Path;
use tendon_bench::mechanics::virtual_work::VwOptions;
use tendon_bench::mechanics::{
    Coupling, Friction, Loads, ModuleDimensions, QuasiStatic, QuasiStaticOptions, VirtualWork,
    VwSolver,
};
use tendon_bench::modulus::data::{
    average_cases, set_module, MultiJointTable, MultiRow, SinglePoint,
};
use tendon_bench::modulus::invert::{invert_points, InversionModel};
use tendon_bench::modulus::report::fit_modulus;
use tendon_bench::modulus::surface::{fit_surface, PolySurface};
use tendon_bench::modulus::synthetic::synthetic_single;
use tendon_bench::validation::multi::{predict, ChainParams};
use tendon_bench::validation::single::tension_errors;
use util::{assert_refused, csv_rows, run};

/// A smooth "true" modulus surface inside Eq 4.5's family (L mm, θ rad).
fn mu_true(l: f64, th: f64) -> f64 {
    0.20 + 0.012 * l - 0.0004 * l * l + 0.25 * th - 0.15 * th * th
}

/// On a synthetic single-module set with known μ(L, θ) and 0.15° angle noise (two cases per
/// load, seeded), the fitted Eq 4.5 surface contains the truth within its 95 % band at ≥ 90 % of
/// check points, and the quasi-static tension error is within what the noise explains.
#[test]
fn synthetic_truth_is_recovered_within_the_confidence_band() {
    let spec = InversionModel::default();
    let noise_deg = 0.15;
    let tensions: Vec<f64> = (0..13).map(|k| 2.5 + 0.35 * k as f64).collect();
    let (pts, _) = synthetic_single(
        &spec,
        &mu_true,
        &[3.0, 6.0, 9.0],
        &tensions,
        2,
        noise_deg,
        42,
    )
    .unwrap();
    let avg = average_cases(&pts);
    let (mp, bad) = invert_points(&avg, &spec);
    assert!(bad.is_empty(), "{bad:?}");
    let fit = fit_surface(&mp, PolySurface::EQ_4_5).unwrap();
    let (mut inside, mut total) = (0, 0);
    for &l in &[3.0, 4.5, 6.0, 7.5, 9.0] {
        let ths: Vec<f64> = mp
            .iter()
            .filter(|p| (p.length_mm - l).abs() < 1.6)
            .map(|p| p.theta_rad())
            .collect();
        let (lo, hi) = (
            ths.iter().copied().fold(f64::INFINITY, f64::min),
            ths.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        for k in 0..=10 {
            let th = lo + (hi - lo) * k as f64 / 10.0;
            let err = (fit.predict(l, th) - mu_true(l, th)).abs();
            total += 1;
            if err <= fit.band_half_width(l, th, 0.95) {
                inside += 1;
            }
        }
    }
    let share = inside as f64 / total as f64;
    assert!(
        share >= 0.90,
        "truth inside the 95 % band at {inside}/{total} check points"
    );
    // Tension error: the angle noise of a two-case mean (σ/√2) maps to tension through the total
    // derivative dT/dθ along the true surface, T(θ) = T_QS(θ; μ(L, θ)); its RMS over the points
    // of a length is the noise-equivalent error. Tolerance: 1.2× (a finite sample of 13).
    let fitted = |l: f64, th: f64| fit.predict(l, th);
    let (groups, _) = tension_errors(&avg, &fitted, &spec);
    let t_true = |l: f64, th: f64| {
        spec.model(l, mu_true(l, th))
            .unwrap()
            .tension_n(th)
            .unwrap()
    };
    for g in groups {
        let h = 1e-5;
        let ms: f64 = avg
            .iter()
            .filter(|p| p.length_mm == g.length_mm)
            .map(|p| {
                let th = p.bend_deg.to_radians();
                let slope = (t_true(g.length_mm, th + h) - t_true(g.length_mm, th - h)) / (2.0 * h);
                (slope * (noise_deg / 2f64.sqrt()).to_radians()).powi(2)
            })
            .sum::<f64>()
            / g.points as f64;
        let expected = ms.sqrt();
        assert!(
            g.rms_error_n <= 1.2 * expected,
            "L {} mm: rms {} N vs noise-equivalent {} N",
            g.length_mm,
            g.rms_error_n,
            expected
        );
    }
}

#[test]
fn bare_fit_modulus_runs_on_the_bundled_data() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fm");
    let (code, stdout, err) = run(&["fit-modulus", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("RECONSTRUCTED") && stdout.contains("poly24"));
    for f in [
        "fit-statistics.csv",
        "coefficients.csv",
        "lengths.csv",
        "surfaces.csv",
        "points.csv",
        "mu-surface.svg",
        "mu-surface.png",
        "fit-modulus.md",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let (h, rows) = csv_rows(&std::fs::read_to_string(out.join("coefficients.csv")).unwrap());
    assert_eq!(
        h,
        ["coefficient", "unit", "fitted", "std_error", "published"]
    );
    assert_eq!(rows[1][1], "N/mm² per rad");
    assert_eq!(rows[11][1], "N/mm² per mm^2·rad^2");
    check_headers(&out);
    assert_eq!(rows.len(), 12);
    assert_eq!(rows[0][4], "2.73");
}

/// The printed coupled model at μ = 0.91 against Tables 4.3/4.4/4.5: rms 2.6°, 6.1°, 3.1°
/// (facts file), tolerance ±0.2°.
#[test]
fn bare_validate_reproduces_the_printed_model_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("val");
    let (code, stdout, err) = run(&[
        "validate",
        "--bootstrap",
        "20",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}\n{err}");
    let (h, rows) = csv_rows(&std::fs::read_to_string(out.join("vw-assumed.csv")).unwrap());
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    for (table, want) in [("Table 4.3", 2.6), ("Table 4.4", 6.1), ("Table 4.5", 3.1)] {
        let r = rows
            .iter()
            .find(|r| {
                r[0] == table && r[col("coupling")] == "printed" && r[col("friction")] == "none"
            })
            .unwrap();
        let rms: f64 = r[col("rms_angle_error_deg")].parse().unwrap();
        assert!((rms - want).abs() <= 0.2, "{table}: {rms}° vs {want}°");
    }
    let (h, rows) = csv_rows(&std::fs::read_to_string(out.join("model-comparison.csv")).unwrap());
    let rms = h.iter().position(|c| c == "rms_angle_error_deg").unwrap();
    let shared = rows.iter().find(|r| r[0] == "printed, shared μ").unwrap();
    // Facts file: best shared μ ≈ 1.09 with rms 3.7°.
    assert!((shared[rms].parse::<f64>().unwrap() - 3.7).abs() < 0.1);
    assert!(
        rows.iter().all(|r| r.last().unwrap() == "true"),
        "every variant converged"
    );
    let est = std::fs::read_to_string(out.join("identified-parameters.csv")).unwrap();
    let (_, er) = csv_rows(&est);
    let mu = er.iter().find(|r| r[0] == "printed, shared μ").unwrap();
    assert!(
        (mu[3].parse::<f64>().unwrap() - 1.09).abs() < 0.01,
        "{mu:?}"
    );
    for f in [
        "fig-4.5-single-modules.svg",
        "fig-4.7-table-4.3.png",
        "fig-4.7-table-4.5.svg",
        "mu-surface.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert!(stdout.contains("Best-supported variant"));
    let (h, _) = csv_rows(&std::fs::read_to_string(out.join("qs-validation.csv")).unwrap());
    assert_eq!(
        h,
        [
            "length_mm",
            "points_fitted_mu",
            "max_abs_tension_error_fitted_mu_n",
            "rms_tension_error_fitted_mu_n",
            "points_published_eq_4_5",
            "max_abs_tension_error_published_eq_4_5_n",
            "rms_tension_error_published_eq_4_5_n",
            "dissertation_max_abs_tension_error_n",
            "in_fit"
        ]
    );
    check_headers(&out);
}

/// Every CSV column of a fit-modulus or validate output names its quantity and unit: a unit
/// suffix, a count or a dimensionless quantity by name, a text column — or, in long tables with
/// a `unit` column, values in that row's unit.
fn check_headers(dir: &Path) {
    const SUFFIXES: [&str; 5] = ["_mm", "_deg", "_n", "_n_per_mm2", "_n2_per_mm4"];
    const UNITLESS: [&str; 12] = [
        "points",
        "terms",
        "parameters",
        "r_squared",
        "adj_r_squared",
        "condition_number",
        "aic",
        "delta_aic",
        "bic",
        "delta_bic",
        "base_to_tip_angle_ratio_model",
        "base_to_tip_angle_ratio_measured",
    ];
    const TEXT: [&str; 13] = [
        "table",
        "coupling",
        "friction",
        "variant",
        "parameter",
        "surface",
        "coefficient",
        "statistic",
        "status",
        "in_fit",
        "converged",
        "modelled",
        "geometry_source",
    ];
    const IN_ROW_UNIT: [&str; 10] = [
        "value",
        "std_error",
        "fitted",
        "published",
        "tendon_bench_value",
        "dissertation_value",
        "jacobian_ci95_low",
        "jacobian_ci95_high",
        "bootstrap_ci95_low",
        "bootstrap_ci95_high",
    ];
    let mut checked = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "csv") {
            continue;
        }
        let (h, _) = csv_rows(&std::fs::read_to_string(&p).unwrap());
        let has_unit = h.iter().any(|c| c == "unit");
        for c in &h {
            let ok = SUFFIXES.iter().any(|s| c.ends_with(s))
                || UNITLESS.contains(&c.as_str())
                || c.starts_with("points_")
                || TEXT.contains(&c.as_str())
                || c == "unit"
                || (has_unit && IN_ROW_UNIT.contains(&c.as_str()));
            assert!(
                ok,
                "{}: column '{c}' names no quantity and unit",
                p.display()
            );
        }
        checked += 1;
    }
    assert!(checked >= 4, "CSV files checked in {}", dir.display());
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// Each bad input: exit 1, a message naming file, line, column or value, no panic.
#[test]
fn bad_input_gives_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let header = "length_mm,tension_n,case,bend_deg\n";
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![write(d, "nocol.csv", "length_mm,tension_n,case\n3,1,1\n")],
            "missing column 'bend_deg'",
        ),
        (
            // A spreadsheet's European CSV: ';' separators and decimal commas.
            vec![write(
                d,
                "semicolons.csv",
                "length_mm;tension_n;case;bend_deg\n3;1,5;1;5,2\n",
            )],
            "the file seems to be ';'-separated",
        ),
        (
            // Every joint failed: not an empty file, and the message says why.
            vec![write(
                d,
                "allfailed.csv",
                "length_mm,tension_n,case,bend_deg,status\n3,1,1,,failed\n3,2,1,,failed\n",
            )],
            "no usable data rows: all 2 rows were skipped (",
        ),
        (
            vec![write(
                d,
                "nan.csv",
                &format!("{header}3,1,1,5\n3,2,1,NaN\n"),
            )],
            "line 3, column 'bend_deg'",
        ),
        (
            vec![write(d, "neg.csv", &format!("{header}3,-1,1,5\n"))],
            "column 'tension_n': must be > 0 (value '-1')",
        ),
        (
            vec![write(d, "zero.csv", &format!("{header}3,0,1,5\n"))],
            "value '0'",
        ),
        (
            vec![write(d, "dup.csv", &format!("{header}3,1,1,5\n3,1,1,6\n"))],
            "line 3: duplicate row",
        ),
        (
            vec![write(d, "flat.csv", &format!("{header}3,1,1,0\n3,2,1,0\n"))],
            "no points left to fit",
        ),
    ];
    for (args, needle) in cases {
        let mut a = vec!["fit-modulus", "--out", o];
        a.extend(args.iter().map(String::as_str));
        let (code, stdout, err) = run(&a);
        assert_eq!(code, 1, "{args:?}: {stdout}\n{err}");
        assert!(
            err.contains(needle),
            "{args:?}: stderr lacks '{needle}':\n{err}"
        );
        assert!(!err.contains("panicked"));
    }
    let multi_dup = write(
        d,
        "multi.csv",
        "tension_n,case1_joint1_deg,case2_joint1_deg\n4,5,6\n4,5,6\n",
    );
    let (code, _, err) = run(&[
        "validate",
        "--multi",
        &multi_dup,
        "--multi-length-mm",
        "6",
        "--out",
        o,
        "--bootstrap",
        "0",
    ]);
    assert_eq!(code, 1);
    assert!(
        err.contains("line 3: duplicate row for tension 4 N"),
        "{err}"
    );
    let no_len = write(d, "multi2.csv", "tension_n,case1_joint1_deg\n4,5\n");
    let (code, _, err) = run(&[
        "validate",
        "--multi",
        &no_len,
        "--out",
        o,
        "--bootstrap",
        "0",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("length_mm"), "{err}");
    // Never writes into an input folder.
    let good = write(d, "good.csv", &format!("{header}3,1,1,5\n"));
    let (code, _, err) = run(&["fit-modulus", "--out", d.to_str().unwrap(), &good]);
    assert_eq!(code, 1);
    assert!(err.contains("never writes into an input folder"), "{err}");
}

/// Tensions no modulus near the start can hold (500 N on 3 mm joints) make the solves and the
/// identification fail: reported in the output and the exit code (3), not a panic.
/// `validate` says what its data cannot tell instead of giving numbers for it:
/// - one case per tension: the case-to-case scatter is unknown (NaN), not 0;
/// - one tension of three joints (3 angles): a variant with 3 or more parameters has no values
///   and no BIC, is not named best, and the run exits 3;
/// - a joint bending the other way (negative angles, as summary.csv writes them): a failure
///   saying the model cannot explain it, exit 3.
#[test]
fn validate_says_what_the_data_cannot_tell() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let go = |name: &str, table: &str, length: &str| {
        let t = write(d, name, table);
        let out = d.join(format!("{name}-out"));
        let (code, stdout, err) = run(&[
            "validate",
            "--multi",
            &t,
            "--multi-length-mm",
            length,
            "--bootstrap",
            "20",
            "--out",
            out.to_str().unwrap(),
        ]);
        (code, format!("{stdout}\n{err}"), out)
    };
    let one_case = "tension_n,case1_joint1_deg,case1_joint2_deg\n4.94,7.19,7.22\n5.43,7.98,6.86\n\
                    5.92,9.17,7.00\n6.41,9.51,6.24\n";
    let (_, text, out) = go("one-case.csv", one_case, "6");
    assert!(text.contains("scatter is unknown (one case)"), "{text}");
    let (h, rows) = csv_rows(&std::fs::read_to_string(out.join("vw-assumed.csv")).unwrap());
    let c = h.iter().position(|x| x == "case_scatter_rms_deg").unwrap();
    for r in &rows {
        assert!(!r[c].parse::<f64>().is_ok_and(f64::is_finite), "{r:?}");
    }
    let one_row = "tension_n,case1_joint1_deg,case1_joint2_deg,case1_joint3_deg,case2_joint1_deg,\
                   case2_joint2_deg,case2_joint3_deg\n4.94,5.1,4.8,4.2,5.3,4.9,4.0\n";
    let (code, text, out) = go("one-row.csv", one_row, "3");
    assert_eq!(code, 3, "{text}");
    assert!(text.contains("4 parameters for 3 fitted angles"), "{text}");
    let (h, rows) = csv_rows(&std::fs::read_to_string(out.join("model-comparison.csv")).unwrap());
    let (k, bic) = (
        h.iter().position(|x| x == "parameters").unwrap(),
        h.iter().position(|x| x == "bic").unwrap(),
    );
    let mut unranked = 0;
    for r in &rows {
        let params: usize = r[k].parse().unwrap();
        let finite = r[bic].parse::<f64>().is_ok_and(f64::is_finite);
        assert_eq!(finite, params < 3, "{r:?}");
        if params >= 3 {
            unranked += 1;
            assert!(
                !text.contains(&format!("(smallest BIC): '{}'", r[0])),
                "{text}"
            );
        }
    }
    assert!(unranked >= 1, "{rows:?}");
    let negative = one_case
        .replace(",7.22", ",-7.22")
        .replace(",6.86", ",-6.86");
    let (code, text, _) = go("negative.csv", &negative, "6");
    assert_eq!(code, 3, "{text}");
    assert!(
        text.contains("bend the other way from the base joint"),
        "{text}"
    );
    // An angle beyond half a turn is a typo, named with its line, column and value.
    let (code, text, _) = go("typo.csv", &one_case.replace("9.51", "951"), "6");
    assert_eq!(code, 1, "{text}");
    assert!(
        text.contains("line 5, column 'case1_joint1_deg': must lie in [-180, 180]° (value '951')"),
        "{text}"
    );
    // Two measure outputs, both called summary.csv, keep apart by their folders.
    for f in ["a", "b"] {
        std::fs::create_dir_all(d.join(f)).unwrap();
        std::fs::write(d.join(f).join("summary.csv"), one_case).unwrap();
    }
    let out = d.join("two-out");
    let (a, b) = (d.join("a/summary.csv"), d.join("b/summary.csv"));
    let (_, stdout, err) = run(&[
        "validate",
        "--multi",
        a.to_str().unwrap(),
        "--multi",
        b.to_str().unwrap(),
        "--multi-length-mm",
        "6",
        "--multi-length-mm",
        "6",
        "--bootstrap",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        stdout.contains("a/summary.csv") && stdout.contains("b/summary.csv"),
        "{stdout}\n{err}"
    );
    for f in ["fig-4.7-a-summary.csv.svg", "fig-4.7-b-summary.csv.svg"] {
        assert!(out.join(f).is_file(), "{f}: {stdout}\n{err}");
    }
}

/// `fit-modulus --validation` with the fitted table itself: the score is not called held out,
/// and the notes count the fitted points (21 of 28) and the points outside the fitted lengths
/// (the 7 at 12 mm, excluded from the fit).
#[test]
fn validation_points_that_were_fitted_are_not_held_out() {
    let table = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/paper/table-4.1-reconstructed.csv"
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fm");
    let (code, stdout, err) = run(&[
        "fit-modulus",
        table,
        "--validation",
        table,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(code == 0 || code == 3, "{stdout}\n{err}");
    assert!(
        stdout.contains("SSE_val (28 points, 21 of them fitted: not held out)"),
        "{stdout}"
    );
    assert!(!stdout.contains("held-out SSE_val"), "{stdout}");
    assert!(
        stdout.contains("7 of the 28 validation points lie outside the fitted lengths"),
        "{stdout}"
    );
}

#[test]
fn non_convergence_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let t = write(dir.path(), "wild.csv", "tension_n,case1_joint1_deg,case1_joint2_deg,case2_joint1_deg,case2_joint2_deg\n400,20,10,21,11\n500,25,12,26,13\n600,30,15,31,16\n");
    let out = dir.path().join("o");
    let (code, stdout, err) = run(&[
        "validate",
        "--multi",
        &t,
        "--multi-length-mm",
        "3",
        "--bootstrap",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{stdout}\n{err}");
    assert!(
        stdout.contains("failure: identification of") && stdout.contains("did not converge"),
        "{stdout}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

/// The rig of the acceptance case: 8 mm joints, 4 mm vertebrae, a 1.2 mm tendon offset (d 3 mm,
/// D 4 mm as Table 2.2).
fn rig_module() -> ModuleDimensions {
    ModuleDimensions {
        vertebra_length_mm: 4.0,
        tendon_offset_mm: 1.2,
        ..ModuleDimensions::default()
    }
}

/// Single-module points of a module `dims` at constant μ, angles from the quasi-static model of
/// that geometry evaluated directly (no rounding, so inversions are exact).
fn points_of(dims: ModuleDimensions, lengths: &[f64], mu: f64) -> Vec<SinglePoint> {
    let mut v = Vec::new();
    for &l in lengths {
        let qs = QuasiStatic::new(
            dims.geometry(l),
            mu,
            Loads::default(),
            QuasiStaticOptions::default(),
        )
        .unwrap();
        for k in 0..7 {
            let t = 2.98 + 0.49 * k as f64;
            v.push(SinglePoint {
                length_mm: l,
                tension_n: t,
                case: Some(1),
                bend_deg: qs.bend_angle_rad(t).unwrap().to_degrees(),
                origin: "direct model".into(),
                module: ModuleDimensions::default(),
            });
        }
    }
    v
}

/// A dataset whose geometry says 8 mm joints, 4 mm vertebrae and a 1.2 mm tendon offset is
/// modelled with those numbers: μ_exp, the quasi-static tension and the virtual-work angles equal
/// the models evaluated directly with that geometry (to 1e-9; the nominal Table 2.2 module gives
/// other numbers, so the test can fail).
#[test]
fn a_datasets_own_geometry_is_the_geometry_modelled() {
    let dims = rig_module();
    let spec = InversionModel::default();
    let mut pts = points_of(dims, &[8.0], 0.3);
    set_module(&mut pts, dims);
    let avg = average_cases(&pts);
    let (mp, bad) = invert_points(&avg, &spec);
    assert!(bad.is_empty(), "{bad:?}");
    for p in &mp {
        assert!(
            (p.mu_exp - 0.3).abs() < 1e-9,
            "μ_exp {} at {} N",
            p.mu_exp,
            p.tension_n
        );
    }
    // The same angles read as Table 2.2's module give another μ: the geometry matters here.
    let mut nominal = pts.clone();
    set_module(&mut nominal, ModuleDimensions::default());
    let (mn, _) = invert_points(&average_cases(&nominal), &spec);
    assert!(
        (mn[0].mu_exp - 0.3).abs() > 0.01,
        "nominal μ {}",
        mn[0].mu_exp
    );
    // Quasi-static tension errors: the model tension is the direct model's.
    let direct = QuasiStatic::new(
        dims.geometry(8.0),
        0.3,
        Loads::default(),
        QuasiStaticOptions::default(),
    )
    .unwrap();
    let (groups, rows) = tension_errors(&avg, &|_, _| 0.3, &spec);
    assert_eq!(groups[0].points, 7);
    for r in &rows {
        let want = direct.tension_n(r.bend_deg.to_radians()).unwrap();
        assert!((r.model_tension_n - want).abs() < 1e-9 * want, "{r:?}");
        assert!((r.model_tension_n - r.tension_n).abs() < 1e-8, "{r:?}");
    }
    // The fit-modulus report states the geometry used.
    let mut three = points_of(dims, &[6.0, 8.0, 10.0], 0.3);
    set_module(&mut three, dims);
    let rep = fit_modulus(&average_cases(&three), &[], None, &spec).unwrap();
    assert_eq!(rep.modules.len(), 1);
    assert_eq!(rep.modules[0].module, dims);
    assert_eq!(rep.modules[0].lengths_mm, vec![6.0, 8.0, 10.0]);
    // Multi-joint: a 3-joint table measured with the rig's module is predicted by the
    // virtual-work model of that geometry.
    let table = MultiJointTable {
        name: "rig".into(),
        length_mm: 8.0,
        joints: 3,
        rows: [2.0, 4.0, 6.0]
            .iter()
            .map(|&t| MultiRow {
                tension_n: t,
                cases_deg: vec![vec![0.0; 3]],
                printed_avg_deg: None,
                printed_overall_deg: None,
            })
            .collect(),
        module: ModuleDimensions::default(),
    }
    .with_module(dims);
    let params = ChainParams {
        mu_per_joint: vec![0.5, 0.6, 0.7],
        friction: Friction::effective(0.2, 0.0),
        coupling: Coupling::Uncoupled,
    };
    let got = predict(&table, &params).unwrap();
    let joints = params
        .mu_per_joint
        .iter()
        .map(|&mu| tendon_bench::mechanics::VwJoint {
            geometry: dims.geometry(8.0),
            mu,
        })
        .collect();
    let vw = VirtualWork::new(
        joints,
        Loads::default(),
        params.friction,
        VwOptions {
            coupling: Coupling::Uncoupled,
            ..Default::default()
        },
    )
    .unwrap();
    for (row, pred) in table.rows.iter().zip(&got) {
        let s = VwSolver::default().solve(&vw, row.tension_n, None);
        for (a, b) in pred.iter().zip(&s.theta_rad) {
            assert!(
                (a - b.to_degrees()).abs() < 1e-9,
                "{pred:?} vs {:?}",
                s.theta_rad
            );
        }
    }
    let nominal_table = MultiJointTable {
        module: ModuleDimensions::default(),
        ..table.clone()
    };
    let other = predict(&nominal_table, &params).unwrap();
    assert!(
        (other[2][0] - got[2][0]).abs() > 0.1,
        "{other:?} vs {got:?}"
    );
}

/// fit-modulus and validate on bare CSVs take the module flags, and their reports state the
/// geometry used.
#[test]
fn module_flags_reach_fit_modulus_and_validate() {
    let dir = tempfile::tempdir().unwrap();
    let dims = rig_module();
    let mut csv = String::from("length_mm,tension_n,case,bend_deg\n");
    for p in points_of(dims, &[6.0, 8.0, 10.0], 0.3) {
        csv.push_str(&format!(
            "{},{},1,{:.12}\n",
            p.length_mm, p.tension_n, p.bend_deg
        ));
    }
    let input = write(dir.path(), "rig.csv", &csv);
    let out = dir.path().join("fm");
    let flags = [
        "--vertebra-length-mm",
        "4",
        "--tendon-offset-mm",
        "1.2",
        "--exclude-length-mm",
        "none",
    ];
    let mut args = vec!["fit-modulus", "--out", out.to_str().unwrap(), &input];
    args.extend(flags);
    let (code, stdout, err) = run(&args);
    assert_eq!(code, 0, "{stdout}\n{err}");
    assert!(
        stdout.contains("l_v 4 mm, d 3 mm, D 4 mm, r_T 1.2 mm, l₁ = l₂ = L/2"),
        "{stdout}"
    );
    let (h, rows) = csv_rows(&std::fs::read_to_string(out.join("module-geometry.csv")).unwrap());
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    assert_eq!(rows[0][col("tendon_offset_mm")], "1.200");
    assert_eq!(rows[0][col("geometry_source")], "the dataset's own");
    let (h, rows) = csv_rows(&std::fs::read_to_string(out.join("points.csv")).unwrap());
    let mu = h.iter().position(|c| c.starts_with("mu_exp")).unwrap();
    for r in &rows {
        let v: f64 = r[mu].parse().unwrap();
        assert!((v - 0.3).abs() < 1e-5, "{r:?}");
    }
    let out = dir.path().join("val");
    let mut args = vec![
        "validate",
        "--single",
        &input,
        "--bootstrap",
        "0",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(flags);
    let (code, stdout, err) = run(&args);
    assert!(code == 0 || code == 3, "{stdout}\n{err}");
    let geo = std::fs::read_to_string(out.join("module-geometry.csv")).unwrap();
    let (h, rows) = csv_rows(&geo);
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    assert_eq!(rows.len(), 4, "single modules + Tables 4.3–4.5: {geo}");
    assert_eq!(rows[0][col("modelled")], "single modules");
    assert_eq!(rows[0][col("vertebra_length_mm")], "4.000", "{geo}");
    // The bundled tables were measured with Table 2.2's module and keep it.
    assert_eq!(rows[1][col("modelled")], "Table 4.3");
    assert_eq!(rows[1][col("vertebra_length_mm")], "5.000", "{geo}");
    assert!(
        err.contains("module flags apply to input files only"),
        "{err}"
    );
}

/// A lab with single modules of only two lengths (6 and 9 mm) gets a modulus description — the
/// highest-order surface the data support, poly14, with a note saying so — and a model
/// comparison from validate (library and CLI). Data: synthetic, μ(L, θ) = mu_true, two cases,
/// 0.1° noise, seeded.
#[test]
fn two_lengths_get_a_modulus_and_a_model_comparison_with_a_note() {
    let spec = InversionModel::default();
    let tensions = tendon_bench::modulus::synthetic::TABLE_4_1_TENSIONS_N;
    let (pts, _) = synthetic_single(&spec, &mu_true, &[6.0, 9.0], &tensions, 2, 0.1, 7).unwrap();
    let avg = average_cases(&pts);
    let rep = fit_modulus(&avg, &[], None, &spec).unwrap();
    assert_eq!(rep.fit.surface.name(), "poly14");
    let note = rep.surface_note.clone().unwrap();
    assert!(
        note.contains("poly24 cannot be fitted") && note.contains("2 distinct joint length"),
        "{note}"
    );
    // The surface describes the data: μ within 0.05 N/mm² of the truth at every point.
    for p in &rep.points {
        let err = rep.fit.predict(p.length_mm, p.theta_rad()) - mu_true(p.length_mm, p.theta_rad());
        assert!(
            err.abs() < 0.05,
            "{} mm {}°: {err}",
            p.length_mm,
            p.bend_deg
        );
    }
    let tables = tendon_bench::modulus::data::bundled_tables().unwrap();
    let v = tendon_bench::validation::report::validate(&avg, &[], &tables, &spec, 0, 1).unwrap();
    assert_eq!(v.qs_fitted.len(), 2);
    assert!(
        v.qs_fitted
            .iter()
            .all(|g| g.points == 7 && g.rms_error_n < 0.2),
        "{:?}",
        v.qs_fitted
    );
    assert!(
        v.notes.iter().any(|n| n.contains("fitted poly14 instead")),
        "{:?}",
        v.notes
    );
    // The CLI on the same data.
    let dir = tempfile::tempdir().unwrap();
    let csv = tendon_bench::modulus::synthetic::single_points_csv(&pts, "two lengths");
    let input = write(dir.path(), "two.csv", &csv);
    let out = dir.path().join("fm");
    let (code, stdout, err) = run(&["fit-modulus", "--out", out.to_str().unwrap(), &input]);
    assert_eq!(code, 0, "{stdout}\n{err}");
    assert!(
        stdout.contains("note: Eq 4.5's poly24 cannot be fitted"),
        "{stdout}"
    );
    let (_, rows) = csv_rows(&std::fs::read_to_string(out.join("coefficients.csv")).unwrap());
    assert_eq!(rows.len(), 9, "poly14 has 9 terms");
    let out = dir.path().join("val");
    let (code, stdout, err) = run(&[
        "validate",
        "--single",
        &input,
        "--bootstrap",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}\n{err}");
    assert!(
        stdout.contains("note: Eq 4.5's poly24 cannot be fitted"),
        "{stdout}"
    );
    let (_, rows) = csv_rows(&std::fs::read_to_string(out.join("qs-validation.csv")).unwrap());
    assert_eq!(rows.len(), 2, "one row per joint length");
}

/// `validate --bootstrap` is bounded (≤ 100000 refits) and length flags refuse NaN, with flag,
/// value and bound in the message, before any work starts.
#[test]
fn modulus_inputs_are_bounded_with_the_bound_in_the_message() {
    assert_refused(
        &["validate", "--bootstrap", "1000000000"],
        "--bootstrap",
        "1000000000",
        "at most 100000",
    );
    assert_refused(
        &["fit-modulus", "--length-mm", "NaN"],
        "--length-mm",
        "NaN",
        "not a finite number",
    );
    assert_refused(
        &["validate", "--tendon-offset-mm", "inf"],
        "--tendon-offset-mm",
        "inf",
        "not a finite number",
    );
}

/// `--length-mm` is only for files without a length_mm column: given with a file that has one,
/// the file's lengths are used and a note says the flag was not.
#[test]
fn a_length_flag_overridden_by_the_files_column_is_noted() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let f = write(
        d,
        "l6.csv",
        "length_mm,tension_n,bend_deg\n6,1,5\n6,2,12\n6,3,20\n",
    );
    let out = d.join("out");
    let (code, stdout, err) = run(&[
        "fit-modulus",
        "--length-mm",
        "3",
        "--out",
        out.to_str().unwrap(),
        &f,
    ]);
    assert_eq!(code, 0, "{stdout}\n{err}");
    assert!(
        err.contains("--length-mm 3 is not used: the file's length_mm column gives 6 mm"),
        "{err}"
    );
    // The same length as the column's: nothing to say.
    let (code, _, err) = run(&[
        "fit-modulus",
        "--length-mm",
        "6",
        "--out",
        out.to_str().unwrap(),
        "--force",
        &f,
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("is not used"), "{err}");
}

/// A length whose tensions were typed in grams (×101.97) gives μ_exp two orders of magnitude
/// above the other lengths': fit-modulus names it (a warning, with the factor) instead of
/// fitting it silently, and the other lengths are not named.
#[test]
fn a_length_with_tensions_in_grams_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("datasets/paper/table-4.1-reconstructed.csv");
    let mut text = String::new();
    for line in std::fs::read_to_string(src).unwrap().lines() {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.first() == Some(&"6") {
            let grams = cells[1].parse::<f64>().unwrap() * 1000.0 / 9.80665;
            text.push_str(&format!("6,{grams:.3},{},{}\n", cells[2], cells[3]));
        } else {
            text.push_str(line);
            text.push('\n');
        }
    }
    let f = write(d, "grams.csv", &text);
    let out = d.join("out");
    let (code, stdout, err) = run(&["fit-modulus", "--out", out.to_str().unwrap(), &f]);
    assert_eq!(code, 0, "{err}");
    let all = format!("{stdout}\n{err}");
    let named: Vec<&str> = all.lines().filter(|l| l.contains("μ_exp at L =")).collect();
    assert_eq!(named.len(), 1, "{all}");
    assert!(
        named[0].contains("L = 6 mm") && named[0].contains("grams"),
        "{}",
        named[0]
    );
    // The factor is the unit's (≈ 102×) within the model's nonlinearity: between 50× and 200×.
    let factor: f64 = named[0]
        .split("N/mm², ")
        .nth(1)
        .and_then(|t| t.split('×').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!((50.0..200.0).contains(&factor), "{factor}");
    // Three lengths, one of them in grams: only that one is named (the median of three is a
    // good length's).
    let three: String = text
        .lines()
        .filter(|l| !l.starts_with("12,"))
        .map(|l| format!("{l}\n"))
        .collect();
    let f3 = write(d, "three.csv", &three);
    let (_, stdout, err) = run(&["fit-modulus", "--out", d.join("o3").to_str().unwrap(), &f3]);
    let all = format!("{stdout}\n{err}");
    let named: Vec<&str> = all.lines().filter(|l| l.contains("μ_exp at L =")).collect();
    assert_eq!(named.len(), 1, "{all}");
    assert!(named[0].contains("L = 6 mm"), "{}", named[0]);
    // The unaltered table names no length.
    let (_, stdout, err) = run(&["fit-modulus", "--out", d.join("o2").to_str().unwrap()]);
    assert!(!format!("{stdout}{err}").contains("μ_exp at L ="));
}
