//! Scalar V/f control of both drives: frequency ramp, low-speed voltage boost, slip
//! compensation. The soft start the paper calls for as its next step.

use clap::Parser;
use crane_examples::vf::{VfCommandMode, VfController, VfSettings};
use crane_examples::{exit_code, run_and_print, CommonArgs};

/// V/f control of both drives.
#[derive(Debug, Parser)]
// These doc comments are the `--help` text, which clap prints verbatim: units stay `[s]` (an
// escaped `\[s\]` would show its backslashes there), so rustdoc's link check is off here.
#[allow(rustdoc::broken_intra_doc_links)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Slewing motor target speed [rad/s] (negative: reverse).
    #[arg(long, default_value_t = 95.0, allow_hyphen_values = true)]
    slewing_speed: f64,
    /// Slewing ramp time from 0 to 50 Hz [s].
    #[arg(long, default_value_t = 8.0)]
    slewing_ramp: f64,
    /// Derricking motor target speed [rad/s] (negative: trolley inward).
    #[arg(long, default_value_t = 95.0, allow_hyphen_values = true)]
    derricking_speed: f64,
    /// Derricking ramp time from 0 to 50 Hz [s].
    #[arg(long, default_value_t = 3.0)]
    derricking_ramp: f64,
    /// Voltage boost at 0 Hz [V amplitude].
    #[arg(long, default_value_t = 25.0)]
    boost: f64,
    /// How the voltage is sent: an αβ vector the inverter holds for the period, or a rotating
    /// phasor it keeps rotating (also through missed periods).
    #[arg(long, value_enum, default_value_t = VfCommandMode::AlphaBeta)]
    mode: VfCommandMode,
}

fn main() -> std::process::ExitCode {
    exit_code(real_main())
}

fn real_main() -> anyhow::Result<()> {
    let a = Args::parse();
    let base = VfSettings {
        boost_v: a.boost,
        mode: a.mode,
        ..VfSettings::default()
    };
    let mut c = VfController::new(
        VfSettings {
            target_speed_rad_s: a.slewing_speed,
            ramp_time_s: a.slewing_ramp,
            ..base
        },
        VfSettings {
            target_speed_rad_s: a.derricking_speed,
            ramp_time_s: a.derricking_ramp,
            ..base
        },
    );
    run_and_print(&mut c, &a.common, |c| c.stats.json(""))?;
    Ok(())
}
