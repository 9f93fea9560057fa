//! `crane-plant bridge`: one instance's services mirrored on Zenoh, for a controller on another
//! machine (docs/scale-out.md; key space and encoding in docs/protocol.md). The bridge is a
//! local iceoryx2 client of the plant: an observer for states and information, and, while a
//! remote controller holds its claim, the instance's one command publisher on its behalf. The
//! local path pays nothing for it.
//!
//! Latency: the loop sleeps on the plant's state event (a plant run with `--wait event`
//! notifies every state) and puts each state on Zenoh as soon as it wakes; commands are sent to
//! the plant from Zenoh's receive callback ([`claim::CommandPath`]). Nothing spins, so on a
//! small machine the cores stay free for the plant, the Zenoh threads and the controller. A
//! plant that busy-polls (`--wait spin`) notifies nothing: then the loop polls, yielding while
//! states flow, sleeping 200 µs when idle.
//!
//! Safety: a command reaches the plant only once, only from the claimant, only when its bytes
//! are a valid command. When the claimant's liveliness token goes (the process died, the link
//! failed past the Zenoh lease) or, with `silence_timeout`, it stops answering, the bridge
//! drops its command publisher: the plant sees its controller gone, as for a local one. Nothing
//! is re-sent and nothing is kept alive.

mod claim;
mod control;
mod counters;

pub use counters::{Counters, CountersReport};

use claim::{Claims, CommandPath};
use counters::bump;
use crane_controller_sdk::connection::{ConnectOptions, PlantConnection, Role, WaitMode};
use crane_controller_sdk::error::{ConnectError, ReceiveError};
use crane_controller_sdk::remote::config::{session_config, SessionRole, ZenohConfigError};
use crane_controller_sdk::remote::keys;
use crane_controller_sdk::wire::bytes::as_bytes;
use crane_controller_sdk::wire::plant_to_controller::plant_flags;
use crane_controller_sdk::wire::PlantState;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::query::{Query, Queryable};
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

/// Options of a bridge run.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeOptions {
    /// Instance to mirror.
    pub instance: String,
    /// Root directory of the instances; `None` follows `wire::root_dir`.
    pub root_path: Option<PathBuf>,
    /// Zenoh endpoints to listen on (remote controllers connect here).
    pub listen: Vec<String>,
    /// Zenoh endpoints to connect to (a `zenohd` router).
    pub connect: Vec<String>,
    /// A Zenoh configuration file laid under the endpoints.
    pub zenoh_config: Option<PathBuf>,
    /// Release a claimant that owes the answer to a state for longer than this [wall time];
    /// `None` never does (a controller is then lost only with its liveliness token).
    pub silence_timeout: Option<Duration>,
    /// Exit when the plant goes away (else wait for it to come back and attach again).
    pub once: bool,
}

