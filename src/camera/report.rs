//! The calibration report: Markdown text and the per-view table.

use super::calibrate::{
    Calibration, DetectMethod, DetectionSet, Detector, HoldOut, Refiner, SubPixWindow, Target,
    ViewStatus,
};
use crate::output::{Cell, Format, Table};
use std::fmt::Write as _;

/// Every file with its status, detector, window, spacing, RMS and whether it was kept.
pub fn views_table(cal: Option<&Calibration>, set: &DetectionSet) -> Table {
    let board = cal.map(|c| c.options.board);
    let refiner = cal.map_or(Refiner::CornerSubPix, |c| c.options.refiner);
    let mut t = Table::new(
        "views",
        &[
            "view",
            "status",
            "detail",
            "detector",
            "subpix_half_window_px",
            "min_spacing_px",
            "rms_px",
            "points_used",
            "kept",
        ],
    );
    for (i, v) in set.views.iter().enumerate() {
        let used = cal.and_then(|c| c.used.iter().find(|u| u.view == i));
        let dropped = cal.and_then(|c| c.dropped.iter().find(|d| d.view == i));
        let flagged = cal.and_then(|c| c.flagged.iter().find(|d| d.view == i));
        let duplicate = cal.and_then(|c| c.duplicates.iter().find(|d| d.view == i));
        let rejected = cal.map_or(0, |c| {
            c.rejected_corners.iter().filter(|r| r.view == i).count()
        });
        let (det, hw) = match v.method {
            Some(DetectMethod::SectorBased { half_window: None }) => {
                ("sb".to_string(), Cell::text(""))
            }
            Some(DetectMethod::SectorBased {
                half_window: Some(h),
            }) => (format!("sb + {}", refiner.short()), Cell::num(h as f64, 0)),
            Some(DetectMethod::Classic {
                half_window,
                fallback,
            }) => (
                format!(
                    "{} + {}",
                    if fallback {
                        "classic (sb failed)"
                    } else {
                        "classic"
                    },
                    refiner.short()
                ),
                Cell::num(half_window as f64, 0),
            ),
            Some(DetectMethod::CirclesGrid) => ("findCirclesGrid".to_string(), Cell::text("")),
            Some(DetectMethod::Charuco { markers }) => {
                (format!("charuco ({markers} markers)"), Cell::text(""))
            }
            None => (String::new(), Cell::text("")),
        };
        let mut detail = match (&v.status, dropped, duplicate, board) {
            (ViewStatus::Ok, Some(d), _, _) => {
                let t = d.describe();
                t.strip_prefix(&format!("{}: ", d.name))
                    .unwrap_or(&t)
                    .to_string()
            }
            (ViewStatus::Ok, None, Some(d), _) => format!(
                "not used: near-duplicate of {} (points within {:.3} px RMS)",
                d.of, d.rms_px
            ),
            (s, _, _, Some(b)) => s.detail(&b),
            (s, _, _, None) => s.label().to_string(),
        };
        if let Some(f) = flagged {
            detail = format!(
                "high RMS {:.3} px > {:.3} px (flagged, kept)",
                f.rms_px, f.threshold_px
            );
        }
        if rejected > 0 {
            detail += &format!("; {rejected} gross corner(s) left out");
        }
        let rms = used.map(|u| u.rms_px).or(dropped.map(|d| d.rms_px));
        t.push(vec![
            Cell::text(v.name.clone()),
            Cell::text(if dropped.is_some() {
                "dropped"
            } else if duplicate.is_some() {
                "duplicate"
            } else if flagged.is_some() {
                "flagged"
            } else {
                v.status.label()
            }),
            Cell::text(detail),
            Cell::text(det),
            hw,
            v.min_spacing_px.map_or(Cell::text(""), |s| Cell::num(s, 1)),
            rms.map_or(Cell::text(""), |r| Cell::num(r, 4)),
            used.map_or(Cell::text(""), |u| Cell::num(u.points.len() as f64, 0)),
            Cell::text(if used.is_some() { "yes" } else { "no" }),
        ]);
    }
    t
}

