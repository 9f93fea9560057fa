//! Plant → controller: the state published once per control period.
//!
//! All fields are little-endian on the machines this runs on, naturally aligned, no implicit
//! padding (explicit `_reserved` fields instead). Units are in the field names.

use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes};

/// Inverter status values of [`DriveState::status`].
pub mod status {
    /// Inverter off (disabled, or no controller yet); brake engaged.
    pub const OFF: u32 = 0;
    /// Inverter modulating the commanded voltage; brake released.
    pub const RUNNING: u32 = 1;
    /// Inverter switched off by a fault; brake engaged.
    pub const TRIPPED: u32 = 2;
}

/// Fault codes of [`DriveState::fault`].
pub mod fault {
    /// No fault.
    pub const NONE: u32 = 0;
    /// Peak phase current above the trip level; latched until a fault reset.
    pub const OVERCURRENT: u32 = 1;
    /// No valid command within the command timeout; cleared by the next valid command.
    pub const COMMAND_TIMEOUT: u32 = 2;
    /// The trolley ran onto a travel limit switch (derricking drive); latched like
    /// OVERCURRENT, after the reset the drive may move away from the limit.
    pub const LIMIT_SWITCH: u32 = 3;
    /// DC-link voltage above the over-voltage trip level (regeneration the brake chopper could
    /// not absorb); latched like OVERCURRENT.
    pub const OVERVOLTAGE: u32 = 4;
    /// DC-link voltage below the under-voltage trip level while the inverter ran; latched like
    /// OVERCURRENT.
    pub const UNDERVOLTAGE: u32 = 5;
}

/// Values of [`DriveState::brake_state`]: the holding brake, which engages and releases after
/// its delays ([`crate::wire::DriveInfo::brake_engage_delay_s`], `brake_release_delay_s`).
pub mod brake_state {
    /// Engaged: holds the motor shaft up to its capacity.
    pub const ENGAGED: u32 = 0;
    /// Release requested (inverter enabled), still holding until the release delay is over.
    pub const RELEASING: u32 = 1;
    /// Released: the shaft turns freely.
    pub const RELEASED: u32 = 2;
    /// Engagement requested (inverter off or tripped), still free until the engage delay is
    /// over.
    pub const ENGAGING: u32 = 3;
}

/// Bits of [`DriveState::command_flags`]: what the inverter did with the last command.
pub mod command_flags {
    /// The last command's magnitude exceeded the voltage limit and was clamped.
    pub const CLAMPED: u32 = 1 << 0;
    /// The last command was not finite and was rejected (previous voltage held).
    pub const REJECTED: u32 = 1 << 1;
}

/// Bits of [`PlantState::plant_flags`].
pub mod plant_flags {
    /// The plant stops after this state: do not answer it; the run is over.
    pub const FINAL: u32 = 1 << 0;
    /// The simulation is paused (time does not advance until resumed).
    pub const PAUSED: u32 = 1 << 1;
}

/// One drive: what a drive controller measures, then the simulation truth.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.DriveState.v2")]
pub struct DriveState {
    // --- measured, as a real drive's sensors give them ---
    /// Phase current a \[A\].
    pub i_a_a: f64,
    /// Phase current b \[A\].
    pub i_b_a: f64,
    /// Phase current c \[A\].
    pub i_c_a: f64,
    /// Stator current α (amplitude-invariant Clarke of the phase currents) \[A\].
    pub i_alpha_a: f64,
    /// Stator current β \[A\].
    pub i_beta_a: f64,
    /// Rotor (motor shaft) mechanical angle from the encoder, quantised to its counts,
    /// unwrapped \[rad\].
    pub encoder_angle_rad: f64,
    /// Rotor speed from the encoder: difference of quantised angles over the encoder's speed
    /// window [rad/s].
    pub encoder_speed_rad_s: f64,
    /// DC-link voltage, as the inverter measures it \[V\].
    pub dc_link_voltage_v: f64,
    /// Simulated time at which the phase currents above were sampled \[s\] (the state's
    /// `sim_time_s` for the average-value inverter; the carrier peak or valley before it for the
    /// switching inverter).
    pub current_sample_time_s: f64,
    /// Fraction of the last control period the brake chopper conducted [0..1] (the drive
    /// commands its chopper, so it knows this).
    pub chopper_duty: f64,
    /// Inverter status, see [`status`].
    pub status: u32,
    /// Fault code, see [`fault`].
    pub fault: u32,
    /// What was done with the last command, see [`command_flags`].
    pub command_flags: u32,
    /// Faults injected through the control service, see [`crate::wire::control::injected`].
    pub injected_faults: u32,
    /// Holding brake, see [`brake_state`].
    pub brake_state: u32,
    /// [`crate::wire::controller_to_plant::command_mode`] of the command the inverter applies.
    pub command_mode: u32,
    // --- simulation truth ---
    /// Rotor flux linkage α (referred to the stator) \[Wb\].
    pub rotor_flux_alpha_wb: f64,
    /// Rotor flux linkage β \[Wb\].
    pub rotor_flux_beta_wb: f64,
    /// Electromagnetic torque [N·m].
    pub torque_nm: f64,
    /// Stator voltage α applied by the inverter \[V\].
    pub u_alpha_v: f64,
    /// Stator voltage β applied by the inverter \[V\].
    pub u_beta_v: f64,
    /// Electrical input power (3/2)(u_α i_α + u_β i_β) \[W\].
    pub power_w: f64,
    /// True rotor mechanical speed [rad/s].
    pub rotor_speed_rad_s: f64,
    /// True rotor mechanical angle, unwrapped \[rad\].
    pub rotor_angle_rad: f64,
    /// True DC-link voltage \[V\].
    pub dc_link_true_voltage_v: f64,
    /// Rectifier (grid side) current into the DC link, mean over the last control period \[A\].
    pub rectifier_current_a: f64,
}

