//! `tendon-bench print-model` through the real binary: predictions against Eqs 2.7–2.11 as
//! transcribed here independently of the bundled CSV, the inconsistency report, fit's output
//! files, bad input, and the hand-over of predicted deviations to a pose-error computation.

use crate::util;
use util::{assert_refused, csv_rows, run};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/print-model/");

/// Eqs 2.7–2.11 typed from the dissertation (not read from the bundled file): constant, then
/// printer (anycubic, formlabs, peopoly), resin (clear, grey), orientation (45, 90),
/// layer (0.025, 0.050), channel (0.6, 0.7, 0.8).
/// (response, constant, printer, resin, orientation, layer, channel).
type Eq = (
    &'static str,
    f64,
    [f64; 3],
    [f64; 2],
    [f64; 2],
    [f64; 2],
    [f64; 3],
);
const EQS: [Eq; 5] = [
    (
        "diameter_mm",
        2.9586,
        [0.1030, -0.0656, -0.0374],
        [-0.0041, 0.0041],
        [-0.0171, 0.0171],
        [0.0113, -0.0113],
        [-0.0338, 0.0054, 0.0285],
    ),
    (
        "channel_a_score",
        1.8750,
        [-0.6250, 0.1528, 0.4722],
        [0.2917, -0.2917],
        [0.1435, -0.1435],
        [-0.0324, 0.0324],
        [-0.1250, -0.1528, 0.2778],
    ),
    (
        "channel_b_score",
        1.7315,
        [-0.4120, 0.2269, 0.1852],
        [0.2593, -0.2593],
        [-0.1667, -0.1667],
        [0.0370, -0.0370],
        [-0.2037, -0.1343, 0.3380],
    ),
    (
        "prongs_score",
        2.8843,
        [0.0324, 0.1157, -0.1481],
        [-0.0602, 0.0602],
        [-0.0324, -0.0324],
        [-0.0231, 0.0231],
        [-0.1204, 0.0741, 0.0463],
    ),
    (
        "pins_score",
        2.4815,
        [0.1991, 0.0741, -0.2731],
        [-0.1111, 0.1111],
        [0.1852, -0.1852],
        [-0.0463, 0.0463],
        [-0.0787, 0.1296, -0.0509],
    ),
];
const LEVELS: [&[&str]; 5] = [
    &["anycubic", "formlabs", "peopoly"],
    &["clear", "grey"],
    &["45", "90"],
    &["0.025", "0.050"],
    &["0.6", "0.7", "0.8"],
];

fn idx(f: usize, key: &str) -> usize {
    LEVELS[f].iter().position(|l| *l == key).unwrap()
}

/// Eq value at the given level keys; `with_orientation = false` drops the orientation term.
fn eq_value(e: usize, keys: &[&str], with_orientation: bool) -> f64 {
    let (_, c, p, r, o, l, ch) = EQS[e];
    c + p[idx(0, keys[0])]
        + r[idx(1, keys[1])]
        + if with_orientation {
            o[idx(2, keys[2])]
        } else {
            0.0
        }
        + l[idx(3, keys[3])]
        + ch[idx(4, keys[4])]
}

