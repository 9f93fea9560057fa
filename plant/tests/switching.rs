//! The switching two-level inverter against physics: (a) without dead time its period-average
//! currents are the average-value model's; (b) its current ripple is the analytic ripple of the
//! motor's transient (leakage) inductance σL1; (c) and (d): `switching_losses.rs`; double
//! update: `switching_double_update.rs`. Plus the configuration and the published information.

mod switching_common;

use crane_plant::model::params::InverterModel;
use crane_plant::model::{
    phase_currents, stator_current, DriveId, InductionMachine, Plant, PlantParams, VoltageCommand,
    VoltageReference,
};
use std::f64::consts::PI;
use switching_common::{apply_vf, ideal, on, params, stiff, vf};

/// (a) With dead time zero, the switching model's mean current over every carrier period equals
/// the average-value model's mean over the same period, through a V/f start (0.35 s: the ramp
/// to 35 Hz with the run-up current of both drives, up to ≈ 30 A) as rotating phasors.
///
/// The average model's period mean is Simpson's rule on its three states per period (start,
/// middle, end; it is smooth, error ≪ 1 mA); the switching model's is its exact mean between
/// the edges (`Plant::switching_period`). Both plants run side by side with the same commands.
/// What differs: the switching model's regular sampling (duties fixed over a carrier period,
/// from the phasor at the period centre and the link voltage at its start), the link-voltage
/// ripple of the pulsed link current, and the ripple's effect through the machine's
/// nonlinearity. Tolerance 10 mA (0.03 % of the 35 A peak); measured 1.5 mA. Evaluating the
/// phasor at the carrier period's start instead of its centre (a half-period lag, ω·T/2) fails
/// it. The current sampled at the carrier valley equals the mean of the carrier period centred
/// on the valley within 20 mA (measured 4–5 mA, mostly the fundamental's curvature).
#[test]
fn without_dead_time_the_period_mean_currents_are_the_average_models() {
    const TOLERANCE_A: f64 = 0.01;
    let dt = 50e-6;
    let mut sw = Plant::new(&ideal(params(InverterModel::Switching, 0.0, dt))).unwrap();
    let mut av = Plant::new(&ideal(params(InverterModel::Average, 0.0, dt))).unwrap();
    let periods = (0.35 / 100e-6) as usize;
    let (mut worst, mut peak) = (0.0f64, 0.0f64);
    for _ in 0..periods {
        // The average model's current at the period's start, middle and end, per drive.
        let mut samples = [[[0.0; 2]; 2]; 3];
        for at in samples.iter_mut().take(2) {
            for d in DriveId::ALL {
                at[d.index()] = stator_current(av.state(), d);
            }
            apply_vf(&mut sw);
            apply_vf(&mut av);
            sw.step();
            av.step();
        }
        for d in DriveId::ALL {
            samples[2][d.index()] = stator_current(av.state(), d);
            let s = samples.map(|at| at[d.index()]);
            let mean_av: [f64; 2] =
                std::array::from_fn(|c| (s[0][c] + 4.0 * s[1][c] + s[2][c]) / 6.0);
            let mean_sw = sw.switching_period(d).unwrap().current_a;
            worst = worst.max((mean_sw[0] - mean_av[0]).hypot(mean_sw[1] - mean_av[1]));
            peak = peak.max(mean_av[0].hypot(mean_av[1]));
        }
    }
    eprintln!("period-mean current: switching − average ≤ {worst:.4} A, peak {peak:.1} A");
    assert!(peak > 10.0, "the start draws current: {peak} A");
    assert!(worst < TOLERANCE_A, "{worst} A against a peak of {peak} A");
    // Sampling at the carrier valley (min-max SVPWM: the middle of equal zero vectors) sees the
    // mean current of the carrier period centred on it: here the mean of the period before and
    // the one after (the fundamental's curvature over 100 µs is ≈ 1 mA).
    for d in DriveId::ALL {
        let i = stator_current(sw.state(), d);
        let before = sw.switching_period(d).unwrap().current_a;
        let after = {
            let mut probe = sw.clone();
            apply_vf(&mut probe);
            probe.step();
            probe.step();
            probe.switching_period(d).unwrap().current_a
        };
        let centred = [0.5 * (before[0] + after[0]), 0.5 * (before[1] + after[1])];
        let gap = (i[0] - centred[0]).hypot(i[1] - centred[1]);
        eprintln!("{d:?}: valley sample − mean centred on it = {gap:.4} A");
        assert!(gap < 2.0 * TOLERANCE_A, "{gap} A");
    }
}

