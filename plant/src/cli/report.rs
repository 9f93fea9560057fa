//! `crane-plant report`: the paper's Table 1 computed from a CSV trace.

use anyhow::Context;
use crane_plant::report::format_table;
use crane_plant::report::from_trace::characteristics_from_trace;
use std::path::PathBuf;

/// Arguments of `report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// CSV trace written by `simulate --trace` or `serve --trace`.
    trace: PathBuf,
    /// Also write `{"characteristics": {...}}` as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let r = characteristics_from_trace(&a.trace).context("cannot compute Table 1")?;
    let steps = r
        .last_step
        .map(|s| format!(" up to step {s}"))
        .unwrap_or_default();
    let note = match r.every_step {
        Some(true) => "every plant step: the run's own values",
        Some(false) => "decimated: maxima and RMS over the recorded rows only",
        None => "no step[-] column: cannot tell whether every step is recorded",
    };
    println!(
        "trace {}: {} samples{steps} ({note})",
        a.trace.display(),
        r.samples
    );
    print!("{}", format_table(&r.characteristics));
    if let Some(p) = &a.json {
        let doc = serde_json::json!({ "characteristics": r.characteristics });
        std::fs::write(p, serde_json::to_string_pretty(&doc)? + "\n")
            .with_context(|| format!("cannot write {}", p.display()))?;
        println!("json: {}", p.display());
    }
    Ok(())
}
