//! Factors and levels of the print experiment (Section 2.7.1): printer, resin colour, print
//! orientation, layer height and tendon-channel diameter.
//!
//! A level has a canonical key (what the tool writes: `anycubic`, `grey`, `45`, `0.025`, `0.6`),
//! the dissertation's label, and for numeric factors its value, so `0.05`, `0.050 mm` and `0.050`
//! are the same level. Factors are ordered as in Eqs 2.7–2.11; that order is also the order of
//! the sequential sums of squares in [`super::glm`].

use serde::Serialize;

/// One level of a factor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Level {
    /// Canonical text written by the tool, e.g. `anycubic`, `45`, `0.025`.
    pub key: String,
    /// The dissertation's label, e.g. `Anycubic`, `45°`, `0.025mm`.
    pub label: String,
    /// The level's value for numeric factors (degrees or mm, as the factor's name says).
    pub value: Option<f64>,
    /// Other spellings accepted on input (lower case).
    pub aliases: Vec<String>,
}

/// A categorical factor of the general linear model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FactorSpec {
    /// Column name in measurement files, with its unit: `printer`, `orientation_deg`, …
    pub name: String,
    /// The dissertation's name: `Printer`, `Resin Color`, `Orientation`, …
    pub label: String,
    /// Levels in coding order; the last one's effect is minus the sum of the others.
    pub levels: Vec<Level>,
    /// True when levels are numbers (matched by value, not spelling).
    pub numeric: bool,
    /// False when the levels were taken from the data (`--any-levels`) instead of the design.
    pub standard: bool,
}

/// Relative tolerance for matching a numeric level (`0.05` = `0.050`).
const NUMERIC_LEVEL_RTOL: f64 = 1e-6;

fn level(key: &str, label: &str, value: Option<f64>, aliases: &[&str]) -> Level {
    Level {
        key: key.into(),
        label: label.into(),
        value,
        aliases: aliases.iter().map(|s| s.to_string()).collect(),
    }
}

/// The five factors of Section 2.7.1 in the order of Eqs 2.7–2.11.
pub fn standard_factors() -> Vec<FactorSpec> {
    let cat = |name: &str, label: &str, levels: Vec<Level>| FactorSpec {
        name: name.into(),
        label: label.into(),
        levels,
        numeric: false,
        standard: true,
    };
    let num = |name: &str, label: &str, unit: &str, values: &[(&str, f64)]| FactorSpec {
        name: name.into(),
        label: label.into(),
        levels: values
            .iter()
            .map(|(k, v)| level(k, &format!("{k}{unit}"), Some(*v), &[]))
            .collect(),
        numeric: true,
        standard: true,
    };
    vec![
        cat(
            "printer",
            "Printer",
            vec![
                level(
                    "anycubic",
                    "Anycubic",
                    None,
                    &["anycubic photon-s", "photon-s", "photon s"],
                ),
                level(
                    "formlabs",
                    "Formlabs",
                    None,
                    &["formlabs form3b", "form3b", "form3", "form 3b"],
                ),
                level("peopoly", "Peopoly", None, &["peopoly phenom", "phenom"]),
            ],
        ),
        cat(
            "resin",
            "Resin Color",
            vec![
                level("clear", "Clear", None, &["transparent"]),
                level("grey", "Gray", None, &["gray"]),
            ],
        ),
        num(
            "orientation_deg",
            "Orientation",
            "°",
            &[("45", 45.0), ("90", 90.0)],
        ),
        num(
            "layer_height_mm",
            "Layer Height",
            "mm",
            &[("0.025", 0.025), ("0.050", 0.050)],
        ),
        num(
            "channel_dia_mm",
            "Channel Dia",
            "mm",
            &[("0.6", 0.6), ("0.7", 0.7), ("0.8", 0.8)],
        ),
    ]
}

/// The standard factor named `name` (case-insensitive), if any.
pub fn standard_factor(name: &str) -> Option<FactorSpec> {
    let n = name.trim().to_ascii_lowercase();
    standard_factors().into_iter().find(|f| f.name == n)
}

/// Parses a number with an optional unit suffix (`45°`, `45deg`, `0.05 mm`).
pub(crate) fn parse_numeric_level(text: &str) -> Option<f64> {
    let t = text.trim().to_ascii_lowercase();
    let t = t
        .trim_end_matches('°')
        .trim_end_matches("deg")
        .trim_end_matches("mm")
        .trim();
    t.parse::<f64>().ok().filter(|v| v.is_finite())
}

