//! Timing instrumentation, checked without wall-clock figures: the realtime overruns are
//! charged to their cause (a controller that answers after the command window makes the
//! plant's overruns the controller's), and `bench latency` runs and writes its JSON keys.

use crane_hil_tests::{bin, read_json, stderr, Instance};
use std::process::Command;
use std::time::Duration;

const LONG: Duration = Duration::from_secs(300);

/// 20 plant steps of 5 µs per 100 µs control period: about 10 µs of work after the command
/// window closes, more than the 5 µs that a window of 0.95 leaves.
const HEAVY_PERIOD: &str = "[simulation]\ndt-s = 5e-6\ncontrol-period-s = 1e-4\n";

#[test]
fn a_controller_that_answers_after_the_window_is_charged_with_the_overruns() {
    let mut inst = Instance::new("overrun-cause");
    let config = inst.path("heavy.toml");
    std::fs::write(&config, HEAVY_PERIOD).unwrap();
    let report = inst.path("r.json");
    // 0.3 s of simulated time: 3000 periods, however long the loaded machine takes for them.
    let plant = inst.spawn_plant(&[
        "--clock",
        "realtime",
        "--duration",
        "0.3",
        "--command-window",
        "0.95",
        "--config",
        config.to_str().unwrap(),
        "--report-json",
        report.to_str().unwrap(),
    ]);
    // Answers each state 150 µs after receiving it: never inside the window.
    let ctrl = inst.spawn_controller("echo-controller", &["--busy-us", "150"]);
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
    let _ = inst.wait(ctrl, LONG);
    let r = read_json(&report);
    let c = &r["counters"];
    let n = |k: &str| c[k].as_u64().unwrap_or_else(|| panic!("{k} missing: {c}"));
    let (late, work, waited) = (
        n("overruns_woken_late"),
        n("overruns_work_too_long"),
        n("overruns_waited_for_command"),
    );
    assert_eq!(late + work + waited, n("deadline_overruns"), "{c}");
    // Every period the plant waits out the window (95 µs) and then needs more than the 5 µs
    // left: most of the ~3000 periods overrun, and waiting is their largest share. (How many
    // exactly depends on the machine's load; the cause of most does not.)
    assert!(
        waited >= 300 && waited > late + work,
        "overruns: {late} woken late, {work} work too long, {waited} waited for the command"
    );
}

#[test]
fn bench_latency_runs_with_repeats_and_writes_its_json() {
    let mut inst = Instance::new("bench-smoke");
    let json = inst.path("bench.json");
    let two_cpus = std::thread::available_parallelism().map_or(1, |n| n.get()) >= 2;
    let modes = if two_cpus {
        "cache_line,iceoryx2_raw,plant_spin"
    } else {
        println!("1 CPU: cache_line (two pinned threads) left out");
        "iceoryx2_raw,plant_spin"
    };
    let echo = bin("echo-controller");
    let mut cmd = Command::new(bin("crane-plant"));
    cmd.arg("bench")
        .arg("--json")
        .arg(&json)
        .args([
            "latency", "--repeat", "2", "--count", "300", "--modes", modes,
        ])
        .arg("--controller")
        .arg(&echo)
        .args(["--instance", "{instance}"]);
    let b = inst.spawn("bench", cmd);
    let out = inst.wait(b, LONG);
    assert!(out.status.success(), "bench: {}", stderr(&out));
    let v = read_json(&json);
    let l = &v["latency"];
    assert_eq!(l["repeat"], 2);
    assert_eq!(l["repeats"].as_array().map(Vec::len), Some(2));
    for mode in ["iceoryx2_raw", "plant_spin", "controller"] {
        for key in ["p50_ns", "p99_ns", "p999_ns", "max_ns"] {
            assert!(l[mode][key].as_f64().is_some(), "latency.{mode}.{key}: {l}");
        }
        assert_eq!(l[mode]["count"], 300, "{mode}");
        assert_eq!(l["repeats"][1][mode]["count"], 300, "{mode}");
    }
    let phases = &l["repeats"][0]["plant_spin"]["phases"];
    assert!(
        phases["to_controller_send_ns"]["p50_ns"].as_u64().is_some(),
        "{phases}"
    );
    let ratio = &l["ratios"]["plant_spin/iceoryx2_raw"]["p50"];
    assert_eq!(ratio["each"].as_array().map(Vec::len), Some(2), "{ratio}");
    assert!(ratio["median"].as_f64().is_some(), "{ratio}");
    assert!(l["goals"]["p999"]["met"].is_boolean(), "{l}");
    if two_cpus {
        assert!(l["cache_line"]["p50_ns"].as_f64().is_some(), "{l}");
        assert!(l["ratios"]["iceoryx2_raw/cache_line"].is_object(), "{l}");
    }
}
