//! Writing a record: the header at once, then entries gathered into chunks that are handed to
//! the OS every [`flush_periods`] periods, and the end frame at [`RecordWriter::finish`].

use super::{
    encode, encode_control, PeriodEntry, RecordError, CHUNK_TAG, END_TAG, ENTRY_BYTES, FLUSH_SIM_S,
    FORMAT_VERSION, FRAME_HEADER_BYTES, MAGIC, MAX_CHUNK_ENTRIES, MAX_FLUSH_PERIODS,
    MAX_PARAMS_BYTES,
};
use crate::model::params::PlantParams;
use crane_controller_sdk::wire::{ControlRequest, PROTOCOL_VERSION};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Periods per chunk for these parameters: as many as fit in [`FLUSH_SIM_S`] of simulated time,
/// at least 1 and at most [`MAX_FLUSH_PERIODS`].
pub fn flush_periods(params: &PlantParams) -> u64 {
    let cp = params.simulation.control_period_s;
    if !(cp.is_finite() && cp > 0.0) {
        return MAX_FLUSH_PERIODS;
    }
    // The small margin keeps 0.1 s / 100 µs at 1000 despite rounding.
    let n = (FLUSH_SIM_S / cp * (1.0 + 1e-9)).floor();
    (n as u64).clamp(1, MAX_FLUSH_PERIODS)
}

/// The header bytes: fixed part, parameters, CRC32 of both.
pub(super) fn header_bytes(toml: &str) -> Vec<u8> {
    let mut h = Vec::with_capacity(super::HEADER_FIXED_BYTES + toml.len() + 4);
    h.extend_from_slice(MAGIC);
    h.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    h.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    h.extend_from_slice(&(ENTRY_BYTES as u32).to_le_bytes());
    h.extend_from_slice(&(toml.len() as u32).to_le_bytes());
    h.extend_from_slice(toml.as_bytes());
    let crc = crc32fast::hash(&h);
    h.extend_from_slice(&crc.to_le_bytes());
    h
}

/// Fill the frame header at the start of `frame` (whose payload follows it).
pub(super) fn seal_frame(frame: &mut [u8], tag: u32, seq: u32) {
    let len = (frame.len() - FRAME_HEADER_BYTES) as u32;
    frame[0..4].copy_from_slice(&tag.to_le_bytes());
    frame[4..8].copy_from_slice(&len.to_le_bytes());
    frame[8..12].copy_from_slice(&seq.to_le_bytes());
    let mut crc = crc32fast::Hasher::new();
    crc.update(&frame[0..12]);
    crc.update(&frame[FRAME_HEADER_BYTES..]);
    frame[12..16].copy_from_slice(&crc.finalize().to_le_bytes());
}

/// Writes a record. Entries are gathered into a chunk in memory and written as one `write`
/// every [`flush_periods`] periods; the caller runs it in lockstep, where waiting is harmless.
/// A write error is returned (the caller stops the run); the file then holds the chunks
/// before it, which `read` returns as the valid prefix.
pub struct RecordWriter {
    file: File,
    path: PathBuf,
    /// Frame header space, then the entries of the chunk being gathered.
    chunk: Vec<u8>,
    chunk_entries: u32,
    chunk_periods: u64,
    flush_every: u64,
    seq: u32,
    /// Bytes handed to the OS.
    offset: u64,
    entries_written: u64,
    periods_written: u64,
    failed: bool,
    finished: bool,
}

impl std::fmt::Debug for RecordWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordWriter")
            .field("path", &self.path)
            .field("offset", &self.offset)
            .field("periods_written", &self.periods_written)
            .field("failed", &self.failed)
            .finish()
    }
}