/// Why a bridge run failed.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The Zenoh configuration is not usable.
    #[error(transparent)]
    Config(#[from] ZenohConfigError),
    /// Zenoh failed (opening the session: an endpoint already in use?).
    #[error("Zenoh failure while {what}")]
    Zenoh {
        /// What was being done.
        what: &'static str,
        /// Zenoh's error.
        #[source]
        source: zenoh::Error,
    },
    /// The plant's instance cannot be used (not ours, corrupt, another protocol).
    #[error(transparent)]
    Plant(#[from] ConnectError),
}

/// Why the bridge released a claimant.
pub(crate) const RELEASE_PLANT_GONE: &str = "the plant went away";

/// The plant side of the bridge while a plant runs.
struct Attached {
    observer: PlantConnection,
    last_state: Option<PlantState>,
    checked_at: Instant,
}

/// The Zenoh side: declared once for the whole run.
struct Zenoh {
    states: Publisher<'static>,
    // Its callback forwards the commands (CommandPath::forward); dropping it undeclares it.
    _commands: Subscriber<()>,
    connects: Queryable<FifoChannelHandler<Query>>,
    infos: Queryable<FifoChannelHandler<Query>>,
    tokens: Subscriber<FifoChannelHandler<Sample>>,
    session: Session,
}

/// How often the plant's liveness is looked at.
const PLANT_CHECK: Duration = Duration::from_millis(100);

/// After this long without traffic the loop sleeps between polls instead of spinning (plants
/// that busy-poll, which notify no state event).
const BUSY_WINDOW: Duration = Duration::from_millis(5);

/// The longest sleep on the plant's state event: queries, liveliness tokens and the stop flag
/// are looked at least this often.
const EVENT_WAIT: Duration = Duration::from_millis(1);

fn zenoh_err(what: &'static str) -> impl FnOnce(zenoh::Error) -> BridgeError {
    move |source| BridgeError::Zenoh { what, source }
}

/// Run the bridge until `stop` (or, with `once`, until the plant goes away). `on_ready` is
/// called once the Zenoh side is declared.
pub fn run(
    opts: &BridgeOptions,
    stop: Arc<AtomicBool>,
    on_ready: impl FnOnce(),
) -> Result<CountersReport, BridgeError> {
    crane_controller_sdk::wire::check_instance_name(&opts.instance)
        .map_err(|e| ConnectError::from(crane_controller_sdk::wire::LocationError::from(e)))?;
    let inst = opts.instance.as_str();
    let config = session_config(
        SessionRole::Bridge,
        opts.zenoh_config.as_deref(),
        &opts.listen,
        &opts.connect,
    )?;
    let session = zenoh::open(config)
        .wait()
        .map_err(zenoh_err("opening the session"))?;
    let counters = Arc::new(Counters::default());
    let path = Arc::new(CommandPath::new(counters.clone()));
    let z = Zenoh {
        states: session
            .declare_publisher(keys::state(inst))
            .congestion_control(CongestionControl::Block)
            .priority(Priority::RealTime)
            .express(true)
            .wait()
            .map_err(zenoh_err("declaring the state publisher"))?,
        _commands: {
            let path = path.clone();
            session
                .declare_subscriber(keys::commands(inst))
                .callback(move |sample| path.forward(&sample))
                .wait()
                .map_err(zenoh_err("subscribing to commands"))?
        },
        connects: session
            .declare_queryable(keys::connect(inst))
            .wait()
            .map_err(zenoh_err("declaring the connect queryable"))?,
        infos: session
            .declare_queryable(keys::info(inst))
            .wait()
            .map_err(zenoh_err("declaring the info queryable"))?,
        tokens: session
            .liveliness()
            .declare_subscriber(keys::controller_tokens(inst))
            .history(true)
            .wait()
            .map_err(zenoh_err("watching controller tokens"))?,
        session,
    };
    let _token = z
        .session
        .liveliness()
        .declare_token(keys::bridge_token(inst))
        .wait()
        .map_err(zenoh_err("declaring the bridge token"))?;
    let control_queries = z
        .session
        .declare_queryable(keys::control(inst))
        .wait()
        .map_err(zenoh_err("declaring the control queryable"))?;
    let control = {
        let (i, r, c, s) = (
            opts.instance.clone(),
            opts.root_path.clone(),
            counters.clone(),
            stop.clone(),
        );
        std::thread::Builder::new()
            .name("bridge-control".into())
            .spawn(move || control::serve(i, r, control_queries, c, s))
            .expect("spawning the control thread")
    };
    on_ready();
    let mut bridge = Bridge {
        opts,
        z,
        claims: Claims::new(inst, opts.silence_timeout, path.clone()),
        path,
        counters: counters.clone(),
        plant: None,
        busy_until: Instant::now(),
    };
    let result = bridge.run(&stop);
    bridge
        .claims
        .release(&bridge.z.session, "the bridge stopped", &counters);
    drop(bridge);
    stop.store(true, Ordering::SeqCst);
    let _ = control.join();
    result.map(|()| counters.report())
}

struct Bridge<'a> {
    opts: &'a BridgeOptions,
    z: Zenoh,
    claims: Claims,
    path: Arc<CommandPath>,
    counters: Arc<Counters>,
    plant: Option<Attached>,
    busy_until: Instant,
}

