//! Identification of the virtual-work model's unknown parameters from the multi-joint tables:
//! tube moduli (shared, per joint length, per table, or per joint), the friction coefficients
//! μ_f (Eq 3.26) and μ_R (Eq 3.27) with the model's physical loads, or a free tension loss per
//! channel ΔT.
//!
//! Levenberg–Marquardt (`levenberg-marquardt` crate) minimises the squared angle errors (°) over
//! every table, tension and joint against the case means. Bounds by reparametrisation: μ = e^q
//! (> 0), ΔT, μ_f, μ_R = q² (≥ 0). Where a trial step cannot be solved (e.g. friction beyond
//! what the tendon can overcome) a large penalty residual makes LM reject the step. The Jacobian is analytic through the implicit-function theorem,
//! dθ/dp = −(∂r/∂θ)⁻¹ ∂r/∂p, from [`VirtualWork::parameter_jacobian`]. Confidence intervals come
//! from the Jacobian (s²(JᵀJ)⁻¹ in q, mapped through the reparametrisation, Student t) and from a
//! **residual bootstrap** (seeded, percentile intervals): the fitted angles plus residual vectors
//! of whole tension rows (all joints of one row together, so their correlation is kept) drawn
//! with replacement from the same table, inflated by √(m/(m − k)) for the fitted parameters,
//! then refitted. The residuals are the case means' deviations from the fitted model, so the
//! interval covers the model's misfit as well as the case-to-case scatter; resampling the two
//! loading cases of each tension would see only the scatter (e.g. a tension-loss interval
//! [0, 0] beside a Jacobian interval [0, 1.06] N). Non-convergence is reported, never a panic.

use super::multi::{model_for, ChainParams};
use crate::mechanics::{Coupling, Friction, VirtualWork};
use crate::modulus::data::MultiJointTable;
use crate::modulus::surface::t_quantile;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

/// Which moduli a variant identifies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum MuGroup {
    /// Not identified: every joint has this μ.
    Fixed(f64),
    /// One μ for every joint of every table.
    Shared,
    /// One μ per joint length.
    PerLength,
    /// One μ per table (configuration).
    PerTable,
    /// One μ per joint of every table.
    PerJoint,
}

/// A model variant to identify.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Variant {
    /// Label in reports (e.g. `printed, shared μ`).
    pub name: String,
    /// How the joint equations are coupled (Eq 3.25/3.28 as printed, or uncoupled).
    pub coupling: Coupling,
    /// Which tube moduli μ (N/mm²) are identified, or the fixed μ.
    pub mu: MuGroup,
    /// Identify the tension lost per channel, ΔT = μ_f·N ≥ 0 (Eq 3.26), reported also as μ_f
    /// for the model's default tendon load N = W_T·L_T.
    pub tension_loss: bool,
    /// Also identify the joint friction μ_R ≥ 0 (Eq 3.27) with the model's vertebra weight W and
    /// snap-pin radius r_f.
    pub friction: bool,
}

/// The variants compared by `validate`.
pub fn standard_variants() -> Vec<Variant> {
    let v = |name: &str, coupling, mu, tension_loss, friction| Variant {
        name: name.into(),
        coupling,
        mu,
        tension_loss,
        friction,
    };
    use Coupling::{Printed, Uncoupled};
    vec![
        v(
            "printed, μ = 0.91 (as stated)",
            Printed,
            MuGroup::Fixed(0.91),
            false,
            false,
        ),
        v("printed, shared μ", Printed, MuGroup::Shared, false, false),
        v(
            "printed, shared μ + friction μ_f, μ_R",
            Printed,
            MuGroup::Shared,
            true,
            true,
        ),
        v(
            "printed, shared μ + tension loss",
            Printed,
            MuGroup::Shared,
            true,
            false,
        ),
        v(
            "printed, μ per length",
            Printed,
            MuGroup::PerLength,
            false,
            false,
        ),
        v(
            "printed, μ per table",
            Printed,
            MuGroup::PerTable,
            false,
            false,
        ),
        v(
            "uncoupled, shared μ",
            Uncoupled,
            MuGroup::Shared,
            false,
            false,
        ),
        v(
            "uncoupled, shared μ + friction μ_f, μ_R",
            Uncoupled,
            MuGroup::Shared,
            true,
            true,
        ),
        v(
            "uncoupled, shared μ + tension loss",
            Uncoupled,
            MuGroup::Shared,
            true,
            false,
        ),
        v(
            "uncoupled, μ per length + tension loss",
            Uncoupled,
            MuGroup::PerLength,
            true,
            false,
        ),
        v(
            "uncoupled, μ per table + tension loss",
            Uncoupled,
            MuGroup::PerTable,
            true,
            false,
        ),
        v(
            "uncoupled, μ per joint + tension loss",
            Uncoupled,
            MuGroup::PerJoint,
            true,
            false,
        ),
    ]
}

/// One identified parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimate {
    /// What the parameter is (e.g. `μ (all joints)`, `joint friction μ_R`).
    pub name: String,
    /// Its unit: `N/mm²` for a modulus, `N` for the tension loss ΔT, `1` for a coefficient.
    pub unit: String,
    /// The identified value, in `unit`.
    pub value: f64,
    /// Standard error from the Jacobian, in `unit` (NaN or ∞ when it cannot be given).
    pub std_error: f64,
    /// 95 % interval from the Jacobian.
    pub ci_low: f64,
    /// Upper end of the 95 % Jacobian interval.
    pub ci_high: f64,
    /// 95 % percentile interval of the residual bootstrap ([`BOOTSTRAP_METHOD`]), when one was
    /// run.
    pub boot_low: Option<f64>,
    /// Upper end of the 95 % bootstrap percentile interval, when one was run.
    pub boot_high: Option<f64>,
}

