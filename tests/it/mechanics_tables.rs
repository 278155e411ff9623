//! The models' acceptance figures, asserted against the dissertation's printed tables.

use std::f64::consts::{FRAC_PI_2, PI};
use tendon_bench::mechanics::{
    Loads, ModuleGeometry, MomentPrefactor, QuasiStatic, QuasiStaticOptions, TubeMoment,
};
use tendon_bench::reproduce::{all_rows, Published, Status};

/// Table 2.8 as designed: 11.38 N (μ 0.22) and 103.5 N (μ 2), within 0.5 %, both readings.
#[test]
fn table_2_8_as_designed_within_half_a_percent() {
    let rows = all_rows().unwrap();
    let picked: Vec<_> = rows
        .iter()
        .filter(|r| r.source == "Table 2.8" && r.quantity.starts_with("as designed"))
        .collect();
    assert_eq!(picked.len(), 4);
    for r in picked {
        let Published::Num(p) = r.paper else { panic!() };
        let c = r.computed.unwrap();
        assert!((c / p - 1.0).abs() <= 0.005, "{}: {c} vs {p}", r.quantity);
        assert_eq!(r.status, Status::Reproduced);
    }
}

/// Table 3.6, μ_R = 0 column: within 0.15° max over rows 2–10 with the fitted modulus, which
/// the facts file puts at ≈ 0.502 (tolerance ±0.005).
#[test]
fn table_3_6_zero_friction_column_within_0_15_degrees() {
    let rows = all_rows().unwrap();
    let mu = rows
        .iter()
        .find(|r| r.source == "Table 3.6" && r.quantity.starts_with("tube modulus"))
        .and_then(|r| r.computed)
        .unwrap();
    assert!((mu - 0.502).abs() < 0.005, "fitted μ {mu}");
    let col: Vec<_> = rows
        .iter()
        .filter(|r| r.source == "Table 3.6" && r.quantity.starts_with("μ_R = 0,"))
        .collect();
    assert_eq!(col.len(), 10);
    let worst = col[1..]
        .iter()
        .map(|r| r.deviation().unwrap().abs())
        .fold(0.0, f64::max);
    assert!(worst <= 0.15, "max deviation {worst}°");
    // At the stated μ = 0.91 the 15 N angle is ≈ 11.5°, not 43.7° (facts file).
    let stated = col[9].computed_as_stated.unwrap();
    assert!((stated - 11.5).abs() < 0.1, "{stated}");
}

/// The μ_R columns: friction changes the angle by the printed amounts (to the 4th decimal) —
/// with μ and F_load·r_f fitted to this table, so the rows are consistent by construction.
#[test]
fn table_3_6_friction_columns_reproduce_their_differences() {
    let rows = all_rows().unwrap();
    let m0 = rows
        .iter()
        .find(|r| r.quantity.starts_with("joint friction moment"))
        .and_then(|r| r.computed)
        .unwrap();
    // Facts file: F_load·r_f ≈ 7.3e-4 N·mm.
    assert!((m0 - 7.3e-4).abs() < 0.3e-4, "{m0}");
    let bad: Vec<_> = rows
        .iter()
        .filter(|r| {
            r.source == "Table 3.6"
                && r.quantity.starts_with("μ_R")
                && !r.quantity.contains("0.10 N")
        })
        .filter(|r| r.status != Status::ConsistentByConstruction)
        .collect();
    assert!(bad.is_empty(), "{bad:?}");
}

fn find<'a>(
    rows: &'a [tendon_bench::reproduce::Row],
    src: &str,
    q: &str,
) -> &'a tendon_bench::reproduce::Row {
    rows.iter()
        .find(|r| r.source.starts_with(src) && r.quantity.contains(q))
        .unwrap_or_else(|| panic!("no row {src} / {q}"))
}

