//! The JSON report of a server run.

use super::{ClockKind, WaitKind};
use crate::report::RunReport;
use crane_controller_sdk::wire::TimingCounters;

/// The report of a server run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ServeReport {
    /// Instance served.
    pub instance: String,
    /// Clock mode.
    pub clock: ClockKind,
    /// Wait mode.
    pub wait: WaitKind,
    /// Lockstep, event wait: `serve --poll-margin-us`, if set \[µs\].
    pub poll_margin_us: Option<f64>,
    /// Table 1 and energy of the run (as `simulate` reports them).
    #[serde(flatten)]
    pub run: RunReport,
    /// Command and timing counters (as published in the state).
    pub counters: CountersReport,
    /// Real-time only: wake-up latency behind the deadlines \[ns\].
    pub wakeup_latency_ns: Option<LatencyReport>,
    /// Lockstep only: publish of a state to receipt of its command \[ns\].
    pub round_trip_ns: Option<LatencyReport>,
    /// Lockstep only: the round trip's phases, split at the controller's send stamp \[ns\].
    pub round_trip_phases: Option<PhasesReport>,
    /// CPU time (user + system) the plant process used during the run \[s\]; compare with
    /// `wall_s` (1 core fully busy = `wall_s`).
    pub cpu_s: f64,
    /// Involuntary context switches of the plant process during the run: how often the
    /// scheduler preempted it (a preemption during the period's work counts as
    /// `overruns_work_too_long`: compare).
    pub preemptions: u64,
    /// Trace rows written and dropped.
    pub trace_rows: Option<(u64, u64)>,
    /// Why the run stopped before its end, if it did (a write error, divergence).
    pub stopped_by: Option<String>,
}

/// Percentiles of a latency \[ns\].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LatencyReport {
    /// Median.
    pub p50_ns: u64,
    /// 90th percentile.
    pub p90_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// 99.9th percentile.
    pub p999_ns: u64,
    /// Largest.
    pub max_ns: u64,
    /// Samples.
    pub count: u64,
}

impl LatencyReport {
    /// From an HdrHistogram.
    pub fn from_histogram(h: &hdrhistogram::Histogram<u64>) -> Self {
        Self {
            p50_ns: h.value_at_quantile(0.5),
            p90_ns: h.value_at_quantile(0.9),
            p99_ns: h.value_at_quantile(0.99),
            p999_ns: h.value_at_quantile(0.999),
            max_ns: h.max(),
            count: h.len(),
        }
    }
}

/// The phases of the lockstep round trip \[ns\].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PhasesReport {
    /// Publish of the state to the controller's send stamp of its command (transport out,
    /// the controller's receive, step and bookkeeping).
    pub to_controller_send_ns: LatencyReport,
    /// The controller's send stamp to the plant's receipt (transport back, plant polling).
    pub from_controller_send_ns: LatencyReport,
    /// Each housekeeping pass of the waiting plant (every 5 ms: connections, control
    /// requests).
    pub housekeeping_ns: LatencyReport,
}

/// [`TimingCounters`] for the JSON report, plus what only the report carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[allow(missing_docs)]
pub struct CountersReport {
    pub commands_received: u64,
    pub commands_on_time: u64,
    pub late_commands: u64,
    pub stale_commands: u64,
    pub missing_commands: u64,
    pub rejected_commands: u64,
    pub clamped_commands: u64,
    /// Real time: periods whose work ended after the next deadline; the sum of the three
    /// `overruns_*` (docs/protocol.md §8.5).
    pub deadline_overruns: u64,
    /// Overruns charged to the operating system (the loop woke late).
    pub overruns_woken_late: u64,
    /// Overruns charged to the plant (its own work took the largest share).
    pub overruns_work_too_long: u64,
    /// Overruns charged to the controller (waiting for its command took the largest share).
    pub overruns_waited_for_command: u64,
    pub command_timeouts: u64,
    pub trace_rows_dropped: u64,
    pub max_wakeup_latency_ns: u64,
    /// Real time: whole control periods skipped after a stall of the plant (policy `skip`).
    pub skipped_periods: u64,
}

impl CountersReport {
    /// The counters, with the periods skipped.
    pub fn new(c: &TimingCounters, skipped_periods: u64) -> Self {
        Self {
            commands_received: c.commands_received,
            commands_on_time: c.commands_on_time,
            late_commands: c.late_commands,
            stale_commands: c.stale_commands,
            missing_commands: c.missing_commands,
            rejected_commands: c.rejected_commands,
            clamped_commands: c.clamped_commands,
            deadline_overruns: c.deadline_overruns,
            overruns_woken_late: c.overruns_woken_late,
            overruns_work_too_long: c.overruns_work_too_long,
            overruns_waited_for_command: c.overruns_waited_for_command,
            command_timeouts: c.command_timeouts,
            trace_rows_dropped: c.trace_rows_dropped,
            max_wakeup_latency_ns: c.max_wakeup_latency_ns,
            skipped_periods,
        }
    }
}
