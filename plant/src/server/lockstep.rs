//! Lockstep: publish the state of period k, wait for the command answering k, close k.
//! Deterministic: how long a live controller takes never changes the trajectory. A dead
//! controller is told by liveness (its node died or its command port closed), not by wall
//! time; a wall-clock stall limit applies only when asked for (`serve --stall-timeout-ms`).

use super::answer_poll::{next_step, AnswerForecast, WaitStep, EVENT_SLEEP};
use super::link::{Link, LoopError};
use super::WaitKind;
use crate::rt::monotonic_ns;
use crate::runtime::{Liveness, Offer};
use hdrhistogram::Histogram;
use std::time::Duration;

/// How often the waiting plant refreshes connections (late subscribers get the current state)
/// and answers control requests \[ns\].
const HOUSEKEEPING_NS: u64 = 5_000_000;

/// Housekeeping waits until a round trip is this old \[ns\]: a controller that answers
/// promptly never waits behind it (the pass due then runs after the period instead).
pub const HOUSEKEEPING_IN_WAIT_AFTER_NS: u64 = 100_000;

/// A wait longer than this looks at the controller's liveness (listing nodes costs tens of
/// µs, so a controller answering in time never pays for it) \[ns\].
const LIVENESS_AFTER_NS: u64 = 5_000_000;

/// Round trips of the first periods (connection set-up, cold caches) are not recorded.
pub const ROUND_TRIP_WARMUP: u64 = 1000;

/// `--wait spin`: after this long without the answer \[ns\], the poll yields its core between
/// looks. An answer normally comes within microseconds; one that has not come by then is
/// waiting for a core (a machine with more busy processes than cores, as a loaded CI runner),
/// and a poll that never yields holds its core for the scheduler's whole time slice, so that
/// each period of the lockstep run would cost milliseconds.
pub const SPIN_BEFORE_YIELD_NS: u64 = 50_000;

/// What the lockstep loop measures of its round trips [ns, CLOCK_MONOTONIC].
pub struct RoundTrips {
    /// Publish of a state to receipt of its command.
    pub total: Histogram<u64>,
    /// Publish to the controller's send stamp of the command (transport out, the
    /// controller's receive, step and bookkeeping).
    pub to_send: Histogram<u64>,
    /// The controller's send stamp to the plant's receipt (transport back, the plant's
    /// polling).
    pub from_send: Histogram<u64>,
    /// Duration of each housekeeping pass while waiting (connections, control requests).
    pub housekeeping: Histogram<u64>,
}

impl RoundTrips {
    /// Empty histograms (1 ns to 60 s, 3 significant digits).
    pub fn new() -> Self {
        let h = || Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("valid bounds");
        Self {
            total: h(),
            to_send: h(),
            from_send: h(),
            housekeeping: h(),
        }
    }
}

impl Default for RoundTrips {
    fn default() -> Self {
        Self::new()
    }
}

/// Options of the lockstep loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LockstepOptions {
    /// How to wait for commands.
    pub wait: WaitKind,
    /// Also trip when a live controller takes longer than this to answer one state [wall
    /// time]; `None` (the default) never does.
    pub stall_timeout: Option<Duration>,
    /// Housekeeping inside a wait only after it lasted this long \[ns\]
    /// ([`HOUSEKEEPING_IN_WAIT_AFTER_NS`]; 0: as soon as due, inside the round trip, as before
    /// 2026-12-16 — kept for the benchmark's before/after).
    pub housekeeping_in_wait_after_ns: u64,
    /// With [`WaitKind::Event`]: sleep on the event until this long before the expected
    /// answer, then poll (`serve --wait event --poll-margin-us`) \[ns\]; `None` sleeps until the notification.
    pub poll_margin_ns: Option<u64>,
}

