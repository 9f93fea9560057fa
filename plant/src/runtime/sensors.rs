//! What the controller sees: the drives' sensors (phase currents, quantised encoder) with their
//! injectable faults, and the assembly of the published state.

use super::wire_map::{command_mode_code, fault_code, status_code};
use crate::model::params::{DriveParams, PlantParams};
use crate::model::{phase_currents, Encoder};
use crate::model::{BrakeState, DriveId, Plant};
use crane_controller_sdk::blocks::transforms::clarke;
use crane_controller_sdk::wire::control::{crane_injected, injected};
use crane_controller_sdk::wire::plant_to_controller::brake_state;
use crane_controller_sdk::wire::{self, CraneState, DriveState, PlantState, TimingCounters};

/// Encoder health.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum EncoderHealth {
    /// Healthy.
    #[default]
    Ok,
    /// Frozen at its last reading (speed reads 0).
    Frozen,
    /// Gaussian angle noise of this standard deviation \[rad\].
    Noisy(f64),
}

/// Injected sensor faults of one drive.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorFaults {
    /// Encoder health.
    pub encoder: EncoderHealth,
    /// Offsets of the phase a and b current sensors \[A\] (phase c is computed as −a − b, as in
    /// a drive with two current sensors).
    pub current_offset: [f64; 2],
}

impl SensorFaults {
    /// The `wire::control::injected` bits of these faults.
    pub fn bits(&self) -> u32 {
        let mut bits = match self.encoder {
            EncoderHealth::Ok => 0,
            EncoderHealth::Frozen => injected::ENCODER_FROZEN,
            EncoderHealth::Noisy(_) => injected::ENCODER_NOISY,
        };
        if self.current_offset != [0.0, 0.0] {
            bits |= injected::CURRENT_OFFSET;
        }
        bits
    }
}

/// The sensors of both drives (stateful: encoder windows, frozen readings, noise generator).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensors {
    encoders: [Encoder; 2],
    /// Injected faults per drive.
    pub faults: [SensorFaults; 2],
    frozen: [(f64, f64); 2],
    rng: u64,
}

