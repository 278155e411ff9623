//! Module geometry and loads, with the dissertation's nominal values.

use super::error::{length_mm, positive, MechanicsError, Result};
use serde::{Deserialize, Serialize};

/// Geometry of one module: two vertebrae joined by a snap-in joint inside an elastic tube.
///
/// Nominal values (Table 2.2 and Section 3.3.2): l_v = 5 mm, d = 3 mm, D = 4 mm, r_T = 1 mm,
/// l₁ = l₂ = L/2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModuleGeometry {
    /// Lower pivot link length l₁ (mm).
    pub l1_mm: f64,
    /// Upper pivot link length l₂ (mm); the tendon attaches at height l₂ on the distal vertebra.
    pub l2_mm: f64,
    /// Vertebra cylindrical length l_v (mm).
    pub vertebra_length_mm: f64,
    /// Vertebra outer diameter d (mm), equal to the tube's inner diameter.
    pub vertebra_diameter_mm: f64,
    /// Tube outer diameter D (mm).
    pub tube_outer_diameter_mm: f64,
    /// Tendon offset r_T from the module's axis (mm).
    pub tendon_offset_mm: f64,
}

impl ModuleGeometry {
    /// The nominal module of Table 2.2 with joint length `joint_length_mm` split equally.
    pub fn nominal(joint_length_mm: f64) -> Self {
        ModuleGeometry {
            l1_mm: joint_length_mm / 2.0,
            l2_mm: joint_length_mm / 2.0,
            vertebra_length_mm: 5.0,
            vertebra_diameter_mm: 3.0,
            tube_outer_diameter_mm: 4.0,
            tendon_offset_mm: 1.0,
        }
    }

    /// The module of joint length `length_mm` split equally, unless `l1_mm` or `l2_mm` replaces
    /// a half, with the dimensions `dims`; validated (without both links the length must be
    /// finite and > 0).
    pub fn from_links(
        length_mm: f64,
        l1_mm: Option<f64>,
        l2_mm: Option<f64>,
        dims: &ModuleDimensions,
    ) -> Result<Self> {
        let half = length_mm / 2.0;
        let g = ModuleGeometry {
            l1_mm: l1_mm.unwrap_or(half),
            l2_mm: l2_mm.unwrap_or(half),
            ..dims.geometry(length_mm)
        };
        if l1_mm.is_none() && l2_mm.is_none() {
            positive("length_mm", length_mm)?;
        }
        g.validate()?;
        Ok(g)
    }

    /// Joint length L = l₁ + l₂ (mm), the bent length of the tube.
    pub fn joint_length_mm(&self) -> f64 {
        self.l1_mm + self.l2_mm
    }

    /// Tube wall thickness t = (D − d)/2 (mm).
    pub fn wall_mm(&self) -> f64 {
        0.5 * (self.tube_outer_diameter_mm - self.vertebra_diameter_mm)
    }

    /// Tube inner radius r_c = d/2 (mm).
    pub fn inner_radius_mm(&self) -> f64 {
        0.5 * self.vertebra_diameter_mm
    }

    /// Checks every parameter; the error names the first offending one.
    pub fn validate(&self) -> Result<()> {
        length_mm("l1_mm", self.l1_mm)?;
        length_mm("l2_mm", self.l2_mm)?;
        length_mm("vertebra_length_mm", self.vertebra_length_mm)?;
        length_mm("vertebra_diameter_mm", self.vertebra_diameter_mm)?;
        length_mm("tube_outer_diameter_mm", self.tube_outer_diameter_mm)?;
        length_mm("tendon_offset_mm", self.tendon_offset_mm)?;
        if self.tube_outer_diameter_mm <= self.vertebra_diameter_mm {
            return Err(MechanicsError::Inconsistent {
                name_a: "tube_outer_diameter_mm",
                value_a: self.tube_outer_diameter_mm,
                name_b: "vertebra_diameter_mm",
                value_b: self.vertebra_diameter_mm,
                expected: "the tube's outer diameter D must exceed its inner diameter d",
            });
        }
        if self.tendon_offset_mm > self.inner_radius_mm() {
            return Err(MechanicsError::Inconsistent {
                name_a: "tendon_offset_mm",
                value_a: self.tendon_offset_mm,
                name_b: "vertebra_diameter_mm",
                value_b: self.vertebra_diameter_mm,
                expected: "the tendon must run inside the vertebra: r_T ≤ d/2",
            });
        }
        Ok(())
    }
}

