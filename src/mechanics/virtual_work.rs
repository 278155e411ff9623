//! Virtual-work model of n modules in series (Eqs 3.24–3.28), with tendon-channel friction
//! (Eq 3.26) and joint friction (Eq 3.27).
//!
//! For joint i = 1 … n (base to tip) the virtual work of a rotation δθᵢ vanishes (Eq 3.28):
//!
//! `rᵢ(θ) = gᵢ(θ) − fᵢ = 0`,  `gᵢ(θ) = M_T,i − M_R,i + M_W,i + M_R,i+1`   (the `M_R,i+1` term only for
//! i < n; `fᵢ` the joint friction below)
//!
//! - `M_T,i = Tᵢ · a(θᵢ)` with Eq 3.25's tendon at θᵢ/2: P = (−r_T, l₂), T⃗ = −Tᵢ(sin θᵢ/2, cos θᵢ/2),
//!   so `a = r_T cos(θᵢ/2) + l₂ sin(θᵢ/2)` ([`TendonArm::HalfAngle`], the default here).
//! - `M_R,i = M_R(θᵢ; μᵢ)`, the tube moment of joint i ([`TubeMoment`]), each joint with its own μ.
//! - `M_W,i = s · W · (l₂ + l_v/2) · sin φᵢ` with φᵢ = θ₁ + … + θᵢ the vertebra's orientation in the
//!   base frame (P_JiWi × W⃗ᵢ with W⃗ᵢ = −W ŷ₀); s from [`Gravity`](super::Gravity).
//! - Tendon-channel friction (Eq 3.26): `Tᵢ₊₁ = Tᵢ − μ_f · N`, N = W_T · L_T the tendon's normal
//!   load in one channel; T₁ = T, and no tension is lost past the tip vertebra, where the tendon is
//!   tied. Tensions are floored at 0 (a slack tendon pushes nothing); every floored joint is
//!   reported ([`VirtualWork::floored_joints`]).
//! - Joint friction (Eq 3.27): the break-away moment `M_f,i = F_load,i · r_f · sin(atan μ_R)`
//!   (Eq 3.27's cos² + sin² collapse to 1, so it is constant), with F_load,i the weight of the
//!   vertebrae distal to joint i, (n − i + 1)·W, plus the contact force F_C. Friction resists
//!   motion and cannot drive it: writing `gᵢ(θ)` for the residual without friction (the driving
//!   moment), the friction moment `fᵢ` is
//!   - `M_f,i · sign θᵢ` while the joint has slid (θᵢ ≠ 0; the joint is loaded from straight, so
//!     the sign of θᵢ is the direction it moved), and
//!   - at θᵢ = 0, whatever holds the joint at rest up to the break-away moment: `fᵢ = gᵢ` clipped
//!     to [−M_f,i, M_f,i] (stiction). Below break-away, |gᵢ(0)| ≤ M_f,i, the joint stays straight
//!     ([`FrictionState::Held`]).
//!
//!   Loading from straight is the only history modelled (no unloading hysteresis).
//!
//! [`Coupling::Uncoupled`] drops the `M_R,i+1` term, so each joint balances only its own tendon
//! moment — the variant the measured multi-joint tables favour.

use super::error::{modulus, MechanicsError, Result};
use super::geometry::{Loads, ModuleGeometry};
use super::quasi_static::TendonArm;
use super::tube::{MomentPrefactor, TubeMoment};
use crate::numeric::brent_root;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// One joint of the chain: its geometry and its tube's shear modulus.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VwJoint {
    /// The joint's module geometry.
    pub geometry: ModuleGeometry,
    /// Tube shear modulus μᵢ (N/mm²).
    pub mu: f64,
}

/// How the joint equations are coupled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Coupling {
    /// Eq 3.25/3.28 as printed: joint i < n also carries +M_R,i+1.
    #[default]
    Printed,
    /// Each joint balances only its own tendon moment (no M_R,i+1 term).
    Uncoupled,
}

impl Coupling {
    /// Short name used on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Coupling::Printed => "printed",
            Coupling::Uncoupled => "uncoupled",
        }
    }
}

/// Friction parameters (Eqs 3.26–3.27).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Friction {
    /// Tendon–channel static friction coefficient μ_f (Eq 3.26).
    pub mu_f: f64,
    /// Normal load of the tendon in one channel, N = W_T · L_T (N).
    pub tendon_normal_load_n: f64,
    /// Joint (snap-in) static friction coefficient μ_R (Eq 3.27).
    pub mu_r: f64,
    /// Radius r_f at which the joint friction acts (mm).
    pub joint_friction_radius_mm: f64,
}

