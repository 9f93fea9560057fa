//! The wire contract as data: the byte layout of every payload struct (from `offset_of!`,
//! `size_of`, `align_of` and the iceoryx2 type names) and every constant table. This is the one
//! machine-readable description of the contract: `docs/protocol.md` is checked against it
//! (`controller-sdk/tests/protocol_doc.rs`), `crane-plant wire-schema --json` prints it, and
//! the Python package's structures (`python/crane_hil/_wire.py`) are generated from that dump.

use super::control::{control_kind, control_status, crane_injected, drive_id, injected};
use super::controller_to_plant::{command_mode, drive_flags};
use super::location;
use super::plant_info::inverter_model;
use super::plant_to_controller::{brake_state, command_flags, fault, plant_flags, status};
use super::{
    clock_mode, qos, service_name, wait_mode, ControlRequest, ControlResponse, ControllerCommand,
    CraneInfo, CraneState, DriveCommand, DriveInfo, DriveState, PlantInfo, PlantState,
    TimingCounters,
};
use crate::wire;
use core::mem::{align_of, offset_of, size_of};
use iceoryx2::prelude::ZeroCopySend;
use iceoryx2::service::static_config::message_type_details::{TypeDetail, TypeVariant};

/// One field of a payload struct.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldLayout {
    /// Field name (units in the name).
    pub name: &'static str,
    /// Rust type: `f64`, `u64`, `u32` or the name of a nested payload struct.
    pub ty: &'static str,
    /// Byte offset in the struct.
    pub offset: usize,
    /// Size in bytes.
    pub size: usize,
}

/// One payload struct.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StructLayout {
    /// Rust struct name.
    pub name: &'static str,
    /// iceoryx2 type name (`#[type_name]`).
    pub type_name: String,
    /// `size_of` \[bytes\].
    pub size: usize,
    /// `align_of` \[bytes\].
    pub align: usize,
    /// Every field, in declaration order.
    pub fields: Vec<FieldLayout>,
}

/// The iceoryx2 type name of a payload, as iceoryx2 itself reads it.
fn type_name_of<T: ZeroCopySend>() -> String {
    TypeDetail::new::<T>(TypeVariant::FixedSize)
        .type_name()
        .to_string()
}

/// The layout of `$s`. The field list is written out, but it cannot be incomplete or name a
/// wrong type: the exhaustive destructuring (no `..`) fails to compile when a field is missing
/// or unknown, and each field is bound to the listed type.
macro_rules! layout {
    ($s:ident { $($f:ident : $t:ident),* $(,)? }) => {{
        #[allow(dead_code)]
        fn exhaustive(v: $s) {
            let $s { $($f),* } = v;
            $(let _: $t = $f;)*
        }
        StructLayout {
            name: stringify!($s),
            type_name: type_name_of::<$s>(),
            size: size_of::<$s>(),
            align: align_of::<$s>(),
            fields: vec![$(FieldLayout {
                name: stringify!($f),
                ty: stringify!($t),
                offset: offset_of!($s, $f),
                size: size_of::<$t>(),
            }),*],
        }
    }};
}

