//! The HIL path with real processes: plant (`crane-plant serve`) and controllers on one
//! iceoryx2 instance per test.

use crane_controller_sdk::prelude::*;
use crane_controller_sdk::wire::plant_to_controller::{command_flags, fault, status};
use crane_hil_tests::{
    assert_identical_traces, bin, read_json, replay, simulate_reference, stderr, stdout,
    wait_for_state, Instance,
};
use std::process::Command;
use std::time::{Duration, Instant};

/// Upper bound of any wait on a child: only a hang comes near it (a realtime run on a loaded
/// machine skips missed periods, so its wall time can be many times its simulated time).
const LONG: Duration = Duration::from_secs(300);

fn json(path: &std::path::Path) -> serde_json::Value {
    read_json(path)
}

#[test]
fn lockstep_dol_through_the_hil_path_reproduces_simulate_bit_for_bit() {
    let mut inst = Instance::new("dol-bitwise");
    let (sim_trace, sim_report) = simulate_reference(&inst, 1.0);
    let (plant, hil_trace, hil_report) =
        inst.spawn_traced_plant("1.0", &["--command-timeout-ms", "5000"]);
    let ctrl = inst.spawn_controller("dol-controller", &[]);
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "controller: {}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));

    // Every plant step of both runs, printed with round-trip precision, is identical.
    let a = assert_identical_traces(&sim_trace, &hil_trace);
    assert_eq!(a.lines().count(), 20_001 + 1, "header + every step");
    let (rs, rh) = (json(&sim_report), json(&hil_report));
    assert_eq!(rs["characteristics"], rh["characteristics"]);
    assert_eq!(rs["energy"], rh["energy"]);
    assert_eq!(rs["steps"], rh["steps"]);
    assert_eq!(rh["counters"]["commands_on_time"], 10_000);
    assert_eq!(rh["counters"]["stale_commands"], 0);
}

#[test]
fn killed_controller_trips_and_brakes_the_drives_and_a_new_one_takes_over() {
    let mut inst = Instance::new("kill-ctrl");
    let plant = inst.spawn_plant(&["--command-timeout-ms", "100"]);
    let ctrl = inst.spawn_controller("dol-controller", &[]);
    let obs = inst.observer(LONG);
    let running = wait_for_state(&obs, LONG, |s| {
        s.slewing.status == status::RUNNING && s.sim_time_s > 0.2
    })
    .expect("drives running under the first controller");
    inst.kill(ctrl);
    let killed_at = Instant::now();
    let tripped = wait_for_state(&obs, Duration::from_secs(10), |s| {
        s.slewing.status == status::TRIPPED && s.derricking.status == status::TRIPPED
    })
    .expect("both drives tripped after the controller died");
    let waited = killed_at.elapsed();
    assert_eq!(tripped.slewing.fault, fault::COMMAND_TIMEOUT);
    assert_eq!(tripped.derricking.fault, fault::COMMAND_TIMEOUT);
    assert!(tripped.timing.command_timeouts >= 2);
    // Reported within the timeout, with a generous margin for a loaded machine.
    assert!(waited < Duration::from_secs(3), "tripped after {waited:?}");
    // The orphaned plant keeps running (at real-time pace) with the inverters off: the stator
    // current decays to zero and the brakes slow the motors down.
    let later = wait_for_state(&obs, Duration::from_secs(20), |s| {
        s.sim_time_s > tripped.sim_time_s + 0.5
    })
    .expect("plant keeps advancing");
    assert!(inst.running(plant), "plant alive");
    for d in [&later.slewing, &later.derricking] {
        let i = d.i_alpha_a.hypot(d.i_beta_a);
        assert!(i < 1e-3, "stator current decayed: {i} A");
        assert!(d.torque_nm.abs() < 1e-3, "no motor torque: {}", d.torque_nm);
        assert_eq!(d.status, status::TRIPPED);
    }
    assert!(
        later.derricking.rotor_speed_rad_s.abs() < tripped.derricking.rotor_speed_rad_s.abs(),
        "brake slows the derricking motor: {} -> {}",
        tripped.derricking.rotor_speed_rad_s,
        later.derricking.rotor_speed_rad_s
    );

    // A restarted controller takes over: the drives run again and the fault clears.
    let ctrl2 = inst.spawn_controller("dol-controller", &[]);
    let resumed = wait_for_state(&obs, LONG, |s| {
        s.slewing.status == status::RUNNING && s.derricking.status == status::RUNNING
    })
    .expect("new controller took over");
    assert_eq!(resumed.slewing.fault, fault::NONE);
    assert!(resumed.timing.commands_on_time > running.timing.commands_on_time);
    inst.kill(ctrl2);
    inst.terminate(plant);
    let out = inst.wait(plant, LONG);
    assert!(
        out.status.success(),
        "plant stops cleanly on SIGTERM: {}",
        stderr(&out)
    );
    assert!(stdout(&out).contains("served"), "final report printed");
}

