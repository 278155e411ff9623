//! Forward kinematics (Craig's modified DH, Eq 3.1), the geometric Jacobian and the singularity
//! and manipulability measures (Eqs 3.17–3.18).
//!
//! One row's transform is ^{i−1}_iT = Rx(α_{i−1}) Tx(a_{i−1}) Rz(θᵢ) Tz(dᵢ), so
//! R_i = R_{i−1} Rx(α) Rz(θ) and p_i = p_{i−1} + a·x_{i−1} + d·z_i. The chain is accumulated
//! column by column (no 4×4 products), which keeps one FK of the 12-row robot well under a
//! microsecond.
//!
//! The Jacobian is the analytic geometric one: for a revolute row driven by q_j with
//! θ = offset + s·q_j (s = 1, or 1/n for a continuum joint) column j gains s·[z_i × (p_e − p_i); z_i];
//! for a prismatic row it gains [z_i; 0]. Rows 0–2 are the linear velocity (mm per rad or per mm),
//! rows 3–5 the angular velocity (rad per rad or per mm) of the end-effector frame in {B}.
//! Eq 3.11's analytic Jacobian J_A = diag(I, A(ζ)⁻¹) J differs from it by det A = sin β (ZYZ), so
//! det J_A = det J / sin β; the geometric one is used because it has no Euler singularity.

use super::robot::{Drive, Robot};
use nalgebra::{Matrix3, Matrix6, Matrix6xX, Vector3};
use serde::Serialize;

/// Position and orientation of a frame in the base frame {B}.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Columns are the frame's x̂, ŷ, ẑ in {B}.
    pub rotation: Matrix3<f64>,
    /// Origin of the frame in {B} (mm).
    pub position_mm: Vector3<f64>,
}

impl Pose {
    /// The base frame {B} itself: no rotation, origin at {B}'s.
    pub fn identity() -> Pose {
        Pose {
            rotation: Matrix3::identity(),
            position_mm: Vector3::zeros(),
        }
    }
    /// The sensor axis: the end-effector frame's x̂ (along the last link, pointing out of the tip).
    pub fn tool_axis(&self) -> Vector3<f64> {
        self.rotation.column(0).into_owned()
    }
}

#[inline]
fn step(
    rot: &mut Matrix3<f64>,
    pos: &mut Vector3<f64>,
    row: &super::robot::Row,
    theta: f64,
    d: f64,
) {
    let x0 = rot.column(0).into_owned();
    let y0 = rot.column(1).into_owned();
    let z0 = rot.column(2).into_owned();
    let (sa, ca) = (row.sin_alpha, row.cos_alpha);
    let y1 = y0 * ca + z0 * sa;
    let z1 = z0 * ca - y0 * sa;
    let (st, ct) = theta.sin_cos();
    let xn = x0 * ct + y1 * st;
    let yn = y1 * ct - x0 * st;
    *pos += x0 * row.a_mm + z1 * d;
    rot.set_column(0, &xn);
    rot.set_column(1, &yn);
    rot.set_column(2, &z1);
}

#[inline]
fn joint_values(row: &super::robot::Row, q: &[f64]) -> (f64, f64) {
    match row.drive {
        Drive::Fixed => (row.theta_rad, row.d_mm),
        Drive::Revolute { var, scale } => (row.theta_rad + scale * q[var], row.d_mm),
        Drive::Prismatic { var } => (row.theta_rad, row.d_mm + q[var]),
    }
}

impl Robot {
    /// End-effector pose for joint vector `q` (internal units: rad, mm). `q.len()` must equal
    /// [`Robot::dof`] (checked in debug builds; use [`Robot::q_from_display`] on user input).
    pub fn fk(&self, q: &[f64]) -> Pose {
        debug_assert_eq!(q.len(), self.dof());
        let mut rot = Matrix3::identity();
        let mut pos = Vector3::zeros();
        for row in &self.rows {
            let (t, d) = joint_values(row, q);
            step(&mut rot, &mut pos, row, t, d);
        }
        Pose {
            rotation: rot,
            position_mm: pos,
        }
    }

