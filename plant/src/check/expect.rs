//! `[[expect]]`: what a run must show, over the JSON report (dotted key paths) or over trace
//! signals (trace column names, in a time window), and `no-trips`. Each result carries the
//! measured value, so a failure says how far off the run was.

use crate::trace::col;
use crate::trace::read::{TraceReadError, TraceReader};
use serde::Deserialize;
use std::fmt;
use std::path::Path;

/// An `[[expect]]` table as written (checked into an [`Expectation`] by [`Self::check`]).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct ExpectationSpec {
    key: Option<String>,
    signal: Option<String>,
    no_trips: Option<bool>,
    min: Option<f64>,
    max: Option<f64>,
    after_s: Option<f64>,
    before_s: Option<f64>,
    of: Option<Statistic>,
}

/// What of a signal's samples in the window is compared with `min` / `max`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Statistic {
    /// Every sample (measured: the smallest and the largest).
    Each,
    /// The mean of the samples.
    Mean,
    /// The largest absolute value.
    MaxAbs,
}

/// Allowed range of a measured value (both ends inclusive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower limit.
    pub min: Option<f64>,
    /// Upper limit.
    pub max: Option<f64>,
}

impl Bounds {
    fn holds(&self, v: f64) -> bool {
        !v.is_nan() && self.min.is_none_or(|m| v >= m) && self.max.is_none_or(|m| v <= m)
    }
}

impl fmt::Display for Bounds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.min, self.max) {
            (Some(a), Some(b)) => write!(f, "in [{a}, {b}]"),
            (Some(a), None) => write!(f, ">= {a}"),
            (None, Some(b)) => write!(f, "<= {b}"),
            (None, None) => write!(f, "anything"),
        }
    }
}

/// A checked expectation.
#[derive(Debug, Clone, PartialEq)]
pub enum Expectation {
    /// A number in the JSON report at a dotted key path.
    Report {
        /// e.g. `characteristics.derrick_motor_torque_max_nm`.
        key: String,
        /// Allowed range.
        bounds: Bounds,
    },
    /// A trace column in the time window [after_s, before_s] of simulated time.
    Signal {
        /// Trace column name with unit, e.g. `derrick_speed[rad/s]`.
        signal: String,
        /// Window start \[s\].
        after_s: f64,
        /// Window end \[s\].
        before_s: f64,
        /// What is compared.
        of: Statistic,
        /// Allowed range.
        bounds: Bounds,
    },
    /// Neither drive's status shows tripped in any trace sample.
    NoTrips,
}

impl ExpectationSpec {
    /// Check the combination of keys; errors are (key, message).
    pub fn check(&self, duration_s: f64) -> Result<Expectation, (String, String)> {
        let err = |k: &str, m: &str| Err((k.to_string(), m.to_string()));
        let bounds = Bounds {
            min: self.min,
            max: self.max,
        };
        for (k, v) in [("min", self.min), ("max", self.max)] {
            if v.is_some_and(|v| !v.is_finite()) {
                return err(k, "must be a finite number");
            }
        }
        let window = self.after_s.is_some() || self.before_s.is_some() || self.of.is_some();
        match (&self.key, &self.signal, self.no_trips) {
            (Some(key), None, None) => {
                if window {
                    return err("key", "after-s, before-s and of apply to `signal` only");
                }
                if bounds.min.is_none() && bounds.max.is_none() {
                    return err("key", "needs `min`, `max` or both");
                }
                if key.is_empty() || key.split('.').any(str::is_empty) {
                    return err("key", "expected a dotted path like `energy.residual_rel`");
                }
                Ok(Expectation::Report {
                    key: key.clone(),
                    bounds,
                })
            }
            (None, Some(signal), None) => {
                if bounds.min.is_none() && bounds.max.is_none() {
                    return err("signal", "needs `min`, `max` or both");
                }
                if !crate::trace::COLUMNS.contains(&signal.as_str()) {
                    return Err((
                        "signal".into(),
                        format!(
                            "`{signal}` is not a trace column (columns: {})",
                            crate::trace::COLUMNS.join(", ")
                        ),
                    ));
                }
                let after_s = self.after_s.unwrap_or(0.0);
                let before_s = self.before_s.unwrap_or(duration_s);
                if !(after_s.is_finite() && after_s >= 0.0 && after_s <= duration_s) {
                    return err("after-s", "expected a simulated time in [0, duration-s] s");
                }
                if !(before_s.is_finite() && before_s >= after_s) {
                    return err("before-s", "expected a simulated time >= after-s");
                }
                Ok(Expectation::Signal {
                    signal: signal.clone(),
                    after_s,
                    before_s,
                    of: self.of.unwrap_or(Statistic::Each),
                    bounds,
                })
            }
            (None, None, Some(true)) => {
                if window || self.min.is_some() || self.max.is_some() {
                    return err("no-trips", "takes no other keys");
                }
                Ok(Expectation::NoTrips)
            }
            (None, None, Some(false)) => err(
                "no-trips",
                "`false` checks nothing: to expect a trip, bound a status signal (e.g. \
                 signal = \"derrick_status[-]\", min = 2)",
            ),
            (None, None, None) => err("key", "an [[expect]] needs `key`, `signal` or `no-trips`"),
            _ => err("key", "give exactly one of `key`, `signal` and `no-trips`"),
        }
    }
}