impl RecordWriter {
    /// Create the file and write the header with the parameters.
    pub fn create(path: &Path, params: &PlantParams) -> Result<Self, RecordError> {
        let create = |source| RecordError::Create {
            path: path.to_path_buf(),
            source,
        };
        let toml = crate::config::to_toml(params);
        if toml.len() > MAX_PARAMS_BYTES as usize {
            return Err(create(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!(
                    "the parameters take {} bytes as TOML, more than the {MAX_PARAMS_BYTES} a record holds",
                    toml.len()
                ),
            )));
        }
        let header = header_bytes(&toml);
        let mut file = File::create(path).map_err(create)?;
        file.write_all(&header).map_err(create)?;
        let cap = FRAME_HEADER_BYTES + ENTRY_BYTES * (MAX_FLUSH_PERIODS as usize + 64);
        let mut chunk = Vec::with_capacity(cap);
        chunk.resize(FRAME_HEADER_BYTES, 0);
        Ok(Self {
            file,
            path: path.to_path_buf(),
            chunk,
            chunk_entries: 0,
            chunk_periods: 0,
            flush_every: flush_periods(params),
            seq: 0,
            offset: header.len() as u64,
            entries_written: 0,
            periods_written: 0,
            failed: false,
            finished: false,
        })
    }

    /// Append a control request applied at the start of `period`.
    pub fn push_control(&mut self, period: u64, r: &ControlRequest) -> Result<(), RecordError> {
        self.check()?;
        self.chunk.extend_from_slice(&encode_control(period, r));
        self.chunk_entries += 1;
        if self.chunk_entries >= MAX_CHUNK_ENTRIES {
            self.flush_chunk()?;
        }
        Ok(())
    }

    /// Append one period; hands the chunk to the OS when it holds [`flush_periods`] periods.
    pub fn push(&mut self, e: &PeriodEntry) -> Result<(), RecordError> {
        self.check()?;
        self.chunk.extend_from_slice(&encode(e));
        self.chunk_entries += 1;
        self.chunk_periods += 1;
        if self.chunk_periods >= self.flush_every || self.chunk_entries >= MAX_CHUNK_ENTRIES {
            self.flush_chunk()?;
        }
        Ok(())
    }

    /// Periods handed to the OS so far (in whole chunks).
    pub fn periods_written(&self) -> u64 {
        self.periods_written
    }

    /// Path of the record file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Write the last chunk and the end frame, and wait until the file is on disk.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.check()?;
        self.flush_chunk()?;
        let mut end = vec![0u8; FRAME_HEADER_BYTES];
        end.extend_from_slice(&self.entries_written.to_le_bytes());
        end.extend_from_slice(&self.periods_written.to_le_bytes());
        seal_frame(&mut end, END_TAG, self.seq);
        let result = self
            .file
            .write_all(&end)
            .and_then(|()| self.file.sync_data());
        self.finished = true;
        result.map_err(|source| self.write_error(source))
    }

    fn check(&self) -> Result<(), RecordError> {
        if self.failed {
            return Err(RecordError::Failed {
                path: self.path.clone(),
                periods_written: self.periods_written,
            });
        }
        Ok(())
    }

    fn write_error(&mut self, source: std::io::Error) -> RecordError {
        self.failed = true;
        RecordError::Write {
            path: self.path.clone(),
            at_byte: self.offset,
            periods_written: self.periods_written,
            source,
        }
    }

    fn flush_chunk(&mut self) -> Result<(), RecordError> {
        if self.chunk_entries == 0 {
            return Ok(());
        }
        seal_frame(&mut self.chunk, CHUNK_TAG, self.seq);
        if let Err(source) = self.file.write_all(&self.chunk) {
            return Err(self.write_error(source));
        }
        self.offset += self.chunk.len() as u64;
        self.entries_written += u64::from(self.chunk_entries);
        self.periods_written += self.chunk_periods;
        self.seq += 1;
        self.chunk.truncate(FRAME_HEADER_BYTES);
        self.chunk_entries = 0;
        self.chunk_periods = 0;
        Ok(())
    }
}

impl Drop for RecordWriter {
    /// A writer dropped without `finish` (the run stopped on another error) still hands its
    /// last chunk to the OS; the record then reads as truncated (no end frame), never as
    /// complete.
    fn drop(&mut self) {
        if !self.finished && !self.failed {
            let _ = self.flush_chunk();
        }
    }
}
