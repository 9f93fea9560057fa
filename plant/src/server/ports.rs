//! The plant's iceoryx2 ports of one instance: created at start (stale resources of a crashed
//! earlier run removed first), released on drop.

use crane_controller_sdk::wire::{
    self, qos, service_name, ControlRequest, ControlResponse, ControllerCommand, PlantInfo,
    PlantState,
};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use std::time::Duration;

type Ipc = ipc::Service;

/// Why the plant could not take its instance.
#[derive(Debug, thiserror::Error)]
pub enum PortsError {
    /// The instance name is invalid.
    #[error(transparent)]
    Instance(#[from] wire::InvalidInstanceName),
    /// Another live plant serves the instance.
    #[error("instance {instance:?} is already served by another running plant")]
    AlreadyServed {
        /// Instance name.
        instance: String,
    },
    /// The services exist with an incompatible layout (another protocol version is running).
    #[error("instance {instance:?} has services of another protocol version: {detail}")]
    Incompatible {
        /// Instance name.
        instance: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// Any other iceoryx2 failure.
    #[error("iceoryx2 failure on instance {instance:?} while {what}: {detail}")]
    Transport {
        /// Instance name.
        instance: String,
        /// What was being done.
        what: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
}

/// The plant's ports.
pub struct PlantPorts {
    instance: String,
    notify: bool,
    state: Publisher<Ipc, PlantState, ()>,
    state_event: Notifier<Ipc>,
    command: Subscriber<Ipc, ControllerCommand, ()>,
    command_service:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, ControllerCommand, ()>,
    command_event: Listener<Ipc>,
    info: Publisher<Ipc, PlantInfo, ()>,
    control: Server<Ipc, ControlRequest, (), ControlResponse, ()>,
    // Last: ports drop before the node.
    node: Node<Ipc>,
}

fn name(n: &str) -> ServiceName {
    n.try_into()
        .expect("service names of the wire contract are valid")
}

/// Remove what dead nodes of this instance left behind. Returns the number of dead nodes.
fn clean_dead_nodes(config: &Config) -> usize {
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

impl PlantPorts {
    /// Take the instance: clean stale resources, open or create every service, create the ports
    /// and publish the plant information. `notify` selects event mode (notify each state).
    pub fn open(instance: &str, info: &PlantInfo, notify: bool) -> Result<Self, PortsError> {
        let config = wire::instance_config(instance)?;
        let inst = instance.to_string();
        let transport = |what: &'static str, e: &dyn std::fmt::Debug| PortsError::Transport {
            instance: inst.clone(),
            what,
            detail: format!("{e:?}"),
        };
        std::fs::create_dir_all(wire::instance_root(instance))
            .map_err(|e| transport("creating the instance directory", &e))?;
        clean_dead_nodes(&config);
        let node = NodeBuilder::new()
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(|e| transport("creating the node", &e))?;
        let incompatible = |e: &dyn std::fmt::Debug| PortsError::Incompatible {
            instance: inst.clone(),
            detail: format!("{e:?}"),
        };

        let state_service = node
            .service_builder(&name(service_name::STATE))
            .publish_subscribe::<PlantState>()
            .max_publishers(qos::STATE_MAX_PUBLISHERS)
            .max_subscribers(qos::STATE_MAX_SUBSCRIBERS)
            .history_size(qos::STATE_HISTORY)
            .subscriber_max_buffer_size(qos::STATE_BUFFER)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| incompatible(&e))?;
        // The single state publisher is what makes a plant the plant of this instance.
        let state = state_service
            .publisher_builder()
            .create()
            .map_err(|e| match e {
                PublisherCreateError::ExceedsMaxSupportedPublishers => PortsError::AlreadyServed {
                    instance: inst.clone(),
                },
                other => transport("creating the state publisher", &other),
            })?;
        let state_event = node
            .service_builder(&name(service_name::STATE))
            .event()
            .max_notifiers(qos::EVENT_MAX_NOTIFIERS)
            .max_listeners(qos::EVENT_MAX_LISTENERS)
            .open_or_create()
            .map_err(|e| incompatible(&e))?
            .notifier_builder()
            .create()
            .map_err(|e| transport("creating the state notifier", &e))?;
        let command_service = node
            .service_builder(&name(service_name::COMMAND))
            .publish_subscribe::<ControllerCommand>()
            .max_publishers(qos::COMMAND_MAX_PUBLISHERS)
            .max_subscribers(qos::COMMAND_MAX_SUBSCRIBERS)
            .history_size(0)
            .subscriber_max_buffer_size(qos::COMMAND_BUFFER)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| incompatible(&e))?;
        let command = command_service
            .subscriber_builder()
            .create()
            .map_err(|e| transport("creating the command subscriber", &e))?;
        let command_event = node
            .service_builder(&name(service_name::COMMAND))
            .event()
            .max_notifiers(qos::EVENT_MAX_NOTIFIERS)
            .max_listeners(qos::EVENT_MAX_LISTENERS)
            .open_or_create()
            .map_err(|e| incompatible(&e))?
            .listener_builder()
            .create()
            .map_err(|e| transport("creating the command listener", &e))?;
        let info_pub = node
            .service_builder(&name(service_name::INFO))
            .publish_subscribe::<PlantInfo>()
            .max_publishers(1)
            .max_subscribers(qos::INFO_MAX_SUBSCRIBERS)
            .history_size(1)
            .subscriber_max_buffer_size(1)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| incompatible(&e))?
            .publisher_builder()
            .create()
            .map_err(|e| transport("creating the info publisher", &e))?;
        let control = node
            .service_builder(&name(service_name::CONTROL))
            .request_response::<ControlRequest, ControlResponse>()
            .max_servers(1)
            .max_clients(qos::CONTROL_MAX_CLIENTS)
            .open_or_create()
            .map_err(|e| incompatible(&e))?
            .server_builder()
            .create()
            .map_err(|e| transport("creating the control server", &e))?;
        let ports = Self {
            instance: inst,
            notify,
            state,
            state_event,
            command,
            command_service,
            command_event,
            info: info_pub,
            control,
            node,
        };
        ports.publish_info(info)?;
        Ok(ports)
    }

