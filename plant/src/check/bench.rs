//! `[bench]`: after a scenario's run, the closed-loop latency of its controller, measured by
//! the `crane-plant` executable itself as `crane-plant bench latency --modes controller
//! --count N --repeat R --json FILE --controller CMD...` (plant in lockstep, busy-polling, on a
//! fresh instance the bench names; `{instance}` of the command is left for the bench to fill
//! in). The figures are the medians over the repeats of p50, p99 and p99.9 under
//! `latency.controller`; one bench runs at a time in a process (other scenarios' benches wait).

use super::run::{command_line, describe, tail, RunSetup, ScenarioOutcome};
use super::scenario::{BenchSpec, Scenario};
use std::fmt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// One figure of a scenario's `[bench]`: a percentile of the controller's round trip.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchFigure {
    /// The percentile, as printed: `p50`, `p99`, `p99.9`.
    pub percentile: &'static str,
    /// Median over the repeats \[µs\].
    pub measured_us: f64,
    /// Upper limit (`max-...-us`) \[µs\]; `None`: reported only.
    pub max_us: Option<f64>,
    /// Round trips per repeat and repeats.
    pub round_trips: u64,
    /// Repeats.
    pub repeat: u64,
}

impl BenchFigure {
    /// Whether the figure is within its limit (always, without one; never, when NaN).
    pub fn passed(&self) -> bool {
        self.max_us
            .is_none_or(|m| !self.measured_us.is_nan() && self.measured_us <= m)
    }
}

impl fmt::Display for BenchFigure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = format!(
            "bench controller round trip {} ({} x {} round trips, lockstep spin)",
            self.percentile, self.repeat, self.round_trips
        );
        match self.max_us {
            Some(max) => {
                let verdict = if self.passed() { "PASS" } else { "FAIL" };
                write!(
                    f,
                    "{verdict} {what} <= {max} µs: measured {} µs",
                    self.measured_us
                )
            }
            None => write!(f, "INFO {what}: measured {} µs", self.measured_us),
        }
    }
}

/// Benches of one process run one at a time: two would load the cores each other measures.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Run the bench of `s` (whose run passed its own stage) and add its figures, or the reason
/// it failed, to `out`. The bench's stdout, stderr and JSON go into `setup.dir` (kept with a
/// failed scenario). It is killed, with its plant and controller, after `timeout-s`.
pub fn run_bench(s: &Scenario, b: &BenchSpec, setup: &RunSetup, out: &mut ScenarioOutcome) {
    let Some(spec) = &s.controller else { return };
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let d = &setup.dir;
    let files = [
        d.join("bench.out"),
        d.join("bench.err"),
        d.join("bench.json"),
    ];
    if let Some(a) = &mut out.artifacts {
        a.logs.extend(files.iter().cloned());
    }
    match measure(
        s,
        b,
        setup,
        &command_line(s, spec, setup, "{instance}"),
        &files,
    ) {
        Ok(figures) => out.bench = figures,
        Err(e) => out.errors.push(format!("bench: {e}")),
    }
}

fn measure(
    s: &Scenario,
    b: &BenchSpec,
    setup: &RunSetup,
    controller: &[String],
    [stdout, stderr, json]: &[PathBuf; 3],
) -> Result<Vec<BenchFigure>, String> {
    let file = |p: &Path| {
        std::fs::File::create(p).map_err(|e| format!("cannot create {}: {e}", p.display()))
    };
    let mut cmd = Command::new(&setup.plant_exe);
    cmd.args(["bench", "latency", "--modes", "controller", "--count"])
        .arg(b.round_trips.to_string())
        .arg("--repeat")
        .arg(b.repeat.to_string())
        .arg("--json")
        .arg(json)
        .arg("--controller")
        .args(controller)
        .stdin(Stdio::null())
        .stdout(file(stdout)?)
        .stderr(file(stderr)?);
    // The bench's plant and controller find their instance where the scenario's did.
    if let Some(root) = &setup.root {
        cmd.env(crane_controller_sdk::wire::ROOT_ENV, root);
    }
    // Its own process group: a timeout ends the bench's plant and controller too.
    std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
    let mut child = cmd
        .spawn()
        .map_err(|e| format!("cannot start `{}`: {e}", setup.plant_exe.display()))?;
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(st)) => break st,
            Ok(None) if start.elapsed().as_secs_f64() < s.timeout_s => {
                std::thread::sleep(Duration::from_millis(10));
            }
            _ => {
                let pid = child.id();
                crate::rt::kill_process_group(pid);
                let _ = child.kill();
                let _ = child.wait();
                remove_leftovers(pid, b.repeat, setup);
                return Err(format!(
                    "timed out after {:.0} s (timeout-s); the bench, its plant and its \
                     controller killed",
                    s.timeout_s
                ));
            }
        }
    };
    remove_leftovers(child.id(), b.repeat, setup);
    if !status.success() {
        return Err(format!(
            "`crane-plant bench latency` failed ({}): {}",
            describe(status),
            tail(stderr)
        ));
    }
    let text = std::fs::read_to_string(json)
        .map_err(|e| format!("no figures: cannot read {}: {e}", json.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", json.display()))?;
    let latency = &v["latency"];
    // A controller that stopped answering (crashed) leaves fewer round trips than asked for.
    for (k, r) in latency["repeats"]
        .as_array()
        .into_iter()
        .flatten()
        .enumerate()
    {
        let count = r["controller"]["count"].as_u64().unwrap_or(0);
        if count != b.round_trips {
            return Err(format!(
                "the controller answered {count} of {} measured round trips in repeat {} \
                 (did it crash or end early?)",
                b.round_trips,
                k + 1
            ));
        }
    }
    b.figures()
        .into_iter()
        .map(|(percentile, key, max_us)| {
            let ns = latency["controller"][key].as_f64().ok_or_else(|| {
                format!("{}: no number at latency.controller.{key}", json.display())
            })?;
            Ok(BenchFigure {
                percentile,
                measured_us: ns / 1000.0,
                max_us,
                round_trips: b.round_trips,
                repeat: b.repeat,
            })
        })
        .collect()
}

/// What an ended bench leaves (a killed one, its temporary files too): its instances
/// (`bench<pid>-m0r<k>`, the controller mode being the first and only mode) with their lock
/// files, and `crane-bench-<pid>-m0r<k>.*` in the temporary directory.
fn remove_leftovers(pid: u32, repeat: u64, setup: &RunSetup) {
    let root = setup.root.as_deref();
    for k in 0..repeat {
        let tag = format!("m0r{k}");
        let inst = format!("bench{pid}-{tag}");
        let _ = crane_controller_sdk::wire::remove_instance_files_in(root, &inst);
        let lock = crane_controller_sdk::wire::root_dir(root).join(format!("{inst}.lock"));
        let _ = std::fs::remove_file(lock);
        for ext in ["json", "controller.log"] {
            let f = std::env::temp_dir().join(format!("crane-bench-{pid}-{tag}.{ext}"));
            let _ = std::fs::remove_file(f);
        }
    }
}
