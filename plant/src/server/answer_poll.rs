//! Lockstep with `serve --wait event --poll-margin-us M`: sleep on the command event until M
//! before the answer is expected, then poll for it. The expected answer is the fastest of the
//! last [`RECENT`] round trips (publish → command receipt). A controller whose answer lands
//! inside the polling stretch is found without its notification having to wake the plant: on
//! a VM a wake-up of a sleeping process on another core costs 10-25 µs, most of the 20 %
//! budget of a 100 µs round trip over Zenoh (docs/benchmarks.md). Polling yields the core
//! between looks, so the threads of the bridge and the controller that may share it are not
//! held off, and it lasts at most [`POLL_STRETCH_NS`]; then the plant sleeps on the event
//! again. An earlier answer still wakes the plant through its notification. Only wall-clock
//! behaviour changes: the trajectory does not.

use std::time::Duration;

/// Round trips the forecast looks at.
pub const RECENT: usize = 32;

/// The longest polling stretch per round trip \[ns\]; after it the plant sleeps on the command
/// event again.
pub const POLL_STRETCH_NS: u64 = 300_000;

/// The longest sleep on the command event while waiting: the stop flag, housekeeping and
/// liveness are looked at least this often.
pub const EVENT_SLEEP: Duration = Duration::from_millis(1);

/// The fastest of the recent round trips, and when to start polling for the next answer.
#[derive(Debug, Clone)]
pub struct AnswerForecast {
    margin_ns: u64,
    recent: [u64; RECENT],
    recorded: usize,
}

/// What the waiting plant does next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitStep {
    /// Sleep on the command event for at most this long (an answer's notification ends it).
    Sleep(Duration),
    /// Look for the command again, yielding the core first.
    Poll,
}

impl AnswerForecast {
    /// A forecast that starts polling `margin_ns` before the expected answer.
    pub fn new(margin_ns: u64) -> Self {
        Self {
            margin_ns,
            recent: [0; RECENT],
            recorded: 0,
        }
    }

    /// A round trip answered in time took `round_trip_ns`.
    pub fn record(&mut self, round_trip_ns: u64) {
        self.recent[self.recorded % RECENT] = round_trip_ns;
        self.recorded += 1;
    }

    /// Forget the round trips (the controller changed, or was lost).
    pub fn clear(&mut self) {
        self.recorded = 0;
    }

    /// When to start polling for the answer to a state published at `published_ns` \[ns\]: the
    /// margin before the fastest recent round trip; `None` until [`RECENT`] were recorded (no
    /// forecast yet: sleep on the event alone).
    pub fn poll_from(&self, published_ns: u64) -> Option<u64> {
        if self.recorded < RECENT {
            return None;
        }
        let fastest = self.recent.iter().copied().min().unwrap_or(0);
        Some(published_ns + fastest.saturating_sub(self.margin_ns))
    }
}

/// The next step at `now_ns` of a wait that polls from `poll_from_ns` (see
/// [`AnswerForecast::poll_from`]; without a forecast the wait is [`EVENT_SLEEP`]s alone).
pub fn next_step(now_ns: u64, poll_from_ns: u64) -> WaitStep {
    if now_ns < poll_from_ns {
        WaitStep::Sleep(Duration::from_nanos(poll_from_ns - now_ns).min(EVENT_SLEEP))
    } else if now_ns - poll_from_ns < POLL_STRETCH_NS {
        WaitStep::Poll
    } else {
        WaitStep::Sleep(EVENT_SLEEP)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_forecast_until_enough_round_trips_then_the_fastest_minus_the_margin() {
        let mut f = AnswerForecast::new(20_000);
        for k in 0..RECENT as u64 - 1 {
            f.record(100_000 + k * 1000);
            assert_eq!(f.poll_from(1_000_000), None);
        }
        f.record(90_000);
        assert_eq!(f.poll_from(1_000_000), Some(1_000_000 + 70_000));
        // The window slides: the fastest leaves after RECENT newer ones.
        for _ in 0..RECENT {
            f.record(150_000);
        }
        assert_eq!(f.poll_from(0), Some(130_000));
        // A margin above the round trip polls from the publish.
        let mut g = AnswerForecast::new(1_000_000);
        (0..RECENT).for_each(|_| g.record(100_000));
        assert_eq!(g.poll_from(5), Some(5));
        g.clear();
        assert_eq!(g.poll_from(5), None);
    }

    #[test]
    fn sleep_until_the_stretch_poll_through_it_then_sleep_on_the_event() {
        let ms = EVENT_SLEEP;
        assert_eq!(
            next_step(1_000, 71_000),
            WaitStep::Sleep(Duration::from_nanos(70_000))
        );
        // Never longer than the event sleep.
        assert_eq!(next_step(0, 5_000_000), WaitStep::Sleep(ms));
        assert_eq!(next_step(71_000, 71_000), WaitStep::Poll);
        assert_eq!(
            next_step(71_000 + POLL_STRETCH_NS - 1, 71_000),
            WaitStep::Poll
        );
        assert_eq!(
            next_step(71_000 + POLL_STRETCH_NS, 71_000),
            WaitStep::Sleep(ms)
        );
    }
}
