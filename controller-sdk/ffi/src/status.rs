//! Status codes of the C API and the thread-local message of the last failure.

use crane_controller_sdk::error::{ConnectError, ReceiveError, RunError, SendError};
use crane_controller_sdk::fault_injection::ControlError;
use crane_controller_sdk::isolation::InstanceCheckError;
use std::cell::RefCell;
use std::ffi::{c_char, CString};

/// What a `crane_*` function returns: `CRANE_STATUS_OK` (0), or why it failed. After a failure
/// `crane_last_error_message()` says what happened, in words, on the calling thread.
#[repr(i32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CraneStatus {
    /// Success.
    Ok = 0,
    /// A null pointer, a string that is not UTF-8, an invalid instance name or root path.
    InvalidArgument = 1,
    /// No plant serves the instance (within the connect timeout).
    PlantNotRunning = 2,
    /// Another controller already commands the instance (only one may).
    AlreadyControlled = 3,
    /// The plant speaks another protocol version, or its services were not created by a plant
    /// of this version.
    Incompatible = 4,
    /// The instance's root path or shared memory is not safe to use (another user's, writable
    /// by others), or opening it hung.
    UnsafeInstance = 5,
    /// As many readers or control clients as the contract allows are connected.
    TooManyClients = 6,
    /// Nothing came within the timeout (no state: the plant stopped, crashed or hangs; no
    /// answer to a control request; no plant information at connect).
    Timeout = 7,
    /// An observer connection cannot send commands.
    NotAController = 8,
    /// The plant refused a control request (the response's `status` says why).
    Refused = 9,
    /// Any other failure of the shared-memory transport (iceoryx2).
    Transport = 10,
    /// A bug in the SDK: a Rust panic was caught at the C boundary.
    Panic = 11,
}

impl CraneStatus {
    /// Every status, in code order.
    pub fn all() -> [CraneStatus; 12] {
        [
            Self::Ok,
            Self::InvalidArgument,
            Self::PlantNotRunning,
            Self::AlreadyControlled,
            Self::Incompatible,
            Self::UnsafeInstance,
            Self::TooManyClients,
            Self::Timeout,
            Self::NotAController,
            Self::Refused,
            Self::Transport,
            Self::Panic,
        ]
    }

    /// The C name of the code, as a NUL-terminated static string.
    pub fn name(self) -> &'static std::ffi::CStr {
        match self {
            Self::Ok => c"CRANE_STATUS_OK",
            Self::InvalidArgument => c"CRANE_STATUS_INVALID_ARGUMENT",
            Self::PlantNotRunning => c"CRANE_STATUS_PLANT_NOT_RUNNING",
            Self::AlreadyControlled => c"CRANE_STATUS_ALREADY_CONTROLLED",
            Self::Incompatible => c"CRANE_STATUS_INCOMPATIBLE",
            Self::UnsafeInstance => c"CRANE_STATUS_UNSAFE_INSTANCE",
            Self::TooManyClients => c"CRANE_STATUS_TOO_MANY_CLIENTS",
            Self::Timeout => c"CRANE_STATUS_TIMEOUT",
            Self::NotAController => c"CRANE_STATUS_NOT_A_CONTROLLER",
            Self::Refused => c"CRANE_STATUS_REFUSED",
            Self::Transport => c"CRANE_STATUS_TRANSPORT",
            Self::Panic => c"CRANE_STATUS_PANIC",
        }
    }
}

/// A failed operation: its code and its message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Failure {
    /// The code returned to C.
    pub status: CraneStatus,
    /// What happened, with the chain of causes.
    pub message: String,
}

impl Failure {
    /// A failure with this code and message.
    pub fn new(status: CraneStatus, message: impl Into<String>) -> Self {
        Self {
            status,
            message: message.into(),
        }
    }

    /// A failure from an error and its sources ("error: source: source").
    pub fn from_error(status: CraneStatus, e: &dyn std::error::Error) -> Self {
        let mut message = e.to_string();
        let mut source = e.source();
        while let Some(s) = source {
            message.push_str(": ");
            message.push_str(&s.to_string());
            source = s.source();
        }
        Self::new(status, message)
    }
}

