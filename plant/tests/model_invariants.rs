//! Physics invariants of the full plant model: energy balance, conservation laws, the
//! pendulum's analytic period, RK4 convergence order, friction that holds.

use crane_plant::model::idx;
use crane_plant::model::{Disturbance, DriveId, Plant, PlantParams, StateVector, VoltageCommand};
use crane_plant::offline::{simulate, GridSource, OfflineOptions};

fn offline(params: &PlantParams, duration_s: f64) -> crane_plant::offline::OfflineResult {
    let opts = OfflineOptions {
        duration_s,
        trace: None,
        trace_every: 1,
    };
    simulate(params, &opts, |_| {}).expect("simulation runs")
}

/// Drives off (brakes without torque), no friction, windage or damping, lossless gears (the gear
/// also loses energy while the mechanism accelerates the rotor behind it).
fn conservative_params() -> PlantParams {
    let mut p = PlantParams::default();
    p.slewing_drive.gear_efficiency = 1.0;
    p.derricking_drive.gear_efficiency = 1.0;
    p.slewing_drive.motor.friction_windage_nms2_per_rad2 = 0.0;
    p.derricking_drive.motor.friction_windage_nms2_per_rad2 = 0.0;
    p.crane.slewing_damping_nms_per_rad = 0.0;
    p.crane.rope_damping_ns_per_m = 0.0;
    p.resistance.slewing_torque_nm = 0.0;
    p.resistance.trolley_force_n = 0.0;
    p.slewing_drive.brake_torque_nm = 0.0;
    p.derricking_drive.brake_torque_nm = 0.0;
    p
}

#[test]
fn energy_balance_closes_over_the_paper_scenario() {
    let r = offline(&PlantParams::default(), 20.0).report;
    let e = r.energy;
    assert!(e.input_j > 1e5, "the motors took energy: {e:?}");
    assert!(e.dissipated_j > 0.0 && e.stored_change_j > 0.0, "{e:?}");
    let residual = (e.input_j - e.stored_change_j - e.dissipated_j) / e.input_j;
    assert!(residual.abs() < 1e-7, "residual {residual:e} of {e:?}");
    assert!(e.residual_rel.abs() < 1e-7);
}

#[test]
fn energy_balance_closes_when_drives_trip_and_brake() {
    // Start direct-on-line, switch both inverters off at 3 s: currents decay into the off
    // state, the brakes engage and dissipate the kinetic energy of the drive side.
    let p = PlantParams::default();
    let mut plant = Plant::new(&p).unwrap();
    let grid = GridSource::new(&p.grid);
    let off = [VoltageCommand::default(); 2];
    for _ in 0..(6.0 / p.simulation.dt_s) as u64 {
        if plant.at_control_boundary() {
            let cmds = if plant.time() < 3.0 {
                grid.commands(plant.time())
            } else {
                off
            };
            plant.apply_commands(cmds);
        }
        plant.step();
    }
    let e = plant.energy_balance();
    assert!(e.residual_rel().abs() < 1e-7, "{e:?}");
    // Off state: no current, and the drive speed has been braked down.
    let i = plant.drive_outputs(DriveId::Slewing).stator_current;
    assert!(i[0].hypot(i[1]) < 1e-3, "stator current decayed: {i:?}");
    let speed = plant.drive_outputs(DriveId::Derricking).rotor_speed_rad_s;
    assert!(speed.abs() < 1.0, "derricking motor braked: {speed} rad/s");
    // Decayed states are flushed to zero, never left subnormal (20x slower arithmetic).
    assert!(
        plant.state().iter().all(|v| *v == 0.0 || v.is_normal()),
        "{:?}",
        plant.state()
    );
}

fn free_motion_state(plant: &Plant) -> StateVector {
    let mut y = *plant.state();
    y[idx::X] += 0.4;
    y[idx::PSI] = -0.01;
    y[idx::ALPHA] = 0.002;
    y[idx::RATE + idx::PHI] = 0.05;
    y[idx::RATE + idx::Z] = 0.3;
    y[idx::RATE + idx::BETA] = 1.0;
    y
}

