//! `crane-plant simulate`: the paper's scenario offline.

use crane_plant::offline::{simulate, ClosedLoopError, OfflineOptions, OfflineResult};
use crane_plant::report::paper::format_comparison;
use std::path::PathBuf;

/// Arguments of `simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Simulated duration [s].
    #[arg(long, default_value_t = 20.0)]
    duration: f64,
    /// Plant step [s] (overrides the config file's simulation.dt-s).
    #[arg(long)]
    dt: Option<f64>,
    /// TOML parameter file laid over the defaults (see `crane-plant params`).
    #[arg(long)]
    config: Option<PathBuf>,
    #[command(flatten)]
    inverter: super::inverter_arg::InverterArg,
    #[command(flatten)]
    out: super::output::OutputArgs,
    /// After the run, plot its trace as PNG figures into this folder (see `crane-plant plot`);
    /// without --trace the trace is written to DIR/trace.csv.
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut params = crane_plant::config::load(a.config.as_deref())?;
    a.inverter.apply(&mut params)?;
    if let Some(dt) = a.dt {
        params.simulation.dt_s = dt;
        crane_plant::model::validate(&params)?;
    }
    let trace_every = a.out.trace_every(params.simulation.dt_s)?;
    let trace_path = match (&a.out.trace, &a.plots) {
        (Some(p), _) => Some(p.clone()),
        (None, Some(dir)) => {
            std::fs::create_dir_all(dir)
                .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
            Some(dir.join("trace.csv"))
        }
        (None, None) => None,
    };
    let opts = OfflineOptions {
        duration_s: a.duration,
        trace: trace_path.clone(),
        trace_every,
    };
    let result = {
        let bar = progress_bar(opts.duration_s);
        let start = std::time::Instant::now();
        let r = simulate(&params, &opts, |f| {
            if let Some(b) = &bar {
                let sim = f * opts.duration_s;
                b.set_position((f * 1000.0) as u64);
                b.set_message(format!(
                    "{sim:.2} s simulated, {:.0}x real time",
                    sim / start.elapsed().as_secs_f64().max(1e-9)
                ));
            }
        });
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        match r {
            Ok(r) => r,
            Err(ClosedLoopError::Stopped { source, partial }) => {
                let partial = OfflineResult::from(*partial);
                let what = format!(
                    "the run stopped at t = {:.4} s before its end",
                    partial.report.duration_s
                );
                return Err(a.out.stopped(&partial.report, source, what));
            }
            Err(e) => return Err(e.into()),
        }
    };
    let r = &result.report;
    println!(
        "simulated {:.3} s in {} steps of {:.1} µs: wall {:.3} s ({:.1}x real time, {:.0} ns/step)",
        r.duration_s,
        r.steps,
        r.dt_s * 1e6,
        r.wall_s,
        r.duration_s / r.wall_s,
        r.wall_s * 1e9 / r.steps as f64
    );
    // The paper's scenario: its values beside this run's where they are comparable.
    print!(
        "{}",
        format_comparison(&[("this model", &r.characteristics)], true)
    );
    let e = &r.energy;
    println!(
        "energy: input {:.1} J, stored change {:.1} J, dissipated {:.1} J, residual {:.2e} (relative)",
        e.input_j, e.stored_change_j, e.dissipated_j, e.residual_rel
    );
    println!(
        "  of which: motors {:.1} J in, chopper {:.1} J, diodes {:.1} J, supply line {:.1} J",
        e.motor_input_j, e.chopper_j, e.diode_j, e.line_j
    );
    if e.inverter_conduction_j > 0.0 || e.inverter_switching_j > 0.0 {
        println!(
            "  switching inverters: conduction {:.1} J, switching {:.1} J",
            e.inverter_conduction_j, e.inverter_switching_j
        );
    }
    if r.current_ripple_pp_a.iter().any(|&x| x > 0.0) {
        println!(
            "current ripple (switching inverter, largest peak-to-peak within a carrier period): slewing {:.3} A, derricking {:.3} A",
            r.current_ripple_pp_a[0], r.current_ripple_pp_a[1]
        );
    }
    if let (Some(p), Some(t)) = (&trace_path, &result.trace) {
        println!("trace: {} rows -> {}", t.rows, p.display());
    }
    if let Some(p) = a.out.write_report(&r)? {
        println!("report: {}", p.display());
    }
    if let (Some(dir), Some(p)) = (&a.plots, &trace_path) {
        super::plot::plot(p, dir)?;
    }
    Ok(())
}

/// A progress bar on a terminal (stderr), none otherwise (pipes, CI logs stay quiet).
fn progress_bar(duration_s: f64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() || duration_s.is_nan() || duration_s <= 0.0 {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1000);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:40} {percent:>3}% {msg} ETA {eta}")
    {
        bar.set_style(style);
    }
    Some(bar)
}
