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

/// Stator voltage reference of one drive.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.DriveCommand.v1")]
pub struct DriveCommand {
    /// Stator voltage reference α (amplitude-invariant αβ frame) [V].
    pub u_alpha_v: f64,
    /// Stator voltage reference β [V].
    pub u_beta_v: f64,
    /// See [`drive_flags`].
    pub flags: u32,
    /// Always 0.
    pub _reserved: u32,
}

impl DriveCommand {
    /// An enabled drive with voltage (u_α, u_β) [V].
    pub fn enabled(u_alpha_v: f64, u_beta_v: f64) -> Self {
        Self {
            u_alpha_v,
            u_beta_v,
            flags: drive_flags::ENABLE,
            _reserved: 0,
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
#[type_name("crane_hil.ControllerCommand.v1")]
pub struct ControllerCommand {
    /// The [`crate::wire::PlantState::period_index`] this command answers.
    pub answers_period: u64,
    /// Controller's CLOCK_MONOTONIC when it sent the command [ns] (for latency measurement;
    /// 0 if unknown).
    pub send_monotonic_ns: u64,
    /// Slewing drive.
    pub slewing: DriveCommand,
    /// Derricking drive.
    pub derricking: DriveCommand,
}
