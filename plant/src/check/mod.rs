//! Scenario checks: a TOML file says how the plant runs, with which controller, which faults
//! come when, and what the run must show ([`scenario`], [`expect`]); `crane-plant check` runs
//! scenario files as real processes ([`run`]), with the closed-loop latency of the controller
//! when a scenario asks for it ([`mod@bench`]), and writes JUnit XML ([`junit`]). The same
//! scenario runs in-process with any SDK [`Controller`] through [`run_in_process`], for
//! `cargo test`:
//!
//! ```
//! use crane_plant::check::{run_in_process, Scenario};
//! use crane_controller_sdk::prelude::*;
//!
//! /// Both inverters off: no torque, no trip.
//! struct Off;
//! impl Controller for Off {
//!     fn step(&mut self, _state: &PlantState) -> DriveCommands {
//!         DriveCommands::default()
//!     }
//! }
//!
//! let scenario = Scenario::from_toml(
//!     r#"
//!     name = "inverters off, a load picked up"
//!     duration-s = 0.05
//!
//!     [[event]]
//!     at-s = 0.02
//!     request = "load-mass"
//!     kg = 6000.0
//!
//!     [[expect]]
//!     key = "characteristics.derrick_motor_torque_max_nm"
//!     max = 0.0
//!
//!     [[expect]]
//!     signal = "load_mass[kg]"
//!     after-s = 0.03
//!     min = 6000.0
//!     max = 6000.0
//!
//!     [[expect]]
//!     no-trips = true
//!     "#,
//!     "inline.toml".as_ref(),
//! )?;
//! let outcome = run_in_process(&scenario, &mut Off);
//! for line in outcome.results.iter() {
//!     println!("{line}");
//! }
//! assert!(outcome.passed(), "{:?}", outcome.failures());
//! # Ok::<(), crane_plant::check::ScenarioError>(())
//! ```

pub mod bench;
pub mod expect;
pub mod junit;
pub mod run;
pub mod scenario;

pub use bench::BenchFigure;
pub use expect::{ExpectOutcome, Expectation, Measured};
pub use run::{run_scenario, Artifacts, RunSetup, ScenarioOutcome};
pub use scenario::{Clock, Scenario, ScenarioError};

use crate::offline::{closed_loop, ClosedLoopError, ClosedLoopOptions};
use crate::server::CountersReport;
use crane_controller_sdk::Controller;
use std::sync::atomic::{AtomicU64, Ordering};

/// Run `scenario` with `controller` in this process, through the in-process closed loop (the
/// same per-period core as a lockstep server; a realtime scenario runs in lockstep here), and
/// evaluate its expectations. The report the expectations see has the keys of `serve
/// --report-json` that an in-process run has (`duration_s`, `steps`, `characteristics.*`,
/// `energy.*`, `counters.*`). The trace goes to a temporary file, removed afterwards.
pub fn run_in_process<C: Controller>(scenario: &Scenario, controller: &mut C) -> ScenarioOutcome {
    static RUNS: AtomicU64 = AtomicU64::new(0);
    let start = std::time::Instant::now();
    let trace = std::env::temp_dir().join(format!(
        "crane-check-{}-{}.csv",
        std::process::id(),
        RUNS.fetch_add(1, Ordering::Relaxed)
    ));
    let mut outcome = ScenarioOutcome {
        results: Vec::new(),
        errors: Vec::new(),
        notes: Vec::new(),
        bench: Vec::new(),
        wall_s: 0.0,
        artifacts: None,
    };
    if scenario.bench.is_some() {
        outcome
            .notes
            .push("[bench] is not run in-process (crane-plant check runs it)".into());
    }
    if let Err(e) = in_process(scenario, controller, &trace, &mut outcome) {
        outcome.errors.push(e);
    }
    let _ = std::fs::remove_file(&trace);
    outcome.wall_s = start.elapsed().as_secs_f64();
    outcome
}

fn in_process<C: Controller>(
    s: &Scenario,
    controller: &mut C,
    trace: &std::path::Path,
    outcome: &mut ScenarioOutcome,
) -> Result<(), String> {
    let params = crate::config::load(s.config.as_deref()).map_err(|e| e.to_string())?;
    let dt = params.simulation.dt_s;
    let opts = ClosedLoopOptions {
        duration_s: s.duration_s,
        command_timeout_s: s.command_timeout_ms / 1000.0,
        trace: Some(trace.to_path_buf()),
        trace_every: ((1.0 / s.trace_rate_hz) / dt).round().max(1.0) as u64,
        requests: s.events.iter().map(scenario::Event::request).collect(),
    };
    if s.clock == Clock::Realtime {
        outcome
            .notes
            .push("clock = realtime runs in lockstep in-process".into());
    }
    let finished = match closed_loop(controller, &params, &opts) {
        Ok(run) => run.finished,
        Err(ClosedLoopError::Stopped { source, partial }) => {
            outcome
                .errors
                .push(format!("the run stopped early: {source}"));
            partial.finished
        }
        Err(e) => return Err(e.to_string()),
    };
    let mut report = serde_json::to_value(&finished.report).map_err(|e| e.to_string())?;
    let counters = serde_json::to_value(CountersReport::new(&finished.counters, 0))
        .map_err(|e| e.to_string())?;
    if let Some(m) = report.as_object_mut() {
        m.insert("counters".into(), counters);
    }
    outcome.results =
        expect::evaluate(&s.expectations, &report, trace).map_err(|e| e.to_string())?;
    Ok(())
}
