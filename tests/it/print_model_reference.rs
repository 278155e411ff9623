//! `fit` against an independent reference (statsmodels, golden values made by
//! `scripts/print_model_reference.py` from the checked-in synthetic sets), and recovery of known
//! coefficients from synthetic balanced designs drawn from the published model.
//!
//! Tolerances (both sides are double-precision least squares on the same CSV values):
//! sums of squares, F, SE: relative 1e-8; coefficients, R²: absolute 1e-10; p-values: relative
//! 1e-6 (statrs' vs scipy's incomplete beta), absolute 1e-15 below that.

use serde_json::Value;
use tendon_bench::printing::{
    check, fit_response, parse_measurements, resolve, simulate, table_2_9, CoefficientSet,
    InconsistencyPolicy, Override, ReadOptions, SimulationOptions,
};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/print-model/");

fn rel(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1e-300)
}

fn p_close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-15 || rel(a, b, 1e-6)
}

#[test]
fn fit_matches_statsmodels_on_balanced_and_unbalanced_sets() {
    let golden: Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{DIR}reference_statsmodels.json")).unwrap(),
    )
    .unwrap();
    let mut compared = 0;
    // Largest relative differences seen (printed with --nocapture for the closing note).
    let (mut d_ss, mut d_f, mut d_p) = (0.0f64, 0.0f64, 0.0f64);
    for (name, responses) in golden["datasets"].as_object().unwrap() {
        let text = std::fs::read_to_string(format!("{DIR}{name}")).unwrap();
        let ds = parse_measurements(name, &text, &ReadOptions::default()).unwrap();
        for (resp, g) in responses.as_object().unwrap() {
            let r = ds.responses.iter().position(|x| x == resp).unwrap();
            let fit = fit_response(&ds, r).unwrap();
            let ctx = format!("{name} {resp}");
            assert_eq!(fit.n as u64, g["n"].as_u64().unwrap(), "{ctx}");
            assert_eq!(
                fit.error_df as u64,
                g["df_error"].as_u64().unwrap(),
                "{ctx}"
            );
            assert!(
                rel(fit.error_ss, g["error_ss"].as_f64().unwrap(), 1e-8),
                "{ctx} SSE"
            );
            assert!(
                (fit.r_squared - g["r_squared"].as_f64().unwrap()).abs() < 1e-10,
                "{ctx} R²"
            );
            assert!(
                (fit.r_squared_adj - g["r_squared_adj"].as_f64().unwrap()).abs() < 1e-10,
                "{ctx} adj R²"
            );
            assert!(
                rel(fit.model.f, g["model_f"].as_f64().unwrap(), 1e-8),
                "{ctx} model F"
            );
            assert!(
                p_close(fit.model.p, g["model_p"].as_f64().unwrap()),
                "{ctx} model p"
            );
            for row in &fit.anova {
                let ga = &g["anova"][&row.source];
                let c = format!("{ctx} {}", row.source);
                assert_eq!(row.df as u64, ga["df"].as_u64().unwrap(), "{c}");
                assert!(
                    rel(row.seq_ss, ga["seq_ss"].as_f64().unwrap(), 1e-8),
                    "{c} seq SS {} vs {}",
                    row.seq_ss,
                    ga["seq_ss"]
                );
                assert!(
                    rel(row.adj_ss, ga["adj_ss"].as_f64().unwrap(), 1e-8),
                    "{c} adj SS {} vs {}",
                    row.adj_ss,
                    ga["adj_ss"]
                );
                assert!(rel(row.f, ga["f"].as_f64().unwrap(), 1e-8), "{c} F");
                assert!(
                    p_close(row.p, ga["p"].as_f64().unwrap()),
                    "{c} p {} vs {}",
                    row.p,
                    ga["p"]
                );
                let r =
                    |a: f64, b: &Value| (a - b.as_f64().unwrap()).abs() / b.as_f64().unwrap().abs();
                d_ss = d_ss
                    .max(r(row.seq_ss, &ga["seq_ss"]))
                    .max(r(row.adj_ss, &ga["adj_ss"]));
                d_f = d_f.max(r(row.f, &ga["f"]));
                d_p = d_p.max(r(row.p, &ga["p"]));
                compared += 1;
            }
            let gc = g["coefficients"].as_array().unwrap();
            assert_eq!(gc.len(), fit.coefficients.len(), "{ctx}");
            for c in gc {
                let (f, l) = (c["factor"].as_str().unwrap(), c["level"].as_str().unwrap());
                let mine = fit
                    .coefficient(f, l)
                    .unwrap_or_else(|| panic!("{ctx}: no {f}={l}"));
                assert!(
                    (mine.coef - c["coef"].as_f64().unwrap()).abs() < 1e-10,
                    "{ctx} {f}={l}"
                );
                assert!(
                    rel(mine.se, c["se"].as_f64().unwrap(), 1e-8),
                    "{ctx} SE {f}={l}"
                );
            }
        }
        if name.contains("unbalanced") {
            // The unbalanced set must exercise what the balanced one cannot.
            let r = ds
                .responses
                .iter()
                .position(|x| x == "channel_b_score")
                .unwrap();
            let fit = fit_response(&ds, r).unwrap();
            assert!(!fit.design.balanced && fit.n_missing > 0);
            assert!(
                (fit.anova[2].seq_ss - fit.anova[2].adj_ss).abs() > 0.1,
                "seq ≠ adj: {:?}",
                fit.anova[2]
            );
        }
    }
    assert_eq!(compared, 2 * 5 * 5);
    eprintln!("vs statsmodels: max relative difference SS {d_ss:.2e}, F {d_f:.2e}, p {d_p:.2e}");
}

