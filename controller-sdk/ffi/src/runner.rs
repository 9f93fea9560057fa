//! The firmware-style runner: C supplies `control_step` (and optionally `init`), the SDK's
//! runner ([`crane_controller_sdk::controller::run`]) does the loop, the timing report and
//! Ctrl-C.

use crate::status::Failure;
use crane_controller_sdk::controller::{run, Controller, DriveCommands, RunOptions, StopReason};
use crane_controller_sdk::wire::{ControllerCommand, PlantInfo, PlantState};
use std::ffi::{c_char, c_void};
use std::path::PathBuf;
use std::time::Duration;

/// The step a C controller supplies: called once per control period with the plant's state;
/// it fills `command` (zeroed beforehand: both drives disabled; `answers_period` is set by the
/// runner). `ctx` is the pointer given to `crane_run`.
pub type CraneControlStep = Option<
    unsafe extern "C" fn(
        state: *const PlantState,
        command: *mut ControllerCommand,
        ctx: *mut c_void,
    ),
>;

/// The step function itself.
pub type StepFn = unsafe extern "C" fn(
    state: *const PlantState,
    command: *mut ControllerCommand,
    ctx: *mut c_void,
);

/// The init function itself.
pub type InitFn = unsafe extern "C" fn(info: *const PlantInfo, ctx: *mut c_void);

/// Called before the first step with the plant's information, and again when the plant was
/// reset (its period index went back): the controller starts afresh.
pub type CraneControlInit = Option<unsafe extern "C" fn(info: *const PlantInfo, ctx: *mut c_void)>;

/// Options of `crane_run`; `crane_run_options_default()` gives the defaults.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct CraneRunOptions {
    /// Root directory of the instances; NULL: the default (`$CRANE_HIL_ROOT`,
    /// `$XDG_RUNTIME_DIR/crane-hil`, `/tmp/crane-hil-<uid>`). Default NULL.
    pub root_path: *const c_char,
    /// How long to wait for the plant at connect \[ms\]. Default 5000.
    pub connect_timeout_ms: u32,
    /// The plant is declared gone after this long without a state \[ms\]. Default 2000.
    pub state_timeout_ms: u32,
    /// Stop after this simulated time \[s\] when > 0. Default 0 (no limit).
    pub until_sim_time_s: f64,
    /// Stop after this many control periods when > 0. Default 0 (no limit).
    pub max_periods: u64,
    /// Called with the plant's information before the first step and after a reset; NULL:
    /// none. Default NULL.
    pub init: CraneControlInit,
    /// Nonzero: stop on Ctrl-C / SIGTERM (answering the last state with both drives disabled).
    /// Default 1.
    pub stop_on_ctrl_c: u32,
    /// Nonzero: print the timing report (one line) to stderr at the end. Default 1.
    pub print_timing: u32,
}

impl Default for CraneRunOptions {
    fn default() -> Self {
        Self {
            root_path: std::ptr::null(),
            connect_timeout_ms: 5000,
            state_timeout_ms: 2000,
            until_sim_time_s: 0.0,
            max_periods: 0,
            init: None,
            stop_on_ctrl_c: 1,
            print_timing: 1,
        }
    }
}

/// Why a run stopped normally.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CraneStopReason {
    /// Ctrl-C or SIGTERM.
    #[default]
    Interrupted = 0,
    /// `until_sim_time_s` or `max_periods` was reached.
    Limit = 1,
    /// The plant ended its run (it published its final state).
    PlantStopped = 2,
}

/// What a run did (filled by `crane_run` when it returns `CRANE_STATUS_OK`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CraneRunSummary {
    /// Why it stopped.
    pub stop_reason: CraneStopReason,
    /// Always 0.
    pub _reserved: u32,
    /// States answered.
    pub periods: u64,
    /// Periods skipped (gaps in the period index of received states).
    pub missed_periods: u64,
    /// Period index of the last state received.
    pub last_period_index: u64,
    /// Simulated time of the last state received \[s\].
    pub last_sim_time_s: f64,
    /// Plant publish → command ready, median \[ns\].
    pub response_p50_ns: u64,
    /// Plant publish → command ready, 99th percentile \[ns\].
    pub response_p99_ns: u64,
    /// Plant publish → command ready, largest \[ns\].
    pub response_max_ns: u64,
    /// Time in `control_step`, median \[ns\].
    pub step_p50_ns: u64,
    /// Time in `control_step`, 99th percentile \[ns\].
    pub step_p99_ns: u64,
}

/// A run's settings with the C strings already converted.
pub struct RunSettings {
    /// Root directory, if not the default.
    pub root: Option<PathBuf>,
    /// The C options.
    pub options: CraneRunOptions,
    /// The step.
    pub step: StepFn,
    /// The user's context pointer, passed back untouched.
    pub ctx: *mut c_void,
}

/// The SDK `Controller` that calls the C functions.
struct CController<'a> {
    settings: &'a RunSettings,
}

impl Controller for CController<'_> {
    fn init(&mut self, info: &PlantInfo) {
        if let Some(init) = self.settings.options.init {
            crate::exports::call_init(init, info, self.settings.ctx);
        }
    }

    fn step(&mut self, state: &PlantState) -> DriveCommands {
        let mut command = ControllerCommand {
            answers_period: state.period_index,
            ..ControllerCommand::default()
        };
        crate::exports::call_step(self.settings.step, state, &mut command, self.settings.ctx);
        DriveCommands {
            slewing: command.slewing,
            derricking: command.derricking,
        }
    }
}

/// Connect to `instance` and run the C controller until a limit, the plant's end or Ctrl-C.
pub fn run_c(instance: &str, s: &RunSettings) -> Result<CraneRunSummary, Failure> {
    let o = &s.options;
    let mut opts = RunOptions::new(instance);
    if o.stop_on_ctrl_c != 0 {
        opts = opts.with_ctrl_c();
    }
    opts.connect.root_path = s.root.clone();
    opts.connect.connect_timeout = Duration::from_millis(u64::from(o.connect_timeout_ms));
    opts.state_timeout = Duration::from_millis(u64::from(o.state_timeout_ms));
    opts.until_sim_time_s = (o.until_sim_time_s > 0.0).then_some(o.until_sim_time_s);
    opts.max_periods = (o.max_periods > 0).then_some(o.max_periods);
    let summary = run(&mut CController { settings: s }, &opts)?;
    if o.print_timing != 0 {
        eprintln!("{:?}: {}", summary.reason, summary.timing_line());
    }
    let last = summary.last_state.unwrap_or_default();
    Ok(CraneRunSummary {
        stop_reason: match summary.reason {
            StopReason::Interrupted => CraneStopReason::Interrupted,
            StopReason::Limit => CraneStopReason::Limit,
            StopReason::PlantStopped => CraneStopReason::PlantStopped,
            // A C controller has no `finished`: never reported; kept exhaustive.
            StopReason::Finished => CraneStopReason::Limit,
        },
        _reserved: 0,
        periods: summary.periods,
        missed_periods: summary.missed_periods,
        last_period_index: last.period_index,
        last_sim_time_s: last.sim_time_s,
        response_p50_ns: summary.response_ns.value_at_quantile(0.5),
        response_p99_ns: summary.response_ns.value_at_quantile(0.99),
        response_max_ns: summary.response_ns.max(),
        step_p50_ns: summary.compute_ns.value_at_quantile(0.5),
        step_p99_ns: summary.compute_ns.value_at_quantile(0.99),
    })
}
