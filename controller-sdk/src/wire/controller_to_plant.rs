//! Controller → plant: the voltage command answering one control period.

use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes};

/// Bits of [`DriveCommand::flags`].
pub mod drive_flags {
    /// Inverter enable. Clear: inverter off, holding brake engaged.
    pub const ENABLE: u32 = 1 << 0;
    /// Acknowledge a latched fault (over-current). Taken only together with ENABLE clear; the
    /// drive can be enabled again by the next command.
    pub const FAULT_RESET: u32 = 1 << 1;
}

/// Values of [`DriveCommand::mode`]: which of the command's voltage fields the inverter uses.
pub mod command_mode {
    /// `u_alpha_v`, `u_beta_v`: an αβ voltage held constant over the control period (and held
    /// further while commands are missing).
    pub const ALPHA_BETA_HOLD: u32 = 0;
    /// `phasor_amplitude_v`, `phasor_angle_rad`, `phasor_speed_rad_s`: a voltage vector
    /// rotating at `phasor_speed_rad_s`; `phasor_angle_rad` is its angle at the start of the
    /// period the command answers (simulated time `answers_period` × control period). The
    /// inverter's modulator rotates it continuously inside the period and, while commands are
    /// missing, keeps rotating the last one.
    pub const ROTATING_PHASOR: u32 = 1;
    /// `duty_a`, `duty_b`, `duty_c`: phase-leg duty cycles 0..1 (the fraction of a carrier
    /// period the upper switch is on). With the average-value inverter they map to the average
    /// leg voltages `duty · U_dc`, whose common mode the motor does not see.
    pub const DUTY_CYCLES: u32 = 2;
}

/// Stator voltage reference of one drive. Only the fields of the selected [`command_mode`] are
/// read; the others should be 0.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.DriveCommand.v2")]
pub struct DriveCommand {
    /// See [`command_mode`]. 0 = αβ hold, so a command built field by field from zeros keeps
    /// protocol version 1's meaning.
    pub mode: u32,
    /// See [`drive_flags`].
    pub flags: u32,
    /// Mode αβ hold: stator voltage reference α (amplitude-invariant αβ frame) \[V\].
    pub u_alpha_v: f64,
    /// Mode αβ hold: stator voltage reference β \[V\].
    pub u_beta_v: f64,
    /// Mode rotating phasor: magnitude of the stator voltage vector \[V\].
    pub phasor_amplitude_v: f64,
    /// Mode rotating phasor: angle of the vector in the αβ frame at the start of the period
    /// the command answers \[rad\].
    pub phasor_angle_rad: f64,
    /// Mode rotating phasor: electrical angular speed of the vector [rad/s] (positive: α
    /// towards β).
    pub phasor_speed_rad_s: f64,
    /// Mode duty cycles: phase a leg duty cycle [0..1].
    pub duty_a: f64,
    /// Mode duty cycles: phase b leg duty cycle [0..1].
    pub duty_b: f64,
    /// Mode duty cycles: phase c leg duty cycle [0..1].
    pub duty_c: f64,
}

impl DriveCommand {
    /// An enabled drive with voltage (u_α, u_β) \[V\].
    pub fn enabled(u_alpha_v: f64, u_beta_v: f64) -> Self {
        Self {
            mode: command_mode::ALPHA_BETA_HOLD,
            flags: drive_flags::ENABLE,
            u_alpha_v,
            u_beta_v,
            ..Self::default()
        }
    }

    /// An enabled drive with a voltage vector of `amplitude_v` \[V\] rotating at `speed_rad_s`
    /// [rad/s], at `angle_rad` \[rad\] at the start of the answered period.
    pub fn rotating_phasor(amplitude_v: f64, angle_rad: f64, speed_rad_s: f64) -> Self {
        Self {
            mode: command_mode::ROTATING_PHASOR,
            flags: drive_flags::ENABLE,
            phasor_amplitude_v: amplitude_v,
            phasor_angle_rad: angle_rad,
            phasor_speed_rad_s: speed_rad_s,
            ..Self::default()
        }
    }

    /// An enabled drive with phase-leg duty cycles `[a, b, c]`, each 0..1.
    pub fn duty_cycles(duty: [f64; 3]) -> Self {
        Self {
            mode: command_mode::DUTY_CYCLES,
            flags: drive_flags::ENABLE,
            duty_a: duty[0],
            duty_b: duty[1],
            duty_c: duty[2],
            ..Self::default()
        }
    }

    /// Inverter off, brake engaged.
    pub fn disabled() -> Self {
        Self::default()
    }

    /// Inverter off and acknowledge a latched fault.
    pub fn fault_reset() -> Self {
        Self {
            flags: drive_flags::FAULT_RESET,
            ..Self::default()
        }
    }

    /// Whether ENABLE is set.
    pub fn is_enabled(&self) -> bool {
        self.flags & drive_flags::ENABLE != 0
    }
}

/// The command of one control period for both drives.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.ControllerCommand.v2")]
pub struct ControllerCommand {
    /// The [`crate::wire::PlantState::period_index`] this command answers.
    pub answers_period: u64,
    /// Controller's CLOCK_MONOTONIC when it sent the command \[ns\] (for latency measurement;
    /// 0 if unknown).
    pub send_monotonic_ns: u64,
    /// Slewing drive.
    pub slewing: DriveCommand,
    /// Derricking drive.
    pub derricking: DriveCommand,
}
