//! Every dissipation term on its own: accumulated separately, never decreasing at any step,
//! over the paper's scenario and over a regenerating one (gears back-driven, motors in
//! generator mode, then inverters off and brakes engaged); the energy balance closes to 1e-7.
//! Plus the physical terms checked against analytic values from the paper's data (not the
//! code's constants): resistance work, the SVPWM voltage limit, the magnetic energy.

use crane_plant::model::idx;
use crane_plant::model::{
    DriveId, InductionMachine, Plant, PlantParams, VoltageCommand, VoltageReference,
};
use crane_plant::offline::{simulate, GridSource, OfflineOptions};

/// The dissipation accumulators and what they hold.
const DISSIPATION: [(usize, &str); 11] = [
    (idx::E_COPPER, "stator copper"),
    (idx::E_ROTOR_COPPER, "rotor copper"),
    (idx::E_IRON, "iron"),
    (idx::E_WINDAGE, "friction and windage"),
    (idx::E_DAMPING, "Rayleigh damping b1, b3"),
    (idx::E_FRICTION, "slewing and trolley resistance"),
    (idx::E_DRIVE, "gear"),
    (idx::E_BRAKE, "holding brake"),
    (idx::E_CHOPPER, "brake chopper"),
    (idx::E_DIODE, "rectifier and freewheeling diodes"),
    (idx::E_LINE, "supply line resistance"),
];

/// Energy balance residual tolerance, relative (the actual residual is ~6e-9).
const TOLERANCE: f64 = 1e-7;

/// Step the plant to `t_end` with the commands `cmds(t)`, checking after every step that no
/// dissipation accumulator went down. Returns the smallest slewing and derricking electrical
/// input power seen [W] (negative: the motor fed back).
fn run_checked(
    plant: &mut Plant,
    t_end: f64,
    mut cmds: impl FnMut(f64) -> [VoltageCommand; 2],
) -> [f64; 2] {
    let mut min_power = [f64::INFINITY; 2];
    while plant.time() < t_end - 0.5 * plant.dt() {
        if plant.at_control_boundary() {
            let c = cmds(plant.time());
            plant.apply_commands(c);
        }
        let before = *plant.state();
        plant.step();
        let after = plant.state();
        for (i, name) in DISSIPATION {
            assert!(
                after[i] >= before[i],
                "{name} loss negative at t = {:.5} s: {:e} J",
                plant.time(),
                after[i] - before[i]
            );
        }
        for d in DriveId::ALL {
            let p = plant.drive_outputs(d).power_w;
            min_power[d.index()] = min_power[d.index()].min(p);
        }
    }
    min_power
}

#[test]
fn each_loss_is_non_negative_at_every_step_of_the_paper_scenario() {
    let p = PlantParams::default();
    let mut plant = Plant::new(&p).unwrap();
    let grid = GridSource::new(&p.grid);
    run_checked(&mut plant, 20.0, |t| grid.commands(t));
    let e = plant.energy_balance();
    assert!(e.residual_rel().abs() < TOLERANCE, "{e:?}");
    let y = plant.state();
    for (i, name) in DISSIPATION {
        // The brakes hold only before any motion, the chopper acts only on regeneration.
        if i != idx::E_BRAKE && i != idx::E_CHOPPER {
            assert!(y[i] > 0.0, "{name} took part: {} J", y[i]);
        }
    }
}

/// A rotating voltage vector of amplitude `um` [V] at `f` [Hz] from phase `theta0`.
fn rotating(um: f64, f: f64, theta0: f64, t0: f64, t: f64) -> VoltageCommand {
    let th = theta0 + 2.0 * std::f64::consts::PI * f * (t - t0);
    VoltageCommand {
        reference: VoltageReference::AlphaBetaHold([um * th.cos(), um * th.sin()]),
        enable: true,
        fault_reset: false,
    }
}

#[test]
fn each_loss_is_non_negative_while_regenerating_and_braking() {
    // Direct-on-line to speed, then both drives to 30 Hz at V/f (the motors run above
    // synchronous speed: generator mode, the mechanisms back-drive the gears), then inverters
    // off: the holding brakes stop what still moves. The derricking link rises to about
    // 672 V in the deceleration; chopper thresholds of 600/580 V (instead of 750/720 V) make
    // the chopper take part.
    let mut p = PlantParams::default();
    p.dc_link.chopper_on_v = 600.0;
    p.dc_link.chopper_off_v = 580.0;
    let mut plant = Plant::new(&p).unwrap();
    let grid = GridSource::new(&p.grid);
    let um = p.grid.amplitude();
    let w1 = p.grid.omega();
    let (t_regen, t_off, t_end) = (3.0, 4.5, 7.0);
    let min_power = run_checked(&mut plant, t_end, |t| {
        if t < t_regen {
            grid.commands(t)
        } else if t < t_off {
            let th0 = w1 * t_regen;
            let c = rotating(um * 0.6, 30.0, th0, t_regen, t);
            [c, c]
        } else {
            [VoltageCommand::default(); 2]
        }
    });
    for (k, pmin) in min_power.iter().enumerate() {
        assert!(*pmin < -1000.0, "drive {k} regenerated: {pmin} W");
    }
    let e = plant.energy_balance();
    assert!(e.residual_rel().abs() < TOLERANCE, "{e:?}");
    let y = plant.state();
    assert!(y[idx::E_BRAKE] > 100.0, "the brakes dissipated");
    assert!(
        y[idx::E_CHOPPER] > 10.0,
        "the regenerated energy reached the chopper: {} J",
        y[idx::E_CHOPPER]
    );
}

