//! Scenario files: TOML, kebab-case keys, every key documented in `docs/scenarios.md`, unknown
//! keys refused naming them. A scenario says how long the plant runs and on which clock, which
//! controller drives it, which control requests (faults, wind, load) come at which simulated
//! times, what the run must show ([`super::expect`]) and, optionally, how fast the controller
//! answers (`[bench]`, [`super::bench`]).

use super::expect::{Expectation, ExpectationSpec};
use crane_controller_sdk::wire::control::{control_kind as kind, drive_id};
use crane_controller_sdk::wire::ControlRequest;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a scenario file could not be loaded. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("scenario {path}: cannot read it: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// OS error.
        #[source]
        source: std::io::Error,
    },
    /// Not TOML, an unknown key, a wrong type (the message names the key and its line).
    #[error("scenario {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// Parsed, but a value is not usable.
    #[error("scenario {path}: `{key}`: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The key (dotted, e.g. `expect[2].signal`).
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// Which clock the plant runs on (`serve --clock`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Clock {
    /// Each period waits for the controller's command: deterministic, any machine load.
    Lockstep,
    /// Wall-clock paced: needs a free core for the plant and one for the controller.
    Realtime,
}

/// A drive, as scenario files name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Drive {
    /// The slewing drive.
    Slewing,
    /// The derricking drive.
    Derricking,
}

impl Drive {
    fn wire(self) -> u32 {
        match self {
            Drive::Slewing => drive_id::SLEWING,
            Drive::Derricking => drive_id::DERRICKING,
        }
    }
}

/// Encoder health of an `encoder` event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EncoderMode {
    /// Healthy.
    Ok,
    /// The reading stops.
    Frozen,
    /// Gaussian noise of `sigma-rad` on the angle.
    Noisy,
}

/// One `[[event]]`: a control request of the plant's control service (what `crane-plant
/// fault --at` sends) at a simulated time.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(tag = "request", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Event {
    /// The load mass becomes `kg`.
    #[serde(rename_all = "kebab-case")]
    LoadMass {
        /// Simulated time \[s\].
        at_s: f64,
        /// New load mass \[kg\].
        kg: f64,
    },
    /// Wind on the slewing part and the load (all zero ends it).
    #[serde(rename_all = "kebab-case")]
    Wind {
        /// Simulated time \[s\].
        at_s: f64,
        /// Torque on the slewing part [N·m].
        #[serde(default)]
        torque_nm: f64,
        /// Radial force on the load, outward positive \[N\].
        #[serde(default)]
        radial_n: f64,
        /// Tangential force on the load \[N\].
        #[serde(default)]
        tangential_n: f64,
    },
    /// Inverter phase a of a drive opens (or is restored).
    #[serde(rename_all = "kebab-case")]
    PhaseLoss {
        /// Simulated time \[s\].
        at_s: f64,
        /// Which drive.
        drive: Drive,
        /// Restore the phase instead.
        #[serde(default)]
        restore: bool,
    },
    /// DC-link voltage of a drive.
    #[serde(rename_all = "kebab-case")]
    DcLink {
        /// Simulated time \[s\].
        at_s: f64,
        /// Which drive.
        drive: Drive,
        /// DC-link voltage \[V\].
        volts: f64,
    },
    /// Encoder fault of a drive.
    #[serde(rename_all = "kebab-case")]
    Encoder {
        /// Simulated time \[s\].
        at_s: f64,
        /// Which drive.
        drive: Drive,
        /// Health.
        mode: EncoderMode,
        /// Noise σ \[rad\] (mode `noisy`).
        #[serde(default)]
        sigma_rad: f64,
    },
    /// Current-sensor offsets of a drive.
    #[serde(rename_all = "kebab-case")]
    CurrentOffset {
        /// Simulated time \[s\].
        at_s: f64,
        /// Which drive.
        drive: Drive,
        /// Offset on phase a \[A\].
        #[serde(default)]
        phase_a_a: f64,
        /// Offset on phase b \[A\].
        #[serde(default)]
        phase_b_a: f64,
    },
    /// Every injected fault cleared.
    #[serde(rename_all = "kebab-case")]
    ClearFaults {
        /// Simulated time \[s\].
        at_s: f64,
    },
}

