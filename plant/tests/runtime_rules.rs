//! The per-period rules of the core, attacked directly (no processes): a stuck or stale
//! controller, pause/resume toggling over a dead controller, invalid commands, a lost
//! controller, a flooded or abused control service, extreme fault values. Each rule here was
//! reachable only through multi-process tests before the core existed.

use crane_controller_sdk::wire::control::{control_kind as kind, control_status as status};
use crane_controller_sdk::wire::plant_to_controller::{fault, status as drive_status};
use crane_controller_sdk::wire::{ControlRequest, ControllerCommand, DriveCommand, PlantState};
use crane_plant::runtime::{Liveness, Offer, Pacing, Runtime, RuntimeError, RuntimeOptions};
use crane_plant::{Plant, PlantParams};

/// 10 ms at the default 100 µs control period.
const TIMEOUT_S: f64 = 0.01;
const TIMEOUT_PERIODS: u64 = 100;

fn runtime(pacing: Pacing) -> Runtime {
    let plant = Plant::new(&PlantParams::default()).unwrap();
    let opts = RuntimeOptions {
        pacing,
        command_timeout_s: TIMEOUT_S,
        ..RuntimeOptions::lockstep()
    };
    Runtime::new(plant, opts).unwrap()
}

fn command(answers: u64, u: f64) -> ControllerCommand {
    ControllerCommand {
        answers_period: answers,
        send_monotonic_ns: 0,
        slewing: DriveCommand::enabled(u, 0.0),
        derricking: DriveCommand::enabled(u, 0.0),
    }
}

fn request(kind: u32, drive: u32, at: f64, v: [f64; 3]) -> ControlRequest {
    ControlRequest {
        kind,
        drive,
        at_sim_time_s: at,
        value1: v[0],
        value2: v[1],
        value3: v[2],
    }
}

/// One period: begin, state, offer `cmd` (if any), close. Returns the state published.
fn period(rt: &mut Runtime, cmd: Option<ControllerCommand>, l: Liveness) -> PlantState {
    rt.begin_period().unwrap();
    let st = rt.state();
    if let Some(c) = cmd {
        rt.offer(&c);
    }
    rt.close_period(l).unwrap();
    st
}

fn tripped(st: &PlantState) -> bool {
    st.slewing.status == drive_status::TRIPPED
        && st.slewing.fault == fault::COMMAND_TIMEOUT
        && st.derricking.fault == fault::COMMAND_TIMEOUT
}

#[test]
fn a_controller_stuck_on_one_old_answer_trips_the_drives_in_real_time() {
    let mut rt = runtime(Pacing::Realtime);
    period(&mut rt, Some(command(0, 50.0)), Liveness::Alive);
    // From now on it re-sends its answer to period 0, several times a period.
    let mut trip_at = None;
    for k in 1..(3 * TIMEOUT_PERIODS) {
        rt.begin_period().unwrap();
        let st = rt.state();
        if tripped(&st) && trip_at.is_none() {
            trip_at = Some(k);
        }
        for _ in 0..3 {
            let o = rt.offer(&command(0, 50.0));
            // Period 1 may still take the answer to period 0 as late; never later.
            assert!(k == 1 || o == Offer::Stale, "period {k}: {o:?}");
        }
        rt.close_period(Liveness::Alive).unwrap();
    }
    // Valid at period 0 and (late) period 1; starved from then on.
    assert_eq!(
        trip_at,
        Some(1 + TIMEOUT_PERIODS + 1),
        "trip after the timeout, not before"
    );
    let c = rt.counters();
    assert_eq!(c.late_commands, 1);
    assert_eq!(c.command_timeouts, 2);
    assert_eq!(c.commands_on_time, 1);
    assert!(c.stale_commands >= 3 * (3 * TIMEOUT_PERIODS - 3));
}

