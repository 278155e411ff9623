//! `rig.toml`: the rig description (pattern, camera, joints, module geometry).
//!
//! Parsed with `toml_edit` so that every problem carries its line; unknown keys are errors
//! (the `deny_unknown_fields` rule of the format), and all problems are collected before
//! returning, not only the first.

use super::{line_of, Problem, Severity};
use crate::mechanics::ModuleGeometry;
use serde::Serialize;
use std::path::{Path, PathBuf};
use toml_edit::{ImDocument, Item, Table, Value};

/// The background checkerboard.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PatternSpec {
    /// Inner corners (columns, rows).
    pub inner_corners: [u32; 2],
    /// Side of one checkerboard square (mm).
    pub square_mm: f64,
    /// Height of the marker plane above the pattern plane (mm), toward the camera.
    pub marker_height_mm: f64,
}

/// A marker colour as an HSV range: hue from `hue_deg[0]` to `hue_deg[1]` going up (wrapping
/// through 360° when the first exceeds the second), saturation and value in 0…1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HueRange {
    /// Hue band `[from, to]` (°, 0…360), read upward and wrapping when from > to.
    pub hue_deg: [f64; 2],
    /// Least saturation (0…1) a pixel needs to count as this colour.
    pub min_saturation: f64,
    /// Least value (brightness, 0…1) a pixel needs to count as this colour.
    pub min_value: f64,
}

impl HueRange {
    /// True when hue `h` (degrees, 0…360) lies in the range.
    pub fn contains_hue(&self, h: f64) -> bool {
        let [a, b] = self.hue_deg;
        if a <= b {
            h >= a && h <= b
        } else {
            h >= a || h <= b
        }
    }

    /// Centre hue of the range (degrees).
    pub fn centre_deg(&self) -> f64 {
        let [a, b] = self.hue_deg;
        let w = if a <= b { b - a } else { b + 360.0 - a };
        (a + w / 2.0) % 360.0
    }
}

/// A joint's marker colour as written in rig.toml.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ColourSpec {
    /// One of the [`NAMED_COLOURS`] by name (e.g. `"red"`).
    Named(String),
    /// An explicit HSV range (an inline table in rig.toml).
    Custom(HueRange),
}

/// Named colours and their HSV ranges. Hue bands split the circle at the midpoints between
/// the printed inks' hues; saturation ≥ 0.35 and value ≥ 0.2 separate ink from the black and
/// white squares and from shadows.
pub const NAMED_COLOURS: [(&str, [f64; 2]); 7] = [
    ("red", [340.0, 15.0]),
    ("orange", [15.0, 42.0]),
    ("yellow", [42.0, 72.0]),
    ("green", [80.0, 160.0]),
    ("cyan", [165.0, 200.0]),
    ("blue", [200.0, 265.0]),
    ("magenta", [275.0, 335.0]),
];
const DEFAULT_MIN_SATURATION: f64 = 0.35;
const DEFAULT_MIN_VALUE: f64 = 0.2;

impl ColourSpec {
    /// The HSV range (a named colour's from [`NAMED_COLOURS`]).
    pub fn range(&self) -> Option<HueRange> {
        match self {
            ColourSpec::Custom(r) => Some(*r),
            ColourSpec::Named(n) => {
                NAMED_COLOURS
                    .iter()
                    .find(|(k, _)| k == n)
                    .map(|(_, h)| HueRange {
                        hue_deg: *h,
                        min_saturation: DEFAULT_MIN_SATURATION,
                        min_value: DEFAULT_MIN_VALUE,
                    })
            }
        }
    }

    /// Short label for outputs.
    pub fn label(&self) -> String {
        match self {
            ColourSpec::Named(n) => n.clone(),
            ColourSpec::Custom(r) => format!("hue {}-{}", r.hue_deg[0], r.hue_deg[1]),
        }
    }
}

/// One joint, base to tip.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointSpec {
    /// Joint length L = l₁ + l₂ (mm).
    pub length_mm: f64,
    /// Marker length L_cur (mm), default `length_mm`: the painted marker, centred on the joint.
    /// The measured arc length is checked against it; the bend angle is the joint's, L / R.
    pub marker_length_mm: f64,
    /// The colour of the joint's marker, distinct from every other joint's.
    pub colour: ColourSpec,
}

