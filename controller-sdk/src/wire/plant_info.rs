//! Plant information: what a model-based controller needs, readable at connect time.

use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes};

/// One drive's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.DriveInfo.v1")]
pub struct DriveInfo {
    /// Pole pairs p.
    pub pole_pairs: u32,
    /// Encoder counts per motor revolution (after quadrature); 0 means ideal (no quantisation).
    pub encoder_counts_per_rev: u32,
    /// Stator resistance R1 [Ω].
    pub stator_resistance_ohm: f64,
    /// Rotor resistance referred to the stator R2' [Ω].
    pub rotor_resistance_ohm: f64,
    /// Stator leakage inductance L1σ [H].
    pub stator_leakage_inductance_h: f64,
    /// Rotor leakage inductance L2σ' [H].
    pub rotor_leakage_inductance_h: f64,
    /// Mutual inductance L12 [H].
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
    /// DC-link voltage [V].
    pub dc_link_voltage_v: f64,
    /// Largest stator voltage magnitude the inverter applies, U_dc/√3 [V].
    pub voltage_limit_v: f64,
    /// Over-current trip level, peak phase current [A].
    pub overcurrent_trip_a: f64,
    /// Encoder speed window [s].
    pub encoder_speed_window_s: f64,
}

/// The crane's parameters (see docs/model.md for meaning and sources).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.CraneInfo.v1")]
pub struct CraneInfo {
    /// Load mass m [kg].
    pub load_mass_kg: f64,
    /// Trolley mass m3 [kg].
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
    /// Drum radius r [m].
    pub drum_radius_m: f64,
    /// Suspension length H [m].
    pub suspension_length_m: f64,
    /// g [m/s²].
    pub gravity_m_per_s2: f64,
    /// Slewing resistance M2 [N·m].
    pub slewing_resistance_nm: f64,
    /// Trolley resistance W [N].
    pub trolley_resistance_n: f64,
    /// Initial outreach x0 [m].
    pub initial_outreach_m: f64,
}

/// Everything a controller may want to know about the plant it is connected to.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.PlantInfo.v1")]
pub struct PlantInfo {
    /// [`crate::wire::PROTOCOL_VERSION`] of the plant.
    pub protocol_version: u32,
    /// Clock mode, see [`crate::wire::clock_mode`].
    pub clock_mode: u32,
    /// Plant steps per control period.
    pub steps_per_period: u32,
    /// Wait mode of the plant, see [`crate::wire::wait_mode`].
    pub wait_mode: u32,
    /// Plant step dt [s].
    pub dt_s: f64,
    /// Control period [s].
    pub control_period_s: f64,
    /// A drive trips when no valid command came for this long [s] (wall time).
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
}
