//! `bench latency`: round trips of the plant with a controller against their baselines, every
//! mode measured once per repeat, interleaved (cache line, raw iceoryx2, plant, ..., then the
//! next repeat), so that a slow phase of a shared machine hits all modes alike. The figures are
//! the medians over the repeats, with their ranges; the JSON keeps every repeat.
//!
//! A mode is one entry of [`modes`]: a name and a function measuring it once.

use super::{cache_line, instance, percentiles, pingpong, serve_with, spawn, ControllerCmd};
use crane_plant::model::PlantParams;
use serde_json::{json, Map, Value};
use std::process::Command;
use std::time::Duration;

/// Round trips before measuring, in every mode (connection set-up, cold caches).
pub(super) const WARMUP: u64 = 1000;

/// Arguments of `bench latency`.
#[derive(Debug, Clone, clap::Args)]
pub struct LatencyArgs {
    /// Round trips per mode and repeat (after a warm-up of 1000).
    #[arg(long, default_value_t = 100_000)]
    count: u64,
    /// Repeats: each mode is measured this many times, interleaved.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..=1000))]
    repeat: u64,
    /// Only these modes (comma-separated names; default: all).
    #[arg(long, value_delimiter = ',')]
    modes: Vec<String>,
    /// Also measure the round trip with this controller (mode `controller`): the command line
    /// of any executable, `{instance}` replaced by the instance name (`--instance NAME` is
    /// appended when no argument has it). Must be last: everything after it is the command.
    #[arg(long, num_args = 1.., allow_hyphen_values = true, value_name = "CMD")]
    controller: Vec<String>,
}

impl LatencyArgs {
    /// The defaults with `count` round trips.
    pub fn with_count(count: u64) -> Self {
        Self {
            count,
            repeat: 5,
            modes: Vec::new(),
            controller: Vec::new(),
        }
    }
}

/// What a mode needs to measure once.
pub struct Run<'a> {
    /// Round trips to measure (after [`WARMUP`]).
    pub count: u64,
    /// Unique tag of this measurement (instance names, temporary files).
    pub tag: String,
    /// The user's controller command line (mode `controller`).
    pub controller: &'a [String],
}