/// Module geometry for the models (defaults: Table 2.2).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModuleSpec {
    /// Vertebra cylindrical length l_v (mm).
    pub vertebra_length_mm: f64,
    /// Vertebra outer diameter d (mm), equal to the tube's inner diameter.
    pub vertebra_diameter_mm: f64,
    /// Tube outer diameter D (mm).
    pub tube_outer_diameter_mm: f64,
    /// Tendon offset r_T from the module's axis (mm).
    pub tendon_offset_mm: f64,
}

impl Default for ModuleSpec {
    fn default() -> Self {
        let g = ModuleGeometry::nominal(3.0);
        ModuleSpec {
            vertebra_length_mm: g.vertebra_length_mm,
            vertebra_diameter_mm: g.vertebra_diameter_mm,
            tube_outer_diameter_mm: g.tube_outer_diameter_mm,
            tendon_offset_mm: g.tendon_offset_mm,
        }
    }
}

impl ModuleSpec {
    /// The mechanics geometry of a joint of length `length_mm` (split equally).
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
}

/// A validated rig description.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rig {
    /// The background checkerboard (`[pattern]`).
    pub pattern: PatternSpec,
    /// Calibration file, resolved against rig.toml's folder.
    pub calibration: PathBuf,
    /// The joints (`[[joint]]`), base to tip: 1 to [`MAX_JOINTS`].
    pub joints: Vec<JointSpec>,
    /// Module geometry (`[module]`), Table 2.2 defaults for keys not given.
    pub module: ModuleSpec,
}

struct Ctx<'a> {
    file: &'a Path,
    text: &'a str,
    problems: Vec<Problem>,
}

impl Ctx<'_> {
    fn push(&mut self, span: Option<std::ops::Range<usize>>, key: &str, msg: impl Into<String>) {
        let line = span.map(|s| line_of(self.text, s.start));
        self.problems.push(Problem::new(
            Severity::Fatal,
            self.file,
            line,
            Some(key),
            msg,
        ));
    }

    /// Reports keys of `t` not in `known`.
    fn unknown(&mut self, t: &Table, path: &str, known: &[&str]) {
        for (k, _) in t.iter() {
            if !known.contains(&k) {
                let span = t.key(k).and_then(|k| k.span());
                self.push(
                    span,
                    &join(path, k),
                    format!("unknown key (expected one of: {})", known.join(", ")),
                );
            }
        }
    }

    fn table<'t>(&mut self, root: &'t Table, name: &str, required: bool) -> Option<&'t Table> {
        match root.get(name) {
            None => {
                if required {
                    self.push(None, name, format!("missing table [{name}]"));
                }
                None
            }
            Some(Item::Table(t)) => Some(t),
            Some(i) => {
                self.push(i.span(), name, "must be a table");
                None
            }
        }
    }

    fn number(
        &mut self,
        t: &Table,
        path: &str,
        key: &str,
        required: bool,
        check: fn(f64) -> bool,
        expected: &str,
    ) -> Option<f64> {
        let full = join(path, key);
        let Some(item) = t.get(key) else {
            if required {
                let span = t.span();
                self.push(span, &full, "missing key");
            }
            return None;
        };
        let v = match item.as_value() {
            Some(Value::Float(f)) => *f.value(),
            Some(Value::Integer(i)) => *i.value() as f64,
            _ => {
                self.push(
                    item.span(),
                    &full,
                    format!("must be a number, found {}", item.type_name()),
                );
                return None;
            }
        };
        if !check(v) || !v.is_finite() {
            self.push(item.span(), &full, format!("invalid value {v}: {expected}"));
            return None;
        }
        Some(v)
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// Largest length any rig.toml key may give (mm): a bench module is a few centimetres, a
/// pattern square a few millimetres; a larger value is a unit mistake.
pub const MAX_LENGTH_MM: f64 = 1000.0;

/// At most this many joints per module (the measurement separates joints by colour).
pub const MAX_JOINTS: usize = 3;

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0 && v <= MAX_LENGTH_MM
}
fn non_negative(v: f64) -> bool {
    v.is_finite() && (0.0..=MAX_LENGTH_MM).contains(&v)
}

