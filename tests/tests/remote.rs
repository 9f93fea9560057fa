//! Remote controllers through `crane-plant bridge` over Zenoh, with real processes on loopback
//! (and one with the controller in its own network namespace): lockstep through the bridge is
//! `simulate` bit for bit; a SIGKILLed remote controller trips the drives (lockstep and
//! realtime); a second controller is refused; malformed payloads are counted and never reach
//! the plant; the bridge restarts under a live plant and re-attaches to a restarted plant.
//! Needs crane-plant and the examples built with the `zenoh` feature (.ci/run does it).

use crane_controller_sdk::prelude::*;
use crane_controller_sdk::remote::config::{session_config, SessionRole};
use crane_controller_sdk::remote::{keys, RemoteConnection, RemoteOptions};
use crane_controller_sdk::wire::bytes::{as_bytes, from_bytes};
use crane_controller_sdk::wire::control::{control_kind, control_status};
use crane_controller_sdk::wire::plant_to_controller::{fault, status};
use crane_controller_sdk::wire::{ControlRequest, ControlResponse};
use crane_controller_sdk::ControllerTransport;
use crane_hil_tests::netns::VethPair;
use crane_hil_tests::{
    assert_identical_traces, bin, bridge_counters, loopback_endpoint, read_json,
    simulate_reference, stderr, stdout, wait_for_state, Instance,
};
use std::time::Duration;
use zenoh::Wait;

const LONG: Duration = Duration::from_secs(300);

/// A remote controller waits long for the bridge: the machine may be loaded.
const REMOTE_WAIT_MS: &str = "120000";

fn timed_out(s: &PlantState) -> bool {
    [&s.slewing, &s.derricking]
        .iter()
        .all(|d| d.status == status::TRIPPED && d.fault == fault::COMMAND_TIMEOUT)
}

fn running(s: &PlantState) -> bool {
    s.slewing.status == status::RUNNING && s.derricking.status == status::RUNNING
}

fn remote(endpoint: &str) -> [&str; 4] {
    ["--remote", endpoint, "--connect-timeout-ms", REMOTE_WAIT_MS]
}

#[test]
fn lockstep_through_the_bridge_equals_simulate_bit_for_bit() {
    let mut inst = Instance::new("remote-bit-for-bit");
    let (sim_trace, sim_report) = simulate_reference(&inst, 0.5);
    let ep = loopback_endpoint();
    let (plant, hil_trace, hil_report) = inst.spawn_traced_plant("0.5", &[]);
    let bridge = inst.spawn_bridge(&ep, &["--once"]);
    let ctrl = inst.spawn_controller("dol-controller", &remote(&ep));
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "controller: {}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
    // --once: the bridge ends with the plant's run.
    let b = inst.wait(bridge, LONG);
    assert!(b.status.success(), "bridge: {}", stderr(&b));

    assert_identical_traces(&sim_trace, &hil_trace);
    let (rs, rh) = (read_json(&sim_report), read_json(&hil_report));
    assert_eq!(rs["characteristics"], rh["characteristics"]);
    assert_eq!(rs["energy"], rh["energy"]);
    assert_eq!(rh["counters"]["commands_on_time"], 5000, "{}", stdout(&p));
    assert_eq!(rh["counters"]["stale_commands"], 0);
    assert_eq!(rh["counters"]["command_timeouts"], 0);
    let bc = bridge_counters(&b);
    assert_eq!(
        bc["commands_forwarded"],
        rh["counters"]["commands_received"]
    );
    assert_eq!(bc["commands_rejected"], 0);
    assert_eq!(bc["commands_dropped"], 0);
    assert_eq!(bc["connects_accepted"], 1);
}

