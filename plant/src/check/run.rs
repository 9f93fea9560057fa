//! One scenario as real processes: `crane-plant serve` on its own instance (trace, record,
//! report into a scratch directory), the scenario's events through the control service while
//! the plant waits at period 0 (lockstep) or as soon as it is up (realtime), then the
//! controller; both children are reaped whatever happens (killed at the scenario's timeout)
//! and the instance's shared memory and files removed. Then, for a scenario with `[bench]`
//! whose run went through, the controller's closed-loop latency ([`super::bench`]).

use super::bench::{run_bench, BenchFigure};
use super::expect::{evaluate, ExpectOutcome};
use super::scenario::{Clock, ControllerSpec, Scenario};
use crane_controller_sdk::fault_injection::PlantControl;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Where and as what a scenario runs.
#[derive(Debug, Clone)]
pub struct RunSetup {
    /// The `crane-plant` executable (its directory is searched first for controllers).
    pub plant_exe: PathBuf,
    /// Instance name (short: it is part of unix socket paths; at most 20 characters is safe).
    pub instance: String,
    /// Root directory of the instances (`--root-path`), default when `None`.
    pub root: Option<PathBuf>,
    /// Scratch directory for the run's files (created; the caller removes it).
    pub dir: PathBuf,
}

/// The files of a run, in its scratch directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Artifacts {
    /// CSV trace (`serve --trace`).
    pub trace: PathBuf,
    /// Record for `crane-plant replay` (lockstep only).
    pub record: Option<PathBuf>,
    /// JSON report (`serve --report-json`).
    pub report: PathBuf,
    /// stdout and stderr of the plant and of the controller (and of the `[bench]`, with its
    /// JSON figures).
    pub logs: Vec<PathBuf>,
}

/// What became of a scenario run.
#[derive(Debug, Clone)]
pub struct ScenarioOutcome {
    /// Evaluated expectations (empty when the run itself failed).
    pub results: Vec<ExpectOutcome>,
    /// Why the run failed as a whole (controller crash, plant error, timeout), if it did.
    pub errors: Vec<String>,
    /// Notes that do not fail the scenario (e.g. a controller killed after the plant ended).
    pub notes: Vec<String>,
    /// The `[bench]` figures (empty without `[bench]`, or when the bench did not run or
    /// failed: then an error says why).
    pub bench: Vec<BenchFigure>,
    /// Wall time of the run \[s\].
    pub wall_s: f64,
    /// The run's files (process runs only).
    pub artifacts: Option<Artifacts>,
}

impl ScenarioOutcome {
    /// Whether every expectation and every `[bench]` limit held and nothing went wrong.
    pub fn passed(&self) -> bool {
        self.errors.is_empty()
            && !self.results.is_empty()
            && self.results.iter().all(|r| r.passed)
            && self.bench.iter().all(BenchFigure::passed)
    }

    /// The failure lines: errors, then the expectations and the `[bench]` limits that do not
    /// hold.
    pub fn failures(&self) -> Vec<String> {
        let mut out = self.errors.clone();
        out.extend(
            self.results
                .iter()
                .filter(|r| !r.passed)
                .map(ToString::to_string),
        );
        out.extend(
            self.bench
                .iter()
                .filter(|b| !b.passed())
                .map(ToString::to_string),
        );
        out
    }

    /// Every result line: expectations, then the `[bench]` figures.
    pub fn lines(&self) -> Vec<String> {
        let mut out: Vec<String> = self.results.iter().map(ToString::to_string).collect();
        out.extend(self.bench.iter().map(ToString::to_string));
        out
    }
}

/// How long a controller may take to end after the plant has [wall time].
const CONTROLLER_GRACE: Duration = Duration::from_secs(10);

/// Children killed and reaped on drop, whatever path the run leaves by.
struct Children(Vec<Child>);

