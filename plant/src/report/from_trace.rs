//! Table 1 from a CSV trace: the [`Sample`]s that a run accumulates, read back from the trace's
//! columns, and fed to the same [`CharacteristicsAccumulator`].
//!
//! A run samples the plant after every step, never its initial state; a trace's first row is the
//! initial state (step 0), so rows at step 0 are skipped. A trace recorded at every plant step
//! therefore gives exactly (bit for bit) the run's own characteristics: the trace prints every
//! number with round-trip precision and its columns are the sample's values themselves. A
//! decimated trace gives maxima and RMS over the rows it kept.

use super::{Characteristics, CharacteristicsAccumulator, Sample};
use crate::trace::col;
use crate::trace::read::{TraceReadError, TraceReader};
use std::path::{Path, PathBuf};

/// Trace columns of a [`Sample`], in the order of [`Sample`]'s fields.
pub const SAMPLE_COLUMNS: [&str; 10] = [
    col::SWAY_ALONG,
    col::SWAY_PERPENDICULAR,
    col::ROPE_ELONGATION,
    col::TOWER_TWIST,
    col::DERRICK_TORQUE,
    col::SLEW_TORQUE,
    col::ROPE_FORCE,
    col::TOWER_TORQUE,
    col::DERRICK_POWER,
    col::SLEW_POWER,
];

/// The step-index column; rows at step 0 (the initial state) are not samples.
pub const STEP_COLUMN: &str = col::STEP;

/// Why Table 1 could not be computed from a trace.
#[derive(Debug, thiserror::Error)]
pub enum FromTraceError {
    /// The trace could not be read or lacks a column (the error names file, line and column).
    #[error(transparent)]
    Read(#[from] TraceReadError),
    /// A value Table 1 needs is NaN or infinite: the row is refused rather than skipped, since
    /// maxima and RMS would silently ignore it.
    #[error("trace {path}, line {line}, column `{column}`: {value} is not a finite number; Table 1 cannot be computed over it")]
    NonFinite {
        /// The trace file.
        path: PathBuf,
        /// 1-based line number (the header is line 1).
        line: u64,
        /// The column's header name.
        column: String,
        /// The value read.
        value: f64,
    },
    /// The trace has rows, but none after the initial state.
    #[error("trace {path}: no samples after the initial state (step 0)")]
    NoSamples {
        /// The trace file.
        path: PathBuf,
    },
}

/// The samples of a trace, row by row.
#[derive(Debug)]
pub struct TraceSamples {
    reader: TraceReader,
    idx: [usize; 10],
    step: Option<usize>,
    row: Vec<f64>,
    first: bool,
    last_step: Option<f64>,
    gaps: u64,
    rows: u64,
}

impl TraceSamples {
    /// Open `path` and find the sample columns (and `step[-]` if present).
    pub fn open(path: &Path) -> Result<Self, FromTraceError> {
        let reader = TraceReader::open(path)?;
        let idx = reader.columns(SAMPLE_COLUMNS)?;
        let step = reader.find(STEP_COLUMN);
        let row = Vec::with_capacity(reader.header().len());
        Ok(Self {
            reader,
            idx,
            step,
            row,
            first: true,
            last_step: None,
            gaps: 0,
            rows: 0,
        })
    }

    /// The next sample with its line number, or `None` at the end of the trace.
    pub fn next_sample(&mut self) -> Result<Option<(u64, Sample)>, FromTraceError> {
        loop {
            let Some(line) = self.reader.next_row(&mut self.row)? else {
                return Ok(None);
            };
            self.rows += 1;
            self.check_finite(line)?;
            let first = std::mem::replace(&mut self.first, false);
            // The initial state: the row at step 0, or the first row of a trace without steps.
            let initial = match self.step {
                Some(i) => self.row[i] == 0.0,
                None => first,
            };
            if initial {
                self.last_step = Some(0.0);
                continue;
            }
            if let Some(i) = self.step {
                let s = self.row[i];
                if self.last_step.map_or(s != 1.0, |p| s != p + 1.0) {
                    self.gaps += 1;
                }
                self.last_step = Some(s);
            }
            let v = |k: usize| self.row[self.idx[k]];
            let s = Sample {
                sway_along_rad: v(0),
                sway_perpendicular_rad: v(1),
                rope_elongation_m: v(2),
                tower_twist_rad: v(3),
                derrick_torque_nm: v(4),
                slew_torque_nm: v(5),
                rope_force_n: v(6),
                tower_torque_nm: v(7),
                derrick_power_w: v(8),
                slew_power_w: v(9),
            };
            return Ok(Some((line, s)));
        }
    }

    /// Refuse a row whose step or sample values are not finite.
    fn check_finite(&self, line: u64) -> Result<(), FromTraceError> {
        let used = self.step.iter().copied().chain(self.idx);
        for i in used {
            let value = self.row[i];
            if !value.is_finite() {
                return Err(FromTraceError::NonFinite {
                    path: self.reader.path().to_path_buf(),
                    line,
                    column: self.reader.header()[i].clone(),
                    value,
                });
            }
        }
        Ok(())
    }

    /// Whether every sample so far directly followed the previous plant step (`step[-]` rising
    /// by 1 from the initial state); `None` when the trace has no step column.
    pub fn contiguous(&self) -> Option<bool> {
        self.step.map(|_| self.gaps == 0)
    }

    /// The trace file.
    pub fn path(&self) -> &Path {
        self.reader.path()
    }
}

impl Iterator for TraceSamples {
    type Item = Result<Sample, FromTraceError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_sample().map(|o| o.map(|(_, s)| s)).transpose()
    }
}

/// Table 1 of a trace, with what it was computed from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceCharacteristics {
    /// Table 1.
    pub characteristics: Characteristics,
    /// Samples taken (rows after the initial state).
    pub samples: u64,
    /// Whether the trace holds every plant step, so that the table is the run's own; `None`
    /// when the trace has no `step[-]` column to tell.
    pub every_step: Option<bool>,
    /// Step index of the last sample, if the trace has a step column.
    pub last_step: Option<f64>,
}

/// Compute Table 1 from the trace at `path`.
pub fn characteristics_from_trace(path: &Path) -> Result<TraceCharacteristics, FromTraceError> {
    let mut samples = TraceSamples::open(path)?;
    let mut table = CharacteristicsAccumulator::default();
    while let Some((_, s)) = samples.next_sample()? {
        table.add(&s);
    }
    if samples.rows == 0 {
        return Err(TraceReadError::NoRows {
            path: path.to_path_buf(),
        }
        .into());
    }
    if table.count() == 0 {
        return Err(FromTraceError::NoSamples {
            path: path.to_path_buf(),
        });
    }
    Ok(TraceCharacteristics {
        characteristics: table.finish(),
        samples: table.count(),
        every_step: samples.contiguous(),
        last_step: samples.last_step,
    })
}