/// The truth for recovery: Eqs 2.7–2.11 with the two orientation signs set (Eq 2.9: +0.1667 at
/// 90°, which the text supports; Eq 2.10: +0.0324 at 90°, an assumption) so every factor sums to zero.
fn truth() -> tendon_bench::printing::ResolvedModel {
    let mut set = CoefficientSet::published();
    for o in [
        "2.9:orientation_deg:90=0.1667",
        "2.10:orientation_deg:90=0.0324",
    ] {
        set.apply_override(&o.parse::<Override>().unwrap()).unwrap();
    }
    let m = resolve(set, InconsistencyPolicy::Fail).unwrap();
    assert!(m.violations.is_empty());
    m
}

/// 36 parts per printer × resin batch (216 parts), σ from Table 2.9's R², five seeds: every
/// coefficient within 4 reported SEs, and the z-scores' RMS within [0.75, 1.25] (it is 1 when
/// the SEs are right; 10 % too small or large SEs move it outside with these 5 × 65 z-scores).
#[test]
fn fit_recovers_published_coefficients_within_standard_errors() {
    let model = truth();
    let sigma: Vec<f64> = check::implied_anova(&model.set, &table_2_9(), check::DISSERTATION_PARTS)
        .iter()
        .map(|a| a.sigma)
        .collect();
    let mut z2 = Vec::new();
    for seed in 1..=5 {
        let opts = SimulationOptions {
            duplicates: 3,
            noise_sd: sigma.clone(),
            seed,
            drop_fraction: 0.0,
            missing_fraction: 0.0,
        };
        let ds = simulate(&model, &opts).unwrap();
        assert_eq!(ds.rows.len(), 216);
        for (e, eq) in model.set.equations.iter().enumerate() {
            let fit = fit_response(&ds, e).unwrap();
            assert!(fit.design.balanced && fit.design.min_parts_per_cell == 3);
            let mut check = |factor: &str, level: &str, truth: f64| {
                let c = fit.coefficient(factor, level).unwrap();
                let z = (c.coef - truth) / c.se;
                assert!(
                    z.abs() < 4.0,
                    "seed {seed} Eq {} {factor}={level}: {} vs {truth} (SE {})",
                    eq.equation,
                    c.coef,
                    c.se
                );
                z2.push(z * z);
            };
            check("constant", "", eq.intercept);
            for (f, spec) in model.set.factors.iter().enumerate() {
                for (l, lv) in spec.levels.iter().enumerate() {
                    check(&spec.name, &lv.key, eq.effects[f][l].unwrap().value);
                }
            }
            // Balanced design: sequential = adjusted SS.
            for r in &fit.anova {
                assert!(
                    (r.seq_ss - r.adj_ss).abs() <= 1e-9 * r.seq_ss.max(1.0),
                    "{r:?}"
                );
            }
        }
    }
    let rms = (z2.iter().sum::<f64>() / z2.len() as f64).sqrt();
    let zmax = z2.iter().fold(0.0f64, |a, &b| a.max(b)).sqrt();
    eprintln!(
        "recovery: {} coefficients, RMS z {rms:.3}, max |z| {zmax:.2}",
        z2.len()
    );
    assert!(
        (0.75..=1.25).contains(&rms),
        "RMS z-score {rms} over {} coefficients",
        z2.len()
    );
}

#[test]
fn empty_design_cells_are_counted_and_fitted() {
    let text = std::fs::read_to_string(format!("{DIR}synthetic_balanced.csv")).unwrap();
    // Remove every part printed on the Peopoly with grey resin at 90°: 6 of 72 cells empty.
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| !(l.contains("peopoly,grey,90,")))
        .collect();
    let ds = parse_measurements(
        "cut.csv",
        &(kept.join("\n") + "\n"),
        &ReadOptions::default(),
    )
    .unwrap();
    let fit = fit_response(&ds, 0).unwrap();
    assert_eq!(fit.n, 216 - 18);
    assert_eq!((fit.design.empty_cells, fit.design.cells), (6, 72));
    assert!(!fit.design.balanced);
}
