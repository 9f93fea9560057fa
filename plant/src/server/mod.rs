//! The HIL server: a thin adapter that runs the pure model at a fixed step and talks to one
//! controller (plus observers) over iceoryx2.

pub mod lockstep;
pub mod ports;
pub mod realtime;
pub mod sensors;
pub mod session;
pub mod wire_map;

use crate::model::{Plant, PlantParams};
use crate::report::RunReport;
use crate::trace::{TraceError, TraceRecorder};
use crane_controller_sdk::wire::{clock_mode, wait_mode, TimingCounters};
use ports::{PlantPorts, PortsError};
use session::Session;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Clock mode of a server.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClockKind {
    /// Wait for the command of each period before advancing (deterministic).
    Lockstep,
    /// Paced by the wall clock on absolute deadlines; latest valid command.
    Realtime,
}

/// How the plant waits for commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum WaitKind {
    /// Busy-poll.
    Spin,
    /// Sleep on the command event.
    Event,
}

/// Options of a server run.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeOptions {
    /// Instance name.
    pub instance: String,
    /// Root directory of the instances; `None` follows `wire::root_dir`.
    pub root_path: Option<PathBuf>,
    /// Clock mode.
    pub clock: ClockKind,
    /// Wait mode.
    pub wait: WaitKind,
    /// Stop after this simulated time [s]; `None` runs until Ctrl-C / SIGTERM.
    pub duration_s: Option<f64>,
    /// A drive trips when it had no valid command for this long [wall time].
    pub command_timeout: Duration,
    /// CSV trace file.
    pub trace: Option<PathBuf>,
    /// Trace every n-th plant step.
    pub trace_every: u64,
    /// Record the applied command stream here (for `crane-plant replay`).
    pub record: Option<PathBuf>,
    /// Real-time options.
    pub realtime: realtime::RealtimeOptions,
}

impl ServeOptions {
    /// Defaults for an instance: lockstep, spin, 100 ms command timeout, no trace.
    pub fn new(instance: &str) -> Self {
        Self {
            instance: instance.to_string(),
            root_path: None,
            clock: ClockKind::Lockstep,
            wait: WaitKind::Spin,
            duration_s: None,
            command_timeout: Duration::from_millis(100),
            trace: None,
            trace_every: 20,
            record: None,
            realtime: realtime::RealtimeOptions::default(),
        }
    }
}

/// Why a server run failed.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// Parameters refused.
    #[error(transparent)]
    Params(#[from] crate::model::ParamError),
    /// The instance could not be taken or the transport failed.
    #[error(transparent)]
    Ports(#[from] PortsError),
    /// The trace could not be written.
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// The command record could not be written.
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
    /// Options out of range.
    #[error("{0}")]
    Options(String),
    /// The state stopped being finite (a fault value or parameters the step cannot integrate).
    #[error(
        "the plant state became non-finite at t = {time_s} s (step {step}); the run was stopped"
    )]
    Diverged {
        /// Simulated time [s].
        time_s: f64,
        /// Plant step.
        step: u64,
    },
}

/// The report of a server run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ServeReport {
    /// Instance served.
    pub instance: String,
    /// Clock mode.
    pub clock: ClockKind,
    /// Wait mode.
    pub wait: WaitKind,
    /// Table 1 and energy of the run (as `simulate` reports them).
    #[serde(flatten)]
    pub run: RunReport,
    /// Command and timing counters (as published in the state).
    pub counters: CountersReport,
    /// Real-time only: wake-up latency behind the deadlines [ns].
    pub wakeup_latency_ns: Option<LatencyReport>,
    /// Lockstep only: publish of a state to receipt of its command [ns].
    pub round_trip_ns: Option<LatencyReport>,
    /// Trace rows written and dropped.
    pub trace_rows: Option<(u64, u64)>,
}

/// Percentiles of a latency [ns].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LatencyReport {
    /// Median.
    pub p50_ns: u64,
    /// 90th percentile.
    pub p90_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// 99.9th percentile.
    pub p999_ns: u64,
    /// Largest.
    pub max_ns: u64,
    /// Samples.
    pub count: u64,
}

impl LatencyReport {
    /// From an HdrHistogram.
    pub fn from_histogram(h: &hdrhistogram::Histogram<u64>) -> Self {
        Self {
            p50_ns: h.value_at_quantile(0.5),
            p90_ns: h.value_at_quantile(0.9),
            p99_ns: h.value_at_quantile(0.99),
            p999_ns: h.value_at_quantile(0.999),
            max_ns: h.max(),
            count: h.len(),
        }
    }
}

