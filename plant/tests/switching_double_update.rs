//! Double update of the switching inverter: the duty cycles are taken at the carrier's peak as
//! well as at its valley. With a carrier of half the control rate (5 kHz at 10 kHz) every control
//! period is one half carrier period and each command sets one edge per leg, as in drives whose
//! current loop runs at twice the PWM frequency.

mod switching_common;

use crane_plant::model::params::InverterModel;
use crane_plant::model::{
    phase_currents, stator_current, DriveId, Plant, PlantParams, VoltageReference,
};
use switching_common::{apply_vf, ideal, on, params, run_vf, stiff};

fn double_update(mut p: PlantParams, carrier_hz: f64) -> PlantParams {
    for d in [&mut p.slewing_drive, &mut p.derricking_drive] {
        d.inverter.double_update = true;
        d.inverter.carrier_frequency_hz = carrier_hz;
    }
    p
}

/// A V/f start (rotating phasors, 0.3 s) on the switching model with double update, ideal
/// devices and no dead time, beside the average model: at every control boundary (a valley or a
/// peak, the middle of a zero vector, where the ripple crosses its mean) the currents agree
/// within 20 mA, and the published sample instant is that boundary. With a 5 kHz carrier
/// (half the control rate) measured 4.7 mA; without the peak's update (the valley's duty cycles
/// held over the whole 200 µs period) the gap is 0.33 A and the test fails. At 10 kHz measured
/// 1.4 mA.
#[test]
fn double_update_follows_the_average_model_at_every_valley_and_peak() {
    for carrier_hz in [5e3, 10e3] {
        let p = double_update(
            ideal(params(InverterModel::Switching, 0.0, 50e-6)),
            carrier_hz,
        );
        let mut avg = p.clone();
        avg.slewing_drive.inverter.model = InverterModel::Average;
        avg.derricking_drive.inverter.model = InverterModel::Average;
        let (mut sw, mut av) = (Plant::new(&p).unwrap(), Plant::new(&avg).unwrap());
        let (mut worst, mut peak, mut peaks_seen) = (0.0f64, 0.0f64, 0);
        for _ in 0..6_000 {
            apply_vf(&mut sw);
            apply_vf(&mut av);
            sw.step();
            av.step();
            if !sw.at_control_boundary() {
                continue;
            }
            for d in DriveId::ALL {
                let (a, b) = (stator_current(sw.state(), d), stator_current(av.state(), d));
                worst = worst.max((a[0] - b[0]).hypot(a[1] - b[1]));
                peak = peak.max(b[0].hypot(b[1]));
                assert_eq!(
                    sw.current_sample_time(d),
                    sw.time(),
                    "sampled at the boundary"
                );
            }
            let phase = (sw.time() * carrier_hz).fract();
            if (phase - 0.5).abs() < 1e-6 {
                peaks_seen += 1;
            }
        }
        eprintln!(
            "double update, carrier {carrier_hz} Hz: current gap to the average model ≤ {worst:.4} A (peak {peak:.1} A), {peaks_seen} boundaries on a peak"
        );
        assert!(peak > 10.0, "the start draws current: {peak} A");
        assert!(worst < 0.02, "{carrier_hz} Hz: {worst} A");
        let expected_peaks = if carrier_hz == 5e3 { 1_500 } else { 0 };
        assert_eq!(
            peaks_seen, expected_peaks,
            "every other boundary is a peak at 5 kHz"
        );
    }
}

/// Duty cycles sent each control period with a 5 kHz carrier: the command in force at the
/// valley sets the falling edges, the next one (at the peak) the rising edges; on a stiff link
/// with ideal devices each leg's period average is (d + d')/2·U_dc without dead time (measured
/// to 1e-9 relative; a single update would give d·U_dc), and (d + d')/2·U_dc −
/// sign(i_k)·t_d·f_c·U_dc with a 2 µs dead time, within 5 % of the dead-time term (the rising
/// edge's delay follows the peak's duty cycle, the falling edge's the valley's). Also with a
/// peak duty cycle of 0.01 in phase a (current into the motor), whose delayed rising edge
/// spills 1 µs into the next period: taking that spill from the valley's duty cycle fails.
#[test]
fn each_command_sets_one_edge_per_leg_alternately_at_valley_and_peak() {
    let (td, fc) = (2e-6, 5e3);
    for (dead_time, even, odd) in [
        (0.0, [0.7, 0.4, 0.2], [0.5, 0.6, 0.3]),
        (td, [0.7, 0.4, 0.2], [0.5, 0.6, 0.3]),
        (td, [0.95, 0.4, 0.2], [0.01, 0.6, 0.3]),
    ] {
        let p = double_update(
            stiff(ideal(params(InverterModel::Switching, dead_time, 50e-6))),
            fc,
        );
        let mut plant = Plant::new(&p).unwrap();
        for n in 0..400u32 {
            if plant.at_control_boundary() {
                let d = if plant.period_index().is_multiple_of(2) {
                    even
                } else {
                    odd
                };
                plant.apply_commands([on(VoltageReference::DutyCycles(d)); 2]);
            }
            plant.step();
            let valley = plant.at_control_boundary() && plant.period_index().is_multiple_of(2);
            if n < 300 || !valley {
                continue;
            }
            let avg = plant.switching_period(DriveId::Slewing).unwrap();
            assert_eq!((avg.duty, avg.duty_rise), (even, odd));
            let i = phase_currents(avg.current_a);
            let u = avg.dc_link_v;
            for k in 0..3 {
                let dead = dead_time * fc * u;
                let want = 0.5 * (even[k] + odd[k]) * u - i[k].signum() * dead;
                let error = avg.leg_v[k] - want;
                let tolerance = if dead_time > 0.0 {
                    0.05 * dead
                } else {
                    1e-6 * want
                };
                assert!(i[k].abs() > 1.0, "a clear current sign: {}", i[k]);
                assert!(
                    error.abs() < tolerance,
                    "t_d {dead_time}, peak duty {odd:?}, leg {k} (i = {:.2} A): {} V against {want} V",
                    i[k],
                    avg.leg_v[k]
                );
            }
        }
    }
}

/// The carrier must be a whole multiple of half the control rate with double update (of the
/// control rate without); 15 kHz at 10 kHz (three carrier periods per two control periods)
/// runs, with dead time and the default devices, and its energy balance closes.
#[test]
fn double_update_admits_half_integer_carriers_and_the_balance_closes() {
    let p = params(InverterModel::Switching, 2e-6, 50e-6);
    let mut single = p.clone();
    single.slewing_drive.inverter.carrier_frequency_hz = 5e3;
    let msg = Plant::new(&single).unwrap_err().to_string();
    assert!(
        msg.contains("slewing-drive.inverter.carrier-frequency-hz")
            && msg.contains("double-update"),
        "{msg}"
    );
    let msg = Plant::new(&double_update(p.clone(), 7.5e3))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("5000 Hz"), "{msg}");
    for carrier_hz in [5e3, 15e3] {
        let mut plant = Plant::new(&double_update(p.clone(), carrier_hz)).unwrap();
        let e = run_vf(&mut plant, 4_000);
        eprintln!(
            "double update {carrier_hz} Hz: residual_rel {:.1e}, switching {:.2} J",
            e.residual_rel(),
            e.switching_j
        );
        assert!(e.residual_rel().abs() < 1e-7, "{e:?}");
        assert!(e.switching_j > 0.1, "{e:?}");
    }
}
