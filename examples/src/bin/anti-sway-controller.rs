//! Positioning with little load sway: the trolley travels to a target outreach and the crane
//! slews to a target angle on trapezoidal velocity profiles passed through an input shaper
//! (ZVD by default) tuned to the pendulum period 2π√(H/g), with acceleration feed-forward on
//! top of the vector-controlled speed loops and a position trim at the end.

use clap::Parser;
use crane_controller_sdk::prelude::*;
use crane_examples::foc::{FocDrive, FocSettings};
use crane_examples::motion::{Shaper, ShaperKind, Trapezoid};
use crane_examples::stats::RunStats;
use crane_examples::{exit_code, run_and_report, CommonArgs};
use std::f64::consts::TAU;

/// Anti-sway positioning of trolley and slewing.
#[derive(Debug, Parser)]
// These doc comments are the `--help` text, which clap prints verbatim: units stay `[s]` (an
// escaped `\[s\]` would show its backslashes there), so rustdoc's link check is off here.
#[allow(rustdoc::broken_intra_doc_links)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Trolley travel [m] (positive: outward).
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    travel: f64,
    /// Slewing angle [rad].
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    slew: f64,
    /// Trolley speed limit [m/s].
    #[arg(long, default_value_t = 0.6)]
    trolley_speed: f64,
    /// Trolley acceleration [m/s²].
    #[arg(long, default_value_t = 0.25)]
    trolley_acceleration: f64,
    /// Slewing speed limit [rad/s].
    #[arg(long, default_value_t = 0.05)]
    slew_speed: f64,
    /// Slewing acceleration [rad/s²].
    #[arg(long, default_value_t = 0.01)]
    slew_acceleration: f64,
    /// Input shaper on both motion profiles.
    #[arg(long, value_enum, default_value_t = ShaperKind::Zvd)]
    shaper: ShaperKind,
    /// Delay before the moves start [s] (the drives magnetise first).
    #[arg(long, default_value_t = 0.5)]
    start: f64,
}

/// One axis: a shaped profile in load units, converted to motor speed.
struct Axis {
    profile: Trapezoid,
    shaper: Shaper,
    /// Motor radians per load unit (m or rad).
    ratio: f64,
    inertia: f64,
    resistance: f64,
    target: f64,
    origin_angle: Option<f64>,
    start: f64,
}

impl Axis {
    fn end(&self) -> f64 {
        self.start + self.profile.duration() + self.shaper.delay()
    }

    /// (speed reference [rad/s], torque feed-forward [N·m]) at `t`, and the position [load units].
    fn reference(&mut self, t: f64, encoder_angle: f64, dt: f64) -> (f64, f64, f64) {
        let origin = *self.origin_angle.get_or_insert(encoder_angle);
        let position = (encoder_angle - origin) / self.ratio;
        let v = |t: f64| {
            self.shaper
                .apply(t - self.start, |s| self.profile.velocity(s))
        };
        let (v0, v1) = (v(t), v(t + dt));
        let mut w = v0 * self.ratio;
        let acc = (v1 - v0) / dt * self.ratio;
        let mut ff = self.inertia * acc + self.resistance * v0.signum() * (v0 != 0.0) as u8 as f64;
        if t > self.end() {
            // Position trim: 0.5 1/s in load units, limited to 2 % of the speed scale.
            let trim = (0.5 * (self.target - position) * self.ratio).clamp(-2.0, 2.0);
            w += trim;
            ff = 0.0;
        }
        (w, ff, position)
    }
}

struct AntiSway {
    args: Args,
    axes: Option<[Axis; 2]>,
    drives: Option<[FocDrive; 2]>,
    stats: RunStats,
    residual_sway: f64,
    end: f64,
    period: f64,
}

impl Controller for AntiSway {
    fn init(&mut self, info: &PlantInfo) {
        let a = &self.args;
        let g = info.crane.gravity_m_per_s2;
        let period = TAU * (info.crane.suspension_length_m / g).sqrt();
        let shaper = Shaper::new(a.shaper, period);
        let s = &info.slewing;
        let d = &info.derricking;
        let slew = Axis {
            profile: Trapezoid::new(a.slew, a.slew_speed, a.slew_acceleration),
            shaper: shaper.clone(),
            ratio: s.gear_ratio,
            inertia: s.reduced_inertia_kgm2 / s.gear_efficiency,
            resistance: s.reduced_resistance_nm,
            target: a.slew,
            origin_angle: None,
            start: a.start,
        };
        let trolley = Axis {
            profile: Trapezoid::new(a.travel, a.trolley_speed, a.trolley_acceleration),
            shaper,
            ratio: d.gear_ratio / info.crane.drum_radius_m,
            inertia: d.reduced_inertia_kgm2 / d.gear_efficiency,
            resistance: d.reduced_resistance_nm,
            target: a.travel,
            origin_angle: None,
            start: a.start,
        };
        self.end = slew.end().max(trolley.end());
        self.period = info.control_period_s;
        let base = FocSettings {
            speed_ramp_rad_s2: f64::INFINITY,
            ..FocSettings::default()
        };
        let t = info.control_period_s;
        self.drives = Some([
            FocDrive::new(
                FocSettings {
                    speed_bandwidth_rad_s: 3.0,
                    ..base
                },
                s,
                t,
            ),
            FocDrive::new(
                FocSettings {
                    speed_bandwidth_rad_s: 15.0,
                    ..base
                },
                d,
                t,
            ),
        ]);
        self.axes = Some([slew, trolley]);
    }

    fn step(&mut self, st: &PlantState) -> DriveCommands {
        self.stats.update(st);
        if st.sim_time_s > self.end {
            self.residual_sway = self.residual_sway.max(st.crane.sway_total_rad);
        }
        let dt = self.period;
        let axes = self.axes.as_mut().expect("init ran");
        let drives = self.drives.as_mut().expect("init ran");
        let mut cmd = [DriveCommand::default(); 2];
        for (k, d) in [&st.slewing, &st.derricking].into_iter().enumerate() {
            let (w, ff, _) = axes[k].reference(st.sim_time_s, d.encoder_angle_rad, dt);
            cmd[k] = drives[k].step_with_feedforward(d, w, ff);
        }
        DriveCommands {
            slewing: cmd[0],
            derricking: cmd[1],
        }
    }
}

fn main() -> std::process::ExitCode {
    exit_code(real_main())
}

fn real_main() -> anyhow::Result<()> {
    let args = Args::parse();
    let mut common = args.common.clone();
    let json = std::mem::take(&mut common.json);
    let mut c = AntiSway {
        args,
        axes: None,
        drives: None,
        stats: RunStats::default(),
        residual_sway: 0.0,
        end: 0.0,
        period: 1e-4,
    };
    run_and_report(&mut c, &common)?;
    let axes = c.axes.as_ref().expect("ran");
    let slew_err = c.stats.last.crane.phi_rad - axes[0].target;
    let extra = format!(
        "\"move_end_s\":{},\"residual_sway_rad\":{},\"slew_error_rad\":{},\"shaper\":\"{:?}\"",
        c.end, c.residual_sway, slew_err, c.args.shaper
    );
    if json {
        println!("{}", c.stats.json(&extra));
    } else {
        eprintln!(
            "moves ended at {:.2} s; residual sway {:.4} rad",
            c.end, c.residual_sway
        );
    }
    Ok(())
}