impl Event {
    /// Simulated time of the event \[s\].
    pub fn at_s(&self) -> f64 {
        match *self {
            Event::LoadMass { at_s, .. }
            | Event::Wind { at_s, .. }
            | Event::PhaseLoss { at_s, .. }
            | Event::DcLink { at_s, .. }
            | Event::Encoder { at_s, .. }
            | Event::CurrentOffset { at_s, .. }
            | Event::ClearFaults { at_s } => at_s,
        }
    }

    /// The control-service request this event sends (the plant bounds its values).
    pub fn request(&self) -> ControlRequest {
        let r = |kind, drive, v: [f64; 3]| ControlRequest {
            kind,
            drive,
            at_sim_time_s: self.at_s(),
            value1: v[0],
            value2: v[1],
            value3: v[2],
        };
        match *self {
            Event::LoadMass { kg, .. } => r(kind::LOAD_MASS, 0, [kg, 0.0, 0.0]),
            Event::Wind {
                torque_nm,
                radial_n,
                tangential_n,
                ..
            } => r(kind::WIND, 0, [torque_nm, radial_n, tangential_n]),
            Event::PhaseLoss { drive, restore, .. } => r(
                kind::PHASE_LOSS,
                drive.wire(),
                [if restore { 0.0 } else { 1.0 }, 0.0, 0.0],
            ),
            Event::DcLink { drive, volts, .. } => r(kind::DC_LINK, drive.wire(), [volts, 0.0, 0.0]),
            Event::Encoder {
                drive,
                mode,
                sigma_rad,
                ..
            } => {
                let m = match mode {
                    EncoderMode::Ok => 0.0,
                    EncoderMode::Frozen => 1.0,
                    EncoderMode::Noisy => 2.0,
                };
                r(kind::ENCODER, drive.wire(), [m, sigma_rad, 0.0])
            }
            Event::CurrentOffset {
                drive,
                phase_a_a,
                phase_b_a,
                ..
            } => r(
                kind::CURRENT_OFFSET,
                drive.wire(),
                [phase_a_a, phase_b_a, 0.0],
            ),
            Event::ClearFaults { .. } => r(kind::CLEAR_FAULTS, 0, [0.0; 3]),
        }
    }
}

/// `[controller]`: the process that drives the plant.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct ControllerSpec {
    /// Program and arguments; `{instance}` and `{root}` are filled in. A program without a
    /// `/` is looked up next to `crane-plant` first, then on `PATH`; one with a `/` is relative
    /// to the scenario file.
    #[serde(default)]
    pub command: Vec<String>,
    /// A Python controller script (relative to the scenario file), run as `python3 SCRIPT
    /// ARGS...`.
    pub python: Option<PathBuf>,
    /// Arguments of the `python` script (default `["--instance", "{instance}"]`).
    pub args: Option<Vec<String>>,
    /// The controller is meant to die during the run (a crash test): the scenario fails when
    /// it ends successfully instead.
    #[serde(default)]
    pub crash_expected: bool,
}

/// A scenario file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    duration_s: f64,
    #[serde(default = "default_clock")]
    clock: Clock,
    config: Option<PathBuf>,
    timeout_s: Option<f64>,
    #[serde(default = "default_command_timeout_ms")]
    command_timeout_ms: f64,
    #[serde(default = "default_trace_rate_hz")]
    trace_rate_hz: f64,
    controller: Option<ControllerSpec>,
    #[serde(default)]
    event: Vec<Event>,
    #[serde(default)]
    expect: Vec<ExpectationSpec>,
    bench: Option<BenchSpec>,
}

/// `[bench]`: after the scenario's run, the closed-loop latency of its controller, measured as
/// `crane-plant bench latency --modes controller` measures it (plant in lockstep, busy-polling,
/// with the built-in parameters; a fresh instance).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct BenchSpec {
    /// Measured round trips per repeat, after a warm-up of 1000 (`bench latency --count`).
    #[serde(default = "default_round_trips")]
    pub round_trips: u64,
    /// Repeats (`bench latency --repeat`); the figures are the medians over them.
    #[serde(default = "default_repeat")]
    pub repeat: u64,
    /// The scenario fails when the median p50 round trip exceeds this \[µs\].
    pub max_p50_us: Option<f64>,
    /// The scenario fails when the median p99 round trip exceeds this \[µs\].
    pub max_p99_us: Option<f64>,
    /// The scenario fails when the median p99.9 round trip exceeds this \[µs\].
    pub max_p999_us: Option<f64>,
}

