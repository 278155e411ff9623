//! Orientation representations: ZYZ Euler angles (Eqs 3.6–3.8, with their singular cases), ZYX
//! Euler angles (MATLAB `rotm2eul`'s default, the convention of Table 3.4's ζ columns) and the
//! singularity-free axis-angle (rotation vector) used by the inverse kinematics.
//!
//! All functions take and return **radians**; R is a proper rotation matrix (columns are the
//! rotated frame's axes in the reference frame).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// sin β below this is treated as the ZYZ singularity β = 0 or π (Eqs 3.7–3.8).
pub const ZYZ_SINGULAR_SIN: f64 = 1e-10;
/// cos β below this is treated as the ZYX singularity β = ±90°.
pub const ZYX_SINGULAR_COS: f64 = 1e-10;

/// Z(α)–Y(β)–Z(γ) Euler angles of R, R = Rz(α) Ry(β) Rz(γ), β ∈ [0, π] (Eq 3.6 after Craig).
/// When sin β = 0 the angles are not unique and the dissertation's cases apply: β = 0 → (0, 0,
/// atan2(−r12, r11)) (Eq 3.7), β = π → (0, π, atan2(r12, −r11)) (Eq 3.8).
pub fn zyz_from_matrix(r: &Matrix3<f64>) -> [f64; 3] {
    let sb = (r[(2, 0)].powi(2) + r[(2, 1)].powi(2)).sqrt();
    let beta = sb.atan2(r[(2, 2)]);
    if sb > ZYZ_SINGULAR_SIN {
        let alpha = (r[(1, 2)] / sb).atan2(r[(0, 2)] / sb);
        let gamma = (r[(2, 1)] / sb).atan2(-r[(2, 0)] / sb);
        [alpha, beta, gamma]
    } else if r[(2, 2)] > 0.0 {
        [0.0, 0.0, (-r[(0, 1)]).atan2(r[(0, 0)])]
    } else {
        [0.0, std::f64::consts::PI, r[(0, 1)].atan2(-r[(0, 0)])]
    }
}

/// R = Rz(α) Ry(β) Rz(γ).
pub fn matrix_from_zyz(a: [f64; 3]) -> Matrix3<f64> {
    rot_z(a[0]) * rot_y(a[1]) * rot_z(a[2])
}

/// Z(α)–Y(β)–X(γ) Euler angles, R = Rz(α) Ry(β) Rx(γ), β ∈ [−π/2, π/2] (MATLAB `rotm2eul(R)`).
/// At cos β = 0 (gimbal lock) γ is set to 0 and α carries the remaining rotation.
pub fn zyx_from_matrix(r: &Matrix3<f64>) -> [f64; 3] {
    let cb = (r[(0, 0)].powi(2) + r[(1, 0)].powi(2)).sqrt();
    let beta = (-r[(2, 0)]).atan2(cb);
    if cb > ZYX_SINGULAR_COS {
        [r[(1, 0)].atan2(r[(0, 0)]), beta, r[(2, 1)].atan2(r[(2, 2)])]
    } else {
        [(-r[(0, 1)]).atan2(r[(1, 1)]), beta, 0.0]
    }
}

/// R = Rz(α) Ry(β) Rx(γ).
pub fn matrix_from_zyx(a: [f64; 3]) -> Matrix3<f64> {
    rot_z(a[0]) * rot_y(a[1]) * rot_x(a[2])
}

/// Rotation vector (axis · angle, angle ∈ [0, π]) of R; robust near 0 and near π
/// (via the unit quaternion, Shepperd's method in nalgebra).
pub fn rotation_vector(r: &Matrix3<f64>) -> Vector3<f64> {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    q.scaled_axis()
}

/// Angle (rad) of the rotation taking R_a to R_b: |log(R_b R_aᵀ)|.
pub fn angle_between(r_a: &Matrix3<f64>, r_b: &Matrix3<f64>) -> f64 {
    rotation_vector(&(r_b * r_a.transpose())).norm()
}

