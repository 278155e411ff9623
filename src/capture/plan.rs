//! Capture plans and load-cell logs: which frames to take and with which tension.
//!
//! - A **plan** (`--plan FILE`) is CSV `tension_n,case[,time_s]`: one capture per row, in order;
//!   `time_s` (seconds from the start of a video) picks the video frame nearest to it.
//! - A **tension log** (`--tension-log FILE`) is CSV `time_s,tension_n`, e.g. from a load cell
//!   sampled during a video. [`plateaus`] finds the loads: stretches where the tension has been
//!   steady for at least `settle_s`, one capture per stretch, at its end (the module has had the
//!   longest to settle), with the mean and spread of the tension over the last `settle_s`. The
//!   frame taken is the last one whose whole exposure (from its time stamp to the next frame's)
//!   lies inside the stretch.
//!
//! # Steady tension
//! The log's noise σ is estimated robustly from successive differences,
//! σ = 1.4826 · median |ΔT| / √2 (a ramp adds a constant to ΔT and barely moves the median when
//! most samples lie on plateaus). A sample *ends a steady window* when the samples of the
//! preceding `settle_s` all lie within [`STEADY_K`]·σ of their median and the means of the
//! window's first and last thirds differ by less than [`DRIFT_K`] standard errors (a slow ramp
//! inside the noise band still drifts). Consecutive samples that end steady windows form one
//! plateau. Units: seconds (`_s`), newtons (`_n`).

use std::path::{Path, PathBuf};
use thiserror::Error;

/// Samples of a steady window lie within this many σ of its median.
pub const STEADY_K: f64 = 4.5;
/// The first and last thirds of a steady window differ by less than this many standard errors.
pub const DRIFT_K: f64 = 4.0;
/// At most this many rows in a plan or log (a 1 kHz load cell logging for 14 hours).
pub const MAX_ROWS: usize = 50_000_000;
/// The largest tension a row may give (N): far beyond any tendon of this rig.
pub const MAX_TENSION_N: f64 = 1000.0;

/// A plan or log that cannot be used, naming the file and line.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlanError {
    /// A row that cannot be used.
    #[error("{path}:{line}: {message}")]
    Row {
        /// The plan or log file.
        path: PathBuf,
        /// The line (1-based) of the bad row.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// The file as a whole cannot be used (unreadable header or CSV, no rows, too few samples).
    #[error("{path}: {message}")]
    File {
        /// The plan or log file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// One planned capture.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRow {
    /// Tension to hang (N).
    pub tension_n: f64,
    /// The case number (the manifest's `case` column).
    pub case: u32,
    /// Video time of the frame to take (s), when given.
    pub time_s: Option<f64>,
    /// Line in the plan file.
    pub line: usize,
}

/// One load-cell sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogSample {
    /// Time of the sample (s).
    pub time_s: f64,
    /// Tension measured (N).
    pub tension_n: f64,
}

/// A steady stretch of the tension log and the capture it gives.
#[derive(Debug, Clone, PartialEq)]
pub struct Plateau {
    /// First and last sample times of the stretch (s).
    pub start_s: f64,
    /// Last sample time of the stretch (s), with `start_s`.
    pub end_s: f64,
    /// When to capture (s): the stretch's last sample.
    pub capture_s: f64,
    /// Mean and standard deviation of the tension over the `settle_s` before `capture_s` (N).
    pub tension_n: f64,
    /// Standard deviation of the tension over the same samples (N), with `tension_n`.
    pub spread_n: f64,
    /// Samples averaged.
    pub samples: usize,
}

fn columns<'t>(
    path: &Path,
    text: &'t str,
) -> Result<(csv::StringRecord, csv::Reader<&'t [u8]>), PlanError> {
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let h = r.headers().map_err(|e| PlanError::File {
        path: path.to_path_buf(),
        message: format!("unreadable header: {e}"),
    })?;
    Ok((h.clone(), r))
}

fn index(
    path: &Path,
    header: &csv::StringRecord,
    name: &str,
    required: bool,
) -> Result<Option<usize>, PlanError> {
    let i = header.iter().position(|h| h.eq_ignore_ascii_case(name));
    if i.is_none() && required {
        return Err(PlanError::Row {
            path: path.to_path_buf(),
            line: 1,
            message: format!(
                "missing column {name} (header: {})",
                header.iter().collect::<Vec<_>>().join(",")
            ),
        });
    }
    Ok(i)
}

fn number(
    path: &Path,
    line: usize,
    rec: &csv::StringRecord,
    i: usize,
    name: &str,
    ok: impl Fn(f64) -> bool,
    expected: &str,
) -> Result<f64, PlanError> {
    let raw = rec.get(i).unwrap_or("");
    let v: f64 = raw.parse().map_err(|_| PlanError::Row {
        path: path.to_path_buf(),
        line,
        message: format!("{name} = {raw:?}: not a number"),
    })?;
    if !(v.is_finite() && ok(v)) {
        return Err(PlanError::Row {
            path: path.to_path_buf(),
            line,
            message: format!("{name} = {raw}: {expected}"),
        });
    }
    Ok(v)
}

