//! The bladder wall as an ellipsoid (Section 3.1.1): description file, surface normals, the
//! on-wall check for IK targets and the wall grid.
//!
//! # Conventions
//! The ellipsoid is axis-aligned in {B}: (x/a)² + (y/b)² + (z/c)² = 1 about `centre_mm`, with
//! a, b, c half the length (x), width (y) and height (z). Wall points are parameterised by
//! azimuth φ (from +x towards +y) and elevation ψ (from the xy-plane towards +z), both in
//! degrees at the boundary: p = centre + (a cos ψ cos φ, b cos ψ sin φ, c sin ψ).

use super::error::{line_of, KinematicsError, Result};
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

/// The nominal bladder of Section 3.1.1, bundled into the binary.
pub const BUNDLED_BLADDER_TOML: &str = include_str!("../../datasets/robot/bladder.toml");
/// The file name errors in [`BUNDLED_BLADDER_TOML`] are reported under.
pub const BUNDLED_BLADDER_NAME: &str = "datasets/robot/bladder.toml (bundled)";

/// Largest distance (mm) between an IK target and the wall before the target is rejected: Table
/// 3.4's desired points are printed to 0.01 mm and lie within 0.15 mm of the wall.
pub const ON_WALL_TOLERANCE_MM: f64 = 0.5;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BladderFile {
    name: String,
    #[serde(default)]
    #[allow(dead_code)]
    source: Option<String>,
    length_mm: Spanned<f64>,
    width_mm: Spanned<f64>,
    height_mm: Spanned<f64>,
    #[serde(default)]
    centre_mm: Option<Spanned<Vec<f64>>>,
}

/// An axis-aligned ellipsoid.
#[derive(Debug, Clone, PartialEq)]
pub struct Ellipsoid {
    /// The description's `name`.
    pub name: String,
    /// Semi-axes (a, b, c) along x, y, z of {B} (mm): half the length, width and height.
    pub semi_axes_mm: Vector3<f64>,
    /// Centre of the ellipsoid in {B} (mm).
    pub centre_mm: Vector3<f64>,
}

/// A point of the wall with its outward unit normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallPoint {
    /// Azimuth φ (°, from +x towards +y).
    pub azimuth_deg: f64,
    /// Elevation ψ (°, from the xy-plane towards +z).
    pub elevation_deg: f64,
    /// Position on the wall in {B} (mm).
    pub position_mm: Vector3<f64>,
    /// Outward unit normal of the wall at the point, in {B}.
    pub outward_normal: Vector3<f64>,
}

impl Ellipsoid {
    /// The bundled nominal bladder (93 × 96 × 82 mm).
    pub fn bundled() -> Ellipsoid {
        Ellipsoid::from_toml_str(BUNDLED_BLADDER_TOML, BUNDLED_BLADDER_NAME)
            .expect("bundled bladder description is valid")
    }

    /// Reads a bladder description (TOML: `name`, `length_mm`, `width_mm`, `height_mm`, optional
    /// `centre_mm`).
    pub fn from_file(path: &Path) -> Result<Ellipsoid> {
        let file = path.display().to_string();
        let text = crate::input::read_to_string(path).map_err(|e| KinematicsError::Io {
            file: file.clone(),
            message: e.to_string(),
        })?;
        Ellipsoid::from_toml_str(&text, &file)
    }

