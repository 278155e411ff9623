//! `tendon-bench pose-error`: pose error from manufacturing and joint tolerances (Eqs 3.2–3.5),
//! Table 3.2 and the combined e_pose by default.

use super::args::TableOut;
use super::kinematics::DescriptionArgs;
use super::ExitStatus;
use anyhow::Result;
use clap::Args;
use tendon_bench::kinematics::report::{pose_error_deltas, pose_error_joints, pose_error_table};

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
    let d = pose_error_deltas(&a.deltas_mm)?;
    let q_display = pose_error_joints(&robot, a.q.as_deref())?;
    let bundled = a.desc.is_bundled();
    let r = pose_error_table(&robot, &q_display, d, bundled)?;
    super::kinematics::emit(&a.out, &r)?;
    Ok(ExitStatus::Success)
}
