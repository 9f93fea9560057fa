//! The plant's control service from a test script or tool: pause, resume, reset, and fault
//! injection now or at a simulated time.

use crate::connection::{guard_instance, service_name_of};
use crate::error::TransportError;
use crate::isolation::qos::{self, QosMismatch};
use crate::isolation::{self, InstanceCheckError};
use crate::wire::control::{control_kind as kind, control_status};
use crate::wire::{self, service_name, ControlRequest, ControlResponse};
use iceoryx2::port::client::Client;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use iceoryx2::service::port_factory::client::ClientCreateError;
use iceoryx2::service::port_factory::PortFactory;
use std::path::Path;
use std::time::{Duration, Instant};

/// How long opening the control service may take before it counts as hung.
pub const CONNECT_BOUND: Duration = Duration::from_secs(2);

type Ipc = ipc::Service;

/// Why a control request failed.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// The instance name or root path is invalid.
    #[error(transparent)]
    Location(#[from] wire::LocationError),
    /// The instance's root path or shared memory is not safe to use, or opening it hung.
    #[error(transparent)]
    Unsafe(#[from] InstanceCheckError),
    /// No plant serves this instance.
    #[error("no plant is running on instance {instance:?} (check --instance, and --root-path / CRANE_HIL_ROOT if the plant uses one)")]
    PlantNotRunning {
        /// Instance name.
        instance: String,
    },
    /// The control service was created by something that is not a plant of this version.
    #[error("instance {instance:?} has a control service that no crane-plant of this version created (stop the process that created it and restart the plant)")]
    NotAPlantService {
        /// Instance name.
        instance: String,
        /// The setting that differs.
        #[source]
        source: QosMismatch,
    },
    /// As many control clients as the contract allows are connected.
    #[error("instance {instance:?} has already the maximum number of control clients; end one and try again")]
    TooManyClients {
        /// Instance name.
        instance: String,
    },
    /// The plant refused the request.
    #[error("plant on instance {instance:?} refused the request (status {status}: {reason})")]
    Refused {
        /// Instance name.
        instance: String,
        /// `control_status` code.
        status: u32,
        /// What it means.
        reason: &'static str,
    },
    /// No answer within the timeout.
    #[error("plant on instance {instance:?} did not answer within {waited:?}")]
    NoAnswer {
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
}

fn reason(status: u32) -> &'static str {
    match status {
        control_status::UNKNOWN_KIND => "unknown request kind",
        control_status::BAD_DRIVE => "drive must be 0 (slewing) or 1 (derricking)",
        control_status::BAD_VALUE => "a value is not finite or out of range",
        control_status::SCHEDULE_FULL => "too many requests scheduled (cancel some first)",
        control_status::BEYOND_RUN => "the time is after the end of the run",
        control_status::BUSY => "too many immediate requests wait for the next period",
        control_status::UNKNOWN_ID => "no scheduled request has that id",
        _ => "unknown status",
    }
}

/// A client of one plant's control service.
pub struct PlantControl {
    instance: String,
    client: Client<Ipc, ControlRequest, (), ControlResponse, ()>,
    _node: Node<Ipc>,
    // After the node: the last one out removes the instance's files (isolation::leave).
    _leave: isolation::Leave,
}

impl PlantControl {
    /// Connect to the control service of `instance` under the default root path.
    pub fn connect(instance: &str) -> Result<Self, ControlError> {
        Self::connect_in(None, instance)
    }

    /// Connect to the control service of `instance` under `root_dir(root)`; opening is bounded
    /// by [`CONNECT_BOUND`]. Only opens: a missing service is `PlantNotRunning`.
    pub fn connect_in(root: Option<&Path>, instance: &str) -> Result<Self, ControlError> {
        let inst = instance.to_string();
        let not_running = || ControlError::PlantNotRunning {
            instance: inst.clone(),
        };
        let config =
            guard_instance(root, instance, Some(CONNECT_BOUND))?.ok_or_else(not_running)?;
        let transport = |what, source| ControlError::Transport {
            instance: inst.clone(),
            what,
            source,
        };
        // Declared before the node, so that it runs after the node is dropped, on a failure
        // here too (no plant: the last one out removes the instance's files).
        let leave = isolation::Leave::client(root, instance);
        let node = isolation::create_node(instance, &config)
            .map_err(|e| transport("creating the node", Box::new(e)))?;
        let service = node
            .service_builder(&service_name_of(service_name::CONTROL))
            .request_response::<ControlRequest, ControlResponse>()
            .open()
            .map_err(|e| match e {
                RequestResponseOpenError::DoesNotExist => not_running(),
                other => transport("opening the control service", Box::new(other)),
            })?;
        qos::check_control(service.static_config()).map_err(|source| {
            ControlError::NotAPlantService {
                instance: inst.clone(),
                source,
            }
        })?;
        let client = service.client_builder().create().map_err(|e| match e {
            ClientCreateError::ExceedsMaxSupportedClients => ControlError::TooManyClients {
                instance: inst.clone(),
            },
            other => transport("creating the control client", Box::new(other)),
        })?;
        Ok(Self {
            instance: inst,
            client,
            _node: node,
            _leave: leave,
        })
    }

    /// Send a request and wait for the plant's answer (it answers within a control period
    /// while running, within a few ms while it waits for a controller).
    pub fn request(
        &self,
        r: &ControlRequest,
        timeout: Duration,
    ) -> Result<ControlResponse, ControlError> {
        let resp = self.exchange(r, timeout)?;
        if resp.status != control_status::ACCEPTED {
            return Err(ControlError::Refused {
                instance: self.instance.clone(),
                status: resp.status,
                reason: reason(resp.status),
            });
        }
        Ok(resp)
    }

    /// Send a request and return the plant's answer whatever its status (what
    /// `crane-plant bridge` forwards to remote clients).
    pub fn exchange(
        &self,
        r: &ControlRequest,
        timeout: Duration,
    ) -> Result<ControlResponse, ControlError> {
        let transport = |what, source| ControlError::Transport {
            instance: self.instance.clone(),
            what,
            source,
        };
        let pending = self
            .client
            .send_copy(*r)
            .map_err(|e| transport("sending a request", Box::new(e)))?;
        let start = Instant::now();
        loop {
            if let Some(resp) = pending
                .receive()
                .map_err(|e| transport("receiving the answer", Box::new(e)))?
            {
                return Ok(*resp);
            }
            if start.elapsed() > timeout {
                return Err(ControlError::NoAnswer {
                    instance: self.instance.clone(),
                    waited: timeout,
                });
            }
            std::thread::sleep(Duration::from_micros(100));
        }
    }

    fn send(
        &self,
        kind: u32,
        drive: u32,
        at: Option<f64>,
        v: [f64; 3],
    ) -> Result<ControlResponse, ControlError> {
        let r = ControlRequest {
            kind,
            drive,
            at_sim_time_s: at.unwrap_or(-1.0),
            value1: v[0],
            value2: v[1],
            value3: v[2],
        };
        self.request(&r, Duration::from_secs(2))
    }

    /// Pause the simulation.
    pub fn pause(&self) -> Result<ControlResponse, ControlError> {
        self.send(kind::PAUSE, 0, None, [0.0; 3])
    }

    /// Resume the simulation.
    pub fn resume(&self) -> Result<ControlResponse, ControlError> {
        self.send(kind::RESUME, 0, None, [0.0; 3])
    }

    /// Reset to the initial state.
    pub fn reset(&self) -> Result<ControlResponse, ControlError> {
        self.send(kind::RESET, 0, None, [0.0; 3])
    }

    /// Change the load mass \[kg\] now or at simulated time `at` \[s\].
    pub fn load_mass(&self, at: Option<f64>, kg: f64) -> Result<ControlResponse, ControlError> {
        self.send(kind::LOAD_MASS, 0, at, [kg, 0.0, 0.0])
    }

    /// Wind: torque on the slewing part [N·m], radial and tangential force on the load \[N\].
    pub fn wind(
        &self,
        at: Option<f64>,
        torque: f64,
        radial: f64,
        tangential: f64,
    ) -> Result<ControlResponse, ControlError> {
        self.send(kind::WIND, 0, at, [torque, radial, tangential])
    }

    /// Open (or restore) inverter phase a of `drive` (0 slewing, 1 derricking).
    pub fn phase_loss(
        &self,
        drive: u32,
        at: Option<f64>,
        open: bool,
    ) -> Result<ControlResponse, ControlError> {
        self.send(
            kind::PHASE_LOSS,
            drive,
            at,
            [f64::from(u8::from(open)), 0.0, 0.0],
        )
    }

    /// Set the DC-link voltage of `drive` \[V\].
    pub fn dc_link(
        &self,
        drive: u32,
        at: Option<f64>,
        volts: f64,
    ) -> Result<ControlResponse, ControlError> {
        self.send(kind::DC_LINK, drive, at, [volts, 0.0, 0.0])
    }

    /// Encoder of `drive`: mode 0 healthy, 1 frozen, 2 noisy with `sigma_rad`.
    pub fn encoder(
        &self,
        drive: u32,
        at: Option<f64>,
        mode: u32,
        sigma_rad: f64,
    ) -> Result<ControlResponse, ControlError> {
        self.send(kind::ENCODER, drive, at, [f64::from(mode), sigma_rad, 0.0])
    }

    /// Current-sensor offsets of `drive` on phases a and b \[A\].
    pub fn current_offset(
        &self,
        drive: u32,
        at: Option<f64>,
        a: f64,
        b: f64,
    ) -> Result<ControlResponse, ControlError> {
        self.send(kind::CURRENT_OFFSET, drive, at, [a, b, 0.0])
    }

    /// Clear every injected fault.
    pub fn clear_faults(&self, at: Option<f64>) -> Result<ControlResponse, ControlError> {
        self.send(kind::CLEAR_FAULTS, 0, at, [0.0; 3])
    }
}

impl PlantControl {
    /// Cancel the scheduled request with this id (`request_id` of its response), or every
    /// scheduled request when `id` is `None`.
    pub fn cancel(&self, id: Option<u32>) -> Result<ControlResponse, ControlError> {
        self.send(
            kind::CANCEL,
            0,
            None,
            [f64::from(id.unwrap_or(0)), 0.0, 0.0],
        )
    }
}
