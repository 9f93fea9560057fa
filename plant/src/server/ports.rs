//! The plant's iceoryx2 ports of one instance: created at start, released on drop.
//!
//! Taking an instance: the root path must be this user's and private; an exclusive lock on
//! `<root>/<instance>.lock` keeps a second plant out whatever the services say; shared memory
//! of another user is refused; when no live process is left on the instance its leftovers (of
//! crashed runs, possibly corrupt) are removed; opening is first tried on a helper thread with a
//! deadline; and every service must have exactly the contract's QoS ([`wire::qos`]): a service
//! somebody else created first with other settings (open only checks minimums) is refused, with
//! the live processes named. A refused start never touches those services. On drop (a clean
//! exit, or a refused start) the ports go first, then the node, then the plant, still holding
//! the lock, removes the instance's directory and node counter if no other node is left on it,
//! and unlinks and releases the lock ([`isolation::leave`]).

use crane_controller_sdk::error::TransportError;
use crane_controller_sdk::isolation::qos::QosMismatch;
use crane_controller_sdk::isolation::{self, InstanceCheckError, Leave};
use crane_controller_sdk::wire::{
    self, ControlRequest, ControlResponse, ControllerCommand, PlantInfo, PlantState,
};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::PortFactory;
use std::path::PathBuf;
use std::time::Duration;

mod failure;
mod io;
mod open;

use failure::Failure;

type Ipc = ipc::Service;

/// How long taking the instance may take before it counts as hung.
pub const OPEN_BOUND: Duration = Duration::from_secs(3);

/// Why the plant could not take its instance.
#[derive(Debug, thiserror::Error)]
pub enum PortsError {
    /// The instance name or root path is invalid.
    #[error(transparent)]
    Location(#[from] wire::LocationError),
    /// The root path or shared memory belongs to someone else, or opening hung.
    #[error(transparent)]
    Unsafe(#[from] InstanceCheckError),
    /// Another live plant serves the instance.
    #[error("instance {instance:?} is already served by another running plant (live processes on it: {holders}): stop it, or serve another instance name")]
    AlreadyServed {
        /// Instance name.
        instance: String,
        /// Live processes on the instance.
        holders: String,
    },
    /// A service exists with settings no plant of this version creates.
    #[error("instance {instance:?} has services that no crane-plant of this version created; other live processes on it: {holders}. One of them created the services itself (a client using open_or_create?): stop it, then start the plant again")]
    ForeignServices {
        /// Instance name.
        instance: String,
        /// Live processes on the instance.
        holders: String,
        /// The setting that differs ([`QosMismatch`]) or iceoryx2's refusal of our minimums.
        #[source]
        source: TransportError,
    },
    /// A service cannot be used: another protocol or iceoryx2 version, or corrupt.
    #[error("service {service:?} of instance {instance:?} cannot be used: another protocol or iceoryx2 version created it, or its shared memory is corrupt; other live processes on it: {holders}. Stop them (the plant then removes the leftovers at start), or serve another instance name")]
    Incompatible {
        /// Instance name.
        instance: String,
        /// Service name.
        service: &'static str,
        /// Live processes on the instance.
        holders: String,
        /// iceoryx2's error.
        #[source]
        source: TransportError,
    },
    /// The command event's unix socket could not be created (its path is too long?).
    #[error("cannot create the command event socket of instance {instance:?} in {dir}: unix socket paths are limited to 108 bytes and this one needs about {len}; use a shorter --root-path or instance name")]
    EventSocket {
        /// Instance name.
        instance: String,
        /// The instance's directory.
        dir: String,
        /// Estimated socket path length.
        len: usize,
        /// iceoryx2's error.
        #[source]
        source: TransportError,
    },
    /// The instance lock could not be taken.
    #[error("cannot lock {path:?} for instance {instance:?}")]
    Lock {
        /// Instance name.
        instance: String,
        /// The lock file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Any other iceoryx2 failure.
    #[error("iceoryx2 failure on instance {instance:?} while {what}")]
    Transport {
        /// Instance name.
        instance: String,
        /// What was being done.
        what: &'static str,
        /// iceoryx2's error.
        #[source]
        source: TransportError,
    },
}

/// The plant's ports.
pub struct PlantPorts {
    instance: String,
    notify: bool,
    state: Publisher<Ipc, PlantState, ()>,
    state_event: Notifier<Ipc>,
    command_service:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, ControllerCommand, ()>,
    command: Subscriber<Ipc, ControllerCommand, ()>,
    command_event: Listener<Ipc>,
    info: Publisher<Ipc, PlantInfo, ()>,
    control: Server<Ipc, ControlRequest, (), ControlResponse, ()>,
    // Ports drop before the node, the node before the instance lock: with the node gone,
    // the plant removes the instance's files if it is the last one out, then unlinks and
    // releases the lock.
    node: Node<Ipc>,
    _leave: Leave,
}

fn name(n: &str) -> ServiceName {
    n.try_into()
        .expect("service names of the wire contract are valid")
}

fn boxed(e: impl std::error::Error + Send + Sync + 'static) -> TransportError {
    Box::new(e)
}

/// Building the ports of one instance; errors name the instance and the live processes.
struct Opener<'a> {
    instance: &'a str,
    config: &'a Config,
}

impl Opener<'_> {
    fn holders(&self) -> String {
        isolation::describe_nodes(&isolation::live_nodes(self.config))
    }

    fn transport(&self, what: &'static str, source: TransportError) -> PortsError {
        PortsError::Transport {
            instance: self.instance.to_string(),
            what,
            source,
        }
    }

    fn failed<E: std::error::Error + Send + Sync + 'static>(
        &self,
        service: &'static str,
        kind: Failure,
        e: E,
    ) -> PortsError {
        match kind {
            Failure::Foreign => PortsError::ForeignServices {
                instance: self.instance.to_string(),
                holders: self.holders(),
                source: boxed(e),
            },
            Failure::Incompatible => PortsError::Incompatible {
                instance: self.instance.to_string(),
                service,
                holders: self.holders(),
                source: boxed(e),
            },
            Failure::Other => self.transport("opening or creating a service", boxed(e)),
        }
    }

    fn check(&self, checked: Result<(), QosMismatch>) -> Result<(), PortsError> {
        checked.map_err(|source| PortsError::ForeignServices {
            instance: self.instance.to_string(),
            holders: self.holders(),
            source: boxed(source),
        })
    }
}

impl PlantPorts {
    /// Whether a controller is connected: dead nodes are cleaned up first (a SIGKILLed
    /// controller's publisher counts until then), then the command publishers are counted.
    pub fn controller_connected(&self) -> bool {
        self.clean_dead_nodes();
        self.command_service.dynamic_config().number_of_publishers() > 0
    }

    fn transport(
        &self,
        what: &'static str,
        e: impl std::error::Error + Send + Sync + 'static,
    ) -> PortsError {
        PortsError::Transport {
            instance: self.instance.clone(),
            what,
            source: boxed(e),
        }
    }

    /// Remove resources of dead nodes (a killed controller) so a new one can connect.
    pub fn clean_dead_nodes(&self) -> usize {
        isolation::clean_dead_nodes(self.node.config())
    }
}
