//! Indirect rotor-flux-oriented vector control of one drive, from what a real drive measures
//! (phase currents, encoder) and the motor parameters of the plant information.
//!
//! - Flux angle θ = p·θ_m + ∫ω_slip, ω_slip = (L12·R2/L2)·i_q / ψ̂_r, with the rotor flux ψ̂_r
//!   from the current model dψ̂_r/dt = (R2/L2)(L12·i_d − ψ̂_r).
//! - Current loops in d, q: PI tuned by pole-zero cancellation of the stator transient
//!   (σL1, R_eq), with decoupling feed-forward (−ω_e σL1 i_q, ω_e σL1 i_d + ω_e k_r ψ̂_r) and a
//!   circular voltage limit, d axis first, of the DC-link voltage measured each period
//!   (u_dc/√3: a sagging link lowers it, a link charged by braking raises it); anti-windup in
//!   the PIs.
//! - Flux loop: PI on ψ̂_r → i_d reference. Speed loop: PI on the filtered encoder speed →
//!   torque → i_q reference within the current limit.

use crane_controller_sdk::blocks::pi::Pi;
use crane_controller_sdk::blocks::ramp::Ramp;
use crane_controller_sdk::blocks::svpwm::svpwm;
use crane_controller_sdk::blocks::transforms::{inverse_park, park};
use crane_controller_sdk::wire::{DriveCommand, DriveInfo, DriveState};

/// The largest voltage magnitude the inverter applies at the measured DC-link voltage `u_dc`
/// \[V\]: u_dc/√3 (the plant judges a command clamped against the same, taken at the start of
/// the period), less one part in 10⁹ so that a command on the limit circle is not judged
/// beyond it by rounding.
pub fn voltage_limit(u_dc: f64) -> f64 {
    u_dc.max(0.0) * (1.0 - 1e-9) / 3f64.sqrt()
}

/// Settings of one vector-controlled drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FocSettings {
    /// Rotor flux reference \[Wb\].
    pub flux_wb: f64,
    /// Stator current limit (peak) \[A\].
    pub current_limit_a: f64,
    /// Torque limit [N·m].
    pub torque_limit_nm: f64,
    /// Current-loop bandwidth [rad/s].
    pub current_bandwidth_rad_s: f64,
    /// Speed-loop bandwidth [rad/s].
    pub speed_bandwidth_rad_s: f64,
    /// Speed reference ramp [rad/s per s] (f64::INFINITY: steps).
    pub speed_ramp_rad_s2: f64,
    /// Time constant of the encoder speed filter \[s\].
    pub speed_filter_s: f64,
    /// Magnetising time before speed control starts \[s\].
    pub magnetise_s: f64,
    /// What the controller sends: the αβ voltage, or the duty cycles of the SDK's SVPWM.
    pub modulation: FocModulation,
}

/// The command a vector controller sends for its αβ voltage reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum FocModulation {
    /// The αβ vector, held by the inverter (`command_mode::ALPHA_BETA_HOLD`).
    #[default]
    AlphaBeta,
    /// Three leg duty cycles from `blocks::svpwm` at the measured DC-link voltage
    /// (`command_mode::DUTY_CYCLES`): what drive firmware hands its PWM unit, and what a
    /// switching inverter model (`[*-drive.inverter] model = "switching"`) switches.
    DutyCycles,
}

impl Default for FocSettings {
    fn default() -> Self {
        Self {
            flux_wb: 0.85,
            current_limit_a: 45.0,
            torque_limit_nm: 100.0,
            current_bandwidth_rad_s: 2000.0,
            speed_bandwidth_rad_s: 15.0,
            speed_ramp_rad_s2: 30.0,
            speed_filter_s: 2e-3,
            magnetise_s: 0.25,
            modulation: FocModulation::AlphaBeta,
        }
    }
}

/// One drive under indirect field-oriented control.
#[derive(Debug, Clone)]
pub struct FocDrive {
    s: FocSettings,
    p: f64,
    r2: f64,
    l2: f64,
    l12: f64,
    sigma_l1: f64,
    period_s: f64,
    id_pi: Pi,
    iq_pi: Pi,
    flux_pi: Pi,
    speed_pi: Pi,
    speed_ref: Ramp,
    flux_est: f64,
    slip_angle: f64,
    speed_filtered: f64,
    time_s: f64,
    /// Torque reference of the last step [N·m].
    pub torque_ref_nm: f64,
}

