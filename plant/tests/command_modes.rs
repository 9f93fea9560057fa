//! The command modes against physics: a rotating phasor is the continuous supply that held αβ
//! samples converge to as the control period shrinks (first order in the period, the half-period
//! lag of a zero-order hold), it does not depend on the control period itself, duty cycles give
//! the voltage of their Clarke transform, and the energy balance closes in every mode.

use crane_controller_sdk::blocks::grid::grid_voltage;
use crane_plant::model::{
    stator_current, DriveId, Phasor, Plant, PlantParams, VoltageCommand, VoltageReference,
};

const DURATION_S: f64 = 0.04;
const DT_S: f64 = 10e-6;

fn params(control_period_s: f64) -> PlantParams {
    let mut p = PlantParams::default();
    p.simulation.dt_s = DT_S;
    p.simulation.control_period_s = control_period_s;
    p.slewing_drive.encoder_speed_window_s = control_period_s;
    p.derricking_drive.encoder_speed_window_s = control_period_s;
    p
}

/// The DOL start for `DURATION_S` with each period's command made by `reference(t_k, d)`;
/// returns the plant.
fn run(control_period_s: f64, reference: impl Fn(f64, f64) -> VoltageReference) -> Plant {
    run_with(params(control_period_s), reference)
}

fn run_with(p: PlantParams, reference: impl Fn(f64, f64) -> VoltageReference) -> Plant {
    let mut plant = Plant::new(&p).unwrap();
    let dirs = [p.grid.slewing_direction, p.grid.derricking_direction];
    for _ in 0..(DURATION_S / DT_S).round() as u64 {
        if plant.at_control_boundary() {
            let t = plant.time();
            plant.apply_commands(dirs.map(|d| VoltageCommand {
                reference: reference(t, d),
                enable: true,
                fault_reset: false,
            }));
        }
        plant.step();
    }
    plant
}

fn phasor(t: f64, d: f64) -> VoltageReference {
    let p = PlantParams::default();
    let speed = d * p.grid.omega();
    VoltageReference::RotatingPhasor(Phasor {
        amplitude_v: p.grid.amplitude(),
        angle_rad: speed * t,
        speed_rad_s: speed,
        epoch_s: t,
    })
}

fn held(t: f64, d: f64) -> VoltageReference {
    let p = PlantParams::default();
    VoltageReference::AlphaBetaHold(grid_voltage(t, p.grid.amplitude(), p.grid.omega(), d))
}

/// Largest stator current difference between two runs at their end [A].
fn current_gap(a: &Plant, b: &Plant) -> f64 {
    DriveId::ALL
        .iter()
        .map(|&d| {
            let (x, y) = (stator_current(a.state(), d), stator_current(b.state(), d));
            (x[0] - y[0]).hypot(x[1] - y[1])
        })
        .fold(0.0, f64::max)
}

#[test]
fn held_samples_converge_to_the_phasor_at_first_order_in_the_control_period() {
    let reference = run(20e-6, phasor);
    let gaps: Vec<f64> = [160e-6, 80e-6, 40e-6, 20e-6]
        .iter()
        .map(|&tc| current_gap(&run(tc, held), &reference))
        .collect();
    eprintln!("held αβ against the phasor, current gap at 160/80/40/20 µs: {gaps:?} A");
    for w in gaps.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (1.7..2.3).contains(&ratio),
            "halving the period should halve the gap: {gaps:?}"
        );
    }
    // The lag of a hold is T/2: at 20 µs the current differs by a fraction of an ampere from
    // a 73 A inrush.
    assert!(gaps[3] < 0.5, "{gaps:?}");
}

#[test]
fn the_phasor_run_does_not_depend_on_the_control_period() {
    let fine = run(20e-6, phasor);
    for tc in [40e-6, 160e-6, 1e-3] {
        let gap = current_gap(&run(tc, phasor), &fine);
        assert!(gap < 1e-9, "control period {tc} s: gap {gap} A");
    }
}

#[test]
fn duty_cycles_apply_their_clarke_voltage_and_the_energy_balance_closes() {
    // Duty cycles whose average leg voltages are the grid's phase voltages plus a common mode
    // (min-max centred in the DC link): the run equals the held αβ run of the same voltage.
    let u_dc = PlantParams::default()
        .slewing_drive
        .inverter
        .dc_link_voltage_v;
    let duty = |t: f64, d: f64| {
        let [a, b] = match held(t, d) {
            VoltageReference::AlphaBetaHold(u) => u,
            other => unreachable!("{other:?}"),
        };
        // Inverse Clarke of (a, b), plus one half.
        let phase = [
            a,
            -0.5 * a + 0.75f64.sqrt() * b,
            -0.5 * a - 0.75f64.sqrt() * b,
        ];
        let (hi, lo) = (
            phase.iter().copied().fold(f64::MIN, f64::max),
            phase.iter().copied().fold(f64::MAX, f64::min),
        );
        let common = 0.5 - 0.5 * (hi + lo) / u_dc;
        VoltageReference::DutyCycles(phase.map(|v| common + v / u_dc))
    };
    // Duty cycles give d·u_dc at the actual link voltage, a held vector does not depend on it:
    // compare them on a stiff link (1000 F: the inrush moves it by millivolts, 1e-5 relative).
    let stiff = || {
        let mut p = params(100e-6);
        p.dc_link.capacitance_f = 1e3;
        p
    };
    let by_duty = run_with(stiff(), duty);
    let by_vector = run_with(stiff(), held);
    let gap = current_gap(&by_duty, &by_vector);
    assert!(gap < 2e-3, "{gap} A");
    for plant in [&by_duty, &run(100e-6, phasor)] {
        let e = plant.energy_balance();
        assert!(e.residual_rel().abs() < 1e-7, "{e:?}");
    }
}
