//! Robot description: Craig modified-DH rows, joint types, limits and the continuum segment,
//! read from TOML (see `datasets/robot/adejokun-table-3-1.toml` for the annotated format).
//!
//! Validation names the file, the line, the key and the value of the first problem it finds:
//! schema errors (missing key, unknown joint type, wrong type) come from the TOML parser with
//! its line; semantic ones (inverted or non-finite limits, a missing or duplicated row index, a
//! continuum joint count that does not match the rows, an unknown or unused variable) are
//! checked here with the span of the offending value.

use super::error::{line_of, KinematicsError, Result};
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

/// Table 3.1's robot, bundled into the binary.
pub const BUNDLED_ROBOT_TOML: &str = include_str!("../../datasets/robot/adejokun-table-3-1.toml");
/// Name shown for the bundled robot in messages.
pub const BUNDLED_ROBOT_NAME: &str = "datasets/robot/adejokun-table-3-1.toml (bundled)";

/// Largest |value| accepted for a length or angle in a description (mm or degrees): anything
/// larger is a typo (a robot a kilometre long).
const MAX_ABS_VALUE: f64 = 1.0e6;

// ---------------------------------------------------------------- file schema (serde)

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    name: String,
    #[serde(default)]
    #[allow(dead_code)]
    source: Option<String>,
    variables: Spanned<Vec<Spanned<String>>>,
    #[serde(default)]
    continuum: Option<Spanned<ContinuumFile>>,
    #[serde(default)]
    row: Vec<Spanned<RowFile>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ContinuumFile {
    variable: Spanned<String>,
    joints: Spanned<i64>,
    vertebra_length_mm: Spanned<f64>,
    link_j1_mm: Spanned<f64>,
    link_j2_mm: Spanned<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum TypeFile {
    Revolute,
    Prismatic,
    Continuum,
    Fixed,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum LengthFile {
    Mm(f64),
    Symbol(String),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RowFile {
    index: Spanned<i64>,
    #[serde(default)]
    frames: Option<String>,
    #[serde(rename = "type")]
    kind: Spanned<TypeFile>,
    #[serde(default)]
    variable: Option<Spanned<String>>,
    alpha_deg: Spanned<f64>,
    a_mm: Spanned<LengthFile>,
    d_mm: Spanned<f64>,
    theta_deg: Spanned<f64>,
    #[serde(default)]
    limits_deg: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    limits_mm: Option<Spanned<Vec<f64>>>,
}

// ---------------------------------------------------------------- validated model

/// Whether a joint variable is an angle (radians inside, degrees at the boundary) or a length (mm).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VariableKind {
    /// An angle (rad inside, ° at the boundary).
    Angle,
    /// A length (mm).
    Length,
}

/// One joint variable of the robot (an entry of the joint vector q).
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// The variable's name (e.g. `D_p`, `theta_R1`), as in the description.
    pub name: String,
    /// Angle or length.
    pub kind: VariableKind,
    /// Lower limit in internal units (rad or mm).
    pub min: f64,
    /// Upper limit in internal units (rad or mm).
    pub max: f64,
}

impl Variable {
    /// Unit at the boundary: "deg" or "mm".
    pub fn unit(&self) -> &'static str {
        match self.kind {
            VariableKind::Angle => "deg",
            VariableKind::Length => "mm",
        }
    }
    /// Internal (rad/mm) → boundary (deg/mm).
    pub fn to_display(&self, v: f64) -> f64 {
        match self.kind {
            VariableKind::Angle => v.to_degrees(),
            VariableKind::Length => v,
        }
    }
    /// Boundary (deg/mm) → internal (rad/mm).
    pub fn from_display(&self, v: f64) -> f64 {
        match self.kind {
            VariableKind::Angle => v.to_radians(),
            VariableKind::Length => v,
        }
    }
}

/// How a row's transform depends on the joint vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drive {
    /// Constant transform.
    Fixed,
    /// θ = offset + scale · q[var] (scale 1 for a revolute joint, 1/n for a continuum joint).
    Revolute {
        /// Index of the driving variable in [`Robot::variables`] (0-based).
        var: usize,
        /// Factor on the variable: 1 for a revolute joint, 1/n for a continuum joint.
        scale: f64,
    },
    /// d = offset + q[var].
    Prismatic {
        /// Index of the driving variable in [`Robot::variables`] (0-based).
        var: usize,
    },
}

