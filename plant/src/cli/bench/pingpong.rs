//! Baselines of the latency benchmark, with the plant's payload sizes (a `PlantState` out, a
//! `ControllerCommand` back): a bare iceoryx2 publish-subscribe ping-pong between two processes
//! (the floor of this transport) and a UDP ping-pong over loopback (what a socket-based
//! co-simulation gives). Both sides busy-poll.

use crane_controller_sdk::clock::monotonic_ns;
use crane_controller_sdk::wire::{self, ControllerCommand, PlantState};
use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

const PING: &str = "bench/ping";
const PONG: &str = "bench/pong";

fn hist() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("valid histogram bounds")
}

fn node(instance: &str) -> anyhow::Result<Node<ipc::Service>> {
    let config = wire::instance_config(instance)?;
    std::fs::create_dir_all(wire::instance_root(instance))?;
    NodeBuilder::new()
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| anyhow::anyhow!("node: {e:?}"))
}

fn service_name(n: &str) -> anyhow::Result<ServiceName> {
    n.try_into()
        .map_err(|e| anyhow::anyhow!("service name {n}: {e:?}"))
}

type Ipc = ipc::Service;

fn err(e: &dyn std::fmt::Debug) -> anyhow::Error {
    anyhow::anyhow!("iceoryx2: {e:?}")
}

/// A publisher of `O` and a subscriber of `B`.
type PubSub<O, B> = (
    iceoryx2::port::publisher::Publisher<Ipc, O, ()>,
    iceoryx2::port::subscriber::Subscriber<Ipc, B, ()>,
);

/// A publisher on service `out` and a subscriber on service `back`.
fn ports<O, B>(node: &Node<Ipc>, out: &str, back: &str) -> anyhow::Result<PubSub<O, B>>
where
    O: std::fmt::Debug + ZeroCopySend + 'static,
    B: std::fmt::Debug + ZeroCopySend + 'static,
{
    let publisher = node
        .service_builder(&service_name(out)?)
        .publish_subscribe::<O>()
        .open_or_create()
        .map_err(|e| err(&e))?
        .publisher_builder()
        .create()
        .map_err(|e| err(&e))?;
    let subscriber = node
        .service_builder(&service_name(back)?)
        .publish_subscribe::<B>()
        .open_or_create()
        .map_err(|e| err(&e))?
        .subscriber_builder()
        .create()
        .map_err(|e| err(&e))?;
    Ok((publisher, subscriber))
}

/// Round trips of the iceoryx2 baseline, split at the pong side's send stamp [ns].
pub struct RawRoundTrips {
    /// Ping's send to its receipt of the answer.
    pub total: Histogram<u64>,
    /// Ping's send to the pong side's send stamp.
    pub to_send: Histogram<u64>,
    /// The pong side's send stamp to ping's receipt.
    pub from_send: Histogram<u64>,
}

/// How long one side waits for the other at most (a loaded 2-core machine runs two busy
/// pollers at a fraction of their speed).
const GIVE_UP: Duration = Duration::from_secs(300);

/// The ping side: `count` round trips after `warmup`; returns the round-trip histograms.
pub fn iceoryx2_ping(instance: &str, count: u64, warmup: u64) -> anyhow::Result<RawRoundTrips> {
    let node = node(instance)?;
    let (ping, pong) = ports::<PlantState, ControllerCommand>(&node, PING, PONG)?;
    let mut r = RawRoundTrips {
        total: hist(),
        to_send: hist(),
        from_send: hist(),
    };
    let deadline = Instant::now() + GIVE_UP;
    let mut k: u64 = 0;
    let mut state = PlantState::default();
    // Wait for the pong side to answer once before measuring.
    while k < count + warmup {
        state.period_index = k;
        let t0 = monotonic_ns();
        ping.loan_uninit()
            .map_err(|e| err(&e))?
            .write_payload(state)
            .send()
            .map_err(|e| err(&e))?;
        let spin_until = monotonic_ns() + 50_000_000;
        loop {
            if let Some(s) = pong.receive().map_err(|e| err(&e))? {
                if s.answers_period == k {
                    let t1 = monotonic_ns();
                    if k >= warmup {
                        let sent = s.send_monotonic_ns.clamp(t0, t1);
                        let _ = r.total.record((t1 - t0).max(1));
                        let _ = r.to_send.record((sent - t0).max(1));
                        let _ = r.from_send.record((t1 - sent).max(1));
                    }
                    k += 1;
                    break;
                }
            }
            if monotonic_ns() > spin_until {
                break; // resend (the pong side may not be connected yet)
            }
            std::hint::spin_loop();
        }
        anyhow::ensure!(
            Instant::now() < deadline,
            "iceoryx2 ping-pong: no answer from the pong process"
        );
    }
    Ok(r)
}

