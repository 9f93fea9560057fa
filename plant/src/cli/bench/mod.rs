//! `crane-plant bench`: step cost, closed-loop latency against its baselines, real-time pacing.

mod pingpong;
#[cfg(feature = "zenoh")]
mod zenoh;

use crane_plant::model::{Plant, PlantParams};
use crane_plant::offline::{simulate, GridSource, OfflineOptions};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Arguments of `bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
    /// Write the figures as JSON here.
    #[arg(long, global = true)]
    json: Option<PathBuf>,
}

#[derive(Debug, clap::Subcommand)]
enum What {
    /// Nanoseconds per plant step, and the real-time factor of the offline paper scenario.
    Step {
        /// Plant steps to time.
        #[arg(long, default_value_t = 2_000_000)]
        steps: u64,
    },
    /// Lockstep round trip with echo-controller (spin and event), bare iceoryx2 and UDP.
    Latency {
        /// Round trips per mode (after a warm-up of 1000).
        #[arg(long, default_value_t = 100_000)]
        count: u64,
    },
    /// The real-time server at its default step with echo-controller.
    Realtime {
        /// Wall-clock duration [s].
        #[arg(long, default_value_t = 60.0)]
        duration: f64,
        /// Run the plant with SCHED_FIFO at this priority (needs privileges).
        #[arg(long)]
        rt_priority: Option<i32>,
    },
    /// All three.
    All {
        /// Round trips per latency mode.
        #[arg(long, default_value_t = 100_000)]
        count: u64,
        /// Real-time run [s].
        #[arg(long, default_value_t = 60.0)]
        duration: f64,
    },
    /// (internal) the pong side of the iceoryx2 baseline.
    #[command(hide = true)]
    PongIceoryx2 {
        #[arg(long)]
        instance: String,
        #[arg(long)]
        total: u64,
    },
    /// (internal) the pong side of the Zenoh baseline (feature `zenoh`).
    #[command(hide = true)]
    PongZenoh {
        #[arg(long)]
        endpoint: String,
    },
    /// (internal) the pong side of the UDP baseline.
    #[command(hide = true)]
    PongUdp {
        #[arg(long)]
        port: u16,
        #[arg(long)]
        total: u64,
        #[arg(long)]
        blocking: bool,
    },
}

const WARMUP: u64 = 1000;

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut out = serde_json::Map::new();
    match a.what {
        What::PongIceoryx2 { instance, total } => return pingpong::iceoryx2_pong(&instance, total),
        What::PongUdp {
            port,
            total,
            blocking,
        } => {
            let socket = std::net::UdpSocket::bind(("127.0.0.1", port))?;
            return pingpong::udp_pong(&socket, total, blocking);
        }
        #[cfg(feature = "zenoh")]
        What::PongZenoh { endpoint } => return zenoh::pong(&endpoint),
        #[cfg(not(feature = "zenoh"))]
        What::PongZenoh { endpoint } => {
            anyhow::bail!(
                "pong-zenoh {endpoint}: this crane-plant was built without the zenoh feature"
            )
        }
        What::Step { steps } => {
            out.insert("step".into(), bench_step(steps)?);
        }
        What::Latency { count } => {
            out.insert("latency".into(), bench_latency(count)?);
        }
        What::Realtime {
            duration,
            rt_priority,
        } => {
            out.insert("realtime".into(), bench_realtime(duration, rt_priority)?);
        }
        What::All { count, duration } => {
            out.insert("step".into(), bench_step(2_000_000)?);
            out.insert("latency".into(), bench_latency(count)?);
            out.insert("realtime".into(), bench_realtime(duration, None)?);
        }
    }
    out.insert("machine".into(), machine());
    if let Some(p) = &a.json {
        std::fs::write(p, serde_json::to_string_pretty(&Value::Object(out))? + "\n")?;
        println!("figures: {}", p.display());
    }
    Ok(())
}

fn machine() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(0);
    println!("machine: {cpu}, {cores} cores");
    json!({ "cpu": cpu, "cores": cores })
}

fn bench_step(steps: u64) -> anyhow::Result<Value> {
    let params = PlantParams::default();
    let mut plant = Plant::new(&params)?;
    let grid = GridSource::new(&params.grid);
    let advance = |plant: &mut Plant, n: u64| {
        for _ in 0..n {
            if plant.at_control_boundary() {
                plant.apply_commands(grid.commands(plant.time()));
            }
            plant.step();
        }
    };
    advance(&mut plant, 20_000); // into the start transient
    let t0 = Instant::now();
    advance(&mut plant, steps);
    let ns_per_step = t0.elapsed().as_nanos() as f64 / steps as f64;
    let opts = OfflineOptions {
        duration_s: 20.0,
        trace: None,
        trace_every: 1,
    };
    let r = simulate(&params, &opts, |_| {})?.report;
    let realtime_factor = r.duration_s / r.wall_s;
    println!("step: {ns_per_step:.0} ns per plant step (both motors, with commands); paper scenario 20 s in {:.3} s = {realtime_factor:.0}x real time", r.wall_s);
    let closed_loop = bench_closed_loop(&params)?;
    Ok(json!({
        "ns_per_step": ns_per_step,
        "realtime_factor": realtime_factor,
        "steps": steps,
        "closed_loop_vf": closed_loop,
    }))
}

/// The in-process closed loop with the example V/f controller (`vf-controller`'s defaults):
/// control periods per second through the whole per-period core (sensors, rules, watchdog,
/// Table 1), no IPC.
fn bench_closed_loop(params: &PlantParams) -> anyhow::Result<Value> {
    use crane_examples::vf::{VfController, VfSettings};
    let drive = |ramp_time_s| VfSettings {
        target_speed_rad_s: 95.0,
        ramp_time_s,
        ..VfSettings::default()
    };
    let mut vf = VfController::new(drive(8.0), drive(3.0));
    let opts = crane_plant::ClosedLoopOptions::new(5.0);
    let run = crane_plant::closed_loop(&mut vf, params, &opts)?;
    let wall = run.finished.report.wall_s;
    let periods_per_s = run.periods as f64 / wall;
    println!(
        "closed loop in-process (V/f controller): {} periods in {wall:.3} s = {periods_per_s:.0} periods/s ({:.0} ns per period, {:.0}x real time)",
        run.periods,
        1e9 / periods_per_s,
        run.finished.report.duration_s / wall
    );
    Ok(json!({
        "periods": run.periods,
        "wall_s": wall,
        "periods_per_s": periods_per_s,
        "ns_per_period": 1e9 / periods_per_s,
    }))
}

fn bin_path(name: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let p = exe.with_file_name(name);
    anyhow::ensure!(
        p.exists(),
        "{} not found (build the workspace: cargo build --release --workspace)",
        p.display()
    );
    Ok(p)
}

struct Reaped(Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(cmd: &mut Command) -> anyhow::Result<Reaped> {
    Ok(Reaped(
        cmd.stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()?,
    ))
}

fn finish(mut c: Reaped, what: &str, timeout: Duration) -> anyhow::Result<()> {
    let start = Instant::now();
    loop {
        if let Some(status) = c.0.try_wait()? {
            anyhow::ensure!(status.success(), "{what} failed: {status}");
            return Ok(());
        }
        anyhow::ensure!(
            start.elapsed() < timeout,
            "{what} did not finish within {timeout:?}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("crane-bench-{}-{name}", std::process::id()))
}

fn instance(tag: &str) -> String {
    format!("bench{}-{tag}", std::process::id())
}

/// Serve with echo-controller; returns the plant's JSON report.
fn serve_with_echo(tag: &str, serve_args: &[&str]) -> anyhow::Result<Value> {
    let inst = instance(tag);
    let report = temp(&format!("{tag}.json"));
    let plant = spawn(
        Command::new(std::env::current_exe()?)
            .args(["serve", "--instance", &inst])
            .args(serve_args)
            .arg("--report-json")
            .arg(&report),
    )?;
    let echo = spawn(Command::new(bin_path("echo-controller")?).args(["--instance", &inst]))?;
    finish(plant, "plant", Duration::from_secs(600))?;
    let _ = finish(echo, "echo-controller", Duration::from_secs(10));
    let _ = crane_controller_sdk::wire::remove_instance_files(&inst);
    let text = std::fs::read_to_string(&report)?;
    let _ = std::fs::remove_file(&report);
    Ok(serde_json::from_str(&text)?)
}

fn percentiles(h: &hdrhistogram::Histogram<u64>) -> Value {
    json!({
        "p50_ns": h.value_at_quantile(0.5),
        "p90_ns": h.value_at_quantile(0.9),
        "p99_ns": h.value_at_quantile(0.99),
        "p999_ns": h.value_at_quantile(0.999),
        "max_ns": h.max(),
        "count": h.len(),
    })
}

fn bench_latency(count: u64) -> anyhow::Result<Value> {
    let params = PlantParams::default();
    let periods = count + WARMUP;
    let duration = format!("{}", periods as f64 * params.simulation.control_period_s);
    let mut modes = serde_json::Map::new();
    for (mode, wait) in [("plant_spin", "spin"), ("plant_event", "event")] {
        let r = serve_with_echo(
            mode,
            &[
                "--clock",
                "lockstep",
                "--wait",
                wait,
                "--duration",
                &duration,
            ],
        )?;
        modes.insert(mode.into(), r["round_trip_ns"].clone());
    }
    // Bare iceoryx2 ping-pong between two processes.
    let inst = instance("raw");
    let pong = spawn(Command::new(std::env::current_exe()?).args([
        "bench",
        "pong-iceoryx2",
        "--instance",
        &inst,
        "--total",
        &(count + WARMUP).to_string(),
    ]))?;
    let h = pingpong::iceoryx2_ping(&inst, count, WARMUP)?;
    let _ = finish(pong, "iceoryx2 pong", Duration::from_secs(10));
    let _ = crane_controller_sdk::wire::remove_instance_files(&inst);
    modes.insert("iceoryx2_raw".into(), percentiles(&h));
    // UDP over loopback: blocking receives (how socket co-simulations usually wait) and
    // busy-polled non-blocking receives (the same waiting strategy as plant_spin).
    for (mode, blocking) in [("udp", true), ("udp_spin", false)] {
        let port = std::net::UdpSocket::bind("127.0.0.1:0")?
            .local_addr()?
            .port();
        let socket = std::net::UdpSocket::bind("127.0.0.1:0")?;
        let mut cmd = Command::new(std::env::current_exe()?);
        cmd.args(["bench", "pong-udp", "--port", &port.to_string(), "--total"])
            .arg((count + WARMUP).to_string());
        if blocking {
            cmd.arg("--blocking");
        }
        let pong = spawn(&mut cmd)?;
        std::thread::sleep(Duration::from_millis(100));
        let peer = format!("127.0.0.1:{port}");
        let h = pingpong::udp_ping(&socket, &peer, count, WARMUP, blocking)?;
        let _ = finish(pong, "UDP pong", Duration::from_secs(10));
        modes.insert(mode.into(), percentiles(&h));
    }
    // Remote controllers over Zenoh: `zenoh` (through the bridge) and `zenoh_raw`.
    #[cfg(feature = "zenoh")]
    if let Value::Object(m) = zenoh::latency(count)? {
        modes.extend(m);
    }

    println!("latency: round trip, {count} samples each (after {WARMUP} warm-up), state {} B out, command {} B back", std::mem::size_of::<crane_controller_sdk::wire::PlantState>(), std::mem::size_of::<crane_controller_sdk::wire::ControllerCommand>());
    println!(
        "{:<14} {:>9} {:>9} {:>9} {:>9} {:>10}",
        "mode", "p50 µs", "p90 µs", "p99 µs", "p99.9 µs", "max µs"
    );
    for (mode, v) in &modes {
        let us = |k: &str| v[k].as_f64().unwrap_or(f64::NAN) / 1000.0;
        println!(
            "{mode:<14} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>10.1}",
            us("p50_ns"),
            us("p90_ns"),
            us("p99_ns"),
            us("p999_ns"),
            us("max_ns")
        );
    }
    let q = |m: &str, k: &str| modes[m][k].as_f64().unwrap_or(f64::NAN);
    println!(
        "ratios: plant_spin / iceoryx2_raw = {:.2} at p50, {:.2} at p99; udp / plant_spin = {:.1} at p50",
        q("plant_spin", "p50_ns") / q("iceoryx2_raw", "p50_ns"),
        q("plant_spin", "p99_ns") / q("iceoryx2_raw", "p99_ns"),
        q("udp", "p50_ns") / q("plant_spin", "p50_ns")
    );
    Ok(Value::Object(modes))
}

fn bench_realtime(duration: f64, rt_priority: Option<i32>) -> anyhow::Result<Value> {
    let d = format!("{duration}");
    let prio = rt_priority.map(|p| p.to_string());
    let mut args = vec!["--clock", "realtime", "--duration", &d];
    if let Some(p) = &prio {
        args.extend(["--rt-priority", p.as_str()]);
    }
    let r = serve_with_echo("realtime", &args)?;
    let c = &r["counters"];
    let steps = r["steps"].as_u64().unwrap_or(0);
    let periods = (steps / 2).max(1);
    let overruns = c["deadline_overruns"].as_u64().unwrap_or(0);
    let v = json!({
        "steps": steps,
        "wall_s": r["wall_s"],
        "achieved_step_rate_hz": steps as f64 / r["wall_s"].as_f64().unwrap_or(f64::NAN),
        "overruns": overruns,
        "overrun_fraction": overruns as f64 / periods as f64,
        "late_commands": c["late_commands"],
        "missing_commands": c["missing_commands"],
        "jitter_p50_ns": r["wakeup_latency_ns"]["p50_ns"],
        "jitter_p99_ns": r["wakeup_latency_ns"]["p99_ns"],
        "jitter_p999_ns": r["wakeup_latency_ns"]["p999_ns"],
        "jitter_max_ns": r["wakeup_latency_ns"]["max_ns"],
        "rt_priority": rt_priority,
    });
    println!("realtime: {v}");
    let _ = Path::new("");
    Ok(v)
}
