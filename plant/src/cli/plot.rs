//! `crane-plant plot`: PNG figures of a CSV trace (the paper's Figs. 2–4, motor torque and
//! current).

use anyhow::Context;
use crane_plant::plot::{plot_trace_window, FIGURE_HEIGHT, FIGURE_WIDTH};
use std::path::{Path, PathBuf};

/// Arguments of `plot`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// CSV trace written by `simulate --trace` or `serve --trace`.
    trace: PathBuf,
    /// Folder for the PNG files (created if needed).
    #[arg(long, default_value = "figures")]
    out: PathBuf,
    /// Plot only from this simulated time on [s] (with --to: a zoom, e.g. 2 ms of current
    /// ripple in a trace written every plant step).
    #[arg(long, value_name = "S")]
    from: Option<f64>,
    /// Plot only up to this simulated time [s].
    #[arg(long, value_name = "S")]
    to: Option<f64>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let window = match (a.from, a.to) {
        (None, None) => None,
        (from, to) => {
            let (from, to) = (
                from.unwrap_or(f64::NEG_INFINITY),
                to.unwrap_or(f64::INFINITY),
            );
            anyhow::ensure!(
                !from.is_nan() && !to.is_nan() && from < to,
                "--from {from} --to {to}: expected a window with from < to [s]"
            );
            Some((from, to))
        }
    };
    plot_window(&a.trace, &a.out, window)
}

/// Plot `trace` into `out` and list the files; shared with `simulate --plots`.
pub fn plot(trace: &Path, out: &Path) -> anyhow::Result<()> {
    plot_window(trace, out, None)
}

fn plot_window(trace: &Path, out: &Path, window: Option<(f64, f64)>) -> anyhow::Result<()> {
    let files = plot_trace_window(trace, out, window).context("cannot plot")?;
    println!(
        "figures ({FIGURE_WIDTH}x{FIGURE_HEIGHT} px) from {}:",
        trace.display()
    );
    for f in files {
        println!("  {}", f.display());
    }
    Ok(())
}
