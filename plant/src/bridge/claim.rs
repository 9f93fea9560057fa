//! The single-controller rule across the network: the first remote controller whose claim
//! the bridge accepts holds the instance's command port until its liveliness token goes (or,
//! with a silence timeout, it stops answering); any other controller is refused meanwhile, as
//! a second local controller is. A local controller already holding the instance refuses
//! every remote one.
//!
//! Commands take the shortest path: Zenoh's receive callback validates each one and, if it is
//! the holder's, sends it to the plant there ([`CommandPath::forward`]), without a hand-over to
//! the bridge's loop (and then forwards the state that answers it, `super::state`). Claims are made and ended only by the loop ([`Claims`]); the callback only
//! sends, and leaves a failed send for the loop to release.

use super::counters::{bump, Counters};
use crane_controller_sdk::clock::monotonic_ns;
use crane_controller_sdk::connection::{ConnectOptions, PlantConnection, Role};
use crane_controller_sdk::error::ConnectError;
use crane_controller_sdk::remote::keys::{self, refusal};
use crane_controller_sdk::wire::bytes::{as_bytes, command_from_bytes};
use crane_controller_sdk::wire::plant_to_controller::plant_flags;
use crane_controller_sdk::wire::{PlantInfo, PlantState};
use iceoryx2::prelude::ipc_threadsafe;
use std::collections::HashSet;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use zenoh::query::Query;
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Session, Wait};

/// How long a claimant's liveliness token may take to show up at the bridge.
const TOKEN_WAIT: Duration = Duration::from_millis(500);

/// Rejections printed one by one before they are only counted.
const PRINTED_REJECTIONS: u64 = 10;

/// The controller holding the instance.
struct Holder {
    id: String,
    // The instance's command publisher, on the claimant's behalf: dropping it is what tells
    // the plant that its controller is gone. Thread-safe: Zenoh's callback sends on it.
    port: PlantConnection<ipc_threadsafe::Service>,
    owed_since: Option<Instant>,
    // A send to the plant failed (set by the callback): nothing more is sent, the loop
    // releases the claim.
    failed: Option<String>,
}

/// What Zenoh's command callback shares with the bridge's loop.
pub(super) struct CommandPath {
    holder: Mutex<Option<Holder>>,
    attached: AtomicBool,
    counters: Arc<Counters>,
    // When the last command went to the plant (monotonic ns; 0: never).
    last_sent_ns: AtomicU64,
}

impl CommandPath {
    pub fn new(counters: Arc<Counters>) -> Self {
        Self {
            holder: Mutex::new(None),
            attached: AtomicBool::new(false),
            counters,
            last_sent_ns: AtomicU64::new(0),
        }
    }

    /// Whether a command went to the plant within the last `window_ns`.
    pub fn sent_within(&self, window_ns: u64) -> bool {
        let last = self.last_sent_ns.load(Ordering::Relaxed);
        last != 0 && monotonic_ns().saturating_sub(last) < window_ns
    }

    /// Whether the bridge is attached to a running plant (commands pass only then).
    pub fn set_attached(&self, attached: bool) {
        self.attached.store(attached, Ordering::SeqCst);
    }

    fn holder(&self) -> MutexGuard<'_, Option<Holder>> {
        // A panic while holding the lock cannot leave a half-made claim: use it as it is.
        self.holder.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A command sample (Zenoh's callback): validated, then passed on only if it is the
    /// holder's, once. Returns whether it went to the plant.
    pub fn forward(&self, sample: &Sample) -> bool {
        let counters = &*self.counters;
        let id = keys::last_chunk(sample.key_expr().as_str());
        let cmd = match command_from_bytes(&sample.payload().to_bytes()) {
            Ok(c) => c,
            Err(e) => {
                let before = counters.commands_rejected.fetch_add(1, Ordering::Relaxed);
                if before < PRINTED_REJECTIONS {
                    eprintln!("bridge: rejected a command from {id}: {e}");
                }
                return false;
            }
        };
        let attached = self.attached.load(Ordering::SeqCst);
        let mut slot = self.holder();
        let Some(h) = slot
            .as_mut()
            .filter(|h| h.id == id && h.failed.is_none() && attached)
        else {
            bump(&counters.commands_dropped);
            return false;
        };
        match h.port.send(&cmd) {
            Ok(()) => {
                h.owed_since = None;
                bump(&counters.commands_forwarded);
                self.last_sent_ns.store(monotonic_ns(), Ordering::Relaxed);
                true
            }
            Err(e) => {
                bump(&counters.commands_dropped);
                h.failed = Some(format!("sending to the plant failed: {e}"));
                false
            }
        }
    }

    /// A state is going out: the holder owes its answer (unless the plant is paused or
    /// ending). Called before the state is put on Zenoh, so that the answer cannot come first.
    pub fn state_forwarded(&self, state: &PlantState) {
        if let Some(h) = &mut *self.holder() {
            if state.plant_flags & (plant_flags::PAUSED | plant_flags::FINAL) == 0 {
                h.owed_since.get_or_insert_with(Instant::now);
            }
        }
    }
}

/// Claims on one instance (the bridge's loop).
pub(super) struct Claims {
    instance: String,
    silence: Option<Duration>,
    alive: HashSet<String>,
    path: Arc<CommandPath>,
}

impl Claims {
    pub fn new(instance: &str, silence: Option<Duration>, path: Arc<CommandPath>) -> Self {
        Self {
            instance: instance.to_string(),
            silence,
            alive: HashSet::new(),
            path,
        }
    }

    fn holder_id(&self) -> Option<String> {
        self.path.holder().as_ref().map(|h| h.id.clone())
    }

