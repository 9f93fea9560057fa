//! The `Controller` trait and the runner that does the loop: connect, receive, step, send,
//! Ctrl-C, timing report.

use crate::clock::monotonic_ns;
use crate::connection::{ConnectOptions, PlantConnection};
use crate::error::{ReceiveError, RunError};
use crate::transport::ControllerTransport;
use crate::wire::{ControllerCommand, DriveCommand, PlantInfo, PlantState};
use hdrhistogram::Histogram;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

/// The commands of both drives for one control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveCommands {
    /// Slewing drive.
    pub slewing: DriveCommand,
    /// Derricking drive.
    pub derricking: DriveCommand,
}

/// A drive controller: called once per control period with the plant's state.
pub trait Controller {
    /// Called after connecting, with the plant's parameters, and again when the plant's period
    /// index goes back (a reset, or a plant restarted on the instance): start afresh.
    fn init(&mut self, _info: &PlantInfo) {}

    /// The commands answering `state`.
    fn step(&mut self, state: &PlantState) -> DriveCommands;

    /// What the runner sends for `state`: the commands of [`Controller::step`], or `None` to
    /// send nothing this period (the plant then counts the period as missing and keeps the
    /// last reference). Overridden by [`crate::answer_drops::DropAnswers`].
    fn answer(&mut self, state: &PlantState) -> Option<DriveCommands> {
        Some(self.step(state))
    }

    /// Whether the run is complete (checked after each step).
    fn finished(&self, _state: &PlantState) -> bool {
        false
    }
}

/// A borrowed controller is a controller (so wrappers such as
/// [`crate::answer_drops::DropAnswers`] can take one by reference).
impl<C: Controller + ?Sized> Controller for &mut C {
    fn init(&mut self, info: &PlantInfo) {
        (**self).init(info);
    }

    fn step(&mut self, state: &PlantState) -> DriveCommands {
        (**self).step(state)
    }

    fn answer(&mut self, state: &PlantState) -> Option<DriveCommands> {
        (**self).answer(state)
    }

    fn finished(&self, state: &PlantState) -> bool {
        (**self).finished(state)
    }
}

/// Options of [`run`].
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Instance to connect to.
    pub instance: String,
    /// Connection options.
    pub connect: ConnectOptions,
    /// The plant is declared gone after this long without a state [wall time].
    pub state_timeout: Duration,
    /// Stop after this simulated time \[s\], if set.
    pub until_sim_time_s: Option<f64>,
    /// Stop after this many control periods, if set.
    pub max_periods: Option<u64>,
    /// On stop (Ctrl-C, limit, finished), answer the last state with both drives disabled.
    pub disable_on_stop: bool,
    /// The run stops when this flag is set (by the host program, a signal handler, another
    /// thread). [`RunOptions::with_ctrl_c`] sets it on Ctrl-C / SIGTERM.
    pub stop: Arc<AtomicBool>,
}

impl RunOptions {
    /// Defaults for an instance: 2 s state timeout, no limits, disable on stop.
    pub fn new(instance: &str) -> Self {
        Self {
            instance: instance.to_string(),
            connect: ConnectOptions::default(),
            state_timeout: Duration::from_secs(2),
            until_sim_time_s: None,
            max_periods: None,
            disable_on_stop: true,
            stop: Arc::new(AtomicBool::new(false)),
        }
    }

    /// These options, stopping on Ctrl-C / SIGTERM: the process-wide [`ctrl_c_flag`] (its
    /// handler is installed on first use, unless the process installed one of its own).
    pub fn with_ctrl_c(mut self) -> Self {
        self.stop = ctrl_c_flag();
        self
    }
}

/// Why a run stopped normally.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// Ctrl-C or SIGTERM.
    Interrupted,
    /// The simulated-time or period limit was reached.
    Limit,
    /// The controller said it was finished.
    Finished,
    /// The plant ended its run (it published its final state).
    PlantStopped,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// Why it stopped.
    pub reason: StopReason,
    /// States answered.
    pub periods: u64,
    /// Periods skipped (gaps in the period index of received states).
    pub missed_periods: u64,
    /// States not answered because [`Controller::answer`] returned `None`.
    pub unanswered: u64,
    /// Last state received.
    pub last_state: Option<PlantState>,
    /// Time from the plant's publish stamp to our command being ready to send \[ns\].
    pub response_ns: Histogram<u64>,
    /// Time spent in `Controller::step` \[ns\], per period.
    pub compute_ns: Histogram<u64>,
}

