//! Real time: period k starts at the absolute deadline t0 + k·T (CLOCK_MONOTONIC). The plant
//! publishes state k, waits for the command answering k until the command window closes, applies
//! the newest valid command (late or missing ones counted), advances one period and sleeps to
//! the next deadline. No WaitSet intervals or relative sleeps: no drift, no coalescing.

use super::session::Session;
use super::ServeError;
use super::WaitKind;
use crate::rt::wait_until_ns;
use hdrhistogram::Histogram;
use std::time::Duration;

/// Real-time options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RealtimeOptions {
    /// Fraction of the control period the plant waits for the command of that period.
    pub command_window: f64,
    /// Busy-wait this long before each deadline [ns] (sleep before that).
    pub spin_ns: u64,
}

impl Default for RealtimeOptions {
    /// Busy-wait up to 1 ms before each deadline: at the default 100 µs control period the loop
    /// never sleeps and owns one core (sleeping on a VM costs tens of µs of wake-up jitter).
    fn default() -> Self {
        Self {
            command_window: 0.5,
            spin_ns: 1_000_000,
        }
    }
}

/// Timing of a real-time run.
pub struct RealtimeStats {
    /// Wake-up latency behind each period's deadline [ns].
    pub wakeup_latency_ns: Histogram<u64>,
    /// Periods run.
    pub periods: u64,
}

/// Run until stopped.
pub fn run(
    s: &mut Session,
    wait: WaitKind,
    o: &RealtimeOptions,
) -> Result<RealtimeStats, ServeError> {
    let period_ns = (s.plant.params().simulation.control_period_s * 1e9).round() as u64;
    let window_ns = (o.command_window.clamp(0.0, 0.95) * period_ns as f64) as u64;
    let mut stats = RealtimeStats {
        wakeup_latency_ns: Histogram::new_with_bounds(1, 10_000_000_000, 3)
            .expect("valid histogram bounds"),
        periods: 0,
    };
    let t0 = s.now() + 1_000_000;
    let mut k: u64 = 0;
    let mut newest: Option<crane_controller_sdk::wire::ControllerCommand> = None;
    while !s.should_stop() {
        let deadline = t0 + k * period_ns;
        let woke = wait_until_ns(deadline, o.spin_ns);
        let latency = woke - deadline;
        let _ = stats.wakeup_latency_ns.record(latency.max(1));
        s.counters.last_wakeup_latency_ns = latency;
        s.counters.max_wakeup_latency_ns = s.counters.max_wakeup_latency_ns.max(latency);
        s.poll_control()?;
        s.apply_due_controls(s.now())?;
        if s.paused() {
            // Keep the pace, hold the simulation: the deadlines go on, the plant does not.
            s.publish_paused()?;
            while s.ports.next_command()?.is_some() {
                s.counters.commands_received += 1;
                s.counters.stale_commands += 1;
            }
            k += 1;
            continue;
        }
        let state = s.publish_state()?;
        let want = state.period_index;
        let close = deadline + window_ns;
        let mut on_time = false;
        loop {
            // At most 64 commands per look at the clock: a flooding controller cannot hold the
            // period open past its window.
            let mut drained = 0;
            while drained < 64 {
                let Some(cmd) = s.ports.next_command()? else {
                    break;
                };
                drained += 1;
                s.counters.commands_received += 1;
                if cmd.answers_period > want {
                    s.counters.stale_commands += 1; // answers a future period: impossible, drop
                    continue;
                }
                if newest.is_none_or(|n| cmd.answers_period >= n.answers_period) {
                    if newest.is_some() {
                        s.counters.stale_commands += 1; // superseded before it was applied
                    }
                    on_time = cmd.answers_period == want;
                    newest = Some(cmd);
                } else {
                    s.counters.stale_commands += 1;
                }
            }
            if on_time || s.now() >= close {
                break;
            }
            match wait {
                WaitKind::Spin => std::hint::spin_loop(),
                WaitKind::Event => {
                    let left = close.saturating_sub(s.now());
                    s.ports.wait_command_event(Duration::from_nanos(left))?;
                }
            }
        }
        let now = s.now();
        let applied = newest.take();
        match applied {
            Some(cmd) if cmd.answers_period == want => {
                s.counters.commands_on_time += 1;
                s.apply(&cmd, now);
            }
            Some(cmd) => {
                s.counters.late_commands += 1;
                s.counters.missing_commands += 1;
                s.apply(&cmd, now);
            }
            None => {
                if s.controller_seen() {
                    s.counters.missing_commands += 1;
                }
            }
        }
        let trips = s.check_timeouts(now);
        if trips.contains(&true) {
            // The controller is gone: free its port for a successor (off the normal path).
            s.ports.clean_dead_nodes();
        }
        s.record(applied.as_ref(), trips)?;
        s.advance_period()?;
        if k % 50 == 0 {
            s.ports.refresh_connections();
        }
        if s.now() > deadline + period_ns {
            s.counters.deadline_overruns += 1;
        }
        k += 1;
        stats.periods += 1;
    }
    Ok(stats)
}
