//! Scalar V/f control of one drive: a frequency ramp, a voltage proportional to frequency with
//! low-speed boost, and slip compensation from the encoder speed. The voltage goes to the
//! plant either as an αβ vector held for the period or as a rotating phasor the inverter
//! keeps rotating (also through missed periods).

use crane_controller_sdk::blocks::pi::Pi;
use crane_controller_sdk::blocks::ramp::Ramp;
use crane_controller_sdk::wire::{DriveCommand, DriveInfo, DriveState};
use std::f64::consts::{PI, TAU};

/// How the V/f voltage is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum VfCommandMode {
    /// The αβ vector at the period start, held by the inverter (it stops rotating while
    /// answers are missing).
    #[default]
    AlphaBeta,
    /// Amplitude, angle at the period start and electrical speed: the inverter rotates it
    /// continuously and keeps rotating it while answers are missing.
    RotatingPhasor,
}

/// Settings of one V/f drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VfSettings {
    /// Target motor speed [rad/s] (mechanical; negative reverses).
    pub target_speed_rad_s: f64,
    /// Time of the frequency ramp from 0 to rated frequency \[s\].
    pub ramp_time_s: f64,
    /// Voltage amplitude at 0 Hz \[V\] (compensates the stator resistance drop).
    pub boost_v: f64,
    /// Rated phase voltage amplitude \[V\] at rated frequency.
    pub rated_voltage_v: f64,
    /// Rated frequency \[Hz\].
    pub rated_frequency_hz: f64,
    /// Largest slip compensation \[Hz\] (0 disables it).
    pub max_slip_hz: f64,
    /// How the voltage is sent.
    pub mode: VfCommandMode,
}

impl Default for VfSettings {
    fn default() -> Self {
        Self {
            target_speed_rad_s: 95.0,
            ramp_time_s: 3.0,
            boost_v: 25.0,
            rated_voltage_v: 380.0 * (2.0f64 / 3.0).sqrt(),
            rated_frequency_hz: 50.0,
            max_slip_hz: 5.0,
            mode: VfCommandMode::AlphaBeta,
        }
    }
}

/// One drive under V/f control.
#[derive(Debug, Clone)]
pub struct VfDrive {
    s: VfSettings,
    pole_pairs: f64,
    period_s: f64,
    frequency: Ramp,
    slip: Pi,
    angle: f64,
    /// Period index and frequency \[Hz\] of the last command.
    last: Option<(u64, f64)>,
}

impl VfDrive {
    /// A V/f drive for the plant's drive `info` with control period `period_s`.
    pub fn new(s: VfSettings, info: &DriveInfo, period_s: f64) -> Self {
        let rate = s.rated_frequency_hz / s.ramp_time_s.max(1e-3);
        // Slip compensation: a slow integrator on the speed error, limited to ±max slip.
        let slip = Pi::new(0.0, 0.5 * f64::from(info.pole_pairs) / TAU, s.max_slip_hz);
        Self {
            s,
            pole_pairs: f64::from(info.pole_pairs),
            period_s,
            frequency: Ramp::new(rate, 0.0),
            slip,
            angle: 0.0,
            last: None,
        }
    }

    /// The frequency the ramp is at \[Hz\] (without slip compensation).
    pub fn ramp_frequency(&self) -> f64 {
        self.frequency.value()
    }

    /// The command answering control period `period` (its state `d`). Periods without a call
    /// (states the controller never saw) advance the ramp and the angle as the inverter did:
    /// by the elapsed time at the last frequency.
    pub fn step(&mut self, d: &DriveState, period: u64) -> DriveCommand {
        let elapsed = match self.last {
            Some((p, f_last)) if period > p + 1 => {
                let skipped = (period - p - 1) as f64;
                self.angle = (self.angle + 2.0 * PI * f_last * (self.period_s * skipped)) % TAU;
                period - p
            }
            Some(_) | None => 1,
        };
        let dt = self.period_s * elapsed as f64;
        let target_f = self.pole_pairs * self.s.target_speed_rad_s / TAU;
        let f_ramp = self.frequency.step(target_f, dt);
        // Compensate slip once the ramp has arrived (a ramp-following trim would fight the
        // acceleration torque).
        let trim = if (f_ramp - target_f).abs() < 1e-9 && self.s.max_slip_hz > 0.0 {
            let err = self.s.target_speed_rad_s - d.encoder_speed_rad_s;
            self.slip.step(err, dt, 0.0)
        } else {
            self.slip.integral()
        };
        let f = f_ramp + trim * f_ramp.signum();
        let ratio = (f.abs() / self.s.rated_frequency_hz).min(1.0);
        let u = self.s.boost_v + (self.s.rated_voltage_v - self.s.boost_v) * ratio;
        let cmd = match self.s.mode {
            VfCommandMode::AlphaBeta => {
                DriveCommand::enabled(u * self.angle.cos(), u * self.angle.sin())
            }
            VfCommandMode::RotatingPhasor => DriveCommand::rotating_phasor(u, self.angle, TAU * f),
        };
        self.angle = (self.angle + 2.0 * PI * f * self.period_s) % TAU;
        self.last = Some((period, f));
        cmd
    }
}

/// V/f control of both drives: the controller of `vf-controller`, usable in-process too
/// (`crane_plant::closed_loop`).
#[derive(Debug, Clone)]
pub struct VfController {
    settings: [VfSettings; 2],
    drives: Option<[VfDrive; 2]>,
    /// Peaks and final figures of the run.
    pub stats: crate::stats::RunStats,
}

impl VfController {
    /// A controller with these settings for the slewing and the derricking drive.
    pub fn new(slewing: VfSettings, derricking: VfSettings) -> Self {
        Self {
            settings: [slewing, derricking],
            drives: None,
            stats: crate::stats::RunStats::default(),
        }
    }
}

impl crane_controller_sdk::Controller for VfController {
    fn init(&mut self, info: &crane_controller_sdk::wire::PlantInfo) {
        let t = info.control_period_s;
        self.drives = Some([
            VfDrive::new(self.settings[0], &info.slewing, t),
            VfDrive::new(self.settings[1], &info.derricking, t),
        ]);
    }

    fn step(
        &mut self,
        s: &crane_controller_sdk::wire::PlantState,
    ) -> crane_controller_sdk::controller::DriveCommands {
        self.stats.update(s);
        let [slew, derrick] = self.drives.as_mut().expect("init ran");
        crane_controller_sdk::controller::DriveCommands {
            slewing: slew.step(&s.slewing, s.period_index),
            derricking: derrick.step(&s.derricking, s.period_index),
        }
    }
}
