//! Errors a controller author can act on, one enum per operation.

use crate::wire::InvalidInstanceName;
use std::time::Duration;

/// Why [`crate::PlantConnection::connect`] failed.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    /// The instance name is not valid.
    #[error(transparent)]
    InvalidInstance(#[from] InvalidInstanceName),
    /// No plant serves this instance (start `crane-plant serve --instance NAME` first).
    #[error("no plant is running on instance {instance:?} (start `crane-plant serve --instance {instance}`)")]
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
    /// Another controller already commands this instance.
    #[error("instance {instance:?} is already controlled by another controller; only one may command a plant")]
    AlreadyControlled {
        /// Instance name.
        instance: String,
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
    #[error("iceoryx2 failure on instance {instance:?} while receiving: {detail}")]
    Transport {
        /// Instance name.
        instance: String,
        /// iceoryx2's error.
        detail: String,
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
    #[error("iceoryx2 failure on instance {instance:?} while sending: {detail}")]
    Transport {
        /// Instance name.
        instance: String,
        /// iceoryx2's error.
        detail: String,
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
