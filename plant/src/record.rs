//! Record and replay of a server run: the effective parameters and, per control period, the
//! command the plant applied (or that none came) and the drives tripped for lack of commands.
//! Replaying these through the same model operations reproduces the run bit for bit, without
//! the controller.
//!
//! File format (little-endian): `b"CRANEREC"`, u32 format version, u32 protocol version, u64
//! length + UTF-8 TOML of the parameters, then one 80-byte entry per control period:
//! u64 period, u32 kind (0 no command, 1 command, 2 control request), u32 trips (bit 0
//! slewing, bit 1 derricking), then 64 bytes: for kinds 0 and 1 the `ControllerCommand` (u64
//! answers_period, u64 send stamp, and per drive f64 u_alpha, f64 u_beta, u32 flags, u32
//! reserved); for kind 2 the `ControlRequest` (u32 kind, u32 drive, f64 at, f64 value1..3)
//! applied at the start of that period, before its command. A period's control entries come
//! before its command entry.

use crate::model::params::PlantParams;
use crane_controller_sdk::wire::{
    ControlRequest, ControllerCommand, DriveCommand, PROTOCOL_VERSION,
};
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"CRANEREC";
const FORMAT_VERSION: u32 = 1;
/// Bytes per entry.
pub const ENTRY_BYTES: usize = 80;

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

/// Why a record could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// File I/O failed.
    #[error("record file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// Not a record file, or of another version.
    #[error("record file {path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

fn drive_bytes(out: &mut Vec<u8>, d: &DriveCommand) {
    out.extend_from_slice(&d.u_alpha_v.to_le_bytes());
    out.extend_from_slice(&d.u_beta_v.to_le_bytes());
    out.extend_from_slice(&d.flags.to_le_bytes());
    out.extend_from_slice(&d._reserved.to_le_bytes());
}

/// Encode a control entry.
pub fn encode_control(period: u64, r: &ControlRequest) -> [u8; ENTRY_BYTES] {
    let mut out = [0u8; ENTRY_BYTES];
    out[0..8].copy_from_slice(&period.to_le_bytes());
    out[8..12].copy_from_slice(&2u32.to_le_bytes());
    out[16..20].copy_from_slice(&r.kind.to_le_bytes());
    out[20..24].copy_from_slice(&r.drive.to_le_bytes());
    for (k, v) in [r.at_sim_time_s, r.value1, r.value2, r.value3]
        .iter()
        .enumerate()
    {
        out[24 + 8 * k..32 + 8 * k].copy_from_slice(&v.to_le_bytes());
    }
    out
}

/// Decode any entry.
pub fn decode_entry(b: &[u8; ENTRY_BYTES]) -> Entry {
    if u32_at(b, 8) == 2 {
        let f = |o: usize| f64::from_bits(u64_at(b, o));
        Entry::Control {
            period: u64_at(b, 0),
            request: ControlRequest {
                kind: u32_at(b, 16),
                drive: u32_at(b, 20),
                at_sim_time_s: f(24),
                value1: f(32),
                value2: f(40),
                value3: f(48),
            },
        }
    } else {
        Entry::Period(decode(b))
    }
}

/// Encode one entry.
pub fn encode(e: &PeriodEntry) -> [u8; ENTRY_BYTES] {
    let mut v = Vec::with_capacity(ENTRY_BYTES);
    v.extend_from_slice(&e.period.to_le_bytes());
    v.extend_from_slice(&u32::from(e.command.is_some()).to_le_bytes());
    let trips = u32::from(e.trips[0]) | (u32::from(e.trips[1]) << 1);
    v.extend_from_slice(&trips.to_le_bytes());
    let c = e.command.unwrap_or_default();
    v.extend_from_slice(&c.answers_period.to_le_bytes());
    v.extend_from_slice(&c.send_monotonic_ns.to_le_bytes());
    drive_bytes(&mut v, &c.slewing);
    drive_bytes(&mut v, &c.derricking);
    let mut out = [0u8; ENTRY_BYTES];
    out.copy_from_slice(&v);
    out
}

fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().expect("8 bytes"))
}
fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"))
}
fn drive_at(b: &[u8], o: usize) -> DriveCommand {
    DriveCommand {
        u_alpha_v: f64::from_bits(u64_at(b, o)),
        u_beta_v: f64::from_bits(u64_at(b, o + 8)),
        flags: u32_at(b, o + 16),
        _reserved: u32_at(b, o + 20),
    }
}

/// Decode one entry.
pub fn decode(b: &[u8; ENTRY_BYTES]) -> PeriodEntry {
    let trips = u32_at(b, 12);
    let command = (u32_at(b, 8) == 1).then(|| ControllerCommand {
        answers_period: u64_at(b, 16),
        send_monotonic_ns: u64_at(b, 24),
        slewing: drive_at(b, 32),
        derricking: drive_at(b, 56),
    });
    PeriodEntry {
        period: u64_at(b, 0),
        command,
        trips: [trips & 1 != 0, trips & 2 != 0],
    }
}