/// (b) Current ripple against σL1. Locked rotor (the brake holds during its release delay),
/// stiff link, dead time 0, duty cycles d_a = d1 and d_b = d_c = d2 < d1 (D = d1 − d2; the mean
/// phase voltage is (2/3)·D·U_dc, modulation index M = |ū|/(U_dc/√3) = 2D/√3).
///
/// Between edges the stator obeys σL1·di1/dt = u − R1·i1 − k_r·dψ2/dt, where only u jumps. The
/// ripple is the switching current minus the average-value current from the same state:
/// σL1·dΔi/dt = u(t) − ū (less R·Δi terms of relative size R·T/σL1 ≈ 1 %). Phase a's voltage
/// with the pulses centred on the valley (legs high for τ < d·T/2 and τ ≥ T − d·T/2):
/// 0 for τ < d2·T/2 (all high), 2U_dc/3 for d2·T/2 ≤ τ < d1·T/2 (a high, b and c low),
/// 0 up to T/2 (all low), and mirrored. Over the first segment Δi_a falls by ū·d2·T/2/σL1, over
/// the second it rises by (2U_dc/3 − ū)·(d1 − d2)·T/2/σL1, and with d1 + d2 = 1 (centred zero
/// vectors) the third falls back to 0; so
///
///     Δi_a,pp = (2U_dc/3 − ū)·D·T/(2σL1) = U_dc·D·(1 − D)·T/(3·σL1),   Δi_b,pp = Δi_a,pp/2.
///
/// The edges lie on the test's 10 µs step grid, so the states after each step include the
/// extremes. Within 5 %; measured ≈ 1 % low (the resistive terms).
#[test]
fn current_ripple_peak_to_peak_is_the_analytic_ripple_of_sigma_l1() {
    let dt = 10e-6;
    let base = stiff(params(InverterModel::Switching, 0.0, dt));
    let machine = InductionMachine::new(&base.slewing_drive.motor);
    for duty in [[0.8, 0.2, 0.2], [0.6, 0.4, 0.4]] {
        let mut sw = Plant::new(&base).unwrap();
        let mut avg_params = base.clone();
        avg_params.slewing_drive.inverter.model = InverterModel::Average;
        avg_params.derricking_drive.inverter.model = InverterModel::Average;
        let mut av = Plant::new(&avg_params).unwrap();
        let cmd = on(VoltageReference::DutyCycles(duty));
        // Settle 5 ms (the current builds up), then bring the average model to the same state.
        for _ in 0..500 {
            if sw.at_control_boundary() {
                sw.apply_commands([cmd; 2]);
            }
            sw.step();
        }
        av.set_state(*sw.state());
        let u_dc = sw.dc_link_voltage(DriveId::Slewing);
        let (mut lo, mut hi) = ([0.0f64; 2], [0.0f64; 2]);
        for _ in 0..10 {
            for p in [&mut sw, &mut av] {
                if p.at_control_boundary() {
                    p.apply_commands([cmd; 2]);
                }
                p.step();
            }
            let a = phase_currents(stator_current(sw.state(), DriveId::Slewing));
            let b = phase_currents(stator_current(av.state(), DriveId::Slewing));
            for k in 0..2 {
                lo[k] = lo[k].min(a[k] - b[k]);
                hi[k] = hi[k].max(a[k] - b[k]);
            }
        }
        let d = duty[0] - duty[1];
        let t_c = 100e-6;
        let expected = u_dc * d * (1.0 - d) * t_c / (3.0 * machine.sigma_l1);
        let (pp_a, pp_b) = (hi[0] - lo[0], hi[1] - lo[1]);
        eprintln!(
            "D = {d:.1} (M = {:.3}): ripple a {pp_a:.4} A, b {pp_b:.4} A, analytic {expected:.4} / {:.4} A (σL1 = {:.3} mH, U_dc = {u_dc:.2} V)",
            2.0 * d / 3f64.sqrt(),
            expected / 2.0,
            machine.sigma_l1 * 1e3
        );
        assert!(
            (pp_a / expected - 1.0).abs() < 0.05,
            "{pp_a} against {expected}"
        );
        assert!((pp_b / (expected / 2.0) - 1.0).abs() < 0.05, "{pp_b}");
        // The plant's own ripple measure (`PeriodAverages::ripple_pp_a`, the report's
        // `current_ripple_pp_a`): the spread about the period's chord, sampled at the edges.
        let own = sw.switching_period(DriveId::Slewing).unwrap().ripple_pp_a;
        eprintln!("plant's ripple measure: {own:?}");
        assert!(
            (own[0] / expected - 1.0).abs() < 0.05,
            "{own:?} against {expected}"
        );
        assert!((own[1] / (expected / 2.0) - 1.0).abs() < 0.05, "{own:?}");
        assert!((sw.max_current_ripple(DriveId::Slewing) / expected - 1.0).abs() < 0.05);
        assert_eq!(
            av.max_current_ripple(DriveId::Slewing),
            0.0,
            "no ripple averaged"
        );
    }
}