impl RunSummary {
    /// One line of timing figures.
    pub fn timing_line(&self) -> String {
        let q = |h: &Histogram<u64>, p: f64| h.value_at_quantile(p) as f64 / 1000.0;
        format!(
            "{} periods ({} missed); publish->send p50 {:.1} µs p99 {:.1} µs max {:.1} µs; step p50 {:.2} µs p99 {:.2} µs",
            self.periods,
            self.missed_periods,
            q(&self.response_ns, 0.5),
            q(&self.response_ns, 0.99),
            self.response_ns.max() as f64 / 1000.0,
            q(&self.compute_ns, 0.5),
            q(&self.compute_ns, 0.99),
        )
    }
}

/// The process-wide stop flag, set by Ctrl-C / SIGTERM (the handler is installed on first use;
/// a process that has its own handler keeps it, and the flag is then never set by a signal).
pub fn ctrl_c_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        // A process may already have a handler (tests, embedding); then it keeps its own.
        let _ = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst));
        flag
    })
    .clone()
}

fn command_for(state: &PlantState, c: DriveCommands) -> ControllerCommand {
    ControllerCommand {
        answers_period: state.period_index,
        send_monotonic_ns: 0,
        slewing: c.slewing,
        derricking: c.derricking,
    }
}

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("valid histogram bounds")
}

/// Connect and run `controller` until `opts.stop` is set, a limit, or the controller finishes.
pub fn run<C: Controller>(controller: &mut C, opts: &RunOptions) -> Result<RunSummary, RunError> {
    let conn = PlantConnection::connect(&opts.instance, &opts.connect)?;
    run_on(&conn, controller, opts)
}

/// Run `controller` on an existing connection, local or remote.
pub fn run_on<C: Controller, T: ControllerTransport + ?Sized>(
    conn: &T,
    controller: &mut C,
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    let stop = &opts.stop;
    controller.init(conn.info());
    let mut s = RunSummary {
        reason: StopReason::Interrupted,
        periods: 0,
        missed_periods: 0,
        unanswered: 0,
        last_state: None,
        response_ns: histogram(),
        compute_ns: histogram(),
    };
    loop {
        let state = match conn.receive(opts.state_timeout) {
            Ok(st) => st,
            Err(e @ ReceiveError::PlantGone { .. }) if stop.load(Ordering::SeqCst) => {
                let _ = e;
                return Ok(s);
            }
            Err(e) => return Err(e.into()),
        };
        if state.plant_flags & crate::wire::plant_to_controller::plant_flags::FINAL != 0 {
            s.reason = StopReason::PlantStopped;
            s.last_state = Some(state);
            return Ok(s);
        }
        if state.plant_flags & crate::wire::plant_to_controller::plant_flags::PAUSED != 0 {
            if stop.load(Ordering::SeqCst) {
                s.reason = StopReason::Interrupted;
                return Ok(s);
            }
            continue; // paused: nothing to answer until the plant resumes
        }
        if s.last_state
            .is_some_and(|prev| state.period_index < prev.period_index)
        {
            // The plant was reset (or restarted on this instance): start the controller afresh.
            controller.init(conn.info());
        }
        if let Some(prev) = &s.last_state {
            s.missed_periods += state.period_index.saturating_sub(prev.period_index + 1);
        }
        let limit = opts.until_sim_time_s.is_some_and(|t| state.sim_time_s >= t)
            || opts.max_periods.is_some_and(|n| s.periods >= n);
        let stopping = stop.load(Ordering::SeqCst) || limit;
        let t0 = monotonic_ns();
        let cmds = if stopping && opts.disable_on_stop {
            Some(DriveCommands::default())
        } else {
            controller.answer(&state)
        };
        let t1 = monotonic_ns();
        match cmds {
            Some(cmds) => {
                let mut cmd = command_for(&state, cmds);
                cmd.send_monotonic_ns = t1;
                conn.send(&cmd)?;
            }
            None => s.unanswered += 1,
        }
        let _ = s.compute_ns.record((t1 - t0).max(1));
        let _ = s
            .response_ns
            .record(t1.saturating_sub(state.publish_monotonic_ns).max(1));
        s.periods += 1;
        s.last_state = Some(state);
        if stopping {
            s.reason = if limit {
                StopReason::Limit
            } else {
                StopReason::Interrupted
            };
            return Ok(s);
        }
        if controller.finished(&state) {
            s.reason = StopReason::Finished;
            return Ok(s);
        }
    }
}