/// The dimensions of a module that do not depend on its joint length — what a bench rig's
/// `[module]` table gives. With a joint length L they make a [`ModuleGeometry`] with
/// l₁ = l₂ = L/2 ([`ModuleDimensions::geometry`]). Default: Table 2.2's nominal module.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModuleDimensions {
    /// Vertebra cylindrical length l_v (mm).
    pub vertebra_length_mm: f64,
    /// Vertebra outer diameter d = the tube's inner diameter (mm).
    pub vertebra_diameter_mm: f64,
    /// Tube outer diameter D (mm).
    pub tube_outer_diameter_mm: f64,
    /// Tendon offset r_T from the module's axis (mm).
    pub tendon_offset_mm: f64,
}

impl Default for ModuleDimensions {
    fn default() -> Self {
        let g = ModuleGeometry::nominal(1.0);
        ModuleDimensions {
            vertebra_length_mm: g.vertebra_length_mm,
            vertebra_diameter_mm: g.vertebra_diameter_mm,
            tube_outer_diameter_mm: g.tube_outer_diameter_mm,
            tendon_offset_mm: g.tendon_offset_mm,
        }
    }
}

impl ModuleDimensions {
    /// The geometry of a joint of length `length_mm`, split equally (l₁ = l₂ = L/2).
    pub fn geometry(&self, length_mm: f64) -> ModuleGeometry {
        ModuleGeometry {
            l1_mm: length_mm / 2.0,
            l2_mm: length_mm / 2.0,
            vertebra_length_mm: self.vertebra_length_mm,
            vertebra_diameter_mm: self.vertebra_diameter_mm,
            tube_outer_diameter_mm: self.tube_outer_diameter_mm,
            tendon_offset_mm: self.tendon_offset_mm,
        }
    }

    /// Checks every dimension (as [`ModuleGeometry::validate`] does); the error names the first
    /// offending one.
    pub fn validate(&self) -> Result<()> {
        self.geometry(1.0).validate()
    }

    /// True for Table 2.2's nominal module.
    pub fn is_nominal(&self) -> bool {
        *self == ModuleDimensions::default()
    }

    /// One line for reports: "l_v 5 mm, d 3 mm, D 4 mm, r_T 1 mm, l₁ = l₂ = L/2 (Table 2.2)".
    pub fn describe(&self) -> String {
        format!(
            "l_v {} mm, d {} mm, D {} mm, r_T {} mm, l₁ = l₂ = L/2{}",
            self.vertebra_length_mm,
            self.vertebra_diameter_mm,
            self.tube_outer_diameter_mm,
            self.tendon_offset_mm,
            if self.is_nominal() {
                " (Table 2.2)"
            } else {
                ""
            }
        )
    }
}

/// Direction of gravity relative to the bend, for the vertebra-weight moment (Eq 3.23c, M_W).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Gravity {
    /// Weight moment neglected, as in the dissertation after Section 3.3.2 (≈ 0.03 % of T).
    #[default]
    Neglected,
    /// Gravity along −ŷ of the base frame: the weight helps the bend (Fig 3.8's "assisted").
    Assisting,
    /// Gravity along +ŷ: the weight opposes the bend.
    Opposing,
}

impl Gravity {
    /// +1, −1 or 0 multiplying W·h·sin φ.
    pub fn sign(self) -> f64 {
        match self {
            Gravity::Neglected => 0.0,
            Gravity::Assisting => 1.0,
            Gravity::Opposing => -1.0,
        }
    }
}

