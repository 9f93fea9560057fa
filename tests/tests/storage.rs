//! Storage attacks on real processes: a plant SIGKILLed while recording, and full disks under
//! the trace and the record (a 64 KiB tmpfs; these tests need root to mount it and skip with a
//! message otherwise). A run must stop with an error naming the file, exit non-zero, still
//! write its JSON report on a healthy disk, and leave a record that replays a true prefix.

use crane_hil_tests::{bin, stderr, wait_for_state, Instance};
use crane_plant::record::{flush_periods, read, RecordEnd, TruncationReason};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// Upper bound of any wait on a child: only a hang comes near it (a realtime run on a loaded
/// machine skips missed periods, so its wall time can be many times its simulated time).
const LONG: Duration = Duration::from_secs(300);

/// A small tmpfs mounted for one test, unmounted when dropped (drop it before its instance).
struct Tmpfs {
    dir: PathBuf,
}

impl Tmpfs {
    /// Mount a tmpfs of `size` (e.g. "64k") at `inst`'s `name`, or `None` (with a printed
    /// message) when that is not possible here.
    fn mount(inst: &mut Instance, name: &str, size: &str) -> Option<Self> {
        let dir = inst.path(name);
        std::fs::create_dir_all(&dir).expect("mount point");
        let mut cmd = Command::new("mount");
        cmd.args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(&dir);
        let k = inst.spawn("mount", cmd);
        let out = inst.wait(k, Duration::from_secs(20));
        if !out.status.success() {
            eprintln!(
                "SKIP: cannot mount a tmpfs at {} (needs root): {}",
                dir.display(),
                stderr(&out).trim()
            );
            return None;
        }
        Some(Self { dir })
    }

    fn path(&self, file: &str) -> PathBuf {
        self.dir.join(file)
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let Ok(mut child) = Command::new("umount").arg(&self.dir).spawn() else {
            eprintln!("cannot run umount {}", self.dir.display());
            return;
        };
        let start = Instant::now();
        while matches!(child.try_wait(), Ok(None)) {
            if start.elapsed() > Duration::from_secs(20) {
                let _ = child.kill();
                eprintln!("umount {} hung; killed", self.dir.display());
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = child.wait();
    }
}

/// Run `crane-plant ARGS` as a child of `inst`, bounded by `LONG`.
fn crane_plant(inst: &mut Instance, label: &str, args: &[&str]) -> std::process::Output {
    let mut cmd = Command::new(bin("crane-plant"));
    cmd.args(args);
    let k = inst.spawn(label, cmd);
    inst.wait(k, LONG)
}

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

fn json(p: &Path) -> serde_json::Value {
    crane_hil_tests::read_json(p)
}

#[test]
fn a_plant_killed_while_recording_leaves_a_record_that_replays_all_but_the_last_chunk() {
    let mut inst = Instance::new("kill-record");
    let (rec, trace) = (inst.path("run.rec"), inst.path("run.csv"));
    let plant = inst.spawn_plant(&[
        "--command-timeout-ms",
        "5000",
        "--duration",
        "600",
        "--record",
        s(&rec),
        "--trace",
        s(&trace),
    ]);
    let ctrl = inst.spawn_controller("dol-controller", &[]);
    let obs = inst.observer(LONG);
    let seen = wait_for_state(&obs, LONG, |st| st.sim_time_s > 1.2).expect("run under way");
    inst.kill(plant);
    // The last state the plant published before it died.
    let mut last = seen.period_index;
    let quiet = Instant::now();
    while quiet.elapsed() < Duration::from_millis(200) {
        if let Ok(Some(st)) = obs.try_receive() {
            last = last.max(st.period_index);
        }
    }
    let _ = inst.wait(ctrl, LONG);

    let recording = read(&rec).expect("the header of a killed run's record holds");
    let RecordEnd::Truncated(t) = &recording.end else {
        panic!("a killed run's record reads as complete")
    };
    assert!(
        matches!(
            t.reason,
            TruncationReason::NoEnd | TruncationReason::Cut { .. }
        ),
        "{t}"
    );
    // The promise, computed here rather than taken from the writer: 0.1 s of simulated time.
    let flush = (0.1 / recording.params.simulation.control_period_s).round() as u64;
    assert!(flush_periods(&recording.params) <= flush);
    eprintln!(
        "killed after period {last} was published; the record holds {} periods, stops at byte {}: {}",
        t.valid_periods, t.at_byte, t.reason
    );
    assert!(
        t.valid_periods + flush + 1 >= last,
        "record holds {} periods, the plant published period {last}: more than one chunk \
         ({flush} periods = 0.1 s) lost",
        t.valid_periods
    );
    assert!(t.valid_periods <= last + 1, "more periods than ran: {t}");

    // The prefix replays (exit 3: partial), and its trace is the plant's own, row for row.
    let (rtrace, rreport) = (inst.path("replay.csv"), inst.path("replay.json"));
    let out = crane_plant(
        &mut inst,
        "replay",
        &[
            "replay",
            s(&rec),
            "--trace",
            s(&rtrace),
            "--report-json",
            s(&rreport),
        ],
    );
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(3), "partial replay: {err}");
    assert!(
        err.contains("partial replay") && err.contains(&format!("byte {}", t.at_byte)),
        "{err}"
    );
    let report = json(&rreport);
    let steps_per_period = (recording.params.simulation.control_period_s
        / recording.params.simulation.dt_s)
        .round() as u64;
    assert_eq!(report["steps"], t.valid_periods * steps_per_period);
    let (a, b) = (
        std::fs::read_to_string(&trace).unwrap(),
        std::fs::read_to_string(&rtrace).unwrap(),
    );
    // The killed plant's trace may end in a cut line: compare whole lines both have.
    let common = a.lines().count().min(b.lines().count()).saturating_sub(1);
    assert!(common > 500, "{common} common trace rows");
    for (k, (x, y)) in a.lines().zip(b.lines()).take(common).enumerate() {
        assert_eq!(x, y, "trace line {} differs", k + 1);
    }
}

#[test]
fn a_full_disk_stops_simulate_naming_the_trace_and_the_report_is_still_written() {
    let mut inst = Instance::new("full-simulate");
    let Some(fs) = Tmpfs::mount(&mut inst, "small", "64k") else {
        return;
    };
    let (trace, report) = (fs.path("t.csv"), inst.path("r.json"));
    let start = Instant::now();
    let out = crane_plant(
        &mut inst,
        "simulate",
        &[
            "simulate",
            "--duration",
            "20",
            "--trace-rate",
            "20000",
            "--trace",
            s(&trace),
            "--report-json",
            s(&report),
        ],
    );
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(s(&trace)), "names the file: {err}");
    assert!(err.contains("No space left on device"), "{err}");
    let r = json(&report);
    let stopped_at = r["duration_s"].as_f64().unwrap();
    eprintln!("simulate: stopped at {stopped_at} s: {}", err.trim());
    assert!(
        stopped_at > 0.0 && stopped_at < 2.0,
        "stopped at once, not at the end: {stopped_at} s"
    );
    assert!(start.elapsed() < Duration::from_secs(20));
    // The rows the error says were written are on the disk, as whole lines after the header.
    let rows: usize = err
        .split("writing failed after ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no row count in: {err}"));
    let text = std::fs::read(&trace).unwrap();
    let lines = text.iter().filter(|&&b| b == b'\n').count();
    assert_eq!(lines, rows + 1, "header + {rows} rows on the disk");
    assert!(rows > 0, "part of the trace reached the disk");
    drop(fs);
}