/// The name of the tension-loss parameter in [`Identified::estimates`].
pub const TENSION_LOSS_NAME: &str = "tension loss per channel ΔT = μ_f·N";

/// The identification result of one variant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identified {
    /// The variant identified.
    pub variant: Variant,
    /// Number k of parameters identified (a non-identifiable μ_R counted).
    pub parameters: usize,
    /// Number m of fitted angles: every table's tensions × joints (case means).
    pub observations: usize,
    /// Sum of squared angle residuals (°²).
    pub sse_deg2: f64,
    /// RMS angle residual √(SSE/m) (°).
    pub rms_deg: f64,
    /// Largest absolute angle residual (°).
    pub max_abs_deg: f64,
    /// (table name, RMS angle residual (°)) per table, in table order.
    pub per_table_rms_deg: Vec<(String, f64)>,
    /// Akaike information criterion m·ln(SSE/m) + 2k; NaN when k ≥ m (nothing identified).
    pub aic: f64,
    /// Bayesian information criterion m·ln(SSE/m) + k·ln m; NaN when k ≥ m.
    pub bic: f64,
    /// One per parameter, plus ΔT restated as μ_f when the tension loss is identified.
    pub estimates: Vec<Estimate>,
    /// Levenberg–Marquardt ended successfully and the model solved at the optimum.
    pub converged: bool,
    /// How the fit ended (LM's termination reason, or why it could not start).
    pub termination: String,
    /// Number of model evaluations the fit used.
    pub evaluations: usize,
    /// Bootstrap resamples whose fit failed to converge.
    pub bootstrap_failures: usize,
    #[serde(skip)]
    q: Vec<f64>,
}

impl Identified {
    /// Chain parameters of table `t` at the optimum.
    pub fn chain(&self, tables: &[MultiJointTable], t: usize) -> ChainParams {
        Layout::new(&self.variant, tables).chain(&self.variant, &self.q, t, tables)
    }
}

struct Layout {
    mu_index: Vec<Vec<Option<usize>>>,
    names: Vec<String>,
    loss: Option<usize>,
    mu_r: Option<usize>,
}

impl Layout {
    fn new(v: &Variant, tables: &[MultiJointTable]) -> Layout {
        let mut names = Vec::new();
        let mut lengths: Vec<f64> = tables.iter().map(|t| t.length_mm).collect();
        lengths.sort_by(f64::total_cmp);
        lengths.dedup();
        let mut mu_index = Vec::new();
        match v.mu {
            MuGroup::Fixed(_) => mu_index = tables.iter().map(|t| vec![None; t.joints]).collect(),
            MuGroup::Shared => {
                names.push("μ (all joints)".to_string());
                mu_index = tables.iter().map(|t| vec![Some(0); t.joints]).collect();
            }
            MuGroup::PerLength => {
                names.extend(lengths.iter().map(|l| format!("μ ({l} mm joints)")));
                for t in tables {
                    let i = lengths.iter().position(|l| *l == t.length_mm).unwrap_or(0);
                    mu_index.push(vec![Some(i); t.joints]);
                }
            }
            MuGroup::PerTable => {
                for (i, t) in tables.iter().enumerate() {
                    names.push(format!("μ ({})", t.name));
                    mu_index.push(vec![Some(i); t.joints]);
                }
            }
            MuGroup::PerJoint => {
                for t in tables {
                    let mut row = Vec::new();
                    for j in 0..t.joints {
                        row.push(Some(names.len()));
                        names.push(format!("μ ({} joint {})", t.name, j + 1));
                    }
                    mu_index.push(row);
                }
            }
        }
        let mut push = |on: bool, name: &str| {
            on.then(|| {
                names.push(name.to_string());
                names.len() - 1
            })
        };
        let loss = push(v.tension_loss, TENSION_LOSS_NAME);
        let mu_r = push(v.friction, "joint friction μ_R");
        Layout {
            mu_index,
            names,
            loss,
            mu_r,
        }
    }

    fn unit(&self, i: usize) -> &'static str {
        if self.is_mu(i) {
            "N/mm²"
        } else if Some(i) == self.loss {
            "N"
        } else {
            "1"
        }
    }

    fn k(&self) -> usize {
        self.names.len()
    }

    fn is_mu(&self, i: usize) -> bool {
        Some(i) != self.loss && Some(i) != self.mu_r
    }

    fn natural(&self, q: &[f64], i: usize) -> f64 {
        to_natural(self.kind(i), q[i])
    }

    fn kind(&self, i: usize) -> Kind {
        if self.is_mu(i) {
            Kind::Modulus
        } else if Some(i) == self.mu_r {
            Kind::JointFriction
        } else {
            Kind::NonNegative
        }
    }

    fn chain(&self, v: &Variant, q: &[f64], t: usize, tables: &[MultiJointTable]) -> ChainParams {
        let mu_per_joint = (0..tables[t].joints)
            .map(|j| match (self.mu_index[t][j], v.mu) {
                (Some(i), _) => q[i].exp(),
                (None, MuGroup::Fixed(m)) => m,
                (None, _) => f64::NAN,
            })
            .collect();
        let sq = |i: Option<usize>| i.map(|i| q[i] * q[i]);
        let defaults = Friction::default();
        let loss = sq(self.loss).unwrap_or(0.0);
        let friction = Friction {
            mu_f: loss / defaults.tendon_normal_load_n,
            mu_r: self
                .mu_r
                .map(|i| to_natural(Kind::JointFriction, q[i]))
                .unwrap_or(0.0),
            ..defaults
        };
        ChainParams {
            mu_per_joint,
            friction,
            coupling: v.coupling,
        }
    }
}