/// One housekeeping pass: deliver history to late subscribers, answer control requests, free
/// a dead successor's port while orphaned. Its duration goes to `round_trip.housekeeping`.
fn housekeep(l: &mut Link, orphaned: bool, round_trip: &mut RoundTrips) -> Result<(), LoopError> {
    let start = monotonic_ns();
    l.ports.refresh_connections();
    l.serve_control()?;
    if orphaned {
        // Free a dead successor's port, so the next one can connect.
        l.ports.clean_dead_nodes();
    }
    let _ = round_trip
        .housekeeping
        .record(monotonic_ns().saturating_sub(start).max(1));
    Ok(())
}

/// The deadline of an orphaned period whose state went out at `published_at`, given the
/// `deadline` its pacing set (one control period after the previous one's) \[ns\]. Normally
/// that deadline is most of a period away and stands. When it is less than half a period
/// away (the previous period's close and a housekeeping pass ran past it: listing nodes,
/// cleaning dead ones, can take tens of ms on a loaded machine), the period gets a whole
/// control period from its publish instead: without it the plant would close each state as
/// soon as it is out, and no successor could ever answer one on time and take over.
pub fn answer_window(deadline: u64, published_at: u64, period_ns: u64) -> u64 {
    if deadline.saturating_sub(published_at) < period_ns / 2 {
        published_at + period_ns
    } else {
        deadline
    }
}

/// Run until stopped. Before the first command the plant waits indefinitely at period 0.
/// When the controller is lost, the drives trip and the plant, orphaned, runs on at
/// real-time pace (one period per control period of wall time) until a controller answers
/// again; then lockstep resumes. `round_trip` gets publish → command receipt and its phases.
pub fn run(
    l: &mut Link,
    o: &LockstepOptions,
    round_trip: &mut RoundTrips,
) -> Result<(), LoopError> {
    let period_ns = (l.rt.plant().params().simulation.control_period_s * 1e9).round() as u64;
    let stall_ns = o.stall_timeout.map(crate::rt::ns);
    let mut orphan_deadline: Option<u64> = None;
    let mut housekeeping_at = monotonic_ns();
    let mut forecast = o.poll_margin_ns.map(AnswerForecast::new);
    while !l.should_stop() {
        l.begin_period()?;
        if l.rt.paused() {
            // Hold the period; tell observers every 10 ms; answer control requests. A pause
            // ends any orphaned pacing.
            orphan_deadline = None;
            hold_paused(l)?;
            continue;
        }
        let state = l.publish_state()?;
        let published_at = state.publish_monotonic_ns;
        orphan_deadline = orphan_deadline.map(|d| answer_window(d, published_at, period_ns));
        let mut liveness = Liveness::Alive;
        let mut spins: u32 = 0;
        let mut yielding = false;
        let mut sent_ns = 0;
        let poll_from = forecast.as_ref().and_then(|f| f.poll_from(published_at));
        loop {
            let polled = l.receive()?;
            if polled == Some(Offer::OnTime) {
                sent_ns = l.last_send_ns();
                break;
            }
            // The checks below run on empty polls and on stale ones alike, so that a controller
            // flooding wrong answers cannot starve them.
            spins = spins.wrapping_add(1);
            if (o.wait == WaitKind::Event && polled.is_none()) || spins % 256 == 1 {
                let now = monotonic_ns();
                if l.interrupted() {
                    return Ok(());
                }
                let waited = now - published_at;
                yielding |= waited >= SPIN_BEFORE_YIELD_NS;
                if now >= housekeeping_at && waited >= o.housekeeping_in_wait_after_ns {
                    housekeeping_at = now + HOUSEKEEPING_NS;
                    housekeep(l, orphan_deadline.is_some(), round_trip)?;
                    if orphan_deadline.is_none()
                        && l.rt.controller_seen()
                        && waited > LIVENESS_AFTER_NS
                        && !l.ports.controller_connected()
                    {
                        liveness = Liveness::Lost;
                        break;
                    }
                }
                let stalled = stall_ns.is_some_and(|s| now.saturating_sub(published_at) > s);
                if orphan_deadline.is_none() && l.rt.controller_seen() && stalled {
                    liveness = Liveness::Lost;
                    break;
                }
                if orphan_deadline.is_some_and(|d| now >= d) {
                    liveness = Liveness::Lost;
                    break;
                }
            }
            if polled.is_some() {
                continue;
            }
            match (o.wait, orphan_deadline) {
                (WaitKind::Spin, None) if yielding => std::thread::yield_now(),
                (WaitKind::Spin, _) | (WaitKind::Event, Some(_)) => std::hint::spin_loop(),
                (WaitKind::Event, None) => {
                    // The clock is read only when polling is on.
                    let step = poll_from.map_or(WaitStep::Sleep(EVENT_SLEEP), |from| {
                        next_step(monotonic_ns(), from)
                    });
                    match step {
                        WaitStep::Sleep(d) => l.ports.wait_command_event(d)?,
                        WaitStep::Poll => std::thread::yield_now(),
                    }
                }
            }
        }
        let now = monotonic_ns();
        if l.rt.has_on_time() {
            if let Some(f) = forecast.as_mut() {
                f.record(now.saturating_sub(published_at));
            }
            if state.period_index >= ROUND_TRIP_WARMUP {
                let _ = round_trip
                    .total
                    .record(now.saturating_sub(published_at).max(1));
                // A send stamp outside [publish, receipt] (another clock, a lying client) is
                // clamped into it.
                let sent = sent_ns.clamp(published_at, now.max(published_at));
                let _ = round_trip.to_send.record((sent - published_at).max(1));
                let _ = round_trip.from_send.record(now.saturating_sub(sent).max(1));
            }
            orphan_deadline = None;
        } else {
            // Orphaned: one period per control period of wall time, without catching up.
            if let Some(f) = forecast.as_mut() {
                f.clear();
            }
            let base = orphan_deadline
                .unwrap_or(now)
                .max(now.saturating_sub(period_ns));
            orphan_deadline = Some(base + period_ns);
        }
        l.close_period(liveness)?;
        // A pass that fell due during a prompt round trip runs now, between periods.
        let now = monotonic_ns();
        if now >= housekeeping_at {
            housekeeping_at = now + HOUSEKEEPING_NS;
            housekeep(l, orphan_deadline.is_some(), round_trip)?;
        }
    }
    Ok(())
}

