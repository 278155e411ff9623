//! `tendon-bench model ...`: evaluate the mechanics models and print/write CSV.

use super::args::{
    parse_values, value_enum, ArmArg, CsvTableOut, LoadArgs, ModuleArgs, PrefactorArg,
};
use super::ExitStatus;
use anyhow::Result;
use clap::{Args, Subcommand};
use tendon_bench::mechanics::report::{self, checks, ModelTable};
use tendon_bench::mechanics::virtual_work::VwOptions;
use tendon_bench::mechanics::{
    Coupling, Friction, QuasiStatic, QuasiStaticOptions, TubeMoment, VirtualWork, VwJoint,
};

#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Tube reaction moment M_R(θ) (Eqs 3.19–3.21).
    Moment(MomentArgs),
    /// Quasi-static tension T(θ) for given bend angles (Eqs 3.22–3.23).
    Tension(TensionArgs),
    /// Quasi-static bend angle θ(T) for given tensions (inverse of Eqs 3.22–3.23).
    Angle(AngleArgs),
    /// Virtual-work n-module joint angles for given tensions (Eqs 3.24–3.28).
    Vw(VwArgs),
    /// Two-term exponential fit T = a·e^{bθ} + c·e^{dθ} of the quasi-static curve (Table 3.5).
    Expfit(ExpfitArgs),
}

#[derive(Debug, Args)]
pub struct MomentArgs {
    /// Bend angles (°): list a,b,c, range start:stop:step, or start:stop@n.
    #[arg(long, default_value = "0:180:10", allow_hyphen_values = true)]
    theta_deg: String,
    /// Tube shear modulus μ (N/mm²), in (0, 1e5].
    #[arg(value_parser = super::args::finite_f64, long = "mu-n-per-mm2", alias = "mu", default_value_t = 0.91, allow_negative_numbers = true)]
    mu: f64,
    /// Reading of the moment's prefactor.
    #[arg(long, value_enum, default_value = "joint-length")]
    prefactor: PrefactorArg,
    #[command(flatten)]
    module: ModuleArgs,
    #[command(flatten)]
    output: CsvTableOut,
}

#[derive(Debug, Args)]
pub struct QsArgs {
    /// Tube shear modulus μ (N/mm²), in (0, 1e5].
    #[arg(value_parser = super::args::finite_f64, long = "mu-n-per-mm2", alias = "mu", default_value_t = 0.91, allow_negative_numbers = true)]
    mu: f64,
    /// Reading of the moment's prefactor.
    #[arg(long, value_enum, default_value = "joint-length")]
    prefactor: PrefactorArg,
    /// Tendon moment arm.
    #[arg(long, value_enum, default_value = "full-angle")]
    arm: ArmArg,
    #[command(flatten)]
    module: ModuleArgs,
    #[command(flatten)]
    loads: LoadArgs,
    #[command(flatten)]
    output: CsvTableOut,
}

impl QsArgs {
    fn model(&self) -> Result<QuasiStatic> {
        checks::mu(self.mu)?;
        let opts = QuasiStaticOptions {
            prefactor: self.prefactor.into(),
            arm: self.arm.into(),
        };
        Ok(QuasiStatic::new(
            self.module.geometry()?,
            self.mu,
            self.loads.loads()?,
            opts,
        )?)
    }
}

#[derive(Debug, Args)]
pub struct TensionArgs {
    /// Bend angles (°).
    #[arg(long, default_value = "0:35:5", allow_hyphen_values = true)]
    theta_deg: String,
    #[command(flatten)]
    qs: QsArgs,
}

#[derive(Debug, Args)]
pub struct AngleArgs {
    /// Tendon tensions (N).
    #[arg(long, default_value = "2.98:5.92:0.49", allow_hyphen_values = true)]
    tension_n: String,
    #[command(flatten)]
    qs: QsArgs,
}

value_enum!(CouplingArg => Coupling {
    /// Eq 3.25 as printed: joint i < n also carries M_R,i+1
    Printed => Printed,
    /// Each joint balances only its own tendon moment
    Uncoupled => Uncoupled,
});

