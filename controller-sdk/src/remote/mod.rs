//! A remote controller's connection: the plant runs on another machine, where
//! `crane-plant bridge` mirrors its instance on Zenoh (cargo feature `zenoh`). The same
//! [`crate::Controller`] runs on it through [`crate::controller::run_on`]; the bytes are the
//! shared-memory payloads', so a lockstep run is the same, bit for bit.
//!
//! Connecting declares the controller's liveliness token, then claims the instance with a
//! `connect` query: the bridge accepts the first claimant and refuses any other controller
//! while the claimant's token lives (as a local second controller is refused). The bridge
//! drops its command port when the token goes away (the process died, the network failed),
//! so the plant sees the controller gone exactly as for a local one.

pub mod config;
pub mod keys;

use crate::clock::monotonic_ns;
use crate::error::{ConnectError, ReceiveError, SendError, TransportError};
use crate::transport::ControllerTransport;
use crate::wire::bytes::{self, info_from_bytes};
use crate::wire::{qos, ControllerCommand, PlantInfo, PlantState};
use config::{session_config, SessionRole};
use std::cell::Cell;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use zenoh::handlers::{FifoChannelHandler, RingChannel, RingChannelHandler};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

/// Options of [`RemoteConnection::connect`].
#[derive(Debug, Clone, PartialEq)]
pub struct RemoteOptions {
    /// The bridge's (or a router's) Zenoh endpoint, e.g. `tcp/192.0.2.10:7447`.
    pub endpoint: String,
    /// How long to try to reach the bridge and claim the instance [wall time].
    pub connect_timeout: Duration,
    /// A Zenoh configuration file laid under the endpoint (`--zenoh-config`).
    pub zenoh_config: Option<PathBuf>,
}

impl RemoteOptions {
    /// The endpoint, a 5 s connect timeout, no configuration file.
    pub fn new(endpoint: &str) -> Self {
        Self {
            endpoint: endpoint.to_string(),
            connect_timeout: Duration::from_secs(5),
            zenoh_config: None,
        }
    }
}

/// A live remote connection to one plant instance, as its controller.
pub struct RemoteConnection {
    instance: String,
    id: String,
    info: PlantInfo,
    states: Subscriber<RingChannelHandler<Sample>>,
    released: Subscriber<FifoChannelHandler<Sample>>,
    commands: Publisher<'static>,
    // A state the bridge sent twice (it repeats the latest one to a new claimant) is
    // delivered once: (period index, publish stamp) of the last one delivered.
    last: Cell<Option<(u64, u64)>>,
    _token: LivelinessToken,
    // Declared last: the ports close before the session.
    _session: Session,
}

fn boxed(e: impl Into<TransportError>) -> TransportError {
    e.into()
}

impl RemoteConnection {
    /// Reach the bridge of `instance` through `opts.endpoint` and claim the instance. A bridge
    /// (or plant) that is not up yet is retried until `opts.connect_timeout`.
    pub fn connect(instance: &str, opts: &RemoteOptions) -> Result<Self, ConnectError> {
        crate::wire::check_instance_name(instance).map_err(crate::wire::LocationError::from)?;
        let inst = instance.to_string();
        let network = |what: &'static str| {
            let inst = inst.clone();
            move |e: TransportError| ConnectError::Network {
                instance: inst,
                what,
                source: e,
            }
        };
        let deadline = Instant::now() + opts.connect_timeout;
        let config = session_config(
            SessionRole::Client,
            opts.zenoh_config.as_deref(),
            &[],
            std::slice::from_ref(&opts.endpoint),
        )
        .map_err(|e| network("configuring the session")(boxed(e)))?;
        // A client session fails at once when nothing listens on the endpoint: retried.
        let session = loop {
            match zenoh::open(config.clone()).wait() {
                Ok(s) => break s,
                Err(_) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(100))
                }
                Err(_) => {
                    return Err(ConnectError::BridgeNotFound {
                        instance: inst,
                        endpoint: opts.endpoint.clone(),
                        waited: opts.connect_timeout,
                    })
                }
            }
        };
        let id = session.zid().to_string();
        let token = session
            .liveliness()
            .declare_token(keys::controller_token(instance, &id))
            .wait()
            .map_err(network("declaring the liveliness token"))?;
        // Declared before the claim: the bridge repeats the latest state to a new claimant.
        let states = session
            .declare_subscriber(keys::state(instance))
            .with(RingChannel::new(qos::STATE_BUFFER))
            .wait()
            .map_err(network("subscribing to the states"))?;
        let released = session
            .declare_subscriber(keys::released(instance, &id))
            .wait()
            .map_err(network("subscribing to the release notice"))?;
        let commands = session
            .declare_publisher(keys::command(instance, &id))
            .congestion_control(CongestionControl::Block)
            .priority(Priority::RealTime)
            .express(true)
            .wait()
            .map_err(network("declaring the command publisher"))?;
        let info = claim(&session, instance, &id, &opts.endpoint, deadline)?;
        Ok(Self {
            instance: inst,
            id,
            info,
            states,
            released,
            commands,
            last: Cell::new(None),
            _token: token,
            _session: session,
        })
    }

    /// The instance name.
    pub fn instance(&self) -> &str {
        &self.instance
    }

    /// This controller's id on the network (its Zenoh id; the bridge names it in refusals).
    pub fn id(&self) -> &str {
        &self.id
    }

    /// The newest state received since the last call, if any; `Released` once the bridge
    /// released this controller and no state is left to read (the plant's final state comes
    /// before the notice that follows it).
    pub fn try_receive(&self) -> Result<Option<PlantState>, ReceiveError> {
        let mut newest = None;
        while let Some(sample) = self
            .states
            .try_recv()
            .map_err(|e| self.network("receiving a state", e))?
        {
            newest = Some(sample);
        }
        if let Some(sample) = newest {
            if let Some(state) = self.accept(&sample)? {
                return Ok(Some(state));
            }
        }
        self.check_released()?;
        Ok(None)
    }

    fn accept(&self, sample: &Sample) -> Result<Option<PlantState>, ReceiveError> {
        let state = bytes::state_from_bytes(&sample.payload().to_bytes()).map_err(|source| {
            ReceiveError::InvalidPayload {
                instance: self.instance.clone(),
                source,
            }
        })?;
        let key = (state.period_index, state.publish_monotonic_ns);
        if self.last.replace(Some(key)) == Some(key) {
            return Ok(None);
        }
        Ok(Some(state))
    }

    fn check_released(&self) -> Result<(), ReceiveError> {
        if let Some(notice) = self
            .released
            .try_recv()
            .map_err(|e| self.network("receiving the release notice", e))?
        {
            return Err(ReceiveError::Released {
                instance: self.instance.clone(),
                reason: String::from_utf8_lossy(&notice.payload().to_bytes()).into_owned(),
            });
        }
        Ok(())
    }

    fn network(&self, what: &'static str, e: zenoh::Error) -> ReceiveError {
        ReceiveError::Network {
            instance: self.instance.clone(),
            what,
            source: e,
        }
    }
}