    /// Answer a connect query; returns whether the claim is (now) held by the asker.
    pub fn on_connect(
        &mut self,
        q: &Query,
        plant: Option<&PlantInfo>,
        root: Option<&Path>,
        session: &Session,
        counters: &Counters,
    ) -> bool {
        let inst = self.instance.clone();
        let id = q
            .payload()
            .map(|p| String::from_utf8_lossy(&p.to_bytes()).into_owned())
            .unwrap_or_default();
        let answer = self.decide(&id, plant, root, session);
        let sent = match &answer {
            Ok(info) => q.reply(keys::connect(&inst), info.clone()).wait(),
            Err(text) => q.reply_err(text.clone()).wait(),
        };
        match (&answer, sent) {
            (Ok(_), Ok(())) => {
                bump(&counters.connects_accepted);
                true
            }
            (Ok(_), Err(_)) => {
                // The claimant cannot have heard the acceptance: do not hold the port for it.
                self.release(session, "the acceptance could not be sent", counters);
                false
            }
            (Err(text), _) => {
                bump(&counters.connects_refused);
                eprintln!("bridge: refused a controller claim: {text}");
                false
            }
        }
    }

    fn decide(
        &mut self,
        id: &str,
        plant: Option<&PlantInfo>,
        root: Option<&Path>,
        session: &Session,
    ) -> Result<Vec<u8>, String> {
        let inst = &self.instance.clone();
        if !keys::valid_id(id) {
            return Err(format!(
                "{}: the connect query must carry the controller's id (1 to 64 of [0-9A-Za-z_-]), got {id:?}",
                refusal::INVALID
            ));
        }
        let Some(plant) = plant else {
            return Err(format!(
                "{}: no plant runs on instance {inst:?} (the bridge waits for it)",
                refusal::PLANT_NOT_RUNNING
            ));
        };
        let info = as_bytes(plant).to_vec();
        // Only this loop makes and ends claims: no other can come between this look and the
        // claim made below.
        match self.holder_id() {
            Some(h) if h == id => return Ok(info),
            Some(h) => {
                return Err(format!(
                    "{}: remote controller {h} (through this bridge)",
                    refusal::ALREADY_CONTROLLED,
                ))
            }
            None => {}
        }
        if !self.token_alive(id, session) {
            return Err(format!(
                "{}: controller {id} holds no liveliness token {} (connect with the SDK's RemoteConnection)",
                refusal::INVALID,
                keys::controller_token(inst, id)
            ));
        }
        let opts = ConnectOptions {
            role: Role::Controller,
            connect_timeout: Duration::from_secs(1),
            root_path: root.map(Path::to_path_buf),
        };
        match PlantConnection::connect_threadsafe(inst, &opts) {
            Ok(port) => {
                eprintln!("bridge: controller {id} holds instance {inst:?}");
                *self.path.holder() = Some(Holder {
                    id: id.to_string(),
                    port,
                    owed_since: None,
                    failed: None,
                });
                Ok(info)
            }
            Err(ConnectError::AlreadyControlled { holders, .. }) => Err(format!(
                "{}: a local controller on the plant's machine ({holders})",
                refusal::ALREADY_CONTROLLED
            )),
            Err(ConnectError::PlantNotRunning { .. }) => Err(format!(
                "{}: no plant runs on instance {inst:?}",
                refusal::PLANT_NOT_RUNNING
            )),
            Err(e) => Err(format!("error: {e}")),
        }
    }

    fn token_alive(&mut self, id: &str, session: &Session) -> bool {
        if self.alive.contains(id) {
            return true;
        }
        let key = keys::controller_token(&self.instance, id);
        let Ok(replies) = session.liveliness().get(key).timeout(TOKEN_WAIT).wait() else {
            return false;
        };
        let found = std::iter::from_fn(|| replies.recv().ok()).any(|r| r.result().is_ok());
        if found {
            self.alive.insert(id.to_string());
        }
        found
    }

    /// A liveliness token came or went.
    pub fn on_token(&mut self, sample: &Sample, session: &Session, counters: &Counters) {
        let id = keys::last_chunk(sample.key_expr().as_str()).to_string();
        match sample.kind() {
            SampleKind::Put => {
                self.alive.insert(id);
            }
            SampleKind::Delete => {
                self.alive.remove(&id);
                if self.holder_id().is_some_and(|h| h == id) {
                    let reason = format!("controller {id}: its liveliness token disappeared (the process ended, or the link was lost for longer than the Zenoh lease)");
                    self.release(session, &reason, counters);
                }
            }
        }
    }

    /// Why the holder must be released, if it must: a send to the plant failed, or (with a
    /// silence timeout) it owes an answer for too long.
    pub fn due_release(&self) -> Option<String> {
        let slot = self.path.holder();
        let h = slot.as_ref()?;
        if let Some(reason) = &h.failed {
            return Some(reason.clone());
        }
        let limit = self.silence?;
        let owed = h.owed_since?.elapsed();
        (owed > limit).then(|| {
            format!(
                "controller {}: no command for {} ms while a state waited for its answer (silence timeout {} ms)",
                h.id,
                owed.as_millis(),
                limit.as_millis()
            )
        })
    }

    /// End the holder's claim: its command port closes, it is told why (if it still listens).
    pub fn release(&mut self, session: &Session, reason: &str, counters: &Counters) {
        let Some(h) = self.path.holder().take() else {
            return;
        };
        // Dropped outside the lock: the callback is never held up by the port's teardown.
        drop(h.port);
        bump(&counters.releases);
        eprintln!("bridge: released controller {}: {reason}", h.id);
        let _ = session
            .put(keys::released(&self.instance, &h.id), reason.to_string())
            .wait();
    }
}
