//! `crane-plant monitor`: a live terminal view of a running plant, as a read-only observer
//! (it never sends commands and never slows the plant: its state buffer overwrites itself).

use crane_controller_sdk::prelude::*;
use crane_controller_sdk::wire::plant_to_controller::{fault, plant_flags, status};
use crane_controller_sdk::wire::DriveState;
use crane_plant::report::fmt_fixed;
use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// Arguments of `monitor`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Instance to watch.
    #[arg(long, default_value = crane_controller_sdk::wire::DEFAULT_INSTANCE)]
    instance: String,
    #[command(flatten)]
    root: super::root::RootArgs,
    /// Refresh interval [ms].
    #[arg(long, default_value_t = 250)]
    interval_ms: u64,
    /// Stop after this many refreshes (default: until Ctrl-C or the plant stops).
    #[arg(long)]
    updates: Option<u64>,
    /// How long to wait for the plant at start [ms].
    #[arg(long, default_value_t = 5000)]
    connect_timeout_ms: u64,
}

fn status_name(d: &DriveState) -> &'static str {
    match (d.status, d.fault) {
        (status::RUNNING, _) => "running",
        (status::OFF, _) => "off (brake)",
        (_, fault::OVERCURRENT) => "TRIPPED: over-current",
        (_, fault::COMMAND_TIMEOUT) => "TRIPPED: command timeout",
        (_, fault::LIMIT_SWITCH) => "TRIPPED: travel limit switch",
        (_, fault::OVERVOLTAGE) => "TRIPPED: DC-link over-voltage",
        (_, fault::UNDERVOLTAGE) => "TRIPPED: DC-link under-voltage",
        _ => "TRIPPED",
    }
}

fn drive_line(name: &str, d: &DriveState) -> String {
    format!(
        "{name:<11} {:>8} rad/s {:>7} A {:>8} N·m {:>9} W  {}",
        fmt_fixed(d.rotor_speed_rad_s, 2),
        fmt_fixed(d.i_alpha_a.hypot(d.i_beta_a), 2),
        fmt_fixed(d.torque_nm, 2),
        fmt_fixed(d.power_w, 0),
        status_name(d)
    )
}

/// The view of one state, as lines.
fn view(instance: &str, s: &PlantState, rate: f64) -> String {
    let c = &s.crane;
    let t = &s.timing;
    let mode = if s.clock_mode == crane_controller_sdk::wire::clock_mode::REALTIME {
        "realtime"
    } else {
        "lockstep"
    };
    format!(
        "crane-plant {instance:?} ({mode})  t = {:.3} s  period {}  ({rate:.2}x real time)\n\
         drive        speed         current   torque      power      status\n\
         {}\n{}\n\
         trolley z {:.3} m  v {:.3} m/s | jib φ {:.4} rad  ω {:.4} rad/s\n\
         sway along {:+.4} rad  perpendicular {:+.4} rad  total {:.4} rad | rope {:.0} N  tower {:.0} N·m\n\
         commands: {} on time, {} late, {} stale, {} missing, {} rejected, {} clamped | {} timeouts, {} overruns ({} OS / {} plant / {} controller), wake-up max {:.1} µs\n",
        s.sim_time_s,
        s.period_index,
        drive_line("slewing", &s.slewing),
        drive_line("derricking", &s.derricking),
        c.z_m,
        c.z_rate_m_s,
        c.phi_rad,
        c.phi_rate_rad_s,
        c.sway_along_rad,
        c.sway_perpendicular_rad,
        c.sway_total_rad,
        c.rope_force_n,
        c.tower_torque_nm,
        t.commands_on_time,
        t.late_commands,
        t.stale_commands,
        t.missing_commands,
        t.rejected_commands,
        t.clamped_commands,
        t.command_timeouts,
        t.deadline_overruns,
        t.overruns_woken_late,
        t.overruns_work_too_long,
        t.overruns_waited_for_command,
        t.max_wakeup_latency_ns as f64 / 1000.0
    )
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let opts = ConnectOptions {
        role: Role::Observer,
        connect_timeout: Duration::from_millis(a.connect_timeout_ms),
        root_path: a.root.root_path.clone(),
    };
    let conn = PlantConnection::connect(&a.instance, &opts)?;
    let stop = crane_controller_sdk::controller::ctrl_c_flag();
    let tty = std::io::stdout().is_terminal();
    let interval = Duration::from_millis(a.interval_ms.max(10));
    let mut shown = 0u64;
    let mut last: Option<(Instant, f64)> = None;
    let mut out = std::io::stdout().lock();
    while !stop.load(std::sync::atomic::Ordering::SeqCst) {
        std::thread::sleep(interval);
        let Some(s) = conn.try_receive()? else {
            continue;
        };
        let now = Instant::now();
        let rate = last.map_or(0.0, |(t, sim)| {
            (s.sim_time_s - sim) / (now - t).as_secs_f64()
        });
        last = Some((now, s.sim_time_s));
        let text = view(&a.instance, &s, rate);
        if tty {
            write!(out, "\x1b[H\x1b[2J{text}")?;
        } else {
            writeln!(out, "{text}")?;
        }
        out.flush()?;
        shown += 1;
        if s.plant_flags & plant_flags::FINAL != 0 {
            writeln!(out, "the plant ended its run")?;
            break;
        }
        if a.updates.is_some_and(|n| shown >= n) {
            break;
        }
    }
    Ok(())
}
