//! Conversions between the model and the wire contract: the only place where both meet.

use super::requests::{CancelTarget, Request};
use super::sensors::EncoderHealth;
use crate::model::params::{DcLinkParams, DriveParams, InverterModel, PlantParams};
use crate::model::{
    CommandMode, DriveId, Fault, InverterStatus, Phasor, VoltageCommand, VoltageReference,
};
use crane_controller_sdk::wire::control::control_kind as kind;
use crane_controller_sdk::wire::controller_to_plant::{command_mode, drive_flags};
use crane_controller_sdk::wire::plant_info::inverter_model;
use crane_controller_sdk::wire::plant_to_controller::{fault, status};
use crane_controller_sdk::wire::ControlRequest;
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
        Fault::Overvoltage => fault::OVERVOLTAGE,
        Fault::Undervoltage => fault::UNDERVOLTAGE,
    }
}

/// A wire command mode this plant does not know.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("command mode {0} is not one of 0 (αβ hold), 1 (rotating phasor), 2 (duty cycles)")]
pub struct UnknownMode(pub u32);

/// A drive command decoded into the model's typed reference. `answered_start_s` is the
/// simulated time at the start of the period the command answers: the epoch of a rotating
/// phasor's angle. The values are checked by the inverter stage (non-finite, negative
/// amplitude, duty outside 0..1: rejected; oversized: clamped). An unknown mode is an error
/// unless the command disables the drive (a disabling command is taken whatever its voltage).
pub fn voltage_command(
    c: &DriveCommand,
    answered_start_s: f64,
) -> Result<VoltageCommand, UnknownMode> {
    let enable = c.flags & drive_flags::ENABLE != 0;
    let reference = match c.mode {
        command_mode::ALPHA_BETA_HOLD => VoltageReference::AlphaBetaHold([c.u_alpha_v, c.u_beta_v]),
        command_mode::ROTATING_PHASOR => VoltageReference::RotatingPhasor(Phasor {
            amplitude_v: c.phasor_amplitude_v,
            angle_rad: c.phasor_angle_rad,
            speed_rad_s: c.phasor_speed_rad_s,
            epoch_s: answered_start_s,
        }),
        command_mode::DUTY_CYCLES => VoltageReference::DutyCycles([c.duty_a, c.duty_b, c.duty_c]),
        other if enable => return Err(UnknownMode(other)),
        _ => VoltageReference::default(),
    };
    Ok(VoltageCommand {
        reference,
        enable,
        fault_reset: c.flags & drive_flags::FAULT_RESET != 0,
    })
}

/// Wire code of a command mode.
pub fn command_mode_code(m: CommandMode) -> u32 {
    match m {
        CommandMode::AlphaBetaHold => command_mode::ALPHA_BETA_HOLD,
        CommandMode::RotatingPhasor => command_mode::ROTATING_PHASOR,
        CommandMode::DutyCycles => command_mode::DUTY_CYCLES,
    }
}

fn drive_info(
    d: &DriveParams,
    link: &DcLinkParams,
    grid_direction: f64,
    reduced_inertia: f64,
    reduced_resistance: f64,
) -> DriveInfo {
    let m = &d.motor;
    DriveInfo {
        pole_pairs: m.pole_pairs,
        encoder_counts_per_rev: d.encoder_counts_per_rev,
        inverter_model: match d.inverter.model {
            InverterModel::Average => inverter_model::AVERAGE,
            InverterModel::Switching => inverter_model::SWITCHING,
        },
        dc_link_shared: u32::from(link.shared),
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
        rotor_inertia_kgm2: d.rotor_inertia_kgm2,
        grid_direction,
        // The average-value model has neither (0 = absent).
        carrier_frequency_hz: match d.inverter.model {
            InverterModel::Average => 0.0,
            InverterModel::Switching => d.inverter.carrier_frequency_hz,
        },
        dead_time_s: match d.inverter.model {
            InverterModel::Average => 0.0,
            InverterModel::Switching => d.inverter.dead_time_s,
        },
        // A shared link: the one link's capacitance (both inverters' together).
        dc_link_capacitance_f: link.capacitance_f * if link.shared { 2.0 } else { 1.0 },
        overvoltage_trip_v: link.overvoltage_trip_v,
        undervoltage_trip_v: link.undervoltage_trip_v,
        chopper_on_v: if link.chopper_enabled {
            link.chopper_on_v
        } else {
            0.0
        },
        chopper_off_v: if link.chopper_enabled {
            link.chopper_off_v
        } else {
            0.0
        },
        chopper_resistance_ohm: if link.chopper_enabled {
            link.chopper_resistance_ohm
        } else {
            0.0
        },
        brake_engage_delay_s: d.brake_engage_delay_s,
        brake_release_delay_s: d.brake_release_delay_s,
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
            &p.dc_link,
            p.grid.slewing_direction,
            slew_inertia,
            p.resistance.slewing_torque_nm / (s.gear_ratio * s.gear_efficiency),
        ),
        derricking: drive_info(
            d,
            &p.dc_link,
            p.grid.derricking_direction,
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
        grid_line_voltage_v: p.grid.line_voltage_v,
        grid_frequency_hz: p.grid.frequency_hz,
    }
}

