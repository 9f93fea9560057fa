//! `crane-plant serve`: the HIL server.

use crane_plant::server::{serve, ClockKind, MissedPeriods, ServeError, ServeOptions, WaitKind};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Arguments of `serve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Instance name: its own iceoryx2 prefix (crane_UID_NAME.) and directory below the root
    /// path (ROOT/NAME/).
    #[arg(long, default_value = crane_controller_sdk::wire::DEFAULT_INSTANCE)]
    instance: String,
    #[command(flatten)]
    root: super::root::RootArgs,
    /// lockstep: wait for each command (deterministic); realtime: wall-clock paced.
    #[arg(long, value_enum, default_value_t = ClockKind::Lockstep)]
    clock: ClockKind,
    /// How to wait for commands: busy-poll or sleep on the command event.
    #[arg(long, value_enum, default_value_t = WaitKind::Spin)]
    wait: WaitKind,
    /// Stop after this simulated time [s] (default: run until Ctrl-C / SIGTERM).
    #[arg(long)]
    duration: Option<f64>,
    /// TOML parameter file laid over the defaults (see `crane-plant params`). A slower
    /// controller gets a longer control period: `[simulation] control-period-s = 0.005`, with
    /// `encoder-speed-window-s` of `[slewing-drive]` and `[derricking-drive]` 1 to 63 whole
    /// control periods (e.g. 0.005 too).
    #[arg(long)]
    config: Option<PathBuf>,
    #[command(flatten)]
    inverter: super::inverter_arg::InverterArg,
    /// A drive trips when it had no valid command for this long [ms of simulated time; in
    /// realtime that is wall time]. In lockstep a dead controller is detected by liveness.
    #[arg(long, default_value_t = 100.0)]
    command_timeout_ms: f64,
    /// Lockstep: also trip the drives when a live controller takes longer than this wall time
    /// to answer one state [ms] (default: never; a slow controller never changes the run).
    #[arg(long)]
    stall_timeout_ms: Option<f64>,
    /// Realtime: after a stall of the plant, skip the whole periods it missed (counted) or
    /// catch them up back to back.
    #[arg(long, value_enum, default_value_t = MissedPeriods::Skip)]
    missed_periods: MissedPeriods,
    /// Realtime: part of the control period the plant waits for its command (0..0.95).
    #[arg(long, default_value_t = 0.5)]
    command_window: f64,
    #[command(flatten)]
    out: super::output::OutputArgs,
    /// Record the applied command stream here, for `crane-plant replay`.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Realtime: busy-wait only this long before each deadline and sleep (clock_nanosleep,
    /// absolute) until then [µs]. The default 1000 µs is longer than the default 100 µs
    /// control period, so the loop never sleeps and holds a core; a margin below the period
    /// is a hybrid wait that leaves the core to other work for most of each period (the
    /// margin must cover the machine's wake-up latency, docs/benchmarks.md).
    #[arg(long, default_value_t = 1000.0)]
    spin_margin_us: f64,
    /// Lockstep with `--wait event`: sleep on the command event only until this long before
    /// the answer is expected (the fastest of the last 32 round trips), then poll for it,
    /// yielding the core between looks, for at most 300 µs [µs]. An answer found by polling
    /// saves the wake-up by its notification (10-25 µs on a VM): for remote controllers
    /// behind `crane-plant bridge` (docs/scale-out.md). Default: sleep until notified.
    #[arg(long)]
    poll_margin_us: Option<f64>,
    /// Lockstep: housekeeping passes inside a wait for the command only after it lasted this
    /// long [µs] (benchmark before/after; 0 = inside every round trip it falls due in).
    #[arg(long, hide = true, default_value_t = crane_plant::server::HOUSEKEEPING_IN_WAIT_AFTER_NS / 1000)]
    housekeeping_in_wait_after_us: u64,
    /// Realtime: ask for SCHED_FIFO at this priority and lock memory (needs privileges).
    #[arg(long)]
    rt_priority: Option<i32>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut params = crane_plant::config::load(a.config.as_deref())?;
    a.inverter.apply(&mut params)?;
    anyhow::ensure!(
        a.command_timeout_ms.is_finite() && (1.0..=1e9).contains(&a.command_timeout_ms),
        "--command-timeout-ms {} is invalid: expected a time from 1 ms to 1e9 ms",
        a.command_timeout_ms
    );
    if let Some(ms) = a.stall_timeout_ms {
        anyhow::ensure!(
            a.clock == ClockKind::Lockstep,
            "--stall-timeout-ms applies to --clock lockstep only (realtime trips on \
             --command-timeout-ms)"
        );
        anyhow::ensure!(
            ms.is_finite() && (1.0..=1e9).contains(&ms),
            "--stall-timeout-ms {ms} is invalid: expected a time from 1 ms to 1e9 ms"
        );
    }
    anyhow::ensure!(
        (0.0..=0.95).contains(&a.command_window),
        "--command-window {} is invalid: expected a fraction in 0..0.95",
        a.command_window
    );
    anyhow::ensure!(
        a.spin_margin_us.is_finite() && (0.0..=1e6).contains(&a.spin_margin_us),
        "--spin-margin-us {} is invalid: expected a time from 0 to 1e6 µs",
        a.spin_margin_us
    );
    // Where the margin applies is the server's check (`ServeError::Options`).
    if let Some(m) = a.poll_margin_us {
        anyhow::ensure!(
            m.is_finite() && (0.0..=1e6).contains(&m),
            "--poll-margin-us {m} is invalid: expected a time from 0 to 1e6 µs"
        );
    }
    anyhow::ensure!(
        a.record.is_none() || a.clock == ClockKind::Lockstep,
        "--record needs --clock lockstep: the record is written on the period thread, which the \
         real-time loop must not block"
    );
    let mut opts = ServeOptions::new(&a.instance);
    opts.root_path = a.root.root_path.clone();
    opts.clock = a.clock;
    opts.wait = a.wait;
    opts.duration_s = a.duration;
    opts.command_timeout = Duration::from_secs_f64(a.command_timeout_ms / 1000.0);
    opts.stall_timeout = a
        .stall_timeout_ms
        .map(|ms| Duration::from_secs_f64(ms / 1000.0));
    opts.realtime.command_window = a.command_window;
    opts.realtime.missed = a.missed_periods;
    opts.realtime.spin_ns = (a.spin_margin_us * 1000.0).round() as u64;
    opts.housekeeping_in_wait_after_ns = a.housekeeping_in_wait_after_us.saturating_mul(1000);
    opts.poll_margin = a
        .poll_margin_us
        .map(|us| Duration::from_nanos((us * 1000.0).round() as u64));
    opts.trace = a.out.trace.clone();
    opts.record = a.record.clone();
    opts.trace_every = a.out.trace_every(params.simulation.dt_s)?;
    if a.clock == ClockKind::Realtime {
        let rt = crane_plant::rt::setup_realtime(a.rt_priority);
        eprintln!(
            "crane-plant: memory locked: {}, SCHED_FIFO: {:?}",
            rt.memory_locked, rt.fifo_priority
        );
    }
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))?;
    let instance = a.instance.clone();
    let served = serve(&params, &opts, stop, || {
        eprintln!(
            "crane-plant: serving instance {instance:?} ({:?}, wait {:?}); Ctrl-C stops",
            opts.clock, opts.wait
        );
    });
    let (report, stopped) = match served {
        Ok(r) => (r, None),
        Err(ServeError::Stopped { source, report }) => (*report, Some(source)),
        Err(e) => return Err(e.into()),
    };
    let r = &report.run;
    println!(
        "served {:.3} s simulated in {} steps, wall {:.3} s",
        r.duration_s, r.steps, r.wall_s
    );
    let c = &report.counters;
    println!(
        "commands: {} received, {} on time, {} late, {} stale, {} missing, {} rejected, {} clamped; {} timeouts, {} overruns",
        c.commands_received,
        c.commands_on_time,
        c.late_commands,
        c.stale_commands,
        c.missing_commands,
        c.rejected_commands,
        c.clamped_commands,
        c.command_timeouts,
        c.deadline_overruns
    );
    if c.deadline_overruns > 0 {
        println!(
            "overruns by cause: {} woken late (the OS), {} work too long (the plant), {} waited for the command (the controller)",
            c.overruns_woken_late, c.overruns_work_too_long, c.overruns_waited_for_command
        );
    }
    if let Some(l) = &report.wakeup_latency_ns {
        println!(
            "wake-up latency: p50 {} ns, p99 {} ns, p99.9 {} ns, max {} ns",
            l.p50_ns, l.p99_ns, l.p999_ns, l.max_ns
        );
    }
    if c.skipped_periods > 0 {
        println!(
            "skipped {} whole control periods after stalls of the plant",
            c.skipped_periods
        );
    }
    print!("{}", crane_plant::report::format_table(&r.characteristics));
    if let Some(cause) = stopped {
        let what = format!(
            "the run stopped at t = {:.4} s before its end (final state published)",
            r.duration_s
        );
        return Err(a.out.stopped(&report, cause, what));
    }
    if let Some(p) = a.out.write_report(&report)? {
        println!("report: {}", p.display());
    }
    if let Some((rows, dropped)) = report.trace_rows.filter(|(_, d)| *d > 0) {
        eprintln!(
            "crane-plant: WARNING: the trace lost {dropped} rows ({rows} written): the writer \
             could not keep up with the real-time loop; lower --trace-rate"
        );
    }
    Ok(())
}