#[test]
fn a_command_late_by_one_period_is_applied_and_keeps_the_drives_alive() {
    let mut rt = runtime(Pacing::Realtime);
    period(&mut rt, Some(command(0, 50.0)), Liveness::Alive);
    for k in 1..(5 * TIMEOUT_PERIODS) {
        let st = period(&mut rt, Some(command(k - 1, 50.0)), Liveness::Alive);
        assert_eq!(st.slewing.status, drive_status::RUNNING, "period {k}");
    }
    let c = rt.counters();
    assert_eq!(c.late_commands, 5 * TIMEOUT_PERIODS - 1);
    assert_eq!(c.command_timeouts, 0);
}

#[test]
fn answers_to_future_periods_are_stale_and_never_applied() {
    for pacing in [Pacing::Lockstep, Pacing::Realtime] {
        let mut rt = runtime(pacing);
        rt.begin_period().unwrap();
        rt.state();
        for answers in [1, 2, u64::MAX] {
            assert_eq!(rt.offer(&command(answers, 50.0)), Offer::Stale);
        }
        rt.close_period(Liveness::Alive).unwrap();
        assert!(!rt.controller_seen(), "{pacing:?}: nothing was taken");
        assert_eq!(rt.counters().stale_commands, 3);
    }
}

#[test]
fn toggling_pause_and_resume_cannot_mask_a_dead_controller() {
    for pacing in [Pacing::Lockstep, Pacing::Realtime] {
        let mut rt = runtime(pacing);
        period(&mut rt, Some(command(0, 50.0)), Liveness::Alive);
        // The controller is dead (nothing comes); a control client pauses and resumes
        // between every period, as often as it likes.
        let mut periods_run = 1;
        let st = loop {
            for _ in 0..3 {
                rt.submit(&request(kind::PAUSE, 0, -1.0, [0.0; 3]));
                rt.begin_period().unwrap();
                assert!(rt.paused());
                rt.paused_state();
                rt.submit(&request(kind::RESUME, 0, -1.0, [0.0; 3]));
                rt.begin_period().unwrap();
                assert!(!rt.paused());
            }
            let st = rt.state();
            if tripped(&st) || periods_run > 3 * TIMEOUT_PERIODS {
                break st;
            }
            rt.close_period(Liveness::Alive).unwrap();
            periods_run += 1;
        };
        assert!(tripped(&st), "{pacing:?}: never tripped");
        assert_eq!(
            periods_run,
            TIMEOUT_PERIODS + 1,
            "{pacing:?}: paused time never counts"
        );
    }
}

#[test]
fn invalid_commands_trip_after_the_timeout_in_simulated_time() {
    let mut rt = runtime(Pacing::Lockstep);
    let mut nan = command(0, f64::NAN);
    for k in 0..=TIMEOUT_PERIODS {
        nan.answers_period = k;
        let st = period(&mut rt, Some(nan), Liveness::Alive);
        assert!(!tripped(&st), "tripped early at period {k}");
    }
    assert!(tripped(&rt.state()));
    assert_eq!(rt.counters().rejected_commands, 2 * (TIMEOUT_PERIODS + 1));
}

#[test]
fn a_live_lockstep_controller_is_never_tripped_however_long_the_run() {
    let mut rt = runtime(Pacing::Lockstep);
    for k in 0..(10 * TIMEOUT_PERIODS) {
        let st = period(&mut rt, Some(command(k, 50.0)), Liveness::Alive);
        let expected = if k == 0 {
            drive_status::OFF
        } else {
            drive_status::RUNNING
        };
        assert_eq!(st.slewing.status, expected, "period {k}");
    }
    assert_eq!(rt.counters().command_timeouts, 0);
}

