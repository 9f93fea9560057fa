//! Record and replay of a server run: the effective parameters and, per control period, the
//! command the plant applied (or that none came) and the drives tripped for lack of commands.
//! Replaying these through the same model operations reproduces the run bit for bit, without
//! the controller.
//!
//! # File format, version 3 (all integers little-endian)
//!
//! **Header**: `b"CRANEREC"`, u32 format version (3), u32 protocol version, u32 entry size
//! (176), u32 length n of the parameters (at most [`MAX_PARAMS_BYTES`]), n bytes of UTF-8 TOML
//! (the effective parameters), u32 CRC32 of all the header bytes before it. A header that is
//! short, of another version or fails its checksum is an error: nothing can be replayed.
//!
//! **Frames** follow, each: u32 tag, u32 payload length L, u32 sequence number (0, 1, 2, ...),
//! u32 CRC32 (of the 12 bytes before it and the payload), then L bytes of payload.
//! - a *chunk* (tag `b"CHNK"`): a whole number of 176-byte entries, 1 to
//!   [`MAX_CHUNK_ENTRIES`] of them;
//! - the *end* frame (tag `b"END."`), written by [`RecordWriter::finish`] and only there:
//!   L = 16, u64 entries and u64 periods in the record.
//!
//! **Entries** (176 bytes): u64 period, u32 kind (0 no command, 1 command, 2 control
//! request), u32 trips (bit 0 slewing, bit 1 derricking), then 160 bytes: for kinds 0 and 1 the
//! `ControllerCommand` (u64 answers_period, u64 send stamp, and per drive u32 mode, u32 flags
//! and the eight f64 voltage fields in wire order: u_alpha, u_beta, phasor amplitude, angle,
//! speed, duty a, b, c); for kind 2 the `ControlRequest` (u32 kind, u32 drive, f64 at, f64
//! value1..3, zeros after) applied at the start of that period, before its command. A
//! period's control entries come before its command entry.
//!
//! **Flush policy**: the writer hands a chunk to the OS every [`flush_periods`] periods (at
//! most 0.1 s of simulated time, at most [`MAX_FLUSH_PERIODS`] periods), when a chunk reaches
//! [`MAX_CHUNK_ENTRIES`] entries, and at `finish`. A killed plant loses at most that much.
//!
//! **Reading** ([`fn@read`]) returns the valid prefix: every chunk up to the first one that is
//! cut, has a bad tag, length, sequence number, checksum or entry. [`Recording::end`] says
//! whether the record is complete (end frame present and matching, nothing after it) or
//! where (byte offset, periods) and why it stops. Every length is bounded before anything is
//! allocated for it.

mod entry;
mod read;
mod write;

pub use entry::{decode, decode_entry, encode, encode_control};
use entry::{u32_at, u64_at};
pub use read::{read, read_from};
pub use write::{flush_periods, RecordWriter};

use crane_controller_sdk::wire::{ControlRequest, ControllerCommand};
use std::path::PathBuf;

/// File magic.
pub const MAGIC: &[u8; 8] = b"CRANEREC";
/// Format version written and read by this build.
pub const FORMAT_VERSION: u32 = 3;
/// Bytes per entry.
pub const ENTRY_BYTES: usize = 176;
/// Bytes of the header before the parameters.
pub const HEADER_FIXED_BYTES: usize = 24;
/// Largest parameter section accepted \[bytes\].
pub const MAX_PARAMS_BYTES: u32 = 1 << 20;
/// Bytes of a frame header: tag, length, sequence number, CRC32.
pub const FRAME_HEADER_BYTES: usize = 16;
/// Tag of a chunk of entries.
pub const CHUNK_TAG: u32 = u32::from_le_bytes(*b"CHNK");
/// Tag of the end frame.
pub const END_TAG: u32 = u32::from_le_bytes(*b"END.");
/// Payload bytes of the end frame.
pub const END_PAYLOAD_BYTES: u32 = 16;
/// Most entries in one chunk; a longer chunk is refused as corrupt before reading it.
pub const MAX_CHUNK_ENTRIES: u32 = 8192;
/// Most periods between two chunks, whatever the control period.
pub const MAX_FLUSH_PERIODS: u64 = 1000;
/// Most simulated time between two chunks \[s\].
pub const FLUSH_SIM_S: f64 = 0.1;

