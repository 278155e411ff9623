//! `tendon-bench pose-error`: pose error from manufacturing and joint tolerances (Eqs 3.2–3.5),
//! Table 3.2 and the combined e_pose by default.

use super::args::parse_values;
use super::kinematics::{DescriptionArgs, TableOut};
use super::ExitStatus;
use anyhow::{bail, Result};
use clap::Args;
use tendon_bench::kinematics::report::pose_error_table;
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
    let q_display = match &a.q {
        Some(q) => parse_values("q", q)?,
        None => vec![0.0; robot.dof()],
    };
    let bundled = a.desc.is_bundled();
    let r = pose_error_table(&robot, &q_display, [d[0], d[1], d[2]], bundled)?;
    super::kinematics::emit(&a.out, &r)?;
    Ok(ExitStatus::Success)
}