fn recipe(cal: &Calibration) -> String {
    let o = &cal.options;
    let r = o.refiner.name();
    let det = match (o.target, o.detector) {
        (Target::Circles | Target::AsymmetricCircles, _) => {
            "findCirclesGrid (OpenCV's blob detector; centres as OpenCV gives them)".to_string()
        }
        (Target::Charuco { .. }, _) => format!(
            "detectMarkers + interpolateCornersCharuco (partial views with ≥ {} corners used)",
            super::calibrate::MIN_CHARUCO_CORNERS
        ),
        (_, d) => match d {
        Detector::Auto if o.refine_sb => format!("findChessboardCornersSB (classic findChessboardCorners where it fails), refined by {r}"),
        Detector::Auto => format!("findChessboardCornersSB (SB corners kept), classic findChessboardCorners + {r} where it fails"),
        Detector::SectorBased if o.refine_sb => format!("findChessboardCornersSB, refined by {r}"),
        Detector::SectorBased => "findChessboardCornersSB (SB corners kept)".to_string(),
        Detector::Classic => format!("findChessboardCorners + {r}"),
        },
    };
    let rs = o.refiner.short();
    let win = match o.subpix {
        SubPixWindow::Auto => {
            format!("{rs} window from the corner spacing (full width ≤ half the spacing)")
        }
        SubPixWindow::HalfWidth(h) => {
            format!("{rs} window {0}×{0} (half-width {h})", 2 * h + 1)
        }
    };
    let win = format!(
        "{win}, stopping after {} iterations or a step < {} px",
        o.subpix_criteria.0, o.subpix_criteria.1
    );
    let f = &o.flags;
    let mut flags = vec![if o.lens == super::LensModel::Fisheye {
        "fisheye model (cv::fisheye, k1 k2 k3 k4)"
    } else if f.rational {
        "rational model (8 coefficients)"
    } else {
        "5 coefficients (k1 k2 p1 p2 k3)"
    }];
    if f.fix_aspect_ratio {
        flags.push("fixed aspect ratio");
    }
    if f.zero_tangent {
        flags.push("zero tangential distortion");
    }
    if f.fix_principal_point {
        flags.push("fixed principal point");
    }
    if f.fix_k3 {
        flags.push("k3 fixed at 0");
    }
    let rej = match o.rejection {
        Some(r) => format!(
            "--reject: drop views while the worst RMS > max(median + {} × 1.4826 × MAD, {} × median), at most {:.0} % of views",
            r.k,
            r.ratio_guard,
            r.max_drop_fraction * 100.0
        ),
        None => "no view is dropped for its RMS (high-RMS views are flagged and kept)".into(),
    };
    let gross = match o.gross {
        Some(g) => format!(
            "gross errors: a corner is left out when its residual exceeds max({} × σ̂, {} px), σ̂ = 1.4826 × MAD of all residual components; a view is dropped when more than {:.0} % of its detected points are gross (beyond the threshold, or left out in an earlier round), or when its board is seen from behind",
            g.k, g.min_px, g.view_fraction * 100.0
        ),
        None => "gross errors: not checked (every detected point kept)".into(),
    };
    let cal_fn = if o.lens == super::LensModel::Fisheye {
        "fisheye::calibrate"
    } else {
        "calibrateCameraExtended"
    };
    format!(
        "- target: {}\n- detector: {det}; {win}\n- {cal_fn}: {} (OpenCV flags {})\n- {gross}\n- {rej}\n",
        o.target.describe(&o.board),
        flags.join(", "),
        f.bits()
    )
}

/// The file of the calibration's findings in a calibrate stage folder.
pub const FINDINGS_FILE: &str = "findings.json";