/// A record entry: a control request applied at a period's start, or a period's command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Entry {
    /// A control request (pause, fault injection, ...) applied at the start of `period`.
    Control {
        /// Control period index.
        period: u64,
        /// The request.
        request: ControlRequest,
    },
    /// What the plant applied in one period.
    Period(PeriodEntry),
}

impl Entry {
    /// The entry's control period index.
    pub fn period(&self) -> u64 {
        match self {
            Entry::Control { period, .. } => *period,
            Entry::Period(p) => p.period,
        }
    }
}

/// What happened in one control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PeriodEntry {
    /// Control period index.
    pub period: u64,
    /// The command applied in this period, if one came.
    pub command: Option<ControllerCommand>,
    /// Drives tripped by the command timeout in this period: [slewing, derricking].
    pub trips: [bool; 2],
}

/// A record read back: parameters, the entries of its valid prefix, and how it ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The parameters of the recorded run.
    pub params: crate::model::params::PlantParams,
    /// The entries in order: per period its control requests, then its command.
    pub entries: Vec<Entry>,
    /// Whether `entries` is the whole run, or where and why the record stops early.
    pub end: RecordEnd,
}

impl Recording {
    /// Periods (kind 0 and 1 entries) in `entries`.
    pub fn periods(&self) -> u64 {
        self.entries
            .iter()
            .filter(|e| matches!(e, Entry::Period(_)))
            .count() as u64
    }

    /// Simulated time covered by `entries` \[s\].
    pub fn duration_s(&self) -> f64 {
        self.periods() as f64 * self.params.simulation.control_period_s
    }
}

/// How a record file ends.
#[derive(Debug, Clone, PartialEq)]
pub enum RecordEnd {
    /// The end frame is there, its counts match, nothing follows it.
    Complete,
    /// The record stops early: its entries are the valid prefix before `at_byte`.
    Truncated(Truncation),
}

/// Where and why a record stops before its end frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "the record stops at byte {at_byte} after {valid_periods} periods ({valid_entries} entries{}): {reason}",
    last_period.map(|p| format!(", last period index {p}")).unwrap_or_default()
)]
pub struct Truncation {
    /// Offset of the first byte not in the valid prefix (the start of the rejected frame).
    pub at_byte: u64,
    /// Entries in the valid prefix.
    pub valid_entries: u64,
    /// Periods (kind 0 and 1 entries) in the valid prefix.
    pub valid_periods: u64,
    /// Period index of the last valid entry, if any.
    pub last_period: Option<u64>,
    /// Why reading stopped there.
    pub reason: TruncationReason,
}

/// Why a record's valid prefix ends where it does.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TruncationReason {
    /// The file ends after a whole frame, without the end frame: the writer did not finish
    /// (killed, or stopped by an error).
    #[error("the file ends without the end frame: the recording run did not finish")]
    NoEnd,
    /// The file ends inside a frame.
    #[error("the file ends inside a frame: {have} of its {need} bytes are there")]
    Cut {
        /// Bytes of the frame present.
        have: u64,
        /// Bytes the frame needs (just its header when the header itself is cut).
        need: u64,
    },
    /// A frame header has an unknown tag.
    #[error("unknown frame tag {tag:#010x}")]
    BadTag {
        /// The tag found.
        tag: u32,
    },
    /// A frame's length is not possible for its tag (not checked-summed yet, so not trusted).
    #[error("frame length {length} bytes is impossible for this frame (expected {expected})")]
    BadLength {
        /// The length found.
        length: u32,
        /// What it must be.
        expected: String,
    },
    /// A frame's checksum does not match its bytes.
    #[error("checksum mismatch: stored {stored:#010x}, computed {computed:#010x}")]
    Checksum {
        /// CRC32 in the frame.
        stored: u32,
        /// CRC32 of the bytes.
        computed: u32,
    },
    /// Frames out of sequence (one missing, repeated or moved).
    #[error("frame sequence number {found}, expected {expected}")]
    Sequence {
        /// Sequence number expected.
        expected: u32,
        /// Sequence number found.
        found: u32,
    },
    /// A checksummed entry that this format cannot hold.
    #[error("entry {index} has kind {kind} and trips {trips:#x}: not a valid entry")]
    BadEntry {
        /// Index of the entry in the record.
        index: u64,
        /// Its kind field.
        kind: u32,
        /// Its trips field.
        trips: u32,
    },
    /// The end frame's counts disagree with the entries read.
    #[error("the end frame counts {end_entries} entries / {end_periods} periods, the chunks hold {entries} / {periods}")]
    EndMismatch {
        /// Entries according to the end frame.
        end_entries: u64,
        /// Periods according to the end frame.
        end_periods: u64,
        /// Entries read.
        entries: u64,
        /// Periods read.
        periods: u64,
    },
    /// Bytes follow the end frame.
    #[error("{bytes} bytes follow the end frame")]
    AfterEnd {
        /// How many.
        bytes: u64,
    },
}

