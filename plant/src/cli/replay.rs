//! `crane-plant replay`: re-run a recorded server run without its controller.

use crane_plant::offline::replay;
use crane_plant::report::format_table;
use std::path::PathBuf;

/// Arguments of `replay`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Record file written by `serve --record`.
    record: PathBuf,
    /// Write a decimated CSV trace here.
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Trace sample rate [Hz].
    #[arg(long, default_value_t = 1000.0)]
    trace_rate: f64,
    /// Write the JSON report here.
    #[arg(long)]
    report_json: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        a.trace_rate.is_finite() && a.trace_rate > 0.0,
        "--trace-rate {} is invalid: expected a rate in Hz > 0",
        a.trace_rate
    );
    let rec = crane_plant::record::read(&a.record)?;
    let every = ((1.0 / a.trace_rate) / rec.params.simulation.dt_s)
        .round()
        .max(1.0) as u64;
    use crane_plant::record::Entry;
    let commands = rec
        .entries
        .iter()
        .filter(|e| matches!(e, Entry::Period(p) if p.command.is_some()))
        .count();
    let controls = rec
        .entries
        .iter()
        .filter(|e| matches!(e, Entry::Control { .. }))
        .count();
    let periods = rec.entries.len() - controls;
    let r = replay(&rec, a.trace.as_deref(), every)?;
    println!(
        "replayed {} periods ({} with a command, {} control requests) = {:.3} s simulated in {:.3} s wall",
        periods,
        commands,
        controls,
        r.report.duration_s,
        r.report.wall_s
    );
    print!("{}", format_table(&r.report.characteristics));
    if let Some(p) = &a.report_json {
        std::fs::write(p, serde_json::to_string_pretty(&r.report)? + "\n")
            .map_err(|e| anyhow::anyhow!("cannot write report {}: {e}", p.display()))?;
        println!("report: {}", p.display());
    }
    Ok(())
}