    /// Every frame of the chain: {B} first, then the frame after each row (len = rows + 1).
    pub fn frames(&self, q: &[f64]) -> Vec<Pose> {
        debug_assert_eq!(q.len(), self.dof());
        let mut out = Vec::with_capacity(self.rows.len() + 1);
        let mut rot = Matrix3::identity();
        let mut pos = Vector3::zeros();
        out.push(Pose {
            rotation: rot,
            position_mm: pos,
        });
        for row in &self.rows {
            let (t, d) = joint_values(row, q);
            step(&mut rot, &mut pos, row, t, d);
            out.push(Pose {
                rotation: rot,
                position_mm: pos,
            });
        }
        out
    }

    /// End-effector pose and the 6 × dof geometric Jacobian at `q` (see the module docs).
    pub fn jacobian(&self, q: &[f64]) -> (Pose, Matrix6xX<f64>) {
        let mut j = Matrix6xX::zeros(self.dof());
        let pose = self.jacobian_into(q, &mut j);
        (pose, j)
    }

    /// As [`Robot::jacobian`], writing into `j` (6 × dof) without allocating. One pass: column j
    /// accumulates ω_j = Σ s·z_i and b_j = Σ s·(z_i × p_i) over its rows; at the end
    /// v_j = ω_j × p_e − b_j = Σ s·z_i × (p_e − p_i).
    pub fn jacobian_into(&self, q: &[f64], j: &mut Matrix6xX<f64>) -> Pose {
        debug_assert_eq!(q.len(), self.dof());
        debug_assert_eq!(j.ncols(), self.dof());
        j.fill(0.0);
        let mut rot = Matrix3::identity();
        let mut pos = Vector3::zeros();
        for row in &self.rows {
            let (t, d) = joint_values(row, q);
            step(&mut rot, &mut pos, row, t, d);
            match row.drive {
                Drive::Revolute { var, scale } => {
                    let z = rot.column(2).into_owned() * scale;
                    let b = z.cross(&pos);
                    for k in 0..3 {
                        j[(k, var)] += b[k];
                        j[(k + 3, var)] += z[k];
                    }
                }
                Drive::Prismatic { var } => {
                    // Linear part only; kept apart from b by the sign flip below.
                    let z = rot.column(2).into_owned();
                    for k in 0..3 {
                        j[(k, var)] -= z[k];
                    }
                }
                Drive::Fixed => {}
            }
        }
        for c in 0..self.dof() {
            let w = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
            let b = Vector3::new(j[(0, c)], j[(1, c)], j[(2, c)]);
            let v = w.cross(&pos) - b;
            for k in 0..3 {
                j[(k, c)] = v[k];
            }
        }
        Pose {
            rotation: rot,
            position_mm: pos,
        }
    }
}

/// Singular values below this fraction of the largest count as zero in [`Manipulability::rank`].
pub const RANK_TOLERANCE: f64 = 1e-9;

/// Singularity and manipulability measures of a Jacobian (Eqs 3.17–3.18).
///
/// For Table 3.1's robot the four hyper-spherical axes (rows 1, 2, 4, 5: a = d = 0 after row 1)
/// all pass through one point, so their four Jacobian columns span only three dimensions: the
/// 6 × 6 Jacobian has rank ≤ 5 at *every* configuration and det J = 0 identically (what is
/// printed is round-off, ~1e-13). The measure that means something for wall palpation is the
/// task manipulability of the five constrained directions (position and the sensor axis's two
/// tilt directions): [`Manipulability::task_yoshikawa`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Manipulability {
    /// det J for a square (6 × 6) Jacobian, else None (Eq 3.18's singularity measure).
    pub det_j: Option<f64>,
    /// Yoshikawa's w = √det(J Jᵀ) (Eq 3.17); = |det J| when J is square (Eq 3.18). For fewer
    /// than 6 joints √det(Jᵀ J) is reported instead.
    pub yoshikawa: f64,
    /// Numerical rank of J (singular values above [`RANK_TOLERANCE`] × the largest).
    pub rank: usize,
    /// Smallest singular value of J (mm or rad per joint unit).
    pub min_singular_value: f64,
    /// √det(J_t J_tᵀ) of the 5 × n wall-contact task Jacobian J_t = [J_v; e₁ᵀJ_ω; e₂ᵀJ_ω], with
    /// e₁, e₂ ⟂ the sensor axis (units mm³·rad² per joint units); None when not asked for.
    pub task_yoshikawa: Option<f64>,
}

