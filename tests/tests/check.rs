//! `crane-plant check` as a user's CI runs it: scenario files against real controller
//! processes, exit status, the measured values in the output and in the JUnit XML, crashes
//! failing their scenario only, `--jobs` not changing results, bad files refused by key,
//! kept artifacts that replay bit for bit, the in-process API agreeing with the process
//! run, and `[bench]` reporting the controller's closed-loop latency and failing on its limits.

use crane_examples::vf::{VfController, VfSettings};
use crane_hil_tests::{
    assert_identical_traces, bin, instance_files, read_json, replay, stderr, stdout, Instance,
};
use crane_plant::check::{run_in_process, Measured, Scenario};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// Run `crane-plant check ARGS...`.
fn check(args: &[&str]) -> Output {
    check_with_pid(args).0
}

/// Run `crane-plant check ARGS...`; also its process id (its instances are `ck<pid>-<k>`).
fn check_with_pid(args: &[&str]) -> (Output, u32) {
    let child = Command::new(bin("crane-plant"))
        .arg("check")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("crane-plant check starts");
    let pid = child.id();
    (
        child.wait_with_output().expect("crane-plant check runs"),
        pid,
    )
}

fn write(inst: &Instance, file: &str, text: &str) -> PathBuf {
    let p = inst.path(file);
    std::fs::write(&p, text).unwrap();
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A short DOL run with a load change and a wind gust, and `expect` appended.
fn dol_scenario(name: &str, duration: f64, expect: &str) -> String {
    format!(
        r#"name = "{name}"
duration-s = {duration}

[controller]
command = ["dol-controller", "--instance", "{{instance}}"]

[[event]]
at-s = 0.1
request = "load-mass"
kg = 6500.0

[[event]]
at-s = 0.2
request = "wind"
torque-nm = 3e4
radial-n = 400.0

{expect}
"#
    )
}

const PASSING: &str = r#"
[[expect]]
no-trips = true

[[expect]]
signal = "load_mass[kg]"
after-s = 0.11
min = 6500.0
max = 6500.0

[[expect]]
key = "energy.residual_rel"
min = -1e-6
max = 1e-6
"#;

const UNMEETABLE: &str = r#"
[[expect]]
key = "characteristics.derrick_motor_torque_max_nm"
max = 1.0
"#;

#[test]
fn a_passing_scenario_passes_and_prints_each_expectation_with_its_measured_value() {
    let inst = Instance::new("check-pass");
    let f = write(&inst, "ok.toml", &dol_scenario("passes", 0.4, PASSING));
    let xml = inst.path("j.xml");
    let out = check(&[s(&f), "--junit", s(&xml)]);
    let text = stdout(&out);
    assert!(out.status.success(), "{text}\n{}", stderr(&out));
    assert!(
        text.contains("PASS no drive trips: measured no trip"),
        "{text}"
    );
    assert!(
        text.contains("PASS load_mass[kg] for t in [0.11, 0.4] s: each sample in [6500, 6500]: measured [6500, 6500]"),
        "{text}"
    );
    assert!(text.contains("1 passed, 0 failed of 1 scenarios"), "{text}");
    let x = std::fs::read_to_string(&xml).unwrap();
    assert!(
        x.contains(r#"tests="1""#) && x.contains(r#"failures="0""#),
        "{x}"
    );
}

#[test]
fn an_unmeetable_expectation_fails_with_the_measured_value_in_the_message_and_the_xml() {
    let inst = Instance::new("check-fail");
    let f = write(
        &inst,
        "bad.toml",
        &dol_scenario("cannot pass", 0.4, UNMEETABLE),
    );
    let (xml, kept) = (inst.path("j.xml"), inst.path("kept"));
    let out = check(&[s(&f), "--junit", s(&xml), "--keep-failed", s(&kept)]);
    let text = stdout(&out);
    assert_eq!(out.status.code(), Some(1), "{text}\n{}", stderr(&out));
    // The measured value is the report's, printed exactly.
    let report = read_json(&kept.join("bad").join("report.json"));
    let torque = report["characteristics"]["derrick_motor_torque_max_nm"]
        .as_f64()
        .unwrap();
    assert!(torque > 100.0, "a DOL start: {torque}");
    let line =
        format!("FAIL report characteristics.derrick_motor_torque_max_nm <= 1: measured {torque}");
    assert!(text.contains(&line), "{line}\n{text}");
    let x = std::fs::read_to_string(&xml).unwrap();
    assert!(x.contains(r#"failures="1""#), "{x}");
    let escaped = line.replace("<=", "&lt;=");
    assert!(
        x.contains(&format!(r#"<failure message="{escaped}""#)),
        "{escaped}\n{x}"
    );
}

#[test]
fn a_crashing_controller_fails_its_scenario_and_the_others_still_run() {
    let inst = Instance::new("check-crash");
    let crash = dol_scenario("crashes", 0.6, PASSING)
        .replace(r#""{instance}"]"#, r#""{instance}", "--crash-at", "0.3"]"#);
    write(&inst, "a-crash.toml", &crash);
    write(
        &inst,
        "b-ok.toml",
        &dol_scenario("runs after", 0.4, PASSING),
    );
    let xml = inst.path("j.xml");
    let (out, pid) = check_with_pid(&[s(&inst.dir), "--junit", s(&xml), "--jobs", "1"]);
    let text = stdout(&out);
    assert_eq!(out.status.code(), Some(1), "{text}\n{}", stderr(&out));
    // Nothing of either instance is left: shared memory, static files, lock file.
    for k in 0..2 {
        let name = format!("ck{pid}-{k}");
        assert_eq!(instance_files(&name), (vec![], vec![]), "{name}");
        let lock = crane_controller_sdk::wire::root_dir(None).join(format!("{name}.lock"));
        assert!(!lock.exists(), "{}", lock.display());
    }
    assert!(
        text.contains("ERROR the controller crashed (killed by signal 6)"),
        "{text}"
    );
    // The plant tripped the drives when its controller died: no-trips fails with the time.
    assert!(
        text.contains("FAIL no drive trips: measured slewing drive tripped at t = 0.3"),
        "{text}"
    );
    assert!(text.contains("1 passed, 1 failed of 2 scenarios"), "{text}");
    let x = std::fs::read_to_string(&xml).unwrap();
    assert!(
        x.contains(r#"tests="2""#) && x.contains(r#"errors="1""#),
        "{x}"
    );
    assert!(x.contains("<error message=\"the controller crashed"), "{x}");
}

/// Trace files of every kept scenario in `dir`, by scenario.
fn kept_traces(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path().join("trace.csv"))
        .collect();
    v.sort();
    v
}

#[test]
fn jobs_2_gives_the_same_results_as_jobs_1_for_lockstep_scenarios() {
    let inst = Instance::new("check-jobs");
    // Every scenario fails on purpose, so that --keep-failed keeps every trace to compare.
    for (k, controller) in ["dol-controller", "vf-controller", "foc-controller"]
        .iter()
        .enumerate()
    {
        let text = dol_scenario(&format!("jobs {k}"), 0.5, &format!("{PASSING}{UNMEETABLE}"))
            .replace("dol-controller", controller);
        write(&inst, &format!("s{k}.toml"), &text);
    }
    let lines = |jobs: &str, kept: &Path| {
        let out = check(&[s(&inst.dir), "--jobs", jobs, "--keep-failed", s(kept)]);
        assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
        stdout(&out)
            .lines()
            .filter(|l| {
                let l = l.trim_start();
                l.starts_with("PASS ") || l.starts_with("FAIL ") || l.starts_with("ERROR ")
            })
            .map(String::from)
            .collect::<Vec<_>>()
    };
    let (k1, k2) = (inst.path("kept1"), inst.path("kept2"));
    let one = lines("1", &k1);
    let two = lines("2", &k2);
    assert_eq!(one.len(), 3 * 4, "{one:#?}");
    assert_eq!(one, two, "the measured values do not depend on --jobs");
    let (t1, t2) = (kept_traces(&k1), kept_traces(&k2));
    assert_eq!(t1.len(), 3);
    for (a, b) in t1.iter().zip(&t2) {
        assert_identical_traces(a, b);
    }
}

#[test]
fn a_bad_scenario_is_refused_naming_the_file_and_the_key() {
    let inst = Instance::new("check-bad");
    let cases = [
        (
            "top.toml",
            "duration = 3.0\n".to_string() + &dol_scenario("x", 1.0, PASSING),
            "duration",
        ),
        (
            "event.toml",
            dol_scenario("x", 1.0, PASSING).replace("radial-n = 400.0", "speed-m-s = 12.0"),
            "speed-m-s",
        ),
        (
            "expect.toml",
            dol_scenario(
                "x",
                1.0,
                "[[expect]]\nsignal = \"derrick_speed[rad/s]\"\nmaxx = 1.0\n",
            ),
            "maxx",
        ),
        (
            "column.toml",
            dol_scenario(
                "x",
                1.0,
                "[[expect]]\nsignal = \"derrick_speed\"\nmax = 1.0\n",
            ),
            "expect[0].signal",
        ),
        (
            "bench.toml",
            dol_scenario("x", 1.0, PASSING) + "\n[bench]\nround-trip = 5\n",
            "round-trip",
        ),
        (
            "bench-range.toml",
            dol_scenario("x", 1.0, PASSING) + "\n[bench]\nround-trips = 5\n",
            "bench.round-trips",
        ),
        (
            "late.toml",
            dol_scenario("x", 0.15, PASSING),
            "event[1].at-s",
        ),
    ];
    for (file, text, key) in cases {
        let f = write(&inst, file, &text);
        let out = check(&[s(&f)]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{file}: {err}");
        assert!(err.contains(file) && err.contains(key), "{file}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn kept_artifacts_of_a_failed_scenario_replay_bit_for_bit() {
    let inst = Instance::new("check-keep");
    let text = dol_scenario("replays", 0.6, UNMEETABLE).replace(
        "duration-s = 0.6",
        "duration-s = 0.6\ntrace-rate-hz = 20000.0",
    ) + "\n[[event]]\nat-s = 0.3\nrequest = \"phase-loss\"\ndrive = \"derricking\"\n";
    let f = write(&inst, "keep.toml", &text);
    let kept = inst.path("kept");
    let out = check(&[s(&f), "--keep-failed", s(&kept)]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let dir = kept.join("keep");
    assert!(stdout(&out).contains(&format!("kept: {}", dir.display())));
    for file in [
        "trace.csv",
        "run.rec",
        "report.json",
        "plant.err",
        "controller.err",
    ] {
        assert!(dir.join(file).exists(), "{file} kept");
    }
    let (b, rb) = (inst.path("replay.csv"), inst.path("replay.json"));
    assert!(replay(&dir.join("run.rec"), &b, &rb).contains("3 control requests"));
    let trace = assert_identical_traces(&dir.join("trace.csv"), &b);
    assert_eq!(
        trace.lines().count(),
        12_001 + 1,
        "header + every plant step"
    );
    let (ja, jb) = (read_json(&dir.join("report.json")), read_json(&rb));
    assert_eq!(ja["characteristics"], jb["characteristics"]);
    assert_eq!(ja["energy"], jb["energy"]);
}

#[test]
fn the_in_process_api_measures_what_the_process_run_measures() {
    let inst = Instance::new("check-api");
    let expect = r#"
[[expect]]
key = "characteristics.rope_force_max_n"
max = 1e9

[[expect]]
signal = "derrick_speed[rad/s]"
of = "mean"
after-s = 0.5
max = 1e9

[[expect]]
key = "counters.commands_on_time"
min = 1.0
"#;
    let text = dol_scenario("api", 1.0, expect).replace("dol-controller", "vf-controller");
    let f = write(&inst, "api.toml", &text);
    let kept = inst.path("kept");
    let failing = write(&inst, "api-fail.toml", &(text.clone() + UNMEETABLE));
    let out = check(&[s(&failing), "--keep-failed", s(&kept)]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let scenario = Scenario::load(&f).unwrap();
    // vf-controller's defaults.
    let drive = |ramp_time_s| VfSettings {
        target_speed_rad_s: 95.0,
        ramp_time_s,
        boost_v: 25.0,
        ..VfSettings::default()
    };
    let outcome = run_in_process(&scenario, &mut VfController::new(drive(8.0), drive(3.0)));
    assert!(outcome.passed(), "{:?}", outcome.failures());
    let printed = stdout(&out);
    for r in &outcome.results {
        let line = r.to_string();
        assert!(
            printed.contains(&line),
            "in-process `{line}` not in\n{printed}"
        );
        assert!(matches!(r.measured, Measured::Value(_)));
    }
    assert!(printed.contains("counters.commands_on_time >= 1: measured 10000"));
}

#[test]
fn a_hung_run_is_killed_at_its_timeout_and_leaves_nothing_behind() {
    let inst = Instance::new("check-hang");
    // A "controller" that never connects: the lockstep plant waits at period 0 for ever.
    let text = dol_scenario("hangs", 1.0, PASSING)
        .replace(
            r#"command = ["dol-controller", "--instance", "{instance}"]"#,
            r#"command = ["sleep", "600"]"#,
        )
        .replace("duration-s = 1", "timeout-s = 3.0\nduration-s = 1");
    let f = write(&inst, "hang.toml", &text);
    let xml = inst.path("j.xml");
    let (out, pid) = check_with_pid(&[s(&f), "--junit", s(&xml)]);
    let text = stdout(&out);
    assert_eq!(out.status.code(), Some(1), "{text}\n{}", stderr(&out));
    assert!(
        text.contains(
            "ERROR timed out after 3 s (timeout-s) before the plant ended; both processes killed"
        ),
        "{text}"
    );
    let name = format!("ck{pid}-0");
    assert_eq!(instance_files(&name), (vec![], vec![]), "{name}");
    // Both children are gone: no process has the scenario's instance on its command line.
    let procs = std::fs::read_dir("/proc").unwrap().flatten().filter(|e| {
        std::fs::read(e.path().join("cmdline"))
            .map(|c| String::from_utf8_lossy(&c).contains(&name))
            .unwrap_or(false)
    });
    assert_eq!(procs.count(), 0, "a child of {name} survived");
    assert!(std::fs::read_to_string(&xml)
        .unwrap()
        .contains("<error message=\"timed out"));
}

#[test]
fn a_realtime_scenario_runs_paced_and_takes_its_events() {
    let inst = Instance::new("check-rt");
    // Inverters off (echo-controller without --enable): nothing a late command can trip; the
    // drives' watchdog is kept out with a generous command timeout. Bounded in simulated time.
    let text = r#"name = "realtime"
duration-s = 1.0
clock = "realtime"
command-timeout-ms = 5000.0

[controller]
command = ["echo-controller", "--instance", "{instance}"]

[[event]]
at-s = 0.7
request = "load-mass"
kg = 7000.0

[[expect]]
signal = "load_mass[kg]"
after-s = 0.75
min = 7000.0
max = 7000.0

[[expect]]
key = "counters.commands_received"
min = 1.0

[[expect]]
key = "wakeup_latency_ns.count"
min = 1.0

[[expect]]
no-trips = true
"#;
    let f = write(&inst, "rt.toml", text);
    let out = check(&[s(&f)]);
    let text = stdout(&out);
    assert!(out.status.success(), "{text}\n{}", stderr(&out));
    assert!(text.contains("1 realtime,"), "{text}");
}

#[test]
fn a_python_controller_runs_from_a_scenario() {
    let probe = "import importlib.metadata as m, iceoryx2; print(m.version('iceoryx2'))";
    let ok = Command::new("python3")
        .args(["-c", probe])
        .output()
        .is_ok_and(|o| o.status.success() && stdout(&o).trim() == "0.10.0");
    if !ok {
        let what = "python3 with the iceoryx2 0.10.0 bindings is needed: pip install ./python";
        // Skip on a developer machine, fail under CI (as tests/tests/python.rs).
        if std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false") {
            panic!("{what}");
        }
        eprintln!("SKIPPED: {what}");
        return;
    }
    let inst = Instance::new("check-py");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/python/vf_controller.py");
    // A descheduled Python process must not trip the drive: lockstep results do not depend
    // on timing, so the command timeout can be generous.
    let text = format!(
        r#"name = "python V/f"
duration-s = 0.5
command-timeout-ms = 10000.0

[controller]
python = "{}"
args = ["--instance", "{{instance}}", "--target-speed", "90"]

[[expect]]
key = "counters.commands_on_time"
min = 5000.0
max = 5000.0

[[expect]]
no-trips = true
"#,
        script.display()
    );
    let f = write(&inst, "py.toml", &text);
    let out = check(&[s(&f)]);
    let text = stdout(&out);
    assert!(out.status.success(), "{text}\n{}", stderr(&out));
    assert!(
        text.contains("PASS report counters.commands_on_time in [5000, 5000]: measured 5000"),
        "{text}"
    );
}

/// An echo-controller scenario with `[bench]` (2000 round trips) and `bench` appended to it.
fn bench_scenario(bench: &str) -> String {
    format!(
        r#"name = "bench"
duration-s = 0.1

[controller]
command = ["echo-controller", "--instance", "{{instance}}"]

[[expect]]
no-trips = true

[bench]
round-trips = 2000
{bench}
"#
    )
}

/// The `[bench]` line of `percentile` in `text`, and the µs it measured.
fn bench_line<'a>(text: &'a str, percentile: &str) -> (&'a str, f64) {
    let start = format!("bench controller round trip {percentile} (");
    let line = text
        .lines()
        .map(str::trim)
        .find(|l| l.contains(&start))
        .unwrap_or_else(|| panic!("no {percentile} line in\n{text}"));
    let us = line
        .rsplit("measured ")
        .next()
        .and_then(|v| v.strip_suffix(" µs"))
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no measured µs in `{line}`"));
    (line, us)
}

#[test]
fn a_bench_table_reports_the_controllers_round_trip_percentiles() {
    let inst = Instance::new("check-bench");
    let f = write(&inst, "bench.toml", &bench_scenario(""));
    let xml = inst.path("j.xml");
    let out = check(&[s(&f), "--junit", s(&xml)]);
    let text = stdout(&out);
    assert!(out.status.success(), "{text}\n{}", stderr(&out));
    // Figures without limits are informational; no wall-clock value is asserted but that
    // one was measured (a round trip takes time).
    let mut last = 0.0;
    for p in ["p50", "p99", "p99.9"] {
        let (line, us) = bench_line(&text, p);
        assert!(line.starts_with("INFO "), "{line}");
        assert!(line.contains("1 x 2000 round trips"), "{line}");
        assert!(us > 0.0 && us >= last, "{p} {us} after {last}: {text}");
        last = us;
        let x = std::fs::read_to_string(&xml).unwrap();
        assert!(x.contains(line), "{line}\n{x}");
    }
    assert!(text.contains("1 passed, 0 failed of 1 scenarios"), "{text}");
}

#[test]
fn a_bench_limit_exceeded_fails_with_the_measured_value_in_the_output_and_the_xml() {
    let inst = Instance::new("check-bench-max");
    let f = write(&inst, "slow.toml", &bench_scenario("max-p50-us = 0.001"));
    let xml = inst.path("j.xml");
    let out = check(&[s(&f), "--junit", s(&xml)]);
    let text = stdout(&out);
    assert_eq!(out.status.code(), Some(1), "{text}\n{}", stderr(&out));
    let (line, us) = bench_line(&text, "p50");
    assert!(us > 0.001, "{line}");
    assert_eq!(
        line,
        format!(
            "FAIL bench controller round trip p50 (1 x 2000 round trips, lockstep spin) \
             <= 0.001 µs: measured {us} µs"
        )
    );
    // The others have no limit: reported, not failing.
    assert!(bench_line(&text, "p99").0.starts_with("INFO "), "{text}");
    assert!(text.contains("0 passed, 1 failed of 1 scenarios"), "{text}");
    let x = std::fs::read_to_string(&xml).unwrap();
    assert!(
        x.contains(r#"failures="1""#) && x.contains(r#"errors="0""#),
        "{x}"
    );
    let escaped = line.replace("<=", "&lt;=");
    assert!(
        x.contains(&format!(r#"<failure message="{escaped}""#)),
        "{escaped}\n{x}"
    );
}

#[test]
fn a_controller_crashing_in_the_bench_fails_its_scenario_with_the_reason() {
    let inst = Instance::new("check-bench-crash");
    // The run ends at 0.1 s, before the crash; the bench's plant runs 3000 periods (0.3 s).
    let text = bench_scenario("").replace(
        r#"["echo-controller", "--instance", "{instance}"]"#,
        r#"["dol-controller", "--instance", "{instance}", "--crash-at", "0.25"]"#,
    );
    let f = write(&inst, "crash.toml", &text);
    let xml = inst.path("j.xml");
    let out = check(&[s(&f), "--junit", s(&xml)]);
    let text = stdout(&out);
    assert_eq!(out.status.code(), Some(1), "{text}\n{}", stderr(&out));
    assert!(text.contains("PASS no drive trips"), "{text}");
    assert!(
        text.contains("ERROR bench: the controller answered 1500 of 2000 measured round trips"),
        "{text}"
    );
    let x = std::fs::read_to_string(&xml).unwrap();
    assert!(
        x.contains("<error message=\"bench: the controller answered"),
        "{x}"
    );
}
