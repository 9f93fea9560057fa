//! The hardware floor of a round trip on this machine: two threads pinned to two different
//! cores ping-pong one cache line with atomics (no transport, no system call). The ping side
//! writes an odd number, the pong side answers with the next even one; each round trip moves
//! the line to the other core and back. A round trip is timed with CLOCK_MONOTONIC (vDSO; the
//! 20-30 ns of the clock read itself are included). Both sides are threads of their own, so the
//! benchmark's main thread (whose affinity the processes it spawns inherit) is never pinned.

use super::percentiles;
use crane_plant::rt::{monotonic_ns, pin_thread_to_cpu};
use hdrhistogram::Histogram;
use serde_json::Value;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// One cache line holding the ping-pong counter (nothing else shares it).
#[repr(align(128))]
struct Line(AtomicU64);

/// How long the ping side waits for an answer before giving up (a loaded machine).
const GIVE_UP: Duration = Duration::from_secs(300);

/// `count` round trips after `warmup`, ping on CPU 0 and pong on CPU 1.
pub fn measure(count: u64, warmup: u64) -> anyhow::Result<Value> {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    anyhow::ensure!(
        cpus >= 2,
        "cache_line needs 2 CPUs to ping-pong between (this machine offers {cpus})"
    );
    let line = Arc::new(Line(AtomicU64::new(0)));
    let stop = Arc::new(AtomicBool::new(false));
    let total = count + warmup;
    let (pong_line, pong_stop) = (line.clone(), stop.clone());
    let pong = std::thread::spawn(move || -> anyhow::Result<()> {
        anyhow::ensure!(pin_thread_to_cpu(1), "cannot pin the pong thread to CPU 1");
        for k in 0..total {
            let ping = 2 * k + 1;
            while pong_line.0.load(Ordering::Acquire) != ping {
                if pong_stop.load(Ordering::Relaxed) {
                    return Ok(());
                }
                std::hint::spin_loop();
            }
            pong_line.0.store(ping + 1, Ordering::Release);
        }
        Ok(())
    });
    let ping = std::thread::spawn(move || -> anyhow::Result<Histogram<u64>> {
        let result = (|| {
            anyhow::ensure!(pin_thread_to_cpu(0), "cannot pin the ping thread to CPU 0");
            let mut h = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3)?;
            let start = Instant::now();
            for k in 0..total {
                let t0 = monotonic_ns();
                line.0.store(2 * k + 1, Ordering::Release);
                while line.0.load(Ordering::Acquire) != 2 * k + 2 {
                    std::hint::spin_loop();
                    anyhow::ensure!(
                        start.elapsed() < GIVE_UP,
                        "cache_line: no answer from the pong thread"
                    );
                }
                if k >= warmup {
                    let _ = h.record((monotonic_ns() - t0).max(1));
                }
            }
            Ok(h)
        })();
        stop.store(true, Ordering::Relaxed);
        result
    });
    let h = ping
        .join()
        .map_err(|_| anyhow::anyhow!("cache_line: the ping thread panicked"))?;
    pong.join()
        .map_err(|_| anyhow::anyhow!("cache_line: the pong thread panicked"))??;
    Ok(percentiles(&h?))
}