impl FactorSpec {
    /// Index of the level spelled `text`, matching keys, labels, aliases, and values for numeric
    /// factors. `None` for an unknown level.
    pub fn parse_level(&self, text: &str) -> Option<usize> {
        let t = text.trim().to_lowercase();
        if t.is_empty() {
            return None;
        }
        if self.numeric {
            if let Some(v) = parse_numeric_level(&t) {
                return self.levels.iter().position(|l| match l.value {
                    Some(lv) => (v - lv).abs() <= NUMERIC_LEVEL_RTOL * lv.abs().max(1e-12),
                    None => false,
                });
            }
        }
        self.levels
            .iter()
            .position(|l| l.key == t || l.label.to_lowercase() == t || l.aliases.contains(&t))
    }

    /// The levels as `a, b, c` for messages.
    pub fn level_list(&self) -> String {
        self.levels
            .iter()
            .map(|l| l.key.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// A factor whose levels are the distinct values `observed` (for `--any-levels`): the
    /// standard levels first where a value matches one, then the others in sorted order
    /// (numerically when all are numbers).
    pub fn open(name: &str, observed: &[String]) -> FactorSpec {
        let std = standard_factor(name);
        let mut levels: Vec<Level> = Vec::new();
        let mut extra: Vec<String> = Vec::new();
        for o in observed {
            let t = o.trim().to_lowercase();
            if t.is_empty() {
                continue;
            }
            if let Some(s) = &std {
                if let Some(i) = s.parse_level(&t) {
                    if !levels.iter().any(|l| l.key == s.levels[i].key) {
                        levels.push(s.levels[i].clone());
                    }
                    continue;
                }
            }
            if !extra.contains(&t) {
                extra.push(t);
            }
        }
        if let Some(s) = &std {
            levels.sort_by_key(|l| s.levels.iter().position(|x| x.key == l.key));
        }
        let all_numeric = extra.iter().all(|e| parse_numeric_level(e).is_some());
        if all_numeric {
            extra.sort_by(|a, b| {
                parse_numeric_level(a)
                    .unwrap_or(0.0)
                    .total_cmp(&parse_numeric_level(b).unwrap_or(0.0))
            });
        } else {
            extra.sort();
        }
        let numeric = std.as_ref().map(|s| s.numeric).unwrap_or(false) && all_numeric;
        levels.extend(extra.into_iter().map(|e| Level {
            value: if numeric {
                parse_numeric_level(&e)
            } else {
                None
            },
            label: e.clone(),
            key: e,
            aliases: vec![],
        }));
        FactorSpec {
            name: name.trim().to_ascii_lowercase(),
            label: std
                .as_ref()
                .map(|s| s.label.clone())
                .unwrap_or_else(|| name.to_string()),
            levels,
            numeric,
            standard: false,
        }
    }
}

/// What a response measures, for labels and for ranking.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ResponseKind {
    /// A dimension in mm (the vertebra diameter): best is closest to the design value.
    DimensionMm,
    /// A quality score 1 (poor) … 3 (excellent): best is highest.
    Score,
    /// A response the tool does not know: ranked by highest value.
    Other,
}

/// The responses of Eqs 2.7–2.11: (column name, equation, dissertation's name).
pub const STANDARD_RESPONSES: [(&str, &str, &str); 5] = [
    ("diameter_mm", "2.7", "Avg. Vertebrae Diameter"),
    ("channel_a_score", "2.8", "ChA"),
    ("channel_b_score", "2.9", "ChB"),
    ("prongs_score", "2.10", "Prongs"),
    ("pins_score", "2.11", "Pins"),
];

/// The kind of the response column `name`.
pub fn response_kind(name: &str) -> ResponseKind {
    match name {
        "diameter_mm" => ResponseKind::DimensionMm,
        n if STANDARD_RESPONSES.iter().any(|r| r.0 == n) => ResponseKind::Score,
        _ => ResponseKind::Other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_parse_by_value_and_alias() {
        let f = standard_factors();
        assert_eq!(f[0].parse_level("Form3B"), Some(1));
        assert_eq!(f[1].parse_level("gray"), Some(1));
        assert_eq!(f[2].parse_level("90°"), Some(1));
        assert_eq!(f[3].parse_level("0.05"), Some(1));
        assert_eq!(f[3].parse_level("0.050 mm"), Some(1));
        assert_eq!(f[4].parse_level("0.60"), Some(0));
        assert_eq!(f[2].parse_level("60"), None);
        assert_eq!(f[0].parse_level("prusa"), None);
        assert_eq!(f[0].parse_level(""), None);
    }

    #[test]
    fn open_levels_keep_standard_order_then_sorted_extras() {
        let obs: Vec<String> = ["prusa", "Formlabs", "anycubic", "elegoo"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let f = FactorSpec::open("printer", &obs);
        let keys: Vec<&str> = f.levels.iter().map(|l| l.key.as_str()).collect();
        assert_eq!(keys, ["anycubic", "formlabs", "elegoo", "prusa"]);
    }
}
