//! Scalar V/f control of both drives: frequency ramp, low-speed voltage boost, slip
//! compensation. The soft start the paper calls for as its next step.

use clap::Parser;
use crane_controller_sdk::prelude::*;
use crane_examples::stats::RunStats;
use crane_examples::vf::{VfDrive, VfSettings};
use crane_examples::{exit_code, run_and_print, CommonArgs};

/// V/f control of both drives.
#[derive(Debug, Parser)]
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
}

struct Vf {
    settings: [VfSettings; 2],
    drives: Option<[VfDrive; 2]>,
    stats: RunStats,
}

impl Controller for Vf {
    fn init(&mut self, info: &PlantInfo) {
        let t = info.control_period_s;
        self.drives = Some([
            VfDrive::new(self.settings[0], &info.slewing, t),
            VfDrive::new(self.settings[1], &info.derricking, t),
        ]);
    }

    fn step(&mut self, s: &PlantState) -> DriveCommands {
        self.stats.update(s);
        let [slew, derrick] = self.drives.as_mut().expect("init ran");
        DriveCommands {
            slewing: slew.step(&s.slewing),
            derricking: derrick.step(&s.derricking),
        }
    }
}

fn main() -> std::process::ExitCode {
    exit_code(real_main())
}

fn real_main() -> anyhow::Result<()> {
    let a = Args::parse();
    let base = VfSettings {
        boost_v: a.boost,
        ..VfSettings::default()
    };
    let mut c = Vf {
        settings: [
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
        ],
        drives: None,
        stats: RunStats::default(),
    };
    run_and_print(&mut c, &a.common, |c| c.stats.json(""))?;
    Ok(())
}