/// A remote controller SIGKILLed mid-run: its token goes, the bridge drops the command port,
/// the plant trips the drives as for a dead local controller.
fn a_killed_remote_controller_trips_the_drives(clock: &str) {
    let mut inst = Instance::new(&format!("remote-kill-{clock}"));
    let ep = loopback_endpoint();
    let plant = inst.spawn_plant(&["--clock", clock]);
    let bridge = inst.spawn_bridge(&ep, &[]);
    // A small constant voltage: a realtime run that misses commands on a loaded machine
    // cannot trip the drives on over-current (which would hide the command timeout).
    let hold = ["--enable", "--u-alpha", "20"];
    let ctrl = inst.spawn_controller("echo-controller", &[&remote(&ep)[..], &hold].concat());
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| s.period_index > 500 && running(s)).expect("running");
    inst.kill(ctrl);
    let s = wait_for_state(&obs, LONG, timed_out).expect("the drives trip after the kill");
    assert!(s.timing.command_timeouts >= 2, "{:?}", s.timing);
    inst.terminate(bridge);
    let b = inst.wait(bridge, LONG);
    assert!(b.status.success(), "bridge: {}", stderr(&b));
    assert!(
        stderr(&b).contains("liveliness token disappeared"),
        "bridge: {}",
        stderr(&b)
    );
    assert_eq!(bridge_counters(&b)["releases"], 1);
    inst.terminate(plant);
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
}

#[test]
fn a_killed_remote_controller_trips_the_drives_in_lockstep() {
    a_killed_remote_controller_trips_the_drives("lockstep");
}

#[test]
fn a_killed_remote_controller_trips_the_drives_in_realtime() {
    a_killed_remote_controller_trips_the_drives("realtime");
}

#[test]
fn a_second_controller_remote_or_local_is_refused_while_a_remote_one_runs() {
    let mut inst = Instance::new("remote-second");
    let ep = loopback_endpoint();
    let plant = inst.spawn_plant(&[]);
    let bridge = inst.spawn_bridge(&ep, &[]);
    let first = inst.spawn_controller("dol-controller", &remote(&ep));
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| s.period_index > 100 && running(s)).expect("running");

    let second = inst.spawn_controller("dol-controller", &remote(&ep));
    let o = inst.wait(second, LONG);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("already controlled") && stderr(&o).contains("remote controller"),
        "second remote: {}",
        stderr(&o)
    );
    let local = inst.spawn_controller("dol-controller", &[]);
    let o = inst.wait(local, LONG);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("already controlled"),
        "local: {}",
        stderr(&o)
    );
    // The first one still commands the plant.
    let before = wait_for_state(&obs, LONG, running).expect("still running");
    wait_for_state(&obs, LONG, |s| {
        s.period_index > before.period_index + 100 && running(s)
    })
    .expect("the first controller still runs the plant");

    // Once it is gone the instance is free for the next one.
    inst.kill(first);
    let tripped = wait_for_state(&obs, LONG, timed_out).expect("trip after the kill");
    let next = inst.spawn_controller("dol-controller", &remote(&ep));
    wait_for_state(&obs, LONG, |s| {
        s.period_index > tripped.period_index && running(s)
    })
    .expect("a new remote controller takes over");
    inst.kill(next);
    inst.terminate(bridge);
    let b = inst.wait(bridge, LONG);
    assert!(b.status.success(), "bridge: {}", stderr(&b));
    let bc = bridge_counters(&b);
    assert_eq!(bc["connects_accepted"], 2, "{bc}");
    assert_eq!(bc["connects_refused"], 1, "{bc}");
    inst.terminate(plant);
    assert!(inst.wait(plant, LONG).status.success());
}