    fn transport(&self, what: &'static str, e: &dyn std::fmt::Debug) -> PortsError {
        PortsError::Transport {
            instance: self.instance.clone(),
            what,
            detail: format!("{e:?}"),
        }
    }

    /// Publish (again) the plant information.
    pub fn publish_info(&self, info: &PlantInfo) -> Result<(), PortsError> {
        let s = self
            .info
            .loan_uninit()
            .map_err(|e| self.transport("loaning info", &e))?;
        s.write_payload(*info)
            .send()
            .map_err(|e| self.transport("sending info", &e))?;
        Ok(())
    }

    /// Publish a state stamped with its send time and, in event mode, notify. Returns the
    /// stamp [ns].
    #[inline]
    pub fn publish_state(&self, state: &PlantState) -> Result<u64, PortsError> {
        let s = self
            .state
            .loan_uninit()
            .map_err(|e| self.transport("loaning a state", &e))?;
        let mut st = *state;
        st.publish_monotonic_ns = crate::rt::monotonic_ns();
        s.write_payload(st)
            .send()
            .map_err(|e| self.transport("sending a state", &e))?;
        if self.notify {
            self.state_event
                .notify()
                .map_err(|e| self.transport("notifying a state", &e))?;
        }
        Ok(st.publish_monotonic_ns)
    }

    /// Take the next command off the queue, if any.
    #[inline]
    pub fn next_command(&self) -> Result<Option<ControllerCommand>, PortsError> {
        match self.command.receive() {
            Ok(Some(s)) => Ok(Some(*s)),
            Ok(None) => Ok(None),
            Err(e) => Err(self.transport("receiving a command", &e)),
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
            .map_err(|e| self.transport("receiving a control request", &e))?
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
            .map_err(|e| self.transport("waiting on the command event", &e))?;
        Ok(())
    }

    /// Deliver history to subscribers that connected since the last call (a controller that
    /// joins while the plant waits gets the current state).
    pub fn refresh_connections(&self) {
        let _ = self.state.update_connections();
        let _ = self.info.update_connections();
    }

    /// Whether a controller holds the command port: dead nodes' resources are removed first,
    /// so a killed controller reads as gone. Costs tens of µs (it lists the nodes).
    pub fn controller_connected(&self) -> bool {
        use iceoryx2::service::port_factory::PortFactory as _;
        self.clean_dead_nodes();
        self.command_service.dynamic_config().number_of_publishers() > 0
    }

    /// Remove resources of dead nodes (a killed controller) so a new one can connect.
    pub fn clean_dead_nodes(&self) -> usize {
        clean_dead_nodes(self.node.config())
    }
}