/// The carrier must be a whole multiple of the control rate; the error names the fields.
#[test]
fn a_carrier_not_synchronous_with_the_control_period_is_refused_by_name() {
    let mut p = params(InverterModel::Switching, 2e-6, 50e-6);
    p.derricking_drive.inverter.carrier_frequency_hz = 15e3;
    let msg = Plant::new(&p).unwrap_err().to_string();
    assert!(
        msg.contains("derricking-drive.inverter.carrier-frequency-hz")
            && msg.contains("simulation.control-period-s"),
        "{msg}"
    );
    p.derricking_drive.inverter.carrier_frequency_hz = 20e3;
    Plant::new(&p).expect("two carrier periods per control period");
    p.derricking_drive.inverter.dead_time_s = 20e-6;
    let msg = Plant::new(&p).unwrap_err().to_string();
    assert!(
        msg.contains("derricking-drive.inverter.dead-time-s"),
        "{msg}"
    );
    // A device value out of range is named.
    let mut p = params(InverterModel::Switching, 2e-6, 50e-6);
    p.slewing_drive.inverter.switch_resistance_ohm = -0.1;
    let msg = Plant::new(&p).unwrap_err().to_string();
    assert!(
        msg.contains("slewing-drive.inverter.switch-resistance-ohm"),
        "{msg}"
    );
    p.slewing_drive.inverter.switch_resistance_ohm = 0.04;
    p.slewing_drive.inverter.switching_energy_current_a = 0.0;
    let msg = Plant::new(&p).unwrap_err().to_string();
    assert!(
        msg.contains("slewing-drive.inverter.switching-energy-current-a"),
        "{msg}"
    );
    // The average model ignores the carrier.
    let mut p = PlantParams::default();
    p.slewing_drive.inverter.carrier_frequency_hz = 15e3;
    Plant::new(&p).expect("the average model has no carrier");
}

/// Two carrier periods per control period (200 µs, 10 kHz), a plant step (25 µs) that puts
/// edges and a carrier boundary inside steps, and one drive on each model: against a plant
/// with both drives average-value, the switching drive's current sampled at the carrier valley
/// matches within 20 mA (as in (a)), the average drive's within 1 mA (it is integrated over
/// the switching drive's sub-intervals, coupled to it only through the crane), and the
/// energy balance closes.
#[test]
fn two_carrier_periods_per_control_period_and_mixed_models() {
    let mut p = ideal(params(InverterModel::Switching, 0.0, 25e-6));
    p.simulation.control_period_s = 200e-6;
    p.slewing_drive.encoder_speed_window_s = 2e-3;
    p.derricking_drive.encoder_speed_window_s = 2e-3;
    p.slewing_drive.inverter.carrier_frequency_hz = 10e3;
    p.derricking_drive.inverter.model = InverterModel::Average;
    let mut reference = p.clone();
    reference.slewing_drive.inverter.model = InverterModel::Average;
    let mut plant = Plant::new(&p).unwrap();
    let mut av = Plant::new(&reference).unwrap();
    for _ in 0..8_000 {
        apply_vf(&mut plant);
        apply_vf(&mut av);
        plant.step();
        av.step();
    }
    let e = plant.energy_balance();
    assert!(e.residual_rel().abs() < 1e-7, "{e:?}");
    assert!(plant.is_switching(DriveId::Slewing) && !plant.is_switching(DriveId::Derricking));
    let gap = |d| {
        let (a, b) = (
            stator_current(plant.state(), d),
            stator_current(av.state(), d),
        );
        (a[0] - b[0]).hypot(a[1] - b[1])
    };
    let (gs, gd) = (gap(DriveId::Slewing), gap(DriveId::Derricking));
    let i = stator_current(av.state(), DriveId::Slewing);
    eprintln!(
        "0.2 s: current gap to the all-average plant: slewing (switching) {gs:.4} A of {:.1} A, derricking (average) {gd:.2e} A; residual_rel {:.1e}",
        i[0].hypot(i[1]),
        e.residual_rel()
    );
    assert!(gs < 0.02, "{gs} A");
    assert!(gd < 1e-3, "{gd} A");
}

