//! `summary.csv`: per tension, per joint per case, the case averages, the overall bend angle
//! and the case difference — the layout of the dissertation's Tables 4.3–4.5.

use super::run::FrameRecord;
use crate::fit::ArcStatus;
use crate::output::{Cell, Table};
use std::collections::BTreeMap;

/// Builds the summary table from frame records (failed joints left out; several frames of one
/// tension and case are averaged).
pub fn summary_table(records: &[FrameRecord], n_joints: usize) -> Table {
    let mut cases: Vec<u32> = records.iter().map(|r| r.entry.case).collect();
    cases.sort();
    cases.dedup();
    // (tension in µN to group exactly, case, joint) → angles.
    let mut acc: BTreeMap<(i64, u32, usize), Vec<f64>> = BTreeMap::new();
    let mut frames: BTreeMap<i64, usize> = BTreeMap::new();
    for r in records {
        let t = (r.entry.tension_n * 1e6).round() as i64;
        *frames.entry(t).or_default() += 1;
        for j in &r.joints {
            if j.arc.status != ArcStatus::Failed && j.arc.bend_deg.is_finite() {
                acc.entry((t, r.entry.case, j.joint))
                    .or_default()
                    .push(j.arc.bend_deg);
            }
        }
    }
    let mut header: Vec<String> = vec!["joints".into(), "tension_n".into()];
    for c in &cases {
        for j in 1..=n_joints {
            header.push(format!("case{c}_joint{j}_deg"));
        }
    }
    for j in 1..=n_joints {
        header.push(format!("avg_joint{j}_deg"));
    }
    header.extend([
        "overall_deg".into(),
        "case_diff_deg".into(),
        "n_frames".into(),
    ]);
    let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    let mut table = Table::new("Bend angle per tension (layout of Tables 4.3–4.5)", &hdr);
    let mean = |v: &[f64]| {
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    for (&t, &n) in &frames {
        let mut row = vec![Cell::num(n_joints as f64, 0), Cell::num(t as f64 / 1e6, 2)];
        let mut per_joint: Vec<Vec<f64>> = vec![Vec::new(); n_joints];
        for c in &cases {
            for j in 1..=n_joints {
                let m = acc.get(&(t, *c, j)).map(|v| mean(v)).unwrap_or(f64::NAN);
                if m.is_finite() {
                    per_joint[j - 1].push(m);
                }
                row.push(cell(m));
            }
        }
        let avgs: Vec<f64> = per_joint.iter().map(|v| mean(v)).collect();
        for a in &avgs {
            row.push(cell(*a));
        }
        let overall = avgs.iter().sum::<f64>();
        row.push(cell(overall));
        let diff = per_joint
            .iter()
            .filter(|v| v.len() >= 2)
            .map(|v| {
                v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                    - v.iter().cloned().fold(f64::INFINITY, f64::min)
            })
            .fold(f64::NAN, f64::max);
        row.push(cell(diff));
        row.push(Cell::num(n as f64, 0));
        table.push(row);
    }
    table
}

fn cell(v: f64) -> Cell {
    if v.is_finite() {
        Cell::num(v, 3)
    } else {
        Cell::text("")
    }
}
