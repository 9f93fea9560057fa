//! Sleeping on an iceoryx2 event with an accurate timeout. iceoryx2 0.10's
//! `Listener::timed_wait` hands the timeout to the socket's `SO_RCVTIMEO`, which the kernel
//! counts in whole scheduler ticks: on this project's 250 Hz kernel every wait of 1 µs to 4 ms
//! slept about 8 ms. Here the listener's descriptor is polled with a high-resolution timeout
//! (`ppoll`, see `os.rs`) and the notifications are then drained without blocking. A signal
//! (Ctrl-C) is a normal wake-up: the caller re-checks its stop flag.

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::prelude::FileDescriptorBased;
use std::time::Duration;

/// Why waiting on an event failed.
#[derive(Debug, thiserror::Error)]
pub enum EventWaitError {
    /// Taking the notifications off the listener failed.
    #[error("draining the event listener failed")]
    Drain(#[source] ListenerWaitError),
    /// Polling the listener's descriptor failed.
    #[error("polling the event listener's descriptor failed")]
    Poll(#[source] std::io::Error),
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for iceoryx2::prelude::ipc::Service {}
    impl Sealed for iceoryx2::prelude::ipc_threadsafe::Service {}
}

/// The iceoryx2 service kinds whose event listeners have a descriptor to poll: `ipc` and
/// `ipc_threadsafe` (their events are Unix datagram sockets).
pub trait PollableService: iceoryx2::service::Service + sealed::Sealed {
    /// The listener's descriptor.
    fn listener_descriptor(listener: &Listener<Self>) -> &iceoryx2::prelude::FileDescriptor;
}

impl<S> PollableService for S
where
    S: iceoryx2::service::Service + sealed::Sealed,
    Listener<S>: FileDescriptorBased,
{
    fn listener_descriptor(listener: &Listener<Self>) -> &iceoryx2::prelude::FileDescriptor {
        listener.file_descriptor()
    }
}

/// Wait for a notification for at most `timeout` and consume every notification pending. A
/// notification already pending returns at once; under 1 µs it does not sleep at all.
pub fn wait_for_event<S: PollableService>(
    listener: &Listener<S>,
    timeout: Duration,
) -> Result<(), EventWaitError> {
    // First the non-blocking drain, as iceoryx2's own waits do: an event can be marked notified
    // with its datagram already taken (a notifier that ran during the last drain), and a
    // notifier sends no datagram while the event is marked notified, so polling the
    // descriptor alone could sleep through it.
    if drain(listener)? > 0 || timeout < Duration::from_micros(1) {
        return Ok(());
    }
    let fd = S::listener_descriptor(listener);
    if crate::os::wait_readable(fd, timeout).map_err(EventWaitError::Poll)? {
        drain(listener)?;
    }
    Ok(())
}

/// Consume the pending notifications without blocking; how many there were.
fn drain<S: iceoryx2::service::Service>(listener: &Listener<S>) -> Result<u64, EventWaitError> {
    match listener.try_wait(|_| {}) {
        Ok(n) => Ok(n),
        Err(ListenerWaitError::InterruptSignal) => Ok(0),
        Err(e) => Err(EventWaitError::Drain(e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::port::notifier::Notifier;
    use iceoryx2::prelude::*;
    use std::time::Instant;

    fn listener_and_notifier() -> (
        Node<ipc::Service>,
        Listener<ipc::Service>,
        Notifier<ipc::Service>,
    ) {
        let mut config = iceoryx2::config::Config::default();
        let name = format!(
            "event_wait_{}_{}",
            std::process::id(),
            crate::clock::monotonic_ns()
        );
        config.global.prefix = name.as_str().try_into().unwrap();
        let node = NodeBuilder::new()
            .config(&config)
            .create::<ipc::Service>()
            .unwrap();
        let event = node
            .service_builder(&name.as_str().try_into().unwrap())
            .event()
            .open_or_create()
            .unwrap();
        let listener = event.listener_builder().create().unwrap();
        let notifier = event.notifier_builder().create().unwrap();
        (node, listener, notifier)
    }

    /// The timeout is kept, not rounded to scheduler ticks. Judged on the fastest of 20 waits
    /// of 100 µs against one tick of a 250 Hz kernel (4 ms): a tick-based timeout can never
    /// return before its tick (the unfixed wait: 8 ms every time), while load only delays some
    /// wake-ups, so the fastest of 20 stays far below 4 ms on a loaded machine too. Never
    /// before the timeout: that is a lower bound.
    #[test]
    fn a_short_timeout_is_not_rounded_to_scheduler_ticks() {
        let (_node, listener, _notifier) = listener_and_notifier();
        let timeout = Duration::from_micros(100);
        let mut fastest = Duration::MAX;
        for _ in 0..20 {
            let start = Instant::now();
            wait_for_event(&listener, timeout).unwrap();
            let took = start.elapsed();
            assert!(
                took >= timeout,
                "returned after {took:?}, before the {timeout:?} timeout"
            );
            fastest = fastest.min(took);
        }
        assert!(
            fastest < Duration::from_millis(4),
            "the fastest of 20 waits of 100 µs took {fastest:?}: the timeout is rounded to ticks"
        );
    }

    #[test]
    fn a_pending_notification_returns_at_once_and_is_consumed() {
        let (_node, listener, notifier) = listener_and_notifier();
        notifier.notify().unwrap();
        notifier.notify().unwrap();
        let start = Instant::now();
        wait_for_event(&listener, Duration::from_secs(30)).unwrap();
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "waited out the timeout"
        );
        // Consumed: nothing is left pending.
        assert_eq!(listener.try_wait(|_| {}).unwrap(), 0);
    }
}
