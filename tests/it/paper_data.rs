//! The bundled `datasets/paper/` data: the transcription of Tables 4.3–4.5 and the reconstructed
//! single-module set.

use tendon_bench::modulus::data::{bundled_single, bundled_tables, RECONSTRUCTED_4_1_CSV};
use tendon_bench::modulus::invert::InversionModel;
use tendon_bench::modulus::synthetic::{reconstruct_table_4_1, single_points_csv, TABLE_4_1_FACTS};

/// Half a unit of the printed second decimal, plus float slack: the printed averages are the
/// case means rounded to 0.01°.
const AVG_TOL_DEG: f64 = 0.005 + 1e-9;

#[test]
fn transcription_of_tables_4_3_to_4_5() {
    let tables = bundled_tables().unwrap();
    let shape: Vec<_> = tables
        .iter()
        .map(|t| (t.name.as_str(), t.joints, t.length_mm, t.rows.len()))
        .collect();
    assert_eq!(
        shape,
        [
            ("Table 4.3", 2, 6.0, 7),
            ("Table 4.4", 3, 3.0, 7),
            ("Table 4.5", 3, 6.0, 7)
        ]
    );
    for t in &tables {
        let tensions: Vec<f64> = t.rows.iter().map(|r| r.tension_n).collect();
        assert_eq!(
            tensions,
            [4.94, 5.43, 5.92, 6.41, 6.90, 7.40, 7.89],
            "{}",
            t.name
        );
        for r in &t.rows {
            assert_eq!(r.cases_deg.len(), 2, "two loading cases");
            let mean = r.mean_deg();
            let printed = r.printed_avg_deg.as_ref().unwrap();
            for j in 0..t.joints {
                assert!(
                    (mean[j] - printed[j]).abs() <= AVG_TOL_DEG,
                    "{} T {}: joint {} mean {} printed {}",
                    t.name,
                    r.tension_n,
                    j + 1,
                    mean[j],
                    printed[j]
                );
            }
            // Overall = sum of the printed averages, each rounded: tolerance joints × 0.005°.
            let overall: f64 = printed.iter().sum();
            let tol = t.joints as f64 * 0.005 + 1e-9;
            assert!(
                (overall - r.printed_overall_deg.unwrap()).abs() <= tol,
                "{} T {}",
                t.name,
                r.tension_n
            );
        }
    }
}

/// The checked-in reconstruction equals what the generator makes. To regenerate after changing
/// the generator: `TENDON_BENCH_REGENERATE=1 cargo test --test paper_data`.
#[test]
fn reconstructed_table_4_1_is_current() {
    let pts = reconstruct_table_4_1(&InversionModel::default()).unwrap();
    let text = single_points_csv(
        &pts,
        "RECONSTRUCTED single-module data standing in for the dissertation's Table 4.1, which is \
         missing from the text.\nBuilt by tendon_bench::modulus::synthetic::reconstruct_table_4_1 \
         from the facts the text states; assumptions in datasets/paper/README.md. Not measured data.",
    );
    if std::env::var_os("TENDON_BENCH_REGENERATE").is_some() {
        std::fs::write("datasets/paper/table-4.1-reconstructed.csv", &text).unwrap();
    }
    assert_eq!(
        RECONSTRUCTED_4_1_CSV, text,
        "regenerate with TENDON_BENCH_REGENERATE=1"
    );
    let bundled = bundled_single().unwrap();
    assert_eq!(bundled.len(), 4 * 7 * 2);
    // The stated facts hold for the reconstruction: tension range and lengths.
    for (l, ..) in TABLE_4_1_FACTS {
        assert_eq!(bundled.iter().filter(|p| p.length_mm == l).count(), 14);
    }
}
