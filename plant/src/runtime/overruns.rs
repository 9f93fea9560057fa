//! Real-time overruns by cause: where the time of a period that ended after the next deadline
//! went. Pure arithmetic on the loop's CLOCK_MONOTONIC stamps, so that the rule is tested with
//! synthetic stamps (docs/protocol.md §8.5 states it).
//!
//! The period from its deadline D to its end E is split into three shares that add up to
//! E − D exactly:
//!
//! - **woken late** (the operating system): the wake-up's lateness behind D;
//! - **waited for the command** (the controller): from the state's publish to the controller's
//!   send stamp of the command taken on time, or to the end of the wait when none came (the
//!   command window closed); clamped to the wait, and ending at the window's close at the
//!   latest (a wait that overslept the close is not the controller's);
//! - **work too long** (the plant): the rest — control requests, building and publishing the
//!   state, noticing the command, the steps, housekeeping (and any preemption during them,
//!   which the loop cannot tell from its own work).
//!
//! A period overruns when E > D + T; the overrun is charged to the largest share (ties: the
//! operating system before the controller before the plant).

use crane_controller_sdk::wire::TimingCounters;

/// The stamps of one real-time period [ns, CLOCK_MONOTONIC].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PeriodStamps {
    /// The period's deadline (after skipped periods: the deadline of the period run).
    pub deadline_ns: u64,
    /// When the loop woke up for it.
    pub woke_ns: u64,
    /// When the state was published (the wait for the command starts).
    pub published_ns: u64,
    /// The controller's send stamp of the command taken on time, if one came.
    pub command_sent_ns: Option<u64>,
    /// When the command window closed (deadline + window × period).
    pub window_close_ns: u64,
    /// When the wait for the command ended (command there, or the window closed).
    pub wait_end_ns: u64,
    /// When the period's work ended (steps and housekeeping done).
    pub end_ns: u64,
}

/// Who made a period overrun.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OverrunCause {
    /// The operating system woke the loop late.
    WokenLate,
    /// The plant's own work took too long.
    WorkTooLong,
    /// The plant waited for the controller's command.
    WaitedForCommand,
}

/// The three shares of a period \[ns\]; they add up to end − deadline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PeriodShares {
    /// Wake-up lateness (the operating system).
    pub woken_late_ns: u64,
    /// Waiting for the command (the controller).
    pub waiting_ns: u64,
    /// The rest (the plant).
    pub work_ns: u64,
}

impl PeriodStamps {
    /// Split the period into its shares (stamps out of order are clamped, never negative).
    pub fn shares(&self) -> PeriodShares {
        let total = self.end_ns.saturating_sub(self.deadline_ns);
        let woken_late_ns = self.woke_ns.saturating_sub(self.deadline_ns).min(total);
        let wait_from = self.published_ns;
        let wait_to = self.wait_end_ns.max(wait_from);
        let answered = self
            .command_sent_ns
            .unwrap_or(wait_to)
            .clamp(wait_from, wait_to)
            .min(self.window_close_ns.max(wait_from));
        let waiting_ns = (answered - wait_from).min(total - woken_late_ns);
        PeriodShares {
            woken_late_ns,
            waiting_ns,
            work_ns: total - woken_late_ns - waiting_ns,
        }
    }
}

/// The cause of the period's overrun, or `None` when it ended by the next deadline
/// (deadline + `period_ns`).
pub fn classify_overrun(t: &PeriodStamps, period_ns: u64) -> Option<OverrunCause> {
    if t.end_ns <= t.deadline_ns.saturating_add(period_ns) {
        return None;
    }
    let s = t.shares();
    let cause = if s.woken_late_ns >= s.waiting_ns && s.woken_late_ns >= s.work_ns {
        OverrunCause::WokenLate
    } else if s.waiting_ns >= s.work_ns {
        OverrunCause::WaitedForCommand
    } else {
        OverrunCause::WorkTooLong
    };
    Some(cause)
}

