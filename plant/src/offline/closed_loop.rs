//! The in-process closed loop: any SDK [`Controller`] against the plant in one process, no
//! IPC, through the same per-period core and the same wire structs as the HIL server. A
//! lockstep HIL run with the same controller as a separate process gives the same trace and
//! report, bit for bit; here it takes milliseconds, inside `cargo test`.

use crate::model::{ParamError, Plant, PlantParams};
use crate::runtime::{
    plant_info, Finished, Liveness, Pacing, Runtime, RuntimeError, RuntimeOptions,
};
use crate::trace::{TraceError, TraceRecorder};
use crane_controller_sdk::wire::{self, ControlRequest, ControllerCommand, PlantState};
use crane_controller_sdk::Controller;
use std::path::PathBuf;
use std::time::Instant;

/// Options of [`closed_loop`].
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopOptions {
    /// Simulated duration \[s\].
    pub duration_s: f64,
    /// A drive trips after this long without a valid command [s, simulated] (as `serve
    /// --command-timeout-ms`).
    pub command_timeout_s: f64,
    /// CSV trace file, if any.
    pub trace: Option<PathBuf>,
    /// Trace every n-th plant step.
    pub trace_every: u64,
    /// Control requests (fault injection, wind, load) taken before the first period, as the
    /// control service takes them: a timed one applies at its simulated time.
    pub requests: Vec<ControlRequest>,
}

impl ClosedLoopOptions {
    /// A run of `duration_s`, 100 ms command timeout, no trace, no requests.
    pub fn new(duration_s: f64) -> Self {
        Self {
            duration_s,
            command_timeout_s: 0.1,
            trace: None,
            trace_every: 1,
            requests: Vec::new(),
        }
    }
}

/// Why a closed-loop run failed.
#[derive(Debug, thiserror::Error)]
pub enum ClosedLoopError {
    /// Parameters refused.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// The duration is not a positive finite number of at least one control period.
    #[error(
        "duration = {0} s is invalid: expected a finite number of at least one control period"
    )]
    Duration(f64),
    /// The trace file could not be created.
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// The plant refused a control request of the options.
    #[error("control request {index} ({request:?}) refused with status {status} (see wire::control::control_status)")]
    Refused {
        /// Its position in `ClosedLoopOptions::requests`.
        index: usize,
        /// The request.
        request: ControlRequest,
        /// `control_status` code.
        status: u32,
    },
    /// The run stopped early (trace write error, divergence); what it did until then is in
    /// `partial`.
    #[error("{source}")]
    Stopped {
        /// Why.
        #[source]
        source: RuntimeError,
        /// The run until it stopped.
        partial: Box<ClosedLoopRun>,
    },
}

/// What a closed-loop run did.
#[derive(Debug, Clone)]
pub struct ClosedLoopRun {
    /// Report, counters, trace, final plant.
    pub finished: Finished,
    /// The last state the controller was given.
    pub last_state: Option<PlantState>,
    /// Control periods run.
    pub periods: u64,
}

/// Run `controller` against a plant built from `params` for `opts.duration_s`, as the
/// lockstep server would with the controller in another process. Ends early when the
/// controller says it is [`Controller::finished`] (after the period of its last command).
pub fn closed_loop<C: Controller>(
    controller: &mut C,
    params: &PlantParams,
    opts: &ClosedLoopOptions,
) -> Result<ClosedLoopRun, ClosedLoopError> {
    closed_loop_with_progress(controller, params, opts, |_| {})
}

/// [`closed_loop`], calling `progress` now and then with the fraction done.
pub fn closed_loop_with_progress<C: Controller>(
    controller: &mut C,
    params: &PlantParams,
    opts: &ClosedLoopOptions,
    mut progress: impl FnMut(f64),
) -> Result<ClosedLoopRun, ClosedLoopError> {
    let plant = Plant::new(params)?;
    let periods = params.simulation.steps_for(opts.duration_s) / plant.steps_per_period();
    if !(opts.duration_s.is_finite() && opts.duration_s > 0.0) || periods == 0 {
        return Err(ClosedLoopError::Duration(opts.duration_s));
    }
    let trace = opts
        .trace
        .as_deref()
        .map(|p| TraceRecorder::create(p, 4096))
        .transpose()?;
    let runtime_opts = RuntimeOptions {
        pacing: Pacing::Lockstep,
        command_timeout_s: opts.command_timeout_s,
        duration_s: Some(opts.duration_s),
        trace,
        trace_every: opts.trace_every,
        record: None,
    };
    let mut rt = Runtime::new(plant, runtime_opts)?;
    for (index, request) in opts.requests.iter().enumerate() {
        let r = rt.submit(request);
        if r.status != wire::control::control_status::ACCEPTED {
            return Err(ClosedLoopError::Refused {
                index,
                request: *request,
                status: r.status,
            });
        }
    }
    let info = plant_info(
        params,
        wire::clock_mode::LOCKSTEP,
        wire::wait_mode::SPIN,
        opts.command_timeout_s,
    );
    controller.init(&info);
    let progress_every = (periods / 200).max(1);
    let start = Instant::now();
    let mut last_state = None;
    let mut n = 0;
    let stopped = loop {
        if rt.at_end() {
            break None;
        }
        if let Err(e) = rt.begin_period() {
            break Some(e);
        }
        let state = rt.state();
        if let Some(c) = controller.answer(&state) {
            rt.offer(&ControllerCommand {
                answers_period: state.period_index,
                send_monotonic_ns: 0,
                slewing: c.slewing,
                derricking: c.derricking,
            });
        }
        last_state = Some(state);
        if let Err(e) = rt.close_period(Liveness::Alive) {
            break Some(e);
        }
        n += 1;
        if n % progress_every == 0 {
            progress(n as f64 / periods as f64);
        }
        if controller.finished(&state) {
            break None;
        }
    };
    progress(1.0);
    let (finished, closing) = rt.finish(start.elapsed().as_secs_f64());
    let run = ClosedLoopRun {
        finished,
        last_state,
        periods: n,
    };
    match stopped.map_or(closing, Err) {
        Ok(()) => Ok(run),
        Err(source) => Err(ClosedLoopError::Stopped {
            source,
            partial: Box::new(run),
        }),
    }
}
