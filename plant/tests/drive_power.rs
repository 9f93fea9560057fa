//! The power stage around the motors: DC link (rectifier, capacitor, brake chopper, voltage
//! trips), the inverter's true off state (freewheeling diode bridge), the SVPWM voltage limit
//! and the brake's delays. Each test names the planted error it catches in docs/model.md §14.

use crane_plant::model::idx;
use crane_plant::model::{
    BrakeState, DriveId, Fault, InverterStatus, Plant, PlantParams, StateVector, VoltageCommand,
    VoltageReference,
};
use crane_plant::offline::GridSource;
use std::f64::consts::{PI, TAU};

/// A V/f drive: one command per control period at frequency `f` [Hz] (phase angle integrated),
/// amplitude U_m·f/50 plus a small boost.
struct VoverF {
    angle: f64,
}

impl VoverF {
    fn command(&mut self, p: &PlantParams, f: f64) -> VoltageCommand {
        let u = p.grid.amplitude() * f / 50.0 + 8.0;
        let c = VoltageCommand {
            reference: VoltageReference::AlphaBetaHold([
                u * self.angle.cos(),
                u * self.angle.sin(),
            ]),
            enable: true,
            fault_reset: false,
        };
        self.angle = (self.angle + TAU * f * p.simulation.control_period_s) % TAU;
        c
    }
}

const OFF: VoltageCommand = VoltageCommand {
    reference: VoltageReference::AlphaBetaHold([0.0, 0.0]),
    enable: false,
    fault_reset: false,
};

/// The non-negative dissipation accumulators (each RK4 increment is a positive combination of
/// non-negative rates) and the diode term (with its conduction-stop jumps).
const LOSSES: [(usize, &str); 6] = [
    (idx::E_COPPER, "copper"),
    (idx::E_DAMPING, "damping"),
    (idx::E_FRICTION, "friction"),
    (idx::E_DRIVE, "gear and brake"),
    (idx::E_LINE, "supply line"),
    (idx::E_CHOPPER, "chopper"),
];

/// Checks every dissipation's increment over each step.
struct LossMonitor {
    last: StateVector,
    last_diode: f64,
}

impl LossMonitor {
    fn new(plant: &Plant) -> Self {
        Self {
            last: *plant.state(),
            last_diode: 0.0,
        }
    }

    fn check(&mut self, plant: &Plant) {
        let y = plant.state();
        for (i, name) in LOSSES {
            assert!(
                y[i] >= self.last[i],
                "{name} loss decreased at t = {}: {} -> {}",
                plant.time(),
                self.last[i],
                y[i]
            );
        }
        let diode = plant.energy_balance().diode_j;
        assert!(
            diode >= self.last_diode - 1e-9 * diode.abs().max(1.0),
            "diode loss decreased at t = {}: {} -> {diode}",
            plant.time(),
            self.last_diode
        );
        self.last = *y;
        self.last_diode = diode;
    }
}

/// The slewing drive alone: 50 Hz for `run_s`, then its frequency ramped down to 5 Hz over
/// `ramp_s` (the motor runs above synchronous speed: generator, power back into the link),
/// then held for 1 s. Returns the plant and the largest link voltage.
fn slewing_deceleration(p: &PlantParams, run_s: f64, ramp_s: f64) -> (Plant, f64) {
    let mut plant = Plant::new(p).unwrap();
    let mut vf = VoverF { angle: 0.0 };
    let mut monitor = LossMonitor::new(&plant);
    let mut u_max = 0.0f64;
    let end = run_s + ramp_s + 1.0;
    while plant.time() < end {
        if plant.at_control_boundary() {
            let t = plant.time();
            let f = if t < run_s {
                50.0
            } else {
                (50.0 - 45.0 * (t - run_s) / ramp_s).max(5.0)
            };
            let slew = vf.command(p, f);
            plant.apply_commands([slew, OFF]);
        }
        plant.step();
        monitor.check(&plant);
        u_max = u_max.max(plant.dc_link_voltage(DriveId::Slewing));
    }
    (plant, u_max)
}