/// Every payload struct: the top-level payloads first, each followed by the structs nested in
/// it (a nested struct comes after the one that contains it).
pub fn layouts() -> Vec<StructLayout> {
    vec![
        layout!(PlantState {
            protocol_version: u32,
            clock_mode: u32,
            period_index: u64,
            step_index: u64,
            sim_time_s: f64,
            publish_monotonic_ns: u64,
            plant_flags: u32,
            crane_faults: u32,
            slewing: DriveState,
            derricking: DriveState,
            crane: CraneState,
            timing: TimingCounters,
        }),
        layout!(DriveState {
            i_a_a: f64,
            i_b_a: f64,
            i_c_a: f64,
            i_alpha_a: f64,
            i_beta_a: f64,
            encoder_angle_rad: f64,
            encoder_speed_rad_s: f64,
            dc_link_voltage_v: f64,
            current_sample_time_s: f64,
            chopper_duty: f64,
            status: u32,
            fault: u32,
            command_flags: u32,
            injected_faults: u32,
            brake_state: u32,
            command_mode: u32,
            rotor_flux_alpha_wb: f64,
            rotor_flux_beta_wb: f64,
            torque_nm: f64,
            u_alpha_v: f64,
            u_beta_v: f64,
            power_w: f64,
            rotor_speed_rad_s: f64,
            rotor_angle_rad: f64,
            dc_link_true_voltage_v: f64,
            rectifier_current_a: f64,
        }),
        layout!(CraneState {
            alpha_rad: f64,
            phi_rad: f64,
            psi_rad: f64,
            x_m: f64,
            z_m: f64,
            beta_rad: f64,
            alpha_rate_rad_s: f64,
            phi_rate_rad_s: f64,
            psi_rate_rad_s: f64,
            x_rate_m_s: f64,
            z_rate_m_s: f64,
            beta_rate_rad_s: f64,
            sway_along_rad: f64,
            sway_perpendicular_rad: f64,
            sway_total_rad: f64,
            rope_force_n: f64,
            tower_torque_nm: f64,
        }),
        layout!(TimingCounters {
            commands_received: u64,
            commands_on_time: u64,
            late_commands: u64,
            stale_commands: u64,
            missing_commands: u64,
            rejected_commands: u64,
            clamped_commands: u64,
            deadline_overruns: u64,
            command_timeouts: u64,
            trace_rows_dropped: u64,
            last_wakeup_latency_ns: u64,
            max_wakeup_latency_ns: u64,
            overruns_woken_late: u64,
            overruns_work_too_long: u64,
            overruns_waited_for_command: u64,
            skipped_periods: u64,
        }),
        layout!(ControllerCommand {
            answers_period: u64,
            send_monotonic_ns: u64,
            slewing: DriveCommand,
            derricking: DriveCommand,
        }),
        layout!(DriveCommand {
            mode: u32,
            flags: u32,
            u_alpha_v: f64,
            u_beta_v: f64,
            phasor_amplitude_v: f64,
            phasor_angle_rad: f64,
            phasor_speed_rad_s: f64,
            duty_a: f64,
            duty_b: f64,
            duty_c: f64,
        }),
        layout!(PlantInfo {
            protocol_version: u32,
            clock_mode: u32,
            steps_per_period: u32,
            wait_mode: u32,
            dt_s: f64,
            control_period_s: f64,
            command_timeout_s: f64,
            plant_pid: u64,
            slewing: DriveInfo,
            derricking: DriveInfo,
            crane: CraneInfo,
            slewing_command_delay_periods: u32,
            derricking_command_delay_periods: u32,
            grid_line_voltage_v: f64,
            grid_frequency_hz: f64,
        }),
        layout!(DriveInfo {
            pole_pairs: u32,
            encoder_counts_per_rev: u32,
            inverter_model: u32,
            dc_link_shared: u32,
            stator_resistance_ohm: f64,
            rotor_resistance_ohm: f64,
            stator_leakage_inductance_h: f64,
            rotor_leakage_inductance_h: f64,
            mutual_inductance_h: f64,
            gear_ratio: f64,
            gear_efficiency: f64,
            reduced_inertia_kgm2: f64,
            reduced_resistance_nm: f64,
            brake_torque_nm: f64,
            dc_link_voltage_v: f64,
            voltage_limit_v: f64,
            overcurrent_trip_a: f64,
            encoder_speed_window_s: f64,
            rotor_inertia_kgm2: f64,
            grid_direction: f64,
            carrier_frequency_hz: f64,
            dead_time_s: f64,
            dc_link_capacitance_f: f64,
            overvoltage_trip_v: f64,
            undervoltage_trip_v: f64,
            chopper_on_v: f64,
            chopper_off_v: f64,
            chopper_resistance_ohm: f64,
            brake_engage_delay_s: f64,
            brake_release_delay_s: f64,
        }),
        layout!(CraneInfo {
            load_mass_kg: f64,
            trolley_mass_kg: f64,
            slewing_drive_inertia_kgm2: f64,
            slewing_part_inertia_kgm2: f64,
            derricking_drive_inertia_kgm2: f64,
            slewing_stiffness_nm_per_rad: f64,
            slewing_damping_nms_per_rad: f64,
            rope_stiffness_n_per_m: f64,
            rope_damping_ns_per_m: f64,
            drum_radius_m: f64,
            suspension_length_m: f64,
            gravity_m_per_s2: f64,
            slewing_resistance_nm: f64,
            trolley_resistance_n: f64,
            initial_outreach_m: f64,
        }),
        layout!(ControlRequest {
            kind: u32,
            drive: u32,
            at_sim_time_s: f64,
            value1: f64,
            value2: f64,
            value3: f64,
        }),
        layout!(ControlResponse {
            status: u32,
            request_id: u32,
            sim_time_s: f64,
            period_index: u64,
        }),
    ]
}

