//! Fault injection through the control service, against a running plant and controller:
//! every fault acts on the model or the sensors as specified and shows in the state.

use crane_controller_sdk::prelude::*;
use crane_controller_sdk::wire::control::{control_status, crane_injected, injected};
use crane_controller_sdk::wire::plant_to_controller::{plant_flags, status};
use crane_controller_sdk::wire::ControlRequest;
use crane_hil_tests::{
    assert_identical_traces, bin, read_json, replay, stderr, stdout, wait_for_state, Instance,
};
use std::process::Command;
use std::time::Duration;

/// Upper bound of any wait on a child: only a hang comes near it (a realtime run on a loaded
/// machine skips missed periods, so its wall time can be many times its simulated time).
const LONG: Duration = Duration::from_secs(300);
const SLEWING: u32 = 0;
const DERRICKING: u32 = 1;

#[test]
fn injected_faults_act_on_the_plant_and_show_in_the_state() {
    let mut inst = Instance::new("faults");
    // Real-time pace so that the observer sees each phase of the run. On a loaded machine a
    // real-time controller misses periods; the held voltage vector then stops rotating and
    // the current climbs (the average-value inverter's known limit): a high trip level keeps
    // the over-current protection out of this test of fault injection.
    let config = inst.path("no-overcurrent.toml");
    std::fs::write(
        &config,
        "[slewing-drive.inverter]\novercurrent-trip-a = 5000.0\n\
         [derricking-drive.inverter]\novercurrent-trip-a = 5000.0\n",
    )
    .unwrap();
    let plant = inst.spawn_plant(&[
        "--clock",
        "realtime",
        "--duration",
        "30",
        "--command-timeout-ms",
        "5000",
        "--config",
        config.to_str().unwrap(),
    ]);
    let ctrl = inst.spawn_controller("dol-controller", &[]);
    let obs = inst.observer(LONG);
    let ctl = inst.control(LONG);
    // Generous: a loaded machine slows realtime simulated time down (missed periods are skipped).
    let w = Duration::from_secs(60);
    wait_for_state(&obs, w, |s| s.sim_time_s > 0.3).expect("running");

    // A load picked up at a scheduled time.
    let r = ctl.load_mass(Some(0.6), 8000.0).unwrap();
    assert!(r.sim_time_s < 0.6, "scheduled ahead: {r:?}");
    let s = wait_for_state(&obs, w, |s| s.crane_faults & crane_injected::LOAD_MASS != 0).unwrap();
    assert!(
        s.sim_time_s >= 0.6 - 1e-9,
        "applied at its time, not before: {}",
        s.sim_time_s
    );

    // Wind now.
    ctl.wind(None, 2e4, 300.0, -200.0).unwrap();
    wait_for_state(&obs, w, |s| s.crane_faults & crane_injected::WIND != 0).expect("wind shown");

    // Loss of phase a on the derricking drive: i_a = i_α = 0 from then on.
    ctl.phase_loss(DERRICKING, None, true).unwrap();
    let s = wait_for_state(&obs, w, |s| {
        s.derricking.injected_faults & injected::PHASE_LOSS != 0
    })
    .unwrap();
    let (mut max_beta, mut n) = (0.0f64, 0);
    let t0 = s.sim_time_s;
    wait_for_state(&obs, w, |x| {
        if x.sim_time_s > t0 + 0.002 {
            assert_eq!(x.derricking.i_alpha_a, 0.0, "phase a carries no current");
            max_beta = max_beta.max(x.derricking.i_beta_a.abs());
            n += 1;
        }
        x.sim_time_s > t0 + 0.1 && n > 10
    })
    .expect("states after the phase loss");
    assert!(
        max_beta > 1.0,
        "the b–c line still carries current: {max_beta} A"
    );

    // DC-link sag on the slewing drive: the inverter's limit follows.
    ctl.dc_link(SLEWING, None, 300.0).unwrap();
    let s = wait_for_state(&obs, w, |s| {
        s.slewing.injected_faults & injected::DC_LINK_SAG != 0
    })
    .unwrap();
    // The request sets the link to 300 V at once and lowers the rectifier's source to hold it
    // there at no load; by the first state that shows it, the link has evolved for part of a
    // period under the drive's load.
    let link = s.slewing.dc_link_true_voltage_v;
    assert!((link - 300.0).abs() < 15.0, "link {link} V after the sag");
    // Running: the modulator's u_dc/√3; off (tripped by an earlier fault): the diode bridge's
    // hexagon vertex, (2/3)·(u_dc + two diode drops of 1 V).
    let u = s.slewing.u_alpha_v.hypot(s.slewing.u_beta_v);
    // (+1 %: a blocking phase may overshoot its rail within one plant step.)
    let bound = if s.slewing.status == status::RUNNING {
        link / 3f64.sqrt()
    } else {
        2.0 / 3.0 * (link + 2.0) * 1.01
    };
    assert!(
        u <= bound * (1.0 + 1e-12),
        "applied {u} V within the sagged link's {bound} V (status {})",
        s.slewing.status
    );

    // Frozen encoder: the reading stops while the rotor turns.
    ctl.encoder(SLEWING, None, 1, 0.0).unwrap();
    let a = wait_for_state(&obs, w, |s| {
        s.slewing.injected_faults & injected::ENCODER_FROZEN != 0
    })
    .unwrap();
    let b = wait_for_state(&obs, w, |s| s.sim_time_s > a.sim_time_s + 0.05).unwrap();
    assert_eq!(a.slewing.encoder_angle_rad, b.slewing.encoder_angle_rad);
    assert_eq!(b.slewing.encoder_speed_rad_s, 0.0);
    assert!(
        b.slewing.rotor_angle_rad != a.slewing.rotor_angle_rad,
        "the rotor did turn"
    );

    // Current-sensor offset: measured phase a = truth + offset. On the derricking drive the true
    // phase a current is zero since the phase loss, so i_a reads the offset itself; phase c is
    // computed as −a − b, as a drive with two current sensors does.
    ctl.current_offset(DERRICKING, None, 1.5, -0.5).unwrap();
    let s = wait_for_state(&obs, w, |s| {
        s.derricking.injected_faults & injected::CURRENT_OFFSET != 0
    })
    .unwrap();
    assert!(
        (s.derricking.i_a_a - 1.5).abs() < 1e-12,
        "i_a reads the offset: {}",
        s.derricking.i_a_a
    );
    assert!((s.derricking.i_a_a + s.derricking.i_b_a + s.derricking.i_c_a).abs() < 1e-9);

    // Pause: time stands still and states say so; resume: it goes on.
    ctl.pause().unwrap();
    let p1 = wait_for_state(&obs, w, |s| s.plant_flags & plant_flags::PAUSED != 0).unwrap();
    std::thread::sleep(Duration::from_millis(100));
    let p2 = wait_for_state(&obs, w, |s| s.plant_flags & plant_flags::PAUSED != 0).unwrap();
    assert_eq!(p1.sim_time_s, p2.sim_time_s, "paused");
    ctl.resume().unwrap();
    wait_for_state(&obs, w, |s| {
        s.plant_flags & plant_flags::PAUSED == 0 && s.sim_time_s > p2.sim_time_s + 0.05
    })
    .expect("resumed");

    // Clear, then reset to the initial state.
    ctl.clear_faults(None).unwrap();
    let s = wait_for_state(&obs, w, |s| {
        s.crane_faults == 0 && s.derricking.injected_faults == 0 && s.slewing.injected_faults == 0
    })
    .unwrap();
    assert_eq!(s.slewing.dc_link_voltage_v, 560.0);
    ctl.reset().unwrap();
    let s = wait_for_state(&obs, w, |s| s.sim_time_s < 0.2).expect("reset to t = 0");
    assert!(
        (s.crane.z_m - 15.0).abs() < 0.01,
        "back at the initial outreach: {}",
        s.crane.z_m
    );

    for v in [s.crane.x_m, s.slewing.torque_nm, s.derricking.i_beta_a] {
        assert!(v.is_finite());
    }
    drop(obs);
    drop(ctl);
    inst.kill(ctrl);
    inst.terminate(plant);
    let out = inst.wait(plant, LONG);
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn bad_control_requests_are_refused_and_the_cli_injects_faults() {
    let mut inst = Instance::new("fault-cli");
    let plant = inst.spawn_plant(&[]);
    let ctl = inst.control(LONG);
    let refused = |r: ControlRequest, code: u32| match ctl.request(&r, Duration::from_secs(5)) {
        Err(ControlError::Refused { status, .. }) => assert_eq!(status, code, "{r:?}"),
        other => panic!("expected refusal {code} for {r:?}, got {other:?}"),
    };
    refused(
        ControlRequest {
            kind: 999,
            ..Default::default()
        },
        control_status::UNKNOWN_KIND,
    );
    refused(
        ControlRequest {
            kind: 20,
            drive: 7,
            value1: 1.0,
            ..Default::default()
        },
        control_status::BAD_DRIVE,
    );
    refused(
        ControlRequest {
            kind: 10,
            value1: f64::NAN,
            ..Default::default()
        },
        control_status::BAD_VALUE,
    );
    refused(
        ControlRequest {
            kind: 10,
            value1: -5.0,
            ..Default::default()
        },
        control_status::BAD_VALUE,
    );
    refused(
        ControlRequest {
            kind: 21,
            drive: 0,
            value1: 0.0,
            ..Default::default()
        },
        control_status::BAD_VALUE,
    );

    let cli = |args: &[&str]| {
        Command::new(bin("crane-plant"))
            .arg("fault")
            .args(["--instance", &inst.name])
            .args(args)
            .output()
            .unwrap()
    };
    let ok = cli(&["load-mass", "6000"]);
    assert!(
        ok.status.success() && stdout(&ok).contains("accepted"),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let ok = cli(&["--at", "5", "phase-loss", "--drive", "slewing"]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let bad = cli(&["load-mass", "--", "-1"]);
    assert!(!bad.status.success());
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(
        msg.contains("refused") && !msg.contains("panicked"),
        "{msg}"
    );
    drop(ctl);
    inst.terminate(plant);
    assert!(inst.wait(plant, LONG).status.success());
    let none = Command::new(bin("crane-plant"))
        .args(["fault", "--instance", &format!("{}-x", inst.name), "pause"])
        .output()
        .unwrap();
    assert!(!none.status.success());
    assert!(String::from_utf8_lossy(&none.stderr).contains("no plant is running"));
    // Asking created the (empty) instance directory and management segment: remove them.
    let _ = crane_controller_sdk::wire::remove_instance_files(&format!("{}-x", inst.name));
}

#[test]
fn a_run_with_injected_faults_replays_bit_for_bit() {
    let mut inst = Instance::new("fault-replay");
    let (rec, a, b) = (inst.path("run.rec"), inst.path("a.csv"), inst.path("b.csv"));
    let (ra, rb) = (inst.path("a.json"), inst.path("b.json"));
    let plant = inst.spawn_plant(&[
        "--duration",
        "2",
        "--command-timeout-ms",
        "5000",
        "--trace-rate",
        "20000",
        "--trace",
        a.to_str().unwrap(),
        "--report-json",
        ra.to_str().unwrap(),
        "--record",
        rec.to_str().unwrap(),
    ]);
    // Schedule faults before the controller starts: the plant waits at period 0.
    let ctl = inst.control(LONG);
    ctl.load_mass(Some(0.5), 7000.0).unwrap();
    ctl.wind(Some(0.8), 3e4, 500.0, 0.0).unwrap();
    ctl.phase_loss(DERRICKING, Some(1.0), true).unwrap();
    ctl.dc_link(SLEWING, Some(1.2), 320.0).unwrap();
    ctl.encoder(SLEWING, Some(1.3), 2, 0.01).unwrap();
    let c = inst.spawn_controller("foc-controller", &[]);
    assert!(inst.wait(c, LONG).status.success());
    assert!(inst.wait(plant, LONG).status.success());
    assert!(replay(&rec, &b, &rb).contains("5 control requests"));
    let ta = assert_identical_traces(&a, &b);
    let (ja, jb) = (read_json(&ra), read_json(&rb));
    assert_eq!(ja["characteristics"], jb["characteristics"]);
    assert_eq!(ja["energy"], jb["energy"]);
    // Every injected fault shows in the trace, from its time on.
    let mut lines = ta.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|h| *h == n)
            .unwrap_or_else(|| panic!("column {n}"))
    };
    let (t, m, wind, sd, dd) = (
        col("time[s]"),
        col("load_mass[kg]"),
        col("wind_torque[N*m]"),
        col("slew_injected[-]"),
        col("derrick_injected[-]"),
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let at = |time: f64| rows.iter().find(|r| r[t] >= time).unwrap();
    assert_eq!(at(0.49)[m], 5000.0);
    assert_eq!(at(0.51)[m], 7000.0);
    assert_eq!(at(0.79)[wind], 0.0);
    assert_eq!(at(0.81)[wind], 3e4);
    assert_eq!(at(0.99)[dd] as u32 & injected::PHASE_LOSS, 0);
    assert_ne!(at(1.01)[dd] as u32 & injected::PHASE_LOSS, 0);
    assert_ne!(at(1.21)[sd] as u32 & injected::DC_LINK_SAG, 0);
    assert_eq!(at(1.29)[sd] as u32 & injected::ENCODER_NOISY, 0);
    assert_ne!(at(1.31)[sd] as u32 & injected::ENCODER_NOISY, 0);
    // The energy balance stays closed across the load-mass jump and the phase loss.
    let rel = ja["energy"]["residual_rel"].as_f64().unwrap();
    assert!(rel.abs() < 1e-4, "residual {rel}");
}
