//! All `unsafe` and OS calls of the SDK in one place: the monotonic clock, the effective user
//! id, and waiting for a file descriptor to become readable with a nanosecond timeout.
#![allow(unsafe_code)]

use std::time::Duration;

/// CLOCK_MONOTONIC in nanoseconds: comparable between processes on one machine.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec into the valid, exclusively borrowed `ts`;
    // CLOCK_MONOTONIC always exists on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    debug_assert_eq!(rc, 0);
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// The effective user id of this process: part of every instance's shared-memory prefix and
/// of the default root path, and the owner the plant and its clients expect of both.
pub fn effective_uid() -> u32 {
    // SAFETY: geteuid(2) takes no arguments, cannot fail and touches no memory of ours.
    unsafe { libc::geteuid() }
}

/// Sleep until `fd` (an iceoryx2 event listener's socket) is readable or `timeout` passed,
/// whichever comes first; a signal ends the sleep early. The timeout is a high-resolution timer
/// (ppoll), accurate to the thread's timer slack, unlike a socket's `SO_RCVTIMEO`, which counts
/// whole scheduler ticks (a 30 µs timeout slept 8 ms on a 250 Hz kernel). Returns whether the
/// descriptor is readable.
pub(crate) fn wait_readable(
    fd: &iceoryx2::prelude::FileDescriptor,
    timeout: Duration,
) -> std::io::Result<bool> {
    // SAFETY: the value is only passed to ppoll below while `fd`, borrowed for the whole call,
    // keeps the descriptor open; it is never closed or stored.
    let fd = unsafe { fd.native_handle() };
    let mut pfd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: one valid pollfd (nfds 1) and a valid timespec, both living across the call; a
    // null signal mask keeps the thread's mask.
    let rc = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
    if rc < 0 {
        let e = std::io::Error::last_os_error();
        return match e.kind() {
            std::io::ErrorKind::Interrupted => Ok(false),
            _ => Err(e),
        };
    }
    Ok(rc > 0 && pfd.revents & libc::POLLIN != 0)
}