/// The numbers behind the report's verdict on a calibration — the hold-out check, the corner
/// coverage and the projection uncertainty — as the calibrate stage writes them
/// ([`FINDINGS_FILE`]) for the session report, so that nothing reads them back from the
/// Markdown.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Findings {
    /// Largest hold-out difference inside the observed region (px), when the check was made.
    pub holdout_max_px: Option<f64>,
    /// The hold-out verdict's limit (px).
    pub holdout_limit_px: Option<f64>,
    /// True when the two halves agree within the limit.
    pub holdout_agrees: Option<bool>,
    /// Why the hold-out check was not made ("Not done: …"), when it was not.
    pub holdout_note: Option<String>,
    /// Share of the coverage grid's cells holding a corner of a kept view (%).
    pub coverage_percent: f64,
    /// The coverage grid, columns × rows ("8×5").
    pub coverage_cells: String,
    /// Worst 1σ projection uncertainty inside the observed region (px), when available.
    pub uncertainty_worst_inside_px: Option<f64>,
}

impl Findings {
    /// The findings of `cal`.
    pub fn of(cal: &Calibration) -> Findings {
        let (max, limit, agrees, note) = match &cal.holdout {
            HoldOut::Done {
                inside,
                agrees,
                limit_px,
                ..
            } => (Some(inside.max_px), Some(*limit_px), Some(*agrees), None),
            HoldOut::Skipped(why) => (None, None, None, Some(format!("Not done: {why}."))),
        };
        Findings {
            holdout_max_px: max,
            holdout_limit_px: limit,
            holdout_agrees: agrees,
            holdout_note: note,
            coverage_percent: cal.coverage.fraction * 100.0,
            coverage_cells: format!("{}×{}", cal.coverage.cells_x, cal.coverage.cells_y),
            uncertainty_worst_inside_px: cal.uncertainty.as_ref().map(|u| u.worst_inside_px),
        }
    }

    /// The file's text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Reads a findings file; `None` when it is missing or not one.
    pub fn read(path: &std::path::Path) -> Option<Findings> {
        serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
    }
}

/// The whole report as Markdown. `source` names the input folder.
pub fn report_markdown(cal: &Calibration, set: &DetectionSet, source: &str) -> String {
    let c = &cal.camera;
    let b = &cal.options.board;
    let mut o = String::new();
    let _ = writeln!(o, "# Camera calibration: {source}\n");
    let _ = writeln!(
        o,
        "{}; images {}×{} px; {} files, {} usable, {} kept.\n",
        cal.options.target.describe(b),
        c.width_px,
        c.height_px,
        set.views.len(),
        set.usable(),
        cal.used.len()
    );
    let _ = writeln!(o, "**{}**\n", cal.summary_line());
    o.push_str(&recipe(cal));
    write_result(&mut o, cal);
    let _ = writeln!(
        o,
        "\n## Views\n\n{}",
        views_table(Some(cal), set).render(Format::Markdown)
    );
    write_gross_errors(&mut o, cal);
    write_coverage(&mut o, cal);
    write_uncertainty(&mut o, cal);
    write_holdout(&mut o, cal);
    write_files_not_used(&mut o, set, b);
    if !o.ends_with('\n') {
        o.push('\n');
    }
    o
}

/// The result section: RMS, warnings and the parameter table with σ.
fn write_result(o: &mut String, cal: &Calibration) {
    let c = &cal.camera;
    let s = &cal.std_devs;
    let _ = writeln!(
        o,
        "\n## Result\n\nRMS reprojection error **{:.4} px** over {} views ({} points). Board orientations span {:.1}°.\n",
        cal.rms_px,
        cal.used.len(),
        cal.points_used(),
        cal.orientation_spread_deg
    );
    if !cal.warnings.is_empty() {
        for w in &cal.warnings {
            let _ = writeln!(o, "> **Warning:** {w}\n");
        }
    }
    let _ = writeln!(o, "| parameter | value | σ ({}) |\n|---|---|---|", s.source);
    for (n, v, sd) in [
        ("fx (px)", c.fx_px, s.fx_px),
        ("fy (px)", c.fy_px, s.fy_px),
        ("cx (px)", c.cx_px, s.cx_px),
        ("cy (px)", c.cy_px, s.cy_px),
    ] {
        let _ = writeln!(o, "| {n} | {v:.3} | {sd:.3} |");
    }
    let d = c.distortion.to_opencv();
    for (i, (n, sd)) in s.distortion.iter().enumerate() {
        let _ = writeln!(
            o,
            "| {n} | {:.6} | {sd:.6} |",
            d.get(i).copied().unwrap_or(0.0)
        );
    }
    o.push_str("\nσ are standard deviations from the Jacobian at the optimum, scaled by the residual RMS; k₂, k₃ trade off against each other and are poorly determined individually.\n");
}