/// Weight per length of the 0.58 mm nylon tendon (Section 4.1): ρ = 1.14 g/cm³ × π(0.29 mm)² ×
/// g = 2.96·10⁻⁶ N/mm.
pub const TENDON_WEIGHT_N_PER_MM: f64 = 2.96e-6;
/// Joint-to-joint length L₂ = 8 mm (Table 2.2), taken as the tendon length in one channel.
pub const TENDON_CHANNEL_LENGTH_MM: f64 = 8.0;
/// Radius of Design 6's 1.07 mm snap-in pin (Section 2.4.1), where the joint friction acts.
pub const SNAP_PIN_RADIUS_MM: f64 = 0.535;

/// μ_R large enough that sin(atan μ_R) = 1 to machine precision (see [`Friction::effective`]).
const EFFECTIVE_MU_R: f64 = 1e12;

impl Default for Friction {
    fn default() -> Self {
        Friction {
            mu_f: 0.0,
            tendon_normal_load_n: TENDON_WEIGHT_N_PER_MM * TENDON_CHANNEL_LENGTH_MM,
            mu_r: 0.0,
            joint_friction_radius_mm: SNAP_PIN_RADIUS_MM,
        }
    }
}

impl Friction {
    /// Frictionless.
    pub fn none() -> Self {
        Friction::default()
    }

    /// Friction given by its effects rather than its coefficients: a tension loss per channel
    /// `tension_loss_n` (= μ_f·N) and a friction arm `friction_arm_mm` (= r_f·sin(atan μ_R)), so
    /// M_f,i = F_load,i · friction_arm_mm. Used to identify friction from data, where the
    /// coefficients and the loads they multiply cannot be told apart.
    pub fn effective(tension_loss_n: f64, friction_arm_mm: f64) -> Self {
        Friction {
            mu_f: tension_loss_n,
            tendon_normal_load_n: 1.0,
            mu_r: EFFECTIVE_MU_R,
            joint_friction_radius_mm: friction_arm_mm,
        }
    }

    /// r_f · sin(atan μ_R) (mm), the arm of the joint friction per unit load.
    pub fn friction_arm_mm(&self) -> f64 {
        self.joint_friction_radius_mm * self.mu_r.atan().sin()
    }

    /// Tension lost in one channel, μ_f · W_T · L_T (N).
    pub fn tension_loss_n(&self) -> f64 {
        self.mu_f * self.tendon_normal_load_n
    }

    fn validate(&self) -> Result<()> {
        use super::error::non_negative;
        non_negative("mu_f", self.mu_f)?;
        non_negative("tendon_normal_load_n", self.tendon_normal_load_n)?;
        non_negative("mu_r", self.mu_r)?;
        non_negative("joint_friction_radius_mm", self.joint_friction_radius_mm)?;
        Ok(())
    }

    /// The friction of the command line: coefficients μ_f and μ_R, the tendon's normal load
    /// (N) and the joint friction radius (mm), each `None` taking [`Friction::default`]'s;
    /// checked by [`Friction::check_physical`].
    pub fn from_flags(
        mu_f: f64,
        tendon_normal_load_n: Option<f64>,
        mu_r: f64,
        joint_friction_radius_mm: Option<f64>,
    ) -> Result<Friction> {
        let d = Friction::default();
        let f = Friction {
            mu_f,
            tendon_normal_load_n: tendon_normal_load_n.unwrap_or(d.tendon_normal_load_n),
            mu_r,
            joint_friction_radius_mm: joint_friction_radius_mm
                .unwrap_or(d.joint_friction_radius_mm),
        };
        f.check_physical()?;
        Ok(f)
    }

    /// Checks friction given by a user against the physics it models: coefficients at most
    /// [`MAX_FRICTION_COEFFICIENT`](super::error::MAX_FRICTION_COEFFICIENT), the normal load at
    /// most [`MAX_LOAD_N`](super::error::MAX_LOAD_N), the radius at most
    /// [`MAX_FRICTION_RADIUS_MM`](super::error::MAX_FRICTION_RADIUS_MM). The model itself accepts
    /// any non-negative values, because identification carries effective quantities in them
    /// (see [`Friction::effective`]).
    pub fn check_physical(&self) -> Result<()> {
        use super::error::at_most;
        const MU: &str = "must be between 0 and 5 (MAX_FRICTION_COEFFICIENT: dry rubber on \
                          glass ≈ 1–2; above 5 the contact does not slide)";
        at_most(
            "mu_f",
            self.mu_f,
            super::error::MAX_FRICTION_COEFFICIENT,
            MU,
        )?;
        at_most(
            "tendon_normal_load_n",
            self.tendon_normal_load_n,
            super::error::MAX_LOAD_N,
            "must be between 0 and 100 N (MAX_LOAD_N: the bench's tendon carries ≤ 15 N)",
        )?;
        at_most(
            "mu_r",
            self.mu_r,
            super::error::MAX_FRICTION_COEFFICIENT,
            MU,
        )?;
        at_most(
            "joint_friction_radius_mm",
            self.joint_friction_radius_mm,
            super::error::MAX_FRICTION_RADIUS_MM,
            "must be between 0 and 50 mm (MAX_FRICTION_RADIUS_MM: the bench's pin is 1.07 mm)",
        )?;
        Ok(())
    }
}

