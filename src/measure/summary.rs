//! `summary.csv`: per tension, per joint per case, the case averages, the overall bend angle
//! and the case difference — the layout of the dissertation's Tables 4.3–4.5 — followed by the
//! counts behind every number and a note wherever a value is missing.
//!
//! This module owns the file: the writer, and the column names ([`columns`]) the reader of its
//! layout uses.
//!
//! `avg_joint<J>_sigma_deg` and `overall_sigma_deg` are the 1σ of those averages propagated
//! from the frames' `bend_sigma_deg` (frames independent; the case-to-case spread is
//! `case_diff_deg`).
//!
//! A joint that bends the other way from the base joint (`bend_dir`, angles.csv) enters its
//! cells negative, so `overall_deg` is the tip's turn; a joint whose direction cannot be told
//! (straight within 2σ) enters with its angle's size.
//!
//! Failed joints never enter a cell. A case whose frames all failed for a joint leaves that
//! cell empty; the joint's average is then taken over the cases present, and
//! `avg_joint<J>_n_cases` and `note` say so (e.g. "joint 2: case 1 missing (frames/f0003.jpg
//! failed); average of case 2 only").

use super::run::FrameRecord;
use crate::fit::ArcStatus;
use crate::output::{Cell, Table};
use std::collections::BTreeMap;

/// The names of the layout's columns: the writer here and the reader of the layout
/// (`modulus::data::parse_multi_noted`, which also reads the dissertation's bundled tables in
/// this layout) both take them from here.
pub mod columns {
    /// The tension column (N).
    pub const TENSION_N: &str = "tension_n";
    /// The sum of the joints' averages (°).
    pub const OVERALL_DEG: &str = "overall_deg";
    /// The joint length column of a table that carries one (mm).
    pub const LENGTH_MM: &str = "length_mm";

    /// The angle of `joint` in `case` (°), e.g. `case1_joint2_deg`.
    pub fn case_joint_deg(case: impl std::fmt::Display, joint: usize) -> String {
        format!("case{case}_joint{joint}_deg")
    }

    /// The (case, joint) of a [`case_joint_deg`] column name.
    pub fn parse_case_joint_deg(name: &str) -> Option<(usize, usize)> {
        let (k, j) = name
            .strip_prefix("case")?
            .strip_suffix("_deg")?
            .split_once("_joint")?;
        Some((k.parse().ok()?, j.parse().ok()?))
    }

    /// The average over cases of `joint` (°), e.g. `avg_joint2_deg`.
    pub fn avg_joint_deg(joint: usize) -> String {
        format!("avg_joint{joint}_deg")
    }
}

/// The frame records grouped by (tension, case, joint).
struct Groups {
    /// The cases present, ascending.
    cases: Vec<u32>,
    /// (tension in µN to group exactly, case, joint) → (angle, its 1σ bend_sigma_deg).
    acc: BTreeMap<(i64, u32, usize), Vec<(f64, f64)>>,
    /// (tension, case, joint) → frames whose joint failed.
    lost: BTreeMap<(i64, u32, usize), Vec<String>>,
    /// Tension → frames.
    frames: BTreeMap<i64, usize>,
    /// (tension, case) → frames.
    case_frames: BTreeMap<(i64, u32), usize>,
}

impl Groups {
    /// Groups `records`; failed joints are kept apart, by frame, for the notes.
    fn new(records: &[FrameRecord]) -> Self {
        let mut cases: Vec<u32> = records.iter().map(|r| r.entry.case).collect();
        cases.sort();
        cases.dedup();
        let mut g = Groups {
            cases,
            acc: BTreeMap::new(),
            lost: BTreeMap::new(),
            frames: BTreeMap::new(),
            case_frames: BTreeMap::new(),
        };
        let reference = reference_direction(records);
        for r in records {
            let t = (r.entry.tension_n * 1e6).round() as i64;
            *g.frames.entry(t).or_default() += 1;
            *g.case_frames.entry((t, r.entry.case)).or_default() += 1;
            for j in &r.joints {
                let key = (t, r.entry.case, j.joint);
                if j.arc.status != ArcStatus::Failed && j.arc.bend_deg.is_finite() {
                    // Signed against the base joint's direction: a joint that bends the other
                    // way counts negative, so that the overall angle is the tip's turn.
                    let sign = if j.bend_dir.is_finite() {
                        j.bend_dir * reference
                    } else {
                        1.0
                    };
                    g.acc
                        .entry(key)
                        .or_default()
                        .push((sign * j.arc.bend_deg, j.arc.bend_sigma_deg));
                } else {
                    g.lost.entry(key).or_default().push(r.entry.frame.clone());
                }
            }
        }
        g
    }

