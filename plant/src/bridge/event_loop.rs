//! The bridge's loop: attaching to the plant and detaching from it, forwarding the states the
//! command callback does not, answering queries, watching controller tokens.

use super::counters::bump;
use super::state::IDLE_POLL;
use super::{Attached, Bridge, BridgeError, RELEASE_PLANT_GONE};
use crane_controller_sdk::connection::{ConnectOptions, PlantConnection, Role, WaitMode};
use crane_controller_sdk::error::ConnectError;
use crane_controller_sdk::remote::keys;
use crane_controller_sdk::wire::bytes::as_bytes;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use zenoh::Wait;

/// How often the plant's liveness is looked at, while it sends no states: a plant whose states
/// keep coming is alive, and the look (listing the instance's nodes, 0.4-0.7 ms of CPU on this
/// machine) would stall round trips sharing the core with it. A killed plant is seen gone
/// within two of these.
const PLANT_CHECK: Duration = Duration::from_millis(100);

/// The longest sleep of the loop (on the plant's state event, or while the callback forwards
/// the states): queries, liveliness tokens and the stop flag are looked at least this often.
const EVENT_WAIT: Duration = Duration::from_millis(1);

/// While commands went to the plant within this long and the callback caught the states
/// answering them, the loop leaves the states to the callback: it does not wake for each.
const CALLBACK_FORWARDS_NS: u64 = 2_000_000;

/// A plant that busy-polls notifies no state event: for this long after a state the loop polls
/// for the next one yielding, then every [`IDLE_POLL`] (real-time plants; a lockstep plant's
/// states are the callback's).
const BUSY_WINDOW: Duration = Duration::from_millis(5);

impl Bridge<'_> {
    pub(super) fn run(&mut self, stop: &AtomicBool) -> Result<(), BridgeError> {
        let mut served = false;
        while !stop.load(Ordering::Relaxed) {
            if self.plant.is_none() {
                if served && self.opts.once {
                    return Ok(());
                }
                self.attach()?;
                served |= self.plant.is_some();
            }
            // Sleeps (for at most EVENT_WAIT) unless a state came.
            self.forward_state();
            self.answer_queries();
            self.watch_tokens();
            self.check_plant();
            if let Some(reason) = self.claims.due_release() {
                self.claims
                    .release(&self.z.session, &reason, &self.counters);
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
        match PlantConnection::connect_threadsafe(&self.opts.instance, &opts) {
            Ok(observer) => {
                bump(&self.counters.plant_attaches);
                eprintln!(
                    "bridge: attached to the plant of instance {:?}",
                    self.opts.instance
                );
                self.states.attach(observer);
                self.plant = self.states.observer().map(|observer| Attached {
                    observer,
                    checked_at: Instant::now(),
                    seq_at_check: self.states.seq(),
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
        self.states.detach();
        if self.plant.take().is_some() {
            eprintln!("bridge: {why}; waiting for the plant to come back");
        }
        self.claims
            .release(&self.z.session, RELEASE_PLANT_GONE, &self.counters);
    }

    /// Forward the states the callback does not: wait for one (on the state event, or by
    /// polling a plant that notifies none) and put it on Zenoh; while the callback forwards the
    /// states, only look after sleeping. Sleeps at most about [`EVENT_WAIT`].
    fn forward_state(&mut self) {
        let Some(p) = &self.plant else {
            std::thread::sleep(IDLE_POLL);
            return;
        };
        let observer = p.observer.clone();
        let waited =
            if self.path.sent_within(CALLBACK_FORWARDS_NS) && self.states.callback_forwards() {
                // Woken early when the callback gives a state up.
                std::thread::park_timeout(EVENT_WAIT);
                Ok(())
            } else if observer.wait_mode() == WaitMode::Event {
                observer.wait_for_state(EVENT_WAIT)
            } else {
                if Instant::now() < self.busy_until {
                    std::thread::yield_now();
                } else {
                    std::thread::sleep(IDLE_POLL);
                }
                Ok(())
            };
        let sent = waited.and_then(|()| self.states.forward_newest(&observer, &self.path));
        match sent {
            Ok(forwarded) => {
                if forwarded {
                    self.busy_until = Instant::now() + BUSY_WINDOW;
                }
                if self.states.take_replaced() {
                    self.detach("the plant went away (another plant serves the instance now)");
                } else if self.states.take_ended() {
                    self.detach("the plant ended its run");
                }
            }
            Err(e) => self.detach(&format!("receiving states failed: {e}")),
        }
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
                info.as_ref(),
                self.opts.root_path.as_deref(),
                &self.z.session,
                &self.counters,
            );
            // The claimant subscribed before asking: it gets the state the plant waits on.
            if accepted && self.plant.is_some() {
                self.states.repeat_last();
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
        let seq = self.states.seq();
        if seq != p.seq_at_check {
            // States came since the last look: the plant was there within the last period (a
            // state of a plant that replaced it is caught as it comes, StatePath::forward_newest).
            p.seq_at_check = seq;
            return;
        }
        if !p.observer.plant_alive() {
            self.detach("the plant went away");
        }
    }
}
