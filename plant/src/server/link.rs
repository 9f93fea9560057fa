//! What both clock loops share: the per-period core and the instance's ports, joined. The
//! loops decide only when to close a period and what they know of the controller's liveness;
//! every rule is the core's.

use super::ports::{PlantPorts, PortsError};
use crate::runtime::{Closed, Liveness, Offer, Runtime, RuntimeError};
use crane_controller_sdk::wire::PlantState;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Why a clock loop stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    /// The transport failed.
    #[error(transparent)]
    Ports(#[from] PortsError),
    /// A period could not be run (write error, divergence).
    #[error(transparent)]
    Runtime(#[from] RuntimeError),
}

/// The core and the ports of one served instance.
pub struct Link {
    /// The per-period core.
    pub rt: Runtime,
    /// The instance's iceoryx2 ports.
    pub ports: PlantPorts,
    stop: Arc<AtomicBool>,
    last_send_ns: u64,
}

impl Link {
    /// Join a core and the ports; `stop` is set by Ctrl-C / SIGTERM.
    pub fn new(rt: Runtime, ports: PlantPorts, stop: Arc<AtomicBool>) -> Self {
        Self {
            rt,
            ports,
            stop,
            last_send_ns: 0,
        }
    }

    /// Whether Ctrl-C / SIGTERM asked to stop.
    #[inline]
    pub fn interrupted(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Whether to stop: interrupted, or the run's duration reached.
    #[inline]
    pub fn should_stop(&self) -> bool {
        self.interrupted() || self.rt.at_end()
    }

    /// Answer every pending control request.
    pub fn serve_control(&mut self) -> Result<(), PortsError> {
        let rt = &mut self.rt;
        self.ports.serve_control(|r| rt.submit(r))?;
        Ok(())
    }

    /// At a period boundary: answer control requests, then apply the due ones.
    pub fn begin_period(&mut self) -> Result<(), LoopError> {
        self.serve_control()?;
        self.rt.begin_period()?;
        Ok(())
    }

    /// Publish the state of the current period; returns it with its publish stamp.
    pub fn publish_state(&mut self) -> Result<PlantState, PortsError> {
        let mut st = self.rt.state();
        st.publish_monotonic_ns = self.ports.publish_state(&st)?;
        Ok(st)
    }

    /// Publish the held state, flagged PAUSED.
    pub fn publish_paused(&mut self) -> Result<(), PortsError> {
        let st = self.rt.paused_state();
        self.ports.publish_state(&st)?;
        Ok(())
    }

    /// Publish the final state (best effort: the run is over either way).
    pub fn publish_final(&mut self) {
        let st = self.rt.final_state();
        let _ = self.ports.publish_state(&st);
    }

    /// Take the next command off the queue and offer it to the core. `None` when the queue
    /// is empty.
    #[inline]
    pub fn receive(&mut self) -> Result<Option<Offer>, PortsError> {
        Ok(self.ports.next_command()?.map(|cmd| {
            self.last_send_ns = cmd.send_monotonic_ns;
            self.rt.offer(&cmd)
        }))
    }

    /// The controller's send stamp of the last command received [ns, CLOCK_MONOTONIC].
    #[inline]
    pub fn last_send_ns(&self) -> u64 {
        self.last_send_ns
    }

    /// Offer every queued command (while paused they are counted stale).
    pub fn drain(&mut self) -> Result<(), PortsError> {
        while self.receive()?.is_some() {}
        Ok(())
    }

    /// Close the period in the core. A drive tripped for a lost controller frees the dead
    /// controller's port for a successor.
    pub fn close_period(&mut self, liveness: Liveness) -> Result<Closed, LoopError> {
        let closed = self.rt.close_period(liveness)?;
        if closed.trips.contains(&true) {
            self.ports.clean_dead_nodes();
        }
        Ok(closed)
    }
}