    /// Parses a bladder description; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Ellipsoid> {
        let raw: BladderFile = toml::from_str(text).map_err(|e| KinematicsError::Parse {
            file: file.to_string(),
            line: e.span().map_or(0, |s| line_of(text, s.start)),
            message: e.message().trim().to_string(),
        })?;
        let dim = |v: &Spanned<f64>, key: &str| -> Result<f64> {
            let x = *v.get_ref();
            if x.is_finite() && x > 0.0 && x < 1e4 {
                Ok(x)
            } else {
                Err(KinematicsError::InvalidValue {
                    file: file.into(),
                    line: line_of(text, v.span().start),
                    key: key.into(),
                    value: format!("{x}"),
                    expected: "must be a finite length > 0 mm".into(),
                })
            }
        };
        let semi = Vector3::new(
            dim(&raw.length_mm, "length_mm")? / 2.0,
            dim(&raw.width_mm, "width_mm")? / 2.0,
            dim(&raw.height_mm, "height_mm")? / 2.0,
        );
        let centre = match &raw.centre_mm {
            None => Vector3::zeros(),
            Some(c) => {
                let v = c.get_ref();
                if v.len() != 3 || !v.iter().all(|x| x.is_finite()) {
                    return Err(KinematicsError::InvalidValue {
                        file: file.into(),
                        line: line_of(text, c.span().start),
                        key: "centre_mm".into(),
                        value: format!("{v:?}"),
                        expected: "must be three finite numbers [x, y, z]".into(),
                    });
                }
                Vector3::new(v[0], v[1], v[2])
            }
        };
        Ok(Ellipsoid {
            name: raw.name,
            semi_axes_mm: semi,
            centre_mm: centre,
        })
    }

    /// Outward unit normal at (or nearest to) `p`: ∇[(x/a)² + (y/b)² + (z/c)²] normalised.
    pub fn outward_normal(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let d = p - self.centre_mm;
        let s = self.semi_axes_mm;
        Vector3::new(d.x / (s.x * s.x), d.y / (s.y * s.y), d.z / (s.z * s.z)).normalize()
    }

    /// Signed Euclidean distance of `p` from the wall (mm), positive outside: the nearest wall
    /// point is p_s,i = p_i a_i² / (a_i² + t) with t the root of Σ (p_i a_i / (a_i² + t))² = 1,
    /// found by Brent's method (monotone in t on t > −min a_i²).
    pub fn distance_mm(&self, p: &Vector3<f64>) -> f64 {
        let d = p - self.centre_mm;
        let a2 = self.semi_axes_mm.component_mul(&self.semi_axes_mm);
        let h = |t: f64| {
            (0..3)
                .map(|i| (d[i] * self.semi_axes_mm[i] / (a2[i] + t)).powi(2))
                .sum::<f64>()
                - 1.0
        };
        let f0 = h(0.0);
        if f0 == 0.0 {
            return 0.0;
        }
        let amin2 = a2.min();
        let (lo, hi) = if f0 > 0.0 {
            (0.0, (d.norm() + self.semi_axes_mm.max()).powi(2) * 4.0)
        } else {
            // Inside: the root lies in (−min a², 0); at the centre every boundary point of the
            // shortest semi-axis is nearest.
            if h(-amin2 * (1.0 - 1e-12)) <= 0.0 {
                return -self.semi_axes_mm.min();
            }
            (-amin2 * (1.0 - 1e-12), 0.0)
        };
        let t = match crate::numeric::brent_root(h, lo, hi, 1e-12, 200) {
            Ok(r) => r.x,
            Err(_) => return f64::NAN,
        };
        let ps = Vector3::from_fn(|i, _| d[i] * a2[i] / (a2[i] + t));
        (d - ps).norm().copysign(f0)
    }

    /// Checks an IK target: finite and within [`ON_WALL_TOLERANCE_MM`] of the wall.
    pub fn check_target(&self, p: &Vector3<f64>) -> Result<()> {
        let bad = |reason: String| KinematicsError::InvalidTarget {
            x_mm: p.x,
            y_mm: p.y,
            z_mm: p.z,
            reason,
        };
        if !p.iter().all(|v| v.is_finite()) {
            return Err(bad("coordinates must be finite".into()));
        }
        let dist = self.distance_mm(p);
        if dist.is_nan() || dist.abs() > ON_WALL_TOLERANCE_MM {
            let s = self.semi_axes_mm * 2.0;
            return Err(bad(format!(
                "{:.3} mm {} the bladder wall ({}: {} × {} × {} mm): targets must lie on the wall within {} mm",
                dist.abs(),
                if dist > 0.0 { "outside" } else { "inside" },
                self.name,
                s.x,
                s.y,
                s.z,
                ON_WALL_TOLERANCE_MM
            )));
        }
        Ok(())
    }

    /// The wall point at azimuth/elevation (degrees).
    pub fn point(&self, azimuth_deg: f64, elevation_deg: f64) -> WallPoint {
        let (sp, cp) = azimuth_deg.to_radians().sin_cos();
        let (se, ce) = elevation_deg.to_radians().sin_cos();
        let s = self.semi_axes_mm;
        let p = self.centre_mm + Vector3::new(s.x * ce * cp, s.y * ce * sp, s.z * se);
        WallPoint {
            azimuth_deg,
            elevation_deg,
            position_mm: p,
            outward_normal: self.outward_normal(&p),
        }
    }

    /// A grid of `n_elevation × n_azimuth` wall points at cell centres: azimuth (k + ½)·360°/n,
    /// elevation −90° + (i + ½)·180°/n (the poles are not sampled twice).
    pub fn grid(&self, n_elevation: usize, n_azimuth: usize) -> Vec<WallPoint> {
        let mut out = Vec::with_capacity(n_elevation * n_azimuth);
        for i in 0..n_elevation {
            let el = -90.0 + (i as f64 + 0.5) * 180.0 / n_elevation as f64;
            for k in 0..n_azimuth {
                let az = -180.0 + (k as f64 + 0.5) * 360.0 / n_azimuth as f64;
                out.push(self.point(az, el));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_bladder_and_normals() {
        let e = Ellipsoid::bundled();
        assert_eq!(e.semi_axes_mm, Vector3::new(46.5, 48.0, 41.0));
        let top = e.point(0.0, 90.0);
        assert!((top.position_mm.z - 41.0).abs() < 1e-12);
        assert!((top.outward_normal - Vector3::z()).norm() < 1e-12);
        for w in e.grid(5, 7) {
            assert!(e.distance_mm(&w.position_mm).abs() < 1e-9);
        }
        // Table 3.4's desired point of motion A lies on the wall within 0.15 mm.
        assert!(e.check_target(&Vector3::new(9.49, 2.08, 40.01)).is_ok());
        let off = e
            .check_target(&Vector3::new(0.0, 0.0, 30.0))
            .unwrap_err()
            .to_string();
        assert!(
            off.contains("11.000 mm inside") && off.contains("(0, 0, 30)"),
            "{off}"
        );
        assert!(e
            .check_target(&Vector3::new(f64::NAN, 0.0, 0.0))
            .unwrap_err()
            .to_string()
            .contains("finite"));
    }
}
