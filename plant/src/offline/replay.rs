//! Replay of a recorded server run: the recorded control requests, commands and trips fed
//! through the same per-period core, period by period, without the controller.

use super::OfflineResult;
use crate::model::{ParamError, Plant};
use crate::record::{Entry, Recording};
use crate::runtime::{Request, RequestError, Runtime, RuntimeError, RuntimeOptions};
use crate::trace::{TraceError, TraceRecorder};
use std::path::Path;
use std::time::Instant;

/// Why a replay failed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The recorded parameters are refused by this build.
    #[error("recorded parameters: {0}")]
    Params(#[from] ParamError),
    /// The trace file could not be created.
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// Entries out of order.
    #[error("record entry {index} is for period {found}, expected period {expected}")]
    OutOfOrder {
        /// Entry index.
        index: usize,
        /// Period found.
        found: u64,
        /// Period expected.
        expected: u64,
    },
    /// A recorded control request is not one this build accepts.
    #[error("record entry {index}: control request refused: {source}")]
    BadRequest {
        /// Entry index.
        index: usize,
        /// Why.
        #[source]
        source: RequestError,
    },
    /// The replay stopped early (trace write error, divergence); what it did until then is in
    /// `partial`.
    #[error("replay stopped at record entry {index}: {source}")]
    Stopped {
        /// Entry index.
        index: usize,
        /// Why.
        #[source]
        source: RuntimeError,
        /// The replay until it stopped.
        partial: Box<OfflineResult>,
    },
}

/// Re-run a recorded server run without its controller: the same requests, commands and
/// trips in the same periods, through the same core as the server. Guarded like the server:
/// a non-finite state stops it with an error.
pub fn replay(
    rec: &Recording,
    trace: Option<&Path>,
    trace_every: u64,
) -> Result<OfflineResult, ReplayError> {
    let plant = Plant::new(&rec.params)?;
    let tracer = trace.map(|p| TraceRecorder::create(p, 4096)).transpose()?;
    let opts = RuntimeOptions {
        trace: tracer,
        trace_every,
        ..RuntimeOptions::lockstep()
    };
    let mut rt = Runtime::new(plant, opts)?;
    let start = Instant::now();
    let mut failed = None;
    for (index, entry) in rec.entries.iter().enumerate() {
        let period = match entry {
            Entry::Control { period, .. } => *period,
            Entry::Period(e) => e.period,
        };
        let expected = rt.plant().period_index();
        if period != expected {
            return Err(ReplayError::OutOfOrder {
                index,
                found: period,
                expected,
            });
        }
        let step = match entry {
            Entry::Control { request, .. } => {
                let r = Request::decode(request)
                    .map_err(|source| ReplayError::BadRequest { index, source })?;
                rt.apply_request(r);
                Ok(())
            }
            Entry::Period(e) => rt.close_recorded(e.command.as_ref(), e.trips).map(|_| ()),
        };
        if let Err(source) = step {
            failed = Some((index, source));
            break;
        }
    }
    let (finished, closing) = rt.finish(start.elapsed().as_secs_f64());
    let result = OfflineResult::from(finished);
    let failed = failed.or(closing.err().map(|e| (rec.entries.len(), e)));
    match failed {
        None => Ok(result),
        Some((index, source)) => Err(ReplayError::Stopped {
            index,
            source,
            partial: Box::new(result),
        }),
    }
}