/// What a run showed for one expectation.
#[derive(Debug, Clone, PartialEq)]
pub enum Measured {
    /// One number.
    Value(f64),
    /// The smallest and largest sample.
    Range {
        /// Smallest.
        min: f64,
        /// Largest.
        max: f64,
    },
    /// The first trip: drive and simulated time \[s\]; `None`: no trip.
    Trip(Option<(&'static str, f64)>),
    /// Nothing to measure (a missing key, an empty window): why.
    Missing(String),
}

impl fmt::Display for Measured {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Measured::Value(v) => write!(f, "{v}"),
            Measured::Range { min, max } => write!(f, "[{min}, {max}]"),
            Measured::Trip(None) => write!(f, "no trip"),
            Measured::Trip(Some((d, t))) => write!(f, "{d} drive tripped at t = {t:.4} s"),
            Measured::Missing(why) => write!(f, "nothing measured: {why}"),
        }
    }
}

/// One evaluated expectation.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpectOutcome {
    /// The expectation.
    pub expectation: Expectation,
    /// What the run showed.
    pub measured: Measured,
    /// Whether it holds.
    pub passed: bool,
}

impl Expectation {
    /// What is checked, in words.
    pub fn describe(&self) -> String {
        match self {
            Expectation::Report { key, bounds } => format!("report {key} {bounds}"),
            Expectation::Signal {
                signal,
                after_s,
                before_s,
                of,
                bounds,
            } => {
                let what = match of {
                    Statistic::Each => "each sample",
                    Statistic::Mean => "mean",
                    Statistic::MaxAbs => "max |value|",
                };
                format!("{signal} for t in [{after_s}, {before_s}] s: {what} {bounds}")
            }
            Expectation::NoTrips => "no drive trips".into(),
        }
    }
}

impl fmt::Display for ExpectOutcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let verdict = if self.passed { "PASS" } else { "FAIL" };
        write!(
            f,
            "{verdict} {}: measured {}",
            self.expectation.describe(),
            self.measured
        )
    }
}

/// The number at a dotted key path of a JSON value (array elements by index).
fn lookup(report: &serde_json::Value, key: &str) -> Result<f64, String> {
    let mut v = report;
    for (depth, part) in key.split('.').enumerate() {
        let next = match v {
            serde_json::Value::Object(m) => m.get(part),
            serde_json::Value::Array(a) => part.parse::<usize>().ok().and_then(|i| a.get(i)),
            _ => None,
        };
        v = next.ok_or_else(|| {
            let at = key.split('.').take(depth).collect::<Vec<_>>().join(".");
            let keys = match v {
                serde_json::Value::Object(m) => m.keys().cloned().collect::<Vec<_>>().join(", "),
                _ => "none (not a table)".into(),
            };
            format!(
                "the report has no `{part}` at `{}` (keys there: {keys})",
                if at.is_empty() { "top level" } else { &at }
            )
        })?;
    }
    match v {
        serde_json::Value::Number(n) => n.as_f64().ok_or_else(|| format!("`{key}` is not an f64")),
        serde_json::Value::Bool(b) => Ok(f64::from(u8::from(*b))),
        other => Err(format!("`{key}` is not a number but {other}")),
    }
}

