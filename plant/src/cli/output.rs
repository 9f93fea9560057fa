//! Options every run shares: the CSV trace, its rate, the JSON report.

use std::path::{Path, PathBuf};

/// Trace and report options of `simulate`, `serve` and `replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct OutputArgs {
    /// Write a decimated CSV trace here (header `name[unit]`, round-trip precision).
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Trace sample rate [Hz] (the plant step's rate, 20000 at 50 µs, traces every step).
    #[arg(long, default_value_t = 1000.0)]
    pub trace_rate: f64,
    /// Write the JSON report here.
    #[arg(long)]
    pub report_json: Option<PathBuf>,
}

impl OutputArgs {
    /// Trace every n-th plant step for plant step `dt_s`.
    pub fn trace_every(&self, dt_s: f64) -> anyhow::Result<u64> {
        anyhow::ensure!(
            self.trace_rate.is_finite() && self.trace_rate > 0.0,
            "--trace-rate {} is invalid: expected a rate in Hz > 0",
            self.trace_rate
        );
        Ok(((1.0 / self.trace_rate) / dt_s).round().max(1.0) as u64)
    }

    /// Write `report` as pretty JSON to `--report-json`, if given.
    pub fn write_report(&self, report: &impl serde::Serialize) -> anyhow::Result<Option<&Path>> {
        let Some(p) = &self.report_json else {
            return Ok(None);
        };
        std::fs::write(p, serde_json::to_string_pretty(report)? + "\n")
            .map_err(|e| anyhow::anyhow!("cannot write report {}: {e}", p.display()))?;
        Ok(Some(p))
    }

    /// A run that stopped before its end: write the report of what ran (nothing computed is
    /// lost), then the error, saying where it stopped (`what`) and whether the report is
    /// written.
    pub fn stopped(
        &self,
        report: &impl serde::Serialize,
        source: impl std::error::Error + Send + Sync + 'static,
        what: String,
    ) -> anyhow::Error {
        let written = match self.write_report(report) {
            Ok(Some(_)) => "; the report of what ran is written",
            Ok(None) => "",
            Err(e) => return e.context(what),
        };
        anyhow::Error::new(source).context(format!("{what}{written}"))
    }
}