#[test]
fn a_lost_controller_trips_every_drive_once_and_a_new_one_takes_over() {
    let mut rt = runtime(Pacing::Lockstep);
    period(&mut rt, Some(command(0, 50.0)), Liveness::Alive);
    period(&mut rt, None, Liveness::Lost);
    for _ in 0..10 {
        period(&mut rt, None, Liveness::Lost);
    }
    assert!(tripped(&rt.state()));
    assert_eq!(rt.counters().command_timeouts, 2);
    let k = rt.plant().period_index();
    rt.close_period(Liveness::Alive).unwrap();
    // A successor's valid command clears the command timeout.
    let st = period(&mut rt, Some(command(k + 1, 50.0)), Liveness::Alive);
    assert!(
        tripped(&st),
        "the state before its command still shows the trip"
    );
    assert_eq!(rt.state().slewing.status, drive_status::RUNNING);
}

#[test]
fn a_reset_restarts_the_watchdog_with_the_period_index() {
    let mut rt = runtime(Pacing::Realtime);
    for k in 0..(2 * TIMEOUT_PERIODS) {
        period(&mut rt, Some(command(k, 50.0)), Liveness::Alive);
    }
    rt.submit(&request(kind::RESET, 0, -1.0, [0.0; 3]));
    rt.begin_period().unwrap();
    assert_eq!(rt.plant().period_index(), 0);
    let mut trip_at = None;
    for k in 0..(3 * TIMEOUT_PERIODS) {
        if k > 0 {
            rt.begin_period().unwrap();
        }
        if tripped(&rt.state()) && trip_at.is_none() {
            trip_at = Some(k);
        }
        rt.close_period(Liveness::Alive).unwrap();
    }
    assert_eq!(trip_at, Some(TIMEOUT_PERIODS + 1));
}

#[test]
fn a_full_schedule_never_blocks_immediate_requests_and_times_are_bounded_to_the_run() {
    let plant = Plant::new(&PlantParams::default()).unwrap();
    let opts = RuntimeOptions {
        duration_s: Some(100.0),
        ..RuntimeOptions::lockstep()
    };
    let mut rt = Runtime::new(plant, opts).unwrap();
    let wind = |at| request(kind::WIND, 0, at, [1.0, 0.0, 0.0]);
    for id in 1..=64 {
        let r = rt.submit(&wind(50.0));
        assert_eq!((r.status, r.request_id), (status::ACCEPTED, id));
    }
    assert_eq!(rt.submit(&wind(60.0)).status, status::SCHEDULE_FULL);
    for k in [kind::PAUSE, kind::RESUME, kind::CLEAR_FAULTS, kind::RESET] {
        let r = rt.submit(&request(k, 0, -1.0, [0.0; 3]));
        assert_eq!((r.status, r.request_id), (status::ACCEPTED, 0), "kind {k}");
    }
    assert_eq!(
        rt.submit(&request(kind::PHASE_LOSS, 1, -1.0, [0.0; 3]))
            .status,
        status::ACCEPTED
    );
    assert_eq!(rt.submit(&wind(1e300)).status, status::BEYOND_RUN);
    assert_eq!(rt.submit(&wind(100.5)).status, status::BEYOND_RUN);
    let cancel = |id: f64| request(kind::CANCEL, 0, 5.0, [id, 0.0, 0.0]);
    assert_eq!(rt.submit(&cancel(7.0)).status, status::ACCEPTED);
    assert_eq!(rt.submit(&cancel(7.0)).status, status::UNKNOWN_ID);
    assert_eq!(rt.submit(&cancel(0.5)).status, status::BAD_VALUE);
    assert_eq!(
        rt.submit(&wind(60.0)).status,
        status::ACCEPTED,
        "room after a cancel"
    );
    assert_eq!(rt.submit(&cancel(0.0)).status, status::ACCEPTED);
    for _ in 0..64 {
        assert_eq!(
            rt.submit(&wind(70.0)).status,
            status::ACCEPTED,
            "all cancelled"
        );
    }
}

