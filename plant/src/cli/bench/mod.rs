//! `crane-plant bench`: step cost, closed-loop latency against its baselines, real-time pacing.
//! Latency lives in `latency.rs` (its modes in a list there), the cache-line floor in
//! `cache_line.rs`, the real-time run in `realtime.rs`; this file has the step cost and what
//! they share (spawning, reaping, the plant with a controller).

mod cache_line;
mod latency;
mod pingpong;
mod realtime;
#[cfg(feature = "zenoh")]
mod zenoh;

use crane_plant::model::{Plant, PlantParams};
use crane_plant::offline::{simulate, GridSource, OfflineOptions};
use serde_json::{json, Value};
use std::path::PathBuf;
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
    /// Lockstep round trip with echo-controller (spin and event), bare iceoryx2, UDP and the
    /// cache-line floor, interleaved over repeats.
    Latency(latency::LatencyArgs),
    /// The real-time server at its default step with echo-controller.
    Realtime(realtime::RealtimeArgs),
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
        What::Latency(args) => {
            out.insert("latency".into(), latency::bench(&args)?);
        }
        What::Realtime(args) => {
            out.insert("realtime".into(), realtime::bench(&args)?);
        }
        What::All { count, duration } => {
            out.insert("step".into(), bench_step(2_000_000)?);
            out.insert(
                "latency".into(),
                latency::bench(&latency::LatencyArgs::with_count(count))?,
            );
            out.insert(
                "realtime".into(),
                realtime::bench(&realtime::RealtimeArgs::with_duration(duration))?,
            );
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
    let load = loadavg();
    println!("machine: {cpu}, {cores} cores; load average now {load}");
    json!({ "cpu": cpu, "cores": cores, "loadavg_at_end": load })
}

/// The 1, 5 and 15 minute load averages (how busy the shared machine was).
pub(crate) fn loadavg() -> Value {
    let t = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let v: Vec<f64> = t
        .split_whitespace()
        .take(3)
        .filter_map(|x| x.parse().ok())
        .collect();
    json!(v)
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

pub(crate) fn bin_path(name: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let p = exe.with_file_name(name);
    anyhow::ensure!(
        p.exists(),
        "{} not found (build the workspace: cargo build --release --workspace)",
        p.display()
    );
    Ok(p)
}

pub(crate) struct Reaped(pub(crate) Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

pub(crate) fn spawn(cmd: &mut Command) -> anyhow::Result<Reaped> {
    Ok(Reaped(
        cmd.stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()?,
    ))
}

pub(crate) fn finish(mut c: Reaped, what: &str, timeout: Duration) -> anyhow::Result<()> {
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

pub(crate) fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("crane-bench-{}-{name}", std::process::id()))
}

pub(crate) fn instance(tag: &str) -> String {
    format!("bench{}-{tag}", std::process::id())
}

/// The controller of a served run: echo-controller, or a user's command line in which
/// `{instance}` is replaced by the instance name (`--instance NAME` is appended when it has
/// none).
pub(crate) enum ControllerCmd<'a> {
    /// `echo-controller` with these extra arguments.
    Echo(&'a [&'a str]),
    /// A user's command line.
    User(&'a [String]),
}

impl ControllerCmd<'_> {
    fn command(&self, inst: &str) -> anyhow::Result<Command> {
        match self {
            Self::Echo(extra) => {
                let mut c = Command::new(bin_path("echo-controller")?);
                c.args(["--instance", inst]).args(*extra);
                Ok(c)
            }
            Self::User(argv) => {
                let (program, rest) = argv
                    .split_first()
                    .ok_or_else(|| anyhow::anyhow!("--controller needs a command"))?;
                let mut c = Command::new(program);
                let mut named = false;
                for a in rest {
                    named |= a.contains("{instance}");
                    c.arg(a.replace("{instance}", inst));
                }
                if !named {
                    c.args(["--instance", inst]);
                }
                Ok(c)
            }
        }
    }
}

/// Serve with a controller; returns the plant's JSON report.
pub(crate) fn serve_with(
    tag: &str,
    serve_args: &[&str],
    controller: &ControllerCmd<'_>,
) -> anyhow::Result<Value> {
    let inst = instance(tag);
    let report = temp(&format!("{tag}.json"));
    let controller_log = temp(&format!("{tag}.controller.log"));
    let plant = spawn(
        Command::new(std::env::current_exe()?)
            .args(["serve", "--instance", &inst])
            .args(serve_args)
            .arg("--report-json")
            .arg(&report),
    )?;
    let mut cmd = controller.command(&inst)?;
    let log = std::fs::File::create(&controller_log)?;
    let ctrl = Reaped(
        cmd.stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .map_err(|e| anyhow::anyhow!("cannot start the controller {cmd:?}: {e}"))?,
    );
    let served = finish(plant, "plant", Duration::from_secs(600));
    let _ = finish(ctrl, "controller", Duration::from_secs(10));
    let _ = crane_controller_sdk::wire::remove_instance_files(&inst);
    let log = std::fs::read_to_string(&controller_log).unwrap_or_default();
    let _ = std::fs::remove_file(&controller_log);
    if let Err(e) = served {
        let tail: Vec<&str> = log.lines().rev().take(10).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        anyhow::bail!("{e}; the controller's last messages:\n{}", tail.join("\n"));
    }
    let text = std::fs::read_to_string(&report)?;
    let _ = std::fs::remove_file(&report);
    Ok(serde_json::from_str(&text)?)
}

/// Percentiles of a histogram, with the keys of the plant's report [ns].
pub(crate) fn percentiles(h: &hdrhistogram::Histogram<u64>) -> Value {
    json!({
        "p50_ns": h.value_at_quantile(0.5),
        "p90_ns": h.value_at_quantile(0.9),
        "p99_ns": h.value_at_quantile(0.99),
        "p999_ns": h.value_at_quantile(0.999),
        "max_ns": h.max(),
        "count": h.len(),
    })
}