/// How an unconstrained LM parameter q maps to a physical one.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// μ = e^q > 0.
    Modulus,
    /// x = q² ≥ 0 (ΔT, μ_f).
    NonNegative,
    /// μ_R with sin(atan μ_R) = sin²q ∈ [0, 1): bounded, so a friction the data cannot see does
    /// not drift to infinity.
    JointFriction,
}

/// Largest sin(atan μ_R) used (μ_R ≈ 7·10⁵), keeping μ_R finite.
const MAX_SIN_ALPHA: f64 = 1.0 - 1e-12;

fn to_natural(kind: Kind, q: f64) -> f64 {
    match kind {
        Kind::Modulus => q.exp(),
        Kind::NonNegative => q * q,
        Kind::JointFriction => {
            let s = q.sin().powi(2).min(MAX_SIN_ALPHA);
            s / (1.0 - s * s).sqrt()
        }
    }
}

/// Case means per table, row and joint (°).
fn means(tables: &[MultiJointTable]) -> Vec<Vec<Vec<f64>>> {
    tables
        .iter()
        .map(|t| t.rows.iter().map(|r| r.mean_deg()).collect())
        .collect()
}

struct Problem<'a> {
    tables: &'a [MultiJointTable],
    observed: &'a [Vec<Vec<f64>>],
    variant: &'a Variant,
    layout: &'a Layout,
    q: DVector<f64>,
    residuals: Option<DVector<f64>>,
    jacobian: Option<DMatrix<f64>>,
    /// Jacobian with respect to ΔT itself (other columns as in `jacobian`).
    jacobian_natural: Option<DMatrix<f64>>,
    /// The last evaluation could not solve the model.
    failed: bool,
    /// One model per table, rebuilt only in its parameters between evaluations.
    models: Vec<VirtualWork>,
    /// Angles of each table row at the last evaluation (warm starts).
    last_theta: Vec<Vec<Option<Vec<f64>>>>,
}

/// Residual (°) returned where the model cannot be solved, so Levenberg–Marquardt rejects the
/// trial step instead of stopping.
const PENALTY_DEG: f64 = 1e3;

impl Problem<'_> {
    fn fail(&mut self, m: usize, k: usize) {
        self.residuals = Some(DVector::from_element(m, PENALTY_DEG));
        self.jacobian = Some(DMatrix::zeros(m, k));
        self.jacobian_natural = Some(DMatrix::zeros(m, k));
        self.failed = true;
    }

    fn m(&self) -> usize {
        self.observed
            .iter()
            .map(|t| t.iter().map(Vec::len).sum::<usize>())
            .sum()
    }

    fn evaluate(&mut self) {
        let k = self.layout.k();
        let m = self.m();
        let mut r = DVector::zeros(m);
        let mut jac = DMatrix::zeros(m, k);
        let mut jac_nat = DMatrix::zeros(m, k);
        let mut o = 0;
        let q = self.q.as_slice().to_vec();
        let deg = 180.0 / std::f64::consts::PI;
        self.failed = false;
        for (t, table) in self.tables.iter().enumerate() {
            let params = self.layout.chain(self.variant, &q, t, self.tables);
            if self.models.len() <= t {
                match model_for(table, &params) {
                    Ok(model) => self.models.push(model),
                    Err(_) => {
                        self.fail(m, k);
                        return;
                    }
                }
            }
            let model = &mut self.models[t];
            if model
                .set_moduli(&params.mu_per_joint)
                .and_then(|_| model.set_friction(params.friction))
                .is_err()
            {
                self.fail(m, k);
                return;
            }
            let model = &self.models[t];
            for (ri, (row, obs)) in table.rows.iter().zip(&self.observed[t]).enumerate() {
                // Warm start: this row's angles at the previous parameters, else the previous row.
                let warm = self.last_theta[t][ri].clone().or_else(|| {
                    ri.checked_sub(1)
                        .and_then(|p| self.last_theta[t][p].clone())
                });
                // Gravity is neglected here, so the system is triangular and back-substitution
                // solves it exactly (each joint's Newton to |rᵢ| ≤ 1e-9 N·mm).
                let Some(theta) = model
                    .back_substitution_from(row.tension_n, warm.as_deref())
                    .filter(|t| model.arms_positive(t))
                else {
                    self.fail(m, k);
                    return;
                };
                let s = Solved { theta_rad: theta };
                let dtheta = sensitivities(model, row.tension_n, &s.theta_rad);
                for j in 0..table.joints {
                    r[o + j] = s.theta_rad[j] * deg - obs[j];
                }
                // Chain rule from joint-level physical parameters to q.
                let n = table.joints;
                for i in 0..k {
                    let mut col = vec![0.0; n];
                    // dθ/d(natural parameter) where it differs from dθ/dq by a factor that can
                    // vanish at a bound (ΔT = q² at q = 0).
                    let mut col_nat: Option<Vec<f64>> = None;
                    if self.layout.is_mu(i) {
                        for jj in 0..n {
                            if self.layout.mu_index[t][jj] == Some(i) {
                                let mu = params.mu_per_joint[jj];
                                for (j, cj) in col.iter_mut().enumerate() {
                                    *cj += dtheta.d_mu[(j, jj)] * mu;
                                }
                            }
                        }
                    } else if Some(i) == self.layout.loss {
                        for (j, cj) in col.iter_mut().enumerate() {
                            *cj = dtheta.d_loss[j] * 2.0 * q[i];
                        }
                        col_nat = Some(dtheta.d_loss.clone());
                    } else {
                        // arm = r_f · sin(atan μ_R) = r_f · sin²q, d/dq = r_f · sin 2q.
                        let darm = params.friction.joint_friction_radius_mm * (2.0 * q[i]).sin();
                        for (j, cj) in col.iter_mut().enumerate() {
                            *cj = dtheta.d_arm[j] * darm;
                        }
                    }
                    for j in 0..n {
                        jac[(o + j, i)] = col[j] * deg;
                        jac_nat[(o + j, i)] = col_nat.as_ref().map_or(col[j], |c| c[j]) * deg;
                    }
                }
                o += table.joints;
                self.last_theta[t][ri] = Some(s.theta_rad);
            }
        }
        self.residuals = Some(r);
        self.jacobian = Some(jac);
        self.jacobian_natural = Some(jac_nat);
    }
}