impl FocDrive {
    /// A vector-controlled drive for the plant's drive `info`, control period `period_s`.
    pub fn new(s: FocSettings, info: &DriveInfo, period_s: f64) -> Self {
        let l12 = info.mutual_inductance_h;
        let l1 = info.stator_leakage_inductance_h + l12;
        let l2 = info.rotor_leakage_inductance_h + l12;
        let sigma_l1 = l1 - l12 * l12 / l2;
        let (r1, r2) = (info.stator_resistance_ohm, info.rotor_resistance_ohm);
        let r_eq = r1 + r2 * (l12 / l2).powi(2);
        let wc = s.current_bandwidth_rad_s;
        let ulim = info.voltage_limit_v;
        let tau_r = l2 / r2;
        let id_max = s.current_limit_a;
        // Flux loop: a few times slower than the rotor time constant's pole.
        let flux_kp = 2.0 / l12;
        let flux_ki = flux_kp / tau_r;
        // Speed loop on the rigid-body inertia reduced to the motor shaft.
        let j = info.reduced_inertia_kgm2;
        let ws = s.speed_bandwidth_rad_s;
        Self {
            s,
            p: f64::from(info.pole_pairs),
            r2,
            l2,
            l12,
            sigma_l1,
            period_s,
            id_pi: Pi::new(wc * sigma_l1, wc * r_eq, ulim),
            iq_pi: Pi::new(wc * sigma_l1, wc * r_eq, ulim),
            flux_pi: Pi::new(flux_kp, flux_ki, id_max),
            speed_pi: Pi::new(j * ws, j * ws * ws / 4.0, s.torque_limit_nm),
            speed_ref: Ramp::new(s.speed_ramp_rad_s2, 0.0),
            flux_est: 0.0,
            slip_angle: 0.0,
            speed_filtered: 0.0,
            time_s: 0.0,
            torque_ref_nm: 0.0,
        }
    }

    /// The rotor flux estimate \[Wb\].
    pub fn flux_estimate(&self) -> f64 {
        self.flux_est
    }

    /// The filtered measured speed [rad/s].
    pub fn speed(&self) -> f64 {
        self.speed_filtered
    }

    /// Change the speed reference ramp [rad/s²] (f64::INFINITY: the reference steps).
    pub fn set_speed_ramp(&mut self, rate: f64) {
        self.speed_ref.rate = rate;
    }

    /// Whether the drive is still magnetising (no torque yet).
    pub fn magnetising(&self) -> bool {
        self.time_s < self.s.magnetise_s
    }

    /// The ramped speed reference [rad/s].
    pub fn speed_reference(&self) -> f64 {
        self.speed_ref.value()
    }

    /// The command of one control period toward `target_speed` [rad/s].
    pub fn step(&mut self, d: &DriveState, target_speed: f64) -> DriveCommand {
        self.step_with_feedforward(d, target_speed, 0.0)
    }