/// Rotation vector taking unit vector `from` onto unit vector `to` along the shortest arc;
/// for antiparallel vectors the axis is any unit vector ⟂ `from` (`fallback` projected).
pub fn vector_to_vector(
    from: &Vector3<f64>,
    to: &Vector3<f64>,
    fallback: &Vector3<f64>,
) -> Vector3<f64> {
    let c = from.cross(to);
    let s = c.norm();
    let angle = s.atan2(from.dot(to));
    if s > 1e-12 {
        c * (angle / s)
    } else if angle < 1.0 {
        Vector3::zeros()
    } else {
        let mut axis = fallback - from * from.dot(fallback);
        if axis.norm() < 1e-9 {
            axis = from.cross(&Vector3::x());
            if axis.norm() < 1e-9 {
                axis = from.cross(&Vector3::y());
            }
        }
        axis.normalize() * angle
    }
}

/// Rotation about x by `t` (rad), right-handed.
pub fn rot_x(t: f64) -> Matrix3<f64> {
    let (s, c) = t.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
/// Rotation about y by `t` (rad), right-handed.
pub fn rot_y(t: f64) -> Matrix3<f64> {
    let (s, c) = t.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
/// Rotation about z by `t` (rad), right-handed.
pub fn rot_z(t: f64) -> Matrix3<f64> {
    let (s, c) = t.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn close(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
        (a - b).abs().max()
    }

    #[test]
    fn zyz_round_trip_and_singular_cases() {
        for &(a, b, g) in &[(0.3, 1.2, -2.0), (-3.0, 0.01, 1.0), (2.0, 3.1, -0.5)] {
            let r = matrix_from_zyz([a, b, g]);
            let e = zyz_from_matrix(&r);
            assert!(close(&matrix_from_zyz(e), &r) < 1e-12, "{e:?}");
            assert!((e[0] - a).abs() < 1e-9 && (e[1] - b).abs() < 1e-9 && (e[2] - g).abs() < 1e-9);
        }
        // β = 0: only α + γ is defined; Eq 3.7 puts it all in γ.
        let r = matrix_from_zyz([0.4, 0.0, 0.3]);
        let e = zyz_from_matrix(&r);
        assert_eq!((e[0], e[1]), (0.0, 0.0));
        assert!((e[2] - 0.7).abs() < 1e-12, "{e:?}");
        // β = π: Eq 3.8, γ = atan2(r12, −r11) = γ − α.
        let r = matrix_from_zyz([0.4, PI, 0.9]);
        let e = zyz_from_matrix(&r);
        assert_eq!((e[0], e[1]), (0.0, PI));
        assert!(close(&matrix_from_zyz(e), &r) < 1e-12);
    }

    #[test]
    fn zyx_round_trip_and_gimbal_lock() {
        let r = matrix_from_zyx([0.2, -1.1, 2.5]);
        let e = zyx_from_matrix(&r);
        assert!(
            (e[0] - 0.2).abs() < 1e-12 && (e[1] + 1.1).abs() < 1e-12 && (e[2] - 2.5).abs() < 1e-12
        );
        let r = matrix_from_zyx([0.3, PI / 2.0, 0.2]);
        let e = zyx_from_matrix(&r);
        assert!(close(&matrix_from_zyx(e), &r) < 1e-9, "{e:?}");
    }

    #[test]
    fn rotation_vector_is_robust_near_pi() {
        for &t in &[0.0, 1e-9, 0.5, PI - 1e-9, PI] {
            let axis = Vector3::new(1.0, -2.0, 0.5).normalize();
            let r = *Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), t).matrix();
            let v = rotation_vector(&r);
            assert!((v.norm() - t).abs() < 1e-7, "θ={t}: {}", v.norm());
        }
        let a = Vector3::z();
        let v = vector_to_vector(&a, &(-a), &Vector3::x());
        assert!((v.norm() - PI).abs() < 1e-12 && v.dot(&a).abs() < 1e-12);
    }
}