/// dθ/dp for the physical parameters of one solved chain.
struct Dtheta {
    d_mu: DMatrix<f64>,
    d_loss: Vec<f64>,
    d_arm: Vec<f64>,
}

struct Solved {
    theta_rad: Vec<f64>,
}

fn sensitivities(model: &VirtualWork, tension_n: f64, theta: &[f64]) -> Dtheta {
    let n = model.len();
    let (jt, p) = model.linearization(tension_n, theta);
    let nan = || Dtheta {
        d_mu: DMatrix::from_element(n, n, f64::NAN),
        d_loss: vec![f64::NAN; n],
        d_arm: vec![f64::NAN; n],
    };
    let Some(inv) = jt.try_inverse() else {
        return nan();
    };
    let d_mu = -(&inv * &p.d_mu);
    let d_loss = -(&inv * DVector::from_vec(p.d_tension_loss));
    let d_arm = -(&inv * DVector::from_vec(p.d_friction_arm));
    Dtheta {
        d_mu,
        d_loss: d_loss.as_slice().to_vec(),
        d_arm: d_arm.as_slice().to_vec(),
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.q.copy_from(x);
        self.evaluate();
    }
    fn params(&self) -> DVector<f64> {
        self.q.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        self.residuals.clone()
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.jacobian.clone()
    }
}

fn initial_q(layout: &Layout) -> Vec<f64> {
    (0..layout.k())
        .map(|i| if layout.is_mu(i) { 0.91f64.ln() } else { 0.1 })
        .collect()
}

struct Fit {
    q: Vec<f64>,
    residuals: Option<DVector<f64>>,
    jacobian: Option<DMatrix<f64>>,
    jacobian_natural: Option<DMatrix<f64>>,
    converged: bool,
    termination: String,
    evaluations: usize,
}

fn fit(
    tables: &[MultiJointTable],
    observed: &[Vec<Vec<f64>>],
    variant: &Variant,
    layout: &Layout,
    q0: &[f64],
) -> Fit {
    let mut p = Problem {
        tables,
        observed,
        variant,
        layout,
        q: DVector::from_vec(q0.to_vec()),
        residuals: None,
        jacobian: None,
        jacobian_natural: None,
        failed: false,
        models: Vec::new(),
        last_theta: tables.iter().map(|t| vec![None; t.rows.len()]).collect(),
    };
    p.evaluate();
    if layout.k() == 0 {
        let ok = !p.failed;
        return Fit {
            q: vec![],
            residuals: p.residuals,
            jacobian: p.jacobian,
            jacobian_natural: p.jacobian_natural,
            converged: ok,
            termination: if ok {
                "nothing to identify".into()
            } else {
                "model failed at the fixed parameters".into()
            },
            evaluations: 1,
        };
    }
    if p.failed {
        return Fit {
            q: q0.to_vec(),
            residuals: None,
            jacobian: None,
            jacobian_natural: None,
            converged: false,
            termination: "the model cannot be solved at the starting parameters".into(),
            evaluations: 1,
        };
    }
    let (mut p, report) = LevenbergMarquardt::new()
        .with_patience(400)
        .with_scale_diag(false)
        .with_ftol(1e-10)
        .with_xtol(1e-10)
        .with_gtol(1e-10)
        .minimize(p);
    // LM leaves the problem at its last trial point; re-evaluate at the returned optimum.
    p.evaluate();
    Fit {
        q: p.q.as_slice().to_vec(),
        converged: report.termination.was_successful() && !p.failed,
        termination: format!("{:?}", report.termination),
        evaluations: report.number_of_evaluations,
        residuals: p.residuals,
        jacobian: p.jacobian,
        jacobian_natural: p.jacobian_natural,
    }
}

