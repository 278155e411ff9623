//! `tendon-bench model ...`: evaluate the mechanics models and print/write CSV.

use super::args::{
    count_at_most, in_range, parse_values, ArmArg, LoadArgs, ModuleArgs, OutputArgs, PrefactorArg,
};
use super::ExitStatus;
use anyhow::{bail, Result};
use clap::{Args, Subcommand, ValueEnum};
use tendon_bench::mechanics::error::MAX_MODULUS_N_PER_MM2;
use tendon_bench::mechanics::expfit::fit_two_term_exponential;
use tendon_bench::mechanics::virtual_work::{VwOptions, MAX_JOINTS};
use tendon_bench::mechanics::{
    Coupling, Friction, QuasiStatic, QuasiStaticOptions, TubeMoment, VirtualWork, VwJoint, VwSolver,
};
use tendon_bench::output::{Cell, Table};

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
    output: OutputArgs,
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
    output: OutputArgs,
}

/// Most tensions one `model vw` run solves (each a Newton/LM solve of n joints).
pub const MAX_VW_TENSIONS: usize = 10_000;

/// `--mu-n-per-mm2` within (0, 1e5] N/mm².
fn check_mu(mu: f64) -> Result<f64> {
    if mu <= 0.0 {
        bail!(
            "invalid --mu-n-per-mm2 = {}: must be > 0 N/mm²",
            super::args::show(mu)
        );
    }
    in_range(
        "--mu-n-per-mm2",
        mu,
        0.0,
        MAX_MODULUS_N_PER_MM2,
        "N/mm² (above every solid's shear modulus; elastomer tubes are ≈ 0.1–10)",
    )
}

