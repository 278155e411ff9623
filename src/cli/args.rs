//! Argument groups shared by several subcommands, and the value-list syntax.

use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use tendon_bench::mechanics::{
    Gravity, Loads, ModuleDimensions, ModuleGeometry, MomentPrefactor, TendonArm,
};
use tendon_bench::output::{write_atomic, Format, Table};

/// The module dimensions that do not depend on the joint length (defaults: Table 2.2's nominal
/// module). The same flags as a rig.toml's `[module]`.
#[derive(Debug, Clone, Args)]
pub struct DimensionArgs {
    /// Vertebra cylindrical length l_v (mm).
    #[arg(value_parser = finite_f64, long, default_value_t = 5.0, allow_negative_numbers = true)]
    pub vertebra_length_mm: f64,
    /// Vertebra diameter d = tube inner diameter (mm).
    #[arg(value_parser = finite_f64, long, default_value_t = 3.0, allow_negative_numbers = true)]
    pub vertebra_diameter_mm: f64,
    /// Tube outer diameter D (mm).
    #[arg(value_parser = finite_f64, long, default_value_t = 4.0, allow_negative_numbers = true)]
    pub tube_outer_diameter_mm: f64,
    /// Tendon offset r_T from the axis (mm).
    #[arg(value_parser = finite_f64, long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub tendon_offset_mm: f64,
}

impl DimensionArgs {
    /// The validated dimensions.
    pub fn dimensions(&self) -> Result<ModuleDimensions> {
        let d = ModuleDimensions {
            vertebra_length_mm: self.vertebra_length_mm,
            vertebra_diameter_mm: self.vertebra_diameter_mm,
            tube_outer_diameter_mm: self.tube_outer_diameter_mm,
            tendon_offset_mm: self.tendon_offset_mm,
        };
        d.validate()?;
        Ok(d)
    }
}

/// Geometry of one module (defaults: the nominal module of Table 2.2).
#[derive(Debug, Clone, Args)]
pub struct ModuleArgs {
    /// Joint length L = l1 + l2 (mm); split equally unless --l1-mm/--l2-mm are given.
    #[arg(value_parser = finite_f64, long, default_value_t = 3.0, allow_negative_numbers = true)]
    pub length_mm: f64,
    /// Lower pivot link length l1 (mm), overriding the equal split.
    #[arg(value_parser = finite_f64, long, allow_negative_numbers = true)]
    pub l1_mm: Option<f64>,
    /// Upper pivot link length l2 (mm), overriding the equal split.
    #[arg(value_parser = finite_f64, long, allow_negative_numbers = true)]
    pub l2_mm: Option<f64>,
    #[command(flatten)]
    pub dimensions: DimensionArgs,
}

impl ModuleArgs {
    pub fn geometry(&self) -> Result<ModuleGeometry> {
        let half = self.length_mm / 2.0;
        let d = &self.dimensions;
        let g = ModuleGeometry {
            l1_mm: self.l1_mm.unwrap_or(half),
            l2_mm: self.l2_mm.unwrap_or(half),
            vertebra_length_mm: d.vertebra_length_mm,
            vertebra_diameter_mm: d.vertebra_diameter_mm,
            tube_outer_diameter_mm: d.tube_outer_diameter_mm,
            tendon_offset_mm: d.tendon_offset_mm,
        };
        if self.l1_mm.is_none()
            && self.l2_mm.is_none()
            && (self.length_mm.is_nan() || self.length_mm <= 0.0)
        {
            bail!(
                "invalid parameter length_mm = {}: must be finite and > 0",
                self.length_mm
            );
        }
        g.validate()?;
        Ok(g)
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum GravityArg {
    Neglected,
    Assisting,
    Opposing,
}

/// Loads on the module.
#[derive(Debug, Clone, Args)]
pub struct LoadArgs {
    /// Vertebra weight W (N); Section 3.3.2 gives 0.30 mN.
    #[arg(value_parser = finite_f64, long, default_value_t = 0.30e-3, allow_negative_numbers = true)]
    pub vertebra_weight_n: f64,
    /// How gravity acts on the bend (the dissertation neglects it).
    #[arg(long, value_enum, default_value = "neglected")]
    pub gravity: GravityArg,
    /// Tip contact force F_C (N).
    #[arg(value_parser = finite_f64, long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub contact_force_n: f64,
}

impl LoadArgs {
    pub fn loads(&self) -> Result<Loads> {
        let l = Loads {
            vertebra_weight_n: self.vertebra_weight_n,
            gravity: match self.gravity {
                GravityArg::Neglected => Gravity::Neglected,
                GravityArg::Assisting => Gravity::Assisting,
                GravityArg::Opposing => Gravity::Opposing,
            },
            contact_force_n: self.contact_force_n,
        };
        l.validate()?;
        Ok(l)
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum PrefactorArg {
    /// M_R = 2L·I (Eq 3.21b as printed; default)
    JointLength,
    /// M_R = 2(r_c + t)·I (Eq 3.21a without L)
    TubeRadius,
}

impl From<PrefactorArg> for MomentPrefactor {
    fn from(p: PrefactorArg) -> Self {
        match p {
            PrefactorArg::JointLength => MomentPrefactor::JointLength,
            PrefactorArg::TubeRadius => MomentPrefactor::TubeRadius,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ArmArg {
    /// r_T cos θ + l2 sin θ (Eq 3.23c)
    FullAngle,
    /// r_T cos(θ/2) + l2 sin(θ/2) (Eq 3.25)
    HalfAngle,
    /// r_T
    Offset,
}

impl From<ArmArg> for TendonArm {
    fn from(a: ArmArg) -> Self {
        match a {
            ArmArg::FullAngle => TendonArm::FullAngle,
            ArmArg::HalfAngle => TendonArm::HalfAngle,
            ArmArg::Offset => TendonArm::Offset,
        }
    }
}

/// Output formats of a table (the command line's names of [`Format`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum FormatArg {
    /// Aligned columns for a terminal.
    #[default]
    Text,
    /// Comma-separated values with a header row.
    Csv,
    /// A GitHub-flavoured Markdown table.
    Markdown,
}

impl From<FormatArg> for Format {
    fn from(f: FormatArg) -> Format {
        match f {
            FormatArg::Text => Format::Text,
            FormatArg::Csv => Format::Csv,
            FormatArg::Markdown => Format::Markdown,
        }
    }
}

/// Where and how a table is written.
#[derive(Debug, Clone, Args)]
pub struct OutputArgs {
    /// Output format on stdout.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: FormatArg,
    /// Also write the table as CSV to this file (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

impl OutputArgs {
    pub fn emit(&self, table: &Table) -> Result<()> {
        print!("{}", table.render(self.format.into()));
        if let Some(p) = &self.out {
            write_atomic(p, table.render(Format::Csv).as_bytes())?;
            eprintln!("wrote {}", p.display());
        }
        Ok(())
    }
}

pub use tendon_bench::input::values::{count_at_most, finite_f64, in_range, parse_values, show};