#[test]
fn energy_and_angular_momentum_are_conserved_without_drives_and_losses() {
    let p = conservative_params();
    let mut plant = Plant::new(&p).unwrap();
    let y0 = free_motion_state(&plant);
    plant.set_state(y0);
    let model = *plant.model();
    let split = |y: &StateVector| -> ([f64; 6], [f64; 6]) {
        (
            std::array::from_fn(|i| y[i]),
            std::array::from_fn(|i| y[idx::RATE + i]),
        )
    };
    let (q0, v0) = split(&y0);
    let e0 = model.stored_energy(&y0);
    let l0 = model.mech.angular_momentum(&q0, &v0);
    let steps = (60.0 / p.simulation.dt_s).round() as u64;
    let (mut worst_e, mut worst_l) = (0.0f64, 0.0f64);
    for k in 0..steps {
        plant.step();
        if k % 1000 == 0 || k + 1 == steps {
            let y = plant.state();
            let (q, v) = split(y);
            worst_e = worst_e.max(((model.stored_energy(y) - e0) / e0).abs());
            worst_l = worst_l.max(((model.mech.angular_momentum(&q, &v) - l0) / l0).abs());
        }
    }
    assert!(worst_e < 1e-8, "energy drift {worst_e:e}");
    assert!(worst_l < 1e-8, "angular momentum drift {worst_l:e}");
    // The motion was not trivial: the load swung and the trolley moved.
    assert!((plant.state()[idx::Z] - y0[idx::Z]).abs() > 0.1);
}

/// Period of a signal from its upward zero crossings (linear interpolation).
fn period(samples: &[(f64, f64)]) -> f64 {
    let mut crossings = Vec::new();
    for w in samples.windows(2) {
        let ((t0, a), (t1, b)) = (w[0], w[1]);
        if a < 0.0 && b >= 0.0 {
            crossings.push(t0 + (t1 - t0) * (-a) / (b - a));
        }
    }
    assert!(crossings.len() >= 3, "too few crossings: {crossings:?}");
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
}

fn sway_period(along_boom: bool) -> f64 {
    let mut p = conservative_params();
    // The pendulum alone: trolley and slewing part held by very large inertia.
    p.crane.trolley_mass_kg = 1e12;
    p.crane.slewing_part_inertia_kgm2 = 1e16;
    let mut plant = Plant::new(&p).unwrap();
    let mut y = *plant.state();
    if along_boom {
        y[idx::X] += 0.01; // 1 mrad
    } else {
        y[idx::PSI] = 0.001 / y[idx::X] * 10.0; // 1 mrad perpendicular
    }
    plant.set_state(y);
    let h = p.crane.suspension_length_m;
    let mut samples = Vec::new();
    for _ in 0..(40.0 / p.simulation.dt_s) as u64 {
        plant.step();
        let c = plant.crane_outputs();
        let s = if along_boom {
            c.sway_along_rad
        } else {
            c.sway_perpendicular_rad
        };
        samples.push((plant.time(), s));
    }
    let _ = h;
    period(&samples)
}

#[test]
fn small_free_sway_has_the_pendulum_period() {
    let p = PlantParams::default();
    let analytic = 2.0
        * std::f64::consts::PI
        * (p.crane.suspension_length_m / p.crane.gravity_m_per_s2).sqrt();
    for along in [true, false] {
        let t = sway_period(along);
        let rel = (t - analytic).abs() / analytic;
        assert!(
            rel < 0.005,
            "along={along}: period {t} s vs {analytic} s ({rel:e})"
        );
    }
}

fn state_after(dt: f64, duration: f64) -> StateVector {
    let mut p = PlantParams::default();
    p.simulation.dt_s = dt;
    // A stiff DC link (1 F: the inrush moves it by about a volt), so that the modulator does not
    // saturate: entering and leaving saturation inside a step is a kink of the terminal
    // voltage, where RK4 is locally second order (with the default 680 µF link the inrush
    // saturates it for milliseconds and the ratio falls to about 7).
    p.dc_link.capacitance_f = 1.0;
    *offline(&p, duration).plant.state()
}

