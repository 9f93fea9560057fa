//! Answers every state at once with a fixed command (drives disabled by default): the
//! controller side of latency measurements.

use clap::Parser;
use crane_controller_sdk::prelude::*;
use crane_examples::{run_and_report, CommonArgs};

/// Fixed-command echo.
#[derive(Debug, Parser)]
// These doc comments are the `--help` text, which clap prints verbatim: units stay `[s]` (an
// escaped `\[s\]` would show its backslashes there), so rustdoc's link check is off here.
#[allow(rustdoc::broken_intra_doc_links)]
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
    /// Busy-wait this long in each step before answering [µs]: a controller with that
    /// compute time (benchmarks; tests of a controller that answers late).
    #[arg(long, default_value_t = 0.0)]
    busy_us: f64,
}

struct Echo {
    cmds: DriveCommands,
    busy_ns: u64,
}

impl Controller for Echo {
    fn step(&mut self, _state: &PlantState) -> DriveCommands {
        if self.busy_ns > 0 {
            let until = crane_controller_sdk::clock::monotonic_ns() + self.busy_ns;
            while crane_controller_sdk::clock::monotonic_ns() < until {
                std::hint::spin_loop();
            }
        }
        self.cmds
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
    anyhow::ensure!(
        a.busy_us.is_finite() && (0.0..=1e7).contains(&a.busy_us),
        "--busy-us {} is invalid: expected a time from 0 to 1e7 µs",
        a.busy_us
    );
    let mut c = Echo {
        cmds: DriveCommands {
            slewing: cmd,
            derricking: cmd,
        },
        busy_ns: (a.busy_us * 1000.0).round() as u64,
    };
    run_and_report(&mut c, &a.common)?;
    Ok(())
}
