//! Shared pieces of the example controllers: the common command-line options, V/f and vector
//! control of one drive, motion references with input shaping.

pub mod foc;
pub mod motion;
pub mod stats;
pub mod vf;

use crane_controller_sdk::answer_drops::DropAnswers;
use crane_controller_sdk::prelude::*;
use std::time::Duration;

/// Options every example controller takes.
#[derive(Debug, Clone, clap::Args)]
// These doc comments are the `--help` text, which clap prints verbatim: units stay `[s]` (an
// escaped `\[s\]` would show its backslashes there), so rustdoc's link check is off here.
#[allow(rustdoc::broken_intra_doc_links)]
pub struct CommonArgs {
    /// Plant instance to connect to.
    #[arg(long, default_value = crane_controller_sdk::wire::DEFAULT_INSTANCE)]
    pub instance: String,
    /// Root directory of the instances (default: $CRANE_HIL_ROOT, else
    /// $XDG_RUNTIME_DIR/crane-hil, else `/tmp/crane-hil-<uid>`); the plant's must be the same.
    #[arg(long, value_name = "DIR")]
    pub root_path: Option<std::path::PathBuf>,
    /// Stop after this simulated time [s] (default: until Ctrl-C or the plant stops).
    #[arg(long)]
    pub until: Option<f64>,
    /// Stop after this many control periods.
    #[arg(long)]
    pub periods: Option<u64>,
    /// The plant is declared gone after this long without a state [ms].
    #[arg(long, default_value_t = 2000)]
    pub state_timeout_ms: u64,
    /// How long to wait for the plant at connect [ms].
    #[arg(long, default_value_t = 5000)]
    pub connect_timeout_ms: u64,
    /// Print the run summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Crash on purpose: abort the process (SIGABRT, no answer, no clean-up) on the first
    /// state at or after this simulated time [s]. For tests of what a dead controller does to
    /// the plant (`scenarios/controller-crash-trips.toml`).
    #[arg(long, value_name = "S")]
    pub crash_at: Option<f64>,
    /// Run against a plant on another machine, through its `crane-plant bridge` at this Zenoh
    /// endpoint (e.g. tcp/192.0.2.10:7447; docs/scale-out.md). Needs a build with the `zenoh`
    /// feature.
    #[arg(long, value_name = "ENDPOINT")]
    pub remote: Option<String>,
    /// Zenoh configuration file for --remote (JSON5; the endpoint is laid over it).
    #[arg(long, value_name = "FILE", requires = "remote")]
    pub zenoh_config: Option<std::path::PathBuf>,
    /// Drop this fraction (0..1) of the answers at random, as a loaded machine would miss
    /// them: the controller still steps every period, the plant sees no command (tests of the
    /// plant's behaviour under missing commands).
    #[arg(long, default_value_t = 0.0)]
    pub drop_answers: f64,
    /// Seed of the random answer drops (the same seed drops the same periods).
    #[arg(long, default_value_t = 1)]
    pub drop_seed: u64,
}

/// A controller that aborts the process at a simulated time (`--crash-at`).
struct CrashAt<'a, C> {
    inner: &'a mut C,
    at_s: f64,
}

impl<C: Controller> Controller for CrashAt<'_, C> {
    fn init(&mut self, info: &PlantInfo) {
        self.inner.init(info);
    }

    fn step(&mut self, state: &PlantState) -> DriveCommands {
        if state.sim_time_s >= self.at_s {
            eprintln!(
                "crashing on purpose at t = {:.4} s (--crash-at {})",
                state.sim_time_s, self.at_s
            );
            std::process::abort();
        }
        self.inner.step(state)
    }

    fn answer(&mut self, state: &PlantState) -> Option<DriveCommands> {
        if state.sim_time_s >= self.at_s {
            return Some(self.step(state));
        }
        self.inner.answer(state)
    }

    fn finished(&self, state: &PlantState) -> bool {
        self.inner.finished(state)
    }
}

impl CommonArgs {
    /// Runner options from these arguments.
    pub fn run_options(&self) -> RunOptions {
        let mut o = RunOptions::new(&self.instance).with_ctrl_c();
        o.until_sim_time_s = self.until;
        o.max_periods = self.periods;
        o.state_timeout = Duration::from_millis(self.state_timeout_ms);
        o.connect.connect_timeout = Duration::from_millis(self.connect_timeout_ms);
        o.connect.root_path = self.root_path.clone();
        o
    }
}