#[test]
fn slewing_deceleration_trips_on_overvoltage_without_chopper_and_not_with_it() {
    let mut p = PlantParams::default();
    p.dc_link.chopper_enabled = false;
    let (plant, u_max) = slewing_deceleration(&p, 3.0, 4.0);
    let inv = plant.inverter(DriveId::Slewing);
    assert_eq!(inv.fault(), Fault::Overvoltage, "u_max {u_max} V");
    assert_eq!(inv.status(), InverterStatus::Tripped);
    assert!(u_max > p.dc_link.overvoltage_trip_v);

    let p = PlantParams::default();
    let (plant, u_max) = slewing_deceleration(&p, 3.0, 4.0);
    let inv = plant.inverter(DriveId::Slewing);
    assert_eq!(inv.fault(), Fault::None, "u_max {u_max} V");
    assert!(
        u_max > p.dc_link.chopper_on_v && u_max < p.dc_link.overvoltage_trip_v,
        "the chopper held the link: {u_max} V"
    );
    let e = plant.energy_balance();
    // The braking energy went into the resistor and the balance closes with it.
    assert!(e.chopper_j > 100.0, "{e:?}");
    assert!(e.residual_rel().abs() < 1e-7, "{e:?}");
    assert!(
        e.motor_input_j < e.input_j,
        "the motor fed energy back: {e:?}"
    );
}

#[test]
fn every_dissipation_is_non_negative_at_every_step_of_the_paper_scenario() {
    let p = PlantParams::default();
    let mut plant = Plant::new(&p).unwrap();
    let grid = GridSource::new(&p.grid);
    let mut monitor = LossMonitor::new(&plant);
    while plant.time() < 20.0 {
        if plant.at_control_boundary() {
            plant.apply_commands(grid.commands(plant.time()));
        }
        plant.step();
        monitor.check(&plant);
    }
    let e = plant.energy_balance();
    assert!(e.line_j > 0.0 && e.diode_j > 0.0, "{e:?}");
    assert!(e.residual_rel().abs() < 1e-7, "{e:?}");
}

/// Both motors direct-on-line for 15 s (steady state near rated speed), then both inverters
/// off.
/// Samples after each step: (time since switch-off [s], |i1| [A], torque [N·m], link [V],
/// speed [rad/s]) of the slewing drive.
type OffSample = (f64, f64, f64, f64, f64);

fn switched_off_at_speed(p: &PlantParams, link_v: Option<f64>) -> (Plant, Vec<OffSample>) {
    let mut plant = Plant::new(p).unwrap();
    let grid = GridSource::new(&p.grid);
    let t_off = 15.0;
    let mut samples = Vec::new();
    while plant.time() < t_off + 0.5 {
        if plant.at_control_boundary() {
            let t = plant.time();
            if t < t_off {
                plant.apply_commands(grid.commands(t));
            } else {
                if let (Some(v), true) = (link_v, (t - t_off).abs() < 1e-9) {
                    plant.set_dc_link_voltage(DriveId::Slewing, v);
                }
                plant.apply_commands([OFF; 2]);
            }
        }
        plant.step();
        let o = plant.drive_outputs(DriveId::Slewing);
        samples.push((
            plant.time() - t_off,
            o.stator_current[0].hypot(o.stator_current[1]),
            o.torque_nm,
            plant.dc_link_voltage(DriveId::Slewing),
            o.rotor_speed_rad_s,
        ));
    }
    (plant, samples)
}

#[test]
fn inverter_off_at_rated_speed_stops_current_and_torque() {
    let p = PlantParams::default();
    let (plant, s) = switched_off_at_speed(&p, None);
    let before = s.iter().rev().find(|x| x.0 < 0.0).unwrap();
    assert!(before.1 > 5.0, "running current before: {before:?}");
    // Rotor time constant L2/R2.
    let m = &p.slewing_drive.motor;
    let tau_r = (m.rotor_leakage_inductance_h + m.mutual_inductance_h) / m.rotor_resistance_ohm;
    // The back-EMF (line-to-line peak ≈ √3·k_r·p·ω·|ψ2| ≈ 430 V) stays below the 560 V link:
    // once the stator current has reached zero the diodes block for good.
    let zero_from = s
        .iter()
        .filter(|x| x.0 > 0.0 && x.1 != 0.0)
        .map(|x| x.0)
        .fold(0.0, f64::max);
    assert!(
        zero_from < tau_r,
        "current zero from {zero_from} s on (τ_r {tau_r} s)"
    );
    for x in s.iter().filter(|x| x.0 > zero_from + 1e-9) {
        assert_eq!(
            (x.1, x.2),
            (0.0, 0.0),
            "no current, no braking torque: {x:?}"
        );
    }
    assert!(plant.energy_balance().residual_rel().abs() < 1e-7);
}

#[test]
fn below_the_back_emf_peak_the_diodes_conduct_and_charge_the_link() {
    let p = PlantParams::default();
    let v = 250.0;
    let (plant, s) = switched_off_at_speed(&p, Some(v));
    let after: Vec<_> = s.iter().filter(|x| x.0 > 0.0).collect();
    let i_max = after.iter().map(|x| x.1).fold(0.0, f64::max);
    let u_max = after.iter().map(|x| x.3).fold(0.0, f64::max);
    let m_min = after.iter().map(|x| x.2).fold(0.0, f64::min);
    assert!(i_max > 2.0, "diode current flows: {i_max} A");
    assert!(u_max > v + 20.0, "and charges the link: {u_max} V");
    assert!(
        m_min < 0.0,
        "with a generator's braking torque: {m_min} N·m"
    );
    assert!(plant.energy_balance().residual_rel().abs() < 1e-7);
}

