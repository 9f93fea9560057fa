//! Connecting: the plant waited for within the connect timeout, failed attempts retried.

use super::{guard_instance, ConnectOptions, PlantConnection, CREATING_THE_NODE};
use crate::error::ConnectError;
use crate::event_wait::PollableService;
use crate::isolation;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use std::time::{Duration, Instant};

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
}