/// Most joints a virtual-work chain may have (the dissertation's segments have 1–3).
pub const MAX_JOINTS: usize = 20;

/// Readings of the printed equations used by the virtual-work model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct VwOptions {
    /// Which prefactor multiplies the tube's section integral I(θ) (Eq 3.21a or 3.21b).
    pub prefactor: MomentPrefactor,
    /// How the tendon's moment arm depends on the bend angle.
    pub arm: TendonArm,
    /// How the joint equations are coupled.
    pub coupling: Coupling,
}

impl Default for VwOptions {
    fn default() -> Self {
        VwOptions {
            prefactor: MomentPrefactor::JointLength,
            arm: TendonArm::HalfAngle,
            coupling: Coupling::Printed,
        }
    }
}

#[derive(Debug, Clone)]
struct Joint {
    spec: VwJoint,
    tube: TubeMoment,
    /// l₂ + l_v/2 (mm), the lever of the vertebra's weight.
    weight_lever_mm: f64,
}

/// The n-module model: residuals and Jacobian of Eq 3.28 as functions of (T, θ).
#[derive(Debug, Clone)]
pub struct VirtualWork {
    joints: Vec<Joint>,
    loads: Loads,
    friction: Friction,
    options: VwOptions,
    friction_moments: Vec<f64>,
}

impl VirtualWork {
    /// Validates the chain (at least one joint) and precomputes each tube.
    pub fn new(
        joints: Vec<VwJoint>,
        loads: Loads,
        friction: Friction,
        options: VwOptions,
    ) -> Result<Self> {
        if joints.is_empty() {
            return Err(MechanicsError::InvalidParameter {
                name: "joints",
                value: 0.0,
                expected: "at least one joint",
            });
        }
        if joints.len() > MAX_JOINTS {
            return Err(MechanicsError::InvalidParameter {
                name: "joints",
                value: joints.len() as f64,
                expected: "at most 20 joints (MAX_JOINTS: a solve costs O(n³); the bench's \
                           segments have 1–3)",
            });
        }
        loads.validate()?;
        friction.validate()?;
        let n = joints.len();
        let mut built = Vec::with_capacity(n);
        for j in &joints {
            modulus("mu", j.mu)?;
            let tube = TubeMoment::new(&j.geometry, options.prefactor)?;
            built.push(Joint {
                spec: *j,
                tube,
                weight_lever_mm: j.geometry.l2_mm + 0.5 * j.geometry.vertebra_length_mm,
            });
        }
        let friction_moments = Self::friction_moments_for(n, &loads, &friction);
        Ok(VirtualWork {
            joints: built,
            loads,
            friction,
            options,
            friction_moments,
        })
    }

    /// Changes every joint's modulus (base first) without rebuilding the tubes' quadrature.
    pub fn set_moduli(&mut self, mu: &[f64]) -> Result<()> {
        if mu.len() != self.joints.len() {
            return Err(MechanicsError::InvalidParameter {
                name: "mu",
                value: mu.len() as f64,
                expected: "one modulus per joint",
            });
        }
        for &m in mu {
            modulus("mu", m)?;
        }
        for (j, &m) in self.joints.iter_mut().zip(mu) {
            j.spec.mu = m;
        }
        Ok(())
    }

    /// Changes the friction parameters.
    pub fn set_friction(&mut self, friction: Friction) -> Result<()> {
        friction.validate()?;
        self.friction = friction;
        self.friction_moments =
            Self::friction_moments_for(self.joints.len(), &self.loads, &friction);
        Ok(())
    }

    fn friction_moments_for(n: usize, loads: &Loads, friction: &Friction) -> Vec<f64> {
        let sin_alpha = friction.mu_r.atan().sin();
        (0..n)
            .map(|k| {
                let load = (n - k) as f64 * loads.vertebra_weight_n + loads.contact_force_n;
                load * friction.joint_friction_radius_mm * sin_alpha
            })
            .collect()
    }

