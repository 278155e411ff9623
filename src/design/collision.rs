//! Self-collision of two vertebrae across one joint (Section 2.5.2, Eqs 2.4–2.5).
//!
//! Fig 2.34 (the points' definition) is not in the text; this is the reconstruction used.
//! Joint frame: pivot (pin) at the origin, ŷ along the proximal vertebra A's axis, the tendon at
//! x = −r_T, and a positive bend θ turning the distal vertebra B counter-clockwise (towards the
//! tendon), as in [`crate::mechanics`]. A's top face lies l₁ below the pivot, B's bottom face l₂
//! above it (before rotation); both vertebrae have diameter d. On the bending side:
//! - A₂ = (−d/2, −l₁), the leading corner of A's top face;
//! - B₁ = R(θ)·(−d/2, l₂) and B₂ = R(θ)·(d/2, l₂), the ends of B's bottom-face edge.
//!
//! Eq 2.4 states that A₂ lies on the line of B's edge: with A₂ measured from B₁ (the only
//! reading under which the printed slope equality says that), Eq 2.5 is
//! g₁ = (A₂ − B₁)_y (B₂ − B₁)_x − (A₂ − B₁)_x (B₂ − B₁)_y, negative while A₂ is clear of B's face
//! and zero at contact. At θ = 90° it reduces to g₁ = −d (l₂ − d/2): the nominal 3 mm module
//! (l₂ = 1.5 = d/2) touches exactly at 90°, and any l₂ > d/2 is collision-free there.

/// Coordinates (mm) of the collision points at bend angle `theta_rad`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollisionPoints {
    /// A₂, the leading corner of the proximal vertebra A's top face (x, y).
    pub a2: [f64; 2],
    /// B₁, the bending-side end of the distal vertebra B's bottom-face edge (x, y).
    pub b1: [f64; 2],
    /// B₂, the other end of B's bottom-face edge (x, y).
    pub b2: [f64; 2],
}

/// The collision points A₂, B₁, B₂ in the joint frame (see the module docs) for vertebra diameter
/// d, face distances l₁, l₂ from the pivot (mm) and bend θ (rad).
pub fn collision_points(
    vertebra_diameter_mm: f64,
    l1_mm: f64,
    l2_mm: f64,
    theta_rad: f64,
) -> CollisionPoints {
    let r = vertebra_diameter_mm / 2.0;
    let (s, c) = theta_rad.sin_cos();
    let rot = |x: f64, y: f64| [x * c - y * s, x * s + y * c];
    CollisionPoints {
        a2: [-r, -l1_mm],
        b1: rot(-r, l2_mm),
        b2: rot(r, l2_mm),
    }
}

/// Eq 2.5's g₁ (mm²): < 0 collision-free, 0 at contact, > 0 penetrating.
pub fn g1_collision(p: &CollisionPoints) -> f64 {
    let ax = p.a2[0] - p.b1[0];
    let ay = p.a2[1] - p.b1[1];
    let bx = p.b2[0] - p.b1[0];
    let by = p.b2[1] - p.b1[1];
    ay * bx - ax * by
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn nominal_module_touches_at_90_degrees() {
        let g = |l2: f64, th: f64| g1_collision(&collision_points(3.0, 1.5, l2, th));
        assert!(g(1.5, 0.0) < 0.0);
        assert!(g(1.5, FRAC_PI_2).abs() < 1e-12);
        assert!(g(1.5, FRAC_PI_2 + 0.05) > 0.0);
        // Closed form at 90°: −d (l₂ − d/2).
        assert!((g(7.11, FRAC_PI_2) + 3.0 * (7.11 - 1.5)).abs() < 1e-12);
        assert!(g(1.2, FRAC_PI_2) > 0.0);
    }
}