/// One modified-DH row: ^{i−1}_iT = Rx(α) Tx(a) Rz(θ) Tz(d) (Craig; Eq 3.1).
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Row number of Table 3.1 (1-based).
    pub index: usize,
    /// The frames the row links, as described (e.g. "B -> R1").
    pub frames: String,
    /// Link twist α (rad).
    pub alpha_rad: f64,
    /// Link length a (mm).
    pub a_mm: f64,
    /// True when a = L2, the continuum module pitch L_v + l_J1 + l_J2.
    pub a_is_module_pitch: bool,
    /// Link offset d (mm): the constant, or a prismatic row's offset.
    pub d_mm: f64,
    /// Joint angle θ (rad): the constant, or a revolute row's offset.
    pub theta_rad: f64,
    /// How the row depends on the joint vector.
    pub drive: Drive,
    pub(crate) sin_alpha: f64,
    pub(crate) cos_alpha: f64,
}

/// The continuum segment: `joints` revolute joints sharing one variable, θ_k = θ/n.
#[derive(Debug, Clone, PartialEq)]
pub struct Continuum {
    /// Index of the shared variable θ in [`Robot::variables`] (0-based).
    pub variable: usize,
    /// Number n of revolute joints in the segment (each turns θ/n).
    pub joints: usize,
    /// Vertebra cylindrical length L_v (mm).
    pub vertebra_length_mm: f64,
    /// Top link joint length l_J1 (mm).
    pub link_j1_mm: f64,
    /// Base link joint length l_J2 (mm).
    pub link_j2_mm: f64,
}

impl Continuum {
    /// Module pitch L2 = L_v + l_J1 + l_J2 (mm).
    pub fn pitch_mm(&self) -> f64 {
        self.vertebra_length_mm + self.link_j1_mm + self.link_j2_mm
    }
}

/// A validated robot description.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// The description's `name`.
    pub name: String,
    /// Where it was read from (a path, or the bundled file's name).
    pub origin: String,
    /// The joint variables, in joint-vector order.
    pub variables: Vec<Variable>,
    /// The modified-DH rows, base first.
    pub rows: Vec<Row>,
    /// The continuum segment, if the robot has one.
    pub continuum: Option<Continuum>,
}

impl Robot {
    /// Table 3.1's robot (bundled).
    pub fn bundled() -> Robot {
        // The bundled file is tested; failing here is a build defect, not a user error.
        Robot::from_toml_str(BUNDLED_ROBOT_TOML, BUNDLED_ROBOT_NAME)
            .expect("bundled robot description is valid")
    }

    /// Reads and validates a description file.
    pub fn from_file(path: &Path) -> Result<Robot> {
        let file = path.display().to_string();
        let text = crate::input::read_to_string(path).map_err(|e| KinematicsError::Io {
            file: file.clone(),
            message: e.to_string(),
        })?;
        Robot::from_toml_str(&text, &file)
    }