#[test]
fn rk4_error_falls_sixteen_fold_when_the_step_is_halved() {
    // The DOL start transient (electrical and mechanical), 0.3 s, control period 100 µs fixed
    // so that all runs see the same held voltages.
    let duration = 0.3;
    let y1 = state_after(100e-6, duration);
    let y2 = state_after(50e-6, duration);
    let y4 = state_after(25e-6, duration);
    // Weighted norm: each state component on its own scale (skip energy accumulators' offset).
    let scale: Vec<f64> = (0..idx::E_IN_SLEW).map(|i| y4[i].abs().max(1e-3)).collect();
    let norm = |a: &StateVector, b: &StateVector| {
        (0..idx::E_IN_SLEW)
            .map(|i| ((a[i] - b[i]) / scale[i]).abs())
            .fold(0.0, f64::max)
    };
    let (e1, e2) = (norm(&y1, &y2), norm(&y2, &y4));
    let ratio = e1 / e2;
    assert!(
        (12.0..20.0).contains(&ratio),
        "error ratio {ratio} ({e1:e} / {e2:e})"
    );
}

#[test]
fn resistances_hold_at_rest_and_give_way_above_their_magnitude() {
    let mut p = PlantParams::default();
    p.crane.slewing_stiffness_nm_per_rad = 0.0; // isolate the slewing part from the drive
    p.crane.slewing_damping_nms_per_rad = 0.0;
    let m2 = p.resistance.slewing_torque_nm;
    let ws = p.resistance.slewing_speed_scale_rad_per_s;
    let run = |torque: f64| {
        let mut plant = Plant::new(&p).unwrap();
        plant.set_disturbance(Disturbance {
            slewing_torque_nm: torque,
            ..Default::default()
        });
        for _ in 0..(5.0 / p.simulation.dt_s) as u64 {
            plant.step();
        }
        plant.state()[idx::RATE + idx::PHI]
    };
    // Half the resistance: held, up to the regularisation's creep speed ω_s·atanh(1/2) (the
    // swinging load adds a small oscillation on top), i.e. < 1 % of a slewing speed.
    let creep = run(0.5 * m2);
    assert!(
        creep >= 0.0 && creep <= 1.2 * ws * 0.5f64.atanh(),
        "creep {creep}"
    );
    assert!(creep < 0.01 * 0.067);
    // Opposite sign: held the other way.
    assert!(run(-0.5 * m2) <= 0.0);
    // Twice the resistance: the slewing part accelerates at about (2·M2 − M2)/I.
    let moving = run(2.0 * m2);
    let inertia = p.crane.slewing_part_inertia_kgm2 + p.crane.trolley_mass_kg * 15.0 * 15.0;
    assert!(moving > 0.5 * m2 * 5.0 / inertia, "accelerates: {moving}");
}

#[test]
fn reversed_phase_sequence_reverses_the_drive() {
    let mut p = PlantParams::default();
    p.grid.slewing_direction = -1.0;
    p.grid.derricking_direction = -1.0;
    let r = offline(&p, 2.0);
    let y = r.plant.state();
    assert!(y[idx::RATE + idx::ALPHA] < 0.0 && y[idx::RATE + idx::BETA] < 0.0);
    assert!(
        y[idx::Z] < p.crane.initial_outreach_m,
        "trolley moved inward"
    );
}

#[test]
fn paper_scenario_reaches_rated_region_and_is_in_the_papers_range() {
    let r = offline(&PlantParams::default(), 20.0);
    let slew = r.plant.drive_outputs(DriveId::Slewing).rotor_speed_rad_s;
    let derrick = r.plant.drive_outputs(DriveId::Derricking).rotor_speed_rad_s;
    // Both motors run between breakdown slip and synchronous speed (104.7 rad/s).
    for w in [slew, derrick] {
        assert!((85.0..104.7).contains(&w), "motor speed {w}");
    }
    let c = r.report.characteristics;
    // The entries a faithful model can be compared against (physics reference §4): rope force,
    // tower torque and motor powers within ±30 % of the paper.
    for (ours, paper) in [
        (c.rope_force_max_n, 7575.0),
        (c.rope_force_rms_n, 5615.0),
        (c.tower_torque_max_nm, 150_483.0),
        (c.tower_torque_rms_nm, 85_859.0),
        (c.derrick_power_max_w, 23_889.0),
        (c.slew_power_max_w, 24_808.0),
    ] {
        assert!((ours / paper - 1.0).abs() < 0.3, "{ours} vs paper {paper}");
    }
}

