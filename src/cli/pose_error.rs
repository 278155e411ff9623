//! `tendon-bench pose-error`: pose error from manufacturing and joint tolerances (Eqs 3.2–3.5),
//! Table 3.2 and the combined e_pose by default.

use super::args::parse_values;
use super::kinematics::{DescriptionArgs, TableOut};
use super::ExitStatus;
use anyhow::{bail, Result};
use clap::Args;
use tendon_bench::kinematics::pose_error::{
    combined_tolerances, pose_error, table_3_2, PAPER_COMBINED_ORIENTATION_DEG,
    PAPER_COMBINED_POSITION_MM, TABLE_3_2_DELTAS_MM,
};
use tendon_bench::output::{Cell, Table};

/// Agreement required to call a 3-decimal table entry reproduced (half its last digit).
const THREE_DECIMALS: f64 = 0.0005;
/// Largest vertebra variation accepted by `--deltas-mm` (mm): twice the 5 mm vertebra length.
const MAX_DELTA_MM: f64 = 10.0;

#[derive(Debug, Args)]
pub struct PoseErrorArgs {
    /// Joint values D_p,θ_R1,θ_P,θ_Y,θ_R2,θ (mm, deg); Table 3.2 is at 0.
    #[arg(long, allow_hyphen_values = true)]
    q: Option<String>,
    /// Vertebra variations |ΔL_v|,|Δl_J1|,|Δl_J2| (mm); Section 3.1.2's 0.277,0.074,0.123.
    #[arg(long, default_value = "0.277,0.074,0.123")]
    deltas_mm: String,
    #[command(flatten)]
    desc: DescriptionArgs,
    #[command(flatten)]
    out: TableOut,
}

fn status(paper: f64, ours: f64) -> &'static str {
    if (paper - ours).abs() <= THREE_DECIMALS {
        "reproduced"
    } else {
        "differs"
    }
}

pub fn run(a: PoseErrorArgs) -> Result<ExitStatus> {
    let robot = a.desc.robot()?;
    let d = parse_values("deltas_mm", &a.deltas_mm)?;
    if d.len() != 3 || d.iter().any(|v| !v.is_finite()) {
        bail!(
            "invalid parameter deltas_mm = {}: expected three finite values ΔL_v,Δl_J1,Δl_J2 in mm",
            a.deltas_mm
        );
    }
    for (flag_part, v) in ["ΔL_v", "Δl_J1", "Δl_J2"].iter().zip(&d) {
        if v.abs() > MAX_DELTA_MM {
            bail!(
                "invalid --deltas-mm = {}: {flag_part} = {} mm; each variation must lie in \
                 [-{MAX_DELTA_MM}, {MAX_DELTA_MM}] mm (twice the 5 mm vertebra length)",
                a.deltas_mm,
                super::args::show(*v)
            );
        }
    }
    let deltas = [d[0], d[1], d[2]];
    let q_display = match &a.q {
        Some(q) => parse_values("q", q)?,
        None => vec![0.0; robot.dof()],
    };
    let q = robot.q_from_display(&q_display)?;
    let at_zero = q.iter().all(|v| *v == 0.0);
    let paper_applies = at_zero && deltas == TABLE_3_2_DELTAS_MM && a.desc_is_bundled();
    let mut t = Table::new(
        format!(
            "Pose error from tolerances (Eqs 3.2-3.5) at q = [{}]",
            q_display
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        &[
            "uncertainty",
            "position_error_mm",
            "paper_position_mm",
            "orientation_error_deg",
            "orientation_error_zyz_deg",
            "paper_orientation_deg",
            "status",
        ],
    );
    let zyz = |v: Option<f64>| v.map_or(Cell::text("singular"), |x| Cell::num(x, 4));
    for r in table_3_2(&robot, &q, deltas)? {
        let st = if paper_applies {
            if status(r.paper_position_mm, r.error.position_error_mm) == "reproduced"
                && status(r.paper_orientation_deg, r.error.orientation_error_deg) == "reproduced"
            {
                "reproduced"
            } else {
                "differs"
            }
        } else {
            ""
        };
        t.push(vec![
            r.label.into(),
            Cell::num(r.error.position_error_mm, 4),
            if paper_applies {
                Cell::num(r.paper_position_mm, 3)
            } else {
                Cell::text("")
            },
            Cell::num(r.error.orientation_error_deg, 4),
            zyz(r.error.orientation_error_zyz_deg),
            if paper_applies {
                Cell::num(r.paper_orientation_deg, 3)
            } else {
                Cell::text("")
            },
            st.into(),
        ]);
    }
    let c = pose_error(&robot, &q, &combined_tolerances(&robot, deltas))?;
    t.push(vec![
        "all (vertebrae, 0.002° joints, 0.0762 mm D_p)".into(),
        Cell::num(c.position_error_mm, 4),
        if paper_applies {
            Cell::num(PAPER_COMBINED_POSITION_MM, 3)
        } else {
            Cell::text("")
        },
        Cell::num(c.orientation_error_deg, 4),
        zyz(c.orientation_error_zyz_deg),
        if paper_applies {
            Cell::num(PAPER_COMBINED_ORIENTATION_DEG, 3)
        } else {
            Cell::text("")
        },
        if paper_applies {
            match (
                status(PAPER_COMBINED_POSITION_MM, c.position_error_mm),
                status(PAPER_COMBINED_ORIENTATION_DEG, c.orientation_error_deg),
            ) {
                ("reproduced", "reproduced") => "reproduced",
                ("reproduced", _) => "position reproduced; orientation differs",
                _ => "differs",
            }
        } else {
            ""
        }
        .into(),
    ]);
    let mut notes = vec![
        "all tolerances are applied with the same sign (Table 3.2 lists |Δν|); at q = 0 the continuum is straight and each vertebra dimension moves the tip by n·Δν along it (n = 5 links of L2 = L_v + l_J1 + l_J2)".to_string(),
        "orientation_error_deg is the angle of the first-order rotation; orientation_error_zyz_deg is Eq 3.5 literally, the norm of the Z-Y-Z Euler difference".to_string(),
    ];
    if paper_applies {
        notes.push(format!(
            "combined: the prismatic tolerance 0.0762 mm adds collinearly to 2.370 mm; the five 0.002° joint tolerances give {:.4}°, the dissertation prints 0.008°",
            c.orientation_error_deg
        ));
    }
    a.out.emit(&t, &notes)?;
    Ok(ExitStatus::Success)
}

impl PoseErrorArgs {
    fn desc_is_bundled(&self) -> bool {
        self.desc.is_bundled()
    }
}
