//! What every run does after each plant step — a Table 1 sample and, every n-th step, a trace
//! row — in one place for ``simulate`, `replay`, the in-process closed loop and the server, so that all three perform the
//! same operations in the same order (the basis of their bit-for-bit agreement).

use crate::model::Plant;
use crate::report::{sample, Characteristics, CharacteristicsAccumulator};
use crate::trace::{row, TraceError, TraceRecorder, TraceSummary};

/// Table 1 accumulation and the optional trace of a run.
pub struct StepLog {
    table: CharacteristicsAccumulator,
    trace: Option<TraceRecorder>,
    every: u64,
    lossless: bool,
}

impl StepLog {
    /// Start logging at the plant's current (initial) state: the trace gets that state as its
    /// first row. `lossless` waits for the trace writer instead of dropping rows (offline and
    /// lockstep runs); the real-time server drops and counts.
    pub fn new(
        plant: &Plant,
        trace: Option<TraceRecorder>,
        every: u64,
        lossless: bool,
    ) -> Result<Self, TraceError> {
        let mut log = Self {
            table: CharacteristicsAccumulator::default(),
            trace,
            every: every.max(1),
            lossless,
        };
        if let Some(t) = log.trace.as_mut() {
            t.push_blocking(row(plant, [0; 2]))?;
        }
        Ok(log)
    }

    /// Call after every plant step (`sensor_faults`: injected sensor-fault bits per drive).
    /// A lossless log fails as soon as its trace cannot be written.
    #[inline]
    pub fn after_step(&mut self, plant: &Plant, sensor_faults: [u32; 2]) -> Result<(), TraceError> {
        self.table.add(&sample(plant));
        if let Some(t) = self.trace.as_mut() {
            if plant.step_index().is_multiple_of(self.every) {
                if self.lossless {
                    t.push_blocking(row(plant, sensor_faults))?;
                } else {
                    t.push(row(plant, sensor_faults));
                }
            }
        }
        Ok(())
    }

    /// Trace rows dropped so far.
    pub fn dropped(&self) -> u64 {
        self.trace.as_ref().map_or(0, TraceRecorder::dropped)
    }

    /// Table 1 so far, and the trace closed (later steps are no longer traced).
    pub fn finish(&mut self) -> (Characteristics, Result<Option<TraceSummary>, TraceError>) {
        let c = self.table.finish();
        let t = self.trace.take().map(TraceRecorder::finish).transpose();
        (c, t)
    }
}