#[test]
fn svpwm_limit_is_the_largest_sinusoid_the_bridge_can_synthesise() {
    // Independent value: a two-level bridge puts each terminal between the rails; a vector u
    // is realisable iff max − min of its phase voltages ≤ u_dc (the zero sequence is free).
    let p = PlantParams::default();
    let mut plant = Plant::new(&p).unwrap();
    let u_dc = plant.dc_link_voltage(DriveId::Slewing);
    let axes = [0.0, -TAU / 3.0, TAU / 3.0];
    let spread = |u: [f64; 2]| {
        let v: Vec<f64> = axes
            .iter()
            .map(|a| u[0] * f64::cos(*a) + u[1] * f64::sin(-*a))
            .collect();
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
    };
    let mut widest = 0.0f64;
    for k in 0..360 {
        let th = f64::from(k) * PI / 180.0;
        let cmd = VoltageCommand {
            reference: VoltageReference::AlphaBetaHold([1e3 * th.cos(), 1e3 * th.sin()]),
            enable: true,
            fault_reset: false,
        };
        plant.apply_commands([cmd, OFF]);
        let u = plant.applied_voltage(DriveId::Slewing);
        let mag = u[0].hypot(u[1]);
        assert!((mag - 560.0 / 3f64.sqrt()).abs() < 1e-9, "|u| = {mag} V");
        assert!(spread(u) <= u_dc * (1.0 + 1e-12), "realisable at {k}°");
        widest = widest.max(spread(u) / u_dc);
    }
    // The circle touches the hexagon: 0.1 % more would not be realisable.
    assert!(widest * 1.001 > 1.0, "{widest}");
}

/// Both motors direct-on-line for 15 s (steady state), then the slewing drive trips. Returns
/// the mean slewing motor speed over the first `window_s` after the trip and checks the brake
/// states against the engage delay.
fn slewing_trip(p: &PlantParams, window_s: f64) -> (f64, f64) {
    let mut plant = Plant::new(p).unwrap();
    let grid = GridSource::new(&p.grid);
    let t_trip = 15.0;
    let d = DriveId::Slewing;
    let delay = p.slewing_drive.brake_engage_delay_s;
    let (mut sum, mut n, mut w0) = (0.0, 0.0, 0.0);
    while plant.time() < t_trip + window_s {
        if plant.at_control_boundary() {
            plant.apply_commands(grid.commands(plant.time()));
        }
        if (plant.time() - t_trip).abs() < 1e-9 {
            assert_eq!(plant.brake_state(d), BrakeState::Released);
            w0 = plant.drive_outputs(d).rotor_speed_rad_s;
            plant.inverter_mut(d).trip(Fault::Overcurrent);
        }
        plant.step();
        let dt = plant.time() - t_trip;
        if dt > 0.0 {
            let expected = if dt < delay - 1e-6 {
                BrakeState::Engaging
            } else {
                BrakeState::Engaged
            };
            assert_eq!(plant.brake_state(d), expected, "at {dt} s after the trip");
            sum += plant.drive_outputs(d).rotor_speed_rad_s;
            n += 1.0;
        }
    }
    (w0, sum / n)
}

#[test]
fn after_a_trip_the_drive_coasts_until_the_brake_engages() {
    let p = PlantParams::default();
    let window = p.slewing_drive.brake_engage_delay_s * 0.9;
    let (w0, coasting) = slewing_trip(&p, window);
    // The same trip with a brake that engages at once.
    let mut at_once = p.clone();
    at_once.slewing_drive.brake_engage_delay_s = 0.0;
    let (_, braked) = slewing_trip(&at_once, window);
    assert!(w0 > 90.0, "tripped at {w0} rad/s");
    // Coasting, the motor side keeps turning with the slewing part (it oscillates on the
    // drive's elasticity); braked, it is stopped within a few ms.
    assert!(
        coasting > 0.5 * w0,
        "coasted at {coasting} rad/s on average"
    );
    assert!(
        braked < 0.2 * w0,
        "braked at once: {braked} rad/s on average"
    );
}