impl From<ConnectError> for Failure {
    fn from(e: ConnectError) -> Self {
        let status = match &e {
            ConnectError::Location(_) | ConnectError::Unsafe(InstanceCheckError::Location(_)) => {
                CraneStatus::InvalidArgument
            }
            ConnectError::Unsafe(_) => CraneStatus::UnsafeInstance,
            ConnectError::PlantNotRunning { .. } => CraneStatus::PlantNotRunning,
            ConnectError::ProtocolMismatch { .. }
            | ConnectError::IncompatibleService { .. }
            | ConnectError::NotAPlantService { .. } => CraneStatus::Incompatible,
            ConnectError::AlreadyControlled { .. } => CraneStatus::AlreadyControlled,
            ConnectError::TooManyReaders { .. } => CraneStatus::TooManyClients,
            ConnectError::NoPlantInfo { .. } => CraneStatus::Timeout,
            ConnectError::EventSocket { .. } | ConnectError::Transport { .. } => {
                CraneStatus::Transport
            }
            // Remote connections (Zenoh) are not part of the C API; mapped for completeness.
            ConnectError::BridgeNotFound { .. } => CraneStatus::PlantNotRunning,
            ConnectError::Refused { .. } => CraneStatus::Refused,
            ConnectError::Network { .. } => CraneStatus::Transport,
        };
        Self::from_error(status, &e)
    }
}

impl From<ReceiveError> for Failure {
    fn from(e: ReceiveError) -> Self {
        let status = match &e {
            ReceiveError::PlantGone { .. } => CraneStatus::Timeout,
            ReceiveError::Transport { .. }
            | ReceiveError::InvalidPayload { .. }
            | ReceiveError::Network { .. } => CraneStatus::Transport,
            ReceiveError::Released { .. } => CraneStatus::Timeout,
        };
        Self::from_error(status, &e)
    }
}

impl From<SendError> for Failure {
    fn from(e: SendError) -> Self {
        let status = match &e {
            SendError::NotAController { .. } => CraneStatus::NotAController,
            SendError::Transport { .. } | SendError::Network { .. } => CraneStatus::Transport,
        };
        Self::from_error(status, &e)
    }
}

impl From<RunError> for Failure {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Connect(e) => e.into(),
            RunError::Receive(e) => e.into(),
            RunError::Send(e) => e.into(),
        }
    }
}

impl From<ControlError> for Failure {
    fn from(e: ControlError) -> Self {
        let status = match &e {
            ControlError::Location(_) | ControlError::Unsafe(InstanceCheckError::Location(_)) => {
                CraneStatus::InvalidArgument
            }
            ControlError::Unsafe(_) => CraneStatus::UnsafeInstance,
            ControlError::PlantNotRunning { .. } => CraneStatus::PlantNotRunning,
            ControlError::NotAPlantService { .. } => CraneStatus::Incompatible,
            ControlError::TooManyClients { .. } => CraneStatus::TooManyClients,
            ControlError::Refused { .. } => CraneStatus::Refused,
            ControlError::NoAnswer { .. } => CraneStatus::Timeout,
            ControlError::Transport { .. } => CraneStatus::Transport,
        };
        Self::from_error(status, &e)
    }
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// Keep `failure`'s message as this thread's last error and return its code.
pub fn record(failure: Failure) -> CraneStatus {
    // An interior NUL cannot come from our messages; replaced rather than lost if it did.
    let text = CString::new(failure.message.replace('\0', "\u{fffd}")).unwrap_or_default();
    LAST_ERROR.with(|m| *m.borrow_mut() = text);
    failure.status
}

/// The code of a result, recording the message of a failure.
pub fn status_of(result: Result<(), Failure>) -> CraneStatus {
    match result {
        Ok(()) => CraneStatus::Ok,
        Err(f) => record(f),
    }
}

/// This thread's last error message (empty before the first failure). The pointer stays valid
/// until the next failing call on this thread.
pub fn last_message() -> *const c_char {
    LAST_ERROR.with(|m| m.borrow().as_ptr())
}

/// A caught panic's payload as text.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_string());
    format!("internal error in the crane-hil SDK (a bug, please report it): {what}")
}
