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
use crane_controller_sdk::isolation::qos::{self, QosMismatch};
use crane_controller_sdk::isolation::{self, InstanceCheckError, InstanceLock, Leave};
use crane_controller_sdk::wire::{
    self, qos as contract, service_name, ControlRequest, ControlResponse, ControllerCommand,
    PlantInfo, PlantState,
};
use iceoryx2::port::listener::{Listener, ListenerCreateError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::PortFactory;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

mod failure;

use failure::{control_failure, event_failure, pubsub_failure, Failure};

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

/// Remove event sockets (`<prefix>*.event`) left in the instance root by a process that died
/// between creating a listener and registering it, which no dead-node cleanup can find. Call
/// only while holding the instance lock with no live node on the instance.
fn remove_orphan_event_sockets(root: Option<&Path>, instance: &str) {
    let dir = wire::instance_root_in(root, instance);
    let prefix = wire::instance_prefix(instance);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(&prefix)
            && name.ends_with(".event")
            && std::fs::remove_file(e.path()).is_ok()
        {
            eprintln!("crane-plant: removed the orphaned event socket {dir}{name}");
        }
    }
}

fn boxed(e: impl std::error::Error + Send + Sync + 'static) -> TransportError {
    Box::new(e)
}

/// How long a start waits for the instance lock before the instance counts as served by
/// another plant: the last client out of an instance holds it for the few milliseconds it takes
/// to remove the instance's files ([`isolation::leave`]).
pub const LOCK_WAIT: Duration = Duration::from_millis(500);

