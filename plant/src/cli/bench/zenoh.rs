//! `bench latency`, modes `zenoh` and `zenoh_raw` (feature `zenoh`): the lockstep round trip
//! plant → bridge → remote echo-controller → bridge → plant over loopback TCP, and, in the
//! same run, a bare Zenoh ping-pong between two processes with the same payloads (a
//! `PlantState` out, a `ControllerCommand` back) and the same settings (a listening peer and a
//! client, express, real-time priority, blocking congestion control). The ratio is what the
//! bridge (two iceoryx2 hops and its loop) adds to Zenoh itself.

use super::latency::WARMUP;
use super::{bin_path, finish, instance, percentiles, spawn, temp};
use crane_controller_sdk::clock::monotonic_ns;
use crane_controller_sdk::remote::config::{session_config, SessionRole};
use crane_controller_sdk::wire::{ControllerCommand, PlantState};
use crane_plant::model::PlantParams;
use serde_json::Value;
use std::process::Command;
use std::time::Duration;
use zenoh::handlers::FifoChannel;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

const PING: &str = "crane-bench/ping";
const PONG: &str = "crane-bench/pong";

fn endpoint() -> anyhow::Result<String> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port();
    Ok(format!("tcp/127.0.0.1:{port}"))
}

fn zerr(e: zenoh::Error) -> anyhow::Error {
    anyhow::anyhow!("zenoh: {e}")
}

/// Lockstep plant, bridge and `echo-controller --remote`, three processes; the plant's
/// publish → command receipt histogram. `extra`: more arguments of the plant's `serve`.
pub(super) fn through_bridge(count: u64, wait: &str, extra: &[&str]) -> anyhow::Result<Value> {
    let params = PlantParams::default();
    let duration = format!(
        "{}",
        (count + WARMUP) as f64 * params.simulation.control_period_s
    );
    let inst = instance("zenoh");
    let ep = endpoint()?;
    let report = temp("zenoh.json");
    let exe = std::env::current_exe()?;
    let plant = spawn(
        Command::new(&exe)
            .args(["serve", "--instance", &inst, "--clock", "lockstep"])
            .args(["--wait", wait, "--duration", &duration])
            .args(extra)
            .arg("--report-json")
            .arg(&report),
    )?;
    let bridge =
        spawn(Command::new(&exe).args(["bridge", "--instance", &inst, "--listen", &ep, "--once"]))?;
    let echo = spawn(Command::new(bin_path("echo-controller")?).args([
        "--instance",
        &inst,
        "--remote",
        &ep,
        "--connect-timeout-ms",
        "60000",
    ]))?;
    finish(plant, "plant", Duration::from_secs(1200))?;
    let _ = finish(echo, "echo-controller --remote", Duration::from_secs(10));
    let _ = finish(bridge, "bridge", Duration::from_secs(10));
    let _ = crane_controller_sdk::wire::remove_instance_files(&inst);
    let text = std::fs::read_to_string(&report)?;
    let _ = std::fs::remove_file(&report);
    let r: Value = serde_json::from_str(&text)?;
    let mut v = r["round_trip_ns"].clone();
    // Split at the remote controller's send stamp: out (plant → bridge → controller) and back.
    v["phases"] = r["round_trip_phases"].clone();
    v["plant_cpu_s"] = r["cpu_s"].clone();
    v["plant_wall_s"] = r["wall_s"].clone();
    Ok(v)
}

/// Ping here (a peer listening on loopback), pong in a child process (a client).
pub(super) fn raw_ping(count: u64) -> anyhow::Result<Value> {
    let ep = endpoint()?;
    let config = session_config(SessionRole::Bridge, None, std::slice::from_ref(&ep), &[])?;
    let session = zenoh::open(config).wait().map_err(zerr)?;
    let ping = session
        .declare_publisher(PING)
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(zerr)?;
    let pong = session
        .declare_subscriber(PONG)
        .with(FifoChannel::new(16))
        .wait()
        .map_err(zerr)?;
    let child = spawn(Command::new(std::env::current_exe()?).args([
        "bench",
        "pong-zenoh",
        "--endpoint",
        &ep,
    ]))?;
    let out = vec![0u8; std::mem::size_of::<PlantState>()];
    // Until the pong side is up: ping every 100 ms.
    let up = std::time::Instant::now();
    loop {
        ping.put(out.clone()).wait().map_err(zerr)?;
        if pong
            .recv_timeout(Duration::from_millis(100))
            .map_err(zerr)?
            .is_some()
        {
            break;
        }
        anyhow::ensure!(
            up.elapsed() < Duration::from_secs(60),
            "the Zenoh pong process did not answer within 60 s"
        );
    }
    let mut h = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3)?;
    for i in 0..count + WARMUP {
        let t0 = monotonic_ns();
        ping.put(out.clone()).wait().map_err(zerr)?;
        let back = pong
            .recv_timeout(Duration::from_secs(10))
            .map_err(zerr)?
            .ok_or_else(|| anyhow::anyhow!("no pong within 10 s"))?;
        let rtt = monotonic_ns() - t0;
        anyhow::ensure!(
            back.payload().len() == std::mem::size_of::<ControllerCommand>(),
            "pong of {} bytes",
            back.payload().len()
        );
        if i >= WARMUP {
            let _ = h.record(rtt.max(1));
        }
    }
    // An empty ping ends the pong side.
    ping.put(Vec::<u8>::new()).wait().map_err(zerr)?;
    finish(child, "Zenoh pong", Duration::from_secs(10))?;
    Ok(percentiles(&h))
}

/// The pong side: a client that answers each ping with a command-sized payload, until an
/// empty ping.
pub fn pong(endpoint: &str) -> anyhow::Result<()> {
    let config = session_config(SessionRole::Client, None, &[], &[endpoint.to_string()])?;
    let session = zenoh::open(config).wait().map_err(zerr)?;
    let pong = session
        .declare_publisher(PONG)
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(zerr)?;
    let ping = session
        .declare_subscriber(PING)
        .with(FifoChannel::new(16))
        .wait()
        .map_err(zerr)?;
    let back = vec![0u8; std::mem::size_of::<ControllerCommand>()];
    loop {
        let Some(sample) = ping.recv_timeout(Duration::from_secs(60)).map_err(zerr)? else {
            anyhow::bail!("no ping for 60 s");
        };
        if sample.payload().is_empty() {
            return Ok(());
        }
        pong.put(back.clone()).wait().map_err(zerr)?;
    }
}