/// What is wrong with a record's header.
#[derive(Debug, thiserror::Error)]
pub enum HeaderProblem {
    /// The file is shorter than its header.
    #[error("the file ends inside the header ({have} bytes, the header needs {need})")]
    Short {
        /// Bytes present.
        have: u64,
        /// Bytes the header needs.
        need: u64,
    },
    /// Not a record.
    #[error("not a crane-hil record (bad magic)")]
    Magic,
    /// Another format version.
    #[error("format version {found}, this build reads version {FORMAT_VERSION}{}", match *found { 1 => " (version 1 records, without frames and checksums, are no longer read)", 2 => " (version 2 records carry protocol version 1 commands and are no longer read)", _ => "" })]
    Version {
        /// Version found.
        found: u32,
    },
    /// Another protocol version.
    #[error("protocol version {found}, this build speaks {expected}")]
    Protocol {
        /// Version found.
        found: u32,
        /// Version of this build.
        expected: u32,
    },
    /// Another entry size.
    #[error("entry size {found} bytes, this format has {ENTRY_BYTES}")]
    EntrySize {
        /// Size found.
        found: u32,
    },
    /// A parameter section too large to be genuine.
    #[error("parameter section of {bytes} bytes, more than the {MAX_PARAMS_BYTES} allowed")]
    ParamsTooLarge {
        /// Length found.
        bytes: u32,
    },
    /// The header's checksum does not match.
    #[error("header checksum mismatch: stored {stored:#010x}, computed {computed:#010x}")]
    Checksum {
        /// CRC32 stored.
        stored: u32,
        /// CRC32 computed.
        computed: u32,
    },
    /// The parameters are not UTF-8.
    #[error("the parameters are not UTF-8")]
    NotUtf8,
    /// The parameters do not parse or validate.
    #[error("recorded parameters")]
    Params(#[source] crate::config::ConfigError),
}

/// Why a record could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created, or its header written.
    #[error("cannot create record file {path}: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// Writing a chunk failed (e.g. the disk is full): the file holds the valid prefix of the
    /// first `periods_written` periods and perhaps part of the failed chunk.
    #[error("record file {path}: writing failed at byte {at_byte} after {periods_written} periods: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Offset of the chunk that failed.
        at_byte: u64,
        /// Periods in the chunks written before.
        periods_written: u64,
        /// OS error.
        source: std::io::Error,
    },
    /// A write was asked of a writer whose earlier write failed.
    #[error("record file {path}: an earlier write failed; the record ends after {periods_written} periods")]
    Failed {
        /// The file.
        path: PathBuf,
        /// Periods in the chunks written before the failure.
        periods_written: u64,
    },
    /// The file could not be opened or read.
    #[error("record file {path}: read failed at byte {at_byte}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Offset where reading failed.
        at_byte: u64,
        /// OS error.
        source: std::io::Error,
    },
    /// The header is not that of a record this build reads: nothing can be replayed.
    #[error("record file {path}: {problem}")]
    Header {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        #[source]
        problem: HeaderProblem,
    },
}
