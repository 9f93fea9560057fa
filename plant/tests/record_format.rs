//! The record format under attack: round trip, the flush policy, bit flips at random
//! positions, truncation at every byte, impossible length fields. Every read must give an error
//! (for a bad header) or a valid prefix that is a true prefix of the entries written, with the
//! place and the reason it stops; never a panic, never a record called complete that is not,
//! never an allocation beyond the documented bounds.

use crane_controller_sdk::wire::control::control_kind;
use crane_controller_sdk::wire::{ControlRequest, ControllerCommand, DriveCommand};
use crane_plant::model::PlantParams;
use crane_plant::record::{
    encode, encode_control, flush_periods, read, read_from, Entry, HeaderProblem, PeriodEntry,
    RecordEnd, RecordError, RecordWriter, Recording, Truncation, TruncationReason, ENTRY_BYTES,
    FRAME_HEADER_BYTES, HEADER_FIXED_BYTES, MAX_CHUNK_ENTRIES, MAX_FLUSH_PERIODS,
};
use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("crane-record-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Parameters with a 10 ms control period: a chunk every 10 periods keeps records small.
fn small_params() -> PlantParams {
    let mut p = PlantParams::default();
    p.simulation.control_period_s = 0.01;
    p.slewing_drive.encoder_speed_window_s = 0.01;
    p.derricking_drive.encoder_speed_window_s = 0.01;
    crane_plant::model::validate(&p).expect("valid parameters");
    p
}

/// Deterministic generator (SplitMix64), so that a failing case can be reproduced.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

fn command(k: u64) -> ControllerCommand {
    ControllerCommand {
        answers_period: k,
        send_monotonic_ns: 1_000 * k + 7,
        slewing: DriveCommand::enabled(0.5 * k as f64, -(k as f64)),
        derricking: DriveCommand {
            mode: (k % 3) as u32,
            flags: (k % 4) as u32,
            u_alpha_v: -0.0,
            u_beta_v: 1e300 / (k as f64 + 1.0),
            phasor_amplitude_v: k as f64,
            phasor_angle_rad: -(k as f64) / 3.0,
            phasor_speed_rad_s: 314.0,
            duty_a: 0.25,
            duty_b: f64::MIN_POSITIVE / 2.0,
            duty_c: 1.0,
        },
    }
}

/// A run of `periods` periods: commands, missing commands, trips, control requests, a RESET.
fn script(periods: u64) -> Vec<Entry> {
    let mut out = Vec::new();
    let mut period = 0;
    for k in 0..periods {
        if k % 7 == 3 {
            out.push(Entry::Control {
                period,
                request: ControlRequest {
                    kind: control_kind::LOAD_MASS,
                    drive: 0,
                    at_sim_time_s: -1.0,
                    value1: 1000.0 + k as f64,
                    value2: 0.0,
                    value3: 0.0,
                },
            });
        }
        out.push(Entry::Period(PeriodEntry {
            period,
            command: (k % 5 != 4).then(|| command(k)),
            trips: [k % 11 == 5, k % 13 == 6],
        }));
        period += 1;
        if k == periods / 2 {
            out.push(Entry::Control {
                period,
                request: ControlRequest {
                    kind: control_kind::RESET,
                    ..ControlRequest::default()
                },
            });
            period = 0;
        }
    }
    out
}

fn write(path: &Path, params: &PlantParams, entries: &[Entry]) -> RecordWriter {
    let mut w = RecordWriter::create(path, params).expect("create");
    for e in entries {
        match e {
            Entry::Control { period, request } => w.push_control(*period, request).unwrap(),
            Entry::Period(p) => w.push(p).unwrap(),
        }
    }
    w
}

fn bytes_of(e: &Entry) -> [u8; ENTRY_BYTES] {
    match e {
        Entry::Control { period, request } => encode_control(*period, request),
        Entry::Period(p) => encode(p),
    }
}

/// `got` is exactly the first `got.len()` entries of `all`, bit for bit.
fn assert_prefix(got: &[Entry], all: &[Entry], what: &str) {
    assert!(got.len() <= all.len(), "{what}: more entries than written");
    for (k, (a, b)) in got.iter().zip(all).enumerate() {
        assert_eq!(bytes_of(a), bytes_of(b), "{what}: entry {k} differs");
    }
}

fn truncation(rec: &Recording) -> &Truncation {
    match &rec.end {
        RecordEnd::Truncated(t) => t,
        RecordEnd::Complete => panic!("expected a truncated record"),
    }
}

/// The small record of the fuzz tests, its entries and the header length.
fn small_record(dir: &Path) -> (Vec<u8>, Vec<Entry>, usize) {
    let params = small_params();
    let entries = script(45);
    let path = dir.join("small.rec");
    write(&path, &params, &entries).finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let toml_len = u32::from_le_bytes(bytes[20..24].try_into().unwrap()) as usize;
    (bytes, entries, HEADER_FIXED_BYTES + toml_len + 4)
}

#[test]
fn a_record_round_trips_and_reads_complete() {
    let dir = temp_dir("round-trip");
    let params = small_params();
    let entries = script(95);
    let path = dir.join("r.rec");
    write(&path, &params, &entries).finish().unwrap();
    let rec = read(&path).unwrap();
    assert_eq!(rec.end, RecordEnd::Complete);
    assert_eq!(rec.params, params);
    assert_eq!(rec.entries, entries);
    assert_eq!(rec.periods(), 95);
    assert!((rec.duration_s() - 0.95).abs() < 1e-12);
}

#[test]
fn chunks_reach_the_os_every_flush_interval_and_a_killed_writer_reads_as_truncated() {
    assert_eq!(
        flush_periods(&PlantParams::default()),
        1000,
        "0.1 s at 100 µs"
    );
    assert_eq!(flush_periods(&small_params()), 10, "0.1 s at 10 ms");
    let mut fast = PlantParams::default();
    fast.simulation.control_period_s = 1e-6;
    assert_eq!(flush_periods(&fast), MAX_FLUSH_PERIODS, "capped in periods");

    let dir = temp_dir("flush");
    let params = small_params();
    let entries = script(37);
    let path = dir.join("open.rec");
    // The writer is still open (as in a process killed now): what the file holds so far.
    let w = write(&path, &params, &entries);
    let rec = read(&path).unwrap();
    let t = truncation(&rec);
    assert_eq!(t.reason, TruncationReason::NoEnd);
    assert_eq!(t.valid_periods, 30, "three whole chunks of 10 periods");
    assert_eq!(t.at_byte, std::fs::metadata(&path).unwrap().len());
    assert_prefix(&rec.entries, &entries, "open writer");
    assert_eq!(w.periods_written(), 30);
    // Dropped without finish (a run stopped by another error): the last chunk is written, but
    // the record never reads as complete.
    drop(w);
    let rec = read(&path).unwrap();
    assert_eq!(truncation(&rec).reason, TruncationReason::NoEnd);
    assert_eq!(rec.entries, entries);
}

#[test]
fn a_full_device_is_refused_at_create_naming_the_file() {
    // /dev/full: every write fails with ENOSPC.
    let full = Path::new("/dev/full");
    if !full.exists() {
        eprintln!("SKIP: no /dev/full on this machine");
        return;
    }
    let e = RecordWriter::create(full, &small_params()).unwrap_err();
    assert!(matches!(e, RecordError::Create { .. }), "{e:?}");
    let m = e.to_string();
    assert!(
        m.contains("/dev/full") && m.contains("No space left"),
        "{m}"
    );
}

#[test]
fn every_single_bit_flip_is_detected_and_never_yields_a_wrong_entry() {
    let dir = temp_dir("flips");
    let (bytes, entries, header_len) = small_record(&dir);
    let name = dir.join("flipped.rec");
    let mut rng = Rng(0x5EED_0001);
    let (mut refused, mut prefixes) = (0, 0);
    for case in 0..4000 {
        let mut b = bytes.clone();
        let flips = if case < 3000 { 1 } else { 1 + rng.below(8) };
        let mut first = usize::MAX;
        for _ in 0..flips {
            let at = rng.below(b.len() as u64) as usize;
            b[at] ^= 1 << rng.below(8);
            first = first.min(at);
        }
        if b == bytes {
            continue; // two flips of the same bit
        }
        let what = format!("case {case}: {flips} flips, first at byte {first}");
        match read_from(&b[..], &name) {
            Err(e) => {
                assert!(first < header_len, "{what}: refused a good header: {e}");
                assert!(matches!(e, RecordError::Header { .. }), "{what}: {e:?}");
                refused += 1;
            }
            Ok(rec) => {
                assert!(first >= header_len, "{what}: a damaged header was accepted");
                let t = truncation(&rec);
                assert!(
                    t.at_byte as usize <= first,
                    "{what}: stops at {} ",
                    t.at_byte
                );
                assert_prefix(&rec.entries, &entries, &what);
                prefixes += 1;
            }
        }
    }
    eprintln!(
        "{} bytes: {refused} damaged headers refused, {prefixes} valid prefixes",
        bytes.len()
    );
    assert!(
        refused > 100 && prefixes > 1000,
        "{refused} refused, {prefixes} prefixes"
    );
}

#[test]
fn truncation_at_every_byte_gives_an_error_or_a_true_prefix() {
    let dir = temp_dir("cuts");
    let (bytes, entries, header_len) = small_record(&dir);
    let name = dir.join("cut.rec");
    let mut last_periods = 0;
    for len in 0..bytes.len() {
        let what = format!("cut at {len} of {}", bytes.len());
        match read_from(&bytes[..len], &name) {
            Err(e) => {
                assert!(len < header_len, "{what}: {e}");
                let m = e.to_string();
                assert!(m.contains("cut.rec"), "{what}: {m}");
            }
            Ok(rec) => {
                assert!(len >= header_len, "{what}: a cut header was accepted");
                let t = truncation(&rec);
                assert!(t.at_byte as usize <= len, "{what}");
                assert!(t.valid_periods >= last_periods, "{what}: the prefix shrank");
                last_periods = t.valid_periods;
                assert_prefix(&rec.entries, &entries, &what);
                let have = (len - t.at_byte as usize) as u64;
                match t.reason {
                    TruncationReason::NoEnd => assert_eq!(have, 0, "{what}"),
                    TruncationReason::Cut { have: h, need } => {
                        assert!(h == have && need > have && have > 0, "{what}: {t}")
                    }
                    ref other => panic!("{what}: {other:?}"),
                }
            }
        }
    }
    let rec = read_from(&bytes[..], &name).unwrap();
    assert_eq!(rec.end, RecordEnd::Complete);
    assert_eq!(rec.entries, entries);
}

fn set_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

#[test]
fn impossible_length_fields_are_refused_before_allocating() {
    let dir = temp_dir("lengths");
    let (bytes, entries, header_len) = small_record(&dir);
    let name = dir.join("len.rec");
    // The parameter length: refused by its bound, whatever follows.
    for len in [u32::MAX, (1 << 20) + 1, 0x8000_0000] {
        let mut b = bytes.clone();
        set_u32(&mut b, 20, len);
        let e = read_from(&b[..], &name).unwrap_err();
        assert!(
            matches!(&e, RecordError::Header { problem: HeaderProblem::ParamsTooLarge { bytes }, .. } if *bytes == len),
            "{e:?}"
        );
    }
    // A smaller parameter length than written: the checksum catches it.
    let mut b = bytes.clone();
    set_u32(&mut b, 20, 100);
    let e = read_from(&b[..], &name).unwrap_err();
    assert!(e.to_string().contains("checksum"), "{e}");
    // The first chunk's length: refused by its bound or caught as cut/corrupt.
    let e = ENTRY_BYTES as u32;
    let max = MAX_CHUNK_ENTRIES * e;
    for len in [u32::MAX, 0x8000_0000, max + e, 0, e - 1, e + 1, max, 2 * e] {
        let mut b = bytes.clone();
        set_u32(&mut b, header_len + 4, len);
        let rec = read_from(&b[..], &name).unwrap();
        let t = truncation(&rec);
        assert_eq!(t.at_byte as usize, header_len, "length {len}");
        assert!(rec.entries.is_empty());
        let ok = match &t.reason {
            TruncationReason::BadLength { length, .. } => *length == len,
            TruncationReason::Cut { need, .. } => *need == u64::from(len) + 16 && len <= max,
            TruncationReason::Checksum { .. } => len <= max,
            other => panic!("length {len}: {other:?}"),
        };
        assert!(ok, "length {len}: {t}");
    }
    // A later chunk: the chunks before it are kept.
    let second = header_len + FRAME_HEADER_BYTES + ENTRY_BYTES * 11; // 10 periods + 1 control request
    let first_len = u32::from_le_bytes(bytes[header_len + 4..header_len + 8].try_into().unwrap());
    assert_eq!(header_len + FRAME_HEADER_BYTES + first_len as usize, second);
    let mut b = bytes.clone();
    set_u32(&mut b, second + 4, u32::MAX);
    let rec = read_from(&b[..], &name).unwrap();
    let t = truncation(&rec);
    assert_eq!((t.at_byte as usize, t.valid_periods), (second, 10));
    assert_eq!(t.last_period, Some(9));
    assert_prefix(&rec.entries, &entries, "second chunk");
    let m = t.to_string();
    assert!(
        m.contains(&format!("byte {second}")) && m.contains("10 periods"),
        "{m}"
    );
}

#[test]
fn headers_of_other_files_and_versions_are_errors_naming_the_file() {
    let dir = temp_dir("headers");
    let (bytes, _, _) = small_record(&dir);
    let name = dir.join("h.rec");
    let cases: [(&[u8], &str); 4] = [
        (b"", "ends inside the header"),
        (b"NOTAREC!\x02\0\0\0", "bad magic"),
        (b"CRANEREC\x01\0\0\0\x01\0\0\0", "format version 1"),
        (&bytes[..30], "ends inside the header"),
    ];
    for (b, want) in cases {
        let m = read_from(b, &name).unwrap_err().to_string();
        assert!(m.contains(want) && m.contains("h.rec"), "{m}");
    }
    // The old (version 1) layout with a 9e18-byte parameter length: refused by version.
    let mut v1 = b"CRANEREC\x01\0\0\0\x01\0\0\0".to_vec();
    v1.extend_from_slice(&9_000_000_000_000_000_000u64.to_le_bytes());
    let m = read_from(&v1[..], &name).unwrap_err().to_string();
    assert!(m.contains("format version 1"), "{m}");
}

#[test]
fn data_after_the_end_frame_and_a_missing_chunk_are_reported() {
    let dir = temp_dir("end");
    let (bytes, entries, header_len) = small_record(&dir);
    let name = dir.join("e.rec");
    let mut b = bytes.clone();
    b.extend_from_slice(b"junk");
    let rec = read_from(&b[..], &name).unwrap();
    let t = truncation(&rec);
    assert_eq!(t.reason, TruncationReason::AfterEnd { bytes: 4 });
    assert_eq!(t.at_byte as usize, bytes.len());
    assert_eq!(rec.entries, entries, "all entries are there");
    // The first chunk cut out whole: the sequence number of the next one tells.
    let first_len = u32::from_le_bytes(bytes[header_len + 4..header_len + 8].try_into().unwrap());
    let mut b = bytes[..header_len].to_vec();
    b.extend_from_slice(&bytes[header_len + FRAME_HEADER_BYTES + first_len as usize..]);
    let rec = read_from(&b[..], &name).unwrap();
    let t = truncation(&rec);
    assert_eq!(
        t.reason,
        TruncationReason::Sequence {
            expected: 0,
            found: 1
        }
    );
    assert!(rec.entries.is_empty());
}

/// The `crane-plant replay` binary under an address-space limit: a record whose lengths would
/// ask for gigabytes must be refused, not abort on a failed allocation.
#[test]
fn replay_of_hostile_records_never_aborts_under_a_memory_limit() {
    let dir = temp_dir("ulimit");
    let (bytes, _, header_len) = small_record(&dir);
    let exe = env!("CARGO_BIN_EXE_crane-plant");
    let run = |file: &Path| {
        std::process::Command::new("sh")
            .arg("-c")
            .arg("ulimit -v 1000000 && exec \"$0\" replay \"$1\"")
            .arg(exe)
            .arg(file)
            .output()
            .expect("sh runs")
    };
    let good = dir.join("good.rec");
    std::fs::write(&good, &bytes).unwrap();
    let out = run(&good);
    assert_eq!(
        out.status.code(),
        Some(0),
        "a complete record under the limit: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut cases = Vec::new();
    let mut b = bytes.clone();
    set_u32(&mut b, 20, u32::MAX);
    cases.push(("params", b, 2));
    let mut b = bytes.clone();
    set_u32(&mut b, header_len + 4, u32::MAX - 15);
    cases.push(("chunk", b, 3));
    let mut v1 = b"CRANEREC\x01\0\0\0\x01\0\0\0".to_vec();
    v1.extend_from_slice(&9_000_000_000_000_000_000u64.to_le_bytes());
    cases.push(("v1", v1, 2));
    for (what, b, code) in cases {
        let f = dir.join(format!("{what}.rec"));
        std::fs::write(&f, &b).unwrap();
        let out = run(&f);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(code),
            "{what}: {:?} {err}",
            out.status
        );
        assert!(err.contains(&f.display().to_string()), "{what}: {err}");
    }
}