    /// Parses and validates a description; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Robot> {
        let raw: RobotFile = toml::from_str(text).map_err(|e| KinematicsError::Parse {
            file: file.to_string(),
            line: e.span().map_or(0, |s| line_of(text, s.start)),
            message: e.message().trim().to_string(),
        })?;
        Builder { text, file }.build(raw)
    }

    /// Number of joint variables.
    pub fn dof(&self) -> usize {
        self.variables.len()
    }

    /// Index of a variable by name.
    pub fn variable_index(&self, name: &str) -> Option<usize> {
        self.variables.iter().position(|v| v.name == name)
    }

    /// Converts a joint vector given in boundary units (deg, mm) to internal units (rad, mm),
    /// checking its length and that every value is finite.
    pub fn q_from_display(&self, q_display: &[f64]) -> Result<Vec<f64>> {
        self.check_len(q_display.len())?;
        q_display
            .iter()
            .zip(&self.variables)
            .map(|(&v, var)| {
                if v.is_finite() {
                    Ok(var.from_display(v))
                } else {
                    Err(KinematicsError::InvalidJoint {
                        name: var.name.clone(),
                        value: v,
                        unit: var.unit(),
                        expected: "must be finite".into(),
                    })
                }
            })
            .collect()
    }

    /// Internal units → boundary units (deg, mm).
    pub fn q_to_display(&self, q: &[f64]) -> Vec<f64> {
        q.iter()
            .zip(&self.variables)
            .map(|(&v, var)| var.to_display(v))
            .collect()
    }

    /// Checks that q (internal units) is finite and within the joint limits.
    pub fn check_limits(&self, q: &[f64]) -> Result<()> {
        self.check_len(q.len())?;
        for (&v, var) in q.iter().zip(&self.variables) {
            let tol = 1e-9 * (1.0 + var.max.abs().max(var.min.abs()));
            if !v.is_finite() || v < var.min - tol || v > var.max + tol {
                return Err(KinematicsError::InvalidJoint {
                    name: var.name.clone(),
                    value: var.to_display(v),
                    unit: var.unit(),
                    expected: format!(
                        "outside its limits [{}, {}] {}",
                        fmt_g(var.to_display(var.min)),
                        fmt_g(var.to_display(var.max)),
                        var.unit()
                    ),
                });
            }
        }
        Ok(())
    }

    /// Clamps q (internal units) into the joint limits.
    pub fn clamp(&self, q: &mut [f64]) {
        for (v, var) in q.iter_mut().zip(&self.variables) {
            *v = v.clamp(var.min, var.max);
        }
    }

    pub(crate) fn check_len(&self, n: usize) -> Result<()> {
        if n != self.dof() {
            return Err(KinematicsError::JointCount {
                expected: self.dof(),
                found: n,
                names: self
                    .variables
                    .iter()
                    .map(|v| v.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        Ok(())
    }

    /// A copy with every continuum link length (a = L2) changed by `delta_mm` and the module
    /// dimensions updated: used by the pose-error finite-difference checks.
    pub fn with_module_pitch_delta(&self, delta_mm: f64) -> Robot {
        let mut r = self.clone();
        for row in &mut r.rows {
            if row.a_is_module_pitch {
                row.a_mm += delta_mm;
            }
        }
        if let Some(c) = &mut r.continuum {
            c.vertebra_length_mm += delta_mm;
        }
        r
    }
}

/// Short number formatting for messages: no trailing zeros.
pub(crate) fn fmt_g(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// A span of the file's text (bytes).
type Span = std::ops::Range<usize>;
/// The `variables`, in order, with the span of each name.
type Names = Vec<(String, Span)>;

/// One `[[row]]` table being checked, with its line, index and type for messages.
struct RowIn<'r> {
    r: &'r Spanned<RowFile>,
    line: usize,
    idx: i64,
    kind: TypeFile,
}

impl RowIn<'_> {
    /// The key `name` of this row as messages show it.
    fn key(&self, name: &str) -> String {
        format!("row {}: {name}", self.idx)
    }
}

/// A row's limits: the key they belong under, the value given and its [min, max] (file units;
/// `None` for a fixed row).
struct RowLimits<'r> {
    key: &'static str,
    given: &'r Option<Spanned<Vec<f64>>>,
    range: Option<(f64, f64)>,
}

/// What the rows say about the variables, gathered row by row.
struct VariableUse {
    /// Per variable: limits from revolute (rad) and prismatic (mm) rows.
    limits: Vec<Option<(f64, f64)>>,
    continuum_rows: usize,
    /// Intersection of the continuum rows' limits (°).
    continuum_limits: (f64, f64),
    /// Per variable: whether a row uses it.
    used: Vec<bool>,
}

struct Builder<'a> {
    text: &'a str,
    file: &'a str,
}

