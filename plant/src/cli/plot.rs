//! `crane-plant plot`: PNG figures of a CSV trace (the paper's Figs. 2–4, motor torque and
//! current).

use anyhow::Context;
use crane_plant::plot::{plot_trace, FIGURE_HEIGHT, FIGURE_WIDTH};
use std::path::{Path, PathBuf};

/// Arguments of `plot`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// CSV trace written by `simulate --trace` or `serve --trace`.
    trace: PathBuf,
    /// Folder for the PNG files (created if needed).
    #[arg(long, default_value = "figures")]
    out: PathBuf,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    plot(&a.trace, &a.out)
}

/// Plot `trace` into `out` and list the files; shared with `simulate --plots`.
pub fn plot(trace: &Path, out: &Path) -> anyhow::Result<()> {
    let files = plot_trace(trace, out).context("cannot plot")?;
    println!(
        "figures ({FIGURE_WIDTH}x{FIGURE_HEIGHT} px) from {}:",
        trace.display()
    );
    for f in files {
        println!("  {}", f.display());
    }
    Ok(())
}