/// Per-signal accumulator over the window.
#[derive(Debug, Clone, Copy)]
struct Acc {
    column: usize,
    n: u64,
    sum: f64,
    min: f64,
    max: f64,
    max_abs: f64,
}

/// Evaluate `expectations` against a run's JSON `report` and its CSV `trace`.
pub fn evaluate(
    expectations: &[Expectation],
    report: &serde_json::Value,
    trace: &Path,
) -> Result<Vec<ExpectOutcome>, TraceReadError> {
    let mut reader = TraceReader::open(trace)?;
    let [time, slew, derrick] =
        reader.columns([col::TIME, col::SLEW_STATUS, col::DERRICK_STATUS])?;
    let mut accs = Vec::new();
    for e in expectations {
        if let Expectation::Signal { signal, .. } = e {
            accs.push(Acc {
                column: reader.column(signal)?,
                n: 0,
                sum: 0.0,
                min: f64::INFINITY,
                max: f64::NEG_INFINITY,
                max_abs: 0.0,
            });
        }
    }
    let windows: Vec<(f64, f64)> = expectations
        .iter()
        .filter_map(|e| match e {
            Expectation::Signal {
                after_s, before_s, ..
            } => Some((*after_s, *before_s)),
            _ => None,
        })
        .collect();
    let mut trip: Option<(&'static str, f64)> = None;
    let mut row = Vec::new();
    while reader.next_row(&mut row)?.is_some() {
        let t = row[time];
        if trip.is_none() {
            if row[slew] == 2.0 {
                trip = Some(("slewing", t));
            } else if row[derrick] == 2.0 {
                trip = Some(("derricking", t));
            }
        }
        for (a, &(lo, hi)) in accs.iter_mut().zip(&windows) {
            if t >= lo && t <= hi {
                let v = row[a.column];
                a.n += 1;
                a.sum += v;
                a.min = a.min.min(v);
                a.max = a.max.max(v);
                a.max_abs = a.max_abs.max(v.abs());
            }
        }
    }
    let mut accs = accs.into_iter();
    Ok(expectations
        .iter()
        .map(|e| {
            let (measured, passed) = match e {
                Expectation::Report { key, bounds } => match lookup(report, key) {
                    Ok(v) => (Measured::Value(v), bounds.holds(v)),
                    Err(why) => (Measured::Missing(why), false),
                },
                Expectation::Signal { of, bounds, .. } => {
                    let a = accs.next().expect("one accumulator per signal");
                    if a.n == 0 {
                        (
                            Measured::Missing("no trace sample in the window".into()),
                            false,
                        )
                    } else {
                        match of {
                            Statistic::Each => (
                                Measured::Range {
                                    min: a.min,
                                    max: a.max,
                                },
                                bounds.holds(a.min) && bounds.holds(a.max),
                            ),
                            Statistic::Mean => {
                                let m = a.sum / a.n as f64;
                                (Measured::Value(m), bounds.holds(m))
                            }
                            Statistic::MaxAbs => {
                                (Measured::Value(a.max_abs), bounds.holds(a.max_abs))
                            }
                        }
                    }
                }
                Expectation::NoTrips => (Measured::Trip(trip), trip.is_none()),
            };
            ExpectOutcome {
                expectation: e.clone(),
                measured,
                passed,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dotted_keys_find_numbers_and_name_what_is_missing() {
        let r = serde_json::json!({"energy": {"residual_rel": 1e-9}, "trace_rows": [5, 0]});
        assert_eq!(lookup(&r, "energy.residual_rel"), Ok(1e-9));
        assert_eq!(lookup(&r, "trace_rows.0"), Ok(5.0));
        let e = lookup(&r, "energy.nope").unwrap_err();
        assert!(e.contains("`nope`") && e.contains("residual_rel"), "{e}");
    }

    #[test]
    fn bounds_are_inclusive_and_refuse_nan() {
        let b = Bounds {
            min: Some(1.0),
            max: Some(2.0),
        };
        assert!(b.holds(1.0) && b.holds(2.0) && !b.holds(2.0 + 1e-12) && !b.holds(f64::NAN));
    }
}