impl Builder<'_> {
    fn line(&self, span: std::ops::Range<usize>) -> usize {
        line_of(self.text, span.start)
    }

    fn invalid(
        &self,
        span: std::ops::Range<usize>,
        key: String,
        value: String,
        expected: &str,
    ) -> KinematicsError {
        KinematicsError::InvalidValue {
            file: self.file.to_string(),
            line: self.line(span),
            key,
            value,
            expected: expected.to_string(),
        }
    }

    fn finite(&self, v: &Spanned<f64>, key: &str) -> Result<f64> {
        let x = *v.get_ref();
        if x.is_finite() && x.abs() <= MAX_ABS_VALUE {
            Ok(x)
        } else {
            Err(self.invalid(
                v.span(),
                key.into(),
                format!("{x}"),
                "must be a finite number of sensible size",
            ))
        }
    }

    fn inconsistent(&self, message: String) -> KinematicsError {
        KinematicsError::Inconsistent {
            file: self.file.to_string(),
            message,
        }
    }

    fn build(&self, raw: RobotFile) -> Result<Robot> {
        let names = self.variable_names(&raw.variables)?;
        // Continuum segment.
        let continuum = match &raw.continuum {
            None => None,
            Some(c) => Some(self.continuum(c.get_ref(), &names)?),
        };
        if raw.row.is_empty() {
            return Err(self.inconsistent("no [[row]] tables: the robot has no MDH rows".into()));
        }
        // Rows, in file order; indices must run 1, 2, 3, … with none missing.
        let mut rows = Vec::with_capacity(raw.row.len());
        let mut uses = VariableUse {
            limits: vec![None; names.len()],
            continuum_rows: 0,
            continuum_limits: (f64::NEG_INFINITY, f64::INFINITY),
            used: vec![false; names.len()],
        };
        for (k, r) in raw.row.iter().enumerate() {
            rows.push(self.row(k, r, &names, continuum.as_ref(), &mut uses)?);
        }
        let kinds = self.variable_kinds(&rows, &names)?;
        if let Some(c) = &continuum {
            let joints_span = raw
                .continuum
                .as_ref()
                .map(|c| c.get_ref().joints.span())
                .unwrap_or(0..0);
            self.continuum_rows(c, joints_span, &rows, &names, &mut uses)?;
        }
        for (i, (n, span)) in names.iter().enumerate() {
            if !uses.used[i] {
                return Err(self.invalid(
                    span.clone(),
                    "variables".into(),
                    format!("\"{n}\""),
                    "no row uses this variable",
                ));
            }
        }
        let variables = names
            .into_iter()
            .zip(kinds)
            .zip(uses.limits)
            .map(|(((name, _), kind), lim)| {
                let (min, max) = lim.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                Variable {
                    name,
                    kind,
                    min,
                    max,
                }
            })
            .collect();
        Ok(Robot {
            name: raw.name,
            origin: self.file.to_string(),
            variables,
            rows,
            continuum,
        })
    }

    /// The `variables` list: non-empty, unique names with their spans.
    fn variable_names(&self, variables: &Spanned<Vec<Spanned<String>>>) -> Result<Names> {
        let mut names: Names = Vec::new();
        for v in variables.get_ref() {
            let n = v.get_ref().trim().to_string();
            if n.is_empty() || names.iter().any(|(m, _)| *m == n) {
                return Err(self.invalid(
                    v.span(),
                    "variables".into(),
                    format!("\"{n}\""),
                    "variable names must be non-empty and unique",
                ));
            }
            names.push((n, v.span()));
        }
        if names.is_empty() {
            return Err(self.invalid(
                variables.span(),
                "variables".into(),
                "[]".into(),
                "the robot needs at least one joint variable",
            ));
        }
        Ok(names)
    }

    /// The `[continuum]` table: a known variable, 1–1000 joints and positive lengths.
    fn continuum(&self, cr: &ContinuumFile, names: &[(String, Span)]) -> Result<Continuum> {
        let var = names
            .iter()
            .position(|(n, _)| n == cr.variable.get_ref())
            .ok_or_else(|| {
                self.invalid(
                    cr.variable.span(),
                    "continuum.variable".into(),
                    format!("\"{}\"", cr.variable.get_ref()),
                    "must be one of `variables`",
                )
            })?;
        let joints = *cr.joints.get_ref();
        if !(1..=1000).contains(&joints) {
            return Err(self.invalid(
                cr.joints.span(),
                "continuum.joints".into(),
                joints.to_string(),
                "must be between 1 and 1000",
            ));
        }
        let pos = |v: &Spanned<f64>, k: &str| -> Result<f64> {
            let x = self.finite(v, k)?;
            if x > 0.0 {
                Ok(x)
            } else {
                Err(self.invalid(v.span(), k.into(), format!("{x}"), "must be > 0"))
            }
        };
        Ok(Continuum {
            variable: var,
            joints: joints as usize,
            vertebra_length_mm: pos(&cr.vertebra_length_mm, "continuum.vertebra_length_mm")?,
            link_j1_mm: pos(&cr.link_j1_mm, "continuum.link_j1_mm")?,
            link_j2_mm: pos(&cr.link_j2_mm, "continuum.link_j2_mm")?,
        })
    }

    /// The `k`-th `[[row]]` table (0-based): index, values, variable, limits and drive; its
    /// variable's use and limits are recorded in `uses`.
    fn row(
        &self,
        k: usize,
        r: &Spanned<RowFile>,
        names: &[(String, Span)],
        continuum: Option<&Continuum>,
        uses: &mut VariableUse,
    ) -> Result<Row> {
        let rr = r.get_ref();
        let line = self.line(r.span());
        let idx = *rr.index.get_ref();
        let want = k as i64 + 1;
        if idx != want {
            let msg = if idx > want {
                format!("row index {want} is missing: the row at line {} has index = {idx} where {want} was expected (rows must be numbered 1, 2, 3, … in order)", self.line(rr.index.span()))
            } else {
                format!("row at line {} has index = {idx} where {want} was expected: duplicated or out-of-order row", self.line(rr.index.span()))
            };
            return Err(self.inconsistent(msg));
        }
        let row = RowIn {
            r,
            line,
            idx,
            kind: *rr.kind.get_ref(),
        };
        let key = |name: &str| row.key(name);
        let alpha_deg = self.finite(&rr.alpha_deg, &key("alpha_deg"))?;
        let d_mm = self.finite(&rr.d_mm, &key("d_mm"))?;
        let theta_deg = self.finite(&rr.theta_deg, &key("theta_deg"))?;
        let (a_mm, a_is_module_pitch) = self.row_a_mm(&row, continuum)?;
        let var_idx = self.row_variable(&row, names, continuum)?;
        let lim = self.row_limits(&row)?;
        let kind = row.kind;
        let drive = match (kind, var_idx) {
            (TypeFile::Fixed, _) | (_, None) => Drive::Fixed,
            (TypeFile::Revolute, Some(v)) => Drive::Revolute { var: v, scale: 1.0 },
            (TypeFile::Prismatic, Some(v)) => Drive::Prismatic { var: v },
            (TypeFile::Continuum, Some(v)) => {
                let n = continuum.map_or(1, |c| c.joints) as f64;
                Drive::Revolute {
                    var: v,
                    scale: 1.0 / n,
                }
            }
        };
        if let (Some(v), Some(range)) = (var_idx, lim.range) {
            self.record_limits(&row, v, range, &lim, uses)?;
        }
        let alpha_rad = alpha_deg.to_radians();
        Ok(Row {
            index: idx as usize,
            frames: rr.frames.clone().unwrap_or_default(),
            alpha_rad,
            a_mm,
            a_is_module_pitch,
            d_mm,
            theta_rad: theta_deg.to_radians(),
            drive,
            sin_alpha: snap(alpha_rad.sin()),
            cos_alpha: snap(alpha_rad.cos()),
        })
    }

    /// A row's `a_mm`: a finite number, or "L2" (the module pitch, needing `[continuum]`);
    /// whether it is the module pitch.
    fn row_a_mm(&self, row: &RowIn, continuum: Option<&Continuum>) -> Result<(f64, bool)> {
        let rr = row.r.get_ref();
        Ok(match rr.a_mm.get_ref() {
            LengthFile::Mm(x) => {
                let s = Spanned::new(rr.a_mm.span(), *x);
                (self.finite(&s, &row.key("a_mm"))?, false)
            }
            LengthFile::Symbol(s) if s == "L2" => match continuum {
                Some(c) => (c.pitch_mm(), true),
                None => {
                    return Err(self.invalid(
                        rr.a_mm.span(),
                        row.key("a_mm"),
                        "\"L2\"".into(),
                        "\"L2\" (the module pitch) needs a [continuum] table",
                    ))
                }
            },
            LengthFile::Symbol(s) => {
                return Err(self.invalid(
                    rr.a_mm.span(),
                    row.key("a_mm"),
                    format!("\"{s}\""),
                    "must be a number (mm) or \"L2\" (the continuum module pitch)",
                ))
            }
        })
    }

    /// A row's joint variable (index into `names`): none for a fixed row, required for
    /// revolute and prismatic rows, the continuum variable by default for continuum rows.
    fn row_variable(
        &self,
        row: &RowIn,
        names: &[(String, Span)],
        continuum: Option<&Continuum>,
    ) -> Result<Option<usize>> {
        let rr = row.r.get_ref();
        let (kind, key) = (row.kind, |name: &str| row.key(name));
        Ok(match (&rr.variable, kind) {
            (Some(v), TypeFile::Fixed) => {
                return Err(self.invalid(
                    v.span(),
                    key("variable"),
                    format!("\"{}\"", v.get_ref()),
                    "a fixed row has no joint variable",
                ))
            }
            (None, TypeFile::Revolute | TypeFile::Prismatic) => {
                return Err(KinematicsError::InvalidValue {
                    file: self.file.into(),
                    line: row.line,
                    key: key("variable"),
                    value: "(missing)".into(),
                    expected: format!("a {kind:?} row needs `variable`, one of `variables`")
                        .to_lowercase(),
                })
            }
            (Some(v), _) => Some(
                names
                    .iter()
                    .position(|(n, _)| n == v.get_ref())
                    .ok_or_else(|| {
                        self.invalid(
                            v.span(),
                            key("variable"),
                            format!("\"{}\"", v.get_ref()),
                            "must be one of `variables`",
                        )
                    })?,
            ),
            (None, TypeFile::Continuum) => match continuum {
                Some(c) => Some(c.variable),
                None => {
                    return Err(KinematicsError::InvalidValue {
                        file: self.file.into(),
                        line: row.line,
                        key: key("type"),
                        value: "\"continuum\"".into(),
                        expected: "a continuum row needs a [continuum] table".into(),
                    })
                }
            },
            (None, TypeFile::Fixed) => None,
        })
    }

    /// A row's limits under the key of its type, as [min, max] in the file's units.
    fn row_limits<'r>(&self, row: &RowIn<'r>) -> Result<RowLimits<'r>> {
        let rr = row.r.get_ref();
        let (kind, key) = (row.kind, |name: &str| row.key(name));
        // Limits: degrees for revolute/continuum rows, mm for prismatic; none for fixed.
        let (want_key, have, other) = match kind {
            TypeFile::Revolute | TypeFile::Continuum => {
                ("limits_deg", &rr.limits_deg, &rr.limits_mm)
            }
            TypeFile::Prismatic => ("limits_mm", &rr.limits_mm, &rr.limits_deg),
            TypeFile::Fixed => ("", &None, &None),
        };
        if let Some(o) = other {
            let wrong = if want_key == "limits_deg" {
                "limits_mm"
            } else {
                "limits_deg"
            };
            return Err(self.invalid(
                o.span(),
                key(wrong),
                format!("{:?}", o.get_ref()),
                &format!(
                    "a {} row takes {want_key}",
                    format!("{kind:?}").to_lowercase()
                ),
            ));
        }
        if kind == TypeFile::Fixed {
            if let Some(l) = rr.limits_deg.as_ref().or(rr.limits_mm.as_ref()) {
                return Err(self.invalid(
                    l.span(),
                    key("limits"),
                    format!("{:?}", l.get_ref()),
                    "a fixed row has no limits",
                ));
            }
        }
        let range = match (kind, have) {
            (TypeFile::Fixed, _) => None,
            (_, None) => {
                return Err(KinematicsError::InvalidValue {
                    file: self.file.into(),
                    line: row.line,
                    key: key(want_key),
                    value: "(missing)".into(),
                    expected: "every joint row needs its limits [min, max]".into(),
                })
            }
            (_, Some(l)) => {
                let v = l.get_ref();
                let shown = format!(
                    "[{}]",
                    v.iter().map(|x| fmt_g(*x)).collect::<Vec<_>>().join(", ")
                );
                if v.len() != 2 || !v.iter().all(|x| x.is_finite()) {
                    return Err(self.invalid(
                        l.span(),
                        key(want_key),
                        shown,
                        "must be two finite numbers [min, max]",
                    ));
                }
                if v[0] >= v[1] {
                    return Err(self.invalid(
                        l.span(),
                        key(want_key),
                        shown,
                        "inverted limits: min must be < max",
                    ));
                }
                Some((v[0], v[1]))
            }
        };
        Ok(RowLimits {
            key: want_key,
            given: have,
            range,
        })
    }

    /// Records that the row uses variable `v` with limits `(lo, hi)` (file units): continuum
    /// rows' limits are intersected, others converted and checked equal across rows.
    fn record_limits(
        &self,
        row: &RowIn,
        v: usize,
        (lo, hi): (f64, f64),
        lim: &RowLimits,
        uses: &mut VariableUse,
    ) -> Result<()> {
        let kind = row.kind;
        uses.used[v] = true;
        if kind == TypeFile::Continuum {
            uses.continuum_rows += 1;
            uses.continuum_limits = (
                uses.continuum_limits.0.max(lo),
                uses.continuum_limits.1.min(hi),
            );
        } else {
            let is_angle = kind == TypeFile::Revolute;
            let (lo, hi) = if is_angle {
                (lo.to_radians(), hi.to_radians())
            } else {
                (lo, hi)
            };
            if let Some((plo, phi)) = uses.limits[v] {
                if (plo, phi) != (lo, hi) {
                    return Err(self.invalid(
                        lim.given.as_ref().map_or(row.r.span(), |l| l.span()),
                        row.key(lim.key),
                        format!("[{}, {}]", fmt_g(lo), fmt_g(hi)),
                        "a variable shared by several rows must have the same limits in each",
                    ));
                }
            }
            uses.limits[v] = Some((lo, hi));
        }
        Ok(())
    }

    /// Each variable's kind: a length when it drives a prismatic row, else an angle; a variable
    /// driving both kinds is an error.
    fn variable_kinds(&self, rows: &[Row], names: &[(String, Span)]) -> Result<Vec<VariableKind>> {
        let mut kinds = vec![VariableKind::Angle; names.len()];
        for r in rows {
            if let Drive::Prismatic { var } = r.drive {
                kinds[var] = VariableKind::Length;
            }
        }
        for r in rows {
            if let Drive::Revolute { var, .. } = r.drive {
                if kinds[var] == VariableKind::Length {
                    return Err(self.inconsistent(format!(
                        "variable \"{}\" drives both prismatic and revolute rows (row {} is revolute): a variable is either a length or an angle",
                        names[var].0, r.index
                    )));
                }
            }
        }
        Ok(kinds)
    }

    /// Checks the continuum rows against the `[continuum]` table (count, overlapping limits,
    /// a variable of their own) and sets the continuum variable's limits, n × the rows' (rad).
    fn continuum_rows(
        &self,
        c: &Continuum,
        joints_span: Span,
        rows: &[Row],
        names: &[(String, Span)],
        uses: &mut VariableUse,
    ) -> Result<()> {
        let continuum_limits = uses.continuum_limits;
        if uses.continuum_rows != c.joints {
            return Err(self.inconsistent(format!(
                "[continuum] joints = {} (line {}) but {} rows have type = \"continuum\": a continuum row is missing or extra",
                c.joints,
                self.line(joints_span),
                uses.continuum_rows
            )));
        }
        if continuum_limits.0 >= continuum_limits.1 {
            return Err(self.inconsistent("the continuum rows' limits do not overlap".into()));
        }
        let n = c.joints as f64;
        uses.limits[c.variable] = Some((
            n * continuum_limits.0.to_radians(),
            n * continuum_limits.1.to_radians(),
        ));
        if rows.iter().any(|r| {
            matches!(r.drive, Drive::Revolute { var, scale } if var == c.variable && scale == 1.0)
                || matches!(r.drive, Drive::Prismatic { var } if var == c.variable)
        }) {
            return Err(self.inconsistent(format!(
                "variable \"{}\" is the continuum variable and may only drive continuum rows",
                names[c.variable].0
            )));
        }
        Ok(())
    }
}

/// Rounds sin/cos of multiples of 90° to exact 0/±1 so that the nominal chain has exact zeros.
fn snap(x: f64) -> f64 {
    if x.abs() < 1e-15 {
        0.0
    } else if (x.abs() - 1.0).abs() < 1e-15 {
        x.signum()
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_robot_is_table_3_1() {
        let r = Robot::bundled();
        assert_eq!(r.rows.len(), 12);
        assert_eq!(r.dof(), 6);
        let names: Vec<_> = r.variables.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(
            names,
            ["D_p", "theta_R1", "theta_P", "theta_Y", "theta_R2", "theta"]
        );
        let c = r.continuum.as_ref().unwrap();
        assert_eq!((c.joints, c.pitch_mm()), (5, 8.0));
        assert_eq!(r.variables[0].kind, VariableKind::Length);
        assert_eq!((r.variables[0].min, r.variables[0].max), (0.0, 130.0));
        // θ_k ∈ ±90° per joint → θ ∈ ±450°.
        assert!((r.variables[5].max.to_degrees() - 450.0).abs() < 1e-9);
        assert_eq!(r.rows.iter().filter(|x| x.a_is_module_pitch).count(), 5);
    }
}
