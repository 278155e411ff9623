//! Inverse kinematics: damped least squares (Eqs 3.13–3.15) with joint limits, to a point on the
//! bladder wall with the sensor normal to it (Section 3.2).
//!
//! # Method
//! Each iteration solves Δq = J_wᵀ (J_w J_wᵀ + η I)⁻¹ e (Eq 3.13) and updates q ← q + Δq
//! (Eq 3.14), with the damping of Eq 3.15, η = ½ eᵀe (Sugihara's Levenberg–Marquardt choice),
//! times a step-control factor λ ≥ 1 and plus a small floor so the system stays regular at the
//! solution. A step that does not reduce |e| is rejected and λ is raised (×4); an accepted step
//! lowers it (÷2, not below 1) — the textbook Levenberg–Marquardt safeguard, which Eq 3.15 alone
//! lacks.
//!
//! - **Error** e = [p_d − p ; ℓ·r] (mm): r is the rotation vector (axis-angle, rad) of the
//!   orientation error, so there is no Euler singularity anywhere; ℓ
//!   ([`IkSettings::orientation_scale_mm_per_rad`]) weighs one radian against ℓ millimetres.
//!   For an [`Orientation::Axis`] goal r takes the sensor axis x̂ onto the desired direction along
//!   the shortest arc and the roll about x̂ is left free (the 6-variable robot is then redundant
//!   by one); for [`Orientation::Frame`] r = log(R_d Rᵀ).
//! - **Jacobian** the analytic geometric one ([`Robot::jacobian`]); for an axis goal its angular
//!   rows are projected onto the plane ⟂ x̂ (roll does not move the axis).
//! - **Joint limits** a step is clamped into the limits; a joint sitting on a limit whose step
//!   points outwards is removed from that step's least-squares problem (its column zeroed) and
//!   the step recomputed, so the other joints take up the motion instead of stalling.
//! - **Success** |p_d − p| ≤ `tolerance_mm` and orientation error ≤ `tolerance_deg` (the angle
//!   of r, in degrees). Anything else — iteration limit, a stalled step — comes back as an
//!   [`IkReport`] with `converged = false`, the residuals and the reason; never as a panic or an
//!   error.
//!
//! # Conventions
//! q is in internal units (rad, mm); the sensor axis is the end-effector frame's x̂ (along the
//! last link, out of the tip). A wall goal asks x̂ to point along the wall's **outward** normal:
//! the sensor pushes into the wall, so the contact force it measures acts along the inward
//! normal. (Table 3.4's desired ζ for motion A has x̂ along the inward normal — the tip would come
//! from outside the bladder — and its evaluated pose points the other way: E_ζ = 3.14 rad.)

use super::bladder::Ellipsoid;
use super::error::{positive, KinematicsError, Result};
use super::fk::{manipulability, Pose};
use super::robot::Robot;
use super::rotation::{rotation_vector, vector_to_vector};
use nalgebra::{Matrix3, Matrix6, Matrix6xX, Vector3, Vector6};
use serde::Serialize;

/// What the end-effector orientation must be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Orientation {
    /// Position only.
    Free,
    /// Sensor axis x̂ along this unit vector; roll free.
    Axis(Vector3<f64>),
    /// The whole frame.
    Frame(Matrix3<f64>),
}

/// An IK goal in {B}.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkGoal {
    /// Desired position of the end-effector origin in {B} (mm).
    pub position_mm: Vector3<f64>,
    /// What the orientation must be.
    pub orientation: Orientation,
}

impl IkGoal {
    /// A wall contact: `p` must lie on the wall ([`Ellipsoid::check_target`]); the sensor axis
    /// is the outward normal there.
    pub fn on_wall(bladder: &Ellipsoid, p: Vector3<f64>) -> Result<IkGoal> {
        bladder.check_target(&p)?;
        Ok(IkGoal {
            position_mm: p,
            orientation: Orientation::Axis(bladder.outward_normal(&p)),
        })
    }
}

/// Solver settings; [`IkSettings::validate`] checks them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IkSettings {
    /// Position tolerance (mm).
    pub tolerance_mm: f64,
    /// Orientation tolerance (degrees, angle of the axis-angle error).
    pub tolerance_deg: f64,
    /// Iterations allowed (accepted plus rejected steps).
    pub max_iterations: usize,
    /// ℓ: millimetres of position error worth one radian of orientation error.
    pub orientation_scale_mm_per_rad: f64,
    /// Damping floor added to Eq 3.15's ½eᵀe (mm²).
    pub damping_floor_mm2: f64,
    /// Record every accepted iterate (joints, errors, det J, manipulability).
    pub record_path: bool,
}

