//! Indirect rotor-flux-oriented vector control of both drives: current loops in the rotating
//! frame with decoupling, flux and speed loops, from measured currents and the encoder.

use clap::Parser;
use crane_controller_sdk::prelude::*;
use crane_examples::foc::{FocDrive, FocSettings};
use crane_examples::stats::RunStats;
use crane_examples::{exit_code, run_and_print, CommonArgs};

/// Vector control of both drives.
#[derive(Debug, Parser)]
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
}

struct Foc {
    settings: [FocSettings; 2],
    targets: [f64; 2],
    step: Option<(f64, f64)>,
    drives: Option<[FocDrive; 2]>,
    stats: RunStats,
}

impl Controller for Foc {
    fn init(&mut self, info: &PlantInfo) {
        let t = info.control_period_s;
        self.drives = Some([
            FocDrive::new(self.settings[0], &info.slewing, t),
            FocDrive::new(self.settings[1], &info.derricking, t),
        ]);
    }

    fn step(&mut self, s: &PlantState) -> DriveCommands {
        self.stats.update(s);
        let [slew, derrick] = self.drives.as_mut().expect("init ran");
        let derrick_target = match self.step {
            Some((at, speed)) if s.sim_time_s >= at => {
                derrick.set_speed_ramp(f64::INFINITY);
                speed
            }
            _ => self.targets[1],
        };
        DriveCommands {
            slewing: slew.step(&s.slewing, self.targets[0]),
            derricking: derrick.step(&s.derricking, derrick_target),
        }
    }
}

fn main() -> std::process::ExitCode {
    exit_code(real_main())
}

fn real_main() -> anyhow::Result<()> {
    let a = Args::parse();
    let ramp = |r: f64| if r > 0.0 { r } else { f64::INFINITY };
    let base = FocSettings::default();
    let mut c = Foc {
        settings: [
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
        targets: [a.slewing_speed, a.derricking_speed],
        step: a.step_at.map(|t| (t, a.step_speed)),
        drives: None,
        stats: RunStats::default(),
    };
    run_and_print(&mut c, &a.common, |c| c.stats.json(""))?;
    Ok(())
}