/// DriveInfo and the sample instant: the switching drive reports its model, carrier and dead
/// time; the average drive reports 0 for both; currents are sampled at the carrier valley.
#[test]
fn plant_info_reports_the_inverter_model_and_the_sample_instant() {
    use crane_controller_sdk::wire::plant_info::inverter_model;
    let mut p = params(InverterModel::Switching, 2e-6, 50e-6);
    p.derricking_drive.inverter.model = InverterModel::Average;
    let info = crane_plant::runtime::plant_info(&p, 0, 0, 0.0);
    let (s, d) = (&info.slewing, &info.derricking);
    assert_eq!(s.inverter_model, inverter_model::SWITCHING);
    assert_eq!((s.carrier_frequency_hz, s.dead_time_s), (10e3, 2e-6));
    assert_eq!(d.inverter_model, inverter_model::AVERAGE);
    assert_eq!((d.carrier_frequency_hz, d.dead_time_s), (0.0, 0.0));
    let mut plant = Plant::new(&p).unwrap();
    apply_vf(&mut plant);
    plant.step();
    assert_eq!(
        plant.current_sample_time(DriveId::Slewing),
        0.0,
        "the valley before"
    );
    assert_eq!(plant.current_sample_time(DriveId::Derricking), plant.time());
    plant.step();
    assert_eq!(plant.current_sample_time(DriveId::Slewing), plant.time());
}

/// The other command modes and a stop/restart: αβ hold (the grid sampled at each boundary) and
/// duty cycles (the same voltage through min-max duty cycles) through the switching model follow
/// the average model (valley current within 20 mA after 0.1 s; the duty cycles on a stiff link,
/// since they follow the link voltage), and a switch-off for 5 ms (diode bridge) and back on
/// keeps the energy balance closed.
#[test]
fn alpha_beta_hold_duty_cycles_and_a_restart_follow_the_average_model() {
    let held = |t: f64| {
        let (u, w) = (310.0, 2.0 * PI * 50.0);
        [u * (w * t).cos(), u * (w * t).sin()]
    };
    let duty = |t: f64, u_dc: f64| {
        let [a, b] = held(t);
        let ph = [
            a,
            -0.5 * a + 0.75f64.sqrt() * b,
            -0.5 * a - 0.75f64.sqrt() * b,
        ];
        let (hi, lo) = (ph[0].max(ph[1]).max(ph[2]), ph[0].min(ph[1]).min(ph[2]));
        ph.map(|v| 0.5 + (v - 0.5 * (hi + lo)) / u_dc)
    };
    for mode in ["alpha-beta", "duty"] {
        let base = ideal(stiff(params(InverterModel::Switching, 0.0, 50e-6)));
        let mut avg = base.clone();
        avg.slewing_drive.inverter.model = InverterModel::Average;
        avg.derricking_drive.inverter.model = InverterModel::Average;
        let (mut sw, mut av) = (Plant::new(&base).unwrap(), Plant::new(&avg).unwrap());
        for _ in 0..2_000 {
            for p in [&mut sw, &mut av] {
                if p.at_control_boundary() {
                    let t = p.time();
                    let r = match mode {
                        "duty" => VoltageReference::DutyCycles(duty(t, 560.0)),
                        _ => VoltageReference::AlphaBetaHold(held(t)),
                    };
                    p.apply_commands([on(r); 2]);
                }
                p.step();
            }
        }
        let gap = (0..2)
            .map(|k| {
                let d = DriveId::ALL[k];
                let (a, b) = (stator_current(sw.state(), d), stator_current(av.state(), d));
                (a[0] - b[0]).hypot(a[1] - b[1])
            })
            .fold(0.0, f64::max);
        eprintln!("{mode}: valley current − average model after 0.1 s: {gap:.4} A");
        assert!(gap < 0.02, "{mode}: {gap} A");
    }
    // Off for 5 ms, then the V/f start again; with dead time.
    let mut plant = Plant::new(&params(InverterModel::Switching, 2e-6, 50e-6)).unwrap();
    for n in 0..6_000u32 {
        if plant.at_control_boundary() {
            let t = plant.time();
            let mut c = [on(vf(t, 1.0)), on(vf(t, -1.0))];
            if (2_000..2_100).contains(&n) {
                c = [VoltageCommand::default(); 2];
            }
            plant.apply_commands(c);
        }
        plant.step();
    }
    let e = plant.energy_balance();
    assert!(e.residual_rel().abs() < 1e-7, "{e:?}");
    assert!(plant.switching_period(DriveId::Slewing).unwrap().start_s > 0.29);
}
