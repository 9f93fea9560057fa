//! The names a controller usually needs: `use crane_controller_sdk::prelude::*;`.

pub use crate::blocks::pi::Pi;
pub use crate::blocks::ramp::Ramp;
pub use crate::blocks::transforms::{clarke, inverse_park, park};
pub use crate::connection::{ConnectOptions, PlantConnection, Role, WaitMode};
pub use crate::controller::{run, Controller, DriveCommands, RunOptions, RunSummary, StopReason};
pub use crate::error::{ConnectError, ReceiveError, RunError, SendError};
pub use crate::fault_injection::{ControlError, PlantControl};
pub use crate::wire::{ControllerCommand, DriveCommand, DriveState, PlantInfo, PlantState};