/// Parses rig.toml text. `file` names it in problems and anchors the calibration path.
/// Returns the rig when there were no problems, and every problem found.
pub fn parse_rig(file: &Path, text: &str) -> (Option<Rig>, Vec<Problem>) {
    let mut cx = Ctx {
        file,
        text,
        problems: Vec::new(),
    };
    let doc = match ImDocument::parse(text) {
        Ok(d) => d,
        Err(e) => {
            let line = e.span().map(|s| line_of(text, s.start));
            let msg = e.message().to_string();
            cx.problems.push(Problem::new(
                Severity::Fatal,
                file,
                line,
                None,
                format!("TOML syntax: {msg}"),
            ));
            return (None, cx.problems);
        }
    };
    let root = doc.as_table();
    cx.unknown(root, "", &["pattern", "camera", "joint", "module"]);

    let pattern = parse_pattern(&mut cx, root);
    let calibration = parse_camera(&mut cx, root, file);
    let joints = parse_joints(&mut cx, root);
    let module = parse_module(&mut cx, root);

    let rig = match (cx.problems.is_empty(), pattern, calibration) {
        (true, Some(pattern), Some(calibration)) if !joints.is_empty() => Some(Rig {
            pattern,
            calibration,
            joints,
            module,
        }),
        _ => None,
    };
    (rig, cx.problems)
}

/// The `[pattern]` table (required).
fn parse_pattern(cx: &mut Ctx<'_>, root: &Table) -> Option<PatternSpec> {
    // [pattern]
    let mut pattern = None;
    if let Some(t) = cx.table(root, "pattern", true) {
        cx.unknown(
            t,
            "pattern",
            &["inner_corners", "square_mm", "marker_height_mm"],
        );
        let corners = parse_inner_corners(cx, t);
        let square = cx.number(
            t,
            "pattern",
            "square_mm",
            true,
            positive,
            "must be a number of mm in (0, 1000]",
        );
        let height = cx.number(
            t,
            "pattern",
            "marker_height_mm",
            false,
            non_negative,
            "must be a number of mm in [0, 1000]",
        );
        if let (Some(inner_corners), Some(square_mm)) = (corners, square) {
            pattern = Some(PatternSpec {
                inner_corners,
                square_mm,
                marker_height_mm: height.unwrap_or(0.0),
            });
        }
    }
    pattern
}

/// `pattern.inner_corners`: two integers, columns and rows, each 2…1000.
fn parse_inner_corners(cx: &mut Ctx<'_>, t: &Table) -> Option<[u32; 2]> {
    match t.get("inner_corners") {
        None => {
            cx.push(t.span(), "pattern.inner_corners", "missing key");
            None
        }
        Some(item) => {
            let vals: Option<Vec<i64>> = item
                .as_array()
                .map(|a| a.iter().filter_map(|v| v.as_integer()).collect());
            match vals {
                Some(v)
                    if v.len() == 2
                        && item.as_array().map(|a| a.len()) == Some(2)
                        && v.iter().all(|&x| (2..=1000).contains(&x)) =>
                {
                    Some([v[0] as u32, v[1] as u32])
                }
                _ => {
                    cx.push(
                        item.span(),
                        "pattern.inner_corners",
                        format!(
                            "invalid value {}: expected [columns, rows], integers 2…1000",
                            item.to_string().trim()
                        ),
                    );
                    None
                }
            }
        }
    }
}

/// The `[camera]` table (required): the calibration path, resolved against `file`'s folder.
fn parse_camera(cx: &mut Ctx<'_>, root: &Table, file: &Path) -> Option<PathBuf> {
    // [camera]
    let mut calibration = None;
    if let Some(t) = cx.table(root, "camera", true) {
        cx.unknown(t, "camera", &["calibration"]);
        match t.get("calibration") {
            None => cx.push(t.span(), "camera.calibration", "missing key"),
            Some(i) => match i.as_str() {
                Some(s) if !s.trim().is_empty() => {
                    let base = file.parent().unwrap_or(Path::new("."));
                    calibration = Some(base.join(s));
                }
                _ => cx.push(
                    i.span(),
                    "camera.calibration",
                    "must be a non-empty string (path relative to rig.toml)",
                ),
            },
        }
    }
    calibration
}

/// The `[[joint]]` tables (at least one, at most [`MAX_JOINTS`]), base to tip.
fn parse_joints(cx: &mut Ctx<'_>, root: &Table) -> Vec<JointSpec> {
    // [[joint]]
    let mut joints = Vec::new();
    match root.get("joint") {
        None => cx.push(
            None,
            "joint",
            "missing [[joint]] tables (one per joint, base to tip)",
        ),
        Some(Item::ArrayOfTables(a)) => {
            if a.len() > MAX_JOINTS {
                cx.push(
                    a.get(MAX_JOINTS).and_then(|t| t.span()),
                    "joint",
                    format!(
                        "{} joints given; 1 to {MAX_JOINTS} are supported (the tables after the {MAX_JOINTS}rd are not read)",
                        a.len()
                    ),
                );
            }
            for (i, t) in a.iter().take(MAX_JOINTS).enumerate() {
                if let Some(joint) = parse_joint(cx, t, i) {
                    joints.push(joint);
                }
            }
            check_distinct_colours(cx, a, &joints);
        }
        Some(i) => cx.push(i.span(), "joint", "must be an array of tables [[joint]]"),
    }
    joints
}