/// Every f64 a state carries.
fn floats(st: &PlantState) -> Vec<f64> {
    let mut v = vec![st.sim_time_s];
    for d in [&st.slewing, &st.derricking] {
        v.extend([
            d.i_a_a,
            d.i_b_a,
            d.i_c_a,
            d.i_alpha_a,
            d.i_beta_a,
            d.encoder_angle_rad,
            d.encoder_speed_rad_s,
            d.dc_link_voltage_v,
            d.rotor_flux_alpha_wb,
            d.rotor_flux_beta_wb,
            d.torque_nm,
            d.u_alpha_v,
            d.u_beta_v,
            d.power_w,
            d.rotor_speed_rad_s,
            d.rotor_angle_rad,
        ]);
    }
    let c = &st.crane;
    v.extend([
        c.alpha_rad,
        c.phi_rad,
        c.psi_rad,
        c.x_m,
        c.z_m,
        c.beta_rad,
        c.alpha_rate_rad_s,
        c.phi_rate_rad_s,
        c.psi_rate_rad_s,
        c.x_rate_m_s,
        c.z_rate_m_s,
        c.beta_rate_rad_s,
        c.sway_along_rad,
        c.sway_perpendicular_rad,
        c.sway_total_rad,
        c.rope_force_n,
        c.tower_torque_nm,
    ]);
    v
}

#[test]
fn no_fault_value_however_extreme_makes_a_state_non_finite() {
    let extremes = [
        f64::NAN,
        f64::INFINITY,
        -f64::INFINITY,
        f64::MAX,
        -f64::MAX,
        1e308,
        1e306,
        1e300,
        -1e300,
        1e7,
        1e5,
        2000.0,
        std::f64::consts::TAU,
        1000.0,
        -1000.0,
        f64::MIN_POSITIVE,
        0.0,
        -0.0,
    ];
    let kinds = [
        kind::LOAD_MASS,
        kind::WIND,
        kind::PHASE_LOSS,
        kind::DC_LINK,
        kind::ENCODER,
        kind::CURRENT_OFFSET,
    ];
    let (mut accepted, mut refused) = (0, 0);
    for k in kinds {
        for x in extremes {
            for slot in 0..3 {
                let mut v = match k {
                    kind::ENCODER => [2.0, 0.01, 0.0],
                    kind::LOAD_MASS => [6000.0, 0.0, 0.0],
                    kind::DC_LINK => [400.0, 0.0, 0.0],
                    _ => [0.0; 3],
                };
                v[slot] = x;
                let mut rt = runtime(Pacing::Lockstep);
                let r = rt.submit(&request(k, 1, -1.0, v));
                if r.status != status::ACCEPTED {
                    refused += 1;
                    continue;
                }
                accepted += 1;
                // 20 ms under a strong, valid command with the fault in force.
                for p in 0..200 {
                    rt.begin_period().unwrap();
                    let st = rt.state();
                    let bad: Vec<f64> =
                        floats(&st).into_iter().filter(|f| !f.is_finite()).collect();
                    assert!(
                        bad.is_empty(),
                        "kind {k} value{} = {x}: published {bad:?}",
                        slot + 1
                    );
                    rt.offer(&command(p, 300.0));
                    match rt.close_period(Liveness::Alive) {
                        Ok(_) => {}
                        Err(RuntimeError::Diverged { .. }) => {
                            panic!("kind {k} value{} = {x} accepted but diverged", slot + 1)
                        }
                        Err(e) => panic!("{e}"),
                    }
                }
            }
        }
    }
    assert!(
        accepted > 50 && refused > 50,
        "{accepted} accepted, {refused} refused"
    );
}

#[test]
fn a_non_finite_plant_state_stops_the_run_with_an_error() {
    let mut plant = Plant::new(&PlantParams::default()).unwrap();
    let mut y = *plant.state();
    y[0] = f64::NAN;
    plant.set_state(y);
    let mut rt = Runtime::new(plant, RuntimeOptions::lockstep()).unwrap();
    rt.begin_period().unwrap();
    rt.state();
    assert!(matches!(
        rt.close_period(Liveness::Alive),
        Err(RuntimeError::Diverged { step: 1, .. })
    ));
}