impl Default for IkSettings {
    fn default() -> Self {
        IkSettings {
            tolerance_mm: 0.01,
            tolerance_deg: 0.01,
            max_iterations: 500,
            orientation_scale_mm_per_rad: 20.0,
            damping_floor_mm2: 1e-6,
            record_path: false,
        }
    }
}

impl IkSettings {
    /// Checks that the tolerances, ℓ and the damping floor are finite and > 0 and that at least one
    /// iteration is allowed.
    pub fn validate(&self) -> Result<()> {
        positive("tolerance_mm", self.tolerance_mm)?;
        positive("tolerance_deg", self.tolerance_deg)?;
        positive(
            "orientation_scale_mm_per_rad",
            self.orientation_scale_mm_per_rad,
        )?;
        positive("damping_floor_mm2", self.damping_floor_mm2)?;
        if self.max_iterations == 0 {
            return Err(KinematicsError::InvalidParameter {
                name: "max_iterations",
                value: 0.0,
                expected: "must be ≥ 1",
            });
        }
        Ok(())
    }
}

/// Why a solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Termination {
    /// Both tolerances met.
    Converged,
    /// `max_iterations` used up.
    IterationLimit,
    /// No step reduces the error any more (a local minimum, a joint-limit corner or an
    /// unreachable target).
    Stalled,
}

impl Termination {
    /// One line for reports.
    pub fn describe(self) -> &'static str {
        match self {
            Termination::Converged => "tolerance met",
            Termination::IterationLimit => "iteration limit reached",
            Termination::Stalled => {
                "stalled: no step reduces the error (local minimum or joint limits)"
            }
        }
    }
}

/// How a solve ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IkReport {
    /// Both tolerances met (`termination` is [`Termination::Converged`]).
    pub converged: bool,
    /// Why the solve stopped.
    pub termination: Termination,
    /// Iterations used (accepted and rejected steps).
    pub iterations: usize,
    /// |p_d − p| at the returned joints (mm).
    pub position_error_mm: f64,
    /// Orientation error at the returned joints (degrees; 0 for a position-only goal).
    pub orientation_error_deg: f64,
    /// Variables sitting on a limit at the end.
    pub at_limits: Vec<String>,
}

/// One accepted iterate of a recorded IK path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathPoint {
    /// Iteration number of the iterate (accepted and rejected steps counted).
    pub iteration: usize,
    /// Joints in internal units (rad, mm).
    pub q: Vec<f64>,
    /// |p_d − p| at the iterate (mm).
    pub position_error_mm: f64,
    /// Orientation error at the iterate (°).
    pub orientation_error_deg: f64,
    /// det J at the iterate (Eq 3.18; `None` unless J is 6 × 6).
    pub det_j: Option<f64>,
    /// Yoshikawa's manipulability w at the iterate (Eq 3.17).
    pub yoshikawa: f64,
    /// Wall-contact task manipulability (see [`super::fk::Manipulability`]).
    pub task_yoshikawa: f64,
}

/// Joints found, with the report and (optionally) the path.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joints in internal units (rad, mm), within the limits.
    pub q: Vec<f64>,
    /// End-effector pose at `q`, in {B}.
    pub pose: Pose,
    /// How the solve ended.
    pub report: IkReport,
    /// The accepted iterates (empty unless [`IkSettings::record_path`]).
    pub path: Vec<PathPoint>,
}

struct Residual {
    e: Vector6<f64>,
    position_mm: f64,
    angle_rad: f64,
}

fn residual(goal: &IkGoal, pose: &Pose, scale: f64) -> Residual {
    let ep = goal.position_mm - pose.position_mm;
    let r = match goal.orientation {
        Orientation::Free => Vector3::zeros(),
        Orientation::Axis(n) => {
            let y = pose.rotation.column(1).into_owned();
            vector_to_vector(&pose.tool_axis(), &n, &y)
        }
        Orientation::Frame(rd) => rotation_vector(&(rd * pose.rotation.transpose())),
    };
    let e = Vector6::new(ep.x, ep.y, ep.z, scale * r.x, scale * r.y, scale * r.z);
    Residual {
        e,
        position_mm: ep.norm(),
        angle_rad: r.norm(),
    }
}

