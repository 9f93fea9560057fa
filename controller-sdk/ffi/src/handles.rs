//! The objects behind the C API's opaque handles, and their safe operations. The C functions
//! in [`crate::exports`] only check pointers and call these.

use crate::status::{CraneStatus, Failure};
use crane_controller_sdk::connection::{ConnectOptions, PlantConnection, Role};
use crane_controller_sdk::fault_injection::{ControlError, PlantControl};
use crane_controller_sdk::wire::control::control_kind;
use crane_controller_sdk::wire::{ControlRequest, ControlResponse, ControllerCommand, PlantState};
use std::path::Path;
use std::time::Duration;

/// A connection to one plant instance (C: `crane_connection *`, from `crane_connect`, freed by
/// `crane_disconnect`). Use it from one thread at a time.
pub struct CraneConnection {
    conn: PlantConnection,
}

/// A client of a plant's control service (C: `crane_control *`, from `crane_control_connect`,
/// freed by `crane_control_disconnect`). Use it from one thread at a time.
pub struct CraneControl {
    control: PlantControl,
}

impl CraneConnection {
    /// Connect to `instance` as controller or observer, waiting up to `timeout` for the plant.
    pub fn connect(
        instance: &str,
        root: Option<&Path>,
        timeout: Duration,
        role: Role,
    ) -> Result<Self, Failure> {
        let opts = ConnectOptions {
            role,
            connect_timeout: timeout,
            root_path: root.map(Path::to_path_buf),
        };
        Ok(Self {
            conn: PlantConnection::connect(instance, &opts)?,
        })
    }

    /// The SDK connection.
    pub fn inner(&self) -> &PlantConnection {
        &self.conn
    }

    /// The newest state not yet received, waiting up to `timeout` (in the instance's wait mode:
    /// spinning, or sleeping on the state event).
    pub fn receive(&self, timeout: Duration) -> Result<PlantState, Failure> {
        Ok(self.conn.receive(timeout)?)
    }

    /// The newest state not yet received, if any, without waiting.
    pub fn try_receive(&self) -> Result<Option<PlantState>, Failure> {
        Ok(self.conn.try_receive()?)
    }

    /// Send a command.
    pub fn send(&self, cmd: &ControllerCommand) -> Result<(), Failure> {
        Ok(self.conn.send(cmd)?)
    }
}

/// A control response carrying only the refusal's status (the SDK keeps nothing else of it).
fn refused_response(e: &ControlError) -> Option<ControlResponse> {
    match e {
        ControlError::Refused { status, .. } => Some(ControlResponse {
            status: *status,
            ..ControlResponse::default()
        }),
        ControlError::Location(_)
        | ControlError::Unsafe(_)
        | ControlError::PlantNotRunning { .. }
        | ControlError::NotAPlantService { .. }
        | ControlError::TooManyClients { .. }
        | ControlError::NoAnswer { .. }
        | ControlError::Transport { .. } => None,
    }
}

impl CraneControl {
    /// Connect to the control service of `instance`.
    pub fn connect(instance: &str, root: Option<&Path>) -> Result<Self, Failure> {
        Ok(Self {
            control: PlantControl::connect_in(root, instance)?,
        })
    }

    /// Send `request` and wait up to `timeout` for the answer. A refusal is a
    /// [`CraneStatus::Refused`] failure; `response` then holds the plant's status code.
    pub fn request(
        &self,
        request: &ControlRequest,
        timeout: Duration,
        response: &mut ControlResponse,
    ) -> Result<(), Failure> {
        match self.control.request(request, timeout) {
            Ok(r) => {
                *response = r;
                Ok(())
            }
            Err(e) => {
                if let Some(r) = refused_response(&e) {
                    *response = r;
                }
                Err(e.into())
            }
        }
    }

    /// A request of `kind` that needs no drive, time or values, answered within `timeout`.
    pub fn simple(
        &self,
        kind: u32,
        timeout: Duration,
        response: &mut ControlResponse,
    ) -> Result<(), Failure> {
        let request = ControlRequest {
            kind,
            at_sim_time_s: -1.0,
            ..ControlRequest::default()
        };
        self.request(&request, timeout, response)
    }
}

/// The kinds `crane_control_pause`, `_resume` and `_reset` send.
pub const PAUSE: u32 = control_kind::PAUSE;
/// See [`PAUSE`].
pub const RESUME: u32 = control_kind::RESUME;
/// See [`PAUSE`].
pub const RESET: u32 = control_kind::RESET;

/// A timeout in milliseconds from C.
pub fn millis(ms: u32) -> Duration {
    Duration::from_millis(u64::from(ms))
}

/// An instance name from C (checked by the SDK at connect).
pub fn instance_name(name: Option<&str>) -> Result<&str, Failure> {
    name.ok_or_else(|| Failure::new(CraneStatus::InvalidArgument, "the instance name is NULL"))
}