#[test]
fn a_second_controller_is_refused_and_does_not_disturb_the_first() {
    let mut inst = Instance::new("second-ctrl");
    let plant = inst.spawn_plant(&["--duration", "3"]);
    let first = inst.spawn_controller("dol-controller", &[]);
    let obs = inst.observer(LONG);
    let before = wait_for_state(&obs, LONG, |s| s.timing.commands_on_time > 100).unwrap();
    let second = inst.spawn_controller("dol-controller", &[]);
    let out = inst.wait(second, LONG);
    assert!(!out.status.success());
    let msg = stderr(&out);
    assert!(
        msg.contains("already controlled") && msg.contains(&inst.name),
        "{msg}"
    );
    let c = inst.wait(first, LONG);
    assert!(c.status.success(), "{}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success());
    let after = stdout(&p);
    assert!(
        after.contains("0 stale") && after.contains("0 missing"),
        "{after}"
    );
    assert!(before.timing.stale_commands == 0);
}

#[test]
fn a_killed_plant_is_reported_to_the_controller_and_a_restarted_plant_starts_clean() {
    let mut inst = Instance::new("kill-plant");
    let plant = inst.spawn_plant(&[]);
    let ctrl = inst.spawn_controller("dol-controller", &["--state-timeout-ms", "300"]);
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| s.timing.commands_on_time > 100).expect("running");
    drop(obs);
    inst.kill(plant);
    let killed_at = Instant::now();
    let out = inst.wait(ctrl, Duration::from_secs(20));
    let waited = killed_at.elapsed();
    assert!(!out.status.success());
    let msg = stderr(&out);
    assert!(msg.contains("gone"), "{msg}");
    assert!(waited < Duration::from_secs(5), "reported after {waited:?}");

    // Stale resources of the crashed plant do not block the next start.
    let plant2 = inst.spawn_plant(&["--duration", "0.5"]);
    let ctrl2 = inst.spawn_controller("dol-controller", &[]);
    let c = inst.wait(ctrl2, LONG);
    assert!(c.status.success(), "{}", stderr(&c));
    let p = inst.wait(plant2, LONG);
    assert!(p.status.success(), "{}", stderr(&p));
    assert!(stdout(&p).contains("5000 on time"), "{}", stdout(&p));
}

#[test]
fn nan_and_oversized_commands_are_counted_and_never_reach_the_model() {
    let mut inst = Instance::new("bad-commands");
    let plant = inst.spawn_plant(&["--duration", "0.2"]);
    let conn = inst.connect(Role::Controller, LONG);
    let limit = conn.info().slewing.voltage_limit_v;
    let last;
    let mut sent = 0u64;
    loop {
        let st = match conn.receive(Duration::from_secs(10)) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        if st.plant_flags & crane_controller_sdk::wire::plant_to_controller::plant_flags::FINAL != 0
        {
            last = Some(st);
            break;
        }
        // Alternate: NaN on slewing, 1e6 V on derricking; infinity; sane values.
        let k = st.period_index % 3;
        let (s, d) = match k {
            0 => (
                DriveCommand::enabled(f64::NAN, 0.0),
                DriveCommand::enabled(1e6, -1e6),
            ),
            1 => (
                DriveCommand::enabled(f64::INFINITY, 1.0),
                DriveCommand::enabled(0.0, 5e3),
            ),
            _ => (
                DriveCommand::enabled(100.0, 0.0),
                DriveCommand::enabled(100.0, 0.0),
            ),
        };
        let cmd = ControllerCommand {
            answers_period: st.period_index,
            send_monotonic_ns: 0,
            slewing: s,
            derricking: d,
        };
        conn.send(&cmd).unwrap();
        sent += 1;
        if k == 1 && st.period_index > 3 {
            // The previous period's derricking command (1e6) was clamped to the limit.
            let u = st.derricking.u_alpha_v.hypot(st.derricking.u_beta_v);
            assert!(u <= limit * (1.0 + 1e-12), "applied {u} V > limit {limit}");
            assert_ne!(st.derricking.command_flags & command_flags::CLAMPED, 0);
            assert_ne!(st.slewing.command_flags & command_flags::REJECTED, 0);
        }
        for v in [
            st.slewing.i_alpha_a,
            st.slewing.u_alpha_v,
            st.derricking.torque_nm,
            st.crane.x_m,
        ] {
            assert!(v.is_finite());
        }
    }
    let st = last.unwrap();
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "{}", stderr(&p));
    // Two non-finite slewing commands per three periods, two oversized derricking ones.
    let periods = sent;
    let expect_rejected = (0..periods).filter(|k| k % 3 != 2).count() as u64;
    assert_eq!(st.timing.rejected_commands, expect_rejected);
    assert_eq!(st.timing.clamped_commands, expect_rejected);
    assert_eq!(
        st.slewing.status,
        status::RUNNING,
        "rejections do not trip the drive"
    );
}

