//! The seam between the runner and a connection: the same [`crate::Controller`] runs on a local
//! shared-memory connection ([`crate::PlantConnection`]) or, with the `zenoh` feature, on a
//! remote one through `crane-plant bridge` (`crate::remote::RemoteConnection`).

use crate::error::{ReceiveError, SendError};
use crate::wire::{ControllerCommand, PlantInfo, PlantState};
use std::time::Duration;

/// What the runner needs of a controller's connection.
pub trait ControllerTransport {
    /// The plant's information, read at connect.
    fn info(&self) -> &PlantInfo;

    /// Wait for the next state for at most `timeout`; `PlantGone` when none comes.
    fn receive(&self, timeout: Duration) -> Result<PlantState, ReceiveError>;

    /// Send a command answering a state.
    fn send(&self, cmd: &ControllerCommand) -> Result<(), SendError>;
}

impl ControllerTransport for crate::PlantConnection {
    fn info(&self) -> &PlantInfo {
        crate::PlantConnection::info(self)
    }

    fn receive(&self, timeout: Duration) -> Result<PlantState, ReceiveError> {
        crate::PlantConnection::receive(self, timeout)
    }

    fn send(&self, cmd: &ControllerCommand) -> Result<(), SendError> {
        crate::PlantConnection::send(self, cmd)
    }
}