impl QsArgs {
    fn model(&self) -> Result<QuasiStatic> {
        check_mu(self.mu)?;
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

#[derive(Debug, Clone, Copy, ValueEnum)]
enum CouplingArg {
    /// Eq 3.25 as printed: joint i < n also carries M_R,i+1
    Printed,
    /// Each joint balances only its own tendon moment
    Uncoupled,
}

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
    output: OutputArgs,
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

fn check_angles(theta_deg: &[f64], max_deg: f64) -> Result<()> {
    if let Some(t) = theta_deg.iter().find(|t| !(0.0..=max_deg).contains(*t)) {
        bail!("invalid parameter theta_deg = {t}: must lie in [0, {max_deg}]°");
    }
    Ok(())
}

fn moment(a: MomentArgs) -> Result<ExitStatus> {
    let theta = parse_values("theta_deg", &a.theta_deg)?;
    check_angles(&theta, 180.0)?;
    check_mu(a.mu)?;
    let tube = TubeMoment::new(&a.module.geometry()?, a.prefactor.into())?;
    let mut t = Table::new("", &["theta_deg", "moment_n_mm", "slope_n_mm_per_rad"]);
    for th in theta {
        let m = tube.moment_checked(th.to_radians(), a.mu)?;
        let (_, dm) = tube.moment_and_slope(th.to_radians(), a.mu);
        t.push(vec![Cell::num(th, 4), Cell::num(m, 9), Cell::num(dm, 9)]);
    }
    a.output.emit(&t)?;
    Ok(ExitStatus::Success)
}

fn tension(a: TensionArgs) -> Result<ExitStatus> {
    let theta = parse_values("theta_deg", &a.theta_deg)?;
    check_angles(&theta, 180.0)?;
    let m = a.qs.model()?;
    let mut t = Table::new("", &["theta_deg", "tension_n", "status"]);
    let mut status = ExitStatus::Success;
    for th in theta {
        match m.tension_n(th.to_radians()) {
            Ok(v) => t.push(vec![Cell::num(th, 4), Cell::num(v, 9), "ok".into()]),
            Err(e) => {
                eprintln!("theta_deg = {th}: {e}");
                status = ExitStatus::Partial;
                t.push(vec![
                    Cell::num(th, 4),
                    Cell::num(f64::NAN, 0),
                    e.to_string().into(),
                ]);
            }
        }
    }
    a.qs.output.emit(&t)?;
    Ok(status)
}

fn angle(a: AngleArgs) -> Result<ExitStatus> {
    let tensions = parse_values("tension_n", &a.tension_n)?;
    let m = a.qs.model()?;
    let mut t = Table::new("", &["tension_n", "theta_deg", "status"]);
    let mut status = ExitStatus::Success;
    for tn in tensions {
        match m.bend_angle_rad(tn) {
            Ok(th) => t.push(vec![
                Cell::num(tn, 6),
                Cell::num(th.to_degrees(), 9),
                "ok".into(),
            ]),
            Err(e) => {
                eprintln!("tension_n = {tn}: {e}");
                status = ExitStatus::Partial;
                t.push(vec![
                    Cell::num(tn, 6),
                    Cell::num(f64::NAN, 0),
                    e.to_string().into(),
                ]);
            }
        }
    }
    a.qs.output.emit(&t)?;
    Ok(status)
}

fn vw(a: VwArgs) -> Result<ExitStatus> {
    if a.joints == 0 {
        bail!("invalid --joints = 0: need at least one joint");
    }
    count_at_most(
        "--joints",
        a.joints,
        MAX_JOINTS,
        "a solve costs O(n³); the bench's segments have 1–3 joints",
    )?;
    let tensions = parse_values("tension_n", &a.tension_n)?;
    if tensions.len() > MAX_VW_TENSIONS {
        bail!(
            "invalid --tension-n = {}: {} tensions; at most {MAX_VW_TENSIONS} per run",
            a.tension_n,
            tensions.len()
        );
    }
    if let Some(t) = tensions.iter().find(|t| **t < 0.0) {
        bail!("invalid parameter tension_n = {t}: must be ≥ 0");
    }
    let mus = parse_values("mu", &a.mu)?;
    for &mu in &mus {
        check_mu(mu)?;
    }
    let mus = match mus.len() {
        1 => vec![mus[0]; a.joints],
        n if n == a.joints => mus,
        n => bail!(
            "--mu-n-per-mm2 has {n} values for {} joints: give one, or one per joint",
            a.joints
        ),
    };
    let geometry = a.module.geometry()?;
    let joints = mus.iter().map(|&mu| VwJoint { geometry, mu }).collect();
    let defaults = Friction::default();
    let friction = Friction {
        mu_f: a.mu_f,
        tendon_normal_load_n: a
            .tendon_normal_load_n
            .unwrap_or(defaults.tendon_normal_load_n),
        mu_r: a.mu_r,
        joint_friction_radius_mm: a
            .joint_friction_radius_mm
            .unwrap_or(defaults.joint_friction_radius_mm),
    };
    friction.check_physical()?;
    let options = VwOptions {
        prefactor: a.prefactor.into(),
        arm: a.arm.into(),
        coupling: match a.coupling {
            CouplingArg::Printed => Coupling::Printed,
            CouplingArg::Uncoupled => Coupling::Uncoupled,
        },
    };
    let model = VirtualWork::new(joints, a.loads.loads()?, friction, options)?;
    let mut header = vec!["tension_n".to_string()];
    header.extend((1..=a.joints).map(|i| format!("theta{i}_deg")));
    header.extend(
        [
            "total_deg",
            "converged",
            "iterations",
            "residual_n_mm",
            "termination",
            "held_by_friction",
            "tension_floored",
            "notes",
        ]
        .map(String::from),
    );
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut t = Table::new("", &hdr);
    let mut status = ExitStatus::Success;
    for (tn, s) in tensions
        .iter()
        .zip(VwSolver::default().sweep(&model, &tensions))
    {
        let mut row = vec![Cell::num(*tn, 6)];
        row.extend(s.theta_rad.iter().map(|th| Cell::num(th.to_degrees(), 6)));
        row.push(Cell::num(s.theta_rad.iter().sum::<f64>().to_degrees(), 6));
        row.push(s.report.converged.to_string().into());
        row.push(s.report.iterations.to_string().into());
        row.push(Cell::num(s.report.residual_norm_n_mm, 3));
        row.push(s.report.termination.clone().into());
        let joints = |v: Vec<usize>| {
            v.iter()
                .map(|j| j.to_string())
                .collect::<Vec<_>>()
                .join(";")
        };
        row.push(joints(s.held_by_friction()).into());
        row.push(joints(s.tension_floored()).into());
        let notes = s.notes(*tn);
        for n in &notes {
            eprintln!("tension_n = {tn}: {n}");
        }
        row.push(notes.join("; ").into());
        if !s.report.converged {
            eprintln!("tension_n = {tn}: not converged: {}", s.report.termination);
            status = ExitStatus::Partial;
        }
        t.push(row);
    }
    a.output.emit(&t)?;
    Ok(status)
}

fn expfit(a: ExpfitArgs) -> Result<ExitStatus> {
    let theta = parse_values("theta_deg", &a.theta_deg)?;
    let m = a.qs.model()?;
    check_angles(&theta, m.max_angle_rad().to_degrees())?;
    let th: Vec<f64> = theta.iter().map(|d| d.to_radians()).collect();
    let tn: Vec<f64> = th
        .iter()
        .map(|&x| m.tension_n(x))
        .collect::<Result<_, _>>()?;
    let f = fit_two_term_exponential(&th, &tn)?;
    let mut t = Table::new(
        "",
        &[
            "a_n",
            "b_per_rad",
            "c_n",
            "d_per_rad",
            "r_squared",
            "rmse_n",
            "theta_unit",
            "converged",
        ],
    );
    t.push(vec![
        Cell::num(f.a, 6),
        Cell::num(f.b, 6),
        Cell::num(f.c, 6),
        Cell::num(f.d, 6),
        Cell::num(f.r_squared, 9),
        Cell::num(f.rmse_n, 6),
        "rad".into(),
        f.converged.to_string().into(),
    ]);
    a.qs.output.emit(&t)?;
    Ok(if f.converged {
        ExitStatus::Success
    } else {
        ExitStatus::Partial
    })
}