impl Drop for Children {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The controller's command line with `{instance}` and `{root}` filled in; the program is
/// resolved next to `plant_exe` first (a bare name), against the scenario's directory (a path
/// with `/`), else left to `PATH`.
pub fn controller_command(s: &Scenario, c: &ControllerSpec, setup: &RunSetup) -> Vec<String> {
    command_line(s, c, setup, &setup.instance)
}

/// [`controller_command`] with `{instance}` replaced by `instance`.
pub(super) fn command_line(
    s: &Scenario,
    c: &ControllerSpec,
    setup: &RunSetup,
    instance: &str,
) -> Vec<String> {
    let root = crane_controller_sdk::wire::root_dir(setup.root.as_deref());
    let fill = |a: &String| {
        a.replace("{instance}", instance)
            .replace("{root}", &root.to_string_lossy())
    };
    let mut argv: Vec<String> = match &c.python {
        Some(script) => {
            let default = vec!["--instance".to_string(), "{instance}".to_string()];
            let mut v = vec!["python3".to_string(), script.to_string_lossy().into_owned()];
            v.extend(c.args.as_ref().unwrap_or(&default).iter().map(fill));
            v
        }
        None => c.command.iter().map(fill).collect(),
    };
    if c.python.is_none() {
        let program = Path::new(&argv[0]);
        let resolved = if argv[0].contains('/') {
            Some(s.path.parent().unwrap_or(Path::new("")).join(program))
        } else {
            setup
                .plant_exe
                .parent()
                .map(|d| d.join(program))
                .filter(|p| p.is_file())
        };
        if let Some(p) = resolved {
            argv[0] = p.to_string_lossy().into_owned();
        }
    }
    argv
}

fn spawn(argv: &[String], dir: &Path, label: &str) -> Result<(Child, [PathBuf; 2]), String> {
    let logs = [
        dir.join(format!("{label}.out")),
        dir.join(format!("{label}.err")),
    ];
    let file = |p: &Path| {
        std::fs::File::create(p).map_err(|e| format!("cannot create {}: {e}", p.display()))
    };
    let child = Command::new(&argv[0])
        .args(&argv[1..])
        .stdin(Stdio::null())
        .stdout(file(&logs[0])?)
        .stderr(file(&logs[1])?)
        .spawn()
        .map_err(|e| format!("cannot start the {label} `{}`: {e}", argv.join(" ")))?;
    Ok((child, logs))
}

pub(super) fn tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(5)..].join(" | ")
}

pub(super) fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exit status {c}"),
        (None, Some(s)) => format!("killed by signal {s}"),
        (None, None) => status.to_string(),
    }
}

/// Run `s` as processes on `setup.instance`. Never panics on a misbehaving child: every
/// problem is an error line of the outcome.
pub fn run_scenario(s: &Scenario, setup: &RunSetup) -> ScenarioOutcome {
    let start = Instant::now();
    let mut out = ScenarioOutcome {
        results: Vec::new(),
        errors: Vec::new(),
        notes: Vec::new(),
        bench: Vec::new(),
        wall_s: 0.0,
        artifacts: None,
    };
    let _ = crane_controller_sdk::wire::remove_instance_files_in(
        setup.root.as_deref(),
        &setup.instance,
    );
    if let Err(e) = run_processes(s, setup, &mut out, start) {
        out.errors.push(e);
    }
    // Both children are reaped: nothing of the instance is in use any more (its lock file
    // too: instance names of check runs are never reused).
    let root = setup.root.as_deref();
    let _ = crane_controller_sdk::wire::remove_instance_files_in(root, &setup.instance);
    let lock = crane_controller_sdk::wire::root_dir(root).join(format!("{}.lock", setup.instance));
    let _ = std::fs::remove_file(lock);
    // The bench, only after a run that went through (its expectations evaluated).
    if let Some(b) = s
        .bench
        .as_ref()
        .filter(|_| out.errors.is_empty() && !out.results.is_empty())
    {
        run_bench(s, b, setup, &mut out);
    }
    out.wall_s = start.elapsed().as_secs_f64();
    out
}

