//! The switching inverter's losses against physics: (c) the dead time shifts each leg's
//! period-average voltage by t_d·f_c·U_dc against the phase current (and, with the devices'
//! on-state drops, by the analytic period average); (d) the energy balance closes with the
//! conduction and switching losses booked, and both equal their analytic values from the
//! device parameters.

mod switching_common;

use crane_plant::model::params::InverterModel;
use crane_plant::model::{idx, phase_currents, DriveId, Plant, VoltageReference};
use switching_common::{ideal, on, params, run_vf, stiff};

/// (c) Dead time t_d: a switch turns on t_d after its ideal edge, meanwhile the leg follows the
/// diode of the phase current (lower for i > 0, upper for i < 0). One of the two edges per
/// period is delayed by t_d against the current: with ideal devices the period-average leg
/// voltage errs by −sign(i)·t_d·f_c·U_dc. Locked rotor, stiff link, duty cycles
/// (0.56, 0.44, 0.44) and the reverse: a DC current of ≈ ±12 A in phase a and ∓6 A in b and c,
/// far from zero against its ripple. The error is the period-average leg voltage minus
/// d_k·U_dc of the same period. Within 5 %.
///
/// With the default devices the leg also carries the on-state drop of whatever conducts: for
/// i > 0 the upper switch for the shortened high time h = d − t_d·f_c and the lower diode for
/// the rest, ū = h·(U_dc − V_T0 − r_T·i) − (1 − h)·(V_f + r_D·i); for i < 0 the upper diode for
/// h = d + t_d·f_c and the lower switch for the rest, ū = h·(U_dc + V_f + r_D·|i|) +
/// (1 − h)·(V_T0 + r_T·|i|). Within 5 % of the dead-time error (the drops add ≈ 1.3 V to the
/// 11.2 V of dead time: left out, the test fails).
#[test]
fn dead_time_shifts_each_leg_voltage_by_td_fc_udc_against_the_current() {
    let (td, fc) = (2e-6, 10e3);
    for devices in ["ideal", "default"] {
        let mut p = stiff(params(InverterModel::Switching, td, 50e-6));
        if devices == "ideal" {
            p = ideal(p);
        }
        let inv = p.slewing_drive.inverter;
        let vf = p.dc_link.diode_forward_voltage_v;
        for duty in [[0.56, 0.44, 0.44], [0.44, 0.56, 0.56]] {
            let mut plant = Plant::new(&p).unwrap();
            let cmd = on(VoltageReference::DutyCycles(duty));
            for _ in 0..600 {
                if plant.at_control_boundary() {
                    plant.apply_commands([cmd; 2]);
                }
                plant.step();
            }
            let avg = plant.switching_period(DriveId::Slewing).unwrap();
            let i = phase_currents(avg.current_a);
            let u = avg.dc_link_v;
            let dead = td * fc * u;
            for (k, &ik) in i.iter().enumerate() {
                let d = avg.duty[k];
                let mean = if ik > 0.0 {
                    let h = d - td * fc;
                    h * (u - inv.switch_threshold_v - inv.switch_resistance_ohm * ik)
                        - (1.0 - h) * (vf + inv.diode_resistance_ohm * ik)
                } else {
                    let h = d + td * fc;
                    h * (u + vf - inv.diode_resistance_ohm * ik)
                        + (1.0 - h) * (inv.switch_threshold_v - inv.switch_resistance_ohm * ik)
                };
                let (error, want) = (avg.leg_v[k] - d * u, mean - d * u);
                eprintln!(
                    "{devices} devices, duty {duty:?}, leg {k}: i = {ik:+.2} A, error {error:+.4} V, analytic {want:+.4} V, t_d·f_c·U_dc = {dead:.4} V"
                );
                assert!(ik.abs() > 2.0, "a clear current sign: {ik}");
                if devices == "ideal" {
                    assert!((error / (-ik.signum() * dead) - 1.0).abs() < 0.05);
                }
                assert!(
                    (error - want).abs() < 0.05 * dead,
                    "{devices} devices, leg {k}: {error} V against {want} V"
                );
            }
        }
    }
}

