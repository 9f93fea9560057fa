//! The in-process closed loop against the lockstep HIL run: the same controller, once linked
//! into the test (`crane_plant::closed_loop`) and once as its own process against `crane-plant
//! serve`, gives the same trace of every plant step and the same report, bit for bit.

use crane_examples::foc::{FocController, FocSettings};
use crane_examples::vf::{VfController, VfSettings};
use crane_hil_tests::{assert_identical_traces, read_json, stderr, Instance};
use crane_plant::{closed_loop, ClosedLoopOptions, PlantParams};
use std::time::Duration;

const DURATION_S: f64 = 1.0;

fn hil_run(inst: &mut Instance, controller: &str) -> (std::path::PathBuf, serde_json::Value) {
    let duration = DURATION_S.to_string();
    let (plant, trace, report) = inst.spawn_traced_plant(&duration, &[]);
    let c = inst.spawn_controller(controller, &[]);
    let out = inst.wait(c, Duration::from_secs(120));
    assert!(out.status.success(), "{controller}: {}", stderr(&out));
    let out = inst.wait(plant, Duration::from_secs(120));
    assert!(out.status.success(), "plant: {}", stderr(&out));
    (trace, read_json(&report))
}

fn compare(
    inst: &mut Instance,
    binary: &str,
    controller: &mut impl crane_controller_sdk::Controller,
) {
    let (hil_trace, hil) = hil_run(inst, binary);
    let trace = inst.path("in-process.csv");
    let opts = ClosedLoopOptions {
        trace: Some(trace.clone()),
        trace_every: 1,
        ..ClosedLoopOptions::new(DURATION_S)
    };
    let run = closed_loop(controller, &PlantParams::default(), &opts).expect("closed loop runs");
    let lines = assert_identical_traces(&trace, &hil_trace).lines().count();
    assert_eq!(lines, 20_001 + 1, "header + every plant step");
    let local = serde_json::to_value(&run.finished.report).unwrap();
    assert_eq!(local["characteristics"], hil["characteristics"], "{binary}");
    assert_eq!(local["energy"], hil["energy"], "{binary}");
    assert_eq!(local["steps"], hil["steps"]);
    let c = &run.finished.counters;
    for (key, v) in [
        ("commands_on_time", c.commands_on_time),
        ("missing_commands", c.missing_commands),
        ("rejected_commands", c.rejected_commands),
        ("clamped_commands", c.clamped_commands),
        ("command_timeouts", c.command_timeouts),
    ] {
        assert_eq!(
            hil["counters"][key].as_u64(),
            Some(v),
            "{binary}: counter {key}"
        );
    }
    assert_eq!(c.commands_on_time, 10_000);
}

#[test]
fn in_process_vf_controller_equals_its_lockstep_hil_run_bit_for_bit() {
    let mut inst = Instance::new("in-process-vf");
    // vf-controller's defaults.
    let drive = |ramp_time_s| VfSettings {
        target_speed_rad_s: 95.0,
        ramp_time_s,
        boost_v: 25.0,
        ..VfSettings::default()
    };
    compare(
        &mut inst,
        "vf-controller",
        &mut VfController::new(drive(8.0), drive(3.0)),
    );
}

#[test]
fn in_process_vector_controller_equals_its_lockstep_hil_run_bit_for_bit() {
    let mut inst = Instance::new("in-process-foc");
    // foc-controller's defaults.
    let drive = |bandwidth, ramp| FocSettings {
        speed_bandwidth_rad_s: bandwidth,
        speed_ramp_rad_s2: ramp,
        ..FocSettings::default()
    };
    let mut c = FocController::new([drive(3.0, 8.0), drive(15.0, 30.0)], [95.0, 95.0], None);
    compare(&mut inst, "foc-controller", &mut c);
}