/// `reproduce`'s statuses do not flatter: Table 3.6's rows fitted to that table are "consistent
/// by construction" (36 of them), no equation is compared with itself (Case 1 has one row per
/// length), Cases 2, 3, 5, 7 (negative angles) and 8 are stated with their status, and Table
/// 3.4's E_ζ rows reproduce the value while the claim fails.
#[test]
fn reproduce_statuses_count_and_name_what_was_checked() {
    let rows = all_rows().unwrap();
    let count = |s: Status| rows.iter().filter(|r| r.status == s).count();
    let t36 = rows
        .iter()
        .filter(|r| r.source == "Table 3.6" && r.status == Status::ConsistentByConstruction)
        .count();
    assert_eq!(t36, 36, "Table 3.6 rows 2–10 × 4 columns");
    assert!(
        !rows
            .iter()
            .any(|r| r.source == "Table 3.6" && r.status == Status::Reproduced),
        "a Table 3.6 row fitted to Table 3.6 is no independent evidence"
    );
    // Case 1: one comparison per length, each model with its own arm; none "both arms at θ/2".
    let case1: Vec<_> = rows
        .iter()
        .filter(|r| r.source.starts_with("Case 1"))
        .collect();
    assert_eq!(case1.len(), 3);
    assert!(case1.iter().all(|r| !r.note.starts_with("both arms")));
    // Cases 5 and 7: the ordering rows say the friction is not what they check.
    for c in ["Case 5", "Case 7"] {
        let r = find(&rows, c, "n = 3: min θᵢ − θᵢ₊₁");
        assert!(r.note.contains("checked: only the ordering"), "{}", r.note);
        let f = find(&rows, c, "max |θ − θ_frictionless|");
        // The model's friction is far below what Fig 3.14 could show (facts: ≤ 8e-4°).
        assert!(f.computed.unwrap() < 0.01, "{c}: {:?}", f.computed);
        assert_eq!(f.status, Status::Differs);
    }
    // Case 7's negative angles below 6 N cannot come from friction that only resists motion.
    let neg = find(&rows, "Case 7", "n = 3, μ_f = μ_R = 0.25: min θᵢ below 6 N");
    assert!(neg.computed.unwrap() >= 0.0);
    assert_eq!(neg.status, Status::NotReproducible);
    // Case 2, 3 and 8 statements are present with a status.
    assert_eq!(
        find(&rows, "Case 2", "joint friction only").status,
        Status::Reproduced
    );
    // Case 3's ordering: the status follows the computed margin (measured: −0.002°, the 9 mm
    // joint bends slightly less than the 6 mm one at the lowest tension: differs).
    let c3 = find(&rows, "Case 3", "θ(6 mm) − θ(3 mm)");
    assert_eq!(c3.computed.unwrap() > 0.0, c3.status == Status::Reproduced);
    assert!(c3.note.contains("least margin at"), "{}", c3.note);
    assert_eq!(
        find(&rows, "Case 8", "θ₂(0.91, 0.5) − θ₂(0.5, 0.5)").status,
        Status::ConsistentByConstruction
    );
    // Table 3.4's E_ζ: value reproduced (2 decimals), claim failed, five motions.
    let ez: Vec<_> = rows.iter().filter(|r| r.quantity.contains("E_ζ")).collect();
    assert_eq!(ez.len(), 5);
    for r in ez {
        // Rounding of the printed ζ columns: ≤ √3·0.01.
        assert!(
            r.deviation().unwrap().abs() <= 0.02,
            "{}: {:?}",
            r.quantity,
            r.deviation()
        );
        assert_eq!(r.status, Status::ClaimFails);
        assert!(r.note.contains("claim"), "{}", r.note);
    }
    // The whole tally (a change in any status shows here).
    let tally: Vec<usize> = Status::ALL.iter().map(|&s| count(s)).collect();
    eprintln!("{}", tendon_bench::reproduce::summary(&rows));
    assert_eq!(
        tally,
        EXPECTED_TALLY,
        "{}",
        tendon_bench::reproduce::summary(&rows)
    );
}

/// reproduced, consistent by construction, reproduced-claim-fails, differs, not reproducible.
const EXPECTED_TALLY: [usize; 5] = [30, 37, 5, 45, 13];

#[test]
fn tension_is_proportional_to_mu_to_1e_9() {
    let g = ModuleGeometry::nominal(6.0);
    for &th in &[0.01, 0.3, 1.0, FRAC_PI_2, 1.8] {
        let t1 =
            QuasiStatic::new(g, 0.37, Loads::default(), QuasiStaticOptions::default()).unwrap();
        let t2 = QuasiStatic::new(
            g,
            0.37 * 2.7,
            Loads::default(),
            QuasiStaticOptions::default(),
        )
        .unwrap();
        let r = t2.tension_n(th).unwrap() / t1.tension_n(th).unwrap();
        assert!((r - 2.7).abs() < 1e-9 * 2.7, "θ = {th}: ratio {r}");
    }
}

/// The default 16 × 32 rule is converged to 1e-9 relative against a 64 × 96 rule over realistic
/// geometries and the whole angle range.
#[test]
fn tube_quadrature_converged_to_1e_9() {
    for &(d, big_d) in &[(3.0, 4.0), (3.0, 3.2), (2.5, 4.5), (2.0, 5.0)] {
        for &l in &[0.5, 1.0, 3.0, 6.0, 12.0, 20.0] {
            let g = ModuleGeometry {
                vertebra_diameter_mm: d,
                tube_outer_diameter_mm: big_d,
                tendon_offset_mm: 0.5,
                ..ModuleGeometry::nominal(l)
            };
            let fast = TubeMoment::new(&g, MomentPrefactor::JointLength).unwrap();
            let fine = TubeMoment::with_order(&g, MomentPrefactor::JointLength, 64, 96).unwrap();
            for k in 1..=36 {
                let th = PI * k as f64 / 36.0;
                let (a, b) = (fast.moment_n_mm(th, 1.0), fine.moment_n_mm(th, 1.0));
                assert!(
                    ((a - b) / b).abs() < 1e-9,
                    "d {d} D {big_d} L {l} θ {th}: {a} vs {b}"
                );
            }
            let tiny = 1e-7;
            let (a, b) = (fast.moment_n_mm(tiny, 1.0), fine.moment_n_mm(tiny, 1.0));
            assert!(((a - b) / b).abs() < 1e-9, "tiny θ: {a} vs {b}");
        }
    }
}

#[test]
fn moment_monotone_on_open_zero_to_pi() {
    let m = TubeMoment::new(&ModuleGeometry::nominal(3.0), MomentPrefactor::JointLength).unwrap();
    let mut prev = 0.0;
    for k in 1..=10_000 {
        let v = m.moment_n_mm(PI * k as f64 / 10_000.0, 0.91);
        assert!(v > prev, "k = {k}");
        prev = v;
    }
}