/// The pong side: answer pings until it answered the last one (index `total` − 1; pings
/// resent after a lost first answer are answered again), then exit.
pub fn iceoryx2_pong(instance: &str, total: u64) -> anyhow::Result<()> {
    let node = node(instance)?;
    let (pong, ping) = ports::<ControllerCommand, PlantState>(&node, PONG, PING)?;
    let deadline = Instant::now() + GIVE_UP;
    let mut answered = 0;
    while answered < total && Instant::now() < deadline {
        if let Some(s) = ping.receive().map_err(|e| err(&e))? {
            let cmd = ControllerCommand {
                answers_period: s.period_index,
                send_monotonic_ns: monotonic_ns(),
                ..Default::default()
            };
            pong.loan_uninit()
                .map_err(|e| err(&e))?
                .write_payload(cmd)
                .send()
                .map_err(|e| err(&e))?;
            answered = s.period_index + 1;
        } else {
            std::hint::spin_loop();
        }
    }
    Ok(())
}

const STATE_BYTES: usize = std::mem::size_of::<PlantState>();
const COMMAND_BYTES: usize = std::mem::size_of::<ControllerCommand>();

/// UDP ping side on loopback: `count` round trips to `peer` after `warmup`. `blocking`: the
/// receive sleeps in the kernel, as a socket-based co-simulation usually waits; otherwise it
/// busy-polls a non-blocking socket, the waiting strategy of `plant_spin`.
pub fn udp_ping(
    socket: &UdpSocket,
    peer: &str,
    count: u64,
    warmup: u64,
    blocking: bool,
) -> anyhow::Result<Histogram<u64>> {
    socket.set_nonblocking(!blocking)?;
    socket.set_read_timeout(Some(Duration::from_millis(50)))?;
    let mut h = hist();
    let mut buf = [0u8; 2048];
    let mut k = 0u64;
    let deadline = Instant::now() + GIVE_UP;
    while k < count + warmup {
        let mut msg = [0u8; STATE_BYTES];
        msg[..8].copy_from_slice(&k.to_le_bytes());
        let t0 = monotonic_ns();
        socket.send_to(&msg, peer)?;
        // No answer within 50 ms: send again (the pong side may not be up yet).
        let resend_at = t0 + 50_000_000;
        loop {
            match socket.recv(&mut buf) {
                Ok(n) if n >= 8 && u64::from_le_bytes(buf[..8].try_into().unwrap()) == k => {
                    if k >= warmup {
                        let _ = h.record((monotonic_ns() - t0).max(1));
                    }
                    k += 1;
                    break;
                }
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock && !blocking => {
                    std::hint::spin_loop()
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    break
                }
                Err(e) => return Err(e.into()),
            }
            if monotonic_ns() > resend_at {
                break;
            }
        }
        anyhow::ensure!(
            Instant::now() < deadline,
            "UDP ping-pong: no answer from the pong process"
        );
    }
    Ok(h)
}

/// UDP pong side: echo a command-sized answer to each ping until the last (index `total` − 1;
/// or until nothing came for 10 s), blocking or busy-polling as the ping side.
pub fn udp_pong(socket: &UdpSocket, total: u64, blocking: bool) -> anyhow::Result<()> {
    socket.set_nonblocking(!blocking)?;
    socket.set_read_timeout(Some(Duration::from_secs(10)))?;
    let mut buf = [0u8; 2048];
    let mut answer = [0u8; COMMAND_BYTES];
    let mut answered = 0;
    let mut last = Instant::now();
    while answered < total && last.elapsed() < Duration::from_secs(10) {
        match socket.recv_from(&mut buf) {
            Ok((n, from)) if n >= 8 => {
                answer[..8].copy_from_slice(&buf[..8]);
                socket.send_to(&answer, from)?;
                // Resent pings are answered again; the last index ends the loop.
                answered = u64::from_le_bytes(answer[..8].try_into().expect("8 bytes")) + 1;
                last = Instant::now();
            }
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock && !blocking => {
                std::hint::spin_loop()
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                break
            }
            Err(e) => return Err(e.into()),
        }
    }
    Ok(())
}