/// One mode of the benchmark.
pub struct Mode {
    /// Its name: the JSON key under `latency`.
    pub name: &'static str,
    /// What it measures (printed).
    pub what: &'static str,
    /// Measure once: percentiles with the keys of [`percentiles`], plus anything else.
    pub measure: fn(&Run<'_>) -> anyhow::Result<Value>,
    /// Measured without `--modes` (otherwise only when named there).
    pub default: bool,
}

/// Every mode, in the order of a repeat (raw iceoryx2 right before the plant).
pub fn modes(with_controller: bool) -> Vec<Mode> {
    let mut m = vec![
        Mode {
            name: "cache_line",
            what: "two threads pinned to two cores ping-ponging one cache line (the floor)",
            measure: |r| cache_line::measure(r.count, WARMUP),
            default: true,
        },
        Mode {
            name: "iceoryx2_raw",
            what: "bare iceoryx2 publish-subscribe ping-pong, busy-poll",
            measure: iceoryx2_raw,
            default: true,
        },
        Mode {
            name: "plant_spin",
            what: "plant (lockstep) and echo-controller, both busy-poll",
            measure: |r| plant(r, "spin", &[], &ControllerCmd::Echo(&[])),
            default: true,
        },
        Mode {
            name: "plant_spin_hk_in_wait",
            what: "plant_spin with housekeeping inside the round trips it falls due in (before 2026-12-16)",
            measure: |r| {
                let old = ["--housekeeping-in-wait-after-us", "0"];
                plant(r, "spin", &old, &ControllerCmd::Echo(&[]))
            },
            default: false,
        },
        Mode {
            name: "plant_event",
            what: "plant (lockstep) and echo-controller, both sleep on iceoryx2 events",
            measure: |r| plant(r, "event", &[], &ControllerCmd::Echo(&[])),
            default: true,
        },
        Mode {
            name: "udp",
            what: "UDP over loopback, blocking receives",
            measure: |r| udp(r, true),
            default: true,
        },
        Mode {
            name: "udp_spin",
            what: "UDP over loopback, non-blocking busy-poll",
            measure: |r| udp(r, false),
            default: true,
        },
    ];
    #[cfg(feature = "zenoh")]
    m.extend([
        Mode {
            name: "zenoh",
            what: "plant (lockstep, sleeping on iceoryx2 events), bridge and echo-controller --remote over loopback TCP",
            measure: |r| super::zenoh::through_bridge(r.count, "event", &[]),
            default: true,
        },
        Mode {
            name: "zenoh_poll_margin",
            what: "zenoh with the plant polling from 20 µs before the expected answer (serve --poll-margin-us 20)",
            measure: |r| super::zenoh::through_bridge(r.count, "event", &["--poll-margin-us", "20"]),
            default: true,
        },
        Mode {
            name: "zenoh_plant_spin",
            what: "zenoh with the plant busy-polling (on 2 cores it starves the bridge's Zenoh threads: ms tail)",
            measure: |r| super::zenoh::through_bridge(r.count, "spin", &[]),
            default: false,
        },
        Mode {
            name: "zenoh_raw",
            what: "bare Zenoh ping-pong, same payloads and QoS as the bridge",
            measure: |r| super::zenoh::raw_ping(r.count),
            default: true,
        },
    ]);
    if with_controller {
        m.push(Mode {
            name: "controller",
            what: "plant (lockstep, spin) and the --controller command",
            measure: |r| plant(r, "spin", &[], &ControllerCmd::User(r.controller)),
            default: true,
        });
    }
    m
}

/// Ratios reported: (numerator mode, denominator mode).
const RATIOS: &[(&str, &str)] = &[
    ("plant_spin", "iceoryx2_raw"),
    ("plant_spin_hk_in_wait", "iceoryx2_raw"),
    ("iceoryx2_raw", "cache_line"),
    ("plant_spin", "cache_line"),
    ("udp", "plant_spin"),
    ("udp_spin", "plant_spin"),
    ("controller", "plant_spin"),
    ("zenoh", "zenoh_raw"),
    ("zenoh_poll_margin", "zenoh_raw"),
    ("zenoh_plant_spin", "zenoh_raw"),
    ("zenoh", "plant_spin"),
];

/// Goals on plant_spin / iceoryx2_raw, judged on the medians over repeats: (percentile key,
/// largest ratio).
const GOALS: &[(&str, f64)] = &[("p50_ns", 1.1), ("p99_ns", 1.3), ("p999_ns", 2.0)];

const KEYS: &[&str] = &["p50_ns", "p90_ns", "p99_ns", "p999_ns", "max_ns"];

fn plant(
    r: &Run<'_>,
    wait: &str,
    extra: &[&str],
    controller: &ControllerCmd<'_>,
) -> anyhow::Result<Value> {
    let params = PlantParams::default();
    let duration = format!(
        "{}",
        (r.count + WARMUP) as f64 * params.simulation.control_period_s
    );
    let mut args = vec![
        "--clock",
        "lockstep",
        "--wait",
        wait,
        "--duration",
        &duration,
    ];
    args.extend(extra);
    let rep = serve_with(&r.tag, &args, controller)?;
    let mut v = rep["round_trip_ns"].clone();
    v["phases"] = rep["round_trip_phases"].clone();
    v["plant_cpu_s"] = rep["cpu_s"].clone();
    v["plant_wall_s"] = rep["wall_s"].clone();
    v["plant_preemptions"] = rep["preemptions"].clone();
    Ok(v)
}

fn iceoryx2_raw(r: &Run<'_>) -> anyhow::Result<Value> {
    let inst = instance(&r.tag);
    let pong = spawn(Command::new(std::env::current_exe()?).args([
        "bench",
        "pong-iceoryx2",
        "--instance",
        &inst,
        "--total",
        &(r.count + WARMUP).to_string(),
    ]))?;
    let measured = pingpong::iceoryx2_ping(&inst, r.count, WARMUP);
    let _ = super::finish(pong, "iceoryx2 pong", Duration::from_secs(10));
    let _ = crane_controller_sdk::wire::remove_instance_files(&inst);
    let h = measured?;
    let mut v = percentiles(&h.total);
    v["phases"] = json!({
        "to_controller_send_ns": percentiles(&h.to_send),
        "from_controller_send_ns": percentiles(&h.from_send),
    });
    Ok(v)
}

/// UDP over loopback: blocking receives (how socket co-simulations usually wait) or
/// busy-polled non-blocking receives (the waiting strategy of plant_spin).
fn udp(r: &Run<'_>, blocking: bool) -> anyhow::Result<Value> {
    let port = std::net::UdpSocket::bind("127.0.0.1:0")?
        .local_addr()?
        .port();
    let socket = std::net::UdpSocket::bind("127.0.0.1:0")?;
    let mut cmd = Command::new(std::env::current_exe()?);
    cmd.args(["bench", "pong-udp", "--port", &port.to_string(), "--total"])
        .arg((r.count + WARMUP).to_string());
    if blocking {
        cmd.arg("--blocking");
    }
    let pong = spawn(&mut cmd)?;
    std::thread::sleep(Duration::from_millis(100));
    let peer = format!("127.0.0.1:{port}");
    let h = pingpong::udp_ping(&socket, &peer, r.count, WARMUP, blocking);
    let _ = super::finish(pong, "UDP pong", Duration::from_secs(10));
    Ok(percentiles(&h?))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Median, range and every value of a series.
fn spread(mut each: Vec<f64>) -> Value {
    let min = each.iter().copied().fold(f64::INFINITY, f64::min);
    let max = each.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let all = each.clone();
    json!({ "median": median(&mut each), "min": min, "max": max, "each": all })
}

/// Run the benchmark; returns the `latency` JSON object.
pub fn bench(a: &LatencyArgs) -> anyhow::Result<Value> {
    let mut all = modes(!a.controller.is_empty());
    for m in &a.modes {
        anyhow::ensure!(
            m != "controller" || !a.controller.is_empty(),
            "--modes controller needs --controller CMD..."
        );
        anyhow::ensure!(
            all.iter().any(|x| x.name == m),
            "--modes: unknown mode {m:?}; the modes are {}",
            all.iter().map(|x| x.name).collect::<Vec<_>>().join(", ")
        );
    }
    if a.modes.is_empty() {
        all.retain(|m| m.default);
    } else {
        // --controller always measures its own mode.
        all.retain(|m| m.name == "controller" || a.modes.iter().any(|x| x == m.name));
    }
    println!(
        "latency: round trip, {} samples per mode and repeat (after {WARMUP} warm-up), {} repeats interleaved; state {} B out, command {} B back",
        a.count,
        a.repeat,
        std::mem::size_of::<crane_controller_sdk::wire::PlantState>(),
        std::mem::size_of::<crane_controller_sdk::wire::ControllerCommand>()
    );
    for m in &all {
        println!("  {:<14} {}", m.name, m.what);
    }
    let mut repeats = Vec::new();
    for k in 0..a.repeat {
        let mut one = Map::new();
        for (i, m) in all.iter().enumerate() {
            let run = Run {
                count: a.count,
                // Short: instance names end up in unix socket paths (107 bytes at most).
                tag: format!("m{i}r{k}"),
                controller: &a.controller,
            };
            let v = (m.measure)(&run).map_err(|e| e.context(format!("mode {}", m.name)))?;
            one.insert(m.name.into(), v);
        }
        one.insert("loadavg".into(), super::loadavg());
        println!(
            "  repeat {}/{}: {}",
            k + 1,
            a.repeat,
            all.iter()
                .map(|m| format!(
                    "{} {:.2}/{:.2}/{:.2}",
                    m.name,
                    us(&one[m.name], "p50_ns"),
                    us(&one[m.name], "p99_ns"),
                    us(&one[m.name], "p999_ns")
                ))
                .collect::<Vec<_>>()
                .join(", ")
        );
        repeats.push(Value::Object(one));
    }
    let mut out = summarize(&all, &repeats);
    out.insert("count".into(), a.count.into());
    out.insert("repeat".into(), a.repeat.into());
    out.insert("repeats".into(), Value::Array(repeats));
    Ok(Value::Object(out))
}

fn us(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or(f64::NAN) / 1000.0
}

/// Per mode the median of each percentile over the repeats (with `range`), the ratios and the
/// goals; printed and returned.
fn summarize(all: &[Mode], repeats: &[Value]) -> Map<String, Value> {
    let mut out = Map::new();
    let series = |mode: &str, key: &str| -> Vec<f64> {
        repeats
            .iter()
            .map(|r| r[mode][key].as_f64().unwrap_or(f64::NAN))
            .collect()
    };
    println!(
        "{:<14} {:>16} {:>16} {:>16} {:>18} {:>10}",
        "median (range)", "p50 µs", "p90 µs", "p99 µs", "p99.9 µs", "max µs"
    );
    for m in all {
        let mut v = Map::new();
        let mut range = Map::new();
        let mut cells = Vec::new();
        for key in KEYS {
            let s = spread(series(m.name, key));
            let (med, lo, hi) = (s["median"].clone(), s["min"].clone(), s["max"].clone());
            let f = |x: &Value| x.as_f64().unwrap_or(f64::NAN) / 1000.0;
            cells.push(if *key == "max_ns" {
                format!("{:.1}", f(&med))
            } else {
                format!("{:.2} ({:.2}-{:.2})", f(&med), f(&lo), f(&hi))
            });
            v.insert((*key).into(), med);
            range.insert((*key).into(), json!([lo, hi]));
        }
        v.insert("count".into(), repeats[0][m.name]["count"].clone());
        v.insert("range".into(), Value::Object(range));
        println!(
            "{:<14} {:>16} {:>16} {:>16} {:>18} {:>10}",
            m.name, cells[0], cells[1], cells[2], cells[3], cells[4]
        );
        out.insert(m.name.into(), Value::Object(v));
    }
    let has = |n: &str| all.iter().any(|m| m.name == n);
    let mut ratios = Map::new();
    for (num, den) in RATIOS.iter().filter(|(n, d)| has(n) && has(d)) {
        let mut r = Map::new();
        let mut line = Vec::new();
        for key in ["p50_ns", "p99_ns", "p999_ns"] {
            let each: Vec<f64> = series(num, key)
                .iter()
                .zip(series(den, key))
                .map(|(a, b)| a / b)
                .collect();
            let s = spread(each);
            line.push(format!(
                "{:.2} ({:.2}-{:.2}) at {}",
                s["median"].as_f64().unwrap_or(f64::NAN),
                s["min"].as_f64().unwrap_or(f64::NAN),
                s["max"].as_f64().unwrap_or(f64::NAN),
                key.trim_end_matches("_ns")
            ));
            r.insert(key.trim_end_matches("_ns").into(), s);
        }
        println!("ratio {num} / {den}: {}", line.join(", "));
        ratios.insert(format!("{num}/{den}"), Value::Object(r));
    }
    if let Some(r) = ratios.get("plant_spin/iceoryx2_raw").cloned() {
        let mut goals = Map::new();
        for (key, limit) in GOALS {
            let k = key.trim_end_matches("_ns");
            let median = r[k]["median"].as_f64().unwrap_or(f64::NAN);
            let met = median <= *limit;
            println!(
                "goal plant_spin / iceoryx2_raw at {k} ≤ {limit}: median {median:.2} — {}",
                if met { "met" } else { "missed" }
            );
            goals.insert(
                k.into(),
                json!({ "limit": limit, "median": median, "met": met }),
            );
        }
        out.insert("goals".into(), Value::Object(goals));
    }
    out.insert("ratios".into(), Value::Object(ratios));
    out
}
