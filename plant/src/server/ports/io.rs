//! Publishing states and information, receiving commands, serving control requests.

use super::{PlantPorts, PortsError};
use crane_controller_sdk::wire::{
    ControlRequest, ControlResponse, ControllerCommand, PlantInfo, PlantState,
};
use iceoryx2::port::update_connections::UpdateConnections;
use std::time::Duration;

impl PlantPorts {
    /// Publish (again) the plant information.
    pub fn publish_info(&self, info: &PlantInfo) -> Result<(), PortsError> {
        let s = self
            .info
            .loan_uninit()
            .map_err(|e| self.transport("loaning info", e))?;
        s.write_payload(*info)
            .send()
            .map_err(|e| self.transport("sending info", e))?;
        Ok(())
    }

    /// Publish a state stamped with its send time and, in event mode, notify. Returns the
    /// stamp \[ns\].
    #[inline]
    pub fn publish_state(&self, state: &PlantState) -> Result<u64, PortsError> {
        let s = self
            .state
            .loan_uninit()
            .map_err(|e| self.transport("loaning a state", e))?;
        let mut st = *state;
        st.publish_monotonic_ns = crate::rt::monotonic_ns();
        s.write_payload(st)
            .send()
            .map_err(|e| self.transport("sending a state", e))?;
        if self.notify {
            self.state_event
                .notify()
                .map_err(|e| self.transport("notifying a state", e))?;
        }
        Ok(st.publish_monotonic_ns)
    }

    /// Take the next command off the queue, if any.
    #[inline]
    pub fn next_command(&self) -> Result<Option<ControllerCommand>, PortsError> {
        match self.command.receive() {
            Ok(Some(s)) => Ok(Some(*s)),
            Ok(None) => Ok(None),
            Err(e) => Err(self.transport("receiving a command", e)),
        }
    }

    /// Answer every pending control request with `handle` (called with the request, returns the
    /// response). Returns how many were answered.
    pub fn serve_control(
        &self,
        mut handle: impl FnMut(&ControlRequest) -> ControlResponse,
    ) -> Result<usize, PortsError> {
        let mut n = 0;
        while let Some(active) = self
            .control
            .receive()
            .map_err(|e| self.transport("receiving a control request", e))?
        {
            let response = handle(active.payload());
            // A client that gave up meanwhile is not an error of the plant.
            let _ = active.send_copy(response);
            n += 1;
        }
        Ok(n)
    }

    /// Sleep on the command event for at most `timeout`.
    pub fn wait_command_event(&self, timeout: Duration) -> Result<(), PortsError> {
        crane_controller_sdk::event_wait::wait_for_event(&self.command_event, timeout)
            .map_err(|e| self.transport("waiting on the command event", e))?;
        Ok(())
    }

    /// Deliver history to subscribers that connected since the last call (a controller that
    /// joins while the plant waits gets the current state).
    pub fn refresh_connections(&self) {
        let _ = self.state.update_connections();
        let _ = self.info.update_connections();
    }
}
