//! The HIL server: a thin adapter that joins the per-period core ([`crate::runtime`]) to one
//! controller (plus observers) over iceoryx2, paced by one of two clock loops.

mod answer_poll;
mod link;
mod lockstep;
mod ports;
mod realtime;
mod report;

pub use link::LoopError;
pub use lockstep::{LockstepOptions, RoundTrips, HOUSEKEEPING_IN_WAIT_AFTER_NS, ROUND_TRIP_WARMUP};
pub use ports::{PlantPorts, PortsError};
pub use realtime::{MissedPeriods, RealtimeOptions};
pub use report::{CountersReport, LatencyReport, PhasesReport, ServeReport};

use crate::model::{Plant, PlantParams};
use crate::runtime::{plant_info, Pacing, Runtime, RuntimeError, RuntimeOptions};
use crate::trace::{TraceError, TraceRecorder};
use crane_controller_sdk::wire::{clock_mode, wait_mode};
use link::Link;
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
    /// Busy-poll; lockstep yields the core between looks after 50 µs without the answer
    /// (`SPIN_BEFORE_YIELD_NS` of the lockstep loop).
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
    /// Stop after this simulated time \[s\]; `None` runs until Ctrl-C / SIGTERM.
    pub duration_s: Option<f64>,
    /// A drive trips when it had no valid command for this long [simulated time, which is
    /// wall time in real time].
    pub command_timeout: Duration,
    /// Lockstep: also trip when a live controller takes longer than this to answer one state
    /// [wall time]; `None` never does (a dead controller is detected by liveness).
    pub stall_timeout: Option<Duration>,
    /// CSV trace file.
    pub trace: Option<PathBuf>,
    /// Trace every n-th plant step.
    pub trace_every: u64,
    /// Record the run's inputs here (for `crane-plant replay`).
    pub record: Option<PathBuf>,
    /// Real-time options.
    pub realtime: RealtimeOptions,
    /// Lockstep: housekeeping inside a wait only after it lasted this long \[ns\].
    pub housekeeping_in_wait_after_ns: u64,
    /// Lockstep with [`WaitKind::Event`]: sleep on the command event until this long before
    /// the answer expected from the recent round trips, then poll for it; `None` (the default)
    /// sleeps until the controller's notification.
    pub poll_margin: Option<Duration>,
}