    /// Frames listed at tension `t` for case `c`.
    fn listed(&self, t: i64, c: u32) -> usize {
        self.case_frames.get(&(t, c)).copied().unwrap_or(0)
    }
}

/// The run's reference bend direction: the sign of Σ `bend_dir`·`bend_deg` over the base
/// joint's measured rows (over every joint's when that is 0, +1 when no row has a direction),
/// so that the base joint counts positive.
fn reference_direction(records: &[FrameRecord]) -> f64 {
    let sum = |base_only: bool| -> f64 {
        records
            .iter()
            .flat_map(|r| &r.joints)
            .filter(|j| !base_only || j.joint == 1)
            .filter(|j| j.arc.status != ArcStatus::Failed && j.bend_dir.is_finite())
            .map(|j| j.bend_dir * j.arc.bend_deg)
            .filter(|v| v.is_finite())
            .sum()
    };
    let s = match sum(true) {
        s if s != 0.0 => s,
        _ => sum(false),
    };
    if s < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// The header for `cases` and `n_joints`.
fn header(cases: &[u32], n_joints: usize) -> Vec<String> {
    let mut header: Vec<String> = vec!["joints".into(), columns::TENSION_N.into()];
    for c in cases {
        for j in 1..=n_joints {
            header.push(columns::case_joint_deg(c, j));
        }
    }
    for j in 1..=n_joints {
        header.push(columns::avg_joint_deg(j));
    }
    header.extend([
        columns::OVERALL_DEG.into(),
        "case_diff_deg".into(),
        "n_frames".into(),
    ]);
    for c in cases {
        header.push(format!("case{c}_n_frames"));
    }
    for j in 1..=n_joints {
        header.push(format!("avg_joint{j}_n_cases"));
    }
    for j in 1..=n_joints {
        header.push(format!("avg_joint{j}_sigma_deg"));
    }
    header.push("overall_sigma_deg".into());
    header.push("note".into());
    header
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// Builds the summary table from frame records (failed joints left out; several frames of one
/// tension and case are averaged).
pub fn summary_table(records: &[FrameRecord], n_joints: usize) -> Table {
    let g = Groups::new(records);
    let header = header(&g.cases, n_joints);
    let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    let mut table = Table::new("Bend angle per tension (layout of Tables 4.3–4.5)", &hdr);
    for (&t, &n) in &g.frames {
        table.push(tension_row(&g, t, n, n_joints));
    }
    table
}

/// The row of tension `t` (µN) with its `n` frames.
fn tension_row(g: &Groups, t: i64, n: usize, n_joints: usize) -> Vec<Cell> {
    let cases = &g.cases;
    let mut row = vec![Cell::num(n_joints as f64, 0), Cell::num(t as f64 / 1e6, 2)];
    // Per joint: (case, case mean) of the cases with a measured value.
    let mut per_joint: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n_joints];
    // Per joint: the variance of each of those case means from its frames' σ.
    let mut per_joint_var: Vec<Vec<f64>> = vec![Vec::new(); n_joints];
    let mut notes: Vec<String> = Vec::new();
    for c in cases {
        if g.listed(t, *c) == 0 {
            notes.push(format!("case {c}: no frame at this tension"));
        }
        for j in 1..=n_joints {
            let v = g.acc.get(&(t, *c, j)).map_or(&[][..], |v| v.as_slice());
            let angles: Vec<f64> = v.iter().map(|a| a.0).collect();
            let m = mean(&angles);
            if m.is_finite() {
                per_joint[j - 1].push((*c, m));
                let n = v.len() as f64;
                per_joint_var[j - 1].push(v.iter().map(|a| a.1 * a.1).sum::<f64>() / (n * n));
            }
            row.push(cell(m));
        }
    }
    let avgs: Vec<f64> = per_joint
        .iter()
        .map(|v| mean(&v.iter().map(|x| x.1).collect::<Vec<_>>()))
        .collect();
    for a in &avgs {
        row.push(cell(*a));
    }
    // The overall angle needs every joint.
    let overall = avgs.iter().sum::<f64>();
    row.push(cell(overall));
    let diff = per_joint
        .iter()
        .filter(|v| v.len() >= 2)
        .map(|v| {
            v.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max)
                - v.iter().map(|x| x.1).fold(f64::INFINITY, f64::min)
        })
        .fold(f64::NAN, f64::max);
    row.push(cell(diff));
    row.push(Cell::num(n as f64, 0));
    for c in cases {
        row.push(Cell::num(g.listed(t, *c) as f64, 0));
    }
    for (j, v) in per_joint.iter().enumerate() {
        row.push(Cell::num(v.len() as f64, 0));
        if let Some(note) = missing_note(g, t, j + 1, v) {
            notes.push(note);
        }
    }
    // 1σ of each joint's average from its frames' σ (independent frames; the case-to-case
    // spread is case_diff_deg), and of the overall angle, their sum.
    let sigmas: Vec<f64> = per_joint_var
        .iter()
        .map(|v| {
            let c = v.len() as f64;
            (v.iter().sum::<f64>() / (c * c)).sqrt()
        })
        .collect();
    for s in &sigmas {
        row.push(cell(*s));
    }
    row.push(cell(sigmas.iter().map(|s| s * s).sum::<f64>().sqrt()));
    row.push(Cell::text(notes.join("; ")));
    row
}

