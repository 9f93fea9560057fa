//! Command-line interface: one file per subcommand.

mod bench;
mod bridge;
mod check;
mod demo;
mod fault;
mod inverter_arg;
mod iox2_config;
mod monitor;
mod motor_fit;
mod output;
mod params;
mod plot;
mod replay;
mod report;
mod root;
mod serve;
mod simulate;
mod wire_schema;

use clap::{Parser, Subcommand};

/// The version, and the optional features built in (a test harness asks before it starts a
/// bridge: `crane-plant --version`).
const VERSION: &str = if cfg!(feature = "zenoh") {
    concat!(env!("CARGO_PKG_VERSION"), " (features: zenoh)")
} else {
    env!("CARGO_PKG_VERSION")
};

/// Tower crane plant with induction motor drives, offline and hardware-in-the-loop.
#[derive(Debug, Parser)]
#[command(name = "crane-plant", version = VERSION, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Plant and vf-controller as two processes: the paper's manoeuvre with V/f soft starts.
    Demo(demo::Args),
    /// Pause, resume, reset or inject a fault into a running plant (control service).
    Fault(fault::Args),
    /// Live terminal view of a running plant (read-only observer).
    Monitor(monitor::Args),
    /// Re-run a recorded server run (`serve --record`) without its controller.
    Replay(replay::Args),
    /// Run the paper's scenario offline (both motors direct-on-line from rest).
    Simulate(simulate::Args),
    /// PNG figures of a CSV trace: speeds (paper Figs. 2-3), power (Fig. 4), motor torque, current.
    Plot(plot::Args),
    /// Table 1 computed from a CSV trace (exact for a trace of every plant step).
    Report(report::Args),
    /// Print the effective parameter set as TOML (defaults, or a config file laid over them).
    Params(params::Args),
    /// Serve the plant to an external controller over iceoryx2 (HIL).
    Serve(serve::Args),
    /// Mirror an instance on Zenoh for a controller on another machine (feature `zenoh`).
    Bridge(bridge::Args),
    /// Benchmarks: plant step, closed-loop latency with baselines, real-time pacing.
    Bench(bench::Args),
    /// Identify T-circuit parameters of an induction motor from catalog data.
    MotorFit(motor_fit::Args),
    /// Run scenario files (TOML: controller, faults, expectations) for CI, with JUnit XML.
    Check(check::Args),
    /// Write an iceoryx2 config file (config/iceoryx2.toml) for an instance, for the `iox2`
    /// tools (`iox2 service list`, `node list`, ...).
    #[command(name = "iox2-config")]
    Iox2Config(iox2_config::Args),
    /// The wire contract as data: payload layouts (offsets, sizes, types, iceoryx2 type
    /// names) and constants, for generating other languages' structures (`--json`).
    WireSchema(wire_schema::Args),
}

/// Exit status of a failed run: [`replay::EXIT_PARTIAL`] (3) for the replay of a truncated
/// record's valid prefix, 2 for every other error.
pub fn exit_status(e: &anyhow::Error) -> u8 {
    if e.downcast_ref::<replay::PartialReplay>().is_some() {
        replay::EXIT_PARTIAL
    } else {
        2
    }
}

/// Run the chosen subcommand.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::Params(a) => params::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Report(a) => report::run(a),
        Command::MotorFit(a) => motor_fit::run(a),
        Command::Serve(a) => serve::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Bridge(a) => bridge::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Monitor(a) => monitor::run(a),
        Command::Fault(a) => fault::run(a),
        Command::Check(a) => check::run(a),
        Command::WireSchema(a) => wire_schema::run(a),
        Command::Iox2Config(a) => iox2_config::run(a),
    }
}
