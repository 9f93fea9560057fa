//! Indirect rotor-flux-oriented vector control of both drives: current loops in the rotating
//! frame with decoupling, flux and speed loops, from measured currents and the encoder.

use clap::Parser;
use crane_examples::foc::{FocController, FocModulation, FocSettings};
use crane_examples::{exit_code, run_and_print, CommonArgs};

/// Vector control of both drives.
#[derive(Debug, Parser)]
// These doc comments are the `--help` text, which clap prints verbatim: units stay `[s]` (an
// escaped `\[s\]` would show its backslashes there), so rustdoc's link check is off here.
#[allow(rustdoc::broken_intra_doc_links)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Slewing motor target speed [rad/s].
    #[arg(long, default_value_t = 95.0, allow_hyphen_values = true)]
    slewing_speed: f64,
    /// Derricking motor target speed [rad/s].
    #[arg(long, default_value_t = 95.0, allow_hyphen_values = true)]
    derricking_speed: f64,
    /// Slewing speed reference ramp [rad/s²] (the slewing part is heavy: 6.9e6 kg·m²).
    #[arg(long, default_value_t = 8.0)]
    slewing_ramp: f64,
    /// Derricking speed reference ramp [rad/s²]; 0 makes the reference a step.
    #[arg(long, default_value_t = 30.0)]
    ramp: f64,
    /// Slewing speed-loop bandwidth [rad/s] (low: the tower is elastic).
    #[arg(long, default_value_t = 3.0)]
    slewing_bandwidth: f64,
    /// Derricking speed-loop bandwidth [rad/s].
    #[arg(long, default_value_t = 15.0)]
    derricking_bandwidth: f64,
    /// At this simulated time [s], step the derricking target to --step-speed (a true step:
    /// the ramp is bypassed).
    #[arg(long)]
    step_at: Option<f64>,
    /// Derricking target after the step [rad/s].
    #[arg(long, default_value_t = 60.0, allow_hyphen_values = true)]
    step_speed: f64,
    /// What to send: the αβ voltage, or SVPWM duty cycles at the measured DC-link voltage
    /// (for a plant with `[*-drive.inverter] model = "switching"`).
    #[arg(long, value_enum, default_value_t = FocModulation::AlphaBeta)]
    modulation: FocModulation,
}

fn main() -> std::process::ExitCode {
    exit_code(real_main())
}

fn real_main() -> anyhow::Result<()> {
    let a = Args::parse();
    let ramp = |r: f64| if r > 0.0 { r } else { f64::INFINITY };
    let base = FocSettings {
        modulation: a.modulation,
        ..FocSettings::default()
    };
    let mut c = FocController::new(
        [
            FocSettings {
                speed_bandwidth_rad_s: a.slewing_bandwidth,
                speed_ramp_rad_s2: ramp(a.slewing_ramp),
                ..base
            },
            FocSettings {
                speed_bandwidth_rad_s: a.derricking_bandwidth,
                speed_ramp_rad_s2: ramp(a.ramp),
                ..base
            },
        ],
        [a.slewing_speed, a.derricking_speed],
        a.step_at.map(|t| (t, a.step_speed)),
    );
    run_and_print(&mut c, &a.common, |c| c.stats.json(""))?;
    Ok(())
}
