//! Sleeping on an iceoryx2 event safely: iceoryx2 0.10 rounds a listener timeout down to whole
//! microseconds and passes it to `SO_RCVTIMEO`, where 0 means "wait forever"; and a signal
//! (Ctrl-C) ends the wait with `InterruptSignal`. Both are handled here, for plant and SDK.

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use std::time::Duration;

/// Wait for a notification for at most `timeout`. Under 1 µs it does not sleep at all; the
/// timeout is rounded up to whole µs; a signal is a normal wake-up (the caller re-checks its
/// stop flag).
pub fn wait_for_event<S: iceoryx2::service::Service>(
    listener: &Listener<S>,
    timeout: Duration,
) -> Result<(), ListenerWaitError> {
    if timeout < Duration::from_micros(1) {
        return Ok(());
    }
    let rounded = Duration::from_micros(timeout.as_nanos().div_ceil(1000) as u64);
    match listener.timed_wait(|_| {}, rounded) {
        Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
        Err(e) => Err(e),
    }
}
