//! What the bridge forwarded, dropped and rejected, printed at exit.

use std::sync::atomic::{AtomicU64, Ordering};

/// Counters of one bridge run (shared with the control thread).
#[derive(Debug, Default)]
pub struct Counters {
    /// States put on Zenoh.
    pub states_forwarded: AtomicU64,
    /// Valid commands of the claimant passed to the plant.
    pub commands_forwarded: AtomicU64,
    /// Valid commands not passed on: not from the claimant, no claim, or no plant.
    pub commands_dropped: AtomicU64,
    /// Command payloads refused (wrong size, non-finite voltage).
    pub commands_rejected: AtomicU64,
    /// Control requests passed to the plant and answered.
    pub control_forwarded: AtomicU64,
    /// Control requests refused (wrong size, no plant, no answer).
    pub control_rejected: AtomicU64,
    /// Claims accepted.
    pub connects_accepted: AtomicU64,
    /// Claims refused (another controller holds the instance, no plant, malformed).
    pub connects_refused: AtomicU64,
    /// Claims ended by the bridge (token gone, silence, plant gone, Ctrl-C).
    pub releases: AtomicU64,
    /// Times the bridge attached to a running plant.
    pub plant_attaches: AtomicU64,
}

/// A copy of the counters, for the exit report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct CountersReport {
    /// See [`Counters::states_forwarded`].
    pub states_forwarded: u64,
    /// See [`Counters::commands_forwarded`].
    pub commands_forwarded: u64,
    /// See [`Counters::commands_dropped`].
    pub commands_dropped: u64,
    /// See [`Counters::commands_rejected`].
    pub commands_rejected: u64,
    /// See [`Counters::control_forwarded`].
    pub control_forwarded: u64,
    /// See [`Counters::control_rejected`].
    pub control_rejected: u64,
    /// See [`Counters::connects_accepted`].
    pub connects_accepted: u64,
    /// See [`Counters::connects_refused`].
    pub connects_refused: u64,
    /// See [`Counters::releases`].
    pub releases: u64,
    /// See [`Counters::plant_attaches`].
    pub plant_attaches: u64,
}

/// Add one.
pub fn bump(c: &AtomicU64) {
    c.fetch_add(1, Ordering::Relaxed);
}

impl Counters {
    /// The current values.
    pub fn report(&self) -> CountersReport {
        let v = |c: &AtomicU64| c.load(Ordering::Relaxed);
        CountersReport {
            states_forwarded: v(&self.states_forwarded),
            commands_forwarded: v(&self.commands_forwarded),
            commands_dropped: v(&self.commands_dropped),
            commands_rejected: v(&self.commands_rejected),
            control_forwarded: v(&self.control_forwarded),
            control_rejected: v(&self.control_rejected),
            connects_accepted: v(&self.connects_accepted),
            connects_refused: v(&self.connects_refused),
            releases: v(&self.releases),
            plant_attaches: v(&self.plant_attaches),
        }
    }
}