/// Identifies `variant` on `tables`; with `bootstrap > 0` runs that many residual-bootstrap
/// refits ([`BOOTSTRAP_METHOD`]; seeded by `seed`, in parallel) for percentile intervals.
pub fn identify(
    tables: &[MultiJointTable],
    variant: &Variant,
    bootstrap: usize,
    seed: u64,
) -> Identified {
    // Structural check first: a joint friction whose largest possible effect is invisible is
    // reported as not identifiable instead of letting LM wander along a flat direction.
    if variant.friction {
        let effect = joint_friction_max_effect_deg(tables, variant);
        if effect < IDENTIFIABLE_EFFECT_DEG {
            return identify_without_joint_friction(tables, variant, bootstrap, seed, effect);
        }
    }
    let layout = Layout::new(variant, tables);
    let observed = means(tables);
    let f = fit(tables, &observed, variant, &layout, &initial_q(&layout));
    let m: usize = observed
        .iter()
        .map(|t| t.iter().map(Vec::len).sum::<usize>())
        .sum();
    let k = layout.k();
    let r = f
        .residuals
        .clone()
        .unwrap_or_else(|| DVector::from_element(m, f64::NAN));
    let sse = r.norm_squared();
    let per_table = per_table_rms(tables, &r);
    let dof = m.saturating_sub(k);
    let s2 = if dof > 0 { sse / dof as f64 } else { f64::NAN };
    let tq = t_quantile(dof, 0.95);
    let cov = f.jacobian.as_ref().map(|j| covariance(j, s2));
    let cov_nat = f.jacobian_natural.as_ref().map(|j| covariance(j, s2));
    let boot = if bootstrap > 0 && f.converged {
        run_bootstrap(tables, &observed, variant, &layout, &f, bootstrap, seed)
    } else {
        (vec![], 0)
    };
    let intervals = Intervals {
        layout: &layout,
        q: &f.q,
        cov,
        cov_nat,
        tq,
        boot: &boot.0,
    };
    let estimates = (0..k)
        .map(|i| intervals.estimate(i))
        .collect::<Vec<Estimate>>();
    let mut estimates = estimates;
    if let Some(i) = layout.loss {
        let e = estimates[i].clone();
        estimates.push(loss_as_friction_coefficient(e));
    }
    let ln_term = (m as f64) * (sse / m as f64).ln();
    // As many parameters as fitted angles or more: the fit passes through the data whatever the
    // parameters, so none of them is identified and no information criterion ranks it.
    let identifiable = k < m;
    if !identifiable {
        not_identified(&mut estimates, k, m);
    }
    let criterion = |penalty: f64| {
        if identifiable {
            ln_term + penalty
        } else {
            f64::NAN
        }
    };
    Identified {
        variant: variant.clone(),
        parameters: k,
        observations: m,
        sse_deg2: sse,
        rms_deg: (sse / m as f64).sqrt(),
        max_abs_deg: r.iter().fold(0.0f64, |a, v| a.max(v.abs())),
        per_table_rms_deg: per_table,
        aic: criterion(2.0 * k as f64),
        bic: criterion(k as f64 * (m as f64).ln()),
        estimates,
        converged: f.converged,
        termination: f.termination,
        evaluations: f.evaluations,
        bootstrap_failures: boot.1,
        q: f.q,
    }
}

/// `variant` identified without its joint friction, whose largest effect (`effect`, °) is
/// below [`IDENTIFIABLE_EFFECT_DEG`]: μ_R is listed as not identifiable and counted in the
/// parameters, AIC and BIC.
fn identify_without_joint_friction(
    tables: &[MultiJointTable],
    variant: &Variant,
    bootstrap: usize,
    seed: u64,
    effect: f64,
) -> Identified {
    let reduced = Variant {
        friction: false,
        ..variant.clone()
    };
    let mut id = identify(tables, &reduced, bootstrap, seed);
    id.variant = variant.clone();
    id.estimates.push(Estimate {
        name: format!(
            "joint friction μ_R: not identifiable (μ_R → ∞ moves the angles by ≤ {effect:.1e}°)"
        ),
        unit: "1".into(),
        value: 0.0,
        std_error: f64::INFINITY,
        ci_low: 0.0,
        ci_high: f64::INFINITY,
        boot_low: None,
        boot_high: None,
    });
    id.parameters += 1;
    let m = id.observations as f64;
    id.aic += 2.0;
    id.bic += m.ln();
    if id.parameters >= id.observations {
        id.aic = f64::NAN;
        id.bic = f64::NAN;
        not_identified(&mut id.estimates, id.parameters, id.observations);
    }
    id
}

/// Empties `estimates` of a variant with `k` ≥ `m` parameters for `m` fitted angles: the fit
/// passes through the data whatever they are, so no value is a measurement; each name says so.
fn not_identified(estimates: &mut [Estimate], k: usize, m: usize) {
    for e in estimates {
        e.name = format!(
            "{} (not identifiable: {k} parameters for {m} angles)",
            e.name
        );
        e.value = f64::NAN;
        e.std_error = f64::NAN;
        e.ci_low = f64::NAN;
        e.ci_high = f64::NAN;
        e.boot_low = None;
        e.boot_high = None;
    }
}

/// RMS residual (°) of each table, in order, from the stacked residuals `r`.
fn per_table_rms(tables: &[MultiJointTable], r: &DVector<f64>) -> Vec<(String, f64)> {
    let mut per_table = Vec::new();
    let mut o = 0;
    for t in tables {
        let len = t.rows.len() * t.joints;
        let s: f64 = r.rows(o, len).norm_squared();
        per_table.push((t.name.clone(), (s / len as f64).sqrt()));
        o += len;
    }
    per_table
}

/// What the estimates' standard errors and intervals are made from: the fitted internal
/// parameters, their covariances (internal and natural), the t quantile and the bootstrap
/// refits.
struct Intervals<'a> {
    layout: &'a Layout,
    q: &'a [f64],
    cov: Option<DMatrix<f64>>,
    cov_nat: Option<DMatrix<f64>>,
    tq: f64,
    boot: &'a [Vec<f64>],
}

