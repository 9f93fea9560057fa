//! Errors a controller author can act on, one enum per operation. iceoryx2's own error is kept
//! as the `source` of each variant that wraps one.

use crate::isolation::qos::QosMismatch;
use crate::isolation::InstanceCheckError;
use crate::wire::LocationError;
use std::time::Duration;

/// An iceoryx2 (or, remote, Zenoh) error kept as the source of ours.
pub type TransportError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Why [`crate::PlantConnection::connect`] failed.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    /// The instance name or root path is not valid.
    #[error(transparent)]
    Location(#[from] LocationError),
    /// The instance's root path or shared memory is not safe to use, or opening it hung.
    #[error(transparent)]
    Unsafe(#[from] InstanceCheckError),
    /// No plant serves this instance (start `crane-plant serve --instance NAME` first).
    #[error("no plant is running on instance {instance:?} (start `crane-plant serve --instance {instance}`, with the same --root-path / CRANE_HIL_ROOT if you set one)")]
    PlantNotRunning {
        /// Instance name.
        instance: String,
    },
    /// The plant speaks another protocol version or payload layout.
    #[error("plant on instance {instance:?} is incompatible: {detail}")]
    ProtocolMismatch {
        /// Instance name.
        instance: String,
        /// What differs.
        detail: String,
    },
    /// A service cannot be opened: another protocol or iceoryx2 version, or a corrupt segment.
    #[error("service {service:?} of instance {instance:?} cannot be opened: it was created by another protocol or iceoryx2 version, or its shared memory is corrupt; stop the plant and its clients, remove the instance's files and start the plant again")]
    IncompatibleService {
        /// Instance name.
        instance: String,
        /// Service name.
        service: &'static str,
        /// iceoryx2's error.
        #[source]
        source: TransportError,
    },
    /// A service has settings no plant of this version creates: something else created it.
    #[error("instance {instance:?} has a service that no crane-plant of this version created (a process that is not the plant created it first: stop that process and restart the plant)")]
    NotAPlantService {
        /// Instance name.
        instance: String,
        /// The setting that differs.
        #[source]
        source: QosMismatch,
    },
    /// Another controller already commands this instance.
    #[error("instance {instance:?} is already controlled by another controller ({holders}); only one may command a plant: stop it, or connect as an observer")]
    AlreadyControlled {
        /// Instance name.
        instance: String,
        /// Live processes on the instance.
        holders: String,
    },
    /// The instance has as many readers of a service as the contract allows.
    #[error("instance {instance:?} has already the maximum number of readers of {service:?}; close a monitor or recorder and connect again")]
    TooManyReaders {
        /// Instance name.
        instance: String,
        /// Service name.
        service: &'static str,
    },
    /// The state event's unix socket could not be created (its path is too long?).
    #[error("cannot listen on the state event of instance {instance:?} in {dir}: unix socket paths are limited to 108 bytes and this one needs about {len}; use a shorter --root-path or instance name")]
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
    /// The services exist but the plant published no information in time.
    #[error("plant on instance {instance:?} published no plant information within {waited:?} (is it starting or hung?)")]
    NoPlantInfo {
        /// Instance name.
        instance: String,
        /// How long we waited.
        waited: Duration,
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
    /// Remote: no `crane-plant bridge` of the instance answered through the endpoint.
    #[error("no crane-plant bridge of instance {instance:?} answered through {endpoint} within {waited:?} (start `crane-plant bridge --instance {instance}` on the plant's machine, and check the endpoint)")]
    BridgeNotFound {
        /// Instance name.
        instance: String,
        /// The Zenoh endpoint connected to.
        endpoint: String,
        /// How long we asked.
        waited: Duration,
    },
    /// Remote: the bridge refused this controller for another reason than a controller
    /// already holding the instance (that is [`ConnectError::AlreadyControlled`]).
    #[error("the bridge of instance {instance:?} refused this controller: {reason}")]
    Refused {
        /// Instance name.
        instance: String,
        /// The bridge's reason.
        reason: String,
    },
    /// Remote: a Zenoh failure (opening the session, declaring a key).
    #[error("Zenoh failure on instance {instance:?} while {what}")]
    Network {
        /// Instance name.
        instance: String,
        /// What was being done.
        what: &'static str,
        /// Zenoh's error.
        #[source]
        source: TransportError,
    },
}

/// Why receiving a state failed.
#[derive(Debug, thiserror::Error)]
pub enum ReceiveError {
    /// No state within the timeout: the plant has stopped, crashed or hangs.
    #[error("plant on instance {instance:?} is gone: no state for {waited:?}")]
    PlantGone {
        /// Instance name.
        instance: String,
        /// How long we waited.
        waited: Duration,
    },
    /// An iceoryx2 failure.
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
    /// Remote: the bridge sent bytes that are not a state.
    #[error("the bridge of instance {instance:?} sent an invalid state")]
    InvalidPayload {
        /// Instance name.
        instance: String,
        /// What is wrong with it.
        #[source]
        source: crate::wire::bytes::PayloadError,
    },
    /// Remote: the bridge released this controller (it fell silent, or the plant went away):
    /// its commands no longer reach the plant.
    #[error("the bridge of instance {instance:?} released this controller: {reason}")]
    Released {
        /// Instance name.
        instance: String,
        /// The bridge's reason.
        reason: String,
    },
    /// Remote: a Zenoh failure.
    #[error("Zenoh failure on instance {instance:?} while {what}")]
    Network {
        /// Instance name.
        instance: String,
        /// What was being done.
        what: &'static str,
        /// Zenoh's error.
        #[source]
        source: TransportError,
    },
}

/// Why sending a command failed.
#[derive(Debug, thiserror::Error)]
pub enum SendError {
    /// The connection is an observer's.
    #[error("connection to instance {instance:?} is an observer and cannot send commands")]
    NotAController {
        /// Instance name.
        instance: String,
    },
    /// An iceoryx2 failure.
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
    /// Remote: a Zenoh failure.
    #[error("Zenoh failure on instance {instance:?} while {what}")]
    Network {
        /// Instance name.
        instance: String,
        /// What was being done.
        what: &'static str,
        /// Zenoh's error.
        #[source]
        source: TransportError,
    },
}

/// Why a controller run ended with an error.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Connecting failed.
    #[error(transparent)]
    Connect(#[from] ConnectError),
    /// Receiving failed (including the plant being gone).
    #[error(transparent)]
    Receive(#[from] ReceiveError),
    /// Sending failed.
    #[error(transparent)]
    Send(#[from] SendError),
}
