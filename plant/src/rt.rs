//! OS-specific real-time helpers, all `unsafe` of the plant in one place: absolute-deadline
//! sleeping on CLOCK_MONOTONIC, memory locking and real-time scheduling (both best effort).
#![allow(unsafe_code)]

use std::time::Duration;

pub use crane_controller_sdk::clock::monotonic_ns;

/// Sleep until CLOCK_MONOTONIC reaches `deadline_ns` (absolute: no drift from the work done
/// between deadlines). Returns early only on a signal.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: `ts` is a valid timespec; the remaining-time pointer may be null with
    // TIMER_ABSTIME. EINTR just returns early, which the caller's spin phase absorbs.
    unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &ts,
            std::ptr::null_mut(),
        );
    }
}

/// Sleep until `spin_ns` before the deadline, then busy-wait to it: microsecond accuracy
/// without burning the core for the whole period. Returns the time reached [ns].
pub fn wait_until_ns(deadline_ns: u64, spin_ns: u64) -> u64 {
    let now = monotonic_ns();
    if deadline_ns > now + spin_ns {
        sleep_until_ns(deadline_ns - spin_ns);
    }
    loop {
        let now = monotonic_ns();
        if now >= deadline_ns {
            return now;
        }
        std::hint::spin_loop();
    }
}

/// Set the calling thread's timer slack to 1 ns: without it every timed sleep (clock_nanosleep,
/// ppoll) may end up to 50 µs late, so that the kernel can batch wake-ups.
pub fn precise_timer_slack() {
    // SAFETY: PR_SET_TIMERSLACK takes one integer argument; failure leaves the default slack.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0);
    }
}

/// What the real-time setup achieved.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RtSetup {
    /// `mlockall` succeeded (no page faults on the hot path).
    pub memory_locked: bool,
    /// SCHED_FIFO was granted.
    pub fifo_priority: Option<i32>,
}

/// Lock memory, set the timer slack to 1 ns (the default 50 µs slack makes every sleep up to
/// 50 µs late) and ask for SCHED_FIFO at `priority`; locking and FIFO need privileges and are
/// skipped (reported in the result) without them.
pub fn setup_realtime(priority: Option<i32>) -> RtSetup {
    precise_timer_slack();
    // SAFETY: mlockall only takes flags; failure is reported through the return value.
    let memory_locked = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0;
    let fifo_priority = priority.and_then(|p| {
        let param = libc::sched_param { sched_priority: p };
        // SAFETY: pid 0 is this thread; `param` is a valid sched_param for the call's duration.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        (rc == 0).then_some(p)
    });
    RtSetup {
        memory_locked,
        fifo_priority,
    }
}

/// Pin the calling thread to CPU `cpu` (sched_setaffinity); `false` when the CPU does not
/// exist or the call is refused.
pub fn pin_thread_to_cpu(cpu: usize) -> bool {
    if cpu >= libc::CPU_SETSIZE as usize {
        return false;
    }
    // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET writes inside it for
    // cpu < CPU_SETSIZE (checked above); pid 0 is the calling thread, and the size passed is
    // that of the set.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
    }
}

/// What a process (or its waited-for children) used so far.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Usage {
    /// CPU time, user + system \[s\].
    pub cpu_s: f64,
    /// Involuntary context switches: how often the scheduler preempted it.
    pub preemptions: u64,
}

/// [`Usage`] of this process (`children` false) or of its children that were waited for
/// (`children` true); NaN / 0 if getrusage fails.
pub fn usage(children: bool) -> Usage {
    let who = if children {
        libc::RUSAGE_CHILDREN
    } else {
        libc::RUSAGE_SELF
    };
    // SAFETY: a zeroed rusage is a valid value for getrusage to overwrite; the pointer is to
    // this exclusively borrowed local for the call's duration.
    let (rc, ru) = unsafe {
        let mut ru: libc::rusage = std::mem::zeroed();
        (libc::getrusage(who, &mut ru), ru)
    };
    if rc != 0 {
        return Usage {
            cpu_s: f64::NAN,
            preemptions: 0,
        };
    }
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    Usage {
        cpu_s: s(ru.ru_utime) + s(ru.ru_stime),
        preemptions: ru.ru_nivcsw.max(0) as u64,
    }
}

/// A `Duration` in nanoseconds, saturating.
pub fn ns(d: Duration) -> u64 {
    d.as_nanos().min(u128::from(u64::MAX)) as u64
}

/// Restore the default SIGPIPE action, so that `crane-plant params | head` ends quietly
/// instead of panicking on a closed stdout (Rust ignores SIGPIPE by default).
pub fn default_sigpipe() {
    // SAFETY: setting a signal's disposition to SIG_DFL installs no handler code.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Send SIGKILL to every process of the process group `pgid` (a child started with
/// `process_group(0)` leads its own group, whose id is its pid). Returns whether it was sent.
pub fn kill_process_group(pgid: u32) -> bool {
    let Ok(pgid) = libc::pid_t::try_from(pgid) else {
        return false;
    };
    if pgid <= 1 {
        return false;
    }
    // SAFETY: kill(2) with a negative pid only sends a signal to that process group; no memory
    // is passed. pgid > 1, so neither every process (-1) nor our own group (0) is targeted.
    unsafe { libc::kill(-pgid, libc::SIGKILL) == 0 }
}