impl Intervals<'_> {
    /// Parameter `i` in natural units, with its standard error, 95 % interval and bootstrap
    /// percentile interval.
    fn estimate(&self, i: usize) -> Estimate {
        let (layout, tq) = (self.layout, self.tq);
        let se_q = self
            .cov
            .as_ref()
            .map(|c| c[(i, i)].sqrt())
            .unwrap_or(f64::NAN);
        let value = layout.natural(self.q, i);
        let kind = layout.kind(i);
        let (a, b) = (self.q[i] - tq * se_q, self.q[i] + tq * se_q);
        let (std_error, lo, hi) = match kind {
            Kind::Modulus => (value * se_q, a.exp(), b.exp()),
            Kind::NonNegative => {
                // Delta method in the natural parameter (finite at the bound ΔT = 0), the
                // interval clipped at the bound.
                let se = self
                    .cov_nat
                    .as_ref()
                    .map(|c| c[(i, i)].sqrt())
                    .unwrap_or(f64::NAN);
                (se, (value - tq * se).max(0.0), value + tq * se)
            }
            Kind::JointFriction => {
                if !se_q.is_finite() || b - a >= std::f64::consts::FRAC_PI_2 {
                    (f64::INFINITY, 0.0, f64::INFINITY)
                } else {
                    let (x, y) = (to_natural(kind, a), to_natural(kind, b));
                    let span_zero = (a / std::f64::consts::PI).floor()
                        != (b / std::f64::consts::PI).floor()
                        || a * b <= 0.0;
                    let lo = if span_zero { 0.0 } else { x.min(y) };
                    (f64::NAN, lo, x.max(y))
                }
            }
        };
        let (boot_low, boot_high) = if self.boot.is_empty() {
            (None, None)
        } else {
            let mut v: Vec<f64> = self.boot.iter().map(|q| layout.natural(q, i)).collect();
            v.sort_by(f64::total_cmp);
            let at = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
            (Some(at(0.025)), Some(at(0.975)))
        };
        let unit = layout.unit(i);
        let _ = kind;
        Estimate {
            name: layout.names[i].clone(),
            unit: unit.into(),
            value,
            std_error,
            ci_low: lo,
            ci_high: hi,
            boot_low,
            boot_high,
        }
    }
}

/// The tendon loss estimate `e` (ΔT) restated as a friction coefficient.
fn loss_as_friction_coefficient(e: Estimate) -> Estimate {
    // ΔT as Eq 3.26's coefficient for the model's tendon load N = W_T·L_T.
    let n = Friction::default().tendon_normal_load_n;
    let scale = |v: Option<f64>| v.map(|x| x / n);
    Estimate {
        name: format!("μ_f equivalent (ΔT / N, N = {n:.2e} N)"),
        unit: "1".into(),
        value: e.value / n,
        std_error: e.std_error / n,
        ci_low: e.ci_low / n,
        ci_high: e.ci_high / n,
        boot_low: scale(e.boot_low),
        boot_high: scale(e.boot_high),
    }
}

/// Smallest change of any angle (°) that a parameter must be able to make to be identified:
/// a tenth of the smallest case-to-case scatter the tables show (0.17°), far below any
/// measurement resolution.
pub const IDENTIFIABLE_EFFECT_DEG: f64 = 0.017;

/// Largest change of any predicted angle (°) between μ_R = 0 and μ_R → ∞, at the start moduli.
fn joint_friction_max_effect_deg(tables: &[MultiJointTable], variant: &Variant) -> f64 {
    let layout = Layout::new(variant, tables);
    let mut q = initial_q(&layout);
    let Some(i) = layout.mu_r else {
        return f64::INFINITY;
    };
    let mut worst: f64 = 0.0;
    for t in 0..tables.len() {
        q[i] = 0.0;
        let lo = super::multi::predict(&tables[t], &layout.chain(variant, &q, t, tables));
        q[i] = std::f64::consts::FRAC_PI_2;
        let hi = super::multi::predict(&tables[t], &layout.chain(variant, &q, t, tables));
        match (lo, hi) {
            (Ok(a), Ok(b)) => {
                for (ra, rb) in a.iter().zip(&b) {
                    for (x, y) in ra.iter().zip(rb) {
                        worst = worst.max((x - y).abs());
                    }
                }
            }
            _ => return f64::INFINITY,
        }
    }
    worst
}

/// s²(JᵀJ)⁻¹ over the parameters whose Jacobian columns carry information; a parameter whose
/// column is (numerically) zero — one the data cannot see — gets an infinite variance.
fn covariance(j: &DMatrix<f64>, s2: f64) -> DMatrix<f64> {
    let k = j.ncols();
    let norms: Vec<f64> = (0..k).map(|c| j.column(c).norm()).collect();
    let top = norms.iter().copied().fold(0.0, f64::max);
    let keep: Vec<usize> = (0..k)
        .filter(|&c| norms[c] > 1e-9 * top && norms[c] > 0.0)
        .collect();
    let mut out = DMatrix::from_element(k, k, f64::NAN);
    for c in 0..k {
        if !keep.contains(&c) {
            out[(c, c)] = f64::INFINITY;
        }
    }
    let sub = DMatrix::from_fn(j.nrows(), keep.len(), |r, c| j[(r, keep[c])]);
    if let Some(inv) = (sub.transpose() * &sub).try_inverse() {
        for (a, &ia) in keep.iter().enumerate() {
            for (b, &ib) in keep.iter().enumerate() {
                out[(ia, ib)] = inv[(a, b)] * s2;
            }
        }
    }
    out
}

