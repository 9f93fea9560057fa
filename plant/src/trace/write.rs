//! Writing a trace: rows go through a bounded queue to a background thread that formats them
//! and writes them in blocks of about [`FLUSH_BYTES`], so that recording never stalls a
//! real-time loop. A full queue drops the row and counts it ([`TraceRecorder::push`]); offline
//! and lockstep runs wait for room instead ([`TraceRecorder::push_blocking`]).
//!
//! When the writer fails (a full disk, an I/O error, a panic), it records why and stops: every
//! later push learns it ([`TraceRecorder::failure`]), `push_blocking` returns it at once, the
//! rows queued but never written are counted as dropped, and [`TraceRecorder::finish`] returns
//! the error. Nothing is lost silently.

use super::{TraceError, TraceRow, TraceSummary, COLUMNS};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;

/// The writer hands its text to the OS whenever this much has accumulated (and at the end):
/// after a crash of the process, at most about this much of the trace is missing.
pub const FLUSH_BYTES: usize = 64 * 1024;

/// Why the background writer stopped early.
#[derive(Debug, Clone)]
pub enum WriterFailure {
    /// A write failed.
    Io(Arc<std::io::Error>),
    /// The writer thread panicked, with this message.
    Panicked(String),
}

/// What the writer thread and the recorder share.
#[derive(Debug, Default)]
struct Shared {
    /// Set once, before the queue's receiving end is dropped.
    failure: OnceLock<WriterFailure>,
    /// Whole rows handed to the OS so far.
    rows_written: AtomicU64,
}

/// A CSV trace written by a background thread.
pub struct TraceRecorder {
    tx: Option<SyncSender<TraceRow>>,
    worker: Option<JoinHandle<()>>,
    shared: Arc<Shared>,
    /// Rows accepted into the queue.
    queued: u64,
    /// Rows refused: queue full, or writer gone.
    refused: u64,
    path: PathBuf,
}

impl std::fmt::Debug for TraceRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TraceRecorder")
            .field("path", &self.path)
            .field("queued", &self.queued)
            .field("refused", &self.refused)
            .field("failure", &self.shared.failure.get())
            .finish()
    }
}

impl TraceRecorder {
    /// Create the file, write the header and start the writer thread with a queue of
    /// `queue_rows` rows.
    pub fn create(path: &Path, queue_rows: usize) -> Result<Self, TraceError> {
        let io = |source| TraceError::Io {
            path: path.to_path_buf(),
            source: Arc::new(source),
        };
        let mut file = File::create(path).map_err(io)?;
        file.write_all(header().as_bytes()).map_err(io)?;
        Self::spawn(path, file, queue_rows)
    }

    /// Like [`create`](Self::create), but writing the header and rows to `sink`; `path` only
    /// names the trace in errors. For tests and for sinks other than a file.
    pub fn to_writer(
        path: &Path,
        mut sink: impl Write + Send + 'static,
        queue_rows: usize,
    ) -> Result<Self, TraceError> {
        sink.write_all(header().as_bytes())
            .map_err(|source| TraceError::Io {
                path: path.to_path_buf(),
                source: Arc::new(source),
            })?;
        Self::spawn(path, sink, queue_rows)
    }

    fn spawn(
        path: &Path,
        sink: impl Write + Send + 'static,
        queue_rows: usize,
    ) -> Result<Self, TraceError> {
        let (tx, rx) = sync_channel::<TraceRow>(queue_rows.max(1));
        let shared = Arc::new(Shared::default());
        let theirs = shared.clone();
        let worker = std::thread::Builder::new()
            .name("trace-writer".into())
            .spawn(move || writer_thread(rx, sink, &theirs))
            .map_err(|source| TraceError::Io {
                path: path.to_path_buf(),
                source: Arc::new(source),
            })?;
        Ok(Self {
            tx: Some(tx),
            worker: Some(worker),
            shared,
            queued: 0,
            refused: 0,
            path: path.to_path_buf(),
        })
    }