/// `serve` in lockstep with a DOL controller, writing `file_flag FILE` on a full disk.
fn serve_onto_a_full_disk(test: &str, file_flag: &str, file: &str) {
    let mut inst = Instance::new(test);
    let Some(fs) = Tmpfs::mount(&mut inst, "small", "64k") else {
        return;
    };
    let (target, report) = (fs.path(file), inst.path("r.json"));
    let plant = inst.spawn_plant(&[
        "--command-timeout-ms",
        "5000",
        "--duration",
        "30",
        "--trace-rate",
        "20000",
        file_flag,
        s(&target),
        "--report-json",
        s(&report),
    ]);
    let ctrl = inst.spawn_controller("dol-controller", &[]);
    let p = inst.wait(plant, LONG);
    let err = stderr(&p);
    assert_eq!(p.status.code(), Some(2), "plant: {err}");
    assert!(err.contains(s(&target)), "names the file: {err}");
    assert!(err.contains("No space left on device"), "{err}");
    let c = inst.wait(ctrl, LONG);
    assert!(
        c.status.success(),
        "the controller ends on the final state: {}",
        stderr(&c)
    );
    let r = json(&report);
    let stopped_at = r["run"]["duration_s"]
        .as_f64()
        .or_else(|| r["duration_s"].as_f64())
        .expect("report has the run's duration");
    eprintln!("{file_flag}: stopped at {stopped_at} s: {}", err.trim());
    assert!(
        stopped_at > 0.0 && stopped_at < 3.0,
        "stopped at once, not at the end: {stopped_at} s"
    );
    if file_flag == "--record" {
        // What reached the disk replays as a prefix, or is refused as a cut header.
        match read(&target) {
            Ok(rec) => assert!(matches!(rec.end, RecordEnd::Truncated(_))),
            Err(e) => assert!(e.to_string().contains(s(&target)), "{e}"),
        }
    }
    drop(fs);
}

#[test]
fn a_full_disk_under_the_record_stops_serve_at_once_with_the_report_written() {
    serve_onto_a_full_disk("full-serve-record", "--record", "r.rec");
}

#[test]
fn a_full_disk_under_the_trace_stops_serve_at_once_with_the_report_written() {
    serve_onto_a_full_disk("full-serve-trace", "--trace", "t.csv");
}
