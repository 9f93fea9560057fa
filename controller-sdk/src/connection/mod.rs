//! Connecting to a plant instance: read its information, receive states, send commands.

mod connect;
mod handshake;
mod io;
mod liveness;

pub use liveness::clean_dead_nodes;

use crate::error::TransportError;
use crate::event_wait::PollableService;
use crate::isolation::{self, InstanceCheckError};
use crate::wire::{self, ControllerCommand, PlantInfo, PlantState};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::Service;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How to wait for the next state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitMode {
    /// Busy-poll the state subscriber (lowest latency, one core busy); after 50 µs without a
    /// state the poll yields its core between looks (a machine with more busy processes than
    /// cores).
    Spin,
    /// Sleep on the state event (frees the core, adds the wake-up latency).
    Event,
}

/// What kind of connection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The one controller of the instance: receives states and sends commands.
    Controller,
    /// A read-only observer (monitor, recorder): receives states, never commands.
    Observer,
}

/// Options of [`PlantConnection::connect`].
#[derive(Debug, Clone, PartialEq)]
pub struct ConnectOptions {
    /// Controller or observer.
    pub role: Role,
    /// How long to wait for the plant at connect [wall time]; it also bounds opening a corrupt
    /// instance, which iceoryx2 alone would wait for forever.
    pub connect_timeout: Duration,
    /// Root directory of the instances (`--root-path`); `None` follows [`wire::root_dir`]
    /// (`$CRANE_HIL_ROOT`, `$XDG_RUNTIME_DIR/crane-hil`, `/tmp/crane-hil-<uid>`).
    pub root_path: Option<PathBuf>,
}

impl Default for ConnectOptions {
    fn default() -> Self {
        Self {
            role: Role::Controller,
            connect_timeout: Duration::from_secs(2),
            root_path: None,
        }
    }
}

type Ipc = ipc::Service;

/// A live connection to one plant instance. `S` is the iceoryx2 service variant of its ports:
/// `ipc::Service` (the default; the ports stay on the thread that made them) or
/// `ipc_threadsafe::Service` ([`PlantConnection::connect_threadsafe`]: the connection is
/// `Send + Sync`, its ports guarded by mutexes). Both speak to the same plant.
pub struct PlantConnection<S: Service = Ipc> {
    instance: String,
    info: PlantInfo,
    wait: WaitMode,
    state: Subscriber<S, PlantState, ()>,
    state_service:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, PlantState, ()>,
    state_event: Listener<S>,
    command: Option<(Publisher<S, ControllerCommand, ()>, Notifier<S>)>,
    /// The state publisher of the plant connected to (`None`: none was listed at connect).
    plant_publisher: Option<UniquePublisherId>,
    // Ports are dropped before the node, the node before `_leave`, which then removes the
    // instance's files if this was the last node on it (isolation::leave).
    node: Node<S>,
    _leave: isolation::Leave,
}

/// The iceoryx2 service name of one of the contract's names.
pub(crate) fn service_name_of(name: &str) -> ServiceName {
    name.try_into()
        .expect("service names of the wire contract are valid")
}

/// What a node-creation failure says it was doing (retried within the connect timeout).
const CREATING_THE_NODE: &str = "creating the node";

/// The shortest bound of the helper-thread open, whatever the connect timeout.
const MIN_OPEN_BOUND: Duration = Duration::from_millis(250);

/// Check the instance (root path owned and private, shared memory ours, empty segments
/// removed) and, once per connect, open it on a helper thread bounded by `bound`.
/// `Ok(None)`: no plant has run under this root path.
pub(crate) fn guard_instance(
    root: Option<&Path>,
    instance: &str,
    bound: Option<Duration>,
) -> Result<Option<iceoryx2::config::Config>, InstanceCheckError> {
    let config = wire::instance_config_in(root, instance)?;
    if !isolation::check_root(root, instance, false)? {
        return Ok(None);
    }
    isolation::check_segments(instance)?;
    if let Some(bound) = bound {
        isolation::probe(instance, &config, bound.max(MIN_OPEN_BOUND))?;
    }
    Ok(Some(config))
}

fn boxed(e: impl std::error::Error + Send + Sync + 'static) -> TransportError {
    Box::new(e)
}

impl<S: PollableService> PlantConnection<S> {
    /// The instance name.
    pub fn instance(&self) -> &str {
        &self.instance
    }

    /// The plant's information, read at connect.
    pub fn info(&self) -> &PlantInfo {
        &self.info
    }

    /// The wait mode in use.
    pub fn wait_mode(&self) -> WaitMode {
        self.wait
    }

    /// The iceoryx2 node (for advanced use).
    pub fn node(&self) -> &Node<S> {
        &self.node
    }
}
