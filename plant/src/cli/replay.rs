//! `crane-plant replay`: re-run a recorded server run without its controller.

use crane_plant::offline::{replay, ReplayError};
use crane_plant::report::format_table;
use std::path::PathBuf;

/// Arguments of `replay`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Record file written by `serve --record`.
    record: PathBuf,
    #[command(flatten)]
    out: super::output::OutputArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let rec = crane_plant::record::read(&a.record)?;
    let every = a.out.trace_every(rec.params.simulation.dt_s)?;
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
    let r = match replay(&rec, a.out.trace.as_deref(), every) {
        Ok(r) => r,
        Err(ReplayError::Stopped {
            index,
            source,
            partial,
        }) => {
            a.out.write_report(&partial.report)?;
            return Err(anyhow::Error::new(source).context(format!(
                "the replay stopped at record entry {index} (t = {:.4} s){}",
                partial.report.duration_s,
                if a.out.report_json.is_some() {
                    "; report of what ran written"
                } else {
                    ""
                }
            )));
        }
        Err(e) => return Err(e.into()),
    };
    println!(
        "replayed {} periods ({} with a command, {} control requests) = {:.3} s simulated in {:.3} s wall",
        periods,
        commands,
        controls,
        r.report.duration_s,
        r.report.wall_s
    );
    print!("{}", format_table(&r.report.characteristics));
    if let Some(p) = a.out.write_report(&r.report)? {
        println!("report: {}", p.display());
    }
    Ok(())
}