/// (d) Conduction and switching losses against the device parameters, on the DC operating
/// point of (c) (duty cycles (0.56, 0.44, 0.44), locked rotor, stiff link, dead time 2 µs,
/// default devices). Per carrier period T and leg k with mean current i_k and high time h_k:
///
/// - conduction: T·[h_k·(V_T0·|i_k| + r_T·i_k²) + (1 − h_k)·(V_f·|i_k| + r_D·i_k²)] for i > 0,
///   the switch and diode roles exchanged for i < 0 (h_k from (c));
/// - switching: one hard turn-off and one hard turn-on with recovery per leg and period,
///   (E_on + E_off + E_rr)·(U_dc/U_ref)·(|i_k|/I_ref).
///
/// Summed over both drives and the last 300 carrier periods of 30 ms, each within 2 % (the
/// ripple adds ≈ Δi²/12 to i², the edges see the ripple's turning points). Booked at the
/// wrong reference (U_ref·I_ref twice), or with the turn-on energy left out, the test fails.
#[test]
fn conduction_and_switching_losses_are_the_device_parameters() {
    let (td, fc) = (2e-6, 10e3);
    let p = stiff(params(InverterModel::Switching, td, 50e-6));
    let vf = p.dc_link.diode_forward_voltage_v;
    let mut plant = Plant::new(&p).unwrap();
    let cmd = on(VoltageReference::DutyCycles([0.56, 0.44, 0.44]));
    let (mut cond, mut sw) = (0.0, 0.0);
    let mut start = None;
    for n in 0..600 {
        if plant.at_control_boundary() {
            if n == 300 {
                start = Some((plant.state()[idx::E_CONDUCTION], plant.switching_loss()));
            }
            if n > 300 {
                for d in DriveId::ALL {
                    let inv = &p.drive(d).inverter;
                    let avg = plant.switching_period(d).unwrap();
                    let (u, t) = (avg.dc_link_v, 1.0 / fc);
                    let e_total =
                        inv.turn_on_energy_j + inv.turn_off_energy_j + inv.recovery_energy_j;
                    for (k, ik) in phase_currents(avg.current_a).into_iter().enumerate() {
                        let (a, h) = (ik.abs(), avg.duty[k] - ik.signum() * td * fc);
                        let (switch, diode) = if ik > 0.0 { (h, 1.0 - h) } else { (1.0 - h, h) };
                        cond += t
                            * (switch
                                * (inv.switch_threshold_v * a + inv.switch_resistance_ohm * a * a)
                                + diode * (vf * a + inv.diode_resistance_ohm * a * a));
                        sw += e_total
                            * (u / inv.switching_energy_voltage_v)
                            * (a / inv.switching_energy_current_a);
                    }
                }
            }
            plant.apply_commands([cmd; 2]);
        }
        plant.step();
    }
    let (c0, s0) = start.unwrap();
    let booked = (
        plant.state()[idx::E_CONDUCTION] - c0,
        plant.switching_loss() - s0,
    );
    eprintln!(
        "300 carrier periods: conduction {:.5} J (analytic {cond:.5} J), switching {:.5} J (analytic {sw:.5} J)",
        booked.0, booked.1
    );
    assert!(
        (booked.0 / cond - 1.0).abs() < 0.02,
        "conduction {booked:?} against {cond}"
    );
    assert!(
        (booked.1 / sw - 1.0).abs() < 0.02,
        "switching {booked:?} against {sw}"
    );
    let e = plant.energy_balance();
    assert!(e.residual_rel().abs() < 1e-7, "{e:?}");
    assert!((e.switching_j - plant.switching_loss()).abs() < 1e-15);
}

/// (d) Energy balance of the switching model with dead time (2 µs) and the default devices:
/// the V/f start of (a) for 0.5 s. The conduction losses (switches and diodes, dead time
/// included) are integrated with the state, each commutation's switching energy is taken from
/// the DC link's capacitor at its edge and booked; the balance closes to the integration error,
/// |residual| < 1e-7 of the energy turned over. Not taking the switching energy from the link,
/// or booking the devices' drops in the motor voltage but not as loss, fails it.
#[test]
fn energy_balance_closes_with_the_switching_model_and_dead_time() {
    let mut plant = Plant::new(&params(InverterModel::Switching, 2e-6, 50e-6)).unwrap();
    let e = run_vf(&mut plant, 10_000);
    eprintln!(
        "switching V/f 0.5 s: residual_rel {:.2e}, conduction {:.3} J, switching {:.3} J, diodes (rectifiers) {:.3} J, input {:.1} J",
        e.residual_rel(),
        e.conduction_j,
        e.switching_j,
        e.diode_j,
        e.input_j
    );
    assert!(e.residual_rel().abs() < 1e-7, "{e:?}");
    assert!(e.input_j > 1e3, "{e:?}");
    assert!(e.conduction_j > 1.0 && e.switching_j > 1.0, "{e:?}");
}

/// Both switching drives on one shared DC link (`[dc-link] shared`, capacitance 2C, the second
/// link's state a mirror): the commutation energy of either drive comes out of the one
/// capacitor, and the balance closes as with two links. Taking it with C instead of 2C fails.
#[test]
fn energy_balance_closes_with_switching_drives_on_a_shared_link() {
    let mut p = params(InverterModel::Switching, 2e-6, 50e-6);
    p.dc_link.shared = true;
    let mut plant = Plant::new(&p).unwrap();
    let e = run_vf(&mut plant, 4_000);
    eprintln!(
        "shared link, switching V/f 0.2 s: residual_rel {:.2e}, switching {:.3} J",
        e.residual_rel(),
        e.switching_j
    );
    assert!(e.residual_rel().abs() < 1e-7, "{e:?}");
    assert!(e.switching_j > 1.0, "{e:?}");
    let y = plant.state();
    assert_eq!(y[idx::U_DC], y[idx::U_DC + 1], "the mirror follows");
}