#[test]
fn controller_reports_plant_not_running_by_name() {
    let mut inst = Instance::new("no-plant");
    let c = inst.spawn_controller("dol-controller", &["--connect-timeout-ms", "200"]);
    let out = inst.wait(c, LONG);
    assert!(!out.status.success());
    let msg = stderr(&out);
    assert!(
        msg.contains("no plant is running") && msg.contains(&inst.name),
        "{msg}"
    );
}

#[test]
fn realtime_mode_runs_paced_and_counts_its_commands() {
    let mut inst = Instance::new("realtime");
    let report = inst.path("rt.json");
    let plant = inst.spawn_plant(&[
        "--clock",
        "realtime",
        "--duration",
        "1.0",
        "--report-json",
        report.to_str().unwrap(),
    ]);
    let ctrl = inst.spawn_controller("echo-controller", &[]);
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "{}", stderr(&p));
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "{}", stderr(&c));
    let r = json(&report);
    let wall = r["wall_s"].as_f64().unwrap();
    // Paced by the wall clock: 1 s simulated takes about 1 s (never much less).
    assert!(wall > 0.95, "realtime ran faster than real time: {wall}");
    assert_eq!(r["steps"], 20_000);
    let on_time = r["counters"]["commands_on_time"].as_u64().unwrap();
    let missing = r["counters"]["missing_commands"].as_u64().unwrap();
    assert!(on_time > 0, "{r}");
    assert!(on_time + missing <= 10_000, "each period counted once: {r}");
    assert!(r["wakeup_latency_ns"]["count"].as_u64().unwrap() >= 10_000);
}

#[test]
fn demo_runs_plant_and_vf_controller_and_ends_cleanly() {
    let mut inst = Instance::new("demo");
    let mut cmd = Command::new(bin("crane-plant"));
    cmd.args(["demo", "--duration", "3", "--instance", &inst.name.clone()]);
    let k = inst.spawn("demo", cmd);
    let out = inst.wait(k, LONG);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains("30000 on time") && text.contains("0 missing"),
        "{text}"
    );
    assert!(
        text.contains("Table 1") && text.contains("demo: done"),
        "{text}"
    );
    // Table 1 of the direct-on-line start beside the V/f run: the soft start's peak motor
    // torque and power are well below the direct-on-line inrush; the paper's copy error is
    // marked, not compared.
    assert!(
        text.contains("DOL (simulate)") && text.contains("V/f (this demo)"),
        "{text}"
    );
    let row = |label: &str| -> (f64, f64, String) {
        let line = text
            .lines()
            .find(|l| l.starts_with(label))
            .unwrap_or_else(|| panic!("no row {label:?} in {text}"));
        let cells: Vec<&str> = line[label.len()..].split_whitespace().collect();
        let num = |s: &str| {
            s.parse::<f64>()
                .unwrap_or_else(|_| panic!("{s:?} in {line}"))
        };
        (num(cells[1]), num(cells[2]), cells[3..].join(" "))
    };
    let (dol, vf, paper) = row("max torque, derricking motor");
    assert!(vf < 0.7 * dol, "V/f {vf} N·m vs DOL {dol} N·m");
    assert!(
        paper.starts_with('—') && paper.contains("copy error"),
        "{paper}"
    );
    let (dol, vf, paper) = row("max power, derricking motor");
    assert!(vf < 0.7 * dol, "V/f {vf} W vs DOL {dol} W");
    assert_eq!(paper, "23889");
    // The demo removed its instance's shared memory.
    let prefix = crane_controller_sdk::wire::instance_prefix(&inst.name);
    let left: Vec<_> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .collect();
    assert!(left.is_empty(), "shared memory left behind: {left:?}");
}

