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
pub struct CommonArgs {
    /// Plant instance to connect to.
    #[arg(long, default_value = crane_controller_sdk::wire::DEFAULT_INSTANCE)]
    pub instance: String,
    /// Root directory of the instances (default: $CRANE_HIL_ROOT, else
    /// $XDG_RUNTIME_DIR/crane-hil, else /tmp/crane-hil-<uid>); the plant's must be the same.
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
    /// Drop this fraction (0..1) of the answers at random, as a loaded machine would miss
    /// them: the controller still steps every period, the plant sees no command (tests of the
    /// plant's behaviour under missing commands).
    #[arg(long, default_value_t = 0.0)]
    pub drop_answers: f64,
    /// Seed of the random answer drops (the same seed drops the same periods).
    #[arg(long, default_value_t = 1)]
    pub drop_seed: u64,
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
    let conn = PlantConnection::connect(&opts.instance, &opts.connect)?;
    let result = crane_controller_sdk::controller::run_on(&conn, &mut dropping, &opts);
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
