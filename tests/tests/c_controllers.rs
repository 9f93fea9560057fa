//! The C and C++ example controllers (`examples/c`, `examples/cpp`, built by their Makefiles
//! against libcrane_hil) as real processes against `crane-plant serve`: the C ABI of the SDK
//! end to end.
//!
//! Needs `make` and the C and C++ compilers (`cc`, `c++`); without them each test prints
//! SKIPPED and returns.

use crane_controller_sdk::wire::plant_to_controller::{fault, status};
use crane_hil_tests::{
    assert_identical_traces, bin_dir, read_json, simulate_reference, stderr, stdout,
    wait_for_state, Instance,
};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

/// Upper bound of any wait on a child: only a hang comes near it.
const LONG: Duration = Duration::from_secs(300);

const EXAMPLES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples");

/// Where the dev-dependency build of crane-controller-ffi puts libcrane_hil (always current
/// when this test runs; `target/release/` itself is refreshed only by building the ffi package).
fn lib_dir() -> PathBuf {
    bin_dir().join("deps")
}

fn have(tool: &str) -> bool {
    Command::new(tool).arg("--version").output().is_ok()
}

/// Run the examples' Makefile in `dir` with `BUILD=build` and extra variables.
fn make(dir: &str, build: &Path, vars: &[&str]) -> std::process::Output {
    Command::new("make")
        .arg("-C")
        .arg(Path::new(EXAMPLES).join(dir))
        .arg(format!("BUILD={}", build.display()))
        .arg(format!("CRANE_LIB_DIR={}", lib_dir().display()))
        .args(vars)
        .output()
        .expect("make runs")
}

/// The C and C++ programs, built once per test process into target/release/c-examples (never
/// into the source tree); `None` (after printing SKIPPED) without make, cc or c++.
fn c_programs() -> Option<&'static Path> {
    static BUILT: OnceLock<Option<PathBuf>> = OnceLock::new();
    BUILT
        .get_or_init(|| {
            if !have("make") || !have("cc") || !have("c++") {
                eprintln!(
                    "SKIPPED: the C/C++ example tests need `make`, `cc` and `c++` (apt-get install make g++)"
                );
                return None;
            }
            let build = bin_dir().join("c-examples");
            for dir in ["c", "cpp"] {
                let out = make(dir, &build, &[]);
                assert!(
                    out.status.success(),
                    "make -C examples/{dir} failed:\n{}\n{}",
                    stdout(&out),
                    stderr(&out)
                );
            }
            Some(build)
        })
        .as_deref()
}

fn c_bin(dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    assert!(p.exists(), "{} was not built", p.display());
    p
}

/// Start a C controller of `dir` on the instance.
fn spawn_c(inst: &mut Instance, dir: &Path, name: &str, args: &[&str]) -> usize {
    let mut cmd = Command::new(c_bin(dir, name));
    cmd.arg("--instance").arg(&inst.name).args(args);
    uses_its_rpath(&mut cmd);
    inst.spawn(name, cmd)
}

/// `cargo test` sets LD_LIBRARY_PATH (target/release first), which wins over a program's
/// rpath: without this a C program could load a stale target/release/libcrane_hil.so instead
/// of the one it was linked with.
fn uses_its_rpath(cmd: &mut Command) {
    cmd.env_remove("LD_LIBRARY_PATH");
}

fn json_line(out: &std::process::Output) -> serde_json::Value {
    let text = stdout(out);
    let line = text.lines().last().unwrap_or_default();
    serde_json::from_str(line).unwrap_or_else(|e| panic!("controller JSON ({e}): {text}"))
}

