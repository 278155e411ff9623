//! The calibration report: Markdown text and the per-view table.

use super::calibrate::{
    Calibration, DetectMethod, DetectionSet, Detector, HoldOut, Refiner, SubPixWindow, ViewStatus,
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
            "kept",
        ],
    );
    for (i, v) in set.views.iter().enumerate() {
        let used = cal.and_then(|c| c.used.iter().find(|u| u.view == i));
        let dropped = cal.and_then(|c| c.dropped.iter().find(|d| d.view == i));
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
            None => (String::new(), Cell::text("")),
        };
        let detail = match (&v.status, dropped, board) {
            (ViewStatus::Ok, Some(d), _) => format!(
                "dropped in round {}: {:.3} px > threshold {:.3} px (median {:.3} px)",
                d.round, d.rms_px, d.threshold_px, d.median_px
            ),
            (s, _, Some(b)) => s.detail(&b),
            (s, _, None) => s.label().to_string(),
        };
        let rms = used.map(|u| u.rms_px).or(dropped.map(|d| d.rms_px));
        t.push(vec![
            Cell::text(v.name.clone()),
            Cell::text(if dropped.is_some() {
                "dropped"
            } else {
                v.status.label()
            }),
            Cell::text(detail),
            Cell::text(det),
            hw,
            v.min_spacing_px.map_or(Cell::text(""), |s| Cell::num(s, 1)),
            rms.map_or(Cell::text(""), |r| Cell::num(r, 4)),
            Cell::text(if used.is_some() { "yes" } else { "no" }),
        ]);
    }
    t
}

fn recipe(cal: &Calibration) -> String {
    let o = &cal.options;
    let r = o.refiner.name();
    let det = match o.detector {
        Detector::Auto if o.refine_sb => format!("findChessboardCornersSB (classic findChessboardCorners where it fails), refined by {r}"),
        Detector::Auto => format!("findChessboardCornersSB (SB corners kept), classic findChessboardCorners + {r} where it fails"),
        Detector::SectorBased if o.refine_sb => format!("findChessboardCornersSB, refined by {r}"),
        Detector::SectorBased => "findChessboardCornersSB (SB corners kept)".to_string(),
        Detector::Classic => format!("findChessboardCorners + {r}"),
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
    let mut flags = vec![if f.rational {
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
            "outlier views: drop while worst > max(median + {} × 1.4826 × MAD, {} × median), at most {:.0} % of views",
            r.k,
            r.ratio_guard,
            r.max_drop_fraction * 100.0
        ),
        None => "outlier views: none dropped (rejection off)".into(),
    };
    format!(
        "- detector: {det}; {win}\n- calibrateCameraExtended: {} (OpenCV flags {})\n- {rej}\n",
        flags.join(", "),
        f.bits()
    )
}

/// The whole report as Markdown. `source` names the input folder.
pub fn report_markdown(cal: &Calibration, set: &DetectionSet, source: &str) -> String {
    let c = &cal.camera;
    let s = &cal.std_devs;
    let b = &cal.options.board;
    let mut o = String::new();
    let _ = writeln!(o, "# Camera calibration: {source}\n");
    let _ = writeln!(
        o,
        "Board {}x{} inner corners, {} mm squares; images {}×{} px; {} files, {} usable, {} kept.\n",
        b.inner_cols,
        b.inner_rows,
        b.square_mm,
        c.width_px,
        c.height_px,
        set.views.len(),
        set.usable(),
        cal.used.len()
    );
    o.push_str(&recipe(cal));
    let _ = writeln!(
        o,
        "\n## Result\n\nRMS reprojection error **{:.4} px** over {} views ({} corners).\n",
        cal.rms_px,
        cal.used.len(),
        cal.used.len() * b.corner_count()
    );
    let _ = writeln!(o, "| parameter | value | σ (OpenCV) |\n|---|---|---|");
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
    o.push_str("\nσ are OpenCV's standard deviations from the Jacobian at the optimum, scaled by the residual RMS; k₂, k₃ trade off against each other and are poorly determined individually.\n");
    let _ = writeln!(
        o,
        "\n## Views\n\n{}",
        views_table(Some(cal), set).render(Format::Markdown)
    );
    if !cal.dropped.is_empty() || cal.rejection_note.is_some() {
        o.push_str("\n## Dropped views\n\n");
        for d in &cal.dropped {
            let _ = writeln!(
                o,
                "- round {}: {} — {:.3} px > threshold {:.3} px (median {:.3} px)",
                d.round, d.name, d.rms_px, d.threshold_px, d.median_px
            );
        }
        if let Some(n) = &cal.rejection_note {
            let _ = writeln!(o, "- kept: {n}");
        }
    }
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
    o.push_str("\n## Hold-out check\n\n");
    match &cal.holdout {
        HoldOut::Done {
            halves,
            cameras,
            rms_px,
            diff,
            diff_raw,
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
                "\nProjection difference with the implied rotation fitted (as mrcal): **max {:.3} px** (at ({:.0}, {:.0})), RMS {:.3} px; rotation {:.4}°.",
                diff.max_px,
                diff.max_at_px.x,
                diff.max_at_px.y,
                diff.rms_px,
                diff.rotation_rad.norm().to_degrees()
            );
            let _ = writeln!(
                o,
                "Without the rotation fit: max {:.3} px, RMS {:.3} px.",
                diff_raw.max_px, diff_raw.rms_px
            );
            o.push_str("A large difference means the data do not pin the model down (too few or too similar views, corners missing from parts of the image).\n");
        }
        HoldOut::Skipped(why) => {
            let _ = writeln!(o, "Not done: {why}.");
        }
    }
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
    if !o.ends_with('\n') {
        o.push('\n');
    }
    o
}