fn run_processes(
    s: &Scenario,
    setup: &RunSetup,
    out: &mut ScenarioOutcome,
    start: Instant,
) -> Result<(), String> {
    let spec = s.controller.as_ref().ok_or_else(|| {
        "no [controller] table: this scenario runs in-process only (check::run_in_process)"
            .to_string()
    })?;
    std::fs::create_dir_all(&setup.dir)
        .map_err(|e| format!("cannot create {}: {e}", setup.dir.display()))?;
    let d = &setup.dir;
    let lockstep = s.clock == Clock::Lockstep;
    let artifacts = Artifacts {
        trace: d.join("trace.csv"),
        record: lockstep.then(|| d.join("run.rec")),
        report: d.join("report.json"),
        logs: ["plant.out", "plant.err", "controller.out", "controller.err"]
            .iter()
            .map(|f| d.join(f))
            .collect(),
    };
    let mut plant_argv: Vec<String> = vec![
        setup.plant_exe.to_string_lossy().into_owned(),
        "serve".into(),
        "--instance".into(),
        setup.instance.clone(),
        "--clock".into(),
        if lockstep { "lockstep" } else { "realtime" }.into(),
        // Lockstep sleeps on the command event: results do not depend on it, and scenarios
        // running side by side share the cores. Realtime spins (its pacing needs a core).
        "--wait".into(),
        if lockstep { "event" } else { "spin" }.into(),
        "--duration".into(),
        s.duration_s.to_string(),
        "--command-timeout-ms".into(),
        s.command_timeout_ms.to_string(),
        "--trace-rate".into(),
        s.trace_rate_hz.to_string(),
        "--trace".into(),
        artifacts.trace.to_string_lossy().into_owned(),
        "--report-json".into(),
        artifacts.report.to_string_lossy().into_owned(),
    ];
    if let Some(r) = &artifacts.record {
        plant_argv.extend(["--record".into(), r.to_string_lossy().into_owned()]);
    }
    if let Some(c) = &s.config {
        plant_argv.extend(["--config".into(), c.to_string_lossy().into_owned()]);
    }
    if let Some(r) = &setup.root {
        plant_argv.extend(["--root-path".into(), r.to_string_lossy().into_owned()]);
    }
    out.artifacts = Some(artifacts.clone());
    let timeout = Duration::from_secs_f64(s.timeout_s);
    let timed_out = |what: &str| {
        format!(
            "timed out after {:.0} s (timeout-s) {what}; both processes killed",
            s.timeout_s
        )
    };
    let (plant, plant_logs) = spawn(&plant_argv, d, "plant")?;
    let mut children = Children(vec![plant]);
    // The control service: the plant waits at period 0 in lockstep until the controller's
    // first command, so every event is scheduled before simulated time moves.
    let control = loop {
        if let Ok(Some(st)) = children.0[0].try_wait() {
            return Err(format!(
                "the plant ended before it served ({}): {}",
                describe(st),
                tail(&plant_logs[1])
            ));
        }
        match PlantControl::connect_in(setup.root.as_deref(), &setup.instance) {
            Ok(c) => break c,
            Err(_) if start.elapsed() < timeout => std::thread::sleep(Duration::from_millis(20)),
            Err(e) => return Err(timed_out(&format!("waiting for the plant to serve ({e})"))),
        }
    };
    for (k, e) in s.events.iter().enumerate() {
        let r = control
            .request(&e.request(), Duration::from_secs(30))
            .map_err(|err| format!("event[{k}] (at-s = {}): {err}", e.at_s()))?;
        // An immediate answer (id 0) applies at the next period boundary: in time only while
        // the plant has not passed the event's time.
        if r.request_id == 0 && r.sim_time_s > e.at_s() {
            return Err(format!(
                "event[{k}] (at-s = {}) came too late: the plant was already at t = {:.4} s",
                e.at_s(),
                r.sim_time_s
            ));
        }
    }
    drop(control);
    let argv = controller_command(s, spec, setup);
    let (controller, controller_logs) = spawn(&argv, d, "controller")?;
    children.0.push(controller);
    let mut controller_end: Option<ExitStatus> = None;
    let plant_status = loop {
        if controller_end.is_none() {
            controller_end = children.0[1].try_wait().ok().flatten();
        }
        if let Ok(Some(st)) = children.0[0].try_wait() {
            break st;
        }
        if start.elapsed() > timeout {
            return Err(timed_out("before the plant ended"));
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let grace = Instant::now();
    while controller_end.is_none() {
        controller_end = children.0[1].try_wait().ok().flatten();
        if controller_end.is_none() && grace.elapsed() > CONTROLLER_GRACE {
            out.notes.push(format!(
                "the controller was still running {} s after the plant ended: killed",
                CONTROLLER_GRACE.as_secs()
            ));
            let _ = children.0[1].kill();
            controller_end = children.0[1].wait().ok();
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let killed_by_us = !out.notes.is_empty();
    if let Some(st) = controller_end.filter(|_| !killed_by_us) {
        let crashed = !st.success();
        match (crashed, spec.crash_expected) {
            (true, false) => out.errors.push(format!(
                "the controller crashed ({}): {}",
                describe(st),
                tail(&controller_logs[1])
            )),
            (false, true) => out
                .errors
                .push("the controller ended successfully, but crash-expected = true".to_string()),
            (true, true) => out.notes.push(format!(
                "the controller crashed as expected ({})",
                describe(st)
            )),
            (false, false) => {}
        }
    }
    if !plant_status.success() {
        out.errors.push(format!(
            "the plant failed ({}): {}",
            describe(plant_status),
            tail(&plant_logs[1])
        ));
        return Ok(());
    }
    let text = std::fs::read_to_string(&artifacts.report)
        .map_err(|e| format!("cannot read the report {}: {e}", artifacts.report.display()))?;
    let report: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| format!("report {}: {e}", artifacts.report.display()))?;
    out.results =
        evaluate(&s.expectations, &report, &artifacts.trace).map_err(|e| e.to_string())?;
    Ok(())
}