/// Count an overrun: `deadline_overruns` and its cause's counter (their sum stays equal).
pub fn count_overrun(c: &mut TimingCounters, cause: OverrunCause) {
    c.deadline_overruns += 1;
    match cause {
        OverrunCause::WokenLate => c.overruns_woken_late += 1,
        OverrunCause::WorkTooLong => c.overruns_work_too_long += 1,
        OverrunCause::WaitedForCommand => c.overruns_waited_for_command += 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: u64 = 100_000;
    const D: u64 = 1_000_000_000;

    /// A period: woken `late` after D, `pre` ns to publish, the command sent `answer` ns after
    /// the publish (None: no command, the wait lasted `wait`), then `post` ns of work.
    fn period(late: u64, pre: u64, answer: Option<u64>, wait: u64, post: u64) -> PeriodStamps {
        let woke = D + late;
        let published = woke + pre;
        let wait_end = published + wait;
        PeriodStamps {
            deadline_ns: D,
            woke_ns: woke,
            published_ns: published,
            command_sent_ns: answer.map(|a| published + a),
            // A window of 0.95: never reached by the waits of these periods.
            window_close_ns: D + 95_000,
            wait_end_ns: wait_end,
            end_ns: wait_end + post,
        }
    }

    #[test]
    fn a_period_that_ends_by_the_next_deadline_is_no_overrun() {
        assert_eq!(
            classify_overrun(&period(0, 1_000, Some(2_000), 2_500, 3_000), T),
            None
        );
        // Exactly at the next deadline is still in time.
        assert_eq!(
            classify_overrun(&period(40_000, 10_000, None, 10_000, 40_000), T),
            None
        );
    }

    #[test]
    fn the_shares_add_up_to_the_period() {
        let p = period(7_000, 1_000, Some(20_000), 21_000, 90_000);
        let s = p.shares();
        assert_eq!(s.woken_late_ns, 7_000);
        assert_eq!(s.waiting_ns, 20_000);
        // Pre-publish work, the 1 µs of noticing the command and the steps are the plant's.
        assert_eq!(s.work_ns, 1_000 + 1_000 + 90_000);
        assert_eq!(
            s.woken_late_ns + s.waiting_ns + s.work_ns,
            p.end_ns - p.deadline_ns
        );
    }

    #[test]
    fn a_late_wake_up_is_the_operating_systems() {
        let p = period(95_000, 1_000, Some(500), 1_000, 4_000);
        assert_eq!(classify_overrun(&p, T), Some(OverrunCause::WokenLate));
    }

    #[test]
    fn long_work_is_the_plants() {
        let p = period(500, 1_000, Some(2_000), 2_000, 120_000);
        assert_eq!(classify_overrun(&p, T), Some(OverrunCause::WorkTooLong));
    }

    #[test]
    fn waiting_out_the_window_is_the_controllers() {
        // No command: the plant waited 95 µs (window 0.95) and then needed 6 µs of work.
        let p = period(200, 800, None, 95_000, 6_000);
        assert_eq!(
            classify_overrun(&p, T),
            Some(OverrunCause::WaitedForCommand)
        );
        // A command sent at the end of that window: the same.
        let p = period(200, 800, Some(94_900), 95_000, 6_000);
        assert_eq!(
            classify_overrun(&p, T),
            Some(OverrunCause::WaitedForCommand)
        );
    }

    #[test]
    fn a_command_sent_early_but_noticed_late_is_not_the_controllers() {
        // The controller answered after 1 µs; the plant noticed it 90 µs later (preempted
        // while polling): the plant's share.
        let p = period(100, 900, Some(1_000), 91_000, 10_000);
        assert_eq!(classify_overrun(&p, T), Some(OverrunCause::WorkTooLong));
    }

    #[test]
    fn oversleeping_the_windows_close_is_not_the_controllers() {
        // No command; the wait should have ended at the close (D + 50 µs) but the event wait
        // woke 60 µs after it.
        let mut p = period(100, 900, None, 109_000, 2_000);
        p.window_close_ns = D + 50_000;
        assert_eq!(p.shares().waiting_ns, 49_000);
        assert_eq!(classify_overrun(&p, T), Some(OverrunCause::WorkTooLong));
    }

    #[test]
    fn send_stamps_outside_the_wait_are_clamped() {
        // A stamp before the publish (a lying clock) counts as no wait; after the wait's end,
        // as the whole wait.
        let mut p = period(0, 1_000, Some(0), 50_000, 60_000);
        p.command_sent_ns = Some(0);
        assert_eq!(p.shares().waiting_ns, 0);
        p.command_sent_ns = Some(u64::MAX);
        assert_eq!(p.shares().waiting_ns, 50_000);
        // Not past the window's close either.
        p.window_close_ns = D + 31_000;
        assert_eq!(p.shares().waiting_ns, 30_000);
    }

    #[test]
    fn counting_keeps_the_sum_equal_to_the_overruns() {
        let mut c = TimingCounters::default();
        for cause in [
            OverrunCause::WokenLate,
            OverrunCause::WorkTooLong,
            OverrunCause::WorkTooLong,
            OverrunCause::WaitedForCommand,
        ] {
            count_overrun(&mut c, cause);
        }
        assert_eq!(c.deadline_overruns, 4);
        assert_eq!(
            (
                c.overruns_woken_late,
                c.overruns_work_too_long,
                c.overruns_waited_for_command
            ),
            (1, 2, 1)
        );
    }
}
