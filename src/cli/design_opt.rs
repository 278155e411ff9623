//! `tendon-bench design-opt`: the geometric design optimisation of Section 2.5 (Eqs 2.1–2.6),
//! compared with Table 2.8.

use super::args::TableOut;
use super::args::{value_enum, ArmArg, PrefactorArg};
use super::ExitStatus;
use anyhow::Result;
use clap::Args;
use tendon_bench::design::report::{design_inputs, design_table, BoundsChoice};
use tendon_bench::mechanics::QuasiStaticOptions;

value_enum!(BoundsArg => BoundsChoice {
    /// X_L as printed (l1, l2 ≥ 2.5 mm)
    Printed => Printed,
    /// l1, l2 ≥ L_min = 1.5 mm (Eq 2.6), as the printed optimum l1 = 1.55 implies
    Relaxed => Relaxed,
    /// both
    Both => Both,
});

#[derive(Debug, Args)]
pub struct DesignOptArgs {
    /// Tube shear moduli μ (N/mm²); Table 2.8 uses 0.22 and 2.
    #[arg(long = "mu-n-per-mm2", alias = "mu", default_value = "0.22,2")]
    mu: String,
    /// Bend angle to hold (deg); Table 2.8 uses 90.
    #[arg(long, default_value_t = 90.0)]
    theta_deg: f64,
    /// Lower bounds on l1, l2.
    #[arg(long, value_enum, default_value = "both")]
    bounds: BoundsArg,
    /// Reading of the tube moment's prefactor (quasi-static model).
    #[arg(long, value_enum, default_value = "joint-length")]
    prefactor: PrefactorArg,
    /// Tendon moment arm (quasi-static model).
    #[arg(long, value_enum, default_value = "full-angle")]
    arm: ArmArg,
    #[command(flatten)]
    out: TableOut,
}

pub fn run(a: DesignOptArgs) -> Result<ExitStatus> {
    let mus = design_inputs(&a.mu, a.theta_deg)?;
    let sets = BoundsChoice::from(a.bounds).sets();
    let options = QuasiStaticOptions {
        prefactor: a.prefactor.into(),
        arm: a.arm.into(),
    };
    let r = design_table(&mus, a.theta_deg, &sets, options)?;
    for f in &r.failures {
        eprintln!("{f}");
    }
    a.out.emit(&r.table, &r.notes)?;
    Ok(ExitStatus::partial_if(!r.failures.is_empty()))
}