    /// Queue a row; never blocks. A full queue (or a writer that has failed) drops the row and
    /// counts it.
    pub fn push(&mut self, row: TraceRow) {
        if let Some(tx) = &self.tx {
            match tx.try_send(row) {
                Ok(()) => self.queued += 1,
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                    self.refused += 1
                }
            }
        }
    }

    /// Queue a row, waiting for room: for offline and lockstep runs, where nothing may be
    /// lost. Once the writer has failed, returns its error at once (the row is counted as
    /// dropped); the caller should stop the run.
    pub fn push_blocking(&mut self, row: TraceRow) -> Result<(), TraceError> {
        if let Some(e) = self.failure() {
            self.refused += 1;
            return Err(e);
        }
        let Some(tx) = &self.tx else {
            return Ok(());
        };
        match tx.send(row) {
            Ok(()) => {
                self.queued += 1;
                Ok(())
            }
            Err(_) => {
                // The writer ended early: it sets its failure before dropping the queue.
                self.refused += 1;
                Err(self
                    .failure()
                    .unwrap_or_else(|| self.panicked("the writer ended early")))
            }
        }
    }

    /// Whether the background writer has failed (cheap: one atomic load).
    pub fn failed(&self) -> bool {
        self.shared.failure.get().is_some()
    }

    /// Why the background writer failed, if it has: the error `finish` will return.
    pub fn failure(&self) -> Option<TraceError> {
        self.shared.failure.get().map(|f| self.error_of(f))
    }

    fn error_of(&self, f: &WriterFailure) -> TraceError {
        let rows_written = self.shared.rows_written.load(Ordering::Acquire);
        let rows_lost = self.queued.saturating_sub(rows_written);
        match f {
            WriterFailure::Io(source) => TraceError::Write {
                path: self.path.clone(),
                rows_written,
                rows_lost,
                source: source.clone(),
            },
            WriterFailure::Panicked(message) => TraceError::WriterPanicked {
                path: self.path.clone(),
                message: message.clone(),
                rows_written,
                rows_lost,
            },
        }
    }

    fn panicked(&self, message: &str) -> TraceError {
        self.error_of(&WriterFailure::Panicked(message.to_string()))
    }

    /// Rows lost so far: dropped on a full queue, refused by a failed writer, or queued and
    /// never written because the writer failed.
    pub fn dropped(&self) -> u64 {
        let lost_in_queue = if self.failed() {
            self.queued
                .saturating_sub(self.shared.rows_written.load(Ordering::Acquire))
        } else {
            0
        };
        self.refused + lost_in_queue
    }

    /// Path of the trace file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Write the queued rows, close the file and say how many rows it holds. An error when
    /// the writer failed or panicked at any time.
    pub fn finish(mut self) -> Result<TraceSummary, TraceError> {
        self.tx = None;
        if let Some(w) = self.worker.take() {
            if let Err(payload) = w.join() {
                // Panics are caught in the thread; this is a panic in the catching itself.
                return Err(self.panicked(&panic_message(payload.as_ref())));
            }
        }
        if let Some(e) = self.failure() {
            return Err(e);
        }
        Ok(TraceSummary {
            rows: self.shared.rows_written.load(Ordering::Acquire),
            dropped: self.refused,
        })
    }
}

impl Drop for TraceRecorder {
    fn drop(&mut self) {
        self.tx = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

/// The header line.
fn header() -> String {
    let mut h = COLUMNS.join(",");
    h.push('\n');
    h
}

/// Runs the writer; on an error or a panic records the failure before the queue's receiving
/// end is dropped, so that a sender that finds the queue gone always finds the failure too.
fn writer_thread(rx: Receiver<TraceRow>, sink: impl Write, shared: &Shared) {
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        write_rows(&rx, sink, &shared.rows_written)
    }));
    let failure = match outcome {
        Ok(Ok(())) => None,
        Ok(Err(e)) => Some(WriterFailure::Io(Arc::new(e))),
        Err(payload) => Some(WriterFailure::Panicked(panic_message(payload.as_ref()))),
    };
    if let Some(f) = failure {
        let _ = shared.failure.set(f);
    }
    drop(rx);
}

fn write_rows(
    rx: &Receiver<TraceRow>,
    mut sink: impl Write,
    rows_written: &AtomicU64,
) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let mut text = String::with_capacity(FLUSH_BYTES + 4096);
    let mut pending = 0u64;
    let mut flush = |text: &mut String, pending: &mut u64| -> std::io::Result<()> {
        let (written, result) = write_counting(&mut sink, text.as_bytes());
        if let Err(e) = result {
            // The whole lines that reached the OS before the failure are written rows.
            let lines = text.as_bytes()[..written].iter().filter(|&&b| b == b'\n');
            rows_written.fetch_add(lines.count() as u64, Ordering::Release);
            return Err(e);
        }
        text.clear();
        rows_written.fetch_add(std::mem::take(pending), Ordering::Release);
        Ok(())
    };
    for r in rx.iter() {
        for (i, v) in r.iter().enumerate() {
            if i > 0 {
                text.push(',');
            }
            // `{}` on f64 prints the shortest representation that round-trips.
            let _ = write!(text, "{v}");
        }
        text.push('\n');
        pending += 1;
        if text.len() >= FLUSH_BYTES {
            flush(&mut text, &mut pending)?;
        }
    }
    flush(&mut text, &mut pending)?;
    sink.flush()
}

/// `write_all` that also says how many bytes were written before an error.
fn write_counting(sink: &mut impl Write, mut buf: &[u8]) -> (usize, std::io::Result<()>) {
    let mut written = 0;
    while !buf.is_empty() {
        match sink.write(buf) {
            Ok(0) => return (written, Err(std::io::ErrorKind::WriteZero.into())),
            Ok(n) => {
                written += n;
                buf = &buf[n..];
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return (written, Err(e)),
        }
    }
    (written, Ok(()))
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_string()
    }
}