/// Computes [`Manipulability`] of a geometric Jacobian (units mm and rad); with `tool_axis`
/// also the wall-contact task manipulability.
pub fn manipulability(j: &Matrix6xX<f64>, tool_axis: Option<&Vector3<f64>>) -> Manipulability {
    let n = j.ncols();
    let det_j = (n == 6).then(|| {
        let m: Matrix6<f64> = Matrix6::from_iterator(j.iter().copied());
        m.determinant()
    });
    let yoshikawa = if n >= 6 {
        (j * j.transpose()).determinant().max(0.0).sqrt()
    } else {
        (j.transpose() * j).determinant().max(0.0).sqrt()
    };
    let sv = j.clone().svd(false, false).singular_values;
    let smax = sv.max();
    let rank = sv.iter().filter(|&&s| s > RANK_TOLERANCE * smax).count();
    let min_singular_value = if n >= 6 {
        sv.min()
    } else {
        sv.iter().copied().fold(f64::INFINITY, f64::min)
    };
    let task_yoshikawa = tool_axis.map(|x| {
        let x = x.normalize();
        let helper = if x.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let e1 = x.cross(&helper).normalize();
        let e2 = x.cross(&e1);
        let mut t = nalgebra::DMatrix::<f64>::zeros(5, n);
        for c in 0..n {
            let w = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
            for k in 0..3 {
                t[(k, c)] = j[(k, c)];
            }
            t[(3, c)] = e1.dot(&w);
            t[(4, c)] = e2.dot(&w);
        }
        if n >= 5 {
            (&t * t.transpose()).determinant().max(0.0).sqrt()
        } else {
            (t.transpose() * &t).determinant().max(0.0).sqrt()
        }
    });
    Manipulability {
        det_j,
        yoshikawa,
        rank,
        min_singular_value,
        task_yoshikawa,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_pose_points_up_the_bladder_axis() {
        let r = Robot::bundled();
        let p = r.fk(&[0.0; 6]);
        // d₁ = −41, 5 links of 8 mm along +z: tip at z = −1.
        assert!(
            (p.position_mm - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12,
            "{}",
            p.position_mm
        );
        assert!((p.tool_axis() - Vector3::z()).norm() < 1e-12);
        let f = r.frames(&[0.0; 6]);
        assert_eq!(f.len(), 13);
        assert!((f[12].position_mm - p.position_mm).norm() < 1e-15);
    }

    #[test]
    fn spherical_base_makes_the_6x6_jacobian_rank_5() {
        let r = Robot::bundled();
        for q in [
            [37.0, 0.4, -0.3, 0.2, 1.1, -0.9],
            [10.0, 0.0, 0.0, 0.0, 0.0, 0.5],
        ] {
            let (p, j) = r.jacobian(&q);
            let m = manipulability(&j, Some(&p.tool_axis()));
            assert_eq!(m.rank, 5, "{m:?}");
            let wt = m.task_yoshikawa.unwrap();
            assert!(
                m.det_j.unwrap().abs() < 1e-9 && m.yoshikawa < 1e-6 * wt,
                "{m:?}"
            );
            assert!(m.task_yoshikawa.unwrap() > 1e-3, "{m:?}");
        }
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let r = Robot::bundled();
        let q = [37.0, 0.4, -0.3, 0.2, 1.1, -0.9];
        let (p0, j) = r.jacobian(&q);
        assert!((p0.position_mm - r.fk(&q).position_mm).norm() < 1e-12);
        let h = 1e-6;
        for c in 0..6 {
            let (mut a, mut b) = (q, q);
            a[c] += h;
            b[c] -= h;
            let (pa, pb) = (r.fk(&a), r.fk(&b));
            let dv = (pa.position_mm - pb.position_mm) / (2.0 * h);
            let dr = (pa.rotation - pb.rotation) / (2.0 * h) * p0.rotation.transpose();
            let dw = Vector3::new(dr[(2, 1)], dr[(0, 2)], dr[(1, 0)]);
            for k in 0..3 {
                assert!(
                    (dv[k] - j[(k, c)]).abs() < 1e-6,
                    "v[{k}] col {c}: {} vs {}",
                    dv[k],
                    j[(k, c)]
                );
                assert!((dw[k] - j[(k + 3, c)]).abs() < 1e-6, "ω[{k}] col {c}");
            }
        }
    }
}
