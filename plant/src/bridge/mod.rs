//! `crane-plant bridge`: one instance's services mirrored on Zenoh, for a controller on another
//! machine (docs/scale-out.md; key space and encoding in docs/protocol.md). The bridge is a
//! local iceoryx2 client of the plant: an observer for states and information, and, while a
//! remote controller holds its claim, the instance's one command publisher on its behalf. The
//! local path pays nothing for it.
//!
//! Latency: a command is sent to the plant from Zenoh's receive callback, which then puts the
//! lockstep plant's answering state on Zenoh itself (`claim`, `state`): the round trip through
//! the bridge has no hand-over between its threads and no wake-up of its own, and nothing of the
//! bridge spins between round trips (on a small machine the cores stay free for the plant, the
//! Zenoh threads and the controller). The loop forwards the other states, sleeping on the
//! plant's state event, and does the rest: claims, queries, liveliness, the plant's comings and
//! goings.
//!
//! Safety: a command reaches the plant only once, only from the claimant, only when its bytes
//! are a valid command. When the claimant's liveliness token goes (the process died, the link
//! failed past the Zenoh lease) or, with `silence_timeout`, it stops answering, the bridge
//! drops its command publisher: the plant sees its controller gone, as for a local one. Nothing
//! is re-sent and nothing is kept alive.

mod claim;
mod control;
mod counters;
mod event_loop;
mod state;

pub use counters::{Counters, CountersReport};

use claim::{Claims, CommandPath};
use crane_controller_sdk::error::ConnectError;
use crane_controller_sdk::remote::config::{session_config, SessionRole, ZenohConfigError};
use crane_controller_sdk::remote::keys;
use state::{Observer, StatePath};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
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
    observer: Arc<Observer>,
    checked_at: Instant,
    /// States taken for Zenoh at the last check ([`StatePath::seq`]).
    seq_at_check: u64,
}

/// The Zenoh side: declared once for the whole run.
struct Zenoh {
    // Its callback forwards the commands (CommandPath::forward) and the states answering them
    // (StatePath::after_command); dropping it undeclares it.
    _commands: Subscriber<()>,
    connects: Queryable<FifoChannelHandler<Query>>,
    infos: Queryable<FifoChannelHandler<Query>>,
    tokens: Subscriber<FifoChannelHandler<Sample>>,
    session: Session,
}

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
    let states = Arc::new(StatePath::new(
        session
            .declare_publisher(keys::state(inst))
            .congestion_control(CongestionControl::Block)
            .priority(Priority::RealTime)
            .express(true)
            .wait()
            .map_err(zenoh_err("declaring the state publisher"))?,
        counters.clone(),
        // The loop runs on this thread.
        std::thread::current(),
    ));
    let z = Zenoh {
        _commands: {
            let (path, states) = (path.clone(), states.clone());
            session
                .declare_subscriber(keys::commands(inst))
                .callback(move |sample| {
                    let seq = states.seq();
                    if path.forward(&sample) {
                        states.after_command(&path, seq);
                    }
                })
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
        states,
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
    states: Arc<StatePath>,
    counters: Arc<Counters>,
    plant: Option<Attached>,
    busy_until: Instant,
}
