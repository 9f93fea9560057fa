//! The server's promises under attack, with real processes: lockstep stays bit for bit on a
//! loaded machine with a stopped controller; a dead controller trips the drives within a
//! bounded time; a realtime controller stuck on an old answer trips them; pause/resume
//! toggling cannot mask a dead controller; a stalled realtime plant skips what it missed; the
//! control service cannot be filled.

use crane_controller_sdk::prelude::*;
use crane_controller_sdk::wire::control::control_status;
use crane_controller_sdk::wire::plant_to_controller::{fault, status};
use crane_hil_tests::{
    assert_identical_traces, bin, read_json, simulate_reference, stderr, stdout, wait_for_state,
    BusyLoad, Instance,
};
use std::process::Command;
use std::time::{Duration, Instant};

const LONG: Duration = Duration::from_secs(300);

fn timed_out(s: &PlantState) -> bool {
    [&s.slewing, &s.derricking]
        .iter()
        .all(|d| d.status == status::TRIPPED && d.fault == fault::COMMAND_TIMEOUT)
}

fn running(s: &PlantState) -> bool {
    s.slewing.status == status::RUNNING && s.derricking.status == status::RUNNING
}

#[test]
fn lockstep_is_bit_for_bit_on_a_loaded_machine_with_a_stopped_controller() {
    let mut inst = Instance::new("lockstep-under-load");
    let (sim_trace, sim_report) = simulate_reference(&inst, 0.5);
    let _load = BusyLoad::start(4);
    let (plant, hil_trace, hil_report) = inst.spawn_traced_plant("0.5", &[]);
    let ctrl = inst.spawn_controller("dol-controller", &[]);
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| s.period_index >= 1500).expect("the run gets going");
    // The controller stops for 500 ms of wall time (5000 control periods' worth) mid-run.
    inst.signal(ctrl, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(500));
    inst.signal(ctrl, libc::SIGCONT);
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "controller: {}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));

    assert_identical_traces(&sim_trace, &hil_trace);
    let (rs, rh) = (read_json(&sim_report), read_json(&hil_report));
    assert_eq!(rs["characteristics"], rh["characteristics"]);
    assert_eq!(rs["energy"], rh["energy"]);
    assert_eq!(rh["counters"]["command_timeouts"], 0, "{}", stdout(&p));
    assert_eq!(rh["counters"]["missing_commands"], 0);
    assert_eq!(rh["counters"]["commands_on_time"], 5000);
}

#[test]
fn a_killed_lockstep_controller_trips_the_drives_within_a_bounded_time_under_load() {
    let mut inst = Instance::new("lockstep-kill-load");
    let _load = BusyLoad::start(4);
    let plant = inst.spawn_plant(&[]);
    let ctrl = inst.spawn_controller("dol-controller", &[]);
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| s.period_index > 500 && running(s)).expect("running");
    inst.kill(ctrl);
    let killed = Instant::now();
    let s = wait_for_state(&obs, Duration::from_secs(20), timed_out);
    let took = killed.elapsed();
    let s = s.unwrap_or_else(|| panic!("no trip within 20 s of the kill"));
    assert!(s.timing.command_timeouts >= 2);
    eprintln!("trip seen {took:?} after the SIGKILL (4 busy loops on the machine)");
    inst.terminate(plant);
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
}

#[test]
fn a_realtime_controller_stuck_on_an_old_answer_trips_the_drives() {
    let mut inst = Instance::new("realtime-stuck");
    let plant = inst.spawn_plant(&["--clock", "realtime", "--duration", "3"]);
    let conn = inst.connect(Role::Controller, LONG);
    let cmd = |k| ControllerCommand {
        answers_period: k,
        send_monotonic_ns: 0,
        slewing: DriveCommand::enabled(20.0, 0.0),
        derricking: DriveCommand::enabled(20.0, 0.0),
    };
    // Answer properly for a while.
    let mut last = 0;
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(300) {
        if let Ok(Some(s)) = conn.try_receive() {
            conn.send(&cmd(s.period_index)).unwrap();
            last = s.period_index;
        }
    }
    let s = wait_for_state(&conn, Duration::from_secs(5), running).expect("drives run");
    assert!(!timed_out(&s));
    // Then re-send the answer to one old period, over and over, until the drives trip or
    // 0.5 s of simulated time (5× the timeout) passed without a trip. The bounds are in
    // simulated time: a loaded machine slows a realtime plant down (it skips missed periods).
    let stuck_at = s.sim_time_s;
    let start = Instant::now();
    let mut seen = None;
    while seen.is_none() && start.elapsed() < Duration::from_secs(60) {
        conn.send(&cmd(last)).unwrap();
        if let Ok(Some(s)) = conn.try_receive() {
            if timed_out(&s) {
                seen = Some(s);
            } else if s.sim_time_s > stuck_at + 0.5 {
                break;
            }
        }
        std::thread::sleep(Duration::from_micros(50));
    }
    let s = seen.expect("a controller stuck on an old answer must trip the drives");
    assert!(s.timing.stale_commands > 100, "{:?}", s.timing);
    drop(conn);
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
}

