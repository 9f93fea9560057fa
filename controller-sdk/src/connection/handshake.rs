//! One connect attempt: open the services, check their QoS, create the ports, read the plant's
//! information.

use super::{
    boxed, clean_dead_nodes, service_name_of, ConnectOptions, PlantConnection, Role, WaitMode,
    CREATING_THE_NODE,
};
use crate::error::{ConnectError, TransportError};
use crate::event_wait::PollableService;
use crate::isolation;
use crate::isolation::qos::{self, QosMismatch};
use crate::wire::{self, service_name, ControllerCommand, PlantInfo, PlantState};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use iceoryx2::service::port_factory::PortFactory;
use iceoryx2::service::Service;
use std::time::{Duration, Instant};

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

impl<S: PollableService> PlantConnection<S> {
    pub(super) fn connect_once(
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
}