/// Allowed `[bench] round-trips`.
pub const BENCH_ROUND_TRIPS: std::ops::RangeInclusive<u64> = 1000..=10_000_000;
/// Allowed `[bench] repeat`.
pub const BENCH_REPEAT: std::ops::RangeInclusive<u64> = 1..=20;

fn default_round_trips() -> u64 {
    20_000
}

fn default_repeat() -> u64 {
    1
}

impl BenchSpec {
    /// The figures of `bench latency` it reads, each with its upper limit \[µs\]: (percentile as
    /// printed, key under `latency.controller`, limit).
    pub fn figures(&self) -> [(&'static str, &'static str, Option<f64>); 3] {
        [
            ("p50", "p50_ns", self.max_p50_us),
            ("p99", "p99_ns", self.max_p99_us),
            ("p99.9", "p999_ns", self.max_p999_us),
        ]
    }

    /// Check the values; errors are (key, message).
    fn check(&self) -> Result<(), (String, String)> {
        for (key, v, range) in [
            ("round-trips", self.round_trips, &BENCH_ROUND_TRIPS),
            ("repeat", self.repeat, &BENCH_REPEAT),
        ] {
            if !range.contains(&v) {
                return Err((
                    format!("bench.{key}"),
                    format!(
                        "{v} is invalid: expected an integer in {}..={}",
                        range.start(),
                        range.end()
                    ),
                ));
            }
        }
        for (key, v) in [
            ("max-p50-us", self.max_p50_us),
            ("max-p99-us", self.max_p99_us),
            ("max-p999-us", self.max_p999_us),
        ] {
            if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
                return Err((
                    format!("bench.{key}"),
                    format!("{v} is invalid: expected a positive number of µs"),
                ));
            }
        }
        Ok(())
    }
}

fn default_clock() -> Clock {
    Clock::Lockstep
}

fn default_command_timeout_ms() -> f64 {
    100.0
}

fn default_trace_rate_hz() -> f64 {
    1000.0
}

/// A checked scenario: paths resolved against the scenario file, values in range.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The file it came from (or a name for one built in code).
    pub path: PathBuf,
    /// What it checks, in words.
    pub name: String,
    /// Simulated duration \[s\].
    pub duration_s: f64,
    /// Clock mode.
    pub clock: Clock,
    /// Parameter overlay (absolute, or relative to the working directory).
    pub config: Option<PathBuf>,
    /// Wall-time limit of the run \[s\].
    pub timeout_s: f64,
    /// The plant's command timeout \[ms\] (`serve --command-timeout-ms`).
    pub command_timeout_ms: f64,
    /// Trace sample rate \[Hz\].
    pub trace_rate_hz: f64,
    /// The controller process (`None`: the scenario runs in-process only, with
    /// [`super::run_in_process`]).
    pub controller: Option<ControllerSpec>,
    /// Control requests at simulated times, in file order.
    pub events: Vec<Event>,
    /// What the run must show, in file order.
    pub expectations: Vec<Expectation>,
    /// Closed-loop latency of the controller, measured after the run (process runs only).
    pub bench: Option<BenchSpec>,
}

/// Default wall-time limit of a scenario \[s\]: generous, only a hang comes near it.
pub const DEFAULT_TIMEOUT_S: f64 = 300.0;