fn predict_all(extra: &[&str]) -> (Vec<String>, Vec<Vec<String>>, String) {
    let mut args = vec!["print-model", "predict", "--all", "--format", "csv"];
    args.extend_from_slice(extra);
    let (code, out, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = csv_rows(&out);
    (h, rows, err)
}

/// Every one of the 72 level combinations × 5 equations, to the printed 4 decimals (±5e-5).
#[test]
fn predict_all_reproduces_eqs_2_7_to_2_11() {
    for (as_printed, extra) in [
        (true, &["--inconsistent", "as-printed"][..]),
        (false, &[][..]),
    ] {
        let (h, rows, err) = predict_all(extra);
        assert_eq!(rows.len(), 72);
        assert_eq!(
            &h[..5],
            [
                "printer",
                "resin",
                "orientation_deg",
                "layer_height_mm",
                "channel_dia_mm"
            ]
        );
        for row in &rows {
            let keys: Vec<&str> = row[..5].iter().map(String::as_str).collect();
            for (e, (name, ..)) in EQS.iter().enumerate() {
                let col = h.iter().position(|c| c == name).unwrap();
                let got: f64 = row[col].parse().unwrap();
                // Default: Eqs 2.9/2.10's inconsistent orientation effects are left out.
                let with_o = as_printed || !(2..=3).contains(&e);
                let want = eq_value(e, &keys, with_o);
                assert!(
                    (got - want).abs() <= 5e-5,
                    "{name} at {keys:?}: {got} vs {want}"
                );
            }
        }
        if as_printed {
            assert!(!h.contains(&"notes".to_string()));
        } else {
            let notes = h.iter().position(|c| c == "notes").expect("notes column");
            assert_eq!(
                rows[0][notes],
                "Eq 2.9: orientation_deg left out; Eq 2.10: orientation_deg left out"
            );
            assert!(err.contains("warning: Eq 2.9 (channel_b_score): orientation_deg effects 45 → -0.1667, 90 → -0.1667"), "{err}");
        }
    }
    // Ranked by closeness to the 3 mm design diameter: rank 1 first.
    let (h, rows, _) = predict_all(&[]);
    let err_col = h.iter().position(|c| c == "diameter_error_mm").unwrap();
    let errs: Vec<f64> = rows
        .iter()
        .map(|r| r[err_col].parse::<f64>().unwrap().abs())
        .collect();
    assert!(
        errs.windows(2).all(|w| w[0] <= w[1] + 1e-12),
        "sorted by |error|"
    );
    assert_eq!(
        rows[0].last().unwrap(),
        "Eq 2.9: orientation_deg left out; Eq 2.10: orientation_deg left out"
    );
}

/// Two combinations summed by hand from the printed equations.
#[test]
fn predict_matches_hand_evaluated_equations() {
    let cases: [(&[&str], [f64; 5]); 2] = [
        // 2.9586+0.1030-0.0041-0.0171+0.0113-0.0338; 1.8750-0.6250+0.2917+0.1435-0.0324-0.1250;
        // 1.7315-0.4120+0.2593-0.1667+0.0370-0.2037; 2.8843+0.0324-0.0602-0.0324-0.0231-0.1204;
        // 2.4815+0.1991-0.1111+0.1852-0.0463-0.0787
        (
            &["anycubic", "clear", "45", "0.025", "0.6"],
            [3.0179, 1.5278, 1.2454, 2.6806, 2.6297],
        ),
        // 2.9586-0.0374+0.0041+0.0171-0.0113+0.0285; 1.8750+0.4722-0.2917-0.1435+0.0324+0.2778;
        // 1.7315+0.1852-0.2593-0.1667-0.0370+0.3380; 2.8843-0.1481+0.0602-0.0324+0.0231+0.0463;
        // 2.4815-0.2731+0.1111-0.1852+0.0463-0.0509
        (
            &["peopoly", "grey", "90", "0.050", "0.8"],
            [2.9596, 2.2222, 1.7917, 2.8334, 2.1297],
        ),
    ];
    for (k, want) in cases {
        let (code, out, err) = run(&[
            "print-model",
            "predict",
            "--printer",
            k[0],
            "--resin",
            k[1],
            "--orientation-deg",
            k[2],
            "--layer-height-mm",
            k[3],
            "--channel-dia-mm",
            k[4],
            "--inconsistent",
            "as-printed",
        ]);
        assert_eq!(code, 0, "{err}");
        let (h, rows) = csv_rows(&out);
        assert_eq!(rows.len(), 1);
        for (i, name) in [
            "diameter_mm",
            "channel_a_score",
            "channel_b_score",
            "prongs_score",
            "pins_score",
        ]
        .iter()
        .enumerate()
        {
            let c = h.iter().position(|x| x == name).unwrap();
            assert_eq!(rows[0][c], format!("{:.4}", want[i]), "{name} at {k:?}");
        }
    }
    // A missing factor without --all is a usage error naming it.
    let (code, _, err) = run(&["print-model", "predict", "--printer", "formlabs"]);
    assert_eq!(code, 1);
    assert!(err.contains("--resin (clear, grey)"), "{err}");
    let (code, _, err) = run(&["print-model", "predict", "--all", "--printer", "prusa"]);
    assert_eq!(code, 1);
    assert!(err.contains("printer = 'prusa'"), "{err}");
}

/// The same-sign orientation effects of Eqs 2.9 and 2.10 are reported (exit 3 = some checks
/// failed); Table 2.9's p-values are reproduced; an override that restores sum-to-zero clears them.
#[test]
fn check_reports_same_sign_orientation_effects() {
    let (code, out, err) = run(&["print-model", "check", "--format", "csv"]);
    assert_eq!(code, 3, "{err}");
    assert!(
        out.contains("sum_to_zero,2.9,channel_b_score,orientation_deg,FAIL"),
        "{out}"
    );
    assert!(
        out.contains("sum_to_zero,2.10,prongs_score,orientation_deg,FAIL"),
        "{out}"
    );
    assert!(
        out.contains("sign_reconstructed,2.8,channel_a_score,layer_height_mm,note"),
        "{out}"
    );
    assert!(err.contains("2 check(s) failed"), "{err}");
    let implied = out.split("\n\n").nth(1).expect("implied ANOVA table");
    let (_, rows) = csv_rows(implied);
    assert_eq!(rows.len(), 25);
    assert!(rows.iter().all(|r| r[8] == "ok"), "{implied}");
    let (code, _, err) = run(&[
        "print-model",
        "check",
        "--override",
        "2.9:orientation_deg:90=0.1667",
        "--override",
        "2.10:orientation_deg:90=0.0324",
    ]);
    assert_eq!(code, 0, "{err}");
    // --inconsistent fail refuses to predict.
    let (code, _, err) = run(&["print-model", "predict", "--all", "--inconsistent", "fail"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("inconsistent") && err.contains("Eq 2.10"),
        "{err}"
    );
}

/// `fit` on the checked-in balanced set writes its tables and a model file that `predict` reads.
#[test]
fn fit_writes_tables_and_a_model_predict_can_use() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("fit");
    let csv = format!("{DATA}synthetic_balanced.csv");
    let (code, out, err) = run(&[
        "print-model",
        "fit",
        &csv,
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("Analysis of Variance")
            && out.contains("diameter_mm = 2.9669 + 0.1380 Printer_(Anycubic)"),
        "{out}"
    );
    let (h, rows) = csv_rows(&std::fs::read_to_string(out_dir.join("summary.csv")).unwrap());
    assert_eq!(h[7], "balanced");
    assert!(rows.iter().all(|r| r[1] == "216" && r[7] == "yes"));
    let (code, out, err) = run(&[
        "print-model",
        "predict",
        "--coefficients",
        out_dir.join("model.csv").to_str().unwrap(),
        "--printer",
        "anycubic",
        "--resin",
        "clear",
        "--orientation-deg",
        "45",
        "--layer-height-mm",
        "0.025",
        "--channel-dia-mm",
        "0.6",
    ]);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = csv_rows(&out);
    // Fitted constant + effects (coefficients.csv) summed for that setting.
    let (_, coefs) = csv_rows(&std::fs::read_to_string(out_dir.join("coefficients.csv")).unwrap());
    let c = |f: &str, l: &str| -> f64 {
        coefs
            .iter()
            .find(|r| r[0] == "diameter_mm" && r[1] == f && r[2] == l)
            .unwrap()[3]
            .parse()
            .unwrap()
    };
    let want = c("constant", "")
        + c("printer", "anycubic")
        + c("resin", "clear")
        + c("orientation_deg", "45")
        + c("layer_height_mm", "0.025")
        + c("channel_dia_mm", "0.6");
    let got: f64 = rows[0][h.iter().position(|x| x == "diameter_mm").unwrap()]
        .parse()
        .unwrap();
    assert!(
        (got - want).abs() < 3e-4,
        "{got} vs {want} (4-decimal coefficients)"
    );
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn bad_measurement_files_are_refused_naming_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(format!("{DATA}synthetic_balanced.csv")).unwrap();
    let lines: Vec<&str> = good.lines().collect();

    // Missing factor column: drop `resin` (column 3) from every line.
    let no_resin: String = lines
        .iter()
        .map(|l| {
            let mut c: Vec<&str> = l.split(',').collect();
            c.remove(2);
            c.join(",") + "\n"
        })
        .collect();
    let (code, _, err) = run(&["print-model", "fit", &write(dir.path(), "a.csv", &no_resin)]);
    assert_eq!(code, 1);
    assert!(
        err.contains("a.csv, line 1 (header): missing factor column `resin`"),
        "{err}"
    );

    // Unknown level on line 5.
    let mut t: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    t[4] = t[4].replacen("anycubic", "prusa", 1);
    let (code, _, err) = run(&[
        "print-model",
        "fit",
        &write(dir.path(), "b.csv", &(t.join("\n") + "\n")),
    ]);
    assert_eq!(code, 1);
    assert!(
        err.contains("b.csv, line 5, column 2 `printer`: unknown level 'prusa'"),
        "{err}"
    );

    // Non-numeric response on line 3.
    let mut t: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    let mut c: Vec<String> = t[2].split(',').map(String::from).collect();
    c[8] = "good".into();
    t[2] = c.join(",");
    let (code, _, err) = run(&[
        "print-model",
        "fit",
        &write(dir.path(), "c.csv", &(t.join("\n") + "\n")),
    ]);
    assert_eq!(code, 1);
    assert!(
        err.contains("c.csv, line 3, column 9 `channel_b_score`: 'good' is not a number"),
        "{err}"
    );

    // A factor with one level: only the clear-resin parts (108 rows, lines 2–109).
    let clear: Vec<&str> = lines
        .iter()
        .copied()
        .filter(|l| !l.contains(",grey,"))
        .collect();
    let (code, _, err) = run(&[
        "print-model",
        "fit",
        &write(dir.path(), "d.csv", &(clear.join("\n") + "\n")),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("d.csv, column `resin`: factor has a single level 'clear' on every one of the 108 rows used (lines 2–109)"), "{err}");
}

/// Eq 2.7's predicted diameter → isotropic link deviations → a pose error. The pose error here is
/// Table 3.2's relation at zero joints (the chain is straight, so every one of the 5 joints adds
/// its length deviations along it): e = 5·Σ|Δνᵢ|, which reproduces Table 3.2's rows exactly.
#[test]
fn predicted_deviation_feeds_a_pose_error_computation() {
    use tendon_bench::printing::{
        implied_pose_errors, resolve, CoefficientSet, InconsistencyPolicy, NominalLinks,
    };
    let table_3_2 =
        |d: &[f64; 3]| -> Result<f64, String> { Ok(5.0 * d.iter().map(|x| x.abs()).sum::<f64>()) };
    // Table 3.2: ΔL_v 0.277 → 1.385 mm, Δl_J1 0.074 → 0.370, Δl_J2 0.123 → 0.615, all → 2.370.
    for (d, want) in [
        ([0.277, 0.0, 0.0], 1.385),
        ([0.0, 0.074, 0.0], 0.370),
        ([0.0, 0.0, 0.123], 0.615),
        ([0.277, 0.074, 0.123], 2.370),
    ] {
        assert!((table_3_2(&d).unwrap() - want).abs() < 5e-4);
    }
    let model = resolve(CoefficientSet::published(), InconsistencyPolicy::OmitFactor).unwrap();
    let s = model
        .level_choices(&[
            ("printer".into(), vec!["formlabs".into()]),
            ("resin".into(), vec!["clear".into()]),
            ("orientation_deg".into(), vec!["45".into()]),
            ("layer_height_mm".into(), vec!["0.050".into()]),
            ("channel_dia_mm".into(), vec!["0.6".into()]),
        ])
        .unwrap();
    let settings = tendon_bench::printing::model::grid(&s);
    let res = implied_pose_errors(&model, &settings, &NominalLinks::default(), &table_3_2).unwrap();
    // By hand: d = 2.9586-0.0656-0.0041-0.0171-0.0113-0.0338 = 2.8267 mm; s = d/3 = 0.942233;
    // Δν = (s-1)·(5, 1.5, 1.5) = (-0.288833, -0.086650, -0.086650); e = 5·0.462133 = 2.310667 mm.
    let r = &res[0];
    assert!((r.deviations.predicted_diameter_mm - 2.8267).abs() < 1e-12);
    assert!((r.deviations.delta_vertebra_length_mm + 0.288_833_333).abs() < 1e-8);
    assert!((r.deviations.delta_l_j1_mm + 0.086_65).abs() < 1e-8);
    assert!((r.pose_error.as_ref().unwrap() - 2.310_666_667).abs() < 1e-8);

    // The CLI prints the same deviations for `pose-error`.
    let (code, out, err) = run(&[
        "print-model",
        "predict",
        "--printer",
        "formlabs",
        "--resin",
        "clear",
        "--orientation-deg",
        "45",
        "--layer-height-mm",
        "0.050",
        "--channel-dia-mm",
        "0.6",
        "--deviations",
    ]);
    assert_eq!(code, 0, "{err}");
    let (h, rows) = csv_rows(&out);
    let col = |n: &str| rows[0][h.iter().position(|x| x == n).unwrap()].clone();
    assert_eq!(
        (col("delta_lv_mm"), col("delta_lj1_mm"), col("delta_lj2_mm")),
        ("-0.2888".into(), "-0.0866".into(), "-0.0866".into())
    );
}

/// `print-model` refuses NaN and out-of-range dimensions, probabilities and counts, naming
/// flag, value and bound.
#[test]
fn print_model_inputs_are_bounded_with_the_bound_in_the_message() {
    assert_refused(
        &[
            "print-model",
            "predict",
            "--all",
            "--design-diameter-mm",
            "NaN",
        ],
        "--design-diameter-mm",
        "NaN",
        "not a finite number",
    );
    assert_refused(
        &[
            "print-model",
            "predict",
            "--all",
            "--design-diameter-mm",
            "1e7",
        ],
        "--design-diameter-mm",
        "1e7",
        "[0, 1000] mm",
    );
    assert_refused(
        &["print-model", "simulate", "--drop-fraction", "1.5"],
        "--drop-fraction",
        "1.5",
        "[0, 1]",
    );
    assert_refused(
        &["print-model", "simulate", "--duplicates", "100000000"],
        "--duplicates",
        "100000000",
        "at most 1000",
    );
}