    /// `n` identical joints of one geometry and modulus.
    pub fn uniform(
        n: usize,
        geometry: ModuleGeometry,
        mu: f64,
        loads: Loads,
        friction: Friction,
        options: VwOptions,
    ) -> Result<Self> {
        Self::new(vec![VwJoint { geometry, mu }; n], loads, friction, options)
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Always false: a model has at least one joint.
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// The readings of the printed equations in use.
    pub fn options(&self) -> VwOptions {
        self.options
    }

    /// The friction parameters in use.
    pub fn friction(&self) -> Friction {
        self.friction
    }

    /// The joint specifications, base to tip.
    pub fn joints(&self) -> Vec<VwJoint> {
        self.joints.iter().map(|j| j.spec).collect()
    }

    /// Tension Tᵢ at each joint for applied tension `tension_n` (Eq 3.26).
    pub fn joint_tensions(&self, tension_n: f64) -> Vec<f64> {
        let loss = self.friction.tension_loss_n();
        (0..self.len())
            .map(|k| (tension_n - k as f64 * loss).max(0.0))
            .collect()
    }

    /// Joint friction moments M_f,i (N·mm, Eq 3.27).
    pub fn friction_moments(&self) -> &[f64] {
        &self.friction_moments
    }

    /// True when every joint's tendon arm a(θᵢ) is positive, i.e. the tendon passes on the bend's
    /// inner side of every joint; a root with a non-positive arm is an unphysical branch.
    pub fn arms_positive(&self, theta_rad: &[f64]) -> bool {
        self.joints
            .iter()
            .zip(theta_rad)
            .all(|(j, &th)| self.options.arm.arm_and_slope(&j.spec.geometry, th).0 > 0.0)
    }

    /// Driving moments gᵢ(θ) (N·mm): the residuals of Eq 3.28 without the joint friction.
    pub fn driving_moments(&self, tension_n: f64, theta_rad: &[f64], out: &mut [f64]) {
        let n = self.len();
        let tensions = self.joint_tensions(tension_n);
        let s = self.loads.gravity.sign() * self.loads.vertebra_weight_n;
        let mut phi = 0.0;
        let mut next_moment = vec![0.0; n];
        for k in 0..n {
            next_moment[k] = self.joints[k]
                .tube
                .moment_n_mm(theta_rad[k], self.joints[k].spec.mu);
        }
        for k in 0..n {
            let j = &self.joints[k];
            phi += theta_rad[k];
            let (a, _) = self
                .options
                .arm
                .arm_and_slope(&j.spec.geometry, theta_rad[k]);
            let mut r = tensions[k] * a - next_moment[k] + s * j.weight_lever_mm * phi.sin();
            if self.options.coupling == Coupling::Printed && k + 1 < n {
                r += next_moment[k + 1];
            }
            out[k] = r;
        }
    }

    /// Residuals rᵢ(θ) = gᵢ(θ) − fᵢ of Eq 3.28 in N·mm, with the joint friction fᵢ of the module
    /// docs (sliding: M_f,i·sign θᵢ; at θᵢ = 0 the stiction that holds the joint, up to M_f,i).
    pub fn residuals(&self, tension_n: f64, theta_rad: &[f64], out: &mut [f64]) {
        self.driving_moments(tension_n, theta_rad, out);
        for k in 0..self.len() {
            out[k] -= friction_moment(out[k], self.friction_moments[k], theta_rad[k]);
        }
    }

    /// What the joint friction does at each joint at (T, θ) (see [`FrictionState`]).
    pub fn friction_states(&self, tension_n: f64, theta_rad: &[f64]) -> Vec<FrictionState> {
        let mut g = vec![0.0; self.len()];
        self.driving_moments(tension_n, theta_rad, &mut g);
        (0..self.len())
            .map(|k| {
                let m_f = self.friction_moments[k];
                if theta_rad[k] == 0.0 && g[k].abs() <= m_f && m_f > 0.0 {
                    FrictionState::Held {
                        driving_moment_n_mm: g[k].abs(),
                        break_away_n_mm: m_f,
                    }
                } else if m_f > 0.0 {
                    FrictionState::Sliding
                } else {
                    FrictionState::None
                }
            })
            .collect()
    }

    /// Joints (0-based) whose tendon tension is floored at 0 at applied tension `tension_n`:
    /// the channel friction of Eq 3.26 removes more than is applied.
    pub fn floored_joints(&self, tension_n: f64) -> Vec<usize> {
        let loss = self.friction.tension_loss_n();
        (0..self.len())
            .filter(|&k| tension_n - k as f64 * loss < 0.0)
            .collect()
    }

    /// Jacobian ∂rᵢ/∂θⱼ (N·mm/rad), analytic.
    pub fn jacobian(&self, tension_n: f64, theta_rad: &[f64], out: &mut DMatrix<f64>) {
        let n = self.len();
        out.fill(0.0);
        let tensions = self.joint_tensions(tension_n);
        let s = self.loads.gravity.sign() * self.loads.vertebra_weight_n;
        let slopes: Vec<f64> = (0..n)
            .map(|k| {
                self.joints[k]
                    .tube
                    .moment_and_slope(theta_rad[k], self.joints[k].spec.mu)
                    .1
            })
            .collect();
        let mut phi = 0.0;
        for k in 0..n {
            let j = &self.joints[k];
            phi += theta_rad[k];
            let (_, da) = self
                .options
                .arm
                .arm_and_slope(&j.spec.geometry, theta_rad[k]);
            let dw = s * j.weight_lever_mm * phi.cos();
            for c in 0..=k {
                out[(k, c)] = dw;
            }
            out[(k, k)] += tensions[k] * da - slopes[k];
            if self.options.coupling == Coupling::Printed && k + 1 < n {
                out[(k, k + 1)] = slopes[k + 1];
            }
        }
    }

    /// Loads F_load,i on each joint's friction (N): the weight of the vertebrae distal to it plus
    /// the contact force (Eq 3.27).
    pub fn friction_loads_n(&self) -> Vec<f64> {
        let n = self.len();
        (0..n)
            .map(|k| (n - k) as f64 * self.loads.vertebra_weight_n + self.loads.contact_force_n)
            .collect()
    }

    /// ∂r/∂θ and ∂r/∂p at (T, θ) together, evaluating each tube once — the fast path for
    /// identification, equal to [`VirtualWork::jacobian`] and
    /// [`VirtualWork::parameter_jacobian`].
    pub fn linearization(
        &self,
        tension_n: f64,
        theta_rad: &[f64],
    ) -> (DMatrix<f64>, ParameterJacobian) {
        let n = self.len();
        let ms: Vec<(f64, f64)> = (0..n)
            .map(|k| self.joints[k].tube.moment_and_slope(theta_rad[k], 1.0))
            .collect();
        let tensions = self.joint_tensions(tension_n);
        let s = self.loads.gravity.sign() * self.loads.vertebra_weight_n;
        let loss = self.friction.tension_loss_n();
        let coupled = self.options.coupling == Coupling::Printed;
        let mut jt = DMatrix::zeros(n, n);
        let mut d_mu = DMatrix::zeros(n, n);
        let mut d_loss = vec![0.0; n];
        let mut phi = 0.0;
        for k in 0..n {
            let j = &self.joints[k];
            phi += theta_rad[k];
            let (a, da) = self
                .options
                .arm
                .arm_and_slope(&j.spec.geometry, theta_rad[k]);
            let dw = s * j.weight_lever_mm * phi.cos();
            for c in 0..=k {
                jt[(k, c)] = dw;
            }
            jt[(k, k)] += tensions[k] * da - j.spec.mu * ms[k].1;
            d_mu[(k, k)] = -ms[k].0;
            if coupled && k + 1 < n {
                jt[(k, k + 1)] = self.joints[k + 1].spec.mu * ms[k + 1].1;
                d_mu[(k, k + 1)] = ms[k + 1].0;
            }
            if tension_n - k as f64 * loss > 0.0 {
                d_loss[k] = -(k as f64) * a;
            }
        }
        let mut pj = ParameterJacobian {
            d_mu,
            d_tension_loss: d_loss,
            d_friction_arm: vec![0.0; n],
        };
        self.apply_friction_rows(tension_n, theta_rad, Some(&mut jt), &mut pj);
        (jt, pj)
    }

    /// Friction direction per joint at (T, θ): `Some(±1)` where friction acts with a fixed
    /// sign (sliding, or not a solution at θᵢ = 0), `None` where the joint is held by stiction.
    fn friction_signs(&self, tension_n: f64, theta_rad: &[f64]) -> Vec<Option<f64>> {
        let n = self.len();
        let g = if theta_rad.contains(&0.0) {
            let mut g = vec![0.0; n];
            self.driving_moments(tension_n, theta_rad, &mut g);
            g
        } else {
            vec![0.0; n]
        };
        (0..n)
            .map(|k| {
                let th = theta_rad[k];
                if th != 0.0 {
                    Some(th.signum())
                } else if g[k].abs() <= self.friction_moments[k] {
                    None
                } else {
                    Some(g[k].signum())
                }
            })
            .collect()
    }

    /// Writes the friction arm's column and, for joints held by stiction, replaces their rows
    /// by the constraint θᵢ = 0 (unit row in ∂r/∂θ, zero parameter derivatives).
    fn apply_friction_rows(
        &self,
        tension_n: f64,
        theta_rad: &[f64],
        jt: Option<&mut DMatrix<f64>>,
        pj: &mut ParameterJacobian,
    ) {
        let loads = self.friction_loads_n();
        let signs = self.friction_signs(tension_n, theta_rad);
        let mut held = Vec::new();
        for (k, sign) in signs.iter().enumerate() {
            match sign {
                Some(sg) => pj.d_friction_arm[k] = -loads[k] * sg,
                None => {
                    held.push(k);
                    pj.d_friction_arm[k] = 0.0;
                    pj.d_tension_loss[k] = 0.0;
                    pj.d_mu.row_mut(k).fill(0.0);
                }
            }
        }
        if let Some(jt) = jt {
            for k in held {
                jt.row_mut(k).fill(0.0);
                jt[(k, k)] = 1.0;
            }
        }
    }

    /// Partial derivatives of the residuals with respect to the physical parameters at (T, θ):
    /// each joint's modulus μⱼ, the tension loss per channel ΔT (N) and the friction arm
    /// r_f·sin(atan μ_R) (mm). Used with the implicit-function theorem to get dθ/dp. A joint held
    /// by stiction stays at θᵢ = 0 for small parameter changes: its row is zero here and the
    /// constraint θᵢ = 0 in [`VirtualWork::linearization`]'s ∂r/∂θ.
    pub fn parameter_jacobian(&self, tension_n: f64, theta_rad: &[f64]) -> ParameterJacobian {
        let n = self.len();
        let mut d_mu = DMatrix::zeros(n, n);
        let mut d_loss = vec![0.0; n];
        let loss = self.friction.tension_loss_n();
        for k in 0..n {
            let j = &self.joints[k];
            d_mu[(k, k)] = -j.tube.moment_n_mm(theta_rad[k], 1.0);
            if self.options.coupling == Coupling::Printed && k + 1 < n {
                let jn = &self.joints[k + 1];
                d_mu[(k, k + 1)] = jn.tube.moment_n_mm(theta_rad[k + 1], 1.0);
            }
            if tension_n - k as f64 * loss > 0.0 {
                let (a, _) = self
                    .options
                    .arm
                    .arm_and_slope(&j.spec.geometry, theta_rad[k]);
                d_loss[k] = -(k as f64) * a;
            }
        }
        let mut pj = ParameterJacobian {
            d_mu,
            d_tension_loss: d_loss,
            d_friction_arm: vec![0.0; n],
        };
        self.apply_friction_rows(tension_n, theta_rad, None, &mut pj);
        pj
    }

    /// Solves the triangular system that remains when the weight moment is dropped, tip to base,
    /// one bracketed scalar root per joint: a joint whose driving moment at θᵢ = 0 is within its
    /// break-away moment stays at 0 (held by friction), any other slides to gᵢ(θᵢ) = ±M_f,i.
    /// Exact when gravity is neglected; otherwise the start for the Levenberg–Marquardt polish.
    /// `None` if some joint has no root in [−π, π].
    pub fn back_substitution(&self, tension_n: f64) -> Option<Vec<f64>> {
        self.back_substitution_from(tension_n, None)
    }

    /// [`VirtualWork::back_substitution`] starting each joint's scalar solve from `guess` (e.g.
    /// the previous point of a sweep) by safeguarded Newton; falls back to bracketing.
    pub fn back_substitution_from(
        &self,
        tension_n: f64,
        guess: Option<&[f64]>,
    ) -> Option<Vec<f64>> {
        let n = self.len();
        let tensions = self.joint_tensions(tension_n);
        let mut theta = vec![0.0; n];
        for k in (0..n).rev() {
            let j = &self.joints[k];
            // Driving moment g(θ) = T a(θ) − M_R(θ) + c, c the coupling term.
            let mut c = 0.0;
            if self.options.coupling == Coupling::Printed && k + 1 < n {
                let jn = &self.joints[k + 1];
                c = jn.tube.moment_n_mm(theta[k + 1], jn.spec.mu);
            }
            let m_f = self.friction_moments[k];
            let g0 = tensions[k] * self.options.arm.arm_and_slope(&j.spec.geometry, 0.0).0 + c;
            if g0.abs() <= m_f {
                // Below break-away (or unloaded): the joint stays straight.
                theta[k] = 0.0;
                continue;
            }
            // The joint slides in the direction of g(0); friction opposes it with M_f.
            let dir = g0.signum();
            let rhs = dir * m_f - c;
            // Solve q(θ) = T a(θ) − M_R(θ) − rhs = 0 on the side θ·dir > 0.
            let q = |th: f64| {
                tensions[k] * self.options.arm.arm_and_slope(&j.spec.geometry, th).0
                    - j.tube.moment_n_mm(th, j.spec.mu)
                    - rhs
            };
            let newton = guess.and_then(|g| g.get(k).copied()).and_then(|x0| {
                newton_root(
                    |th| {
                        let (a, da) = self.options.arm.arm_and_slope(&j.spec.geometry, th);
                        let (m, dm) = j.tube.moment_and_slope(th, j.spec.mu);
                        (tensions[k] * a - m - rhs, tensions[k] * da - dm)
                    },
                    x0,
                )
            });
            theta[k] = match newton.filter(|t| t * dir > 0.0) {
                Some(t) => t,
                None => scalar_root(q)?,
            };
        }
        Some(theta)
    }
}

/// Sensitivities of the residuals to the physical parameters (see
/// [`VirtualWork::parameter_jacobian`]); rows are joints.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterJacobian {
    /// ∂rᵢ/∂μⱼ (N·mm per N/mm²).
    pub d_mu: DMatrix<f64>,
    /// ∂rᵢ/∂ΔT (N·mm per N).
    pub d_tension_loss: Vec<f64>,
    /// ∂rᵢ/∂(r_f·sin atan μ_R) (N·mm per mm).
    pub d_friction_arm: Vec<f64>,
}

