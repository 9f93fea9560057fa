//! Command modes under lost answers: a V/f controller whose answers are dropped at random
//! (seeded) or that stalls. With the rotating phasor the inverter keeps rotating the last
//! vector and the motor hardly notices; with the αβ hold the vector stops and the motor sees
//! DC for the missing periods.

use crane_controller_sdk::answer_drops::DropAnswers;
use crane_controller_sdk::controller::DriveCommands;
use crane_controller_sdk::wire::{PlantInfo, PlantState};
use crane_controller_sdk::Controller;
use crane_examples::vf::{VfCommandMode, VfController, VfSettings};
use crane_plant::{closed_loop, ClosedLoopOptions, PlantParams};

use crane_hil_tests::{read_json, stderr, stdout, Instance};
use std::time::Duration;

const LONG: Duration = Duration::from_secs(300);

/// Band of the rotor speed of a run with 30 % of the answers dropped around the run without
/// drops, rotating phasor, lockstep [rad/s] (measured: 0.004 rad/s; αβ hold: 0.10 rad/s).
const LOCKSTEP_BAND_RAD_S: f64 = 0.03;

/// The same band for the real-time run, whose controller also misses and answers late on a
/// loaded machine, and whose encoder speed is compared [rad/s].
const REALTIME_BAND_RAD_S: f64 = 0.5;

/// How many control periods the real-time run's alignment with the lockstep run may be off.
const ALIGN: usize = 50;

/// Records the true rotor speeds and current magnitudes the controller is given.
struct Recorder<C> {
    inner: C,
    speeds: Vec<[f64; 2]>,
    encoder: Vec<[f64; 2]>,
    peak_current: [f64; 2],
    faults: [u32; 2],
}

impl<C: Controller> Controller for Recorder<C> {
    fn init(&mut self, info: &PlantInfo) {
        self.inner.init(info);
    }
    fn step(&mut self, s: &PlantState) -> DriveCommands {
        self.inner.step(s)
    }
    fn answer(&mut self, s: &PlantState) -> Option<DriveCommands> {
        self.speeds
            .push([s.slewing.rotor_speed_rad_s, s.derricking.rotor_speed_rad_s]);
        self.encoder.push([
            s.slewing.encoder_speed_rad_s,
            s.derricking.encoder_speed_rad_s,
        ]);
        for (k, d) in [&s.slewing, &s.derricking].into_iter().enumerate() {
            self.peak_current[k] = self.peak_current[k].max(d.i_alpha_a.hypot(d.i_beta_a));
            self.faults[k] |= d.fault;
        }
        self.inner.answer(s)
    }
}

fn vf(mode: VfCommandMode) -> VfController {
    let drive = |ramp_time_s| VfSettings {
        target_speed_rad_s: 95.0,
        ramp_time_s,
        mode,
        ..VfSettings::default()
    };
    VfController::new(drive(8.0), drive(3.0))
}

fn recorder<C>(inner: C) -> Recorder<C> {
    Recorder {
        inner,
        speeds: Vec::new(),
        encoder: Vec::new(),
        peak_current: [0.0; 2],
        faults: [0; 2],
    }
}

/// A 4 s V/f start with `drop` of the answers dropped (seed 13).
fn run(mode: VfCommandMode, drop: f64) -> Recorder<DropAnswers<VfController>> {
    let mut c = recorder(DropAnswers::new(vf(mode), drop, 13).unwrap());
    let r = closed_loop(
        &mut c,
        &PlantParams::default(),
        &ClosedLoopOptions::new(4.0),
    )
    .unwrap();
    let counters = r.finished.counters;
    assert_eq!(counters.missing_commands, c.inner.dropped());
    assert_eq!(counters.command_timeouts, 0);
    eprintln!(
        "{mode:?}, {drop} dropped: {} missing, peak |i1| {:?} A, final speed {:?} rad/s",
        counters.missing_commands,
        c.peak_current,
        c.speeds.last()
    );
    c
}

fn max_dev(a: &[[f64; 2]], b: &[[f64; 2]]) -> [f64; 2] {
    let mut m = [0.0f64; 2];
    for (x, y) in a.iter().zip(b) {
        for k in 0..2 {
            m[k] = m[k].max((x[k] - y[k]).abs());
        }
    }
    m
}

/// Drops every answer in a window of periods (a controller that stalls).
struct Stall<C> {
    inner: C,
    from: u64,
    to: u64,
}

impl<C: Controller> Controller for Stall<C> {
    fn init(&mut self, info: &PlantInfo) {
        self.inner.init(info);
    }
    fn step(&mut self, s: &PlantState) -> DriveCommands {
        self.inner.step(s)
    }
    fn answer(&mut self, s: &PlantState) -> Option<DriveCommands> {
        let a = self.inner.answer(s);
        a.filter(|_| !(self.from..self.to).contains(&s.period_index))
    }
}

