//! Taking the instance: check and lock it, remove leftovers, create every service and port.

use super::failure::{control_failure, event_failure, pubsub_failure};
use super::{boxed, name, Opener, PlantPorts, PortsError, OPEN_BOUND};
use crane_controller_sdk::isolation::qos;
use crane_controller_sdk::isolation::{self, InstanceLock, Leave};
use crane_controller_sdk::wire::{
    self, qos as contract, service_name, ControlRequest, ControlResponse, ControllerCommand,
    PlantInfo, PlantState,
};
use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::PortFactory;
use std::path::Path;
use std::time::{Duration, Instant};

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

/// How long a start waits for the instance lock before the instance counts as served by
/// another plant: the last client out of an instance holds it for the few milliseconds it takes
/// to remove the instance's files ([`isolation::leave`]).
pub const LOCK_WAIT: Duration = Duration::from_millis(500);

/// Take `<root>/<instance>.lock` (in the checked, private root directory) for the plant's
/// lifetime, waiting at most [`LOCK_WAIT`]; `Ok(None)` when another plant holds it.
fn take_lock(root: &Path, instance: &str) -> Result<Option<InstanceLock>, PortsError> {
    let path = isolation::lock_path(root, instance);
    let deadline = Instant::now() + LOCK_WAIT;
    let mut said = false;
    loop {
        match InstanceLock::try_take(&path) {
            Ok(Some(lock)) => return Ok(Some(lock)),
            Ok(None) if Instant::now() < deadline => {
                if !std::mem::replace(&mut said, true) {
                    eprintln!(
                        "crane-plant: instance {instance:?}: waiting up to {} ms for the instance \
                         lock {} (held by a process leaving the instance, which removes its \
                         files, or by a plant serving it)",
                        LOCK_WAIT.as_millis(),
                        path.display()
                    );
                }
                std::thread::sleep(Duration::from_millis(5));
            }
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
}
