//! Conversions between the model and the wire contract: the only place where both meet.

use crate::model::params::{DriveParams, PlantParams};
use crate::model::sensors::{phase_currents, Encoder};
use crate::model::{DriveId, Fault, InverterStatus, Plant, VoltageCommand};
use crane_controller_sdk::wire::controller_to_plant::drive_flags;
use crane_controller_sdk::wire::plant_to_controller::{fault, status};
use crane_controller_sdk::wire::{
    self, CraneInfo, CraneState, DriveCommand, DriveInfo, DriveState, PlantInfo, PlantState,
    TimingCounters,
};

/// Wire status code of an inverter status.
pub fn status_code(s: InverterStatus) -> u32 {
    match s {
        InverterStatus::Off => status::OFF,
        InverterStatus::Running => status::RUNNING,
        InverterStatus::Tripped => status::TRIPPED,
    }
}

/// Wire fault code of a fault.
pub fn fault_code(f: Fault) -> u32 {
    match f {
        Fault::None => fault::NONE,
        Fault::Overcurrent => fault::OVERCURRENT,
        Fault::CommandTimeout => fault::COMMAND_TIMEOUT,
    }
}

/// A drive command as the model's inverter stage takes it.
pub fn voltage_command(c: &DriveCommand) -> VoltageCommand {
    VoltageCommand {
        voltage: [c.u_alpha_v, c.u_beta_v],
        enable: c.flags & drive_flags::ENABLE != 0,
        fault_reset: c.flags & drive_flags::FAULT_RESET != 0,
    }
}

/// The sensors of both drives (stateful: the encoder's speed window).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensors {
    encoders: [Encoder; 2],
}

impl Sensors {
    /// Sensors as configured in the drive parameters.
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
        }
    }

    /// Forget the encoders' history.
    pub fn reset(&mut self) {
        for e in &mut self.encoders {
            e.reset();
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
        let mut drive = |d: DriveId| {
            let o = plant.drive_outputs(d);
            let inv = plant.inverter(d);
            let (angle, speed) = self.encoders[d.index()].sample(o.rotor_angle_rad);
            let [ia, ib, ic] = phase_currents(o.stator_current);
            let p = match d {
                DriveId::Slewing => &plant.params().slewing_drive,
                DriveId::Derricking => &plant.params().derricking_drive,
            };
            DriveState {
                i_a_a: ia,
                i_b_a: ib,
                i_c_a: ic,
                i_alpha_a: o.stator_current[0],
                i_beta_a: o.stator_current[1],
                encoder_angle_rad: angle,
                encoder_speed_rad_s: speed,
                dc_link_voltage_v: p.inverter.dc_link_voltage_v,
                status: status_code(inv.status()),
                fault: fault_code(inv.fault()),
                command_flags: command_flags[d.index()],
                _reserved: 0,
                rotor_flux_alpha_wb: o.rotor_flux[0],
                rotor_flux_beta_wb: o.rotor_flux[1],
                torque_nm: o.torque_nm,
                u_alpha_v: o.voltage[0],
                u_beta_v: o.voltage[1],
                power_w: o.power_w,
                rotor_speed_rad_s: o.rotor_speed_rad_s,
                rotor_angle_rad: o.rotor_angle_rad,
            }
        };
        let slewing = drive(DriveId::Slewing);
        let derricking = drive(DriveId::Derricking);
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
        PlantState {
            protocol_version: wire::PROTOCOL_VERSION,
            clock_mode,
            period_index: plant.period_index(),
            step_index: plant.step_index(),
            sim_time_s: plant.time(),
            publish_monotonic_ns: 0,
            plant_flags: 0,
            _reserved: 0,
            slewing,
            derricking,
            crane,
            timing: *timing,
        }
    }
}

fn drive_info(d: &DriveParams, reduced_inertia: f64, reduced_resistance: f64) -> DriveInfo {
    let m = &d.motor;
    DriveInfo {
        pole_pairs: m.pole_pairs,
        encoder_counts_per_rev: d.encoder_counts_per_rev,
        stator_resistance_ohm: m.stator_resistance_ohm,
        rotor_resistance_ohm: m.rotor_resistance_ohm,
        stator_leakage_inductance_h: m.stator_leakage_inductance_h,
        rotor_leakage_inductance_h: m.rotor_leakage_inductance_h,
        mutual_inductance_h: m.mutual_inductance_h,
        gear_ratio: d.gear_ratio,
        gear_efficiency: d.gear_efficiency,
        reduced_inertia_kgm2: reduced_inertia,
        reduced_resistance_nm: reduced_resistance,
        brake_torque_nm: d.brake_torque_nm,
        dc_link_voltage_v: d.inverter.dc_link_voltage_v,
        voltage_limit_v: d.inverter.voltage_limit(),
        overcurrent_trip_a: d.inverter.overcurrent_trip_a,
        encoder_speed_window_s: d.encoder_speed_window_s,
    }
}

/// The plant information published at start.
pub fn plant_info(p: &PlantParams, clock_mode: u32, wait_mode: u32, timeout_s: f64) -> PlantInfo {
    let k = &p.crane;
    let (s, d) = (&p.slewing_drive, &p.derricking_drive);
    let x0 = k.initial_outreach_m;
    let slew_inertia = (k.slewing_drive_inertia_kgm2
        + k.slewing_part_inertia_kgm2
        + (k.trolley_mass_kg + k.load_mass_kg) * x0 * x0)
        / (s.gear_ratio * s.gear_ratio);
    let r = k.drum_radius_m;
    let derrick_inertia = (k.derricking_drive_inertia_kgm2
        + (k.trolley_mass_kg + k.load_mass_kg) * r * r)
        / (d.gear_ratio * d.gear_ratio);
    PlantInfo {
        protocol_version: wire::PROTOCOL_VERSION,
        clock_mode,
        steps_per_period: p.simulation.steps_per_period(),
        wait_mode,
        dt_s: p.simulation.dt_s,
        control_period_s: p.simulation.control_period_s,
        command_timeout_s: timeout_s,
        plant_pid: u64::from(std::process::id()),
        slewing: drive_info(
            s,
            slew_inertia,
            p.resistance.slewing_torque_nm / (s.gear_ratio * s.gear_efficiency),
        ),
        derricking: drive_info(
            d,
            derrick_inertia,
            p.resistance.trolley_force_n * r / (d.gear_ratio * d.gear_efficiency),
        ),
        crane: CraneInfo {
            load_mass_kg: k.load_mass_kg,
            trolley_mass_kg: k.trolley_mass_kg,
            slewing_drive_inertia_kgm2: k.slewing_drive_inertia_kgm2,
            slewing_part_inertia_kgm2: k.slewing_part_inertia_kgm2,
            derricking_drive_inertia_kgm2: k.derricking_drive_inertia_kgm2,
            slewing_stiffness_nm_per_rad: k.slewing_stiffness_nm_per_rad,
            slewing_damping_nms_per_rad: k.slewing_damping_nms_per_rad,
            rope_stiffness_n_per_m: k.rope_stiffness_n_per_m,
            rope_damping_ns_per_m: k.rope_damping_ns_per_m,
            drum_radius_m: r,
            suspension_length_m: k.suspension_length_m,
            gravity_m_per_s2: k.gravity_m_per_s2,
            slewing_resistance_nm: p.resistance.slewing_torque_nm,
            trolley_resistance_n: p.resistance.trolley_force_n,
            initial_outreach_m: x0,
        },
    }
}