/// Parses a plan (`tension_n,case[,time_s]`).
pub fn parse_plan(path: &Path, text: &str) -> Result<Vec<PlanRow>, PlanError> {
    let (h, mut r) = columns(path, text)?;
    let it = index(path, &h, "tension_n", true)?.unwrap_or(0);
    let ic = index(path, &h, "case", true)?.unwrap_or(0);
    let itime = index(path, &h, "time_s", false)?;
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| PlanError::File {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
        if rows.len() >= MAX_ROWS {
            return Err(PlanError::Row {
                path: path.to_path_buf(),
                line,
                message: format!("more than {MAX_ROWS} rows"),
            });
        }
        let tension_n = number(
            path,
            line,
            &rec,
            it,
            "tension_n",
            |v| (0.0..=MAX_TENSION_N).contains(&v),
            &format!("a tension must lie in [0, {MAX_TENSION_N}] N"),
        )?;
        let case = number(
            path,
            line,
            &rec,
            ic,
            "case",
            |v| (1.0..=1000.0).contains(&v) && v.fract() == 0.0,
            "a loading case is a whole number 1…1000",
        )? as u32;
        let time_s = match itime {
            Some(i) if !rec.get(i).unwrap_or("").is_empty() => Some(number(
                path,
                line,
                &rec,
                i,
                "time_s",
                |v| v >= 0.0,
                "a time must be ≥ 0 s",
            )?),
            _ => None,
        };
        rows.push(PlanRow {
            tension_n,
            case,
            time_s,
            line,
        });
    }
    if rows.is_empty() {
        return Err(PlanError::File {
            path: path.to_path_buf(),
            message: "no rows".into(),
        });
    }
    Ok(rows)
}

/// Parses a tension log (`time_s,tension_n`), sorted by time; times must not repeat.
pub fn parse_log(path: &Path, text: &str) -> Result<Vec<LogSample>, PlanError> {
    let (h, mut r) = columns(path, text)?;
    let itime = index(path, &h, "time_s", true)?.unwrap_or(0);
    let it = index(path, &h, "tension_n", true)?.unwrap_or(0);
    let mut out: Vec<LogSample> = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| PlanError::File {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
        if out.len() >= MAX_ROWS {
            return Err(PlanError::Row {
                path: path.to_path_buf(),
                line,
                message: format!("more than {MAX_ROWS} rows"),
            });
        }
        let time_s = number(
            path,
            line,
            &rec,
            itime,
            "time_s",
            |v| v >= 0.0,
            "a time must be ≥ 0 s",
        )?;
        // A load cell may read slightly negative around zero load.
        let tension_n = number(
            path,
            line,
            &rec,
            it,
            "tension_n",
            |v| (-MAX_TENSION_N..=MAX_TENSION_N).contains(&v),
            &format!("a tension must lie in [-{MAX_TENSION_N}, {MAX_TENSION_N}] N"),
        )?;
        if let Some(prev) = out.last() {
            if time_s <= prev.time_s {
                return Err(PlanError::Row {
                    path: path.to_path_buf(),
                    line,
                    message: format!(
                        "time_s = {time_s} does not increase (previous row {})",
                        prev.time_s
                    ),
                });
            }
        }
        out.push(LogSample { time_s, tension_n });
    }
    if out.len() < 3 {
        return Err(PlanError::File {
            path: path.to_path_buf(),
            message: format!(
                "{}: a tension log needs at least 3",
                super::count(out.len() as u64, "sample")
            ),
        });
    }
    Ok(out)
}

use crate::numeric::stats::median;

/// Robust noise σ of the log (N) from successive differences.
pub fn noise_sigma_n(log: &[LogSample]) -> f64 {
    let mut d: Vec<f64> = log
        .windows(2)
        .map(|w| (w[1].tension_n - w[0].tension_n).abs())
        .collect();
    1.4826 * median(&mut d) / std::f64::consts::SQRT_2
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, var.sqrt())
}