/// The files of an example's source directory (to check a build left nothing there).
fn source_files(dir: &str) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(Path::new(EXAMPLES).join(dir))
        .expect("examples dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn makefile_builds_shared_and_static_programs_outside_the_source_tree() {
    if !have("make") || !have("cc") || !have("c++") {
        eprintln!("SKIPPED: needs `make`, `cc` and `c++`");
        return;
    }
    let before = (source_files("c"), source_files("cpp"));
    let tmp = std::env::temp_dir().join(format!("crane-hil-c-build-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    for link in ["shared", "static"] {
        let build = tmp.join(link);
        let out = make("c", &build, &[&format!("LINK={link}")]);
        assert!(out.status.success(), "LINK={link}: {}", stderr(&out));
        let out = make("cpp", &build, &[&format!("LINK={link}")]);
        assert!(out.status.success(), "C++ LINK={link}: {}", stderr(&out));
        for program in ["crane-c-loop", "crane-c-firmware", "crane-cpp-foc"] {
            // Each program runs (prints its usage) with the library it was linked with.
            let mut help = Command::new(c_bin(&build, program));
            uses_its_rpath(&mut help);
            let help = help.arg("--help").output().expect("runs");
            assert!(stdout(&help).contains("--instance"), "{program} {link}");
        }
    }
    // A bad LINK value is refused by name.
    let bad = make("c", &tmp.join("bad"), &["LINK=dynamic"]);
    assert!(!bad.status.success());
    assert!(
        stderr(&bad).contains("LINK is shared or static"),
        "{}",
        stderr(&bad)
    );
    assert_eq!(
        (source_files("c"), source_files("cpp")),
        before,
        "the build wrote into the source tree"
    );
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn lockstep_c_dol_reproduces_simulate_bit_for_bit() {
    let Some(dir) = c_programs() else { return };
    let mut inst = Instance::new("c-dol-bitwise");
    let (sim_trace, sim_report) = simulate_reference(&inst, 1.0);
    let (plant, hil_trace, hil_report) =
        inst.spawn_traced_plant("1.0", &["--command-timeout-ms", "5000"]);
    let ctrl = spawn_c(&mut inst, dir, "crane-c-loop", &["--mode", "dol", "--json"]);
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "C controller: {}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
    let s = json_line(&c);
    assert_eq!(s["stop_reason"], "plant-stopped", "{s}");
    assert_eq!(s["periods"], 10_000, "{s}");

    // Every plant step of both runs, printed with round-trip precision, is identical.
    let a = assert_identical_traces(&sim_trace, &hil_trace);
    assert_eq!(a.lines().count(), 20_001 + 1, "header + every step");
    let (rs, rh) = (read_json(&sim_report), read_json(&hil_report));
    assert_eq!(rs["characteristics"], rh["characteristics"]);
    assert_eq!(rs["energy"], rh["energy"]);
    assert_eq!(rh["counters"]["commands_on_time"], 10_000);
    assert_eq!(rh["counters"]["stale_commands"], 0);
}

/// One lockstep run of `duration_s` traced at every step; returns the trace.
fn lockstep_trace(
    inst: &mut Instance,
    file: &str,
    duration_s: &str,
    start: impl FnOnce(&mut Instance) -> usize,
) -> PathBuf {
    let trace = inst.path(file);
    let plant = inst.spawn_plant(&[
        "--command-timeout-ms",
        "5000",
        "--duration",
        duration_s,
        "--trace-rate",
        "20000",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    let ctrl = start(inst);
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "controller: {}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
    trace
}

#[test]
fn c_vf_through_the_firmware_runner_reproduces_the_rust_vf_controller_bit_for_bit() {
    let Some(dir) = c_programs() else { return };
    let mut inst = Instance::new("c-vf-bitwise");
    // 1.5 s: ramps, slip compensation off (the ramps have not arrived), PWM angle wrap.
    let rust = lockstep_trace(&mut inst, "rust.csv", "1.5", |i| {
        i.spawn_controller("vf-controller", &["--derricking-ramp", "1"])
    });
    let c = lockstep_trace(&mut inst, "c.csv", "1.5", |i| {
        spawn_c(i, dir, "crane-c-firmware", &["--derricking-ramp", "1"])
    });
    let text = assert_identical_traces(&rust, &c);
    assert_eq!(text.lines().count(), 30_001 + 1);
}

#[test]
fn cpp_vector_control_over_the_raii_wrapper_reproduces_the_rust_foc_controller_bit_for_bit() {
    let Some(dir) = c_programs() else { return };
    let mut inst = Instance::new("cpp-foc-bitwise");
    // 1 s: magnetising (0.25 s), then the speed ramps under current, flux and speed loops.
    let rust = lockstep_trace(&mut inst, "rust.csv", "1.0", |i| {
        i.spawn_controller("foc-controller", &[])
    });
    let cpp = lockstep_trace(&mut inst, "cpp.csv", "1.0", |i| {
        spawn_c(i, dir, "crane-cpp-foc", &[])
    });
    let text = assert_identical_traces(&rust, &cpp);
    assert_eq!(text.lines().count(), 20_001 + 1);
}

#[test]
fn realtime_c_vf_runs_without_trips() {
    let Some(dir) = c_programs() else { return };
    let mut inst = Instance::new("c-vf-realtime");
    let report = inst.path("rt.json");
    // Bounded in simulated time (a loaded machine skips periods and takes longer); a generous
    // command timeout keeps a descheduled controller from tripping the drives: the test is
    // about the C path, not this machine's latency.
    let plant = inst.spawn_plant(&[
        "--clock",
        "realtime",
        "--duration",
        "3.0",
        "--command-timeout-ms",
        "2000",
        "--report-json",
        report.to_str().unwrap(),
    ]);
    let ctrl = spawn_c(&mut inst, dir, "crane-c-firmware", &["--json"]);
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "C controller: {}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
    let s = json_line(&c);
    assert_eq!(s["stop_reason"], "plant-stopped", "{s}");
    for drive in ["slewing", "derricking"] {
        let d = &s[drive];
        assert_eq!(d["tripped"], false, "{drive}: {s}");
        assert_eq!(d["status"], status::RUNNING, "{drive}: {s}");
        assert_eq!(d["fault"], fault::NONE, "{drive}: {s}");
        // The inverter drove current. (How far the ramp got depends on how many periods this
        // machine let the controller answer: the ramp advances one period per answered state.)
        assert!(d["peak_current_a"].as_f64().unwrap() > 1.0, "{drive}: {s}");
    }
    let r = read_json(&report);
    assert_eq!(r["counters"]["command_timeouts"], 0, "{r}");
    assert!(
        r["counters"]["commands_received"].as_u64().unwrap() > 0,
        "{r}"
    );
}

#[test]
fn a_second_c_controller_is_refused_with_a_clear_error() {
    let Some(dir) = c_programs() else { return };
    let mut inst = Instance::new("c-second");
    let plant = inst.spawn_plant(&["--duration", "3"]);
    let first = spawn_c(&mut inst, dir, "crane-c-loop", &["--mode", "dol"]);
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| s.timing.commands_on_time > 100).expect("first runs");
    let second = spawn_c(&mut inst, dir, "crane-c-firmware", &[]);
    let out = inst.wait(second, LONG);
    assert_eq!(out.status.code(), Some(1));
    let msg = stderr(&out);
    assert!(
        msg.contains("CRANE_STATUS_ALREADY_CONTROLLED")
            && msg.contains("already controlled")
            && msg.contains(&inst.name),
        "{msg}"
    );
    let c = inst.wait(first, LONG);
    assert!(
        c.status.success(),
        "first controller undisturbed: {}",
        stderr(&c)
    );
    let p = inst.wait(plant, LONG);
    assert!(p.status.success());
    let summary = stdout(&p);
    assert!(
        summary.contains("0 stale") && summary.contains("0 missing"),
        "{summary}"
    );
}

#[test]
fn a_sigkilled_c_controller_trips_the_drives() {
    let Some(dir) = c_programs() else { return };
    let mut inst = Instance::new("c-killed");
    let plant = inst.spawn_plant(&["--command-timeout-ms", "100"]);
    let ctrl = spawn_c(&mut inst, dir, "crane-c-loop", &["--mode", "dol"]);
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| {
        s.slewing.status == status::RUNNING && s.derricking.status == status::RUNNING
    })
    .expect("drives running under the C controller");
    inst.kill(ctrl);
    let tripped = wait_for_state(&obs, LONG, |s| {
        s.slewing.status == status::TRIPPED && s.derricking.status == status::TRIPPED
    })
    .expect("both drives tripped after the C controller died");
    assert_eq!(tripped.slewing.fault, fault::COMMAND_TIMEOUT);
    assert_eq!(tripped.derricking.fault, fault::COMMAND_TIMEOUT);
    assert!(inst.running(plant), "the plant outlives its controller");
    // Another C controller takes over (the dead one's publisher is cleaned up).
    let again = spawn_c(&mut inst, dir, "crane-c-firmware", &["--mode", "dol"]);
    wait_for_state(&obs, LONG, |s| {
        s.slewing.status == status::RUNNING && s.slewing.fault == fault::NONE
    })
    .expect("a new C controller took over");
    inst.kill(again);
}

#[test]
fn the_c_api_reports_errors_by_code_and_message_and_drives_the_control_service() {
    if !have("cc") {
        eprintln!("SKIPPED: needs `cc`");
        return;
    }
    let mut inst = Instance::new("c-api");
    let program = inst.path("api_test");
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("c/api_test.c");
    let include = Path::new(env!("CARGO_MANIFEST_DIR")).join("../controller-sdk/ffi/include");
    let out = Command::new("cc")
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I"])
        .arg(&include)
        .arg(&source)
        .arg("-o")
        .arg(&program)
        .arg(format!("-L{}", lib_dir().display()))
        .args([
            "-lcrane_hil",
            &format!("-Wl,-rpath,{}", lib_dir().display()),
            "-lm",
        ])
        .output()
        .expect("cc runs");
    assert!(out.status.success(), "cc api_test.c: {}", stderr(&out));
    // Realtime, so that the plant advances (and answers control requests) whoever commands it;
    // the long command timeout keeps the drives from tripping meanwhile.
    inst.spawn_plant(&["--clock", "realtime", "--command-timeout-ms", "60000"]);
    let mut cmd = Command::new(&program);
    cmd.arg(&inst.name);
    uses_its_rpath(&mut cmd);
    let k = inst.spawn("api_test", cmd);
    let out = inst.wait(k, LONG);
    assert!(
        out.status.success() && stdout(&out).contains("api test passed"),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
}

#[test]
fn c_controller_in_event_wait_mode_sleeps_on_states_and_notifies_its_commands() {
    let Some(dir) = c_programs() else { return };
    let mut inst = Instance::new("c-event");
    let (trace, report) = (inst.path("ev.csv"), inst.path("ev.json"));
    let (sim_trace, _) = simulate_reference(&inst, 0.5);
    // In event mode the plant sleeps until the command's notification: a C controller that
    // did not notify would leave every period to the command timeout (and trip).
    let plant = inst.spawn_plant(&[
        "--wait",
        "event",
        "--duration",
        "0.5",
        "--command-timeout-ms",
        "5000",
        "--trace-rate",
        "20000",
        "--trace",
        trace.to_str().unwrap(),
        "--report-json",
        report.to_str().unwrap(),
    ]);
    let ctrl = spawn_c(&mut inst, dir, "crane-c-firmware", &["--mode", "dol"]);
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "C controller: {}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
    assert_eq!(read_json(&report)["counters"]["commands_on_time"], 5000);
    assert_identical_traces(&sim_trace, &trace);
}