/// J_w: the Jacobian in the residual's units (angular rows × ℓ, projected for an axis goal),
/// written into `w`.
fn weighted_into(
    goal: &IkGoal,
    pose: &Pose,
    j: &Matrix6xX<f64>,
    scale: f64,
    w: &mut Matrix6xX<f64>,
) {
    w.copy_from(j);
    let proj = match goal.orientation {
        Orientation::Free => Matrix3::zeros(),
        Orientation::Axis(_) => {
            let x = pose.tool_axis();
            (Matrix3::identity() - x * x.transpose()) * scale
        }
        Orientation::Frame(_) => Matrix3::identity() * scale,
    };
    for c in 0..j.ncols() {
        let om = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
        let p = proj * om;
        for k in 0..3 {
            w[(k + 3, c)] = p[k];
        }
    }
}

/// Eq 3.13: Δq = J_wᵀ (J_w J_wᵀ + η I)⁻¹ e, with the columns of `locked` joints treated as zero
/// (their Δq is 0). Writes Δq into `dq`.
fn dls_step(jw: &Matrix6xX<f64>, e: &Vector6<f64>, eta: f64, locked: &[bool], dq: &mut [f64]) {
    let mut a = Matrix6::identity() * eta;
    for (c, &l) in locked.iter().enumerate() {
        if !l {
            let col = jw.fixed_view::<6, 1>(0, c);
            a += col * col.transpose();
        }
    }
    let y = match a.cholesky() {
        Some(ch) => ch.solve(e),
        None => a.lu().solve(e).unwrap_or_else(Vector6::zeros),
    };
    for (c, d) in dq.iter_mut().enumerate() {
        *d = if locked[c] {
            0.0
        } else {
            jw.fixed_view::<6, 1>(0, c).dot(&y)
        };
    }
}

/// Solves the IK from `q0` (internal units; clamped into the limits first).
///
/// Errors only for invalid inputs (wrong length, non-finite start, invalid settings or goal);
/// non-convergence is a report.
pub fn solve(
    robot: &Robot,
    goal: &IkGoal,
    q0: &[f64],
    settings: &IkSettings,
) -> Result<IkSolution> {
    settings.validate()?;
    check_start_and_goal(robot, goal, q0)?;
    let tol_rad = settings.tolerance_deg.to_radians();
    let mut it = Iteration::start(robot, goal, q0, settings.orientation_scale_mm_per_rad);
    let mut path = Vec::new();
    if settings.record_path {
        path.push(it.path_point(0));
    }
    let mut termination = Termination::IterationLimit;
    let mut iterations = 0;
    while iterations < settings.max_iterations {
        if it.res.position_mm <= settings.tolerance_mm && it.res.angle_rad <= tol_rad {
            termination = Termination::Converged;
            break;
        }
        iterations += 1;
        weighted_into(goal, &it.pose, &it.j, it.scale, &mut it.jw);
        let eta = (0.5 * it.res.e.norm_squared() + settings.damping_floor_mm2) * it.lambda;
        it.step_within_limits(eta);
        if it.try_step() {
            it.lambda = (it.lambda * 0.5).max(1.0);
            if settings.record_path {
                path.push(it.path_point(iterations));
            }
        } else {
            it.lambda *= 4.0;
            if it.lambda > 1e12 {
                termination = Termination::Stalled;
                break;
            }
        }
    }
    let Iteration { q, pose, res, .. } = it;
    if termination == Termination::IterationLimit
        && res.position_mm <= settings.tolerance_mm
        && res.angle_rad <= tol_rad
    {
        termination = Termination::Converged;
    }
    let at_limits = robot
        .variables
        .iter()
        .zip(&q)
        .filter(|(v, &x)| x <= v.min || x >= v.max)
        .map(|(v, _)| v.name.clone())
        .collect();
    Ok(IkSolution {
        q,
        pose,
        report: IkReport {
            converged: termination == Termination::Converged,
            termination,
            iterations,
            position_error_mm: res.position_mm,
            orientation_error_deg: res.angle_rad.to_degrees(),
            at_limits,
        },
        path,
    })
}

/// The input errors of [`solve`]: wrong length or non-finite start, non-finite goal position.
fn check_start_and_goal(robot: &Robot, goal: &IkGoal, q0: &[f64]) -> Result<()> {
    robot.check_len(q0.len())?;
    if let Some((i, v)) = q0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        let var = &robot.variables[i];
        return Err(KinematicsError::InvalidJoint {
            name: var.name.clone(),
            value: *v,
            unit: var.unit(),
            expected: "start value must be finite".into(),
        });
    }
    let p = goal.position_mm;
    if !p.iter().all(|v| v.is_finite()) {
        return Err(KinematicsError::InvalidTarget {
            x_mm: p.x,
            y_mm: p.y,
            z_mm: p.z,
            reason: "coordinates must be finite".into(),
        });
    }
    Ok(())
}

