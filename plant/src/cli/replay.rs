//! `crane-plant replay`: re-run a recorded server run without its controller.
//!
//! Exit status: 0 when the record is complete and was replayed whole; [`EXIT_PARTIAL`] (3)
//! when the record is truncated (a killed plant, a full disk, a corrupted chunk) and its valid
//! prefix was replayed, with where and why the record stops printed; 2 for any error (nothing
//! replayed, e.g. a bad header, or a replay that stopped).

use crane_plant::offline::{replay, ReplayError};
use crane_plant::record::{Entry, RecordEnd, Truncation};
use crane_plant::report::format_table;
use std::path::PathBuf;

/// Exit status of a replay of a truncated record's valid prefix.
pub const EXIT_PARTIAL: u8 = 3;

/// Arguments of `replay`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Exit status: 0 complete record replayed; 3 truncated record (killed \
    plant, full disk, corruption): its valid prefix replayed, where and why it stops printed; \
    2 error (nothing replayed)."
)]
pub struct Args {
    /// Record file written by `serve --record`.
    record: PathBuf,
    #[command(flatten)]
    out: super::output::OutputArgs,
}

/// The record was truncated: only its valid prefix was replayed (exit status
/// [`EXIT_PARTIAL`]).
#[derive(Debug, thiserror::Error)]
#[error("partial replay of {path}: {duration_s:.4} s simulated replayed, then {truncation}")]
pub struct PartialReplay {
    /// The record file.
    pub path: PathBuf,
    /// Simulated time replayed [s].
    pub duration_s: f64,
    /// Where and why the record stops.
    pub truncation: Truncation,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let rec = crane_plant::record::read(&a.record)?;
    if let RecordEnd::Truncated(t) = &rec.end {
        eprintln!(
            "crane-plant: warning: record {} is truncated; replaying its valid prefix only: {t}",
            a.record.display()
        );
    }
    let every = a.out.trace_every(rec.params.simulation.dt_s)?;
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
            let what = format!(
                "the replay stopped at record entry {index} (t = {:.4} s)",
                partial.report.duration_s
            );
            return Err(a.out.stopped(&partial.report, source, what));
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
    match rec.end {
        RecordEnd::Complete => Ok(()),
        RecordEnd::Truncated(truncation) => Err(PartialReplay {
            path: a.record,
            duration_s: r.report.duration_s,
            truncation,
        }
        .into()),
    }
}