#[derive(Debug, Args)]
pub struct VwArgs {
    /// Number of joints n (1–20).
    #[arg(long, default_value_t = 1)]
    joints: usize,
    /// Tendon tensions (N); at most 10000 per run.
    #[arg(long, default_value = "0.1:15@10", allow_hyphen_values = true)]
    tension_n: String,
    /// Tube shear modulus μ (N/mm²): one value for all joints or one per joint, base first.
    #[arg(
        long = "mu-n-per-mm2",
        alias = "mu",
        default_value = "0.91",
        allow_hyphen_values = true
    )]
    mu: String,
    /// Tendon–channel friction coefficient μ_f (Eq 3.26).
    #[arg(value_parser = super::args::finite_f64, long, default_value_t = 0.0, allow_negative_numbers = true)]
    mu_f: f64,
    /// Tendon normal load in one channel N = W_T·L_T (N); default 0.58 mm nylon over 8 mm.
    #[arg(value_parser = super::args::finite_f64, long, allow_negative_numbers = true)]
    tendon_normal_load_n: Option<f64>,
    /// Joint friction coefficient μ_R (Eq 3.27).
    #[arg(value_parser = super::args::finite_f64, long, default_value_t = 0.0, allow_negative_numbers = true)]
    mu_r: f64,
    /// Radius r_f where the joint friction acts (mm); default the 1.07 mm snap pin's radius.
    #[arg(value_parser = super::args::finite_f64, long, allow_negative_numbers = true)]
    joint_friction_radius_mm: Option<f64>,
    /// Coupling of the joint equations.
    #[arg(long, value_enum, default_value = "printed")]
    coupling: CouplingArg,
    /// Reading of the moment's prefactor.
    #[arg(long, value_enum, default_value = "joint-length")]
    prefactor: PrefactorArg,
    /// Tendon moment arm.
    #[arg(long, value_enum, default_value = "half-angle")]
    arm: ArmArg,
    #[command(flatten)]
    module: ModuleArgs,
    #[command(flatten)]
    loads: LoadArgs,
    #[command(flatten)]
    output: CsvTableOut,
}

#[derive(Debug, Args)]
pub struct ExpfitArgs {
    /// Bend angles (°) at which the quasi-static curve is sampled (Table 3.5: 5° steps).
    #[arg(long, default_value = "0:35:5", allow_hyphen_values = true)]
    theta_deg: String,
    #[command(flatten)]
    qs: QsArgs,
}

pub fn run(cmd: ModelCommand) -> Result<ExitStatus> {
    match cmd {
        ModelCommand::Moment(a) => moment(a),
        ModelCommand::Tension(a) => tension(a),
        ModelCommand::Angle(a) => angle(a),
        ModelCommand::Vw(a) => vw(a),
        ModelCommand::Expfit(a) => expfit(a),
    }
}

/// Prints a model table's messages on stderr and the table; partial when a row failed.
fn emit(output: &CsvTableOut, r: &ModelTable) -> Result<ExitStatus> {
    for m in &r.messages {
        eprintln!("{m}");
    }
    output.emit(&r.table)?;
    Ok(ExitStatus::partial_if(r.partial))
}

fn moment(a: MomentArgs) -> Result<ExitStatus> {
    let theta = checks::angle_list("theta_deg", &a.theta_deg, 180.0)?;
    checks::mu(a.mu)?;
    let tube = TubeMoment::new(&a.module.geometry()?, a.prefactor.into())?;
    a.output.emit(&report::moment_table(&tube, &theta, a.mu)?)?;
    Ok(ExitStatus::Success)
}

fn tension(a: TensionArgs) -> Result<ExitStatus> {
    let theta = checks::angle_list("theta_deg", &a.theta_deg, 180.0)?;
    let m = a.qs.model()?;
    emit(&a.qs.output, &report::tension_table(&m, &theta))
}

fn angle(a: AngleArgs) -> Result<ExitStatus> {
    let tensions = parse_values("tension_n", &a.tension_n)?;
    let m = a.qs.model()?;
    emit(&a.qs.output, &report::angle_table(&m, &tensions))
}

fn vw(a: VwArgs) -> Result<ExitStatus> {
    let (tensions, mus) = checks::vw(a.joints, &a.tension_n, &a.mu)?;
    let geometry = a.module.geometry()?;
    let joints = mus.iter().map(|&mu| VwJoint { geometry, mu }).collect();
    let (load_n, radius_mm) = (a.tendon_normal_load_n, a.joint_friction_radius_mm);
    let friction = Friction::from_flags(a.mu_f, load_n, a.mu_r, radius_mm)?;
    let options = VwOptions {
        prefactor: a.prefactor.into(),
        arm: a.arm.into(),
        coupling: a.coupling.into(),
    };
    let model = VirtualWork::new(joints, a.loads.loads()?, friction, options)?;
    emit(&a.output, &report::vw_table(&model, a.joints, &tensions))
}

fn expfit(a: ExpfitArgs) -> Result<ExitStatus> {
    let theta = parse_values("theta_deg", &a.theta_deg)?;
    let f = report::expfit(&a.qs.model()?, &theta)?;
    a.qs.output.emit(&report::expfit_table(&f))?;
    Ok(ExitStatus::partial_if(!f.converged))
}