/// A decoded request as the wire (and the record) carries it, due now. The inverse of
/// [`Request::decode`].
pub fn request_to_wire(r: &Request) -> ControlRequest {
    let drive_id = |d: DriveId| d.index() as u32;
    let (k, drive, v) = match *r {
        Request::Pause => (kind::PAUSE, 0, [0.0; 3]),
        Request::Resume => (kind::RESUME, 0, [0.0; 3]),
        Request::Reset => (kind::RESET, 0, [0.0; 3]),
        Request::LoadMass(kg) => (kind::LOAD_MASS, 0, [kg, 0.0, 0.0]),
        Request::Wind(w) => (
            kind::WIND,
            0,
            [
                w.slewing_torque_nm,
                w.load_radial_force_n,
                w.load_tangential_force_n,
            ],
        ),
        Request::PhaseLoss(d, open) => (
            kind::PHASE_LOSS,
            drive_id(d),
            [f64::from(u8::from(open)), 0.0, 0.0],
        ),
        Request::DcLink(d, volts) => (kind::DC_LINK, drive_id(d), [volts, 0.0, 0.0]),
        Request::Encoder(d, health) => {
            let v = match health {
                EncoderHealth::Ok => [0.0, 0.0, 0.0],
                EncoderHealth::Frozen => [1.0, 0.0, 0.0],
                EncoderHealth::Noisy(sigma) => [2.0, sigma, 0.0],
            };
            (kind::ENCODER, drive_id(d), v)
        }
        Request::CurrentOffset(d, [a, b]) => (kind::CURRENT_OFFSET, drive_id(d), [a, b, 0.0]),
        Request::ClearFaults => (kind::CLEAR_FAULTS, 0, [0.0; 3]),
        Request::Cancel(target) => {
            let id = match target {
                CancelTarget::All => 0,
                CancelTarget::Id(id) => id,
            };
            (kind::CANCEL, 0, [f64::from(id), 0.0, 0.0])
        }
    };
    ControlRequest {
        kind: k,
        drive,
        at_sim_time_s: -1.0,
        value1: v[0],
        value2: v[1],
        value3: v[2],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Disturbance;

    #[test]
    fn every_request_survives_the_wire_and_the_record() {
        let all = [
            Request::Pause,
            Request::Resume,
            Request::Reset,
            Request::LoadMass(7000.0),
            Request::Wind(Disturbance {
                slewing_torque_nm: 1e4,
                load_radial_force_n: -200.0,
                load_tangential_force_n: 50.0,
            }),
            Request::PhaseLoss(DriveId::Derricking, true),
            Request::PhaseLoss(DriveId::Slewing, false),
            Request::DcLink(DriveId::Slewing, 400.0),
            Request::Encoder(DriveId::Derricking, EncoderHealth::Frozen),
            Request::Encoder(DriveId::Slewing, EncoderHealth::Noisy(0.01)),
            Request::Encoder(DriveId::Slewing, EncoderHealth::Ok),
            Request::CurrentOffset(DriveId::Derricking, [0.5, -0.25]),
            Request::ClearFaults,
            Request::Cancel(CancelTarget::All),
            Request::Cancel(CancelTarget::Id(17)),
        ];
        for r in all {
            assert_eq!(Request::decode(&request_to_wire(&r)), Ok(r), "{r:?}");
        }
    }
}