impl Bridge<'_> {
    fn run(&mut self, stop: &AtomicBool) -> Result<(), BridgeError> {
        let mut served = false;
        while !stop.load(Ordering::Relaxed) {
            if self.plant.is_none() {
                if served && self.opts.once {
                    return Ok(());
                }
                self.attach()?;
                served |= self.plant.is_some();
            }
            // Sleeps on the state event (for at most EVENT_WAIT) if the plant notifies.
            let active = self.forward_state();
            self.answer_queries();
            self.watch_tokens();
            self.check_plant();
            if let Some(reason) = self.claims.due_release() {
                self.claims
                    .release(&self.z.session, &reason, &self.counters);
            }
            let notified = self
                .plant
                .as_ref()
                .is_some_and(|p| p.observer.wait_mode() == WaitMode::Event);
            if notified {
                continue;
            }
            let now = Instant::now();
            if active {
                self.busy_until = now + BUSY_WINDOW;
            }
            if now < self.busy_until {
                std::thread::yield_now();
            } else {
                std::thread::sleep(Duration::from_micros(200));
            }
        }
        Ok(())
    }

    /// Try to attach to the plant (a bounded wait); queries are answered meanwhile.
    fn attach(&mut self) -> Result<(), BridgeError> {
        let opts = ConnectOptions {
            role: Role::Observer,
            connect_timeout: Duration::from_millis(300),
            root_path: self.opts.root_path.clone(),
        };
        match PlantConnection::connect(&self.opts.instance, &opts) {
            Ok(observer) => {
                bump(&self.counters.plant_attaches);
                eprintln!(
                    "bridge: attached to the plant of instance {:?}",
                    self.opts.instance
                );
                self.plant = Some(Attached {
                    observer,
                    last_state: None,
                    checked_at: Instant::now(),
                });
                self.path.set_attached(true);
                Ok(())
            }
            Err(ConnectError::PlantNotRunning { .. } | ConnectError::NoPlantInfo { .. }) => {
                // Not (yet) there: keep the Zenoh side answering.
                self.answer_queries();
                self.watch_tokens();
                Ok(())
            }
            Err(e) => Err(e.into()),
        }
    }

    fn detach(&mut self, why: &str) {
        self.path.set_attached(false);
        if self.plant.take().is_some() {
            eprintln!("bridge: {why}; waiting for the plant to come back");
        }
        self.claims
            .release(&self.z.session, RELEASE_PLANT_GONE, &self.counters);
    }

    /// Put the newest state on Zenoh; a plant that notifies its states is waited for (at most
    /// [`EVENT_WAIT`]). Returns whether there was one.
    fn forward_state(&mut self) -> bool {
        let Some(p) = &mut self.plant else {
            return false;
        };
        let received = match p.observer.wait_mode() {
            WaitMode::Event => match p.observer.receive(EVENT_WAIT) {
                Ok(s) => Ok(Some(s)),
                Err(ReceiveError::PlantGone { .. }) => Ok(None),
                Err(e) => Err(e),
            },
            WaitMode::Spin => p.observer.try_receive(),
        };
        let state = match received {
            Ok(Some(s)) => s,
            Ok(None) => return false,
            Err(e) => {
                self.detach(&format!("receiving states failed: {e}"));
                return false;
            }
        };
        // Owed before it goes out: the answer cannot overtake the bookkeeping.
        self.claims.state_forwarded(&state);
        if self.z.states.put(as_bytes(&state)).wait().is_ok() {
            bump(&self.counters.states_forwarded);
        }
        p.last_state = Some(state);
        if state.plant_flags & plant_flags::FINAL != 0 {
            self.detach("the plant ended its run");
        }
        true
    }

    fn answer_queries(&mut self) {
        let info = self.plant.as_ref().map(|p| *p.observer.info());
        while let Ok(Some(q)) = self.z.infos.try_recv() {
            let _ = match &info {
                Some(i) => q
                    .reply(keys::info(&self.opts.instance), as_bytes(i).to_vec())
                    .wait(),
                None => q
                    .reply_err(format!(
                        "{}: no plant runs on instance {:?}",
                        keys::refusal::PLANT_NOT_RUNNING,
                        self.opts.instance
                    ))
                    .wait(),
            };
        }
        while let Ok(Some(q)) = self.z.connects.try_recv() {
            let accepted = self.claims.on_connect(
                &q,
                self.plant.as_ref().map(|p| &p.observer),
                self.opts.root_path.as_deref(),
                &self.z.session,
                &self.counters,
            );
            // The claimant subscribed before asking: it gets the state the plant waits on.
            if let (true, Some(p)) = (accepted, &self.plant) {
                if let Some(s) = &p.last_state {
                    if self.z.states.put(as_bytes(s).to_vec()).wait().is_ok() {
                        bump(&self.counters.states_forwarded);
                    }
                }
            }
        }
    }

    fn watch_tokens(&mut self) {
        while let Ok(Some(sample)) = self.z.tokens.try_recv() {
            self.claims
                .on_token(&sample, &self.z.session, &self.counters);
        }
    }

    fn check_plant(&mut self) {
        let Some(p) = &mut self.plant else {
            return;
        };
        if p.checked_at.elapsed() < PLANT_CHECK {
            return;
        }
        p.checked_at = Instant::now();
        if !p.observer.plant_alive() {
            self.detach("the plant went away");
        }
    }
}