/// What the joint friction does at a solution (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case", tag = "state")]
pub enum FrictionState {
    /// No friction moment acts on this joint (μ_R = 0, or no load on it).
    None,
    /// The joint has broken away and slides; friction opposes its motion with M_f,i.
    Sliding,
    /// The joint is held straight: the driving moment is within the break-away moment.
    Held {
        /// |gᵢ(θ)| at the solution (N·mm).
        driving_moment_n_mm: f64,
        /// Break-away moment M_f,i (N·mm).
        break_away_n_mm: f64,
    },
}

impl FrictionState {
    /// True for [`FrictionState::Held`].
    pub fn is_held(&self) -> bool {
        matches!(self, FrictionState::Held { .. })
    }
}

/// Friction moment at joint `k` for a driving moment `g` (N·mm), break-away `m_f` and angle `th`.
#[inline]
fn friction_moment(g: f64, m_f: f64, th: f64) -> f64 {
    if th > 0.0 {
        m_f
    } else if th < 0.0 {
        -m_f
    } else {
        g.clamp(-m_f, m_f)
    }
}

/// Newton's method on (q, q') from `x0`, accepted only if it converges to |q| ≤ 1e-13 within
/// 30 steps and stays inside [−π, π]; the caller falls back to bracketing otherwise.
fn newton_root(f: impl Fn(f64) -> (f64, f64), x0: f64) -> Option<f64> {
    let mut x = x0;
    for _ in 0..30 {
        let (q, dq) = f(x);
        if !q.is_finite() || !dq.is_finite() || dq == 0.0 {
            return None;
        }
        let step = q / dq;
        x -= step;
        if x.abs() > PI {
            return None;
        }
        // Quadratic convergence: once the step is negligible the residual after it is of the
        // order q·step, so no further evaluation is needed.
        if step.abs() < 1e-13 * x.abs().max(1.0) && q.abs() <= 1e-9 {
            return Some(x);
        }
    }
    None
}