/// While paused: publish the held state, answer control requests for 10 ms (or until resumed
/// or interrupted), count the commands that came as stale.
fn hold_paused(l: &mut Link) -> Result<(), LoopError> {
    l.publish_paused()?;
    let until = monotonic_ns() + 10_000_000;
    while monotonic_ns() < until && !l.interrupted() {
        l.drain()?;
        l.begin_period()?;
        if !l.rt.paused() {
            break;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::answer_window;

    const P: u64 = 100_000;

    #[test]
    fn an_orphaned_period_on_pace_keeps_its_deadline() {
        // Published 3 µs after the previous deadline: the next one, a period later, stands.
        assert_eq!(answer_window(1_000_000 + P, 1_003_000, P), 1_000_000 + P);
        // Published with half a period left: still on pace.
        assert_eq!(
            answer_window(1_000_000 + P, 1_000_000 + P / 2, P),
            1_000_000 + P
        );
    }

    #[test]
    fn an_orphaned_period_after_an_overrun_is_open_for_a_whole_period() {
        // A 20 ms housekeeping pass ran past the deadline: the state published after it is
        // open for a control period, not closed at once.
        let deadline = 1_000_000 + P;
        let published = deadline + 20_000_000;
        assert_eq!(answer_window(deadline, published, P), published + P);
        // Published just before a deadline (less than half a period left).
        assert_eq!(
            answer_window(deadline, deadline - P / 4, P),
            deadline - P / 4 + P
        );
    }
}