/// The steady stretches of `log` (see the module docs), in time order.
pub fn plateaus(log: &[LogSample], settle_s: f64) -> Vec<Plateau> {
    // A floor for perfectly clean (simulated) logs: 1 µN.
    let sigma = noise_sigma_n(log).max(1e-6);
    let mut steady = vec![false; log.len()];
    let mut start = 0usize;
    for i in 0..log.len() {
        while log[i].time_s - log[start].time_s > settle_s {
            start += 1;
        }
        // The window must span (nearly) the whole settle time and hold enough samples.
        let first = if start > 0 { start - 1 } else { start };
        let spans = log[i].time_s - log[first].time_s >= settle_s * 0.999;
        let w: Vec<f64> = log[start..=i].iter().map(|s| s.tension_n).collect();
        if !spans || w.len() < 6 {
            continue;
        }
        let med = median(&mut w.clone());
        let within = w.iter().all(|x| (x - med).abs() <= STEADY_K * sigma);
        let third = w.len() / 3;
        let (m1, _) = mean_sd(&w[..third]);
        let (m3, _) = mean_sd(&w[w.len() - third..]);
        let se = sigma * (2.0 / third as f64).sqrt();
        steady[i] = within && (m1 - m3).abs() <= DRIFT_K * se;
    }
    let mut out = Vec::new();
    let mut i = 0;
    while i < log.len() {
        if !steady[i] {
            i += 1;
            continue;
        }
        let run_start = i;
        while i + 1 < log.len() && steady[i + 1] {
            i += 1;
        }
        // The detector accepts windows a little into the next ramp (its first samples still lie
        // inside the noise band). The ramp's onset is the change point of the stretch's tail:
        // the start of the last-samples segment whose mean departs most from the plateau's median
        // in standard errors, z = |Σ(T − median)| / (σ·√n); the tail is cut when z > 3.
        let mut end = i;
        let last_window: Vec<f64> = log[..=i]
            .iter()
            .rev()
            .take_while(|s| log[i].time_s - s.time_s <= settle_s)
            .map(|s| s.tension_n)
            .collect();
        let plateau_median = median(&mut last_window.clone());
        let mut best = (0.0, i);
        let mut sum = 0.0;
        for (n, j) in (run_start.max(i + 1 - last_window.len() / 2)..=i)
            .rev()
            .enumerate()
        {
            sum += log[j].tension_n - plateau_median;
            let z = sum.abs() / (sigma * ((n + 1) as f64).sqrt());
            if z > best.0 {
                best = (z, j);
            }
        }
        if best.0 > 3.0 && best.1 > run_start {
            end = best.1 - 1;
        }
        let capture_s = log[end].time_s;
        let w: Vec<f64> = log[..=end]
            .iter()
            .rev()
            .take_while(|s| capture_s - s.time_s <= settle_s)
            .map(|s| s.tension_n)
            .collect();
        let (m, sd) = mean_sd(&w);
        // The stretch began settle_s before the first sample that ended a steady window.
        let start_s = (log[run_start].time_s - settle_s).max(log[0].time_s);
        out.push(Plateau {
            start_s,
            end_s: capture_s,
            capture_s,
            tension_n: m,
            spread_n: sd,
            samples: w.len(),
        });
        i += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn plans_and_logs_name_their_bad_rows() {
        let p = Path::new("plan.csv");
        let rows = parse_plan(p, "tension_n,case,time_s\n2.98,1,0.5\n3.47,1,\n").unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].time_s, Some(0.5));
        assert_eq!(rows[1].time_s, None);
        let e = parse_plan(p, "tension_n,case\n2.98,1\n-1,1\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("plan.csv:3: tension_n = -1"), "{e}");
        let e = parse_plan(p, "tension,case\n1,1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing column tension_n"), "{e}");
        let e = parse_plan(p, "tension_n,case\n1,1.5\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("plan.csv:2: case"), "{e}");
        let e = parse_plan(p, "tension_n,case\nnan,1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("plan.csv:2"), "{e}");
        let l = Path::new("log.csv");
        let e = parse_log(l, "time_s,tension_n\n0,1\n0.1,1\n0.1,1\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("log.csv:4: time_s = 0.1 does not increase"),
            "{e}"
        );
    }

    /// Seven loads with Gaussian noise and linear ramps between: exactly seven plateaus, each
    /// mean within 3 standard errors of its load.
    #[test]
    fn steps_with_ramps_give_one_plateau_per_load() {
        let loads = [2.98, 3.47, 3.96, 4.45, 4.94, 5.43, 5.92];
        let (hold_s, ramp_s, rate_hz, sigma) = (4.0, 1.5, 50.0, 0.01);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let noise = Normal::new(0.0, sigma).unwrap();
        let mut log = Vec::new();
        let mut t = 0.0;
        let dt = 1.0 / rate_hz;
        let mut prev = 0.0;
        for &l in &loads {
            // ramp from the previous load, then hold
            let mut s = 0.0;
            while s < ramp_s {
                log.push(LogSample {
                    time_s: t,
                    tension_n: prev + (l - prev) * s / ramp_s + noise.sample(&mut rng),
                });
                s += dt;
                t += dt;
            }
            let mut s = 0.0;
            while s < hold_s {
                log.push(LogSample {
                    time_s: t,
                    tension_n: l + noise.sample(&mut rng),
                });
                s += dt;
                t += dt;
            }
            prev = l;
        }
        let est = noise_sigma_n(&log);
        assert!(
            (est / sigma - 1.0).abs() < 0.15,
            "σ estimate {est} vs {sigma}"
        );
        let p = plateaus(&log, 1.0);
        assert_eq!(p.len(), 7, "{p:#?}");
        for (pl, l) in p.iter().zip(loads) {
            let se = sigma / (pl.samples as f64).sqrt();
            assert!(
                (pl.tension_n - l).abs() < 3.0 * se + 1e-12,
                "{} vs {l}",
                pl.tension_n
            );
            assert!(pl.spread_n < 1.5 * sigma);
        }
    }
}