/// The note for `joint` at tension `t` when a case with frames has no value for it; `kept` are
/// the (case, mean) pairs that do.
fn missing_note(g: &Groups, t: i64, joint: usize, kept: &[(u32, f64)]) -> Option<String> {
    let missing: Vec<String> = g
        .cases
        .iter()
        .filter(|c| !kept.iter().any(|x| x.0 == **c))
        .filter(|c| g.listed(t, **c) > 0)
        .map(|c| {
            let failed = g.lost.get(&(t, *c, joint)).cloned().unwrap_or_default();
            format!("case {c} missing ({} failed)", failed.join(", "))
        })
        .collect();
    if missing.is_empty() {
        return None;
    }
    let kept: Vec<String> = kept.iter().map(|x| x.0.to_string()).collect();
    let avg = match kept.len() {
        0 => "no average".to_string(),
        1 => format!("average of case {} only", kept[0]),
        _ => format!("average of cases {}", kept.join(", ")),
    };
    Some(format!("joint {joint}: {}; {avg}", missing.join(", ")))
}

fn cell(v: f64) -> Cell {
    if v.is_finite() {
        Cell::num(v, 3)
    } else {
        Cell::text("")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::FrameEntry;
    use crate::fit::{ArcMeasurement, Method};
    use crate::measure::JointResult;
    use crate::output::Format;

    fn joint(k: usize, bend_deg: Option<f64>) -> JointResult {
        let mut arc = ArcMeasurement::failed(Method::Geometric, 0, "corrupt frame");
        if let Some(b) = bend_deg {
            arc.bend_deg = b;
            // 1σ: a tenth of the angle, so each cell's σ is known.
            arc.bend_sigma_deg = 0.1 * b;
            arc.status = ArcStatus::Ok;
            arc.reason.clear();
        }
        JointResult {
            joint: k,
            colour: "red".into(),
            arc,
            kasa_bend_deg: f64::NAN,
            fit: "single",
            gap_mm: 0.0,
            washed_fraction: 0.0,
            bend_dir: f64::NAN,
            outer_end_mm: None,
            centre_px: Vec::new(),
            marker_bend_deg: f64::NAN,
            marker_sigma_deg: f64::NAN,
            vertebrae_bend_deg: f64::NAN,
            vertebrae_sigma_deg: f64::NAN,
            turn_reversed: false,
        }
    }

    fn record(frame: &str, tension_n: f64, case: u32, bends: [Option<f64>; 2]) -> FrameRecord {
        FrameRecord {
            entry: FrameEntry {
                frame: frame.into(),
                tension_n,
                case,
                line: 2,
            },
            blake3: String::new(),
            joints: vec![joint(1, bends[0]), joint(2, bends[1])],
            error: None,
            board: None,
        }
    }

    /// One corrupt frame (case 1 at 4 N, both joints failed) and one joint failed alone (case 2
    /// at 5 N): the cells stay empty, the averages come from the cases present and say so,
    /// every count is written, and the tool's own reader takes the file back with the missing
    /// cells skipped and named by line.
    #[test]
    fn missing_cases_are_counted_noted_and_read_back() {
        let recs = [
            record("f1.jpg", 4.0, 1, [None, None]),
            record("f2.jpg", 5.0, 1, [Some(10.0), Some(8.0)]),
            record("f3.jpg", 5.0, 2, [Some(11.0), None]),
            record("f4.jpg", 4.0, 2, [Some(6.0), Some(5.0)]),
        ];
        let csv = summary_table(&recs, 2).render(Format::Csv);
        let mut r = csv::Reader::from_reader(csv.as_bytes());
        let h = r.headers().unwrap().clone();
        let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
        let get = |row: usize, name: &str| {
            let c = h.iter().position(|x| x == name).unwrap();
            rows[row][c].to_string()
        };
        assert_eq!(get(0, "case1_joint1_deg"), "");
        assert_eq!(get(0, "avg_joint1_deg"), "6.000", "case 2 only");
        assert_eq!(get(0, "avg_joint1_n_cases"), "1");
        assert_eq!(get(0, "case1_n_frames"), "1");
        assert_eq!(get(0, "n_frames"), "2");
        assert_eq!(get(0, "overall_deg"), "11.000");
        let note = get(0, "note");
        assert!(
            note.contains("joint 1: case 1 missing (f1.jpg failed); average of case 2 only")
                && note.contains("joint 2: case 1 missing (f1.jpg failed)"),
            "{note}"
        );
        assert_eq!(get(1, "avg_joint1_deg"), "10.500");
        assert_eq!(get(1, "avg_joint2_deg"), "8.000");
        assert_eq!(get(1, "avg_joint2_n_cases"), "1");
        assert_eq!(get(1, "avg_joint1_n_cases"), "2");
        assert!(get(1, "note").starts_with("joint 2: case 2 missing (f3.jpg failed)"));
        // σ of the averages: case 2 only at 4 N (0.6, 0.5°); at 5 N joint 1 is the mean of two
        // cases of σ 1.0 and 1.1° → √(1.0² + 1.1²)/2 = 0.743°; overall √(0.743² + 0.8²).
        assert_eq!(get(0, "avg_joint1_sigma_deg"), "0.600");
        assert_eq!(get(0, "avg_joint2_sigma_deg"), "0.500");
        assert_eq!(get(1, "avg_joint1_sigma_deg"), "0.743");
        assert_eq!(get(1, "avg_joint2_sigma_deg"), "0.800");
        assert_eq!(get(1, "overall_sigma_deg"), "1.092");
        // Read back: the incomplete cases are skipped with a note naming the file and line.
        let (t, notes) = crate::modulus::data::parse_multi_noted(
            std::path::Path::new("summary.csv"),
            &csv,
            "s",
            Some(6.0),
        )
        .unwrap();
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.rows[0].cases_deg, vec![vec![6.0, 5.0]]);
        assert_eq!(t.rows[1].cases_deg, vec![vec![10.0, 8.0]]);
        assert_eq!(notes.len(), 2, "{notes:?}");
        assert!(
            notes[0].starts_with("summary.csv:2: tension 4 N: case 1 skipped"),
            "{notes:?}"
        );
    }
}