fn client_session(endpoint: &str) -> zenoh::Session {
    let config = session_config(SessionRole::Client, None, &[], &[endpoint.to_string()])
        .expect("client configuration");
    let start = std::time::Instant::now();
    loop {
        match zenoh::open(config.clone()).wait() {
            Ok(s) => return s,
            Err(e) if start.elapsed() > LONG => panic!("cannot reach the bridge: {e}"),
            Err(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    }
}

/// A query answered by the bridge's loop: two in a row order the caller after every sample
/// it put before (the loop takes commands before queries in each turn).
fn info_round_trip(session: &zenoh::Session, instance: &str) {
    for _ in 0..2 {
        let replies = session
            .get(keys::info(instance))
            .timeout(LONG)
            .wait()
            .expect("info query");
        let reply = replies.recv().expect("the bridge answers");
        assert!(reply.result().is_ok(), "info: plant attached");
    }
}

#[test]
fn malformed_payloads_are_counted_and_never_reach_the_plant() {
    let mut inst = Instance::new("remote-malformed");
    let ep = loopback_endpoint();
    let plant = inst.spawn_plant(&[]);
    let bridge = inst.spawn_bridge(&ep, &[]);
    let mut opts = RemoteOptions::new(&ep);
    opts.connect_timeout = LONG;
    let conn = RemoteConnection::connect(&inst.name, &opts).expect("remote connect");
    let first = conn.receive(LONG).expect("the state the plant waits on");

    let raw = client_session(&ep);
    let key = keys::command(&inst.name, conn.id());
    let answer = |k: u64| ControllerCommand {
        answers_period: k,
        send_monotonic_ns: 0,
        slewing: DriveCommand::enabled(10.0, 0.0),
        derricking: DriveCommand::enabled(10.0, 0.0),
    };
    let good = answer(first.period_index);
    let bytes = as_bytes(&good).to_vec();
    let mut nan = good;
    nan.slewing.u_alpha_v = f64::NAN;
    let mut inf = good;
    inf.derricking.u_beta_v = f64::INFINITY;
    let malformed: Vec<Vec<u8>> = vec![
        Vec::new(),
        bytes[..bytes.len() - 1].to_vec(),
        [bytes.as_slice(), &[0]].concat(),
        as_bytes(&nan).to_vec(),
        as_bytes(&inf).to_vec(),
    ];
    for m in &malformed {
        raw.put(&key, m.clone()).wait().expect("put");
    }
    // A valid command on another controller's key: not the claimant's, dropped.
    raw.put(keys::command(&inst.name, "intruder"), bytes.clone())
        .wait()
        .expect("put");
    // A connect with a malformed id, control requests of the wrong size and a valid one.
    let refused = raw
        .get(keys::connect(&inst.name))
        .payload("not/an id")
        .timeout(LONG)
        .wait()
        .unwrap()
        .recv()
        .unwrap();
    assert!(refused.result().is_err());
    let control = |payload: Vec<u8>| {
        raw.get(keys::control(&inst.name))
            .payload(payload)
            .timeout(LONG)
            .wait()
            .unwrap()
            .recv()
            .unwrap()
    };
    assert!(control(vec![1, 2, 3]).result().is_err());
    let clear = ControlRequest {
        kind: control_kind::CLEAR_FAULTS,
        at_sim_time_s: -1.0,
        ..ControlRequest::default()
    };
    let reply = control(as_bytes(&clear).to_vec());
    let response: ControlResponse =
        from_bytes(&reply.result().expect("accepted").payload().to_bytes()).unwrap();
    assert_eq!(response.status, control_status::ACCEPTED);
    info_round_trip(&raw, &inst.name);

    // Nothing of that reached the plant: it still waits on the first state, and answering
    // 20 states through the bridge takes exactly 20 commands.
    conn.send(&good).unwrap();
    let mut last = first;
    while last.period_index < first.period_index + 20 {
        last = conn.receive(LONG).expect("states");
        conn.send(&answer(last.period_index)).unwrap();
    }
    assert_eq!(last.period_index, first.period_index + 20);
    assert_eq!(last.timing.commands_received, 20, "{:?}", last.timing);
    assert_eq!(last.timing.rejected_commands, 0);
    assert_eq!(last.timing.stale_commands, 0);
    // The 21st answer (to that last state) has reached the plant once the next state comes;
    // only then stop the bridge (a command still in flight when it stops is dropped, rightly,
    // and would be counted so).
    let next = conn.receive(LONG).expect("the state after the last answer");
    assert_eq!(next.period_index, last.period_index + 1);

    inst.terminate(bridge);
    let b = inst.wait(bridge, LONG);
    assert!(b.status.success(), "bridge: {}", stderr(&b));
    let bc = bridge_counters(&b);
    assert_eq!(bc["commands_rejected"], malformed.len() as u64, "{bc}");
    assert_eq!(bc["commands_dropped"], 1, "{bc}");
    assert_eq!(bc["commands_forwarded"], 21, "{bc}");
    assert_eq!(bc["control_rejected"], 1, "{bc}");
    assert_eq!(bc["control_forwarded"], 1, "{bc}");
    assert_eq!(bc["connects_refused"], 1, "{bc}");
    inst.terminate(plant);
    assert!(inst.wait(plant, LONG).status.success());
}

#[test]
fn the_bridge_restarts_under_a_live_plant_and_reattaches_to_a_restarted_plant() {
    let mut inst = Instance::new("remote-restart");
    let ep = loopback_endpoint();
    let plant = inst.spawn_plant(&[]);
    let first_bridge = inst.spawn_bridge(&ep, &[]);
    let ctrl = inst.spawn_controller(
        "dol-controller",
        &[&remote(&ep)[..], &["--state-timeout-ms", "2000"]].concat(),
    );
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| s.period_index > 300 && running(s)).expect("running");
    // The bridge dies: for the plant its controller died with it.
    inst.kill(first_bridge);
    let tripped = wait_for_state(&obs, LONG, timed_out).expect("trip when the bridge dies");
    let c = inst.wait(ctrl, LONG);
    assert!(
        !c.status.success(),
        "the remote controller sees the plant gone"
    );

    // A new bridge on the same endpoint, a new remote controller: the plant runs again.
    let bridge = inst.spawn_bridge(&ep, &[]);
    let ctrl = inst.spawn_controller("dol-controller", &remote(&ep));
    wait_for_state(&obs, LONG, |s| {
        s.period_index > tripped.period_index && running(s)
    })
    .expect("running again through the new bridge");
    drop(obs);

    // The plant ends; the controller ends with it; a new plant on the instance is served by
    // the same bridge.
    inst.terminate(plant);
    assert!(inst.wait(plant, LONG).status.success());
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "controller: {}", stderr(&c));
    let plant = inst.spawn_plant(&["--duration", "0.2"]);
    serve_the_second_plant(&mut inst, &ep, plant, bridge);
}