/// Joint table `t`, the `i`th (from 0).
fn parse_joint(cx: &mut Ctx<'_>, t: &Table, i: usize) -> Option<JointSpec> {
    let path = format!("joint[{}]", i + 1);
    cx.unknown(t, &path, &["length_mm", "marker_length_mm", "colour"]);
    let len = cx.number(
        t,
        &path,
        "length_mm",
        true,
        positive,
        "must be a number of mm in (0, 1000]",
    );
    let mlen = cx.number(
        t,
        &path,
        "marker_length_mm",
        false,
        positive,
        "must be a number of mm in (0, 1000]",
    );
    let colour = parse_colour(cx, t, &path);
    if let (Some(length_mm), Some(colour)) = (len, colour) {
        Some(JointSpec {
            length_mm,
            marker_length_mm: mlen.unwrap_or(length_mm),
            colour,
        })
    } else {
        None
    }
}

/// Reports every joint whose colour an earlier joint already has.
fn check_distinct_colours(cx: &mut Ctx<'_>, a: &toml_edit::ArrayOfTables, joints: &[JointSpec]) {
    // Two joints of one colour cannot be told apart (each joint named once, with the
    // first joint it repeats).
    for i in 0..joints.len() {
        if let Some(j) = (0..i).find(|&j| joints[i].colour == joints[j].colour) {
            {
                cx.push(
                    a.get(i).and_then(|t| t.span()),
                    &format!("joint[{}].colour", i + 1),
                    format!(
                        "same colour as joint {}: joints must have distinct colours",
                        j + 1
                    ),
                );
            }
        }
    }
}

/// The `[module]` table (optional; each key defaults to [`ModuleSpec::default`]).
fn parse_module(cx: &mut Ctx<'_>, root: &Table) -> ModuleSpec {
    // [module]
    let mut module = ModuleSpec::default();
    if let Some(t) = cx.table(root, "module", false) {
        cx.unknown(
            t,
            "module",
            &[
                "vertebra_length_mm",
                "vertebra_diameter_mm",
                "tube_outer_diameter_mm",
                "tendon_offset_mm",
            ],
        );
        if let Some(v) = cx.number(
            t,
            "module",
            "vertebra_length_mm",
            false,
            positive,
            "must be a number of mm in (0, 1000]",
        ) {
            module.vertebra_length_mm = v;
        }
        if let Some(v) = cx.number(
            t,
            "module",
            "vertebra_diameter_mm",
            false,
            positive,
            "must be a number of mm in (0, 1000]",
        ) {
            module.vertebra_diameter_mm = v;
        }
        if let Some(v) = cx.number(
            t,
            "module",
            "tube_outer_diameter_mm",
            false,
            positive,
            "must be a number of mm in (0, 1000]",
        ) {
            module.tube_outer_diameter_mm = v;
        }
        if let Some(v) = cx.number(
            t,
            "module",
            "tendon_offset_mm",
            false,
            positive,
            "must be a number of mm in (0, 1000]",
        ) {
            module.tendon_offset_mm = v;
        }
        if let Err(e) = module.geometry(3.0).validate() {
            cx.push(t.span(), "module", e.to_string());
        }
    }
    module
}