/// The state of the damped least-squares iteration: the current joints with their pose,
/// Jacobian and residual, the step-control factor λ, and the work buffers of a step.
struct Iteration<'a> {
    robot: &'a Robot,
    goal: &'a IkGoal,
    /// ℓ, mm per radian of orientation error.
    scale: f64,
    q: Vec<f64>,
    j: Matrix6xX<f64>,
    pose: Pose,
    res: Residual,
    lambda: f64,
    /// J_w of the current joints.
    jw: Matrix6xX<f64>,
    locked: Vec<bool>,
    dq: Vec<f64>,
    q_try: Vec<f64>,
    j_try: Matrix6xX<f64>,
}

impl<'a> Iteration<'a> {
    /// The iteration at `q0` clamped into the limits, λ = 1.
    fn start(robot: &'a Robot, goal: &'a IkGoal, q0: &[f64], scale: f64) -> Iteration<'a> {
        let n = robot.dof();
        let mut q = q0.to_vec();
        robot.clamp(&mut q);
        let mut j = Matrix6xX::zeros(n);
        let j_try = Matrix6xX::zeros(n);
        let jw = Matrix6xX::zeros(n);
        let pose = robot.jacobian_into(&q, &mut j);
        let res = residual(goal, &pose, scale);
        Iteration {
            robot,
            goal,
            scale,
            q,
            j,
            pose,
            res,
            lambda: 1.0,
            jw,
            locked: vec![false; n],
            dq: vec![0.0; n],
            q_try: vec![0.0; n],
            j_try,
        }
    }

    /// The path point of the current joints, numbered `iteration`.
    fn path_point(&self, iteration: usize) -> PathPoint {
        let m = manipulability(&self.j, Some(&self.pose.tool_axis()));
        PathPoint {
            iteration,
            q: self.q.to_vec(),
            position_error_mm: self.res.position_mm,
            orientation_error_deg: self.res.angle_rad.to_degrees(),
            det_j: m.det_j,
            yoshikawa: m.yoshikawa,
            task_yoshikawa: m.task_yoshikawa.unwrap_or(f64::NAN),
        }
    }

    /// The step Δq of damping `eta` into `dq`, recomputed with every joint that sits on a limit
    /// and would step outwards locked, until no more joints lock.
    fn step_within_limits(&mut self, eta: f64) {
        let n = self.q.len();
        let (q, locked, dq) = (&self.q, &mut self.locked, &mut self.dq);
        locked.iter_mut().for_each(|l| *l = false);
        dls_step(&self.jw, &self.res.e, eta, locked, dq);
        for _ in 0..n {
            let mut changed = false;
            for c in 0..n {
                let var = &self.robot.variables[c];
                let at_min = q[c] <= var.min && dq[c] < 0.0;
                let at_max = q[c] >= var.max && dq[c] > 0.0;
                if !locked[c] && (at_min || at_max) {
                    locked[c] = true;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
            dls_step(&self.jw, &self.res.e, eta, locked, dq);
        }
    }

    /// Tries q + Δq (clamped into the limits) and keeps it when it lowers |e|; whether it did.
    fn try_step(&mut self) -> bool {
        for c in 0..self.q.len() {
            self.q_try[c] = self.q[c] + self.dq[c];
        }
        self.robot.clamp(&mut self.q_try);
        let pose_t = self.robot.jacobian_into(&self.q_try, &mut self.j_try);
        let res_t = residual(self.goal, &pose_t, self.scale);
        if res_t.e.norm_squared() < self.res.e.norm_squared() {
            std::mem::swap(&mut self.q, &mut self.q_try);
            std::mem::swap(&mut self.j, &mut self.j_try);
            self.pose = pose_t;
            self.res = res_t;
            true
        } else {
            false
        }
    }
}

/// Result of [`solve_multistart`].
#[derive(Debug, Clone, PartialEq)]
pub struct MultiStartSolution {
    /// The solution returned: the first converged one, else the one with the smallest weighted
    /// residual.
    pub solution: IkSolution,
    /// Index into the start list of the returned solution.
    pub start: usize,
    /// Starts tried.
    pub starts_tried: usize,
    /// Iterations over every start tried.
    pub total_iterations: usize,
}

/// Tries `starts` in order and returns the first converged solution, or the one with the
/// smallest weighted residual when none converges.
pub fn solve_multistart(
    robot: &Robot,
    goal: &IkGoal,
    starts: &[Vec<f64>],
    settings: &IkSettings,
) -> Result<MultiStartSolution> {
    let mut best: Option<(f64, MultiStartSolution)> = None;
    let mut total = 0;
    let scale = settings.orientation_scale_mm_per_rad;
    for (i, s) in starts.iter().enumerate() {
        let sol = solve(robot, goal, s, settings)?;
        total += sol.report.iterations;
        let cost = sol.report.position_error_mm.powi(2)
            + (scale * sol.report.orientation_error_deg.to_radians()).powi(2);
        let converged = sol.report.converged;
        let cand = MultiStartSolution {
            solution: sol,
            start: i,
            starts_tried: i + 1,
            total_iterations: total,
        };
        if converged {
            return Ok(cand);
        }
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            best = Some((cost, cand));
        }
    }
    let (_, mut b) = best.ok_or(KinematicsError::InvalidParameter {
        name: "starts",
        value: 0.0,
        expected: "need at least one start",
    })?;
    b.starts_tried = starts.len();
    b.total_iterations = total;
    Ok(b)
}