/// The second plant of a test (`--duration 0.2`), run by a new remote controller through the
/// same bridge: all 2000 periods on time; then the bridge ends cleanly having attached twice
/// and accepted two controllers.
fn serve_the_second_plant(inst: &mut Instance, ep: &str, plant: usize, bridge: usize) {
    let ctrl = inst.spawn_controller("dol-controller", &remote(ep));
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "controller: {}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
    assert!(stdout(&p).contains("2000 on time"), "plant: {}", stdout(&p));

    inst.terminate(bridge);
    let b = inst.wait(bridge, LONG);
    assert!(b.status.success(), "bridge: {}", stderr(&b));
    let bc = bridge_counters(&b);
    assert_eq!(bc["plant_attaches"], 2, "{bc}");
    assert_eq!(bc["connects_accepted"], 2, "{bc}");
}

/// A plant SIGKILLed while states flow through the bridge: the bridge, which lists nodes only
/// once the states stop, sees it gone and releases the remote controller (whose own state
/// timeout is far longer), then serves the next plant on the instance; also when the next
/// plant starts at once and its states keep coming (`replace_at_once`).
fn a_plant_killed_mid_run_is_seen_gone(clock: &str, replace_at_once: bool) {
    let mut inst = Instance::new(&format!("remote-plant-kill-{clock}-{replace_at_once}"));
    let ep = loopback_endpoint();
    let plant = inst.spawn_plant(&["--clock", clock]);
    let bridge = inst.spawn_bridge(&ep, &[]);
    let ctrl = inst.spawn_controller(
        "dol-controller",
        &[&remote(&ep)[..], &["--state-timeout-ms", "120000"]].concat(),
    );
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| s.period_index > 300 && running(s)).expect("running");
    drop(obs);
    inst.kill(plant);
    // Replaced at once (the next plant's start cleans the killed one's node): its states come
    // through the bridge's observer as the old plant's did, from another publisher.
    let next = replace_at_once.then(|| inst.spawn_plant(&["--duration", "0.2"]));
    let c = inst.wait(ctrl, LONG);
    assert!(
        !c.status.success(),
        "the remote controller sees the plant gone"
    );
    assert!(
        // The bridge's RELEASE_PLANT_GONE.
        stderr(&c).contains("the plant went away"),
        "released by the bridge, not by its own timeout: {}",
        stderr(&c)
    );

    let plant = next.unwrap_or_else(|| inst.spawn_plant(&["--duration", "0.2"]));
    serve_the_second_plant(&mut inst, &ep, plant, bridge);
}