/// Take `<root>/<instance>.lock` (in the checked, private root directory) for the plant's
/// lifetime, waiting at most [`LOCK_WAIT`]; `Ok(None)` when another plant holds it.
fn take_lock(root: &Path, instance: &str) -> Result<Option<InstanceLock>, PortsError> {
    let path = isolation::lock_path(root, instance);
    let deadline = Instant::now() + LOCK_WAIT;
    loop {
        match InstanceLock::try_take(&path) {
            Ok(Some(lock)) => return Ok(Some(lock)),
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(5)),
            Ok(None) => return Ok(None),
            Err(e) => {
                return Err(PortsError::Lock {
                    instance: instance.to_string(),
                    path: e.path,
                    source: e.source,
                })
            }
        }
    }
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
    /// Take the instance under the default root path: see [`PlantPorts::open_in`].
    pub fn open(instance: &str, info: &PlantInfo, notify: bool) -> Result<Self, PortsError> {
        Self::open_in(None, instance, info, notify)
    }

    /// Take the instance under `root_dir(root)`: check and lock it, remove leftovers nobody
    /// uses, open or create every service with exactly the contract's QoS, create the ports and
    /// publish the plant information. `notify` selects event mode (notify each state).
    pub fn open_in(
        root: Option<&Path>,
        instance: &str,
        info: &PlantInfo,
        notify: bool,
    ) -> Result<Self, PortsError> {
        let config = wire::instance_config_in(root, instance)?;
        isolation::check_root(root, instance, true)?;
        let already = |config: &Config| PortsError::AlreadyServed {
            instance: instance.to_string(),
            holders: isolation::describe_nodes(&isolation::live_nodes(config)),
        };
        let lock = take_lock(&wire::root_dir(root), instance)?.ok_or_else(|| already(&config))?;
        // From here on a refused start leaves the instance as a clean exit does.
        let leave = Leave::holding(lock, root, instance);
        // The last client out may have removed the instance directory before we locked.
        isolation::check_root(root, instance, true)?;
        for file in isolation::check_segments(instance)? {
            eprintln!("crane-plant: removed the empty shared-memory segment /dev/shm/{file}");
        }
        let leftovers = isolation::segments(instance)
            .iter()
            .any(|s| !s.file.ends_with(".global_mgmt"));
        if leftovers && isolation::live_nodes(&config).is_empty() {
            // Holding the lock with no live process on the instance: every service segment is
            // a leftover of crashed runs (possibly corrupt); start from scratch. (A clean
            // instance has only its node counter, which clients may be using to start.)
            let _ = wire::remove_instance_files_in(root, instance);
            isolation::check_root(root, instance, true)?;
        }
        if isolation::live_nodes(&config).is_empty() {
            remove_orphan_event_sockets(root, instance);
        }
        isolation::probe(instance, &config, OPEN_BOUND)?;
        isolation::clean_dead_nodes(&config);
        let o = Opener {
            instance,
            config: &config,
        };
        let node = isolation::create_node(instance, &config)
            .map_err(|e| o.transport("creating the node", boxed(e)))?;

        let state_service = node
            .service_builder(&name(service_name::STATE))
            .publish_subscribe::<PlantState>()
            .max_publishers(contract::STATE_MAX_PUBLISHERS)
            .max_subscribers(contract::STATE_MAX_SUBSCRIBERS)
            .history_size(contract::STATE_HISTORY)
            .subscriber_max_buffer_size(contract::STATE_BUFFER)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| o.failed(service_name::STATE, pubsub_failure(&e), e))?;
        o.check(qos::check_state(state_service.static_config()))?;
        // The single state publisher is what makes a plant the plant of this instance.
        let state = state_service
            .publisher_builder()
            .create()
            .map_err(|e| match e {
                PublisherCreateError::ExceedsMaxSupportedPublishers => already(&config),
                other => o.transport("creating the state publisher", boxed(other)),
            })?;
        let state_event_service = node
            .service_builder(&name(service_name::STATE))
            .event()
            .max_notifiers(contract::EVENT_MAX_NOTIFIERS)
            .max_listeners(contract::EVENT_MAX_LISTENERS)
            .open_or_create()
            .map_err(|e| o.failed(service_name::STATE, event_failure(&e), e))?;
        o.check(qos::check_event(
            service_name::STATE,
            state_event_service.static_config(),
        ))?;
        let state_event = state_event_service
            .notifier_builder()
            .create()
            .map_err(|e| o.transport("creating the state notifier", boxed(e)))?;
        let command_service = node
            .service_builder(&name(service_name::COMMAND))
            .publish_subscribe::<ControllerCommand>()
            .max_publishers(contract::COMMAND_MAX_PUBLISHERS)
            .max_subscribers(contract::COMMAND_MAX_SUBSCRIBERS)
            .history_size(contract::COMMAND_HISTORY)
            .subscriber_max_buffer_size(contract::COMMAND_BUFFER)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| o.failed(service_name::COMMAND, pubsub_failure(&e), e))?;
        o.check(qos::check_command(command_service.static_config()))?;
        let command = command_service
            .subscriber_builder()
            .create()
            .map_err(|e| o.transport("creating the command subscriber", boxed(e)))?;
        let command_event_service = node
            .service_builder(&name(service_name::COMMAND))
            .event()
            .max_notifiers(contract::EVENT_MAX_NOTIFIERS)
            .max_listeners(contract::EVENT_MAX_LISTENERS)
            .open_or_create()
            .map_err(|e| o.failed(service_name::COMMAND, event_failure(&e), e))?;
        o.check(qos::check_event(
            service_name::COMMAND,
            command_event_service.static_config(),
        ))?;
        let command_event =
            command_event_service
                .listener_builder()
                .create()
                .map_err(|e| match e {
                    ListenerCreateError::ResourceCreationFailed => PortsError::EventSocket {
                        instance: instance.to_string(),
                        dir: wire::instance_root_in(root, instance),
                        len: wire::location::event_socket_path_len(root, instance),
                        source: boxed(e),
                    },
                    other => o.transport("creating the command listener", boxed(other)),
                })?;
        let info_service = node
            .service_builder(&name(service_name::INFO))
            .publish_subscribe::<PlantInfo>()
            .max_publishers(contract::INFO_MAX_PUBLISHERS)
            .max_subscribers(contract::INFO_MAX_SUBSCRIBERS)
            .history_size(contract::INFO_HISTORY)
            .subscriber_max_buffer_size(contract::INFO_BUFFER)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| o.failed(service_name::INFO, pubsub_failure(&e), e))?;
        o.check(qos::check_info(info_service.static_config()))?;
        let info_pub = info_service
            .publisher_builder()
            .create()
            .map_err(|e| match e {
                PublisherCreateError::ExceedsMaxSupportedPublishers => already(&config),
                other => o.transport("creating the info publisher", boxed(other)),
            })?;
        let control_service = node
            .service_builder(&name(service_name::CONTROL))
            .request_response::<ControlRequest, ControlResponse>()
            .max_servers(contract::CONTROL_MAX_SERVERS)
            .max_clients(contract::CONTROL_MAX_CLIENTS)
            .open_or_create()
            .map_err(|e| o.failed(service_name::CONTROL, control_failure(&e), e))?;
        o.check(qos::check_control(control_service.static_config()))?;
        let control = control_service
            .server_builder()
            .create()
            .map_err(|e| o.transport("creating the control server", boxed(e)))?;
        let ports = Self {
            instance: instance.to_string(),
            notify,
            state,
            state_event,
            command_service,
            command,
            command_event,
            info: info_pub,
            control,
            node,
            _leave: leave,
        };
        ports.publish_info(info)?;
        Ok(ports)
    }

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
    /// stamp [ns].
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

    /// Remove resources of dead nodes (a killed controller) so a new one can connect.
    pub fn clean_dead_nodes(&self) -> usize {
        isolation::clean_dead_nodes(self.node.config())
    }
}
