//! The harness's one piece of OS code: signals to its own children.
#![allow(unsafe_code)]

/// Send `sig` to process `pid` (a child of this test process, not yet reaped).
pub fn kill(pid: u32, sig: libc::c_int) -> std::io::Result<()> {
    // SAFETY: kill(2) takes a pid and a signal number; it touches no memory of ours.
    let rc = unsafe { libc::kill(pid as libc::pid_t, sig) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}
