//! `bench realtime`: the real-time server with echo-controller; overruns by cause, wake-up
//! latency, and the CPU time plant and controller used (to compare the pure spin wait with a
//! hybrid one, `--spin-margin-us`).

use super::{serve_with, ControllerCmd};
use serde_json::{json, Value};

/// Arguments of `bench realtime`.
#[derive(Debug, Clone, clap::Args)]
pub struct RealtimeArgs {
    /// Wall-clock duration [s].
    #[arg(long, default_value_t = 60.0)]
    duration: f64,
    /// Run the plant with SCHED_FIFO at this priority (needs privileges).
    #[arg(long)]
    rt_priority: Option<i32>,
    /// The plant's `serve --spin-margin-us` [µs] (default: the server's, 1000 = always spin).
    #[arg(long)]
    spin_margin_us: Option<f64>,
    /// How plant and controller wait for each other's messages (`serve --wait`).
    #[arg(long, default_value = "spin")]
    wait: String,
}

impl RealtimeArgs {
    /// The defaults with `duration` seconds.
    pub fn with_duration(duration: f64) -> Self {
        Self {
            duration,
            rt_priority: None,
            spin_margin_us: None,
            wait: "spin".into(),
        }
    }
}

/// Run once; returns the `realtime` JSON object.
pub fn bench(a: &RealtimeArgs) -> anyhow::Result<Value> {
    let d = format!("{}", a.duration);
    let prio = a.rt_priority.map(|p| p.to_string());
    let margin = a.spin_margin_us.map(|m| m.to_string());
    let mut args = vec!["--clock", "realtime", "--duration", &d, "--wait", &a.wait];
    if let Some(p) = &prio {
        args.extend(["--rt-priority", p.as_str()]);
    }
    if let Some(m) = &margin {
        args.extend(["--spin-margin-us", m.as_str()]);
    }
    let children_before = crane_plant::rt::usage(true).cpu_s;
    let r = serve_with("realtime", &args, &ControllerCmd::Echo(&[]))?;
    let children_cpu_s = crane_plant::rt::usage(true).cpu_s - children_before;
    let c = &r["counters"];
    let steps = r["steps"].as_u64().unwrap_or(0);
    let periods = (steps / 2).max(1);
    let overruns = c["deadline_overruns"].as_u64().unwrap_or(0);
    let wall_s = r["wall_s"].as_f64().unwrap_or(f64::NAN);
    let plant_cpu_s = r["cpu_s"].as_f64().unwrap_or(f64::NAN);
    let v = json!({
        "steps": steps,
        "wall_s": wall_s,
        "achieved_step_rate_hz": steps as f64 / wall_s,
        "overruns": overruns,
        "overrun_fraction": overruns as f64 / periods as f64,
        "overruns_woken_late": c["overruns_woken_late"],
        "overruns_work_too_long": c["overruns_work_too_long"],
        "overruns_waited_for_command": c["overruns_waited_for_command"],
        "skipped_periods": c["skipped_periods"],
        "late_commands": c["late_commands"],
        "missing_commands": c["missing_commands"],
        "jitter_p50_ns": r["wakeup_latency_ns"]["p50_ns"],
        "jitter_p99_ns": r["wakeup_latency_ns"]["p99_ns"],
        "jitter_p999_ns": r["wakeup_latency_ns"]["p999_ns"],
        "jitter_max_ns": r["wakeup_latency_ns"]["max_ns"],
        "plant_cpu_s": plant_cpu_s,
        "plant_cpu_fraction": plant_cpu_s / wall_s,
        "plant_preemptions": r["preemptions"],
        "plant_and_controller_cpu_s": children_cpu_s,
        "rt_priority": a.rt_priority,
        "spin_margin_us": a.spin_margin_us,
        "wait": a.wait,
    });
    println!(
        "realtime: {} periods, {overruns} overruns ({:.3} %: {} woken late, {} work too long, {} waited for the command), {} skipped; wake-up p50 {} ns p99 {} ns p99.9 {} ns; plant CPU {:.1} s of {:.1} s wall ({:.0} %, preempted {} times), plant + controller {:.1} s",
        periods,
        100.0 * overruns as f64 / periods as f64,
        c["overruns_woken_late"],
        c["overruns_work_too_long"],
        c["overruns_waited_for_command"],
        c["skipped_periods"],
        r["wakeup_latency_ns"]["p50_ns"],
        r["wakeup_latency_ns"]["p99_ns"],
        r["wakeup_latency_ns"]["p999_ns"],
        plant_cpu_s,
        wall_s,
        100.0 * plant_cpu_s / wall_s,
        r["preemptions"],
        children_cpu_s,
    );
    Ok(v)
}
