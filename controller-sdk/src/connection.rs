//! Connecting to a plant instance: read its information, receive states, send commands.

use crate::clock::monotonic_ns;
use crate::error::{ConnectError, ReceiveError, SendError};
use crate::wire::{self, service_name, ControllerCommand, PlantInfo, PlantState};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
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
    /// How long to wait for the plant's information at connect [wall time].
    pub connect_timeout: Duration,
}

impl Default for ConnectOptions {
    fn default() -> Self {
        Self {
            role: Role::Controller,
            connect_timeout: Duration::from_secs(2),
        }
    }
}

type Ipc = ipc::Service;

/// A live connection to one plant instance.
pub struct PlantConnection {
    instance: String,
    info: PlantInfo,
    wait: WaitMode,
    state: Subscriber<Ipc, PlantState, ()>,
    state_event: Listener<Ipc>,
    command: Option<(Publisher<Ipc, ControllerCommand, ()>, Notifier<Ipc>)>,
    // Declared last: ports are dropped before the node.
    node: Node<Ipc>,
}

/// The iceoryx2 service name of one of the contract's names.
pub(crate) fn service_name_of(name: &str) -> ServiceName {
    name.try_into()
        .expect("service names of the wire contract are valid")
}

impl PlantConnection {
    /// Connect to the plant instance `instance`. A plant that is not (yet) running is waited
    /// for up to `opts.connect_timeout`, so controller and plant can start in either order.
    pub fn connect(instance: &str, opts: &ConnectOptions) -> Result<Self, ConnectError> {
        let deadline = Instant::now() + opts.connect_timeout;
        loop {
            match Self::connect_once(instance, opts, deadline) {
                Err(ConnectError::PlantNotRunning { .. }) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(20));
                }
                other => return other,
            }
        }
    }

    fn connect_once(
        instance: &str,
        opts: &ConnectOptions,
        deadline: Instant,
    ) -> Result<Self, ConnectError> {
        let config = wire::instance_config(instance)?;
        let inst = instance.to_string();
        let transport = |what: &'static str, e: &dyn std::fmt::Debug| ConnectError::Transport {
            instance: inst.clone(),
            what,
            detail: format!("{e:?}"),
        };
        let node = NodeBuilder::new()
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(|e| transport("node creation", &e))?;
        let open_err = |e: PublishSubscribeOpenError| match e {
            PublishSubscribeOpenError::DoesNotExist => ConnectError::PlantNotRunning {
                instance: inst.clone(),
            },
            PublishSubscribeOpenError::IncompatibleTypes
            | PublishSubscribeOpenError::VersionMismatch
            | PublishSubscribeOpenError::InvalidTypeDefinition => ConnectError::ProtocolMismatch {
                instance: inst.clone(),
                detail: format!("{e:?}: the plant speaks another protocol version"),
            },
            other => transport("opening a service", &other),
        };
        let event_err = |e: EventOpenError| match e {
            EventOpenError::DoesNotExist => ConnectError::PlantNotRunning {
                instance: inst.clone(),
            },
            other => transport("opening an event", &other),
        };

        let info_service = node
            .service_builder(&service_name_of(service_name::INFO))
            .publish_subscribe::<PlantInfo>()
            .open()
            .map_err(open_err)?;
        let state_service = node
            .service_builder(&service_name_of(service_name::STATE))
            .publish_subscribe::<PlantState>()
            .open()
            .map_err(open_err)?;
        let state_event = node
            .service_builder(&service_name_of(service_name::STATE))
            .event()
            .open()
            .map_err(event_err)?;

        // The command publisher first: a second controller must be refused before it touches
        // anything else.
        let command = match opts.role {
            Role::Observer => None,
            Role::Controller => {
                let service = node
                    .service_builder(&service_name_of(service_name::COMMAND))
                    .publish_subscribe::<ControllerCommand>()
                    .open()
                    .map_err(open_err)?;
                let publisher = service.publisher_builder().create().map_err(|e| match e {
                    PublisherCreateError::ExceedsMaxSupportedPublishers => {
                        ConnectError::AlreadyControlled {
                            instance: inst.clone(),
                        }
                    }
                    other => transport("creating the command publisher", &other),
                })?;
                let notifier = node
                    .service_builder(&service_name_of(service_name::COMMAND))
                    .event()
                    .open()
                    .map_err(event_err)?
                    .notifier_builder()
                    .create()
                    .map_err(|e| transport("creating the command notifier", &e))?;
                Some((publisher, notifier))
            }
        };

        let info_sub = info_service
            .subscriber_builder()
            .create()
            .map_err(|e| transport("creating the info subscriber", &e))?;
        let state = state_service
            .subscriber_builder()
            .create()
            .map_err(|e| transport("creating the state subscriber", &e))?;
        let state_event = state_event
            .listener_builder()
            .create()
            .map_err(|e| transport("creating the state listener", &e))?;

        let info = loop {
            match info_sub.receive() {
                Ok(Some(sample)) => break *sample,
                Ok(None) => {}
                Err(e) => return Err(transport("receiving the plant information", &e)),
            }
            if Instant::now() >= deadline {
                return Err(ConnectError::NoPlantInfo {
                    instance: inst.clone(),
                    waited: opts.connect_timeout,
                });
            }
            std::thread::sleep(Duration::from_micros(200));
        };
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
            state_event,
            command,
            node,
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

    /// The newest state received since the last call, if any (older buffered ones are skipped).
    pub fn try_receive(&self) -> Result<Option<PlantState>, ReceiveError> {
        let mut newest = None;
        loop {
            match self.state.receive() {
                Ok(Some(sample)) => newest = Some(*sample),
                Ok(None) => return Ok(newest),
                Err(e) => {
                    return Err(ReceiveError::Transport {
                        instance: self.instance.clone(),
                        detail: format!("{e:?}"),
                    })
                }
            }
        }
    }

    /// Wait for the next state for at most `timeout`; `PlantGone` when none comes.
    pub fn receive(&self, timeout: Duration) -> Result<PlantState, ReceiveError> {
        let start = Instant::now();
        loop {
            if let Some(s) = self.try_receive()? {
                return Ok(s);
            }
            let waited = start.elapsed();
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
                            detail: format!("{e:?}"),
                        }
                    })?;
                }
            }
        }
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
        let transport = |e: &dyn std::fmt::Debug| SendError::Transport {
            instance: self.instance.clone(),
            detail: format!("{e:?}"),
        };
        let sample = publisher.loan_uninit().map_err(|e| transport(&e))?;
        sample
            .write_payload(cmd)
            .send()
            .map_err(|e| transport(&e))?;
        if self.wait == WaitMode::Event {
            notifier.notify().map_err(|e| transport(&e))?;
        }
        Ok(())
    }

    /// The iceoryx2 node (for advanced use).
    pub fn node(&self) -> &Node<Ipc> {
        &self.node
    }
}