/// How the bootstrap resamples, in words for reports.
pub const BOOTSTRAP_METHOD: &str = "residual bootstrap: fitted angles plus whole-row residual \
    vectors (all joints of a tension) drawn with replacement within each table, inflated by \
    √(m/(m − k)); covers model misfit and case scatter";

fn run_bootstrap(
    tables: &[MultiJointTable],
    observed: &[Vec<Vec<f64>>],
    variant: &Variant,
    layout: &Layout,
    fit0: &Fit,
    resamples: usize,
    seed: u64,
) -> (Vec<Vec<f64>>, usize) {
    let Some(r) = fit0.residuals.as_ref() else {
        return (vec![], resamples);
    };
    let m = r.len();
    let k = layout.k();
    let inflate = if m > k {
        (m as f64 / (m - k) as f64).sqrt()
    } else {
        1.0
    };
    // Residuals are model − observed (°); fitted = observed + r, residual vector = −r per row.
    let mut fitted: Vec<Vec<Vec<f64>>> = Vec::with_capacity(tables.len());
    let mut resid: Vec<Vec<Vec<f64>>> = Vec::with_capacity(tables.len());
    let mut o = 0;
    for obs_t in observed {
        let (mut ft, mut rt) = (Vec::new(), Vec::new());
        for obs in obs_t {
            let n = obs.len();
            ft.push((0..n).map(|j| obs[j] + r[o + j]).collect::<Vec<f64>>());
            rt.push((0..n).map(|j| -r[o + j] * inflate).collect::<Vec<f64>>());
            o += n;
        }
        fitted.push(ft);
        resid.push(rt);
    }
    let results: Vec<Option<Vec<f64>>> = (0..resamples)
        .into_par_iter()
        .map(|b| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(b as u64));
            let resampled: Vec<Vec<Vec<f64>>> = fitted
                .iter()
                .zip(&resid)
                .map(|(ft, rt)| {
                    ft.iter()
                        .map(|row| {
                            let pick = &rt[rng.random_range(0..rt.len())];
                            row.iter().zip(pick).map(|(y, e)| y + e).collect()
                        })
                        .collect()
                })
                .collect();
            let f = fit(tables, &resampled, variant, layout, &fit0.q);
            f.converged.then_some(f.q)
        })
        .collect();
    let failures = results.iter().filter(|r| r.is_none()).count();
    (results.into_iter().flatten().collect(), failures)
}

