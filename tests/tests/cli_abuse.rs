//! Malformed command lines and configurations: every one refused with a message naming what
//! is wrong, no panic, no shared memory taken.

use crane_hil_tests::{bin, instance_files, stderr, Instance};
use std::process::Command;
use std::time::{Duration, Instant};

// ---------------------------------------------------------------------------------------------
// 5. Command line and configuration abuse
// ---------------------------------------------------------------------------------------------

/// Run `crane-plant ARGS`; the failure description if it is not refused cleanly with a message
/// containing every one of `expect`.
fn refused(inst: &mut Instance, args: &[&str], expect: &[&str]) -> Option<String> {
    let mut cmd = Command::new(bin("crane-plant"));
    cmd.args(args);
    let k = inst.spawn("cli", cmd);
    let out = inst.wait(k, Duration::from_secs(30));
    let err = stderr(&out);
    let problem = if out.status.success() {
        Some("exit status 0".to_string())
    } else if out.status.code().is_none() {
        Some(format!("killed by a signal: {:?}", out.status))
    } else if err.contains("panicked") {
        Some("panicked".to_string())
    } else {
        expect
            .iter()
            .find(|e| !err.contains(**e))
            .map(|e| format!("message does not contain {e:?}"))
    };
    problem.map(|p| format!("crane-plant {}: {p}\nstderr: {err}", args.join(" ")))
}

#[test]
fn malformed_command_lines_and_configs_are_refused_with_a_message() {
    let mut inst = Instance::new("cli-abuse");
    let name = inst.name.clone();
    let write = |file: &str, text: &str| {
        let p = inst.path(file);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let unknown_key = write("unknown.toml", "[crane]\nload-mass-kgg = 5000.0\n");
    let negative_mass = write("negative.toml", "[crane]\nload-mass-kg = -5000.0\n");
    let coarse_step = write("dt.toml", "[simulation]\ndt-s = 1e-2\n");
    // 150 µs control period: the 10 kHz carrier of a switching inverter is no whole multiple.
    let odd_period = write(
        "period.toml",
        "[simulation]\ncontrol-period-s = 150e-6\n\
         [slewing-drive]\nencoder-speed-window-s = 1.5e-3\n\
         [derricking-drive]\nencoder-speed-window-s = 1.5e-3\n",
    );
    let missing = inst.path("missing.toml").to_str().unwrap().to_string();
    let serve = |rest: &[&str]| -> Vec<String> {
        let mut v = vec!["serve".to_string(), "--instance".into(), name.clone()];
        v.extend(rest.iter().map(|s| s.to_string()));
        v
    };
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (serve(&["--no-such-option"]), vec!["--no-such-option"]),
        (serve(&["--duration", "-1"]), vec!["'-1'"]),
        (serve(&["--duration=-1"]), vec!["duration", "-1"]),
        (serve(&["--duration", "nan"]), vec!["duration", "NaN"]),
        (
            serve(&["--command-timeout-ms", "0"]),
            vec!["--command-timeout-ms", "0"],
        ),
        (
            serve(&["--poll-margin-us", "20"]),
            vec!["--poll-margin-us", "--wait event"],
        ),
        (
            serve(&[
                "--clock",
                "realtime",
                "--wait",
                "event",
                "--poll-margin-us",
                "20",
            ]),
            vec!["--poll-margin-us", "--clock lockstep"],
        ),
        (
            serve(&["--wait", "event", "--poll-margin-us=-5"]),
            vec!["--poll-margin-us", "-5"],
        ),
        (
            serve(&["--wait", "event", "--poll-margin-us", "inf"]),
            vec!["--poll-margin-us", "inf"],
        ),
        (
            vec!["serve".into(), "--instance".into(), "a/b".into()],
            vec!["instance name", "a/b"],
        ),
        (
            serve(&["--config", &missing]),
            vec!["cannot read config file", "missing.toml"],
        ),
        (
            serve(&["--config", &unknown_key]),
            vec!["unknown.toml", "load-mass-kgg"],
        ),
        (
            serve(&["--config", &negative_mass]),
            vec!["crane.load-mass-kg", "-5000"],
        ),
        (serve(&["--config", &coarse_step]), vec!["dt.toml", "dt-s"]),
        (
            serve(&["--inverter", "pwm"]),
            vec!["--inverter", "average, switching"],
        ),
        (
            serve(&["--config", &odd_period, "--inverter", "switching"]),
            vec!["carrier-frequency-hz", "control-period-s"],
        ),
        (
            vec![
                "simulate".into(),
                "--trace".into(),
                "/nonexistent-dir/x.csv".into(),
            ],
            vec!["/nonexistent-dir/x.csv"],
        ),
        (
            vec!["motor-fit".into(), "--efficiency".into(), "1.5".into()],
            vec!["efficiency", "1.5"],
        ),
    ];
    let started = Instant::now();
    let mut failures = Vec::new();
    for (args, expect) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        failures.extend(refused(&mut inst, &args, expect));
    }
    eprintln!(
        "cli abuse: {} malformed invocations in {:?}",
        cases.len(),
        started.elapsed()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    // A refused serve took nothing: no shared memory of the instance.
    let (shm, _) = instance_files(&name);
    assert!(
        shm.iter().all(|f| f.ends_with("global_mgmt")),
        "refused starts left shared memory: {shm:?}"
    );
}

#[test]
fn serve_refuses_a_command_timeout_too_large_for_a_duration() {
    let mut inst = Instance::new("cli-timeout");
    let name = inst.name.clone();
    // Finite and > 0, so it passes the check, but 1e297 s is no `Duration`.
    let failure = refused(
        &mut inst,
        &[
            "serve",
            "--instance",
            &name,
            "--command-timeout-ms",
            "1e300",
        ],
        &["--command-timeout-ms"],
    );
    assert!(failure.is_none(), "{}", failure.unwrap_or_default());
}