/// Lockstep, in-process: 30 % of the answers lost at random. The rotating phasor keeps both
/// drives on the no-drop trajectory within the band; the same drops with the αβ hold leave it
/// by several times the band (the vector stands still for each lost period).
#[test]
fn rotating_phasor_rides_through_30_percent_lost_answers() {
    let base = run(VfCommandMode::RotatingPhasor, 0.0);
    let lossy = run(VfCommandMode::RotatingPhasor, 0.3);
    assert!(
        lossy.inner.dropped() > 11_000,
        "about 30 % of 40 000 periods"
    );
    assert_eq!(lossy.faults, [0, 0], "no trip");
    let dev = max_dev(&base.speeds, &lossy.speeds);
    assert!(
        dev.iter().all(|&d| d < LOCKSTEP_BAND_RAD_S),
        "rotating phasor: speed deviation {dev:?} rad/s"
    );

    let base = run(VfCommandMode::AlphaBeta, 0.0);
    let lossy = run(VfCommandMode::AlphaBeta, 0.3);
    let held = max_dev(&base.speeds, &lossy.speeds);
    assert!(
        held[1] > 2.0 * LOCKSTEP_BAND_RAD_S,
        "αβ hold with the same drops: deviation {held:?} rad/s"
    );
    assert!(held[1] > 10.0 * dev[1], "{held:?} against {dev:?}");
}

/// A controller that stalls for 20 ms (200 periods, a full 50 Hz cycle) during the run-up:
/// the αβ hold applies a DC vector and trips on over-current; the rotating phasor goes on.
#[test]
fn a_20_ms_stall_trips_the_alpha_beta_hold_but_not_the_rotating_phasor() {
    let stall = |mode| {
        let mut c = recorder(Stall {
            inner: vf(mode),
            from: 35_000,
            to: 35_200,
        });
        let r = closed_loop(
            &mut c,
            &PlantParams::default(),
            &ClosedLoopOptions::new(4.0),
        )
        .unwrap();
        assert_eq!(r.finished.counters.missing_commands, 200);
        c
    };
    let phasor = stall(VfCommandMode::RotatingPhasor);
    assert_eq!(phasor.faults, [0, 0], "peak |i1| {:?}", phasor.peak_current);
    let held = stall(VfCommandMode::AlphaBeta);
    assert_eq!(
        held.faults[1],
        crane_controller_sdk::wire::plant_to_controller::fault::OVERCURRENT,
        "peak |i1| {:?}",
        held.peak_current
    );
}

/// Real time, two processes: `vf-controller --mode rotating-phasor --drop-answers 0.3` against
/// `crane-plant serve --clock realtime` for 2 s of simulated time. No trip, no command
/// timeout, at least 25 % of the periods without a command, and the final speed within the
/// band of the lockstep run without drops (shifted by the periods the plant ran before the
/// controller's first command).
#[test]
fn realtime_vf_with_30_percent_lost_answers_keeps_running() {
    let duration = 2.0;
    let mut inst = Instance::new("modes-realtime-drops");
    let report = inst.path("rt.json");
    // The watchdog at 1 s instead of 100 ms: on a loaded CI machine the controller can be
    // descheduled for over 100 ms (seen: 144 ms at load 6.5), which trips the drives by the
    // watchdog, correctly, but that is not what this test is about: the missed periods here
    // are the controller's 30 % dropped answers, which must not trip anything.
    let plant = inst.spawn_plant(&[
        "--clock",
        "realtime",
        "--duration",
        &duration.to_string(),
        "--command-timeout-ms",
        "1000",
        "--report-json",
        report.to_str().unwrap(),
    ]);
    let ctrl = inst.spawn_controller(
        "vf-controller",
        &[
            "--mode",
            "rotating-phasor",
            "--drop-answers",
            "0.3",
            "--drop-seed",
            "13",
            "--json",
        ],
    );
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "{}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "{}", stderr(&p));
    let r = read_json(&report);
    let counters = &r["counters"];
    let n = |k: &str| counters[k].as_u64().unwrap();
    assert_eq!(n("command_timeouts"), 0, "{r}");
    let periods = r["steps"].as_u64().unwrap() / 2;
    let answered = n("commands_on_time") + n("missing_commands");
    assert!(
        n("missing_commands") * 4 >= answered,
        "at least 25 % missing: {counters}"
    );
    let stats: serde_json::Value = serde_json::from_str(stdout(&c).trim()).unwrap();
    for drive in ["slewing", "derricking"] {
        assert_eq!(stats[drive]["tripped"], false, "{drive}: {stats}");
    }
    // The lockstep run without drops, aligned on the controller's first command.
    let first = periods - answered;
    let base = run(VfCommandMode::RotatingPhasor, 0.0);
    let last = (stats["sim_time_s"].as_f64().unwrap() / 1e-4).round() as u64;
    // The alignment is known only to a few periods: answers dropped before the first one the
    // plant sees, and late answers, shift the controller's timeline against the plant's. The
    // speed is compared with the reference's range over ±ALIGN periods around the estimate.
    let at = (last - first) as usize;
    let window = &base.encoder[at.saturating_sub(ALIGN)..(at + ALIGN + 1).min(base.encoder.len())];
    for (k, drive) in ["slewing", "derricking"].into_iter().enumerate() {
        let speed = stats[drive]["final_speed_rad_s"].as_f64().unwrap();
        let lo = window.iter().map(|e| e[k]).fold(f64::INFINITY, f64::min);
        let hi = window
            .iter()
            .map(|e| e[k])
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            speed > lo - REALTIME_BAND_RAD_S && speed < hi + REALTIME_BAND_RAD_S,
            "{drive}: {speed} rad/s against {lo}..{hi} rad/s (lockstep, no drops, ±{ALIGN} periods)"
        );
    }
}
