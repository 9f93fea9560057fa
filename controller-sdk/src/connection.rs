//! Connecting to a plant instance: read its information, receive states, send commands.

use crate::clock::monotonic_ns;
use crate::error::{ConnectError, ReceiveError, SendError, TransportError};
use crate::event_wait::PollableService;
use crate::isolation::qos::{self, QosMismatch};
use crate::isolation::{self, InstanceCheckError};
use crate::wire::{self, service_name, ControllerCommand, PlantInfo, PlantState};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::listener::{Listener, ListenerCreateError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use iceoryx2::service::port_factory::PortFactory;
use iceoryx2::service::Service;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How to wait for the next state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitMode {
    /// Busy-poll the state subscriber (lowest latency, one core busy).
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

/// The first state publisher listed on the service (the plant's: it has one slot).
fn first_publisher<S: Service>(
    service: &iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, PlantState, ()>,
) -> Option<UniquePublisherId> {
    let mut first = None;
    service.dynamic_config().list_publishers(|p| {
        first = Some(p.publisher_id);
        CallbackProgression::Stop
    });
    first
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

/// Whether an open failure is what a crashed run's leftover segments look like (a version
/// that is no version, a corrupted state), not a service of another protocol.
fn leftover_of_a_crash(e: &(dyn std::error::Error + Send + Sync + 'static)) -> bool {
    matches!(
        e.downcast_ref::<PublishSubscribeOpenError>(),
        Some(
            PublishSubscribeOpenError::VersionMismatch
                | PublishSubscribeOpenError::ServiceInCorruptedState
        )
    ) || matches!(
        e.downcast_ref::<EventOpenError>(),
        Some(EventOpenError::VersionMismatch | EventOpenError::ServiceInCorruptedState)
    )
}

fn boxed(e: impl std::error::Error + Send + Sync + 'static) -> TransportError {
    Box::new(e)
}

impl PlantConnection {
    /// Connect to the plant instance `instance`. A plant that is not (yet) running is waited
    /// for up to `opts.connect_timeout`, so controller and plant can start in either order.
    pub fn connect(instance: &str, opts: &ConnectOptions) -> Result<Self, ConnectError> {
        Self::connect_as(instance, opts)
    }
}

impl PlantConnection<ipc_threadsafe::Service> {
    /// [`PlantConnection::connect`] with thread-safe ports: the connection may be moved to and
    /// shared with other threads (the bridge sends commands from Zenoh's receive callback).
    pub fn connect_threadsafe(instance: &str, opts: &ConnectOptions) -> Result<Self, ConnectError> {
        Self::connect_as(instance, opts)
    }
}

impl<S: PollableService> PlantConnection<S> {
    fn connect_as(instance: &str, opts: &ConnectOptions) -> Result<Self, ConnectError> {
        let deadline = Instant::now() + opts.connect_timeout;
        let root = opts.root_path.as_deref();
        let mut probed = false;
        loop {
            let bound = (!probed).then(|| deadline.saturating_duration_since(Instant::now()));
            let attempt = match guard_instance(root, instance, bound)? {
                None => Err(ConnectError::PlantNotRunning {
                    instance: instance.to_string(),
                }),
                Some(config) => {
                    probed = true;
                    Self::connect_once(instance, &config, opts, deadline)
                }
            };
            // A node creation can fail while a starting plant removes a crashed run's
            // leftovers: retried like a plant that is not running yet.
            match attempt {
                Err(ConnectError::PlantNotRunning { .. }) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(20));
                }
                Err(ConnectError::Transport { what, .. })
                    if what == CREATING_THE_NODE && Instant::now() < deadline =>
                {
                    std::thread::sleep(Duration::from_millis(20));
                }
                // A crashed run's garbled service segments read as another version or as
                // corrupt until the starting plant has removed them: retried until the
                // deadline, then reported as they are.
                Err(ConnectError::IncompatibleService { ref source, .. })
                    if leftover_of_a_crash(source.as_ref()) && Instant::now() < deadline =>
                {
                    std::thread::sleep(Duration::from_millis(20));
                }
                // No plant came: a node this connect created found an instance that nobody
                // uses any more (a plant that ended under an observer); the last one out
                // removes its files.
                Err(e @ ConnectError::PlantNotRunning { .. }) => {
                    isolation::leave(root, instance, None);
                    return Err(e);
                }
                other => return other,
            }
        }
    }

    fn connect_once(
        instance: &str,
        config: &iceoryx2::config::Config,
        opts: &ConnectOptions,
        deadline: Instant,
    ) -> Result<Self, ConnectError> {
        let inst = instance.to_string();
        let transport = |what: &'static str, source: TransportError| ConnectError::Transport {
            instance: inst.clone(),
            what,
            source,
        };
        let node = isolation::create_node_of::<S>(instance, config)
            .map_err(|e| transport(CREATING_THE_NODE, boxed(e)))?;
        let open_err = |service: &'static str| {
            let inst = inst.clone();
            move |e: PublishSubscribeOpenError| match e {
                PublishSubscribeOpenError::DoesNotExist => {
                    ConnectError::PlantNotRunning { instance: inst }
                }
                PublishSubscribeOpenError::IncompatibleTypes
                | PublishSubscribeOpenError::VersionMismatch
                | PublishSubscribeOpenError::InvalidTypeDefinition
                | PublishSubscribeOpenError::UnableToAcquireTypeDefinition
                | PublishSubscribeOpenError::IncompatibleMessagingPattern
                | PublishSubscribeOpenError::ServiceInCorruptedState => {
                    ConnectError::IncompatibleService {
                        instance: inst,
                        service,
                        source: boxed(e),
                    }
                }
                other => ConnectError::Transport {
                    instance: inst,
                    what: "opening a service",
                    source: boxed(other),
                },
            }
        };
        let event_err = |service: &'static str| {
            let inst = inst.clone();
            move |e: EventOpenError| match e {
                EventOpenError::DoesNotExist => ConnectError::PlantNotRunning { instance: inst },
                EventOpenError::VersionMismatch
                | EventOpenError::IncompatibleMessagingPattern
                | EventOpenError::ServiceInCorruptedState => ConnectError::IncompatibleService {
                    instance: inst,
                    service,
                    source: boxed(e),
                },
                other => ConnectError::Transport {
                    instance: inst,
                    what: "opening an event",
                    source: boxed(other),
                },
            }
        };
        let not_plant = |source: QosMismatch| ConnectError::NotAPlantService {
            instance: inst.clone(),
            source,
        };

        let info_service = node
            .service_builder(&service_name_of(service_name::INFO))
            .publish_subscribe::<PlantInfo>()
            .open()
            .map_err(open_err(service_name::INFO))?;
        qos::check_info(info_service.static_config()).map_err(not_plant)?;
        let state_service = node
            .service_builder(&service_name_of(service_name::STATE))
            .publish_subscribe::<PlantState>()
            .open()
            .map_err(open_err(service_name::STATE))?;
        qos::check_state(state_service.static_config()).map_err(not_plant)?;
        let state_event = node
            .service_builder(&service_name_of(service_name::STATE))
            .event()
            .open()
            .map_err(event_err(service_name::STATE))?;

        // The command publisher first: a second controller must be refused before it touches
        // anything else.
        let command = match opts.role {
            Role::Observer => None,
            Role::Controller => {
                let service = node
                    .service_builder(&service_name_of(service_name::COMMAND))
                    .publish_subscribe::<ControllerCommand>()
                    .open()
                    .map_err(open_err(service_name::COMMAND))?;
                // Only a service with exactly one publisher slot keeps a second controller out.
                qos::check_command(service.static_config()).map_err(not_plant)?;
                let create = || service.publisher_builder().create();
                let publisher = match create() {
                    // A SIGKILLed controller's publisher counts until its node is cleaned up.
                    Err(PublisherCreateError::ExceedsMaxSupportedPublishers)
                        if clean_dead_nodes(config) > 0 =>
                    {
                        create()
                    }
                    other => other,
                }
                .map_err(|e| match e {
                    PublisherCreateError::ExceedsMaxSupportedPublishers => {
                        ConnectError::AlreadyControlled {
                            instance: inst.clone(),
                            holders: isolation::describe_nodes(&isolation::live_nodes(config)),
                        }
                    }
                    other => transport("creating the command publisher", boxed(other)),
                })?;
                let notifier = node
                    .service_builder(&service_name_of(service_name::COMMAND))
                    .event()
                    .open()
                    .map_err(event_err(service_name::COMMAND))?
                    .notifier_builder()
                    .create()
                    .map_err(|e| transport("creating the command notifier", boxed(e)))?;
                Some((publisher, notifier))
            }
        };

        let too_many = |service: &'static str| ConnectError::TooManyReaders {
            instance: inst.clone(),
            service,
        };
        let info_sub = info_service
            .subscriber_builder()
            .create()
            .map_err(|e| match e {
                SubscriberCreateError::ExceedsMaxSupportedSubscribers => {
                    too_many(service_name::INFO)
                }
                other => transport("creating the info subscriber", boxed(other)),
            })?;
        // A buffer of one with the service's safe overflow holds only the newest state: one
        // receive takes it, with no second look for a newer one on the round trip.
        let state = state_service
            .subscriber_builder()
            .buffer_size(1)
            .create()
            .map_err(|e| match e {
                SubscriberCreateError::ExceedsMaxSupportedSubscribers => {
                    too_many(service_name::STATE)
                }
                other => transport("creating the state subscriber", boxed(other)),
            })?;
        let state_event = state_event
            .listener_builder()
            .create()
            .map_err(|e| match e {
                ListenerCreateError::ExceedsMaxSupportedListeners => too_many(service_name::STATE),
                ListenerCreateError::ResourceCreationFailed => ConnectError::EventSocket {
                    instance: inst.clone(),
                    dir: wire::instance_root_in(opts.root_path.as_deref(), instance),
                    len: wire::location::event_socket_path_len(opts.root_path.as_deref(), instance),
                    source: boxed(e),
                },
                other => transport("creating the state listener", boxed(other)),
            })?;

        let info = loop {
            match info_sub.receive() {
                Ok(Some(sample)) => break *sample,
                Ok(None) => {}
                Err(e) => return Err(transport("receiving the plant information", boxed(e))),
            }
            if Instant::now() >= deadline {
                return Err(ConnectError::NoPlantInfo {
                    instance: inst.clone(),
                    waited: opts.connect_timeout,
                });
            }
            std::thread::sleep(Duration::from_micros(200));
        };
        // The plant that published the information is the one this connection follows: its
        // state publisher (the service has one slot).
        let plant_publisher = first_publisher(&state_service);
        if info.protocol_version != wire::PROTOCOL_VERSION {
            return Err(ConnectError::ProtocolMismatch {
                instance: inst,
                detail: format!(
                    "plant protocol version {}, this SDK speaks {}",
                    info.protocol_version,
                    wire::PROTOCOL_VERSION
                ),
            });
        }
        // The wait mode is the instance's: the plant notifies (and expects notifications) only
        // in event mode.
        let wait = if info.wait_mode == wire::wait_mode::EVENT {
            WaitMode::Event
        } else {
            WaitMode::Spin
        };
        Ok(Self {
            instance: inst,
            info,
            wait,
            state,
            state_service,
            state_event,
            command,
            plant_publisher,
            node,
            _leave: isolation::Leave::client(opts.root_path.as_deref(), instance),
        })
    }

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

    /// The newest state received since the last call, if any (older ones are not kept: the
    /// subscriber's buffer holds one state, the newest overwrites it).
    pub fn try_receive(&self) -> Result<Option<PlantState>, ReceiveError> {
        match self.state.receive() {
            Ok(sample) => Ok(sample.map(|s| *s)),
            Err(e) => Err(ReceiveError::Transport {
                instance: self.instance.clone(),
                what: "receiving a state",
                source: boxed(e),
            }),
        }
    }

    /// Wait for the next state for at most `timeout`; `PlantGone` when none comes. The queue is
    /// polled once more after the timeout expired: a controller that was itself stopped (SIGSTOP,
    /// a debugger) past its timeout finds the states the plant published meanwhile.
    pub fn receive(&self, timeout: Duration) -> Result<PlantState, ReceiveError> {
        let start = Instant::now();
        loop {
            let waited = start.elapsed();
            if let Some(s) = self.try_receive()? {
                return Ok(s);
            }
            if waited >= timeout {
                return Err(ReceiveError::PlantGone {
                    instance: self.instance.clone(),
                    waited,
                });
            }
            match self.wait {
                WaitMode::Spin => std::hint::spin_loop(),
                WaitMode::Event => {
                    let left = (timeout - waited).min(Duration::from_millis(10));
                    crate::event_wait::wait_for_event(&self.state_event, left).map_err(|e| {
                        ReceiveError::Transport {
                            instance: self.instance.clone(),
                            what: "waiting on the state event",
                            source: boxed(e),
                        }
                    })?;
                }
            }
        }
    }

    /// Sleep until the plant notifies a state or `timeout` passes (at most 10 ms per call); a
    /// plant that busy-polls notifies nothing, so then it returns at once. Says nothing about
    /// whether a state came: [`Self::try_receive`] tells (a state may also be waiting already).
    /// With thread-safe ports another thread may receive meanwhile.
    pub fn wait_for_state(&self, timeout: Duration) -> Result<(), ReceiveError> {
        if self.wait == WaitMode::Spin {
            return Ok(());
        }
        crate::event_wait::wait_for_event(&self.state_event, timeout.min(Duration::from_millis(10)))
            .map_err(|e| ReceiveError::Transport {
                instance: self.instance.clone(),
                what: "waiting on the state event",
                source: boxed(e),
            })
    }

    /// Send a command (and notify the plant's command event). Observers cannot send.
    pub fn send(&self, cmd: &ControllerCommand) -> Result<(), SendError> {
        let Some((publisher, notifier)) = &self.command else {
            return Err(SendError::NotAController {
                instance: self.instance.clone(),
            });
        };
        let mut cmd = *cmd;
        if cmd.send_monotonic_ns == 0 {
            cmd.send_monotonic_ns = monotonic_ns();
        }
        let transport = |what, source| SendError::Transport {
            instance: self.instance.clone(),
            what,
            source,
        };
        let sample = publisher
            .loan_uninit()
            .map_err(|e| transport("loaning a command", boxed(e)))?;
        sample
            .write_payload(cmd)
            .send()
            .map_err(|e| transport("sending a command", boxed(e)))?;
        if self.wait == WaitMode::Event {
            notifier
                .notify()
                .map_err(|e| transport("notifying the command event", boxed(e)))?;
        }
        Ok(())
    }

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

    /// The iceoryx2 node (for advanced use).
    pub fn node(&self) -> &Node<S> {
        &self.node
    }
}
