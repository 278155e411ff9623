//! Numbers and value lists as a user types them on the command line or in a settings file: a
//! finite number, a number within its bounds, a bounded count, and the value-list syntax
//! `a,b,c`, `start:stop:step` (inclusive) or `start:stop@n` (n evenly spaced values including
//! both ends). Every refusal names the parameter and the value given.
//!
//! Values carry the units of the parameter they are given for; nothing here converts units.

use thiserror::Error;

/// A value refused, with the parameter's name, the value and what was expected.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{0}")]
pub struct ValueError(pub String);

type Result<T> = std::result::Result<T, ValueError>;

macro_rules! bail {
    ($($t:tt)*) => {
        return Err(ValueError(format!($($t)*)))
    };
}

/// Most values a value list may hold (a range or `@n` beyond it is refused, not truncated).
pub const MAX_VALUES: usize = 1_000_000;

/// The value parser of every numeric command-line flag: a finite number (NaN and ±inf are
/// refused with the value in the message; the command line names the flag and exits with code 2).
pub fn finite_f64(s: &str) -> std::result::Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{v} is not a finite number"))
    }
}

/// `value` of `flag` within [lo, hi] (`what`: unit and where the bound comes from).
pub fn in_range(flag: &str, value: f64, lo: f64, hi: f64, what: &str) -> Result<f64> {
    if !(value.is_finite() && (lo..=hi).contains(&value)) {
        bail!(
            "invalid {flag} = {}: must lie in [{lo}, {hi}] {what}",
            show(value)
        );
    }
    Ok(value)
}

/// A value as a user would type it: exponent notation when very large or small (Rust's `{}`
/// would print 1e308 with 309 digits).
pub fn show(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A count flag at most `max` (`what`: why the bound).
pub fn count_at_most(flag: &str, value: usize, max: usize, what: &str) -> Result<usize> {
    if value > max {
        bail!("invalid {flag} = {value}: at most {max} ({what})");
    }
    Ok(value)
}

/// Parses a value list: `a,b,c`, an inclusive range `start:stop:step`, or `start:stop@n` for n
/// evenly spaced values including both ends.
pub fn parse_values(name: &str, spec: &str) -> Result<Vec<f64>> {
    let num = |s: &str| -> Result<f64> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|e| ValueError(format!("{name}: '{s}' is not a number: {e}")))?;
        if !v.is_finite() {
            bail!("{name}: value {v} is not finite");
        }
        Ok(v)
    };
    if let Some((range, n)) = spec.split_once('@') {
        let (a, b) = range
            .split_once(':')
            .ok_or_else(|| ValueError(format!("{name}: '{spec}' is not start:stop@n")))?;
        let (a, b) = (num(a)?, num(b)?);
        let n: usize = n
            .trim()
            .parse()
            .map_err(|e| ValueError(format!("{name}: '{n}' is not a count: {e}")))?;
        if n < 1 {
            bail!("{name}: count must be ≥ 1, got {n}");
        }
        if n > MAX_VALUES {
            bail!("{name}: '{spec}' asks for {n} values; at most {MAX_VALUES}");
        }
        if n == 1 {
            return Ok(vec![a]);
        }
        return Ok((0..n)
            .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
            .collect());
    }
    let parts: Vec<&str> = spec.split(':').collect();
    match parts.as_slice() {
        [a, b, step] => {
            let (a, b, step) = (num(a)?, num(b)?, num(step)?);
            if step <= 0.0 || b < a {
                bail!("{name}: range {spec} needs start ≤ stop and step > 0");
            }
            let n = ((b - a) / step + 1e-9).floor() as usize;
            if n >= MAX_VALUES {
                bail!(
                    "{name}: range {spec} has {} values; at most {MAX_VALUES}",
                    n.saturating_add(1)
                );
            }
            Ok((0..=n).map(|i| a + step * i as f64).collect())
        }
        [_single] => {
            if spec.split(',').count() > MAX_VALUES {
                bail!("{name}: list has more than {MAX_VALUES} values");
            }
            spec.split(',').map(num).collect()
        }
        _ => bail!(
            "{name}: '{spec}' is neither a list a,b,c nor a range start:stop:step or start:stop@n"
        ),
    }
}

/// A value list with one value for each of `n` items (`item`: their name) or one for all
/// (`name`: the flag).
pub fn per_item(name: &str, spec: &str, n: usize, item: &str) -> Result<Vec<f64>> {
    let v = parse_values(name, spec)?;
    match v.len() {
        1 => Ok(vec![v[0]; n]),
        k if k == n => Ok(v),
        k => bail!("{name}: {k} values for {n} {item}s (give one, or one per {item})"),
    }
}

/// The `:`-separated numbers of a spec such as `FRAME:JOINT:FRACTION` (exactly `fields`, each
/// a number; `usage` names the expected form in the message).
pub fn colon_fields(flag: &str, spec: &str, fields: usize, usage: &str) -> Result<Vec<f64>> {
    let bad = || ValueError(format!("{flag} '{spec}': expected {usage}"));
    let v: Vec<f64> = spec
        .split(':')
        .map(|p| p.trim().parse::<f64>().map_err(|_| bad()))
        .collect::<Result<_>>()?;
    if v.len() != fields || v.iter().any(|x| !x.is_finite()) {
        return Err(bad());
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_lists() {
        assert_eq!(parse_values("x", "1,2.5,3").unwrap(), vec![1.0, 2.5, 3.0]);
        assert_eq!(parse_values("x", "0:10:5").unwrap(), vec![0.0, 5.0, 10.0]);
        assert_eq!(parse_values("x", "0:1@3").unwrap(), vec![0.0, 0.5, 1.0]);
        assert!(parse_values("x", "a,b")
            .unwrap_err()
            .to_string()
            .contains("'a'"));
        assert!(parse_values("x", "1:0:1").is_err());
        assert!(parse_values("x", "nan").is_err());
    }
}