/// Root of a function that is positive/negative at 0 and turns as |θ| grows: steps out from 0
/// by doubling toward the side where the sign changes, then refines with Brent's method.
fn scalar_root(q: impl Fn(f64) -> f64) -> Option<f64> {
    let q0 = q(0.0);
    if q0 == 0.0 {
        return Some(0.0);
    }
    // q > 0 means the tendon wins: the root lies at positive θ.
    let dir = if q0 > 0.0 { 1.0 } else { -1.0 };
    let mut lo: f64 = 0.0;
    let mut step = 0.02;
    loop {
        let hi = (lo.abs() + step).min(PI) * dir;
        let qh = q(hi);
        if !qh.is_finite() {
            return None;
        }
        if qh.signum() != q0.signum() {
            let (a, b) = if dir > 0.0 { (lo, hi) } else { (hi, lo) };
            return brent_root(&q, a, b, 1e-13, 200).ok().map(|r| r.x);
        }
        if hi.abs() >= PI {
            return None;
        }
        lo = hi;
        step *= 2.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(n: usize, l: f64, coupling: Coupling) -> VirtualWork {
        VirtualWork::uniform(
            n,
            ModuleGeometry::nominal(l),
            0.91,
            Loads::default(),
            Friction::none(),
            VwOptions {
                coupling,
                ..Default::default()
            },
        )
        .unwrap()
    }

    #[test]
    fn back_substitution_zeroes_the_residuals() {
        for coupling in [Coupling::Printed, Coupling::Uncoupled] {
            let m = model(3, 6.0, coupling);
            let th = m.back_substitution(8.0).unwrap();
            let mut r = vec![0.0; 3];
            m.residuals(8.0, &th, &mut r);
            assert!(r.iter().all(|x| x.abs() < 1e-9), "{coupling:?}: {r:?}");
        }
    }

    #[test]
    fn warm_started_newton_matches_bracketing() {
        let m = model(3, 6.0, Coupling::Printed);
        let cold = m.back_substitution(8.0).unwrap();
        let warm = m
            .back_substitution_from(8.0, Some(&[0.1, 0.1, 0.1]))
            .unwrap();
        for (a, b) in cold.iter().zip(&warm) {
            assert!((a - b).abs() < 1e-11, "{cold:?} vs {warm:?}");
        }
    }

    #[test]
    fn parameter_jacobian_matches_finite_differences() {
        let loads = Loads {
            vertebra_weight_n: 0.01,
            ..Loads::default()
        };
        let th = [0.3, 0.2, 0.15];
        let build = |mus: [f64; 3], loss: f64, arm: f64, c: Coupling| {
            let joints = mus
                .iter()
                .map(|&mu| VwJoint {
                    geometry: ModuleGeometry::nominal(6.0),
                    mu,
                })
                .collect();
            VirtualWork::new(
                joints,
                loads,
                Friction::effective(loss, arm),
                VwOptions {
                    coupling: c,
                    ..Default::default()
                },
            )
            .unwrap()
        };
        for c in [Coupling::Printed, Coupling::Uncoupled] {
            let (mus, loss, arm) = ([0.5, 0.8, 1.1], 0.3, 0.2);
            let pj = build(mus, loss, arm, c).parameter_jacobian(7.0, &th);
            let (jt, pj2) = build(mus, loss, arm, c).linearization(7.0, &th);
            let mut jt_ref = nalgebra::DMatrix::zeros(3, 3);
            build(mus, loss, arm, c).jacobian(7.0, &th, &mut jt_ref);
            assert!(
                (jt - jt_ref).norm() < 1e-12 && pj2 == pj,
                "linearization agrees"
            );
            let res = |m: &VirtualWork| {
                let mut r = vec![0.0; 3];
                m.residuals(7.0, &th, &mut r);
                r
            };
            let h = 1e-6;
            for j in 0..3 {
                let (mut up, mut dn) = (mus, mus);
                up[j] += h;
                dn[j] -= h;
                let (a, b) = (res(&build(up, loss, arm, c)), res(&build(dn, loss, arm, c)));
                for k in 0..3 {
                    let fd = (a[k] - b[k]) / (2.0 * h);
                    assert!((pj.d_mu[(k, j)] - fd).abs() < 1e-6, "{c:?} dμ[{k},{j}]");
                }
            }
            let (a, b) = (
                res(&build(mus, loss + h, arm, c)),
                res(&build(mus, loss - h, arm, c)),
            );
            let (e, f) = (
                res(&build(mus, loss, arm + h, c)),
                res(&build(mus, loss, arm - h, c)),
            );
            for k in 0..3 {
                assert!((pj.d_tension_loss[k] - (a[k] - b[k]) / (2.0 * h)).abs() < 1e-6);
                assert!((pj.d_friction_arm[k] - (e[k] - f[k]) / (2.0 * h)).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn printed_coupling_bends_the_base_most() {
        let th = model(3, 3.0, Coupling::Printed)
            .back_substitution(10.0)
            .unwrap();
        assert!(th[0] > th[1] && th[1] > th[2], "{th:?}");
        let un = model(3, 3.0, Coupling::Uncoupled)
            .back_substitution(10.0)
            .unwrap();
        assert!(
            (un[0] - un[2]).abs() < 1e-10,
            "identical uncoupled joints bend alike: {un:?}"
        );
    }

    #[test]
    fn rejects_empty_chain_and_bad_friction() {
        let e = VirtualWork::new(
            vec![],
            Loads::default(),
            Friction::none(),
            Default::default(),
        );
        assert!(e.unwrap_err().to_string().contains("joints"));
        let f = Friction {
            mu_r: -0.1,
            ..Friction::none()
        };
        let e = VirtualWork::uniform(
            1,
            ModuleGeometry::nominal(3.0),
            1.0,
            Loads::default(),
            f,
            Default::default(),
        );
        assert!(e.unwrap_err().to_string().contains("mu_r = -0.1"));
        let e = VirtualWork::uniform(
            1,
            ModuleGeometry::nominal(3.0),
            f64::NAN,
            Loads::default(),
            Friction::none(),
            Default::default(),
        );
        assert!(e.unwrap_err().to_string().contains("mu = NaN"));
    }

    #[test]
    fn joint_friction_is_constant_per_eq_3_27() {
        let f = Friction {
            mu_r: 1.0,
            joint_friction_radius_mm: 0.5,
            ..Friction::none()
        };
        let loads = Loads {
            vertebra_weight_n: 1e-3,
            ..Loads::default()
        };
        let m = VirtualWork::uniform(
            2,
            ModuleGeometry::nominal(3.0),
            1.0,
            loads,
            f,
            Default::default(),
        )
        .unwrap();
        let s = (1.0f64).atan().sin();
        assert!((m.friction_moments()[0] - 2.0 * 1e-3 * 0.5 * s).abs() < 1e-15);
        assert!((m.friction_moments()[1] - 1e-3 * 0.5 * s).abs() < 1e-15);
    }
}