#[test]
fn resistance_work_is_the_papers_m2_and_w_times_the_distance() {
    // Over the paper's scenario slewing and trolley travel never reverse: the resistances'
    // work is M2·Δφ + W·Δz with the paper's M2 = 20100 N·m, W = 5500 N (the regularisation's
    // creep near rest adds < 0.1 %).
    let opts = OfflineOptions {
        duration_s: 20.0,
        trace: None,
        trace_every: 1,
    };
    let plant = simulate(&PlantParams::default(), &opts, |_| {})
        .expect("simulation runs")
        .plant;
    let (y, y0) = (plant.state(), plant.initial_state());
    let analytic = 20_100.0 * (y[idx::PHI] - y0[idx::PHI]) + 5500.0 * (y[idx::Z] - y0[idx::Z]);
    let work = y[idx::E_FRICTION] - y0[idx::E_FRICTION];
    assert!(
        (work / analytic - 1.0).abs() < 1e-3,
        "resistance work {work} J vs analytic {analytic} J"
    );
}

#[test]
fn inverter_output_is_limited_to_the_svpwm_linear_range() {
    // Space-vector modulation's largest undistorted output: U_dc/√3 per phase peak, 323.3 V at
    // the default 560 V DC link (not U_dc/2 = 280 V of sine-triangle PWM).
    let p = PlantParams::default();
    assert_eq!(p.slewing_drive.inverter.dc_link_voltage_v, 560.0);
    let mut plant = Plant::new(&p).unwrap();
    let big = VoltageCommand {
        reference: VoltageReference::AlphaBetaHold([600.0, 800.0]),
        enable: true,
        fault_reset: false,
    };
    plant.apply_commands([big, big]);
    let u = plant.applied_voltage(DriveId::Slewing);
    let limit = 560.0 / 3f64.sqrt();
    assert!((u[0].hypot(u[1]) - limit).abs() < 1e-9, "{u:?}");
    assert!(
        (u[1] / u[0] - 800.0 / 600.0).abs() < 1e-12,
        "direction kept"
    );
}

#[test]
fn magnetic_energy_is_three_halves_of_the_phase_inductive_energy() {
    // With no rotor current (ψ2 = L12·i1, i2 = 0) a balanced three-phase winding with peak
    // phase current Î stores 3·½·L1·(Î/√2)²·2 = (3/4)·L1·Î², L1 = L1σ + L12.
    let m = PlantParams::default().slewing_drive.motor;
    let machine = InductionMachine::new(&m);
    let l1 = m.stator_leakage_inductance_h + m.mutual_inductance_h;
    let i1 = [6.0, -8.0]; // Î = 10 A
    let psi2 = [m.mutual_inductance_h * i1[0], m.mutual_inductance_h * i1[1]];
    let w = machine.magnetic_energy(i1, psi2);
    assert!((w / (0.75 * l1 * 100.0) - 1.0).abs() < 1e-12, "{w} J");
    // With rotor current as well: (3/4)·(L1σ|i1|² + L2σ|i2|² + L12|i1 + i2|²).
    let i2 = [-2.0, 3.0];
    let psi2 = [
        m.mutual_inductance_h * i1[0]
            + (m.rotor_leakage_inductance_h + m.mutual_inductance_h) * i2[0],
        m.mutual_inductance_h * i1[1]
            + (m.rotor_leakage_inductance_h + m.mutual_inductance_h) * i2[1],
    ];
    let im2 = (i1[0] + i2[0]).powi(2) + (i1[1] + i2[1]).powi(2);
    let analytic = 0.75
        * (m.stator_leakage_inductance_h * 100.0
            + m.rotor_leakage_inductance_h * 13.0
            + m.mutual_inductance_h * im2);
    let w = machine.magnetic_energy(i1, psi2);
    assert!((w / analytic - 1.0).abs() < 1e-12, "{w} vs {analytic} J");
}
