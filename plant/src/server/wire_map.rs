//! Conversions between the model and the wire contract: the only place where both meet.

use crate::model::params::{DriveParams, PlantParams};
use crate::model::{Fault, InverterStatus, VoltageCommand};
use crane_controller_sdk::wire::controller_to_plant::drive_flags;
use crane_controller_sdk::wire::plant_to_controller::{fault, status};
use crane_controller_sdk::wire::{self, CraneInfo, DriveCommand, DriveInfo, PlantInfo};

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
        Fault::LimitSwitch => fault::LIMIT_SWITCH,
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
        slewing_command_delay_periods: u32::from(s.inverter.one_period_delay),
        derricking_command_delay_periods: u32::from(d.inverter.one_period_delay),
    }
}
