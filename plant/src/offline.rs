//! Offline runs: the paper's direct-on-line start, as fast as the machine allows.

use crate::model::params::GridParams;
use crate::model::{DriveId, Plant, PlantParams, VoltageCommand};
use crate::report::RunReport;
use crate::steplog::StepLog;
use crate::trace::{TraceError, TraceRecorder, TraceSummary};
use crane_controller_sdk::control::grid::grid_voltage;
use std::path::PathBuf;
use std::time::Instant;

/// The built-in grid source: both motors direct-on-line, sampled once per control period and
/// passed through the same inverter stage as a controller's command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSource {
    amplitude: f64,
    omega: f64,
    directions: [f64; 2],
}

impl GridSource {
    /// From the `[grid]` parameters.
    pub fn new(g: &GridParams) -> Self {
        Self {
            amplitude: g.amplitude(),
            omega: g.omega(),
            directions: [g.slewing_direction, g.derricking_direction],
        }
    }

    /// Commands for the control period starting at `t_s`.
    pub fn commands(&self, t_s: f64) -> [VoltageCommand; 2] {
        DriveId::ALL.map(|d| VoltageCommand {
            voltage: grid_voltage(t_s, self.amplitude, self.omega, self.directions[d.index()]),
            enable: true,
            fault_reset: false,
        })
    }
}

/// Options of an offline run.
#[derive(Debug, Clone, PartialEq)]
pub struct OfflineOptions {
    /// Simulated duration [s].
    pub duration_s: f64,
    /// CSV trace file, if any.
    pub trace: Option<PathBuf>,
    /// Trace every n-th plant step.
    pub trace_every: u64,
}

/// Why an offline run failed.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    /// Parameters refused.
    #[error(transparent)]
    Params(#[from] crate::model::ParamError),
    /// The duration is not a positive finite number.
    #[error("duration = {0} s is invalid: expected a finite number of at least one plant step")]
    Duration(f64),
    /// Writing the trace failed.
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// The state stopped being finite.
    #[error("the plant state became non-finite at t = {time_s} s; the run was stopped")]
    Diverged {
        /// Simulated time [s].
        time_s: f64,
    },
}

/// Result of an offline run.
#[derive(Debug, Clone, PartialEq)]
pub struct OfflineResult {
    /// The report.
    pub report: RunReport,
    /// The final plant state.
    pub plant: Plant,
    /// The trace written, if any.
    pub trace: Option<TraceSummary>,
}

/// Number of plant steps for a duration.
pub fn steps_for(duration_s: f64, dt_s: f64) -> u64 {
    (duration_s / dt_s).round() as u64
}

/// Run the direct-on-line scenario. `progress` is called now and then with the fraction done.
pub fn simulate(
    params: &PlantParams,
    opts: &OfflineOptions,
    mut progress: impl FnMut(f64),
) -> Result<OfflineResult, SimulateError> {
    if !(opts.duration_s.is_finite() && opts.duration_s > 0.0) {
        return Err(SimulateError::Duration(opts.duration_s));
    }
    let mut plant = Plant::new(params)?;
    let source = GridSource::new(&params.grid);
    let steps = steps_for(opts.duration_s, plant.dt());
    if steps == 0 {
        return Err(SimulateError::Duration(opts.duration_s));
    }
    let trace = opts
        .trace
        .as_deref()
        .map(|p| TraceRecorder::create(p, 4096))
        .transpose()?;
    let mut log = StepLog::new(&plant, trace, opts.trace_every, true);
    let progress_every = (steps / 200).max(1);
    let start = Instant::now();
    for k in 0..steps {
        if plant.at_control_boundary() {
            plant.apply_commands(source.commands(plant.time()));
        }
        plant.step();
        log.after_step(&plant, [0; 2]);
        if let Some(step) = plant.diverged_at() {
            return Err(SimulateError::Diverged {
                time_s: step as f64 * plant.dt(),
            });
        }
        if k % progress_every == 0 {
            progress(k as f64 / steps as f64);
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    progress(1.0);
    let (characteristics, trace) = log.finish()?;
    let report = RunReport::of(&plant, wall_s, characteristics);
    Ok(OfflineResult {
        report,
        plant,
        trace,
    })
}

/// Why a replay failed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The record could not be read.
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
    /// The run could not be set up or traced.
    #[error(transparent)]
    Simulate(#[from] SimulateError),
    /// Entries out of order.
    #[error("record entry {index} is for period {found}, expected period {expected}")]
    OutOfOrder {
        /// Entry index.
        index: usize,
        /// Period found.
        found: u64,
        /// Period expected.
        expected: u64,
    },
}

/// Re-run a recorded server run without its controller: the same commands and trips in the
/// same periods, through the same model operations as the server (`apply_commands`, the
/// timeout trips, then the period's plant steps with Table 1 and trace rows).
pub fn replay(
    rec: &crate::record::Recording,
    trace: Option<&std::path::Path>,
    trace_every: u64,
) -> Result<OfflineResult, ReplayError> {
    use crate::server::wire_map::voltage_command;
    let mut plant = Plant::new(&rec.params).map_err(SimulateError::from)?;
    let tracer = trace
        .map(|p| TraceRecorder::create(p, 4096))
        .transpose()
        .map_err(SimulateError::from)?;
    let mut log = StepLog::new(&plant, tracer, trace_every, true);
    let mut sensor_faults = [crate::server::sensors::SensorFaults::default(); 2];
    let start = Instant::now();
    for (index, entry) in rec.entries.iter().enumerate() {
        let e = match entry {
            crate::record::Entry::Control { period, request } => {
                if *period != plant.period_index() {
                    return Err(ReplayError::OutOfOrder {
                        index,
                        found: *period,
                        expected: plant.period_index(),
                    });
                }
                crate::control::apply_to_plant(&mut plant, request);
                crate::server::sensors::apply_sensor_request(&mut sensor_faults, request);
                continue;
            }
            crate::record::Entry::Period(e) => e,
        };
        if e.period != plant.period_index() {
            return Err(ReplayError::OutOfOrder {
                index,
                found: e.period,
                expected: plant.period_index(),
            });
        }
        if let Some(cmd) = &e.command {
            plant.apply_commands([
                voltage_command(&cmd.slewing),
                voltage_command(&cmd.derricking),
            ]);
        }
        for d in DriveId::ALL {
            if e.trips[d.index()] {
                plant
                    .inverter_mut(d)
                    .trip(crate::model::Fault::CommandTimeout);
            }
        }
        for _ in 0..plant.steps_per_period() {
            plant.step();
            log.after_step(&plant, [sensor_faults[0].bits(), sensor_faults[1].bits()]);
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    let (characteristics, trace) = log.finish().map_err(SimulateError::from)?;
    let report = RunReport::of(&plant, wall_s, characteristics);
    Ok(OfflineResult {
        report,
        plant,
        trace,
    })
}
