//! Plant information: what a model-based controller needs, readable at connect time.

use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes};

/// Values of [`DriveInfo::inverter_model`].
pub mod inverter_model {
    /// Average-value inverter: the commanded voltage, limited, is applied directly.
    pub const AVERAGE: u32 = 0;
    /// Switching two-level inverter: carrier-based PWM with dead time.
    pub const SWITCHING: u32 = 1;
}

/// One drive's parameters. A value of 0 for an optional element (chopper, capacitance,
/// delays, dead time) means the element is absent from the model.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.DriveInfo.v2")]
pub struct DriveInfo {
    /// Pole pairs p.
    pub pole_pairs: u32,
    /// Encoder counts per motor revolution (after quadrature); 0 means ideal (no quantisation).
    pub encoder_counts_per_rev: u32,
    /// See [`inverter_model`].
    pub inverter_model: u32,
    /// 1 when both drives share one DC link (then the DC-link values of both drives are
    /// those of the one link), else 0.
    pub dc_link_shared: u32,
    /// Stator resistance R1 \[Ω\].
    pub stator_resistance_ohm: f64,
    /// Rotor resistance referred to the stator R2' \[Ω\].
    pub rotor_resistance_ohm: f64,
    /// Stator leakage inductance L1σ \[H\].
    pub stator_leakage_inductance_h: f64,
    /// Rotor leakage inductance L2σ' \[H\].
    pub rotor_leakage_inductance_h: f64,
    /// Mutual inductance L12 \[H\].
    pub mutual_inductance_h: f64,
    /// Gear ratio u (motor speed / load-side speed).
    pub gear_ratio: f64,
    /// Gear efficiency η.
    pub gear_efficiency: f64,
    /// Inertia of the whole mechanism reduced to the motor shaft, rigid-body estimate
    /// [kg·m²] (for speed-loop tuning).
    pub reduced_inertia_kgm2: f64,
    /// Static resistance reduced to the motor shaft [N·m] (M2 or W·r over u·η).
    pub reduced_resistance_nm: f64,
    /// Holding brake capacity at the motor shaft [N·m].
    pub brake_torque_nm: f64,
    /// Nominal DC-link voltage \[V\] (the link's actual voltage is in the state).
    pub dc_link_voltage_v: f64,
    /// Largest stator voltage magnitude the inverter applies at the nominal DC-link voltage,
    /// U_dc/√3 \[V\] (it follows the actual DC-link voltage).
    pub voltage_limit_v: f64,
    /// Over-current trip level, peak phase current \[A\].
    pub overcurrent_trip_a: f64,
    /// Encoder speed window \[s\].
    pub encoder_speed_window_s: f64,
    /// Rotor inertia on the motor shaft [kg·m²] (in front of the gear).
    pub rotor_inertia_kgm2: f64,
    /// Phase sequence of this drive's direct-on-line supply: +1 (β = +sin) or −1.
    pub grid_direction: f64,
    /// Switching inverter: carrier frequency \[Hz\].
    pub carrier_frequency_hz: f64,
    /// Switching inverter: dead time per switching edge \[s\].
    pub dead_time_s: f64,
    /// DC-link capacitance \[F\].
    pub dc_link_capacitance_f: f64,
    /// Over-voltage trip level of the DC link \[V\].
    pub overvoltage_trip_v: f64,
    /// Under-voltage trip level of the DC link \[V\].
    pub undervoltage_trip_v: f64,
    /// Brake chopper switches on above this DC-link voltage \[V\].
    pub chopper_on_v: f64,
    /// Brake chopper switches off below this DC-link voltage \[V\].
    pub chopper_off_v: f64,
    /// Brake chopper resistance \[Ω\].
    pub chopper_resistance_ohm: f64,
    /// Holding brake: delay from the inverter switching off to the brake holding \[s\].
    pub brake_engage_delay_s: f64,
    /// Holding brake: delay from the inverter enabling to the brake releasing \[s\].
    pub brake_release_delay_s: f64,
}

/// The crane's parameters (see docs/model.md for meaning and sources).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.CraneInfo.v1")]
pub struct CraneInfo {
    /// Load mass m \[kg\].
    pub load_mass_kg: f64,
    /// Trolley mass m3 \[kg\].
    pub trolley_mass_kg: f64,
    /// I1 [kg·m²].
    pub slewing_drive_inertia_kgm2: f64,
    /// I2 [kg·m²].
    pub slewing_part_inertia_kgm2: f64,
    /// I3 [kg·m²].
    pub derricking_drive_inertia_kgm2: f64,
    /// C1 [N·m/rad].
    pub slewing_stiffness_nm_per_rad: f64,
    /// b1 [N·m·s/rad].
    pub slewing_damping_nms_per_rad: f64,
    /// C3 [N/m].
    pub rope_stiffness_n_per_m: f64,
    /// b3 [N·s/m].
    pub rope_damping_ns_per_m: f64,
    /// Drum radius r \[m\].
    pub drum_radius_m: f64,
    /// Suspension length H \[m\].
    pub suspension_length_m: f64,
    /// g [m/s²].
    pub gravity_m_per_s2: f64,
    /// Slewing resistance M2 [N·m].
    pub slewing_resistance_nm: f64,
    /// Trolley resistance W \[N\].
    pub trolley_resistance_n: f64,
    /// Initial outreach x0 \[m\].
    pub initial_outreach_m: f64,
}

/// Everything a controller may want to know about the plant it is connected to.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.PlantInfo.v2")]
pub struct PlantInfo {
    /// [`crate::wire::PROTOCOL_VERSION`] of the plant.
    pub protocol_version: u32,
    /// Clock mode, see [`crate::wire::clock_mode`].
    pub clock_mode: u32,
    /// Plant steps per control period.
    pub steps_per_period: u32,
    /// Wait mode of the plant, see [`crate::wire::wait_mode`].
    pub wait_mode: u32,
    /// Plant step dt \[s\].
    pub dt_s: f64,
    /// Control period \[s\].
    pub control_period_s: f64,
    /// A drive trips when no valid command came for this long \[s\] (wall time).
    pub command_timeout_s: f64,
    /// Plant process id (for diagnostics).
    pub plant_pid: u64,
    /// Slewing drive.
    pub slewing: DriveInfo,
    /// Derricking drive.
    pub derricking: DriveInfo,
    /// Crane.
    pub crane: CraneInfo,
    /// Control periods between a command and its taking effect at the slewing inverter (0, or 1
    /// with `one-period-delay`).
    pub slewing_command_delay_periods: u32,
    /// The same for the derricking inverter.
    pub derricking_command_delay_periods: u32,
    /// Grid line-to-line RMS voltage \[V\] (feeds the rectifiers; the direct-on-line supply is
    /// the phase voltage of peak √(2/3)·U_LL, see docs/protocol.md).
    pub grid_line_voltage_v: f64,
    /// Grid frequency \[Hz\].
    pub grid_frequency_hz: f64,
}