#[test]
fn overcurrent_trips_a_running_drive_and_the_energy_balance_still_closes() {
    let mut p = PlantParams::default();
    p.derricking_drive.inverter.overcurrent_trip_a = 50.0; // below the 74.7 A inrush
    let mut plant = Plant::new(&p).unwrap();
    let grid = GridSource::new(&p.grid);
    let mut tripped_at = None;
    for _ in 0..(1.0 / p.simulation.dt_s) as u64 {
        if plant.at_control_boundary() {
            plant.apply_commands(grid.commands(plant.time()));
        }
        plant.step();
        let inv = plant.inverter(DriveId::Derricking);
        if tripped_at.is_none() && inv.fault() == crane_plant::model::Fault::Overcurrent {
            tripped_at = Some(plant.time());
        }
    }
    let t = tripped_at.expect("derricking drive tripped on over-current");
    assert!(t < 0.05, "inrush trips within the first cycles: {t} s");
    // Latched: still tripped after a second of enabled commands; the other drive runs.
    let d = plant.inverter(DriveId::Derricking);
    assert_eq!(d.status(), crane_plant::model::InverterStatus::Tripped);
    assert!(d.brake_engaged());
    let i = plant.drive_outputs(DriveId::Derricking).stator_current;
    assert!(i[0].hypot(i[1]) < 1e-3, "current decayed: {i:?}");
    assert_eq!(
        plant.inverter(DriveId::Slewing).status(),
        crane_plant::model::InverterStatus::Running
    );
    assert!(plant.energy_balance().residual_rel().abs() < 1e-7);
}

#[test]
fn wind_work_enters_the_energy_balance() {
    let p = conservative_params();
    let mut plant = Plant::new(&p).unwrap();
    plant.set_disturbance(Disturbance {
        slewing_torque_nm: 5e4,
        load_radial_force_n: 800.0,
        load_tangential_force_n: -500.0,
    });
    for _ in 0..(20.0 / p.simulation.dt_s) as u64 {
        plant.step();
    }
    let e = plant.energy_balance();
    assert!(e.external_j.abs() > 1e3, "the wind did work: {e:?}");
    assert!(e.input_j.abs() < 1e-9, "drives off: {e:?}");
    // Without losses, all the wind's work is stored.
    assert!(
        (e.stored_change_j - e.external_j).abs() < 1e-6 * e.external_j.abs(),
        "{e:?}"
    );
    // The radial force pushes the load outward.
    assert!(plant.crane_outputs().sway_along_rad < 0.0);
}

#[test]
fn trolley_limit_switch_stops_an_inward_run_before_the_crane_axis() {
    let mut p = PlantParams::default();
    p.grid.derricking_direction = -1.0; // trolley inward, direct-on-line, for 30 s
    let r = offline(&p, 30.0);
    let plant = &r.plant;
    let inv = plant.inverter(DriveId::Derricking);
    assert_eq!(inv.fault(), crane_plant::model::Fault::LimitSwitch);
    assert!(inv.brake_engaged());
    let z = plant.state()[idx::Z];
    let zmin = p.crane.trolley_min_outreach_m;
    // Braked from 0.8 m/s by the holding brake: it stops within a few metres of the switch.
    assert!(
        z > zmin - 3.0 && z < zmin + 0.5,
        "trolley stopped at z = {z} m"
    );
    assert!(plant.state()[idx::RATE + idx::Z].abs() < 0.05, "at rest");
    assert!(plant.state().iter().all(|v| v.is_finite()));
    assert!(r.report.energy.residual_rel.abs() < 1e-7);
}

#[test]
fn a_non_finite_state_is_detected_and_stops_the_run() {
    let mut plant = Plant::new(&PlantParams::default()).unwrap();
    plant.set_disturbance(Disturbance {
        slewing_torque_nm: f64::INFINITY,
        ..Default::default()
    });
    for _ in 0..10 {
        plant.step();
    }
    assert_eq!(plant.diverged_at(), Some(1));
}
