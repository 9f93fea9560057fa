//! Answers every state at once with a fixed command (drives disabled by default): the
//! controller side of latency measurements.

use clap::Parser;
use crane_controller_sdk::prelude::*;
use crane_examples::{run_and_report, CommonArgs};

/// Fixed-command echo.
#[derive(Debug, Parser)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Voltage α of both drives [V] (with --enable).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    u_alpha: f64,
    /// Voltage β of both drives [V] (with --enable).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    u_beta: f64,
    /// Enable the drives.
    #[arg(long)]
    enable: bool,
}

struct Echo(DriveCommands);

impl Controller for Echo {
    fn step(&mut self, _state: &PlantState) -> DriveCommands {
        self.0
    }
}

fn main() -> std::process::ExitCode {
    crane_examples::exit_code(real_main())
}

fn real_main() -> anyhow::Result<()> {
    let a = Args::parse();
    let cmd = if a.enable {
        DriveCommand::enabled(a.u_alpha, a.u_beta)
    } else {
        DriveCommand::disabled()
    };
    let mut c = Echo(DriveCommands {
        slewing: cmd,
        derricking: cmd,
    });
    run_and_report(&mut c, &a.common)?;
    Ok(())
}
