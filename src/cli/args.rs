//! Argument groups shared by several subcommands (`--format`, `--out`/`--force`, the module
//! and load flags), the printing and file-writing rules every command follows, and the
//! value-list syntax.

use anyhow::Result;
use clap::Args;
use std::path::{Path, PathBuf};
use tendon_bench::mechanics::{
    Gravity, Loads, ModuleDimensions, ModuleGeometry, MomentPrefactor, TendonArm,
};
use tendon_bench::output::{print, Format, Table};

/// A command-line value enum and its conversion into the library type it names (the clap
/// derive stays on the command line's own types).
macro_rules! value_enum {
    ($(#[$m:meta])* $name:ident => $lib:ty { $($(#[$vm:meta])* $v:ident => $lv:ident),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
        pub enum $name { $($(#[$vm])* $v),+ }
        impl From<$name> for $lib {
            fn from(a: $name) -> $lib {
                match a { $($name::$v => <$lib>::$lv),+ }
            }
        }
    };
}
pub(crate) use value_enum;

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
    /// The dimensions as given.
    fn given(&self) -> ModuleDimensions {
        ModuleDimensions {
            vertebra_length_mm: self.vertebra_length_mm,
            vertebra_diameter_mm: self.vertebra_diameter_mm,
            tube_outer_diameter_mm: self.tube_outer_diameter_mm,
            tendon_offset_mm: self.tendon_offset_mm,
        }
    }

    /// The validated dimensions.
    pub fn dimensions(&self) -> Result<ModuleDimensions> {
        let d = self.given();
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
        let (l1, l2, dims) = (self.l1_mm, self.l2_mm, self.dimensions.given());
        Ok(ModuleGeometry::from_links(self.length_mm, l1, l2, &dims)?)
    }
}

value_enum!(GravityArg => Gravity {
    Neglected => Neglected,
    Assisting => Assisting,
    Opposing => Opposing,
});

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
        let (weight_n, contact_n) = (self.vertebra_weight_n, self.contact_force_n);
        Ok(Loads::checked(weight_n, self.gravity.into(), contact_n)?)
    }
}

value_enum!(PrefactorArg => MomentPrefactor {
    /// M_R = 2L·I (Eq 3.21b as printed; default)
    JointLength => JointLength,
    /// M_R = 2(r_c + t)·I (Eq 3.21a without L)
    TubeRadius => TubeRadius,
});

value_enum!(ArmArg => TendonArm {
    /// r_T cos θ + l2 sin θ (Eq 3.23c)
    FullAngle => FullAngle,
    /// r_T cos(θ/2) + l2 sin(θ/2) (Eq 3.25)
    HalfAngle => HalfAngle,
    /// r_T
    Offset => Offset,
});

value_enum!(
    /// Output formats of a table (the command line's names of [`Format`]).
    FormatArg => Format {
    /// Aligned columns for a terminal.
    Text => Text,
    /// Comma-separated values with a header row.
    Csv => Csv,
    /// A GitHub-flavoured Markdown table.
    Markdown => Markdown,
    /// One JSON document (a table: {"title", "columns", "rows": [{column: value}]}).
    Json => Json,
});

/// `--format`: how the results are printed on stdout.
#[derive(Debug, Clone, Args)]
pub struct FormatArgs {
    /// Stdout format: text, csv, markdown, or json (one JSON document, for pipelines).
    #[arg(long, value_enum, default_value = "text")]
    pub format: FormatArg,
}

/// `--format` of the commands whose stdout feeds a pipeline by default (CSV).
#[derive(Debug, Clone, Args)]
pub struct CsvFormatArgs {
    /// Stdout format: csv, text, markdown, or json (one JSON document, for pipelines).
    #[arg(long, value_enum, default_value = "csv")]
    pub format: FormatArg,
}

/// `--force`: replace what an earlier run wrote.
#[derive(Debug, Clone, Copy, Args)]
pub struct ForceArgs {
    /// Replace the outputs of an earlier run (only files tendon-bench wrote are removed or
    /// replaced; never an input).
    #[arg(long)]
    pub force: bool,
}

/// `--out FILE` and `--force` of a command that prints a table: the table as CSV in a file.
#[derive(Debug, Clone, Args)]
pub struct OutputArgs {
    /// Also write the table as CSV to this file (atomically; '-': on stdout instead of the
    /// printed table); an existing file is replaced only with --force.
    #[arg(long, alias = "out-file")]
    pub out: Option<PathBuf>,
    /// Replace an existing --out file.
    #[arg(long)]
    pub force: bool,
}

impl OutputArgs {
    /// Prints `table` in `format` with its notes (see [`print_table`]) and writes the CSV to
    /// `--out`; `--out -` prints the CSV instead of the formatted table.
    pub fn emit(&self, format: FormatArg, table: &Table, notes: &[String]) -> Result<()> {
        let (f, out) = (format.into(), self.out.as_deref());
        Ok(print::emit_table(f, table, notes, out, self.force)?)
    }
}

/// A table's `--format` and `--out`.
#[derive(Debug, Clone, Args)]
pub struct TableOut {
    #[command(flatten)]
    pub format: FormatArgs,
    #[command(flatten)]
    pub output: OutputArgs,
}

impl TableOut {
    pub fn emit(&self, table: &Table, notes: &[String]) -> Result<()> {
        self.output.emit(self.format.format, table, notes)
    }
}

/// A table's `--format` (CSV by default) and `--out`.
#[derive(Debug, Clone, Args)]
pub struct CsvTableOut {
    #[command(flatten)]
    pub format: CsvFormatArgs,
    #[command(flatten)]
    pub output: OutputArgs,
}

impl CsvTableOut {
    pub fn emit(&self, table: &Table) -> Result<()> {
        self.output.emit(self.format.format, table, &[])
    }
}

/// True for the path `-` (stdin or stdout).
pub fn is_stdio(p: Option<&Path>) -> bool {
    p.is_some_and(print::is_stdio)
}

/// Prints a table and its notes (see [`print::print_table`]).
pub fn print_table(format: FormatArg, table: &Table, notes: &[String]) -> Result<()> {
    Ok(print::print_table(format.into(), table, notes)?)
}

/// Prints tables as one document (see [`print::print_tables`]).
pub fn print_tables(format: FormatArg, tables: &[&Table], notes: &[String]) -> Result<()> {
    Ok(print::print_tables(format.into(), tables, notes)?)
}

pub use tendon_bench::input::values::{finite_f64, parse_values};
pub use tendon_bench::output::print::{print_out, progress_bar, write_file};