/// The gross errors, flagged and repeated views, one line each.
fn write_gross_errors(o: &mut String, cal: &Calibration) {
    o.push_str("\n## Gross errors, flagged and repeated views\n\n");
    if let Some(g) = &cal.gross {
        let _ = writeln!(
            o,
            "Robust residual scale σ̂ = {:.4} px; gross threshold {:.3} px ({} rounds).\n",
            g.sigma_px, g.threshold_px, g.rounds
        );
    }
    if cal.dropped.is_empty()
        && cal.rejected_corners.is_empty()
        && cal.flagged.is_empty()
        && cal.duplicates.is_empty()
    {
        o.push_str("None: every detected view and point is used.\n");
    }
    for d in &cal.dropped {
        let _ = writeln!(o, "- {}", d.describe());
    }
    for r in &cal.rejected_corners {
        let _ = writeln!(
            o,
            "- {}: point {} (id {}) at ({:.1}, {:.1}) px left out: residual {:.3} px > {:.3} px (a glare spot, reflection or occluder at the corner?)",
            r.name, r.index, r.id, r.at_px.x, r.at_px.y, r.residual_px, r.threshold_px
        );
    }
    for f in &cal.flagged {
        let _ = writeln!(
            o,
            "- {}: RMS {:.3} px above {:.3} px (median + 3 × 1.4826 × MAD, at least 1.5 × median): flagged and kept — high-RMS views are often the oblique ones that fix the focal length",
            f.name, f.rms_px, f.threshold_px
        );
    }
    for d in &cal.duplicates {
        let _ = writeln!(
            o,
            "- {}: not used, a near-duplicate of {} (points within {:.3} px RMS)",
            d.name, d.of, d.rms_px
        );
    }
    if let Some(n) = &cal.rejection_note {
        let _ = writeln!(o, "- kept: {n}");
    }
}

/// The corner coverage: share of cells and the count per cell.
fn write_coverage(o: &mut String, cal: &Calibration) {
    let cov = &cal.coverage;
    let _ = writeln!(
        o,
        "\n## Coverage\n\n{:.0} % of the {}×{} image cells hold at least one corner of a kept view.",
        cov.fraction * 100.0,
        cov.cells_x,
        cov.cells_y
    );
    o.push_str("Corners per cell (top row first):\n\n```\n");
    for r in 0..cov.cells_y {
        let row: Vec<String> = (0..cov.cells_x)
            .map(|c| format!("{:4}", cov.counts[(r * cov.cells_x + c) as usize]))
            .collect();
        let _ = writeln!(o, "{}", row.join(""));
    }
    o.push_str("```\n");
}

/// The projection uncertainty inside the observed region and over the image.
fn write_uncertainty(o: &mut String, cal: &Calibration) {
    o.push_str("\n## Projection uncertainty\n\n");
    match &cal.uncertainty {
        Some(u) => {
            let _ = writeln!(
                o,
                "1σ uncertainty of projecting a point at {:.0} mm depth, from the covariance of every calibrated parameter (intrinsics and each view's pose; mrcal's method): **worst inside the observed region {:.3} px** (at ({:.0}, {:.0}); {:.4} mm at that depth), worst over the image {:.3} px. Points: {} residuals, {} parameters, σ = {:.4} px.",
                u.distance_mm,
                u.worst_inside_px,
                u.worst_inside_at_px.x,
                u.worst_inside_at_px.y,
                u.worst_inside_px * u.mm_per_px,
                u.worst_px,
                cal.covariance.as_ref().map_or(0, |c| c.residuals),
                cal.covariance.as_ref().map_or(0, |c| c.parameters),
                cal.covariance.as_ref().map_or(f64::NAN, |c| c.sigma2_px2.sqrt())
            );
        }
        None => o.push_str("Not available (the parameter covariance is singular).\n"),
    }
}