fn parse_colour(cx: &mut Ctx<'_>, t: &Table, path: &str) -> Option<ColourSpec> {
    let key = join(path, "colour");
    let names = NAMED_COLOURS
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ");
    let Some(item) = t.get("colour") else {
        cx.push(t.span(), &key, "missing key");
        return None;
    };
    if let Some(s) = item.as_str() {
        let spec = ColourSpec::Named(s.to_string());
        if spec.range().is_none() {
            cx.push(item.span(), &key, format!("unknown colour \"{s}\" (expected one of {names}, or {{ hue_deg = [a, b], min_saturation, min_value }})"));
            return None;
        }
        return Some(spec);
    }
    let inline;
    let table: Option<&dyn toml_edit::TableLike> = match item {
        Item::Table(t) => Some(t),
        Item::Value(Value::InlineTable(t)) => {
            inline = t;
            Some(inline)
        }
        _ => None,
    };
    let Some(tab) = table else {
        cx.push(
            item.span(),
            &key,
            format!("must be a colour name ({names}) or an inline table"),
        );
        return None;
    };
    let mut ok = true;
    for (k, v) in tab.iter() {
        if !["hue_deg", "min_saturation", "min_value"].contains(&k) {
            cx.push(
                v.span().or(item.span()),
                &join(&key, k),
                "unknown key (expected one of: hue_deg, min_saturation, min_value)",
            );
            ok = false;
        }
    }
    let hue = tab.get("hue_deg").and_then(|v| v.as_array()).and_then(|a| {
        let v: Vec<f64> = a
            .iter()
            .filter_map(|x| x.as_float().or(x.as_integer().map(|i| i as f64)))
            .collect();
        (v.len() == 2 && a.len() == 2 && v.iter().all(|h| (0.0..=360.0).contains(h)))
            .then(|| [v[0], v[1]])
    });
    if hue.is_none() {
        cx.push(
            item.span(),
            &join(&key, "hue_deg"),
            "missing or invalid: expected [from, to] in 0…360 degrees",
        );
        ok = false;
    }
    let mut frac = |name: &str, default: f64| -> f64 {
        match tab.get(name) {
            None => default,
            Some(v) => match v.as_float().or(v.as_integer().map(|i| i as f64)) {
                Some(x) if (0.0..=1.0).contains(&x) => x,
                _ => {
                    cx.push(item.span(), &join(&key, name), "must be a number in 0…1");
                    ok = false;
                    default
                }
            },
        }
    };
    let min_saturation = frac("min_saturation", DEFAULT_MIN_SATURATION);
    let min_value = frac("min_value", DEFAULT_MIN_VALUE);
    match (ok, hue) {
        (true, Some(hue_deg)) => Some(ColourSpec::Custom(HueRange {
            hue_deg,
            min_saturation,
            min_value,
        })),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[pattern]
inner_corners = [19, 11]
square_mm = 2.0
marker_height_mm = 2.0
[camera]
calibration = "camera.yml"
[[joint]]
length_mm = 6.0
colour = "red"
[[joint]]
length_mm = 3.0
marker_length_mm = 2.5
colour = { hue_deg = [100, 140], min_saturation = 0.4 }
[module]
vertebra_length_mm = 5.0
"#;

    #[test]
    fn parses_the_documented_example() {
        let (rig, problems) = parse_rig(Path::new("/d/rig.toml"), GOOD);
        assert!(problems.is_empty(), "{problems:?}");
        let rig = rig.unwrap();
        assert_eq!(rig.pattern.inner_corners, [19, 11]);
        assert_eq!(rig.calibration, PathBuf::from("/d/camera.yml"));
        assert_eq!(rig.joints[0].marker_length_mm, 6.0);
        assert_eq!(rig.joints[1].marker_length_mm, 2.5);
        let r = rig.joints[1].colour.range().unwrap();
        assert_eq!(
            (r.hue_deg, r.min_saturation, r.min_value),
            ([100.0, 140.0], 0.4, 0.2)
        );
        assert!(rig.joints[0].colour.range().unwrap().contains_hue(355.0));
        assert!(rig.joints[0].colour.range().unwrap().contains_hue(5.0));
        assert!(!rig.joints[0].colour.range().unwrap().contains_hue(120.0));
        assert_eq!(rig.module.tube_outer_diameter_mm, 4.0);
    }

    #[test]
    fn lists_every_problem_with_line_and_key() {
        let bad = GOOD
            .replace("square_mm = 2.0", "square_mm = -2.0\nsquare_size = 2")
            .replace("calibration = \"camera.yml\"", "")
            .replace("colour = \"red\"", "colour = \"purple\"");
        let (rig, p) = parse_rig(Path::new("rig.toml"), &bad);
        assert!(rig.is_none());
        let text: Vec<String> = p.iter().map(|x| x.to_string()).collect();
        let all = text.join("\n");
        assert!(
            all.contains("rig.toml:4: pattern.square_mm: invalid value -2"),
            "{all}"
        );
        assert!(
            all.contains("rig.toml:5: pattern.square_size: unknown key"),
            "{all}"
        );
        assert!(all.contains("camera.calibration: missing key"), "{all}");
        assert!(
            all.contains("joint[1].colour: unknown colour \"purple\""),
            "{all}"
        );
        assert_eq!(p.len(), 4, "{all}");
    }

    #[test]
    fn syntax_errors_name_the_line() {
        let (_, p) = parse_rig(Path::new("rig.toml"), "[pattern]\nsquare_mm = = 2\n");
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].line, Some(2), "{}", p[0]);
    }
}