#[test]
fn a_plant_killed_mid_run_is_seen_gone_by_the_bridge_which_serves_the_next_one() {
    a_plant_killed_mid_run_is_seen_gone("lockstep", false);
}

#[test]
fn a_plant_killed_and_replaced_at_once_is_seen_gone_by_the_bridge() {
    a_plant_killed_mid_run_is_seen_gone("lockstep", true);
}

/// The same with a real-time plant, whose states the bridge's loop forwards (not the command
/// callback); the next plant is a lockstep one.
#[test]
fn a_realtime_plant_killed_and_replaced_at_once_is_seen_gone_by_the_bridge() {
    a_plant_killed_mid_run_is_seen_gone("realtime", true);
}

#[test]
fn a_controller_in_its_own_network_namespace_runs_lockstep_bit_for_bit_over_a_veth_pair() {
    // The bridge in one namespace, the controller in another, joined only by a veth pair; the
    // plant in the test's namespace (shared memory does not care about network namespaces).
    let net = match VethPair::create("r") {
        Ok(n) => n,
        Err(why) => {
            eprintln!("SKIPPED: network namespace test: {why}");
            return;
        }
    };
    let mut inst = Instance::new("remote-netns");
    let (sim_trace, sim_report) = simulate_reference(&inst, 0.3);
    let (plant, hil_trace, hil_report) = inst.spawn_traced_plant("0.3", &[]);
    let ep = format!("tcp/{}:7447", net.addr_a);
    let mut cmd = VethPair::command_in(&net.a, &bin("crane-plant"));
    cmd.args([
        "bridge",
        "--instance",
        &inst.name,
        "--listen",
        &ep,
        "--once",
    ]);
    let bridge = inst.spawn("bridge", cmd);
    let mut cmd = VethPair::command_in(&net.b, &bin("dol-controller"));
    cmd.args(["--instance", &inst.name]).args(remote(&ep));
    let ctrl = inst.spawn("dol-controller", cmd);
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "controller: {}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
    let b = inst.wait(bridge, LONG);
    assert!(b.status.success(), "bridge: {}", stderr(&b));
    assert_identical_traces(&sim_trace, &hil_trace);
    let (rs, rh) = (read_json(&sim_report), read_json(&hil_report));
    assert_eq!(rs["characteristics"], rh["characteristics"]);
    assert_eq!(rh["counters"]["commands_on_time"], 3000);
    assert_eq!(bridge_counters(&b)["commands_forwarded"], 3000);
    drop(inst);
    drop(net);
}

#[test]
fn the_python_remote_client_runs_a_lockstep_plant_through_the_bridge() {
    let has_zenoh = std::process::Command::new("python3")
        .args(["-c", "import zenoh"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_zenoh {
        let what = "python3 with eclipse-zenoh is not installed \
                    (pip install -r examples/python/requirements-remote.txt)";
        // Skip on a developer machine, fail under CI (as tests/tests/python.rs).
        if std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false") {
            panic!("{what}");
        }
        eprintln!("SKIPPED: {what}");
        return;
    }
    let mut inst = Instance::new("remote-python");
    let ep = loopback_endpoint();
    let plant = inst.spawn_plant(&["--duration", "0.05"]);
    let bridge = inst.spawn_bridge(&ep, &["--once"]);
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/python/remote.py");
    let mut cmd = std::process::Command::new("python3");
    cmd.arg(script)
        .args(["--instance", &inst.name, "--enable", "--u-alpha", "10"])
        .args(remote(&ep));
    let py = inst.spawn("remote.py", cmd);
    let c = inst.wait(py, LONG);
    assert!(c.status.success(), "remote.py: {}", stderr(&c));
    assert!(stdout(&c).contains("\"periods\": 500"), "{}", stdout(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
    assert!(stdout(&p).contains("500 on time"), "plant: {}", stdout(&p));
    let b = inst.wait(bridge, LONG);
    assert_eq!(bridge_counters(&b)["commands_forwarded"], 500);
}