/// External loads on a module.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Loads {
    /// Weight of one vertebra W (N). Section 3.3.2: W = 0.30 mN (29 mg).
    pub vertebra_weight_n: f64,
    /// How gravity acts on the bend.
    pub gravity: Gravity,
    /// Tip contact force F_C (N), default 0; acts along the distal vertebra's axis at its rim
    /// r_FC = d/2 (Table 2.7) and opposes the bend.
    pub contact_force_n: f64,
}

impl Default for Loads {
    fn default() -> Self {
        Loads {
            vertebra_weight_n: VERTEBRA_WEIGHT_N,
            gravity: Gravity::Neglected,
            contact_force_n: 0.0,
        }
    }
}

/// Vertebra weight stated in Section 3.3.2: "W = 0.30 mN (29 mg)".
pub const VERTEBRA_WEIGHT_N: f64 = 0.30e-3;

impl Loads {
    /// The loads of vertebra weight `vertebra_weight_n` (N), `gravity` and tip contact force
    /// `contact_force_n` (N), checked ([`Loads::validate`]).
    pub fn checked(
        vertebra_weight_n: f64,
        gravity: Gravity,
        contact_force_n: f64,
    ) -> Result<Loads> {
        let l = Loads {
            vertebra_weight_n,
            gravity,
            contact_force_n,
        };
        l.validate()?;
        Ok(l)
    }

    /// Checks the loads.
    pub fn validate(&self) -> Result<()> {
        use super::error::{at_most, MAX_LOAD_N};
        at_most(
            "vertebra_weight_n",
            self.vertebra_weight_n,
            MAX_LOAD_N,
            "must be between 0 and 100 N (MAX_LOAD_N: a vertebra weighs 0.3 mN)",
        )?;
        at_most(
            "contact_force_n",
            self.contact_force_n,
            MAX_LOAD_N,
            "must be between 0 and 100 N (MAX_LOAD_N: the bench's tendon carries ≤ 15 N)",
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nominal_is_valid_and_splits_the_joint() {
        let g = ModuleGeometry::nominal(6.0);
        g.validate().unwrap();
        assert_eq!(g.l1_mm, 3.0);
        assert_eq!(g.joint_length_mm(), 6.0);
        assert_eq!(g.wall_mm(), 0.5);
    }

    #[test]
    fn dimensions_default_to_table_2_2_and_split_the_joint() {
        let d = ModuleDimensions::default();
        assert_eq!(d.geometry(6.0), ModuleGeometry::nominal(6.0));
        assert!(d.is_nominal() && d.describe().contains("(Table 2.2)"));
        let d = ModuleDimensions {
            vertebra_length_mm: 4.0,
            tendon_offset_mm: 1.2,
            ..d
        };
        let g = d.geometry(8.0);
        assert_eq!((g.l1_mm, g.l2_mm, g.tendon_offset_mm), (4.0, 4.0, 1.2));
        assert!(!d.is_nominal() && d.describe().starts_with("l_v 4 mm"));
        let bad = ModuleDimensions {
            tendon_offset_mm: 2.0,
            ..d
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("tendon_offset_mm = 2"));
    }

    #[test]
    fn rejects_bad_values_naming_the_parameter() {
        let mut g = ModuleGeometry::nominal(3.0);
        g.l2_mm = -1.0;
        let e = g.validate().unwrap_err().to_string();
        assert!(e.contains("l2_mm") && e.contains("-1"), "{e}");
        let mut g = ModuleGeometry::nominal(3.0);
        g.tube_outer_diameter_mm = 3.0;
        let e = g.validate().unwrap_err().to_string();
        assert!(e.contains("tube_outer_diameter_mm"), "{e}");
        let mut g = ModuleGeometry::nominal(3.0);
        g.tendon_offset_mm = 1.6;
        let e = g.validate().unwrap_err().to_string();
        assert!(e.contains("tendon_offset_mm = 1.6"), "{e}");
        let mut g = ModuleGeometry::nominal(3.0);
        g.vertebra_length_mm = f64::NAN;
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("vertebra_length_mm"));
    }
}