#[test]
fn toggling_pause_and_resume_does_not_mask_a_dead_controller() {
    let mut inst = Instance::new("pause-toggle");
    let plant = inst.spawn_plant(&["--clock", "realtime", "--duration", "30"]);
    let ctl = inst.control(LONG);
    {
        // A controller that keeps both inverters off (so nothing but the watchdog can trip
        // them), then dies.
        let conn = inst.connect(Role::Controller, LONG);
        let start = Instant::now();
        while start.elapsed() < Duration::from_millis(300) {
            if let Ok(Some(s)) = conn.try_receive() {
                let off = ControllerCommand {
                    answers_period: s.period_index,
                    ..ControllerCommand::default()
                };
                conn.send(&off).unwrap();
            }
        }
    }
    // Pause and resume every 20 ms, each shorter than the 100 ms command timeout, until the
    // drives trip or 0.5 s of simulated time (5× the timeout) passed without a trip.
    let obs = inst.observer(LONG);
    let start = Instant::now();
    let mut dead_at = None;
    let mut last = None;
    while start.elapsed() < Duration::from_secs(60) {
        ctl.pause().unwrap();
        std::thread::sleep(Duration::from_millis(20));
        ctl.resume().unwrap();
        std::thread::sleep(Duration::from_millis(20));
        if let Ok(Some(s)) = obs.try_receive() {
            let t0 = *dead_at.get_or_insert(s.sim_time_s);
            let done = timed_out(&s) || s.sim_time_s > t0 + 0.5;
            last = Some(s);
            if done {
                break;
            }
        }
    }
    let s = last.expect("states while toggling");
    assert!(
        timed_out(&s),
        "a dead controller kept the drives untripped: {:?}",
        s.slewing
    );
    inst.terminate(plant);
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
}

fn stalled_run(test: &str, policy: &str) -> serde_json::Value {
    let mut inst = Instance::new(test);
    let report = inst.path("r.json");
    let plant = inst.spawn_plant(&[
        "--clock",
        "realtime",
        "--duration",
        "1.5",
        "--missed-periods",
        policy,
        "--report-json",
        report.to_str().unwrap(),
    ]);
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| s.sim_time_s > 0.3).expect("the plant runs");
    inst.signal(plant, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(500));
    inst.signal(plant, libc::SIGCONT);
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
    read_json(&report)
}

#[test]
fn a_stalled_realtime_plant_skips_the_periods_it_missed_and_counts_them() {
    let r = stalled_run("stall-skip", "skip");
    let skipped = r["counters"]["skipped_periods"].as_u64().unwrap();
    let wall = r["wall_s"].as_f64().unwrap();
    // 500 ms stopped = 5000 periods of 100 µs.
    assert!(skipped >= 4500, "skipped {skipped}");
    assert!(
        wall > 1.5 + 0.45,
        "simulated time fell behind by the stall: wall {wall} s"
    );
    let r = stalled_run("stall-catch-up", "catch-up");
    assert_eq!(r["counters"]["skipped_periods"], 0);
}

#[test]
fn the_control_service_cannot_be_filled_and_far_times_are_refused() {
    let mut inst = Instance::new("schedule-abuse");
    let plant = inst.spawn_plant(&[]);
    let ctrl = inst.spawn_controller("dol-controller", &[]);
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| s.period_index > 100).expect("running");
    let name = inst.name.clone();
    let fault = |args: &[&str]| {
        Command::new(bin("crane-plant"))
            .args(["fault", "--instance", &name])
            .args(args)
            .output()
            .expect("fault runs")
    };
    let far = fault(&["--at", "1e300", "wind", "--torque", "1"]);
    assert!(!far.status.success());
    assert!(
        stderr(&far).contains("after the end of the run"),
        "{}",
        stderr(&far)
    );
    let ctl = inst.control(LONG);
    for id in 1..=64 {
        let r = ctl.wind(Some(1e5), 1.0, 0.0, 0.0).unwrap();
        assert_eq!(r.request_id, id);
    }
    let full = ctl.wind(Some(1e5), 1.0, 0.0, 0.0).unwrap_err();
    assert!(full.to_string().contains("cancel"), "{full}");
    // Immediate requests are never blocked by a full schedule.
    for args in [
        &["pause"][..],
        &["resume"],
        &["clear"],
        &["phase-loss", "--drive", "slewing", "--restore"],
    ] {
        let o = fault(args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    }
    let o = fault(&["cancel", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = fault(&["cancel", "3"]);
    assert!(
        !o.status.success(),
        "a second cancel of the same id is refused"
    );
    let o = fault(&["cancel", "--all"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let again = ctl.wind(Some(1e5), 1.0, 0.0, 0.0).unwrap();
    assert_eq!(again.request_id, 65, "room again after the cancel");
    let refused = ctl
        .request(
            &crane_controller_sdk::wire::ControlRequest {
                kind: crane_controller_sdk::wire::control::control_kind::CURRENT_OFFSET,
                drive: 0,
                at_sim_time_s: -1.0,
                value1: 1e308,
                value2: 1e308,
                value3: 0.0,
            },
            Duration::from_secs(2),
        )
        .unwrap_err();
    assert!(
        refused
            .to_string()
            .contains(&format!("status {}", control_status::BAD_VALUE)),
        "{refused}"
    );
    inst.kill(ctrl);
    inst.terminate(plant);
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
}