/// Ask the bridge for the instance until it accepts, refuses, or the deadline passes.
fn claim(
    session: &Session,
    instance: &str,
    id: &str,
    endpoint: &str,
    deadline: Instant,
) -> Result<PlantInfo, ConnectError> {
    let inst = instance.to_string();
    let started = Instant::now();
    let mut plant_down = false;
    loop {
        let left = deadline
            .saturating_duration_since(Instant::now())
            .max(Duration::from_millis(200));
        let replies = session
            .get(keys::connect(instance))
            .payload(id.to_string())
            .timeout(left.min(Duration::from_secs(1)))
            .wait()
            .map_err(|e| ConnectError::Network {
                instance: inst.clone(),
                what: "sending the connect query",
                source: e,
            })?;
        while let Ok(reply) = replies.recv() {
            match reply.result() {
                Ok(sample) => {
                    return info_from_bytes(&sample.payload().to_bytes()).map_err(|e| {
                        ConnectError::ProtocolMismatch {
                            instance: inst.clone(),
                            detail: e.to_string(),
                        }
                    })
                }
                Err(err) => {
                    let text = String::from_utf8_lossy(&err.payload().to_bytes()).into_owned();
                    let (code, message) = text.split_once(": ").unwrap_or(("", text.as_str()));
                    match code {
                        keys::refusal::ALREADY_CONTROLLED => {
                            return Err(ConnectError::AlreadyControlled {
                                instance: inst,
                                holders: message.to_string(),
                            })
                        }
                        keys::refusal::PLANT_NOT_RUNNING => plant_down = true,
                        _ => {
                            return Err(ConnectError::Refused {
                                instance: inst,
                                reason: text,
                            })
                        }
                    }
                }
            }
        }
        if Instant::now() >= deadline {
            return Err(if plant_down {
                ConnectError::PlantNotRunning { instance: inst }
            } else {
                ConnectError::BridgeNotFound {
                    instance: inst,
                    endpoint: endpoint.to_string(),
                    waited: started.elapsed(),
                }
            });
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

impl ControllerTransport for RemoteConnection {
    fn info(&self) -> &PlantInfo {
        &self.info
    }

    fn receive(&self, timeout: Duration) -> Result<PlantState, ReceiveError> {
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
            // Wakes as soon as a state comes; the slices let a release notice through.
            let slice = (timeout - waited).min(Duration::from_millis(50));
            if let Some(sample) = self
                .states
                .recv_timeout(slice)
                .map_err(|e| self.network("waiting for a state", e))?
            {
                // Newer ones that came meanwhile win.
                let mut newest = sample;
                while let Some(newer) = self
                    .states
                    .try_recv()
                    .map_err(|e| self.network("receiving a state", e))?
                {
                    newest = newer;
                }
                if let Some(s) = self.accept(&newest)? {
                    return Ok(s);
                }
            }
        }
    }

    fn send(&self, cmd: &ControllerCommand) -> Result<(), SendError> {
        let mut cmd = *cmd;
        if cmd.send_monotonic_ns == 0 {
            cmd.send_monotonic_ns = monotonic_ns();
        }
        self.commands
            .put(bytes::as_bytes(&cmd).to_vec())
            .wait()
            .map_err(|e| SendError::Network {
                instance: self.instance.clone(),
                what: "sending a command",
                source: e,
            })
    }
}