impl Scenario {
    /// Load and check a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path)
    }

    /// A scenario from TOML text; `path` names it in messages and relative paths are
    /// resolved against its directory.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ScenarioError> {
        let f: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim().replace('\n', " "),
        })?;
        let invalid = |key: &str, message: String| ScenarioError::Invalid {
            path: path.to_path_buf(),
            key: key.to_string(),
            message,
        };
        if let Some(b) = &f.bench {
            b.check().map_err(|(k, m)| invalid(&k, m))?;
            if f.controller.as_ref().is_some_and(|c| c.crash_expected) {
                return Err(invalid(
                    "bench",
                    "a controller meant to crash (controller.crash-expected) cannot be \
                     benchmarked: remove [bench]"
                        .into(),
                ));
            }
        }
        let dir = path.parent().unwrap_or(Path::new(""));
        let positive = |key: &str, v: f64, max: f64, unit: &str| {
            if v.is_finite() && v > 0.0 && v <= max {
                Ok(v)
            } else {
                Err(invalid(
                    key,
                    format!("{v} is invalid: expected a number in (0, {max}] {unit}"),
                ))
            }
        };
        let duration_s = positive("duration-s", f.duration_s, 1e6, "s")?;
        let timeout_s = positive(
            "timeout-s",
            f.timeout_s.unwrap_or(DEFAULT_TIMEOUT_S),
            1e7,
            "s",
        )?;
        let command_timeout_ms = positive("command-timeout-ms", f.command_timeout_ms, 1e9, "ms")?;
        let trace_rate_hz = positive("trace-rate-hz", f.trace_rate_hz, 1e9, "Hz")?;
        if f.name.trim().is_empty() {
            return Err(invalid(
                "name",
                "is empty: say what the scenario checks".into(),
            ));
        }
        let mut controller = f.controller;
        if let Some(controller) = &mut controller {
            check_controller(controller, dir).map_err(|(k, m)| invalid(k, m.into()))?;
        }

        for (k, e) in f.event.iter().enumerate() {
            let at = e.at_s();
            if !(at.is_finite() && at >= 0.0 && at < duration_s) {
                return Err(invalid(
                    &format!("event[{k}].at-s"),
                    format!("{at} is invalid: expected a simulated time in [0, duration-s) s"),
                ));
            }
        }
        let expectations = f
            .expect
            .iter()
            .enumerate()
            .map(|(k, e)| {
                e.check(duration_s)
                    .map_err(|(key, m)| invalid(&format!("expect[{k}].{key}"), m))
            })
            .collect::<Result<Vec<_>, _>>()?;
        if expectations.is_empty() {
            return Err(invalid(
                "expect",
                "no [[expect]] entries: a scenario must check something".into(),
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            name: f.name,
            duration_s,
            clock: f.clock,
            config: f.config.map(|c| dir.join(c)),
            timeout_s,
            command_timeout_ms,
            trace_rate_hz,
            controller,
            events: f.event,
            expectations,
            bench: f.bench,
        })
    }
}

/// Check `[controller]` and resolve its script against `dir`; errors are (key, message).
fn check_controller(
    c: &mut ControllerSpec,
    dir: &Path,
) -> Result<(), (&'static str, &'static str)> {
    match (c.command.is_empty(), &c.python) {
        (true, None) => Err((
            "controller",
            "needs `command` (program and arguments) or `python` (a script)",
        )),
        (false, Some(_)) => Err(("controller", "has both `command` and `python`: give one")),
        (false, None) if c.args.is_some() => Err((
            "controller.args",
            "applies to `python` only (put the arguments into `command`)",
        )),
        _ => {
            if let Some(script) = &c.python {
                c.python = Some(dir.join(script));
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
name = "x"
duration-s = 0.1
[controller]
command = ["echo-controller", "--instance", "{instance}"]
[[expect]]
no-trips = true
"#;

    fn load(extra: &str) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml(&format!("{BASE}{extra}"), "s.toml".as_ref())
    }

    #[test]
    fn bench_has_documented_defaults_and_refuses_values_out_of_range_by_key() {
        assert_eq!(load("").unwrap().bench, None);
        let b = load("[bench]\n").unwrap().bench.unwrap();
        assert_eq!((b.round_trips, b.repeat, b.max_p50_us), (20_000, 1, None));
        let b = load("[bench]\nrepeat = 20\nmax-p999-us = 1000.0\n").unwrap();
        assert_eq!(
            b.bench.unwrap().figures()[2],
            ("p99.9", "p999_ns", Some(1000.0))
        );
        for (extra, key) in [
            ("[bench]\nround-trips = 999\n", "`bench.round-trips`"),
            ("[bench]\nround-trips = 10000001\n", "`bench.round-trips`"),
            ("[bench]\nrepeat = 0\n", "`bench.repeat`"),
            ("[bench]\nrepeat = 21\n", "`bench.repeat`"),
            ("[bench]\nmax-p99-us = 0.0\n", "`bench.max-p99-us`"),
            ("[bench]\nmax-p50-us = nan\n", "`bench.max-p50-us`"),
            ("[bench]\nround-trip = 5\n", "round-trip"),
        ] {
            let e = load(extra).unwrap_err().to_string();
            assert!(
                e.starts_with("scenario s.toml: ") && e.contains(key),
                "{extra}: {e}"
            );
        }
        let crash = BASE.replace("[[expect]]", "crash-expected = true\n[[expect]]");
        let e = Scenario::from_toml(&format!("{crash}[bench]\n"), "s.toml".as_ref());
        assert!(e
            .unwrap_err()
            .to_string()
            .contains("`bench`: a controller meant to crash"));
    }
}
