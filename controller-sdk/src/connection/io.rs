//! Receiving states and sending commands.

use super::{boxed, PlantConnection, WaitMode};
use crate::clock::monotonic_ns;
use crate::error::{ReceiveError, SendError};
use crate::event_wait::PollableService;
use crate::wire::{ControllerCommand, PlantState};
use std::time::{Duration, Instant};

/// [`WaitMode::Spin`]: after this long without a state, [`PlantConnection::receive`] yields its
/// core between looks.
const SPIN_BEFORE_YIELD: Duration = Duration::from_micros(50);

impl<S: PollableService> PlantConnection<S> {
    /// The newest state received since the last call, if any (older ones are not kept: the
    /// subscriber's buffer holds one state, the newest overwrites it).
    pub fn try_receive(&self) -> Result<Option<PlantState>, ReceiveError> {
        match self.state.receive() {
            Ok(sample) => Ok(sample.map(|s| *s)),
            Err(e) => Err(ReceiveError::Transport {
                instance: self.instance.clone(),
                what: "receiving a state",
                source: boxed(e),
            }),
        }
    }

    /// Wait for the next state for at most `timeout`; `PlantGone` when none comes. The queue is
    /// polled once more after the timeout expired: a controller that was itself stopped (SIGSTOP,
    /// a debugger) past its timeout finds the states the plant published meanwhile.
    pub fn receive(&self, timeout: Duration) -> Result<PlantState, ReceiveError> {
        let start = Instant::now();
        loop {
            let waited = start.elapsed();
            if let Some(s) = self.try_receive()? {
                return Ok(s);
            }
            if waited >= timeout {
                return Err(ReceiveError::PlantGone {
                    instance: self.instance.clone(),
                    waited,
                });
            }
            match self.wait {
                // A state that has not come within 50 µs waits for a core (more busy processes
                // than cores): yield ours between looks instead of holding it for a whole
                // time slice.
                WaitMode::Spin if waited >= SPIN_BEFORE_YIELD => std::thread::yield_now(),
                WaitMode::Spin => std::hint::spin_loop(),
                WaitMode::Event => {
                    let left = (timeout - waited).min(Duration::from_millis(10));
                    crate::event_wait::wait_for_event(&self.state_event, left).map_err(|e| {
                        ReceiveError::Transport {
                            instance: self.instance.clone(),
                            what: "waiting on the state event",
                            source: boxed(e),
                        }
                    })?;
                }
            }
        }
    }

    /// Sleep until the plant notifies a state or `timeout` passes (at most 10 ms per call); a
    /// plant that busy-polls notifies nothing, so then it returns at once. Says nothing about
    /// whether a state came: [`Self::try_receive`] tells (a state may also be waiting already).
    /// With thread-safe ports another thread may receive meanwhile.
    pub fn wait_for_state(&self, timeout: Duration) -> Result<(), ReceiveError> {
        if self.wait == WaitMode::Spin {
            return Ok(());
        }
        crate::event_wait::wait_for_event(&self.state_event, timeout.min(Duration::from_millis(10)))
            .map_err(|e| ReceiveError::Transport {
                instance: self.instance.clone(),
                what: "waiting on the state event",
                source: boxed(e),
            })
    }

    /// Send a command (and notify the plant's command event). Observers cannot send.
    pub fn send(&self, cmd: &ControllerCommand) -> Result<(), SendError> {
        let Some((publisher, notifier)) = &self.command else {
            return Err(SendError::NotAController {
                instance: self.instance.clone(),
            });
        };
        let mut cmd = *cmd;
        if cmd.send_monotonic_ns == 0 {
            cmd.send_monotonic_ns = monotonic_ns();
        }
        let transport = |what, source| SendError::Transport {
            instance: self.instance.clone(),
            what,
            source,
        };
        let sample = publisher
            .loan_uninit()
            .map_err(|e| transport("loaning a command", boxed(e)))?;
        sample
            .write_payload(cmd)
            .send()
            .map_err(|e| transport("sending a command", boxed(e)))?;
        if self.wait == WaitMode::Event {
            notifier
                .notify()
                .map_err(|e| transport("notifying the command event", boxed(e)))?;
        }
        Ok(())
    }
}
