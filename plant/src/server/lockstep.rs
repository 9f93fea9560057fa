//! Lockstep: publish the state of period k, wait for the command answering k, apply it, advance.
//! Deterministic: the trajectory depends only on the commands, never on timing.

use super::session::Session;
use super::ServeError;
use super::WaitKind;
use std::time::Duration;

/// How often the waiting plant refreshes connections (late subscribers get the current state)
/// and cleans dead nodes (so a restarted controller can take over) [ns].
const HOUSEKEEPING_NS: u64 = 5_000_000;

/// Round trips of the first periods (connection set-up, cold caches) are not recorded.
pub const ROUND_TRIP_WARMUP: u64 = 1000;

/// Run until stopped. Before the first command the plant waits indefinitely at period 0. When
/// commands stop for the command timeout, the drives trip and the plant, orphaned, runs on at
/// real-time pace (one period per control period of wall time) until a controller answers
/// again; then lockstep resumes.
pub fn run(s: &mut Session, wait: WaitKind) -> Result<(), ServeError> {
    let period_ns = (s.plant.params().simulation.control_period_s * 1e9).round() as u64;
    let mut orphan_deadline: Option<u64> = None;
    let mut housekeeping_at = s.now();
    while !s.should_stop() {
        s.poll_control()?;
        s.apply_due_controls(s.now())?;
        if s.paused() {
            // Hold the period; tell observers every 10 ms; answer control requests. A pause
            // ends any orphaned pacing: after it, the controller gets a full timeout again.
            orphan_deadline = None;
            s.publish_paused()?;
            let until = s.now() + 10_000_000;
            while s.now() < until && !s.interrupted() {
                s.poll_control()?;
                s.apply_due_controls(s.now())?;
                if !s.paused() {
                    break;
                }
                std::thread::sleep(Duration::from_micros(200));
            }
            while s.ports.next_command()?.is_some() {
                s.counters.commands_received += 1;
                s.counters.stale_commands += 1; // answers to paused states
            }
            continue;
        }
        let state = s.publish_state()?;
        let k = state.period_index;
        let published_at = state.publish_monotonic_ns;
        let give_up_at = match orphan_deadline {
            Some(d) => d,
            None => published_at.saturating_add(s.timeout_ns()),
        };
        let mut spins: u32 = 0;
        let got = loop {
            let polled = s.ports.next_command()?;
            if let Some(cmd) = polled {
                s.counters.commands_received += 1;
                if cmd.answers_period == k {
                    break Some(cmd);
                }
                s.counters.stale_commands += 1;
            }
            // The checks below run on empty polls and on stale ones alike, so that a controller
            // flooding wrong answers cannot starve the timeout and the stop flag.
            spins = spins.wrapping_add(1);
            if (wait == WaitKind::Event && polled.is_none()) || spins % 256 == 1 {
                let now = s.now();
                if s.interrupted() {
                    return Ok(());
                }
                if now >= housekeeping_at {
                    s.ports.refresh_connections();
                    s.poll_control()?;
                    // Listing nodes costs tens of µs: only while no controller answers.
                    if orphan_deadline.is_some() || now - published_at > HOUSEKEEPING_NS {
                        s.ports.clean_dead_nodes();
                    }
                    housekeeping_at = now + HOUSEKEEPING_NS;
                }
                if s.controller_seen() && now >= give_up_at {
                    break None;
                }
            }
            if polled.is_some() {
                continue;
            }
            match (wait, orphan_deadline) {
                (WaitKind::Spin, _) | (WaitKind::Event, Some(_)) => std::hint::spin_loop(),
                (WaitKind::Event, None) => s.ports.wait_command_event(Duration::from_millis(1))?,
            }
        };
        let now = s.now();
        match got {
            Some(cmd) => {
                s.counters.commands_on_time += 1;
                if k >= ROUND_TRIP_WARMUP {
                    let _ = s
                        .round_trip_ns
                        .record(now.saturating_sub(published_at).max(1));
                }
                s.apply(&cmd, now);
                orphan_deadline = None;
            }
            None => {
                s.counters.missing_commands += 1;
                orphan_deadline = Some(give_up_at.max(now.saturating_sub(period_ns)) + period_ns);
            }
        }
        let trips = s.check_timeouts(now);
        s.record(got.as_ref(), trips)?;
        s.advance_period()?;
    }
    Ok(())
}
