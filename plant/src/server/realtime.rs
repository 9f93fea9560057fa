//! Real time: period k starts at the absolute deadline t0 + k·T (CLOCK_MONOTONIC). The plant
//! publishes state k, waits for the command answering k until the command window closes, and
//! closes the period with the newest command the core took (on time, or late by one period);
//! the core's watchdog counts periods. No WaitSet intervals or relative sleeps: no drift, no
//! coalescing. After a stall of the plant itself (SIGSTOP, a VM pause) whole missed periods
//! are skipped and counted (the default) or caught up as fast as the machine allows.

use super::link::{Link, LoopError};
use super::WaitKind;
use crate::rt::{monotonic_ns, wait_until_ns};
use crate::runtime::{classify_overrun, count_overrun, Liveness, Offer, PeriodStamps};
use hdrhistogram::Histogram;
use std::time::Duration;

/// What to do with control periods the plant missed entirely (it was not scheduled).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MissedPeriods {
    /// Skip them and count them: simulated time falls behind wall time by the stall.
    #[default]
    Skip,
    /// Run them back to back until the plant is on time again (open loop for the controller).
    CatchUp,
}

/// Real-time options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RealtimeOptions {
    /// Fraction of the control period the plant waits for the command of that period.
    pub command_window: f64,
    /// Busy-wait this long before each deadline \[ns\] (sleep before that): the spin margin of
    /// `serve --spin-margin-us`. At least the control period: the loop never sleeps (one core
    /// busy); smaller: a hybrid wait that leaves the core to others until the margin.
    pub spin_ns: u64,
    /// Policy for missed periods.
    pub missed: MissedPeriods,
}

impl Default for RealtimeOptions {
    /// Busy-wait up to 1 ms before each deadline: at the default 100 µs control period the loop
    /// never sleeps and owns one core (sleeping on a VM costs tens of µs of wake-up jitter).
    fn default() -> Self {
        Self {
            command_window: 0.5,
            spin_ns: 1_000_000,
            missed: MissedPeriods::Skip,
        }
    }
}

/// Timing of a real-time run.
pub struct RealtimeStats {
    /// Wake-up latency behind each period's deadline \[ns\].
    pub wakeup_latency_ns: Histogram<u64>,
    /// Periods run.
    pub periods: u64,
    /// Whole periods skipped after stalls.
    pub skipped_periods: u64,
}

/// Run until stopped.
pub fn run(l: &mut Link, wait: WaitKind, o: &RealtimeOptions) -> Result<RealtimeStats, LoopError> {
    let period_ns = (l.rt.plant().params().simulation.control_period_s * 1e9).round() as u64;
    let window_ns = (o.command_window.clamp(0.0, 0.95) * period_ns as f64) as u64;
    let mut stats = RealtimeStats {
        wakeup_latency_ns: Histogram::new_with_bounds(1, 10_000_000_000, 3)
            .expect("valid histogram bounds"),
        periods: 0,
        skipped_periods: 0,
    };
    let t0 = monotonic_ns() + 1_000_000;
    let mut k: u64 = 0;
    while !l.should_stop() {
        let mut deadline = t0 + k * period_ns;
        let woke = wait_until_ns(deadline, o.spin_ns);
        let latency = woke - deadline;
        let _ = stats.wakeup_latency_ns.record(latency.max(1));
        let c = l.rt.counters_mut();
        c.last_wakeup_latency_ns = latency;
        c.max_wakeup_latency_ns = c.max_wakeup_latency_ns.max(latency);
        let missed = latency / period_ns;
        if missed > 0 && o.missed == MissedPeriods::Skip {
            k += missed;
            stats.skipped_periods += missed;
            l.rt.counters_mut().skipped_periods += missed;
            deadline = t0 + k * period_ns;
        }
        l.begin_period()?;
        if l.rt.paused() {
            // Keep the pace, hold the simulation: the deadlines go on, the plant does not.
            l.publish_paused()?;
            l.drain()?;
            k += 1;
            continue;
        }
        let published_ns = l.publish_state()?.publish_monotonic_ns;
        let close = deadline + window_ns;
        let mut command_sent_ns = None;
        loop {
            // At most 64 commands per look at the clock: a flooding controller cannot hold the
            // period open past its window.
            let mut drained = 0;
            while drained < 64 {
                match l.receive()? {
                    None => break,
                    Some(Offer::OnTime) => {
                        command_sent_ns = Some(l.last_send_ns());
                        drained += 1;
                    }
                    Some(Offer::Late | Offer::Stale) => drained += 1,
                }
            }
            if l.rt.has_on_time() || monotonic_ns() >= close {
                break;
            }
            match wait {
                WaitKind::Spin => std::hint::spin_loop(),
                WaitKind::Event => {
                    let left = close.saturating_sub(monotonic_ns());
                    l.ports.wait_command_event(Duration::from_nanos(left))?;
                }
            }
        }
        let wait_end_ns = monotonic_ns();
        l.close_period(Liveness::Alive)?;
        if k.is_multiple_of(50) {
            l.ports.refresh_connections();
        }
        let stamps = PeriodStamps {
            deadline_ns: deadline,
            woke_ns: woke,
            published_ns,
            command_sent_ns,
            window_close_ns: close,
            wait_end_ns,
            end_ns: monotonic_ns(),
        };
        if let Some(cause) = classify_overrun(&stamps, period_ns) {
            count_overrun(l.rt.counters_mut(), cause);
        }
        k += 1;
        stats.periods += 1;
    }
    Ok(stats)
}
