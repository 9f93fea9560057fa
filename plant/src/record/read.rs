//! Reading a record: the header must hold; the frames after it are taken while they hold, and
//! the first one that does not ends the valid prefix, with where and why in
//! [`Recording::end`]. Every length read from the file is bounded before anything is allocated
//! for it.

use super::{
    decode_entry, u32_at, u64_at, Entry, HeaderProblem, RecordEnd, RecordError, Recording,
    Truncation, TruncationReason, CHUNK_TAG, END_PAYLOAD_BYTES, END_TAG, ENTRY_BYTES,
    FORMAT_VERSION, FRAME_HEADER_BYTES, HEADER_FIXED_BYTES, MAGIC, MAX_CHUNK_ENTRIES,
    MAX_PARAMS_BYTES,
};
use crane_controller_sdk::wire::PROTOCOL_VERSION;
use std::io::{BufReader, ErrorKind, Read};
use std::path::{Path, PathBuf};

/// Read a record file: its parameters and the entries of its valid prefix.
pub fn read(path: &Path) -> Result<Recording, RecordError> {
    let file = std::fs::File::open(path).map_err(|source| RecordError::Read {
        path: path.to_path_buf(),
        at_byte: 0,
        source,
    })?;
    read_from(BufReader::with_capacity(1 << 16, file), path)
}

/// Read a record from `input`; `path` names it in errors and in the parameters' messages.
pub fn read_from(input: impl Read, path: &Path) -> Result<Recording, RecordError> {
    let mut r = Reader {
        input,
        offset: 0,
        path: path.to_path_buf(),
    };
    let params = r.header()?;
    let (entries, end) = r.frames()?;
    Ok(Recording {
        params,
        entries,
        end,
    })
}

struct Reader<R> {
    input: R,
    offset: u64,
    path: PathBuf,
}

impl<R: Read> Reader<R> {
    /// Read until `buf` is full or the input ends; the number of bytes read.
    fn fill(&mut self, buf: &mut [u8]) -> Result<usize, RecordError> {
        let mut n = 0;
        while n < buf.len() {
            match self.input.read(&mut buf[n..]) {
                Ok(0) => break,
                Ok(k) => n += k,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(source) => {
                    return Err(RecordError::Read {
                        path: self.path.clone(),
                        at_byte: self.offset + n as u64,
                        source,
                    })
                }
            }
        }
        self.offset += n as u64;
        Ok(n)
    }

    fn header_error(&self, problem: HeaderProblem) -> RecordError {
        RecordError::Header {
            path: self.path.clone(),
            problem,
        }
    }

    fn header(&mut self) -> Result<crate::model::PlantParams, RecordError> {
        let mut fixed = [0u8; HEADER_FIXED_BYTES];
        let n = self.fill(&mut fixed)?;
        if n >= MAGIC.len() && &fixed[..MAGIC.len()] != MAGIC {
            return Err(self.header_error(HeaderProblem::Magic));
        }
        // A version-1 file is shorter-headed: name its version before calling it short.
        if n >= 12 && u32_at(&fixed, 8) != FORMAT_VERSION {
            let found = u32_at(&fixed, 8);
            return Err(self.header_error(HeaderProblem::Version { found }));
        }
        if n < HEADER_FIXED_BYTES {
            return Err(self.header_error(HeaderProblem::Short {
                have: n as u64,
                need: HEADER_FIXED_BYTES as u64,
            }));
        }
        let protocol = u32_at(&fixed, 12);
        if protocol != PROTOCOL_VERSION {
            return Err(self.header_error(HeaderProblem::Protocol {
                found: protocol,
                expected: PROTOCOL_VERSION,
            }));
        }
        let entry = u32_at(&fixed, 16);
        if entry as usize != ENTRY_BYTES {
            return Err(self.header_error(HeaderProblem::EntrySize { found: entry }));
        }
        let len = u32_at(&fixed, 20);
        if len > MAX_PARAMS_BYTES {
            return Err(self.header_error(HeaderProblem::ParamsTooLarge { bytes: len }));
        }
        // Bounded above: at most MAX_PARAMS_BYTES + 4.
        let mut rest = vec![0u8; len as usize + 4];
        let got = self.fill(&mut rest)?;
        if got < rest.len() {
            return Err(self.header_error(HeaderProblem::Short {
                have: (HEADER_FIXED_BYTES + got) as u64,
                need: (HEADER_FIXED_BYTES + rest.len()) as u64,
            }));
        }
        let (toml, crc) = rest.split_at(len as usize);
        let stored = u32_at(crc, 0);
        let mut h = crc32fast::Hasher::new();
        h.update(&fixed);
        h.update(toml);
        let computed = h.finalize();
        if stored != computed {
            return Err(self.header_error(HeaderProblem::Checksum { stored, computed }));
        }
        let text =
            std::str::from_utf8(toml).map_err(|_| self.header_error(HeaderProblem::NotUtf8))?;
        crate::config::params_from_toml(text, &self.path)
            .map_err(|e| self.header_error(HeaderProblem::Params(e)))
    }

