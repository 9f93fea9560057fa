//! States of the attached plant onto Zenoh, by one of two threads, whichever has it first:
//!
//! - Zenoh's receive callback, right after it sent a command to a lockstep plant
//!   ([`StatePath::after_command`]): the state answering the command follows within the plant's
//!   wake-up and step, so the callback polls for it (yielding, for at most
//!   [`SPIN_AFTER_COMMAND`]) and puts it out itself. The round trip then has no hand-over
//!   between threads of the bridge and no wake-up of its own.
//! - The bridge's loop, for every other state (the first one, a real-time plant's, paused and
//!   final states, a state the callback gave up on, which wakes it): it sleeps on the plant's
//!   state event (a plant run with `--wait event` notifies each state) or polls (a plant that
//!   busy-polls notifies nothing); while the callback catches the states, it only looks every
//!   millisecond.
//!
//! Each state is received once (the thread-safe observer hands it to one of them) and put out
//! under one lock, so states leave in order.

use super::claim::CommandPath;
use super::counters::{bump, Counters};
use crane_controller_sdk::connection::PlantConnection;
use crane_controller_sdk::error::ReceiveError;
use crane_controller_sdk::wire::bytes::as_bytes;
use crane_controller_sdk::wire::plant_to_controller::plant_flags;
use crane_controller_sdk::wire::{clock_mode, PlantState};
use iceoryx2::prelude::ipc_threadsafe;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use zenoh::pubsub::Publisher;
use zenoh::Wait;

/// How long the callback polls for the state answering a command (the plant's wake-up and
/// step); then the loop takes over.
pub(super) const SPIN_AFTER_COMMAND: Duration = Duration::from_micros(300);

/// The loop's polling period for a plant that notifies no state event.
pub(super) const IDLE_POLL: Duration = Duration::from_micros(200);

/// The observer of the attached plant, thread-safe: the loop and the callback both receive.
pub(super) type Observer = PlantConnection<ipc_threadsafe::Service>;

struct Out {
    publisher: Publisher<'static>,
    last: Option<PlantState>,
    ended: bool,
    /// A state came from a publisher other than the attached plant's (it was killed and
    /// another plant started on the instance): not forwarded.
    replaced: bool,
}

/// The state side shared by the loop and the command callback.
pub(super) struct StatePath {
    observer: Mutex<Option<Arc<Observer>>>,
    out: Mutex<Out>,
    counters: Arc<Counters>,
    // Whether the callback caught the state answering its last command.
    caught: AtomicBool,
    // States taken for Zenoh so far: the callback stops polling once the loop took one.
    seq: AtomicU64,
    // The bridge's loop, woken when the callback gives a state up to it.
    bridge_loop: std::thread::Thread,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // Nothing here is left half-done by a panic: use the value as it is.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl StatePath {
    /// `bridge_loop`: the thread of the loop.
    pub fn new(
        publisher: Publisher<'static>,
        counters: Arc<Counters>,
        bridge_loop: std::thread::Thread,
    ) -> Self {
        Self {
            observer: Mutex::new(None),
            out: Mutex::new(Out {
                publisher,
                last: None,
                ended: false,
                replaced: false,
            }),
            counters,
            caught: AtomicBool::new(false),
            seq: AtomicU64::new(0),
            bridge_loop,
        }
    }

    /// How many states were taken for Zenoh (read before a command is sent: see
    /// [`Self::after_command`]).
    pub fn seq(&self) -> u64 {
        self.seq.load(Ordering::SeqCst)
    }

    /// Whether the callback caught the state answering its last command (then the loop need
    /// not wake for each state while commands flow).
    pub fn callback_forwards(&self) -> bool {
        self.caught.load(Ordering::Relaxed)
    }

    /// The observer of the attached plant, if any.
    pub fn observer(&self) -> Option<Arc<Observer>> {
        lock(&self.observer).clone()
    }

    /// A plant was attached.
    pub fn attach(&self, observer: Observer) {
        {
            let mut out = lock(&self.out);
            out.last = None;
            out.ended = false;
            out.replaced = false;
        }
        self.caught.store(false, Ordering::Relaxed);
        *lock(&self.observer) = Some(Arc::new(observer));
    }

    /// The plant went away; returns whether one was attached. The callback may still hold the
    /// observer for one poll: it goes with the last reference.
    pub fn detach(&self) -> bool {
        lock(&self.observer).take().is_some()
    }

    /// Whether the plant's final state went out since the last call.
    pub fn take_ended(&self) -> bool {
        std::mem::take(&mut lock(&self.out).ended)
    }

    /// Whether a state of another plant came since the last call (the attached one is gone).
    pub fn take_replaced(&self) -> bool {
        std::mem::take(&mut lock(&self.out).replaced)
    }

    /// Receive the newest state, if one came, and put it on Zenoh. Returns whether one went.
    pub fn forward_newest(
        &self,
        observer: &Observer,
        commands: &CommandPath,
    ) -> Result<bool, ReceiveError> {
        let mut out = lock(&self.out);
        let Some(state) = observer.try_receive()? else {
            return Ok(false);
        };
        // A plant that started after the attached one was killed publishes through the same
        // observer: its first state finds the attached plant's publisher unlisted (its start
        // cleaned the dead node first). Such a state is not the claimant's to answer. A final
        // state is the attached plant's last (it unlists its publisher as it ends).
        if state.plant_flags & plant_flags::FINAL == 0 && !observer.plant_publisher_listed() {
            out.replaced = true;
            return Ok(false);
        }
        // Counted when taken, not when put: a callback that read the count before it sent its
        // command knows whether a state was taken since (then it is not its to forward).
        self.seq.fetch_add(1, Ordering::SeqCst);
        // Owed before it goes out: the answer cannot overtake the bookkeeping.
        commands.state_forwarded(&state);
        if out.publisher.put(as_bytes(&state)).wait().is_ok() {
            bump(&self.counters.states_forwarded);
        }
        out.last = Some(state);
        if state.plant_flags & plant_flags::FINAL != 0 {
            out.ended = true;
        }
        Ok(true)
    }

    /// Put the latest state out again (for a new claimant, which subscribed before asking).
    pub fn repeat_last(&self) {
        let out = lock(&self.out);
        if let Some(s) = &out.last {
            if out.publisher.put(as_bytes(s)).wait().is_ok() {
                bump(&self.counters.states_forwarded);
            }
        }
    }

    /// The callback, after it sent a command: a lockstep plant answers with its next state at
    /// once, which is polled for and put out here, unless the loop put out a state since
    /// `seq_before` ([`Self::seq`] before the command was sent). A failure is left to the loop
    /// (it sees it on its next receive and detaches); so is a state that takes longer than
    /// [`SPIN_AFTER_COMMAND`] (the loop is woken for it).
    pub fn after_command(&self, commands: &CommandPath, seq_before: u64) {
        let Some(observer) = self.observer() else {
            return;
        };
        if observer.info().clock_mode != clock_mode::LOCKSTEP {
            // A real-time plant's states are the loop's.
            self.caught.store(false, Ordering::Relaxed);
            return;
        }
        let since = Instant::now();
        let caught = loop {
            if self.seq() != seq_before {
                // The loop was quicker.
                break true;
            }
            match self.forward_newest(&observer, commands) {
                Ok(true) => break true,
                Err(_) => break false,
                Ok(false) => {}
            }
            if since.elapsed() >= SPIN_AFTER_COMMAND {
                break false;
            }
            std::thread::yield_now();
        };
        self.caught.store(caught, Ordering::Relaxed);
        if !caught {
            self.bridge_loop.unpark();
        }
    }
}