/// splitmix64: a small deterministic generator (reproducible noise for replays and tests).
fn next_u64(s: &mut u64) -> u64 {
    *s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *s;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal sample (Box–Muller).
fn gaussian(s: &mut u64) -> f64 {
    let u1 = ((next_u64(s) >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let u2 = (next_u64(s) >> 11) as f64 / (1u64 << 53) as f64;
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl Sensors {
    /// Healthy sensors as configured in the drive parameters.
    pub fn new(p: &PlantParams) -> Self {
        let enc = |d: &DriveParams| {
            let window = (d.encoder_speed_window_s / p.simulation.control_period_s).round();
            Encoder::new(
                d.encoder_counts_per_rev,
                window as usize,
                p.simulation.control_period_s,
            )
        };
        Self {
            encoders: [enc(&p.slewing_drive), enc(&p.derricking_drive)],
            faults: [SensorFaults::default(); 2],
            frozen: [(0.0, 0.0); 2],
            rng: 0x5EED_CAFE,
        }
    }

    /// The injected sensor-fault bits of both drives.
    pub fn fault_bits(&self) -> [u32; 2] {
        [self.faults[0].bits(), self.faults[1].bits()]
    }

    /// Set the encoder health of a drive.
    pub fn set_encoder(&mut self, d: DriveId, health: EncoderHealth) {
        self.faults[d.index()].encoder = health;
    }

    /// Set the current-sensor offsets of a drive (phases a and b) \[A\].
    pub fn set_current_offset(&mut self, d: DriveId, amps: [f64; 2]) {
        self.faults[d.index()].current_offset = amps;
    }

    /// Every sensor healthy again (the readings' history is kept).
    pub fn clear_faults(&mut self) {
        self.faults = [SensorFaults::default(); 2];
    }

    /// Healthy again, history forgotten (plant reset).
    pub fn reset(&mut self) {
        for e in &mut self.encoders {
            e.reset();
        }
        self.faults = [SensorFaults::default(); 2];
    }

    fn injected_bits(&self, plant: &Plant, d: DriveId) -> u32 {
        let k = d.index();
        let f = &self.faults[k];
        let inv = plant.inverter(d);
        let mut bits = 0;
        if inv.phase_a_open() {
            bits |= injected::PHASE_LOSS;
        }
        if plant.dc_link_sag_injected(d) {
            bits |= injected::DC_LINK_SAG;
        }
        bits |= f.bits();
        bits
    }

    fn drive(&mut self, plant: &Plant, d: DriveId, command_flags: u32) -> DriveState {
        let k = d.index();
        let o = plant.drive_outputs(d);
        let inv = plant.inverter(d);
        let f = self.faults[k];
        let measured_angle = match f.encoder {
            EncoderHealth::Noisy(sigma) => o.rotor_angle_rad + sigma * gaussian(&mut self.rng),
            EncoderHealth::Ok | EncoderHealth::Frozen => o.rotor_angle_rad,
        };
        let (angle, speed) = match f.encoder {
            EncoderHealth::Frozen => (self.frozen[k].0, 0.0),
            EncoderHealth::Ok | EncoderHealth::Noisy(_) => {
                let r = self.encoders[k].sample(measured_angle);
                self.frozen[k] = r;
                r
            }
        };
        let (ia, ib, ic, i_alpha, i_beta) = if f.current_offset == [0.0, 0.0] {
            let [a, b, c] = phase_currents(o.stator_current);
            (a, b, c, o.stator_current[0], o.stator_current[1])
        } else {
            let [a, b, _] = phase_currents(o.stator_current);
            let (a, b) = (a + f.current_offset[0], b + f.current_offset[1]);
            let c = -a - b;
            let [al, be] = clarke(a, b, c);
            (a, b, c, al, be)
        };
        DriveState {
            i_a_a: ia,
            i_b_a: ib,
            i_c_a: ic,
            i_alpha_a: i_alpha,
            i_beta_a: i_beta,
            encoder_angle_rad: angle,
            encoder_speed_rad_s: speed,
            // The inverter measures its link at the sampling instant (no sensor error modelled).
            dc_link_voltage_v: plant.dc_link_voltage(d),
            // The last update instant (carrier valley, or peak with double update) for the
            // switching inverter, where it samples; else now.
            current_sample_time_s: plant.current_sample_time(d),
            chopper_duty: plant.chopper_duty(d),
            status: status_code(inv.status()),
            fault: fault_code(inv.fault()),
            command_flags,
            injected_faults: self.injected_bits(plant, d),
            brake_state: match plant.brake_state(d) {
                BrakeState::Engaged => brake_state::ENGAGED,
                BrakeState::Releasing => brake_state::RELEASING,
                BrakeState::Released => brake_state::RELEASED,
                BrakeState::Engaging => brake_state::ENGAGING,
            },
            command_mode: command_mode_code(inv.command_mode()),
            rotor_flux_alpha_wb: o.rotor_flux[0],
            rotor_flux_beta_wb: o.rotor_flux[1],
            torque_nm: o.torque_nm,
            u_alpha_v: o.voltage[0],
            u_beta_v: o.voltage[1],
            power_w: o.power_w,
            rotor_speed_rad_s: o.rotor_speed_rad_s,
            rotor_angle_rad: o.rotor_angle_rad,
            dc_link_true_voltage_v: plant.dc_link_voltage(d),
            rectifier_current_a: plant.rectifier_mean_current(d),
        }
    }

    /// Sample both drives once per control period and build the published state.
    pub fn state(
        &mut self,
        plant: &Plant,
        clock_mode: u32,
        command_flags: [u32; 2],
        timing: &TimingCounters,
    ) -> PlantState {
        let slewing = self.drive(plant, DriveId::Slewing, command_flags[0]);
        let derricking = self.drive(plant, DriveId::Derricking, command_flags[1]);
        let c = plant.crane_outputs();
        let crane = CraneState {
            alpha_rad: c.q[0],
            phi_rad: c.q[1],
            psi_rad: c.q[2],
            x_m: c.q[3],
            z_m: c.q[4],
            beta_rad: c.q[5],
            alpha_rate_rad_s: c.v[0],
            phi_rate_rad_s: c.v[1],
            psi_rate_rad_s: c.v[2],
            x_rate_m_s: c.v[3],
            z_rate_m_s: c.v[4],
            beta_rate_rad_s: c.v[5],
            sway_along_rad: c.sway_along_rad,
            sway_perpendicular_rad: c.sway_perpendicular_rad,
            sway_total_rad: c.sway_total_rad,
            rope_force_n: c.rope_force_n,
            tower_torque_nm: c.tower_torque_nm,
        };
        let mut crane_faults = 0;
        if plant.load_mass() != plant.nominal_load_mass() {
            crane_faults |= crane_injected::LOAD_MASS;
        }
        if plant.disturbance() != crate::model::Disturbance::default() {
            crane_faults |= crane_injected::WIND;
        }
        PlantState {
            protocol_version: wire::PROTOCOL_VERSION,
            clock_mode,
            period_index: plant.period_index(),
            step_index: plant.step_index(),
            sim_time_s: plant.time(),
            publish_monotonic_ns: 0,
            plant_flags: 0,
            crane_faults,
            slewing,
            derricking,
            crane,
            timing: *timing,
        }
    }
}