/// The crane: all six coordinates, their rates and the derived loads (simulation truth).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.CraneState.v1")]
pub struct CraneState {
    /// α: slewing drive angle reduced to the crane axis \[rad\].
    pub alpha_rad: f64,
    /// φ: slewing part (jib) angle \[rad\].
    pub phi_rad: f64,
    /// ψ: load angle about the crane axis \[rad\].
    pub psi_rad: f64,
    /// x: load radius \[m\].
    pub x_m: f64,
    /// z: trolley radius \[m\].
    pub z_m: f64,
    /// β: derricking drum angle \[rad\].
    pub beta_rad: f64,
    /// α̇ [rad/s].
    pub alpha_rate_rad_s: f64,
    /// φ̇ [rad/s].
    pub phi_rate_rad_s: f64,
    /// ψ̇ [rad/s].
    pub psi_rate_rad_s: f64,
    /// ẋ [m/s].
    pub x_rate_m_s: f64,
    /// ż [m/s].
    pub z_rate_m_s: f64,
    /// β̇ [rad/s].
    pub beta_rate_rad_s: f64,
    /// Sway along the boom (z − x)/H \[rad\].
    pub sway_along_rad: f64,
    /// Sway perpendicular to the boom x(φ − ψ)/H \[rad\].
    pub sway_perpendicular_rad: f64,
    /// Total sway angle ϑ = d/H, d the exact horizontal trolley–load distance \[rad\].
    pub sway_total_rad: f64,
    /// Elastic-viscous force in the derricking rope \[N\].
    pub rope_force_n: f64,
    /// Elastic-viscous torque in the slewing drive (tower) [N·m].
    pub tower_torque_nm: f64,
}

/// Counters of the plant's command handling and timing, since the plant started.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable,
)]
#[repr(C)]
#[type_name("crane_hil.TimingCounters.v2")]
pub struct TimingCounters {
    /// Command samples received.
    pub commands_received: u64,
    /// Commands applied in the period they answer.
    pub commands_on_time: u64,
    /// Realtime: commands applied after their period (the latest valid one is used).
    pub late_commands: u64,
    /// Commands not applied: answering a period other than the one awaited (lockstep), a
    /// future period, or superseded by a newer one before they were applied (realtime), or
    /// answering a paused state.
    pub stale_commands: u64,
    /// Periods that ended without a command for them (previous voltage held).
    pub missing_commands: u64,
    /// Drive commands with a non-finite voltage: rejected.
    pub rejected_commands: u64,
    /// Drive commands above the voltage limit: clamped.
    pub clamped_commands: u64,
    /// Realtime: periods whose work ended after their deadline; the sum of the three
    /// `overruns_*` counters below.
    pub deadline_overruns: u64,
    /// Command timeouts (drives tripped for lack of commands).
    pub command_timeouts: u64,
    /// Trace rows dropped because the trace writer could not keep up.
    pub trace_rows_dropped: u64,
    /// Last period's lateness of the loop wake-up behind its deadline \[ns\] (realtime).
    pub last_wakeup_latency_ns: u64,
    /// Largest wake-up latency so far \[ns\] (realtime).
    pub max_wakeup_latency_ns: u64,
    /// Realtime overruns caused by the operating system: the loop woke up too late to finish
    /// the period's work in time.
    pub overruns_woken_late: u64,
    /// Realtime overruns caused by the plant: it woke up in time, but its own work (step,
    /// publish, housekeeping) took longer than the time left.
    pub overruns_work_too_long: u64,
    /// Realtime overruns caused by the controller: the plant waited for the command inside the
    /// command window and ran past the deadline.
    pub overruns_waited_for_command: u64,
    /// Realtime: periods skipped (not simulated) to get back onto the wall clock after the
    /// loop fell more than a period behind (`--missed-periods skip`).
    pub skipped_periods: u64,
}

/// The state of control period k, published at its start (before the command for k applies).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.PlantState.v2")]
pub struct PlantState {
    /// [`crate::wire::PROTOCOL_VERSION`] of the plant.
    pub protocol_version: u32,
    /// Clock mode, see [`crate::wire::clock_mode`].
    pub clock_mode: u32,
    /// Control period index k; a command answers it by echoing it.
    pub period_index: u64,
    /// Plant step index = k × steps per period.
    pub step_index: u64,
    /// Simulated time = step index × dt \[s\].
    pub sim_time_s: f64,
    /// Plant's CLOCK_MONOTONIC when the state was published \[ns\].
    pub publish_monotonic_ns: u64,
    /// See [`plant_flags`].
    pub plant_flags: u32,
    /// Crane-wide injected faults, see [`crate::wire::control::crane_injected`].
    pub crane_faults: u32,
    /// Slewing drive.
    pub slewing: DriveState,
    /// Derricking (trolley) drive.
    pub derricking: DriveState,
    /// The crane.
    pub crane: CraneState,
    /// Counters.
    pub timing: TimingCounters,
}