/// [`TimingCounters`] for the JSON report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[allow(missing_docs)]
pub struct CountersReport {
    pub commands_received: u64,
    pub commands_on_time: u64,
    pub late_commands: u64,
    pub stale_commands: u64,
    pub missing_commands: u64,
    pub rejected_commands: u64,
    pub clamped_commands: u64,
    pub deadline_overruns: u64,
    pub command_timeouts: u64,
    pub trace_rows_dropped: u64,
    pub max_wakeup_latency_ns: u64,
}

impl From<TimingCounters> for CountersReport {
    fn from(c: TimingCounters) -> Self {
        Self {
            commands_received: c.commands_received,
            commands_on_time: c.commands_on_time,
            late_commands: c.late_commands,
            stale_commands: c.stale_commands,
            missing_commands: c.missing_commands,
            rejected_commands: c.rejected_commands,
            clamped_commands: c.clamped_commands,
            deadline_overruns: c.deadline_overruns,
            command_timeouts: c.command_timeouts,
            trace_rows_dropped: c.trace_rows_dropped,
            max_wakeup_latency_ns: c.max_wakeup_latency_ns,
        }
    }
}

/// Serve the plant until stopped. `on_ready` is called once the instance is up.
pub fn serve(
    params: &PlantParams,
    opts: &ServeOptions,
    stop: Arc<AtomicBool>,
    on_ready: impl FnOnce(),
) -> Result<ServeReport, ServeError> {
    if let Some(d) = opts.duration_s {
        if !(d.is_finite() && d > 0.0) {
            return Err(ServeError::Options(format!(
                "duration = {d} s is invalid: expected a finite number > 0"
            )));
        }
    }
    let plant = Plant::new(params)?;
    if let Some(d) = opts.duration_s {
        if crate::offline::steps_for(d, plant.dt()) < plant.steps_per_period() {
            return Err(ServeError::Options(format!(
                "duration = {d} s is shorter than one control period ({} s)",
                params.simulation.control_period_s
            )));
        }
    }
    let clock = match opts.clock {
        ClockKind::Lockstep => clock_mode::LOCKSTEP,
        ClockKind::Realtime => clock_mode::REALTIME,
    };
    let wait = match opts.wait {
        WaitKind::Spin => wait_mode::SPIN,
        WaitKind::Event => wait_mode::EVENT,
    };
    let info = wire_map::plant_info(params, clock, wait, opts.command_timeout.as_secs_f64());
    let ports = PlantPorts::open_in(
        opts.root_path.as_deref(),
        &opts.instance,
        &info,
        opts.wait == WaitKind::Event,
    )?;
    let trace = opts
        .trace
        .as_deref()
        .map(|p| TraceRecorder::create(p, 1 << 16))
        .transpose()?;
    let mut session = Session::new(plant, ports, opts, clock, trace, stop);
    if let Some(path) = &opts.record {
        session.recorder = Some(crate::record::RecordWriter::create(path, params)?);
    }
    on_ready();
    let start = Instant::now();
    let latency = match opts.clock {
        ClockKind::Lockstep => {
            lockstep::run(&mut session, opts.wait)?;
            None
        }
        ClockKind::Realtime => {
            let stats = realtime::run(&mut session, opts.wait, &opts.realtime)?;
            Some(LatencyReport::from_histogram(&stats.wakeup_latency_ns))
        }
    };
    let wall_s = start.elapsed().as_secs_f64();
    session.finish_record()?;
    // Tell the controller and observers that the run is over (best effort).
    let _ = session.publish_final();
    let (characteristics, summary) = session.log.finish()?;
    let trace_rows = summary.map(|t| {
        session.counters.trace_rows_dropped = t.dropped;
        (t.rows, t.dropped)
    });
    let p = &session.plant;
    let run = RunReport::of(p, wall_s, characteristics);
    Ok(ServeReport {
        instance: opts.instance.clone(),
        clock: opts.clock,
        wait: opts.wait,
        run,
        counters: session.counters.into(),
        wakeup_latency_ns: latency,
        round_trip_ns: (opts.clock == ClockKind::Lockstep)
            .then(|| LatencyReport::from_histogram(&session.round_trip_ns)),
        trace_rows,
    })
}