impl ServeOptions {
    /// Defaults for an instance: lockstep, spin, 100 ms command timeout, no stall limit, no
    /// trace.
    pub fn new(instance: &str) -> Self {
        Self {
            instance: instance.to_string(),
            root_path: None,
            clock: ClockKind::Lockstep,
            wait: WaitKind::Spin,
            duration_s: None,
            command_timeout: Duration::from_millis(100),
            stall_timeout: None,
            trace: None,
            trace_every: 20,
            record: None,
            realtime: RealtimeOptions::default(),
            housekeeping_in_wait_after_ns: HOUSEKEEPING_IN_WAIT_AFTER_NS,
            poll_margin: None,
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
    /// The trace could not be created.
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// The record could not be created.
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
    /// Options out of range.
    #[error("{0}")]
    Options(String),
    /// The run stopped before its end (a write error, divergence); the final state was
    /// published and the report of what ran is in `report`.
    #[error("{source}")]
    Stopped {
        /// Why.
        #[source]
        source: RuntimeError,
        /// The report of the run until it stopped.
        report: Box<ServeReport>,
    },
}

/// Serve the plant until stopped. `on_ready` is called once the instance is up.
pub fn serve(
    params: &PlantParams,
    opts: &ServeOptions,
    stop: Arc<AtomicBool>,
    on_ready: impl FnOnce(),
) -> Result<ServeReport, ServeError> {
    let plant = Plant::new(params)?;
    if let Some(m) = opts.poll_margin {
        if opts.clock != ClockKind::Lockstep || opts.wait != WaitKind::Event {
            return Err(ServeError::Options(
                "a poll margin (serve --poll-margin-us) applies to --clock lockstep --wait event \
                 only (realtime: --spin-margin-us; --wait spin polls all the time)"
                    .into(),
            ));
        }
        if m > Duration::from_secs(1) {
            return Err(ServeError::Options(format!(
                "poll margin = {} µs is invalid: expected a time from 0 to 1e6 µs",
                m.as_secs_f64() * 1e6
            )));
        }
        // The sleep until the margin must end on time.
        crate::rt::precise_timer_slack();
    }
    if let Some(d) = opts.duration_s {
        if !(d.is_finite() && d > 0.0) {
            return Err(ServeError::Options(format!(
                "duration = {d} s is invalid: expected a finite number > 0"
            )));
        }
        if params.simulation.steps_for(d) < plant.steps_per_period() {
            return Err(ServeError::Options(format!(
                "duration = {d} s is shorter than one control period ({} s)",
                params.simulation.control_period_s
            )));
        }
    }
    let (clock, pacing) = match opts.clock {
        ClockKind::Lockstep => (clock_mode::LOCKSTEP, Pacing::Lockstep),
        ClockKind::Realtime => (clock_mode::REALTIME, Pacing::Realtime),
    };
    let wait = match opts.wait {
        WaitKind::Spin => wait_mode::SPIN,
        WaitKind::Event => wait_mode::EVENT,
    };
    let timeout_s = opts.command_timeout.as_secs_f64();
    let info = plant_info(params, clock, wait, timeout_s);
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
    let record = opts
        .record
        .as_deref()
        .map(|p| crate::record::RecordWriter::create(p, params))
        .transpose()?;
    let rt = Runtime::new(
        plant,
        RuntimeOptions {
            pacing,
            command_timeout_s: timeout_s,
            duration_s: opts.duration_s,
            trace,
            trace_every: opts.trace_every,
            record,
        },
    )?;
    let mut link = Link::new(rt, ports, stop);
    on_ready();
    let start = Instant::now();
    let usage_at_start = crate::rt::usage(false);
    let mut round_trip = RoundTrips::new();
    let (outcome, stats) = match opts.clock {
        ClockKind::Lockstep => {
            let o = LockstepOptions {
                wait: opts.wait,
                stall_timeout: opts.stall_timeout,
                housekeeping_in_wait_after_ns: opts.housekeeping_in_wait_after_ns,
                poll_margin_ns: opts.poll_margin.map(crate::rt::ns),
            };
            (lockstep::run(&mut link, &o, &mut round_trip), None)
        }
        ClockKind::Realtime => match realtime::run(&mut link, opts.wait, &opts.realtime) {
            Ok(stats) => (Ok(()), Some(stats)),
            Err(e) => (Err(e), None),
        },
    };
    let wall_s = start.elapsed().as_secs_f64();
    let usage = crate::rt::usage(false);
    let stopped_by = match outcome {
        Ok(()) => None,
        Err(LoopError::Ports(e)) => return Err(e.into()),
        Err(LoopError::Runtime(e)) => Some(e),
    };
    // Tell the controller and observers that the run is over.
    link.publish_final();
    let (finished, closing) = link.rt.finish(wall_s);
    let stopped_by = stopped_by.or(closing.err());
    let report = ServeReport {
        instance: opts.instance.clone(),
        clock: opts.clock,
        wait: opts.wait,
        poll_margin_us: opts.poll_margin.map(|d| d.as_secs_f64() * 1e6),
        run: finished.report,
        counters: CountersReport::new(
            &finished.counters,
            stats.as_ref().map_or(0, |s| s.skipped_periods),
        ),
        wakeup_latency_ns: stats
            .as_ref()
            .map(|s| LatencyReport::from_histogram(&s.wakeup_latency_ns)),
        round_trip_ns: (opts.clock == ClockKind::Lockstep)
            .then(|| LatencyReport::from_histogram(&round_trip.total)),
        round_trip_phases: (opts.clock == ClockKind::Lockstep).then(|| PhasesReport {
            to_controller_send_ns: LatencyReport::from_histogram(&round_trip.to_send),
            from_controller_send_ns: LatencyReport::from_histogram(&round_trip.from_send),
            housekeeping_ns: LatencyReport::from_histogram(&round_trip.housekeeping),
        }),
        cpu_s: usage.cpu_s - usage_at_start.cpu_s,
        preemptions: usage.preemptions.saturating_sub(usage_at_start.preemptions),
        trace_rows: finished.trace.map(|t| (t.rows, t.dropped)),
        stopped_by: stopped_by.as_ref().map(ToString::to_string),
    };
    match stopped_by {
        None => Ok(report),
        Some(source) => Err(ServeError::Stopped {
            source,
            report: Box::new(report),
        }),
    }
}