#[test]
fn replay_of_a_recorded_run_reproduces_it_bit_for_bit() {
    let mut inst = Instance::new("replay");
    let (rec, hil_trace, hil_report) = (
        inst.path("run.rec"),
        inst.path("hil.csv"),
        inst.path("hil.json"),
    );
    let (re_trace, re_report) = (inst.path("replay.csv"), inst.path("replay.json"));
    // The controller stops at 1 s; the plant trips the drives on the timeout and runs on
    // orphaned to 2 s: the record holds commands, missing periods and trips.
    let plant = inst.spawn_plant(&[
        "--duration",
        "2.0",
        "--command-timeout-ms",
        "50",
        "--trace-rate",
        "20000",
        "--trace",
        hil_trace.to_str().unwrap(),
        "--report-json",
        hil_report.to_str().unwrap(),
        "--record",
        rec.to_str().unwrap(),
    ]);
    let ctrl = inst.spawn_controller("foc-controller", &["--until", "1.0"]);
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "{}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "{}", stderr(&p));
    let hil = json(&hil_report);
    assert!(
        hil["counters"]["command_timeouts"].as_u64().unwrap() >= 2,
        "{hil}"
    );
    assert!(
        hil["counters"]["missing_commands"].as_u64().unwrap() > 0,
        "{hil}"
    );

    replay(&rec, &re_trace, &re_report);
    let a = assert_identical_traces(&hil_trace, &re_trace);
    assert_eq!(a.lines().count(), 40_002);
    let re = json(&re_report);
    assert_eq!(hil["characteristics"], re["characteristics"]);
    assert_eq!(hil["energy"], re["energy"]);
}

#[test]
fn monitor_attaches_and_detaches_without_disturbing_the_plant() {
    let mut inst = Instance::new("monitor");
    let (report, sim_report) = (inst.path("hil.json"), inst.path("sim.json"));
    let sim = Command::new(bin("crane-plant"))
        .args(["simulate", "--duration", "3"])
        .arg("--report-json")
        .arg(&sim_report)
        .output()
        .unwrap();
    assert!(sim.status.success());
    // The monitor attaches while the run is on and leaves before (or at) its end.
    let plant = inst.spawn_plant(&[
        "--duration",
        "3",
        "--command-timeout-ms",
        "5000",
        "--report-json",
        report.to_str().unwrap(),
    ]);
    let ctrl = inst.spawn_controller("dol-controller", &[]);
    let mut cmd = Command::new(bin("crane-plant"));
    cmd.args([
        "monitor",
        "--instance",
        &inst.name.clone(),
        "--updates",
        "3",
        "--interval-ms",
        "20",
    ]);
    let mon = inst.spawn("monitor", cmd);
    let m = inst.wait(mon, LONG);
    assert!(m.status.success(), "{}", stderr(&m));
    let view = stdout(&m);
    assert!(
        view.contains("slewing") && view.contains("derricking") && view.contains("commands:"),
        "{view}"
    );
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success());
    let p = inst.wait(plant, LONG);
    assert!(p.status.success());
    let (hil, sim) = (json(&report), json(&sim_report));
    // Undisturbed: every period answered on time, and the trajectory is the offline one.
    assert_eq!(hil["counters"]["commands_on_time"], 30_000);
    assert_eq!(hil["counters"]["stale_commands"], 0);
    assert_eq!(hil["characteristics"], sim["characteristics"]);
    assert_eq!(hil["energy"], sim["energy"]);
}