    /// As [`FocDrive::step`], with a torque feed-forward [N·m] added to the speed loop's output
    /// (e.g. J·dω_ref/dt of a motion profile).
    pub fn step_with_feedforward(
        &mut self,
        d: &DriveState,
        target_speed: f64,
        torque_ff: f64,
    ) -> DriveCommand {
        let dt = self.period_s;
        self.time_s += dt;
        let a = dt / (self.s.speed_filter_s + dt);
        self.speed_filtered += a * (d.encoder_speed_rad_s - self.speed_filtered);
        let theta = self.p * d.encoder_angle_rad + self.slip_angle;
        let [id, iq] = park([d.i_alpha_a, d.i_beta_a], theta);

        // Flux model and loop.
        self.flux_est += dt * self.r2 / self.l2 * (self.l12 * id - self.flux_est);
        let id_ref = self.flux_pi.step(
            self.s.flux_wb - self.flux_est,
            dt,
            self.s.flux_wb / self.l12,
        );

        // Speed loop (after magnetising) → torque → i_q within the current limit.
        let kt = 1.5 * self.p * self.l12 / self.l2 * self.flux_est.max(0.05 * self.s.flux_wb);
        let iq_max = (self.s.current_limit_a.powi(2) - id_ref.powi(2))
            .max(0.0)
            .sqrt();
        let torque_limit = self.s.torque_limit_nm.min(kt * iq_max);
        self.speed_pi.set_limits(-torque_limit, torque_limit);
        let torque = if self.time_s < self.s.magnetise_s {
            self.speed_ref.reset(self.speed_filtered);
            self.speed_pi.reset(0.0);
            0.0
        } else {
            let w_ref = self.speed_ref.step(target_speed, dt);
            self.speed_pi
                .step(w_ref - self.speed_filtered, dt, torque_ff)
        };
        self.torque_ref_nm = torque;
        let iq_ref = torque / kt;

        // Slip and synchronous frequency of the flux frame.
        let w_slip =
            self.l12 * self.r2 / self.l2 * iq_ref / self.flux_est.max(0.05 * self.s.flux_wb);
        let w_e = self.p * self.speed_filtered + w_slip;

        // Current loops with decoupling, circular voltage limit (d first).
        let ff_d = -w_e * self.sigma_l1 * iq;
        let ff_q = w_e * self.sigma_l1 * id + w_e * self.l12 / self.l2 * self.flux_est;
        let ulim = voltage_limit(d.dc_link_voltage_v);
        self.id_pi.set_limits(-ulim, ulim);
        let ud = self.id_pi.step(id_ref - id, dt, ff_d);
        let uq_max = (ulim * ulim - ud * ud).max(0.0).sqrt();
        self.iq_pi.set_limits(-uq_max, uq_max);
        let uq = self.iq_pi.step(iq_ref - iq, dt, ff_q);

        // Apply at the middle of the period: the voltage is held for one period while the
        // frame turns by ω_e·T.
        let u = inverse_park([ud, uq], theta + 0.5 * w_e * dt);
        self.slip_angle += w_slip * dt;
        match self.s.modulation {
            FocModulation::AlphaBeta => DriveCommand::enabled(u[0], u[1]),
            FocModulation::DutyCycles => {
                DriveCommand::duty_cycles(svpwm(u, d.dc_link_voltage_v).duty)
            }
        }
    }
}

/// Vector control of both drives: the controller of `foc-controller`, usable in-process too
/// (`crane_plant::closed_loop`).
#[derive(Debug, Clone)]
pub struct FocController {
    settings: [FocSettings; 2],
    targets: [f64; 2],
    step: Option<(f64, f64)>,
    drives: Option<[FocDrive; 2]>,
    /// Peaks and final figures of the run.
    pub stats: crate::stats::RunStats,
}

impl FocController {
    /// A controller with these settings and target speeds [rad/s] for the slewing and the
    /// derricking drive; `step` = (time \[s\], speed [rad/s]) steps the derricking target.
    pub fn new(settings: [FocSettings; 2], targets: [f64; 2], step: Option<(f64, f64)>) -> Self {
        Self {
            settings,
            targets,
            step,
            drives: None,
            stats: crate::stats::RunStats::default(),
        }
    }
}

impl crane_controller_sdk::Controller for FocController {
    fn init(&mut self, info: &crane_controller_sdk::wire::PlantInfo) {
        let t = info.control_period_s;
        self.drives = Some([
            FocDrive::new(self.settings[0], &info.slewing, t),
            FocDrive::new(self.settings[1], &info.derricking, t),
        ]);
    }

    fn step(
        &mut self,
        s: &crane_controller_sdk::wire::PlantState,
    ) -> crane_controller_sdk::controller::DriveCommands {
        self.stats.update(s);
        let [slew, derrick] = self.drives.as_mut().expect("init ran");
        let derrick_target = match self.step {
            Some((at, speed)) if s.sim_time_s >= at => {
                derrick.set_speed_ramp(f64::INFINITY);
                speed
            }
            _ => self.targets[1],
        };
        crane_controller_sdk::controller::DriveCommands {
            slewing: slew.step(&s.slewing, self.targets[0]),
            derricking: derrick.step(&s.derricking, derrick_target),
        }
    }
}