/// A constant's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConstValue {
    /// An integer (codes, bits, counts).
    Int(u64),
    /// A string (names, paths, environment variables).
    Str(&'static str),
}

impl From<u32> for ConstValue {
    fn from(v: u32) -> Self {
        Self::Int(u64::from(v))
    }
}

impl From<usize> for ConstValue {
    fn from(v: usize) -> Self {
        Self::Int(v as u64)
    }
}

impl From<&'static str> for ConstValue {
    fn from(v: &'static str) -> Self {
        Self::Str(v)
    }
}

/// What the constants of a group are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GroupKind {
    /// Exclusive codes of one field (a Python `IntEnum`).
    Enum,
    /// Bits of one field (a Python `IntFlag`).
    Flags,
    /// Independent values (numbers, names).
    Values,
}

impl GroupKind {
    /// `enum`, `flags` or `values`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Enum => "enum",
            Self::Flags => "flags",
            Self::Values => "values",
        }
    }
}

/// One constant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Constant {
    /// Name inside its module (`OFF`).
    pub name: &'static str,
    /// Its value.
    pub value: ConstValue,
}

/// The constants of one Rust module (`status`, `qos`, ...).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConstGroup {
    /// The module's name as the constants are written (`status` in `status::OFF`).
    pub module: &'static str,
    /// What the constants are.
    pub kind: GroupKind,
    /// The field(s) they are values of (`DriveState.status`), empty for plain values.
    pub used_in: &'static [&'static str],
    /// The constants, in declaration order.
    pub constants: Vec<Constant>,
}

impl ConstGroup {
    /// Every constant with its full path (`status::OFF`).
    pub fn paths(&self) -> impl Iterator<Item = (String, ConstValue)> + '_ {
        self.constants
            .iter()
            .map(|c| (format!("{}::{}", self.module, c.name), c.value))
    }
}

macro_rules! group {
    ($module:ident as $path:literal, $kind:ident, [$($used:literal),*], [$($c:ident),* $(,)?]) => {
        ConstGroup {
            module: $path,
            kind: GroupKind::$kind,
            used_in: &[$($used),*],
            constants: vec![$(Constant {
                name: stringify!($c),
                value: ConstValue::from($module::$c),
            }),*],
        }
    };
}