/// The hold-out check: the two halves and their differences, or why it was not done.
fn write_holdout(o: &mut String, cal: &Calibration) {
    o.push_str("\n## Hold-out check\n\n");
    match &cal.holdout {
        HoldOut::Done {
            halves,
            cameras,
            rms_px,
            diff,
            diff_raw,
            inside,
            outside,
            agrees,
            limit_px,
        } => {
            let _ = writeln!(
                o,
                "The kept views were split into two interleaved halves, each calibrated alone with the same recipe, and their models compared over the image ({}×{} grid, rays at infinity).\n",
                super::calibrate::HOLDOUT_GRID.0,
                super::calibrate::HOLDOUT_GRID.1
            );
            let _ = writeln!(
                o,
                "| half | views | RMS (px) | fx | fy | cx | cy |\n|---|---|---|---|---|---|---|"
            );
            for k in 0..2 {
                let m = &cameras[k];
                let _ = writeln!(
                    o,
                    "| {} | {} | {:.4} | {:.2} | {:.2} | {:.2} | {:.2} |",
                    k + 1,
                    halves[k].join(" "),
                    rms_px[k],
                    m.fx_px,
                    m.fy_px,
                    m.cx_px,
                    m.cy_px
                );
            }
            let _ = writeln!(
                o,
                "\nInside the observed region (the kept views' board hulls, {} grid points), implied rotation fitted there (as mrcal): **max {:.3} px** (at ({:.0}, {:.0})), RMS {:.3} px; rotation {:.4}°. Verdict: **{}** (limit {limit_px} px).",
                inside.points,
                inside.max_px,
                inside.max_at_px.x,
                inside.max_at_px.y,
                inside.rms_px,
                inside.rotation_rad.norm().to_degrees(),
                if *agrees { "the halves agree" } else { "the halves DISAGREE" }
            );
            match outside {
                Some(d) => {
                    let _ = writeln!(
                        o,
                        "Outside it (extrapolated, {} grid points): max {:.3} px, RMS {:.3} px.",
                        d.points, d.max_px, d.rms_px
                    );
                }
                None => o.push_str("The observed region covers the whole grid.\n"),
            }
            let _ = writeln!(
                o,
                "Whole image: max {:.3} px, RMS {:.3} px with its own rotation fit; max {:.3} px, RMS {:.3} px without.",
                diff.max_px, diff.rms_px, diff_raw.max_px, diff_raw.rms_px
            );
            o.push_str("A large difference means the data do not pin the model down (too few or too similar views, corners missing from parts of the image).\n");
        }
        HoldOut::Skipped(why) => {
            let _ = writeln!(o, "Not done: {why}.");
        }
    }
}

/// The files not used and the count of files ignored.
fn write_files_not_used(o: &mut String, set: &DetectionSet, b: &super::BoardGeometry) {
    let failed: Vec<String> = set
        .failures()
        .map(|v| {
            format!(
                "- {}: {} — {}",
                v.name,
                v.status.label(),
                v.status.detail(b)
            )
        })
        .collect();
    if !failed.is_empty() {
        let _ = writeln!(o, "\n## Files not used\n\n{}", failed.join("\n"));
    }
    if set.ignored_files > 0 {
        let _ = writeln!(
            o,
            "\n{} files without an image extension were ignored.",
            set.ignored_files
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn findings_read_back_as_written() {
        let f = Findings {
            holdout_max_px: Some(1.694),
            holdout_limit_px: Some(1.0),
            holdout_agrees: Some(false),
            holdout_note: None,
            coverage_percent: 68.75,
            coverage_cells: "8×5".into(),
            uncertainty_worst_inside_px: Some(0.052),
        };
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join(FINDINGS_FILE);
        std::fs::write(&p, f.to_json()).unwrap();
        assert_eq!(Findings::read(&p), Some(f));
        assert_eq!(Findings::read(&d.path().join("missing.json")), None);
    }
}
