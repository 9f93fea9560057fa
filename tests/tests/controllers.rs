//! Each example controller against its claim, in lockstep with the paper's crane: real plant
//! and controller processes, figures from the controllers' JSON summaries (which read the
//! plant's published truth) and the plant's JSON report and trace.

use crane_hil_tests::{stderr, stdout, Instance};
use serde_json::Value;
use std::time::Duration;

const LONG: Duration = Duration::from_secs(120);

/// Run `crane-plant serve --duration D` with `controller ARGS --json`; returns the controller's
/// JSON summary and the plant's JSON report.
fn run_pair(
    test: &str,
    duration: &str,
    controller: &str,
    args: &[&str],
) -> (Value, Value, Instance) {
    let mut inst = Instance::new(test);
    let report = inst.path("plant.json");
    let trace = inst.path("plant.csv");
    let plant = inst.spawn_plant(&[
        // Drives must not trip because this shared machine stalled a process for 100 ms.
        "--command-timeout-ms",
        "5000",
        "--duration",
        duration,
        "--report-json",
        report.to_str().unwrap(),
        "--trace",
        trace.to_str().unwrap(),
        "--trace-rate",
        "1000",
    ]);
    let mut all = args.to_vec();
    all.push("--json");
    let c = inst.spawn_controller(controller, &all);
    let co = inst.wait(c, LONG);
    assert!(co.status.success(), "{controller}: {}", stderr(&co));
    let po = inst.wait(plant, LONG);
    assert!(po.status.success(), "plant: {}", stderr(&po));
    let summary: Value = serde_json::from_str(stdout(&co).trim()).expect("controller JSON");
    let text = std::fs::read_to_string(&report).unwrap();
    (summary, serde_json::from_str(&text).unwrap(), inst)
}

fn f(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = &x[*p];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{path:?} missing in {v}"))
}

/// Peak current, torque and power of a drive in a summary.
fn peaks(s: &Value, drive: &str) -> [f64; 3] {
    [
        f(s, &[drive, "peak_current_a"]),
        f(s, &[drive, "peak_torque_nm"]),
        f(s, &[drive, "peak_power_w"]),
    ]
}

/// Columns `time[s]` and `name` of the plant's trace.
fn trace_column(inst: &Instance, name: &str) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(inst.path("plant.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|h| *h == n)
            .unwrap_or_else(|| panic!("{n}"))
    };
    let (ti, wi) = (col("time[s]"), col(name));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (v[ti], v[wi])
        })
        .collect()
}

/// Pendulum period 2π√(H/g) of the default crane [s].
const PENDULUM_S: f64 = 6.345;

/// The drive runs, never tripped, and its motor speed averaged over the last pendulum period
/// (the swinging load modulates the load torque) is within `tol` of the target.
fn assert_running_at(s: &Value, inst: &Instance, drive: &str, target: f64, tol: f64) {
    assert_eq!(s[drive]["tripped"], false, "{drive} tripped: {s}");
    assert_eq!(s[drive]["status"], 1, "{drive} running: {s}");
    assert_eq!(s[drive]["fault"], 0, "{drive} no fault: {s}");
    let column = if drive == "slewing" {
        "slew_speed[rad/s]"
    } else {
        "derrick_speed[rad/s]"
    };
    let samples = trace_column(inst, column);
    let end = samples.last().unwrap().0;
    let window: Vec<f64> = samples
        .iter()
        .filter(|(t, _)| *t > end - PENDULUM_S)
        .map(|s| s.1)
        .collect();
    let mean = window.iter().sum::<f64>() / window.len() as f64;
    eprintln!(
        "{drive}: mean speed over the last pendulum period {mean:.2} rad/s (target {target})"
    );
    assert!(
        (mean - target).abs() <= tol * target,
        "{drive} at {mean} rad/s, target {target}"
    );
}

fn dol_peaks() -> (Value, Value) {
    let (dol, _, _) = run_pair("ctl-dol", "3", "dol-controller", &[]);
    (dol["slewing"].clone(), dol["derricking"].clone())
}

#[test]
fn vf_reaches_target_speed_without_trip_far_below_the_dol_peaks() {
    let (dol_s, dol_d) = dol_peaks();
    let (s, _, inst) = run_pair("ctl-vf", "30", "vf-controller", &[]);
    // V/f with slip compensation: the mean speed within 3 % of the target.
    assert_running_at(&s, &inst, "slewing", 95.0, 0.03);
    assert_running_at(&s, &inst, "derricking", 95.0, 0.03);
    for (drive, dol) in [("slewing", &dol_s), ("derricking", &dol_d)] {
        let ours = peaks(&s, drive);
        let theirs = [
            f(dol, &["peak_current_a"]),
            f(dol, &["peak_torque_nm"]),
            f(dol, &["peak_power_w"]),
        ];
        for (k, name) in ["current", "torque", "power"].iter().enumerate() {
            let ratio = ours[k] / theirs[k];
            assert!(
                ratio < 0.6,
                "{drive} peak {name}: V/f {} vs DOL {} ({ratio:.2})",
                ours[k],
                theirs[k]
            );
        }
    }
}

