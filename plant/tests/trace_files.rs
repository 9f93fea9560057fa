//! The trace module under attack: a writer whose disk fills or that panics must say so at once
//! (to a lossless caller), be visible to a lossy one, count every row it loses and fail at
//! `finish`; `report` refuses a trace with NaN values instead of skipping them.

use crane_plant::model::{Plant, PlantParams};
use crane_plant::report::from_trace::{characteristics_from_trace, FromTraceError};
use crane_plant::trace::{col, index, row, TraceError, TraceRecorder, COLUMNS};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("crane-trace-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A sink that takes `room` bytes, then fails like a full disk (or panics).
struct Disk {
    room: usize,
    panic: bool,
}

impl Write for Disk {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.room == 0 {
            if self.panic {
                panic!("test sink panics");
            }
            return Err(std::io::Error::from_raw_os_error(libc::ENOSPC));
        }
        let n = buf.len().min(self.room);
        self.room -= n;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn a_row() -> crane_plant::trace::TraceRow {
    let plant = Plant::new(&PlantParams::default()).unwrap();
    row(&plant, [0; 2])
}

#[test]
fn columns_are_declared_once_and_in_row_order() {
    assert_eq!(COLUMNS.len(), 53);
    assert_eq!(COLUMNS[index::TIME], col::TIME);
    assert_eq!(COLUMNS[index::DERRICK_SPEED], col::DERRICK_SPEED);
    assert_eq!(COLUMNS[index::DERRICK_INJECTED], "derrick_injected[-]");
    for (i, c) in COLUMNS.iter().enumerate() {
        assert!(c.ends_with(']') && c.contains('['), "{c} has a unit");
        assert!(!COLUMNS[..i].contains(c), "{c} twice");
    }
    let plant = Plant::new(&PlantParams::default()).unwrap();
    let r = row(&plant, [0; 2]);
    assert_eq!(r[index::LOAD_MASS], plant.load_mass());
    assert_eq!(r[index::STEP], 0.0);
}

#[test]
fn a_full_disk_stops_a_lossless_writer_at_once_with_the_file_and_the_os_error() {
    let path = Path::new("/full/disk/t.csv");
    let sink = Disk {
        room: 200_000,
        panic: false,
    };
    let mut t = TraceRecorder::to_writer(path, sink, 16).unwrap();
    let r = a_row();
    let start = Instant::now();
    let mut pushed = 0u64;
    let e = loop {
        match t.push_blocking(r) {
            Ok(()) => pushed += 1,
            Err(e) => break e,
        }
        assert!(pushed < 100_000, "the failure never reached push_blocking");
        assert!(start.elapsed() < Duration::from_secs(30), "stuck");
    };
    assert!(t.failed());
    let m = e.to_string();
    assert!(m.contains("/full/disk/t.csv"), "{m}");
    assert!(m.contains("No space left on device"), "{m}");
    let TraceError::Write {
        rows_written,
        ref source,
        ..
    } = e
    else {
        panic!("{e:?}")
    };
    assert_eq!(source.raw_os_error(), Some(libc::ENOSPC));
    assert!(rows_written < pushed, "{rows_written} of {pushed}");
    let src = std::error::Error::source(&e).expect("the io error as source");
    assert!(src.to_string().contains("No space left"));
    // Every later push fails at once and is counted.
    let before = t.dropped();
    assert_eq!(before, pushed + 1 - rows_written, "every lost row counted");
    assert!(t.push_blocking(r).is_err());
    t.push(r);
    assert_eq!(t.dropped(), before + 2);
    let e = t.finish().unwrap_err();
    assert!(matches!(e, TraceError::Write { .. }), "{e:?}");
}

#[test]
fn a_lossy_caller_learns_that_the_writer_died_and_finish_fails() {
    let sink = Disk {
        room: 10_000,
        panic: false,
    };
    let mut t = TraceRecorder::to_writer(Path::new("rt.csv"), sink, 1 << 12).unwrap();
    let r = a_row();
    let start = Instant::now();
    while !t.failed() {
        t.push(r);
        std::thread::sleep(Duration::from_micros(50));
        assert!(start.elapsed() < Duration::from_secs(30), "never failed");
    }
    let e = t.failure().expect("failure");
    assert!(e.to_string().contains("rt.csv"), "{e}");
    assert!(t.dropped() > 0);
    let e = t.finish().unwrap_err();
    assert!(e.to_string().contains("No space left"), "{e}");
}

#[test]
fn a_panicking_writer_is_an_error_not_a_silent_zero() {
    let sink = Disk {
        room: 100_000,
        panic: true,
    };
    let mut t = TraceRecorder::to_writer(Path::new("panics.csv"), sink, 16).unwrap();
    let r = a_row();
    let mut failed = None;
    for _ in 0..100_000 {
        if let Err(e) = t.push_blocking(r) {
            failed = Some(e);
            break;
        }
    }
    let e = failed.expect("the panic reached push_blocking");
    assert!(
        matches!(&e, TraceError::WriterPanicked { message, .. } if message.contains("test sink panics")),
        "{e:?}"
    );
    let e = t.finish().unwrap_err();
    assert!(e.to_string().contains("panics.csv"), "{e}");

    // A writer that panics only at the final flush: `finish` says so.
    let sink = Disk {
        room: COLUMNS.join(",").len() + 1 + 10,
        panic: true,
    };
    let mut t = TraceRecorder::to_writer(Path::new("late.csv"), sink, 16).unwrap();
    t.push_blocking(r).unwrap();
    let e = t.finish().unwrap_err();
    assert!(matches!(e, TraceError::WriterPanicked { .. }), "{e:?}");
}

#[test]
fn a_healthy_trace_counts_its_rows() {
    let dir = temp_dir("healthy");
    let mut t = TraceRecorder::create(&dir.join("t.csv"), 8).unwrap();
    let r = a_row();
    for _ in 0..500 {
        t.push_blocking(r).unwrap();
    }
    assert!(!t.failed() && t.failure().is_none());
    let s = t.finish().unwrap();
    assert_eq!((s.rows, s.dropped), (500, 0));
    let text = std::fs::read_to_string(dir.join("t.csv")).unwrap();
    assert_eq!(text.lines().count(), 501);
    assert_eq!(text.lines().next().unwrap(), COLUMNS.join(","));
}

/// A trace of a few steps in which one value is `bad`.
fn trace_with(dir: &Path, column: &str, bad: &str) -> PathBuf {
    let mut plant = Plant::new(&PlantParams::default()).unwrap();
    let mut text = COLUMNS.join(",") + "\n";
    let at = COLUMNS.iter().position(|c| *c == column).unwrap();
    for k in 0..6 {
        let r = row(&plant, [0; 2]);
        let mut fields: Vec<String> = r.iter().map(|v| v.to_string()).collect();
        if k == 3 {
            fields[at] = bad.to_string();
        }
        text += &(fields.join(",") + "\n");
        plant.step();
    }
    let p = dir.join("nan.csv");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn report_refuses_a_nan_or_infinite_value_naming_row_and_column() {
    let dir = temp_dir("nan");
    for (column, bad) in [
        (col::ROPE_FORCE, "NaN"),
        (col::SLEW_POWER, "inf"),
        (col::STEP, "NaN"),
    ] {
        let p = trace_with(&dir, column, bad);
        let e = characteristics_from_trace(&p).unwrap_err();
        assert!(
            matches!(&e, FromTraceError::NonFinite { line: 5, column: c, .. } if c == column),
            "{column}: {e:?}"
        );
        let m = e.to_string();
        assert!(
            m.contains("nan.csv") && m.contains("line 5") && m.contains(column),
            "{m}"
        );
    }
    // A NaN in a column Table 1 does not use is no reason to refuse.
    let p = trace_with(&dir, col::WIND_RADIAL, "NaN");
    assert!(characteristics_from_trace(&p).is_ok());
}