/// Writes a record; entries are buffered (the caller runs it off the real-time path or in
/// lockstep, where waiting is harmless).
pub struct RecordWriter {
    out: BufWriter<File>,
    path: PathBuf,
}

impl RecordWriter {
    /// Create the file and write the header with the parameters.
    pub fn create(path: &Path, params: &PlantParams) -> Result<Self, RecordError> {
        let io = |source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        };
        let toml = crate::config::to_toml(params);
        let mut out = BufWriter::with_capacity(1 << 20, File::create(path).map_err(io)?);
        out.write_all(MAGIC).map_err(io)?;
        out.write_all(&FORMAT_VERSION.to_le_bytes()).map_err(io)?;
        out.write_all(&PROTOCOL_VERSION.to_le_bytes()).map_err(io)?;
        out.write_all(&(toml.len() as u64).to_le_bytes())
            .map_err(io)?;
        out.write_all(toml.as_bytes()).map_err(io)?;
        Ok(Self {
            out,
            path: path.to_path_buf(),
        })
    }

    /// Append a control request applied at the start of `period`.
    pub fn push_control(&mut self, period: u64, r: &ControlRequest) -> Result<(), RecordError> {
        self.out
            .write_all(&encode_control(period, r))
            .map_err(|source| RecordError::Io {
                path: self.path.clone(),
                source,
            })
    }

    /// Append one period.
    pub fn push(&mut self, e: &PeriodEntry) -> Result<(), RecordError> {
        self.out
            .write_all(&encode(e))
            .map_err(|source| RecordError::Io {
                path: self.path.clone(),
                source,
            })
    }

    /// Flush to disk.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.out.flush().map_err(|source| RecordError::Io {
            path: self.path.clone(),
            source,
        })
    }
}

/// A record read back: parameters and entries.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The parameters of the recorded run.
    pub params: PlantParams,
    /// The entries in order: per period its control requests, then its command.
    pub entries: Vec<Entry>,
}

/// Read a whole record file.
pub fn read(path: &Path) -> Result<Recording, RecordError> {
    let io = |source| RecordError::Io {
        path: path.to_path_buf(),
        source,
    };
    let format = |message: String| RecordError::Format {
        path: path.to_path_buf(),
        message,
    };
    let mut r = BufReader::new(File::open(path).map_err(io)?);
    let mut head = [0u8; 24];
    r.read_exact(&mut head)
        .map_err(|_| format("too short for a record header".into()))?;
    if &head[..8] != MAGIC {
        return Err(format("not a crane-hil record (bad magic)".into()));
    }
    let (version, protocol) = (u32_at(&head, 8), u32_at(&head, 12));
    if version != FORMAT_VERSION {
        return Err(format(format!(
            "format version {version}, this build reads {FORMAT_VERSION}"
        )));
    }
    if protocol != PROTOCOL_VERSION {
        return Err(format(format!(
            "protocol version {protocol}, this build speaks {PROTOCOL_VERSION}"
        )));
    }
    let len = u64_at(&head, 16) as usize;
    let mut toml = vec![0u8; len];
    r.read_exact(&mut toml)
        .map_err(|_| format("truncated parameter section".into()))?;
    let toml = String::from_utf8(toml).map_err(|_| format("parameters are not UTF-8".into()))?;
    let params = crate::config::params_from_toml(&toml, path)
        .map_err(|e| format(format!("recorded parameters: {e}")))?;
    let mut rest = Vec::new();
    r.read_to_end(&mut rest).map_err(io)?;
    if rest.len() % ENTRY_BYTES != 0 {
        return Err(format(format!(
            "{} trailing bytes: the recording was cut mid-entry",
            rest.len() % ENTRY_BYTES
        )));
    }
    let entries = rest
        .chunks_exact(ENTRY_BYTES)
        .map(|c| decode_entry(c.try_into().expect("chunk of ENTRY_BYTES")))
        .collect();
    Ok(Recording { params, entries })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_round_trip_bit_exactly() {
        let e = PeriodEntry {
            period: 42,
            command: Some(ControllerCommand {
                answers_period: 42,
                send_monotonic_ns: 7,
                slewing: DriveCommand {
                    u_alpha_v: f64::NAN,
                    u_beta_v: -0.0,
                    flags: 3,
                    _reserved: 9,
                },
                derricking: DriveCommand::enabled(1e300, f64::MIN_POSITIVE / 2.0),
            }),
            trips: [false, true],
        };
        let d = decode(&encode(&e));
        assert_eq!(d.period, 42);
        assert_eq!(d.trips, [false, true]);
        let (a, b) = (e.command.unwrap(), d.command.unwrap());
        assert_eq!(a.slewing.u_alpha_v.to_bits(), b.slewing.u_alpha_v.to_bits());
        assert_eq!(a.slewing.u_beta_v.to_bits(), b.slewing.u_beta_v.to_bits());
        assert_eq!(a.derricking, b.derricking);
        let none = PeriodEntry {
            period: 1,
            command: None,
            trips: [true, true],
        };
        assert_eq!(decode(&encode(&none)), none);
    }
}