#[test]
fn vector_control_reaches_target_speed_and_follows_a_speed_step() {
    let (dol_s, dol_d) = dol_peaks();
    let (s, _, inst) = run_pair(
        "ctl-foc",
        "20",
        "foc-controller",
        &[
            "--derricking-speed",
            "60",
            "--step-at",
            "12",
            "--step-speed",
            "90",
        ],
    );
    assert_running_at(&s, &inst, "slewing", 95.0, 0.02);
    assert_running_at(&s, &inst, "derricking", 90.0, 0.02);
    for (drive, dol) in [("slewing", &dol_s), ("derricking", &dol_d)] {
        let ours = peaks(&s, drive);
        assert!(
            ours[0] < 0.6 * f(dol, &["peak_current_a"]),
            "{drive} current {ours:?}"
        );
        assert!(
            ours[1] < 0.6 * f(dol, &["peak_torque_nm"]),
            "{drive} torque {ours:?}"
        );
        assert!(
            ours[2] < 0.6 * f(dol, &["peak_power_w"]),
            "{drive} power {ours:?}"
        );
    }
    // Step 60 → 90 rad/s at 12 s: 10–90 % rise time and overshoot from the plant's trace.
    let samples: Vec<(f64, f64)> = trace_column(&inst, "derrick_speed[rad/s]")
        .into_iter()
        .filter(|(t, _)| *t >= 11.9)
        .collect();
    let w0 = samples.iter().find(|(t, _)| *t >= 11.99).unwrap().1;
    let (lo, hi) = (w0 + 0.1 * (90.0 - w0), w0 + 0.9 * (90.0 - w0));
    let t10 = samples.iter().find(|(_, w)| *w >= lo).unwrap().0;
    let t90 = samples.iter().find(|(_, w)| *w >= hi).unwrap().0;
    let peak = samples.iter().map(|s| s.1).fold(f64::MIN, f64::max);
    let rise = t90 - t10;
    let overshoot = (peak - 90.0) / (90.0 - w0);
    eprintln!(
        "speed step 60->90 rad/s: rise time {rise:.3} s, overshoot {:.1} %",
        overshoot * 100.0
    );
    assert!(rise > 0.05 && rise < 0.6, "rise time {rise} s");
    assert!(overshoot < 0.10, "overshoot {overshoot}");
}

#[test]
fn anti_sway_positioning_ends_at_its_targets_with_little_residual_sway() {
    let args = ["--travel", "10", "--slew", "0.5"];
    let (shaped, _, _) = run_pair("ctl-sway-zvd", "40", "anti-sway-controller", &args);
    let mut plain_args = args.to_vec();
    plain_args.extend(["--shaper", "none"]);
    let (plain, _, _) = run_pair("ctl-sway-none", "40", "anti-sway-controller", &plain_args);
    let x0 = 15.0; // default initial outreach [m]
    for s in [&shaped, &plain] {
        let z = f(s, &["z_m"]);
        assert!((z - (x0 + 10.0)).abs() < 0.05, "trolley at {z} m");
        assert!(f(s, &["slew_error_rad"]).abs() < 0.003, "{s}");
        assert_eq!(s["slewing"]["tripped"], false);
        assert_eq!(s["derricking"]["tripped"], false);
    }
    let (r_shaped, r_plain) = (
        f(&shaped, &["residual_sway_rad"]),
        f(&plain, &["residual_sway_rad"]),
    );
    eprintln!("residual sway after the move: ZVD {r_shaped:.4} rad, plain ramp {r_plain:.4} rad");
    assert!(r_shaped < 0.015, "residual sway {r_shaped} rad");
    assert!(
        r_shaped < 0.2 * r_plain,
        "ZVD {r_shaped} vs plain {r_plain}"
    );
}

#[test]
fn dol_controller_reproduces_the_papers_start_peaks() {
    let (dol, report, _) = run_pair("ctl-dol-peaks", "3", "dol-controller", &[]);
    // The controller sees the states of the control periods; the plant's report samples every
    // plant step: the same peaks within the sampling.
    let c = &report["characteristics"];
    for (ours, plant) in [
        (
            f(&dol, &["derricking", "peak_torque_nm"]),
            f(c, &["derrick_motor_torque_max_nm"]),
        ),
        (
            f(&dol, &["slewing", "peak_torque_nm"]),
            f(c, &["slew_motor_torque_max_nm"]),
        ),
        (
            f(&dol, &["slewing", "peak_power_w"]),
            f(c, &["slew_power_max_w"]),
        ),
    ] {
        assert!(
            ours <= plant * (1.0 + 1e-12) && ours > 0.97 * plant,
            "{ours} vs {plant}"
        );
    }
    // Direct-on-line inrush: several times the rated current (12 A rms = 17 A peak).
    assert!(f(&dol, &["slewing", "peak_current_a"]) > 3.0 * 17.0);
}