/// Every constant table of the contract.
pub fn constant_groups() -> Vec<ConstGroup> {
    vec![
        group!(wire as "wire", Values, [], [PROTOCOL_VERSION, DEFAULT_INSTANCE, ROOT_ENV]),
        group!(location as "location", Values, [], [
            RUNTIME_DIR_ENV, RUNTIME_SUBDIR, TMP_ROOT_PREFIX, MAX_SOCKET_PATH,
        ]),
        group!(service_name as "service_name", Values, [], [STATE, COMMAND, INFO, CONTROL]),
        group!(qos as "qos", Values, [], [
            STATE_MAX_PUBLISHERS, STATE_MAX_SUBSCRIBERS, STATE_HISTORY, STATE_BUFFER,
            COMMAND_MAX_PUBLISHERS, COMMAND_MAX_SUBSCRIBERS, COMMAND_BUFFER, COMMAND_HISTORY,
            INFO_MAX_PUBLISHERS, INFO_MAX_SUBSCRIBERS, INFO_HISTORY, INFO_BUFFER,
            CONTROL_MAX_SERVERS, CONTROL_MAX_CLIENTS, EVENT_MAX_NOTIFIERS, EVENT_MAX_LISTENERS,
        ]),
        group!(clock_mode as "clock_mode", Enum, ["PlantInfo.clock_mode", "PlantState.clock_mode"],
            [LOCKSTEP, REALTIME]),
        group!(wait_mode as "wait_mode", Enum, ["PlantInfo.wait_mode"], [SPIN, EVENT]),
        group!(status as "status", Enum, ["DriveState.status"], [OFF, RUNNING, TRIPPED]),
        group!(fault as "fault", Enum, ["DriveState.fault"],
            [NONE, OVERCURRENT, COMMAND_TIMEOUT, LIMIT_SWITCH, OVERVOLTAGE, UNDERVOLTAGE]),
        group!(brake_state as "brake_state", Enum, ["DriveState.brake_state"],
            [ENGAGED, RELEASING, RELEASED, ENGAGING]),
        group!(command_mode as "command_mode", Enum,
            ["DriveCommand.mode", "DriveState.command_mode"],
            [ALPHA_BETA_HOLD, ROTATING_PHASOR, DUTY_CYCLES]),
        group!(inverter_model as "inverter_model", Enum, ["DriveInfo.inverter_model"],
            [AVERAGE, SWITCHING]),
        group!(command_flags as "command_flags", Flags, ["DriveState.command_flags"],
            [CLAMPED, REJECTED]),
        group!(plant_flags as "plant_flags", Flags, ["PlantState.plant_flags"], [FINAL, PAUSED]),
        group!(drive_flags as "drive_flags", Flags, ["DriveCommand.flags"], [ENABLE, FAULT_RESET]),
        group!(control_kind as "control_kind", Enum, ["ControlRequest.kind"], [
            PAUSE, RESUME, RESET, LOAD_MASS, WIND, PHASE_LOSS, DC_LINK, ENCODER, CURRENT_OFFSET,
            CLEAR_FAULTS, CANCEL,
        ]),
        group!(drive_id as "drive_id", Enum, ["ControlRequest.drive"], [SLEWING, DERRICKING]),
        group!(control_status as "control_status", Enum, ["ControlResponse.status"], [
            ACCEPTED, UNKNOWN_KIND, BAD_DRIVE, BAD_VALUE, SCHEDULE_FULL, BEYOND_RUN, BUSY,
            UNKNOWN_ID,
        ]),
        group!(injected as "injected", Flags, ["DriveState.injected_faults"], [
            PHASE_LOSS, DC_LINK_SAG, ENCODER_FROZEN, ENCODER_NOISY, CURRENT_OFFSET,
        ]),
        group!(crane_injected as "crane_injected", Flags, ["PlantState.crane_faults"],
            [LOAD_MASS, WIND]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_are_contiguous_and_nested_structs_are_described() {
        let all = layouts();
        for s in &all {
            let mut end = 0;
            for f in &s.fields {
                assert_eq!(f.offset, end, "{}.{}: implicit padding", s.name, f.name);
                end = f.offset + f.size;
                let primitive = matches!(f.ty, "f64" | "u64" | "u32");
                assert!(
                    primitive || all.iter().any(|n| n.name == f.ty),
                    "{}.{}: type {} is not described",
                    s.name,
                    f.name,
                    f.ty
                );
            }
            assert_eq!(end, s.size, "{}: trailing padding", s.name);
            assert!(s.type_name.starts_with("crane_hil."), "{}", s.type_name);
        }
    }

    #[test]
    fn constant_paths_are_unique() {
        let mut seen = std::collections::BTreeSet::new();
        for g in constant_groups() {
            for (path, _) in g.paths() {
                assert!(seen.insert(path.clone()), "{path} twice");
            }
        }
    }
}
