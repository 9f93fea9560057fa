//! Direct-on-line: grid voltage (380 V, 50 Hz) on both drives from the first state, the paper's
//! start through the HIL path. The grid is sent as a rotating phasor each period, so the
//! plant applies it continuously (as `crane-plant simulate` does).

use clap::Parser;
use crane_controller_sdk::blocks::grid::{grid_command, phase_amplitude};
use crane_controller_sdk::prelude::*;
use crane_examples::stats::RunStats;
use crane_examples::{run_and_print, CommonArgs};

/// Direct-on-line start of both drives.
#[derive(Debug, Parser)]
// These doc comments are the `--help` text, which clap prints verbatim: units stay `[s]` (an
// escaped `\[s\]` would show its backslashes there), so rustdoc's link check is off here.
#[allow(rustdoc::broken_intra_doc_links)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Grid line voltage, rms [V].
    #[arg(long, default_value_t = 380.0)]
    line_voltage: f64,
    /// Grid frequency [Hz].
    #[arg(long, default_value_t = 50.0)]
    frequency: f64,
    /// Phase sequence of the slewing motor (+1 / -1).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    slewing_direction: f64,
    /// Phase sequence of the derricking motor (+1 outward / -1 inward).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    derricking_direction: f64,
}

struct DirectOnLine {
    amplitude: f64,
    omega: f64,
    directions: [f64; 2],
    stats: RunStats,
}

impl Controller for DirectOnLine {
    fn step(&mut self, state: &PlantState) -> DriveCommands {
        self.stats.update(state);
        // The continuous grid: a rotating phasor (the same function as the plant's `simulate`).
        let u = |dir| grid_command(state.sim_time_s, self.amplitude, self.omega, dir);
        DriveCommands {
            slewing: u(self.directions[0]),
            derricking: u(self.directions[1]),
        }
    }
}

fn main() -> std::process::ExitCode {
    crane_examples::exit_code(real_main())
}

fn real_main() -> anyhow::Result<()> {
    let a = Args::parse();
    let mut c = DirectOnLine {
        amplitude: phase_amplitude(a.line_voltage),
        omega: 2.0 * std::f64::consts::PI * a.frequency,
        directions: [a.slewing_direction, a.derricking_direction],
        stats: RunStats::default(),
    };
    run_and_print(&mut c, &a.common, |c| c.stats.json(""))?;
    Ok(())
}