/// A 0.5 s lockstep run of `dol-controller` against a plant with `serve_args`, and `simulate`
/// of the same: their reports (the plant waits for commands at most 5 s of wall time).
fn dol_run_and_simulate(
    inst: &mut Instance,
    serve_args: &[&str],
) -> (serde_json::Value, serde_json::Value) {
    let (report, sim_report) = (inst.path("run.json"), inst.path("sim.json"));
    let sim = Command::new(bin("crane-plant"))
        .args(["simulate", "--duration", "0.5", "--report-json"])
        .arg(&sim_report)
        .output()
        .unwrap();
    assert!(sim.status.success());
    let mut args = serve_args.to_vec();
    args.extend(["--duration", "0.5", "--command-timeout-ms", "5000"]);
    args.extend(["--report-json", report.to_str().unwrap()]);
    let plant = inst.spawn_plant(&args);
    let ctrl = inst.spawn_controller("dol-controller", &[]);
    assert!(inst.wait(ctrl, LONG).status.success());
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "{}", stderr(&p));
    (json(&report), json(&sim_report))
}

#[test]
fn event_wait_mode_runs_in_both_clocks_and_stops_on_sigterm() {
    let mut inst = Instance::new("event-mode");
    // Lockstep with event waits: same trajectory as offline.
    let (ev, sim) = dol_run_and_simulate(&mut inst, &["--wait", "event"]);
    assert_eq!(ev["counters"]["commands_on_time"], 5000);
    assert_eq!(ev["characteristics"], sim["characteristics"]);
    // Real time with event waits: runs to its end (a sub-µs wait must not block forever).
    let rt_report = inst.path("rt.json");
    let plant = inst.spawn_plant(&[
        "--clock",
        "realtime",
        "--wait",
        "event",
        "--duration",
        "0.3",
        "--report-json",
        rt_report.to_str().unwrap(),
    ]);
    let ctrl = inst.spawn_controller("echo-controller", &[]);
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "{}", stderr(&p));
    let _ = inst.wait(ctrl, LONG);
    assert_eq!(json(&rt_report)["steps"], 6_000);
    // SIGTERM while waiting on the event: a clean stop with the report, not an error.
    let plant = inst.spawn_plant(&["--wait", "event", "--command-timeout-ms", "5000"]);
    let ctrl = inst.spawn_controller("echo-controller", &[]);
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| s.timing.commands_on_time > 1000).expect("running");
    drop(obs);
    inst.terminate(plant);
    let p = inst.wait(plant, LONG);
    assert!(
        p.status.success(),
        "plant on SIGTERM in event mode: {}",
        stderr(&p)
    );
    assert!(stdout(&p).contains("served"));
    let _ = inst.wait(ctrl, LONG);
}

/// `--poll-margin-us` changes how the plant waits, never what it computes: the lockstep run
/// with it equals `simulate` bit for bit, and the report names the margin.
#[test]
fn poll_margin_keeps_the_lockstep_run_bit_for_bit() {
    let mut inst = Instance::new("poll-margin");
    let serve = ["--wait", "event", "--poll-margin-us", "20"];
    let (run, sim) = dol_run_and_simulate(&mut inst, &serve);
    assert_eq!(run["poll_margin_us"], 20.0);
    assert_eq!(run["counters"]["commands_on_time"], 5000);
    assert_eq!(run["characteristics"], sim["characteristics"]);
    assert_eq!(run["energy"], sim["energy"]);
}

#[test]
fn plant_info_announces_the_parameters_a_model_based_controller_needs() {
    let mut inst = Instance::new("plant-info");
    let config = inst.path("delay.toml");
    std::fs::write(
        &config,
        "[derricking-drive.inverter]\none-period-delay = true\n",
    )
    .unwrap();
    let plant = inst.spawn_plant(&["--config", config.to_str().unwrap()]);
    let obs = inst.observer(LONG);
    let info = *obs.info();
    assert_eq!(
        info.protocol_version,
        crane_controller_sdk::wire::PROTOCOL_VERSION
    );
    assert_eq!(
        (info.dt_s, info.control_period_s, info.steps_per_period),
        (50e-6, 100e-6, 2)
    );
    assert_eq!(info.slewing_command_delay_periods, 0);
    assert_eq!(info.derricking_command_delay_periods, 1);
    assert_eq!(info.slewing.pole_pairs, 3);
    assert!((info.slewing.gear_ratio - 1429.0).abs() < 1e-12);
    assert!((info.derricking.voltage_limit_v - 560.0 / 3f64.sqrt()).abs() < 1e-9);
    assert!((1.0..2.0).contains(&info.slewing.stator_resistance_ohm));
    assert_eq!(info.crane.load_mass_kg, 5000.0);
    assert_eq!(info.plant_pid, u64::from(inst.pid(plant)));
    drop(obs);
    inst.kill(plant);
}