/// The default start list (boundary units: D_p mm, angles deg), first Table 3.4's initial pose
/// (D_p = 10 mm, all angles 0), then a fixed spread over the base yaw θ_R1, the pitch θ_P and the
/// bend θ, so that wall regions the first start cannot reach from the straight pose get a
/// chance. Deterministic: a grid run gives the same answer every time.
pub const DEFAULT_STARTS_DISPLAY: [[f64; 6]; 9] = [
    [10.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [40.0, 0.0, 45.0, 0.0, 0.0, 0.0],
    [40.0, 90.0, 45.0, 0.0, 0.0, 0.0],
    [40.0, 180.0, 45.0, 0.0, 0.0, 0.0],
    [40.0, -90.0, 45.0, 0.0, 0.0, 0.0],
    [20.0, 0.0, 30.0, 0.0, 0.0, 180.0],
    [20.0, 90.0, 30.0, 0.0, 0.0, 180.0],
    [20.0, 180.0, 30.0, 0.0, 0.0, 180.0],
    [20.0, -90.0, 30.0, 0.0, 0.0, 180.0],
];

/// [`DEFAULT_STARTS_DISPLAY`] in internal units for a robot with Table 3.4's joint order; for a
/// robot with another number of joints, its zero vector and mid-range vector.
pub fn default_starts(robot: &Robot) -> Vec<Vec<f64>> {
    if robot.dof() == 6 {
        DEFAULT_STARTS_DISPLAY
            .iter()
            .filter_map(|s| robot.q_from_display(s).ok())
            .map(|mut q| {
                robot.clamp(&mut q);
                q
            })
            .collect()
    } else {
        let mut zero = vec![0.0; robot.dof()];
        robot.clamp(&mut zero);
        let mid = robot
            .variables
            .iter()
            .map(|v| 0.5 * (v.min + v.max))
            .collect();
        vec![zero, mid]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reaches_an_fk_pose_and_reports_unreachable() {
        let r = Robot::bundled();
        let q_true = r
            .q_from_display(&[30.0, 20.0, 15.0, -10.0, 30.0, 60.0])
            .unwrap();
        let p = r.fk(&q_true);
        let goal = IkGoal {
            position_mm: p.position_mm,
            orientation: Orientation::Axis(p.tool_axis()),
        };
        let q0 = r
            .q_from_display(&super::super::motions::INITIAL_Q_DISPLAY)
            .unwrap();
        let s = solve(&r, &goal, &q0, &IkSettings::default()).unwrap();
        assert!(s.report.converged, "{:?}", s.report);
        assert!(s.report.position_error_mm <= 0.01 && s.report.orientation_error_deg <= 0.01);
        // 500 mm away: a report, not a panic.
        let far = IkGoal {
            position_mm: Vector3::new(500.0, 0.0, 0.0),
            orientation: Orientation::Free,
        };
        let s = solve(&r, &far, &q0, &IkSettings::default()).unwrap();
        assert!(
            !s.report.converged && s.report.position_error_mm > 300.0,
            "{:?}",
            s.report
        );
        assert!(r.check_limits(&s.q).is_ok());
        // NaN start is an input error naming the joint.
        let mut bad = q0.clone();
        bad[2] = f64::NAN;
        let e = solve(&r, &goal, &bad, &IkSettings::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("theta_P") && e.contains("NaN"), "{e}");
    }
}