/// Connect, run and print the summary; a plant that stops at the end of its duration is a
/// normal end.
pub fn run_and_report<C: Controller>(
    controller: &mut C,
    args: &CommonArgs,
) -> anyhow::Result<RunSummary> {
    let opts = args.run_options();
    let mut dropping = DropAnswers::new(controller, args.drop_answers, args.drop_seed)?;
    let result = match args.crash_at {
        Some(at_s) => {
            let mut crashing = CrashAt {
                inner: &mut dropping,
                at_s,
            };
            run_local_or_remote(&mut crashing, args, &opts)?
        }
        None => run_local_or_remote(&mut dropping, args, &opts)?,
    };
    let summary = match result {
        Ok(s) => s,
        Err(RunError::Receive(ReceiveError::PlantGone { waited, .. })) => {
            eprintln!("plant stopped publishing (no state for {waited:?}); ending");
            return Err(anyhow::anyhow!("plant gone after {waited:?}"));
        }
        Err(e) => return Err(e.into()),
    };
    if args.json {
        let st = summary.last_state.unwrap_or_default();
        println!(
            "{{\"periods\":{},\"missed_periods\":{},\"unanswered\":{},\"last_period\":{},\"sim_time_s\":{},\"response_p50_ns\":{},\"response_p99_ns\":{}}}",
            summary.periods,
            summary.missed_periods,
            summary.unanswered,
            st.period_index,
            st.sim_time_s,
            summary.response_ns.value_at_quantile(0.5),
            summary.response_ns.value_at_quantile(0.99)
        );
    } else {
        eprintln!("{:?}: {}", summary.reason, summary.timing_line());
    }
    Ok(summary)
}

/// Run on the local instance, or through a bridge with `--remote`.
fn run_local_or_remote<C: Controller>(
    controller: &mut C,
    args: &CommonArgs,
    opts: &RunOptions,
) -> anyhow::Result<Result<RunSummary, RunError>> {
    match &args.remote {
        None => {
            let conn = PlantConnection::connect(&opts.instance, &opts.connect)?;
            Ok(crane_controller_sdk::controller::run_on(
                &conn, controller, opts,
            ))
        }
        Some(endpoint) => run_remote(controller, args, opts, endpoint),
    }
}

/// Connect through a bridge and run.
#[cfg(feature = "zenoh")]
fn run_remote<C: Controller>(
    controller: &mut C,
    args: &CommonArgs,
    opts: &RunOptions,
    endpoint: &str,
) -> anyhow::Result<Result<RunSummary, RunError>> {
    use crane_controller_sdk::remote::{RemoteConnection, RemoteOptions};
    let mut remote = RemoteOptions::new(endpoint);
    remote.connect_timeout = opts.connect.connect_timeout;
    remote.zenoh_config = args.zenoh_config.clone();
    let conn = RemoteConnection::connect(&opts.instance, &remote)?;
    Ok(crane_controller_sdk::controller::run_on(
        &conn, controller, opts,
    ))
}

/// Without the `zenoh` feature, `--remote` is an error that says how to get it.
#[cfg(not(feature = "zenoh"))]
fn run_remote<C: Controller>(
    _controller: &mut C,
    _args: &CommonArgs,
    _opts: &RunOptions,
    endpoint: &str,
) -> anyhow::Result<Result<RunSummary, RunError>> {
    anyhow::bail!(
        "--remote {endpoint}: this controller was built without remote connections; rebuild it with `cargo build --release -p crane-examples --features zenoh`"
    )
}

/// Run a controller and, with `--json`, print `summary(controller)` (its own figures) instead
/// of the runner's timing line.
pub fn run_and_print<C: Controller>(
    controller: &mut C,
    args: &CommonArgs,
    summary: impl FnOnce(&C) -> String,
) -> anyhow::Result<()> {
    let mut common = args.clone();
    let json = std::mem::take(&mut common.json);
    run_and_report(controller, &common)?;
    if json {
        println!("{}", summary(controller));
    }
    Ok(())
}

/// Exit code of an example's `main`: errors printed on one line, no backtrace noise.
pub fn exit_code(result: anyhow::Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(1)
        }
    }
}