/// The angles (°) of every table with the identified parameters, per table, row, joint.
pub fn predictions(
    id: &Identified,
    tables: &[MultiJointTable],
) -> Vec<Result<Vec<Vec<f64>>, super::multi::PredictionError>> {
    (0..tables.len())
        .map(|t| super::multi::predict(&tables[t], &id.chain(tables, t)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::modulus::data::MultiRow;
    use crate::validation::multi::predict;

    /// Tables generated by the model itself with known parameters are identified back.
    #[test]
    fn recovers_known_parameters_from_model_generated_tables() {
        let truth = ChainParams {
            mu_per_joint: vec![0.6; 3],
            friction: Friction::effective(0.4, 0.0),
            coupling: Coupling::Uncoupled,
        };
        let mut tables = Vec::new();
        for (name, l) in [("A", 3.0), ("B", 6.0)] {
            let skeleton = MultiJointTable {
                name: name.into(),
                length_mm: l,
                joints: 3,
                rows: [4.0, 5.0, 6.0, 7.0]
                    .iter()
                    .map(|&t| MultiRow {
                        tension_n: t,
                        cases_deg: vec![vec![0.0; 3]],
                        printed_avg_deg: None,
                        printed_overall_deg: None,
                    })
                    .collect(),
                module: Default::default(),
            };
            let pred = predict(&skeleton, &truth).unwrap();
            let rows = skeleton
                .rows
                .iter()
                .zip(pred)
                .map(|(r, p)| MultiRow {
                    cases_deg: vec![p.clone(), p],
                    ..r.clone()
                })
                .collect();
            tables.push(MultiJointTable { rows, ..skeleton });
        }
        let v = Variant {
            name: "t".into(),
            coupling: Coupling::Uncoupled,
            mu: MuGroup::Shared,
            tension_loss: true,
            friction: false,
        };
        let id = identify(&tables, &v, 0, 1);
        assert!(id.converged, "{}", id.termination);
        assert!(
            (id.estimates[0].value - 0.6).abs() < 1e-6,
            "{:?}",
            id.estimates
        );
        assert!(
            (id.estimates[1].value - 0.4).abs() < 1e-6,
            "{:?}",
            id.estimates
        );
        assert!(id.rms_deg < 1e-6);
    }

    /// Tables of the uncoupled model at μ = 0.6 (3 joints, 7 tensions, 6 mm) with a model misfit
    /// that both loading cases share — an N(0, 0.5°) deviation of every (tension, joint) — and
    /// N(0, 0.05°) case-to-case scatter, as in Tables 4.3–4.5 where the misfit dwarfs the scatter.
    fn misfit_tables(seed: u64) -> Vec<MultiJointTable> {
        use rand_distr::{Distribution, Normal};
        let truth = ChainParams {
            mu_per_joint: vec![0.6; 3],
            friction: Friction::none(),
            coupling: Coupling::Uncoupled,
        };
        let skeleton = MultiJointTable {
            name: "synthetic".into(),
            length_mm: 6.0,
            joints: 3,
            rows: (0..7)
                .map(|k| MultiRow {
                    tension_n: 2.0 + k as f64,
                    cases_deg: vec![vec![0.0; 3]],
                    printed_avg_deg: None,
                    printed_overall_deg: None,
                })
                .collect(),
            module: Default::default(),
        };
        let pred = predict(&skeleton, &truth).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (misfit, scatter) = (
            Normal::new(0.0, 0.5).unwrap(),
            Normal::new(0.0, 0.05).unwrap(),
        );
        let rows = skeleton
            .rows
            .iter()
            .zip(pred)
            .map(|(r, p)| {
                let shared: Vec<f64> = p.iter().map(|v| v + misfit.sample(&mut rng)).collect();
                let case = |rng: &mut ChaCha8Rng| -> Vec<f64> {
                    shared.iter().map(|v| v + scatter.sample(rng)).collect()
                };
                MultiRow {
                    cases_deg: vec![case(&mut rng), case(&mut rng)],
                    ..r.clone()
                }
            })
            .collect();
        vec![MultiJointTable { rows, ..skeleton }]
    }

    /// The former bootstrap, kept here only to show what it missed: each tension's loading cases
    /// resampled with replacement and averaged, then refitted; 95 % percentile interval of the
    /// first parameter.
    fn case_resampling_interval(
        tables: &[MultiJointTable],
        variant: &Variant,
        resamples: usize,
        seed: u64,
    ) -> (f64, f64) {
        let layout = Layout::new(variant, tables);
        let q_hat = fit(
            tables,
            &means(tables),
            variant,
            &layout,
            &initial_q(&layout),
        )
        .q;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut v: Vec<f64> = (0..resamples)
            .filter_map(|_| {
                let observed: Vec<Vec<Vec<f64>>> = tables
                    .iter()
                    .map(|t| {
                        t.rows
                            .iter()
                            .map(|r| {
                                let c = r.cases_deg.len();
                                let picks: Vec<usize> =
                                    (0..c).map(|_| rng.random_range(0..c)).collect();
                                (0..t.joints)
                                    .map(|j| {
                                        picks.iter().map(|&p| r.cases_deg[p][j]).sum::<f64>()
                                            / c as f64
                                    })
                                    .collect()
                            })
                            .collect()
                    })
                    .collect();
                let f = fit(tables, &observed, variant, &layout, &q_hat);
                f.converged.then(|| layout.natural(&f.q, 0))
            })
            .collect();
        v.sort_by(f64::total_cmp);
        let at = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        (at(0.025), at(0.975))
    }

    /// The bootstrap interval covers the true μ at roughly its nominal 95 % when the model
    /// misfits the data: 40 synthetic data sets (known μ = 0.6, misfit and scatter as
    /// [`misfit_tables`]), 150 resamples each. Measured: 35 of 40 (88 %; percentile intervals
    /// from 7 row blocks run a little narrow, mean width 0.78× the Jacobian interval's).
    /// Resampling the loading cases instead — the former method, [`case_resampling_interval`],
    /// run here on the same data sets — sees only the 0.05° scatter and fails the same bound
    /// (measured: 4 of 40, width 0.04×). Bound: at least 32 of 40 (80 %), and a mean width within
    /// 0.5–2× the Jacobian interval's (not vacuous); the former method below 32.
    #[test]
    fn bootstrap_interval_covers_the_truth_under_model_misfit() {
        let v = Variant {
            name: "t".into(),
            coupling: Coupling::Uncoupled,
            mu: MuGroup::Shared,
            tension_loss: false,
            friction: false,
        };
        let (mut covered, mut width_ratio) = (0, 0.0);
        let (mut covered_old, mut width_ratio_old) = (0, 0.0);
        let repeats = 40;
        for seed in 0..repeats {
            let tables = misfit_tables(1000 + seed);
            let (lo_old, hi_old) = case_resampling_interval(&tables, &v, 150, seed);
            if lo_old <= 0.6 && 0.6 <= hi_old {
                covered_old += 1;
            }
            let id = identify(&tables, &v, 150, seed);
            assert!(
                id.converged && id.bootstrap_failures == 0,
                "{}",
                id.termination
            );
            let e = &id.estimates[0];
            let (lo, hi) = (e.boot_low.unwrap(), e.boot_high.unwrap());
            if lo <= 0.6 && 0.6 <= hi {
                covered += 1;
            }
            width_ratio += (hi - lo) / (e.ci_high - e.ci_low) / repeats as f64;
            width_ratio_old += (hi_old - lo_old) / (e.ci_high - e.ci_low) / repeats as f64;
        }
        eprintln!(
            "residual bootstrap: {covered}/{repeats} covered, width {width_ratio:.2}× Jacobian; \
             case resampling: {covered_old}/{repeats}, width {width_ratio_old:.2}×"
        );
        assert!(
            covered_old < 32,
            "the former case resampling covered μ = 0.6 in {covered_old} of {repeats}: the data \
             sets no longer show what it misses"
        );
        assert!(
            covered >= 32,
            "the 95 % bootstrap interval covered μ = 0.6 in {covered} of {repeats} data sets"
        );
        assert!(
            (0.5..2.0).contains(&width_ratio),
            "bootstrap / Jacobian interval width {width_ratio}"
        );
    }
}