    /// The frames after the header: the entries of the valid prefix and how the file ends.
    fn frames(&mut self) -> Result<(Vec<Entry>, RecordEnd), RecordError> {
        let mut entries: Vec<Entry> = Vec::new();
        let mut periods = 0u64;
        let mut seq = 0u32;
        let mut payload = Vec::new();
        let mut chunk = Vec::new();
        let max_chunk = MAX_CHUNK_ENTRIES * ENTRY_BYTES as u32;
        let reason = loop {
            let start = self.offset;
            let stop = |entries: &[Entry], periods, reason| {
                RecordEnd::Truncated(Truncation {
                    at_byte: start,
                    valid_entries: entries.len() as u64,
                    valid_periods: periods,
                    last_period: entries.last().map(Entry::period),
                    reason,
                })
            };
            let mut h = [0u8; FRAME_HEADER_BYTES];
            let n = self.fill(&mut h)?;
            if n == 0 {
                break stop(&entries, periods, TruncationReason::NoEnd);
            }
            if n < FRAME_HEADER_BYTES {
                let cut = TruncationReason::Cut {
                    have: n as u64,
                    need: FRAME_HEADER_BYTES as u64,
                };
                break stop(&entries, periods, cut);
            }
            let (tag, len, found_seq, stored) =
                (u32_at(&h, 0), u32_at(&h, 4), u32_at(&h, 8), u32_at(&h, 12));
            let length_ok = match tag {
                CHUNK_TAG => {
                    len > 0 && len <= max_chunk && (len as usize).is_multiple_of(ENTRY_BYTES)
                }
                END_TAG => len == END_PAYLOAD_BYTES,
                _ => break stop(&entries, periods, TruncationReason::BadTag { tag }),
            };
            if !length_ok {
                let expected = if tag == END_TAG {
                    format!("{END_PAYLOAD_BYTES} for the end frame")
                } else {
                    format!(
                        "a multiple of {ENTRY_BYTES} from {ENTRY_BYTES} to {max_chunk} for a chunk"
                    )
                };
                let bad = TruncationReason::BadLength {
                    length: len,
                    expected,
                };
                break stop(&entries, periods, bad);
            }
            // Bounded above by the check just made.
            payload.resize(len as usize, 0);
            let got = self.fill(&mut payload)?;
            if got < payload.len() {
                let cut = TruncationReason::Cut {
                    have: (FRAME_HEADER_BYTES + got) as u64,
                    need: (FRAME_HEADER_BYTES + payload.len()) as u64,
                };
                break stop(&entries, periods, cut);
            }
            let mut crc = crc32fast::Hasher::new();
            crc.update(&h[0..12]);
            crc.update(&payload);
            let computed = crc.finalize();
            if computed != stored {
                let bad = TruncationReason::Checksum { stored, computed };
                break stop(&entries, periods, bad);
            }
            if found_seq != seq {
                let bad = TruncationReason::Sequence {
                    expected: seq,
                    found: found_seq,
                };
                break stop(&entries, periods, bad);
            }
            if tag == END_TAG {
                let (end_entries, end_periods) = (u64_at(&payload, 0), u64_at(&payload, 8));
                if end_entries != entries.len() as u64 || end_periods != periods {
                    let bad = TruncationReason::EndMismatch {
                        end_entries,
                        end_periods,
                        entries: entries.len() as u64,
                        periods,
                    };
                    break stop(&entries, periods, bad);
                }
                let after = self.offset;
                let bytes =
                    std::io::copy(&mut self.input, &mut std::io::sink()).map_err(|source| {
                        RecordError::Read {
                            path: self.path.clone(),
                            at_byte: after,
                            source,
                        }
                    })?;
                if bytes == 0 {
                    break RecordEnd::Complete;
                }
                let mut end = stop(&entries, periods, TruncationReason::AfterEnd { bytes });
                if let RecordEnd::Truncated(t) = &mut end {
                    t.at_byte = after;
                }
                break end;
            }
            // A chunk: all its entries or none.
            chunk.clear();
            let mut chunk_periods = 0;
            let mut bad = None;
            for (k, b) in payload.chunks_exact(ENTRY_BYTES).enumerate() {
                let (kind, trips) = (u32_at(b, 8), u32_at(b, 12));
                let valid = match kind {
                    0 | 1 => trips <= 3,
                    2 => trips == 0,
                    _ => false,
                };
                if !valid {
                    let index = (entries.len() + k) as u64;
                    bad = Some(TruncationReason::BadEntry { index, kind, trips });
                    break;
                }
                let e = decode_entry(b.try_into().expect("chunks_exact of ENTRY_BYTES"));
                chunk_periods += u64::from(matches!(e, Entry::Period(_)));
                chunk.push(e);
            }
            if let Some(reason) = bad {
                break stop(&entries, periods, reason);
            }
            entries.extend_from_slice(&chunk);
            periods += chunk_periods;
            seq += 1;
        };
        Ok((entries, reason))
    }
}