/// Each command mode is decoded at the boundary, checked and reported: a valid command of each
/// mode is applied and `command_mode` says which; an oversized phasor is clamped to the
/// voltage limit and flagged; a negative amplitude, a duty cycle outside 0..1, a non-finite
/// angle and an unknown mode are rejected, counted, flagged, and the previous reference stays
/// in force.
#[test]
fn command_modes_are_decoded_checked_and_reported() {
    use crane_controller_sdk::wire::controller_to_plant::command_mode as mode;
    use crane_controller_sdk::wire::plant_to_controller::command_flags as flags;
    let mut rt = runtime(Pacing::Lockstep);
    let both = |p: u64, d: DriveCommand| ControllerCommand {
        answers_period: p,
        send_monotonic_ns: 0,
        slewing: d,
        derricking: d,
    };
    let limit = PlantParams::default()
        .slewing_drive
        .inverter
        .voltage_limit();
    let valid = [
        (DriveCommand::enabled(10.0, 0.0), mode::ALPHA_BETA_HOLD),
        (
            DriveCommand::rotating_phasor(50.0, 0.3, 314.0),
            mode::ROTATING_PHASOR,
        ),
        (
            DriveCommand::duty_cycles([0.6, 0.5, 0.4]),
            mode::DUTY_CYCLES,
        ),
    ];
    for (k, (cmd, m)) in valid.into_iter().enumerate() {
        period(&mut rt, Some(both(k as u64, cmd)), Liveness::Alive);
        let st = rt.state();
        assert_eq!(st.slewing.command_mode, m);
        assert_eq!(st.slewing.command_flags, 0);
    }
    let p = rt.plant().period_index();
    period(
        &mut rt,
        Some(both(
            p,
            DriveCommand::rotating_phasor(10.0 * limit, 0.0, 314.0),
        )),
        Liveness::Alive,
    );
    let st = rt.state();
    assert_eq!(st.slewing.command_flags, flags::CLAMPED);
    assert_eq!(rt.counters().clamped_commands, 2);
    // Saturated onto u_dc/√3 of the actual link voltage at the state's instant (the link has
    // sagged a little below the nominal 560 V under the earlier commands).
    let u = st.slewing.u_alpha_v.hypot(st.slewing.u_beta_v);
    let actual = st.slewing.dc_link_true_voltage_v / 3f64.sqrt();
    assert!(
        (u - actual).abs() < 1e-9 * actual && actual < limit && actual > 0.99 * limit,
        "{u} V against the actual limit {actual} V (nominal {limit} V)"
    );

    let unknown = DriveCommand {
        mode: 7,
        ..DriveCommand::enabled(1.0, 0.0)
    };
    let bad = [
        DriveCommand::rotating_phasor(-1.0, 0.0, 314.0),
        DriveCommand::rotating_phasor(10.0, f64::NAN, 314.0),
        DriveCommand::duty_cycles([0.5, 1.2, 0.5]),
        DriveCommand::duty_cycles([0.5, -0.01, 0.5]),
        unknown,
    ];
    for (k, cmd) in bad.into_iter().enumerate() {
        let p = rt.plant().period_index();
        period(&mut rt, Some(both(p, cmd)), Liveness::Alive);
        let st = rt.state();
        assert_eq!(st.slewing.command_flags, flags::REJECTED, "{cmd:?}");
        assert_eq!(rt.counters().rejected_commands, 2 * (k as u64 + 1));
        assert_eq!(
            st.slewing.command_mode,
            mode::ROTATING_PHASOR,
            "the clamped phasor stays in force"
        );
    }
    // A disabling command of an unknown mode is still taken.
    let p = rt.plant().period_index();
    let off = DriveCommand {
        mode: 7,
        ..DriveCommand::disabled()
    };
    period(&mut rt, Some(both(p, off)), Liveness::Alive);
    assert_eq!(rt.state().slewing.status, drive_status::OFF);
}