#[test]
fn the_drive_holds_against_the_brake_while_it_releases() {
    let p = PlantParams::default();
    let mut plant = Plant::new(&p).unwrap();
    let mut vf = VoverF { angle: 0.0 };
    let d = DriveId::Slewing;
    let delay = p.slewing_drive.brake_release_delay_s;
    let mut w_releasing = 0.0f64;
    while plant.time() < delay + 0.3 {
        if plant.at_control_boundary() {
            let c = vf.command(&p, 5.0);
            plant.apply_commands([c, OFF]);
        }
        plant.step();
        let w = plant.drive_outputs(d).rotor_speed_rad_s;
        if plant.time() < delay - 1e-3 {
            assert_eq!(plant.brake_state(d), BrakeState::Releasing);
            w_releasing = w_releasing.max(w.abs());
        }
    }
    assert_eq!(plant.brake_state(d), BrakeState::Released);
    let w = plant.drive_outputs(d).rotor_speed_rad_s;
    assert!(w_releasing < 0.5, "held by the brake: {w_releasing} rad/s");
    assert!(w > 5.0, "turns once released: {w} rad/s");
}

#[test]
fn undervoltage_trips_only_a_running_drive_and_latches_until_a_reset() {
    let p = PlantParams::default();
    let mut plant = Plant::new(&p).unwrap();
    let mut vf = VoverF { angle: 0.0 };
    let period = |plant: &mut Plant, slew: VoltageCommand| {
        for _ in 0..plant.steps_per_period() {
            if plant.at_control_boundary() {
                plant.apply_commands([slew, OFF]);
            }
            plant.step();
        }
    };
    // A sag below the trip level on a stopped drive: no trip.
    let sag = p.dc_link.undervoltage_trip_v - 50.0;
    plant.set_dc_link_voltage(DriveId::Derricking, sag);
    plant.set_dc_link_voltage(DriveId::Slewing, sag);
    for _ in 0..100 {
        period(&mut plant, OFF);
    }
    assert_eq!(plant.inverter(DriveId::Derricking).fault(), Fault::None);
    // Running: trips at once, and stays tripped after the supply has recovered.
    let c = vf.command(&p, 20.0);
    period(&mut plant, c);
    assert_eq!(
        plant.inverter(DriveId::Slewing).fault(),
        Fault::Undervoltage
    );
    plant.set_dc_link_voltage(DriveId::Slewing, p.slewing_drive.inverter.dc_link_voltage_v);
    for _ in 0..10 {
        let c = vf.command(&p, 20.0);
        period(&mut plant, c);
    }
    assert_eq!(
        plant.inverter(DriveId::Slewing).status(),
        InverterStatus::Tripped
    );
    let reset = VoltageCommand {
        fault_reset: true,
        ..OFF
    };
    period(&mut plant, reset);
    let c = vf.command(&p, 20.0);
    period(&mut plant, c);
    assert_eq!(
        plant.inverter(DriveId::Slewing).status(),
        InverterStatus::Running
    );
    assert!(plant.energy_balance().residual_rel().abs() < 1e-7);
}

#[test]
fn a_shared_link_is_one_capacitor_for_both_drives() {
    let mut p = PlantParams::default();
    p.dc_link.shared = true;
    let mut plant = Plant::new(&p).unwrap();
    let grid = GridSource::new(&p.grid);
    let mut separate = Plant::new(&PlantParams::default()).unwrap();
    let mut lowest = [f64::MAX; 2];
    while plant.time() < 2.0 {
        if plant.at_control_boundary() {
            let mut c = grid.commands(plant.time());
            // Only the derricking drive runs: the slewing drive's link feeds it too.
            c[0] = OFF;
            plant.apply_commands(c);
            separate.apply_commands(c);
        }
        plant.step();
        separate.step();
        let (s, d) = (
            plant.dc_link_voltage(DriveId::Slewing),
            plant.dc_link_voltage(DriveId::Derricking),
        );
        assert_eq!(s, d, "one link");
        lowest[0] = lowest[0].min(d);
        lowest[1] = lowest[1].min(separate.dc_link_voltage(DriveId::Derricking));
    }
    // Twice the capacitance under the same load: a shallower dip; the idle drive's link of
    // separate links does not move.
    assert!(lowest[0] > lowest[1] + 5.0, "dips {lowest:?}");
    assert_eq!(
        separate.dc_link_voltage(DriveId::Slewing),
        p.slewing_drive.inverter.dc_link_voltage_v
    );
    assert!(plant.energy_balance().residual_rel().abs() < 1e-7);
    // A sag injected on one drive is the sag of both.
    plant.set_dc_link_voltage(DriveId::Slewing, 450.0);
    assert!(plant.dc_link_sag_injected(DriveId::Derricking));
    assert_eq!(plant.dc_link_voltage(DriveId::Derricking), 450.0);
}
