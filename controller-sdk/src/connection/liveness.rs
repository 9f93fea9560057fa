//! Whether the plant connected to is still there, and the cleanup of dead nodes.

use super::{Ipc, PlantConnection};
use crate::event_wait::PollableService;
use iceoryx2::prelude::*;

/// Remove the resources dead nodes of an instance left (a SIGKILLed controller's publisher
/// still counts until then). Returns the number of dead nodes found.
pub fn clean_dead_nodes(config: &iceoryx2::config::Config) -> usize {
    let mut dead = 0;
    let _ = Node::<Ipc>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            dead += 1;
            let _ = view.try_remove_stale_resources();
        }
        CallbackProgression::Continue
    });
    dead
}

impl<S: PollableService> PlantConnection<S> {
    /// Whether the plant connected to is still there: its state publisher's node is alive
    /// (dead nodes are cleaned up first). Lists nodes: call it every few ms at most, not per
    /// sample.
    pub fn plant_alive(&self) -> bool {
        clean_dead_nodes(self.node.config());
        self.plant_publisher_listed()
    }

    /// Whether the state publisher of the plant connected to is still listed on the service: a
    /// look at the service's shared memory, no node listing (cheap enough for every period). A
    /// plant that ended is no longer listed; one that was killed stays listed until its node is
    /// cleaned up ([`Self::plant_alive`], or any process starting on the instance, such as the
    /// next plant); a plant started since on the instance has a publisher of its own, so this
    /// connection's plant is then not listed, although states still come.
    pub fn plant_publisher_listed(&self) -> bool {
        match self.plant_publisher {
            Some(id) => {
                let mut listed = false;
                self.state_service.dynamic_config().list_publishers(|p| {
                    listed |= p.publisher_id == id;
                    CallbackProgression::Continue
                });
                listed
            }
            None => self.state_service.dynamic_config().number_of_publishers() > 0,
        }
    }
}
