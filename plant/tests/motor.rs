//! The induction machine against its analytic steady state, and the catalog identification.

use crane_plant::model::identification::{default_motor, fit_motor, CatalogData, FitError};
use crane_plant::model::rk4_step;
use crane_plant::model::InductionMachine;
use nalgebra::SVector;
use std::f64::consts::PI;

/// Run the machine at a fixed mechanical speed on the 380 V / 50 Hz grid until it settles and
/// return the mean torque [N·m] and mean electrical input power [W] over the last period.
fn settled(m: &InductionMachine, slip: f64) -> (f64, f64) {
    let (um, w1) = (380.0 * (2.0f64 / 3.0).sqrt(), 2.0 * PI * 50.0);
    let omega_m = (1.0 - slip) * w1 / m.p;
    let h = 20e-6;
    let mut y = SVector::<f64, 5>::zeros(); // i1α, i1β, ψ2α, ψ2β, time
    let u_at = |t: f64| [um * (w1 * t).cos(), um * (w1 * t).sin()];
    let f = |_t: f64, y: &SVector<f64, 5>| {
        let r = m.rates([y[0], y[1]], [y[2], y[3]], u_at(y[4]), omega_m);
        SVector::<f64, 5>::new(r.di1[0], r.di1[1], r.dpsi2[0], r.dpsi2[1], 1.0)
    };
    let settle = 1.5; // > 30 rotor time constants L2/R2 ≈ 42 ms
    for _ in 0..(settle / h) as u64 {
        rk4_step(&mut y, 0.0, h, f);
    }
    let per_period = (0.02 / h) as u64;
    let (mut torque, mut power) = (0.0, 0.0);
    for _ in 0..per_period {
        rk4_step(&mut y, 0.0, h, f);
        torque += m.torque([y[0], y[1]], [y[2], y[3]]);
        power += m.input_power(u_at(y[4]), [y[0], y[1]]);
    }
    (torque / per_period as f64, power / per_period as f64)
}

fn settled_torque(m: &InductionMachine, slip: f64) -> f64 {
    settled(m, slip).0
}

#[test]
fn dynamic_motor_settles_on_the_t_circuit_torque_slip_curve() {
    let m = InductionMachine::new(&default_motor());
    for slip in [0.02, 0.09, 0.25, 0.53, 1.0, -0.05] {
        let analytic = m
            .steady_state(380.0 / 3f64.sqrt(), 2.0 * PI * 50.0, slip)
            .torque_nm;
        let dynamic = settled_torque(&m, slip);
        let rel = (dynamic - analytic).abs() / analytic.abs();
        assert!(
            rel < 0.005,
            "slip {slip}: dynamic {dynamic} vs analytic {analytic} ({rel:e})"
        );
    }
}

/// The catalog's rated point from its own numbers (paper + MTF 112-6 row assumptions), not
/// from the code's constants: M_n = P/ω_n, I_n = P/(√3·U·η·cos φ).
const P_N: f64 = 4500.0;
const OMEGA_N: f64 = 910.0 * PI / 30.0;
const M_MAX: f64 = 120.0;
const ETA: f64 = 0.75;
const COS_PHI: f64 = 0.70;

#[test]
fn default_motor_has_the_catalog_rated_point() {
    let m = InductionMachine::new(&default_motor());
    let (u, w1) = (380.0 / 3f64.sqrt(), 2.0 * PI * 50.0);
    let ss = m.steady_state(u, w1, 1.0 - 910.0 / 1000.0);
    let rated_torque = P_N / OMEGA_N; // 47.22 N·m (the paper prints 47.3)
    let rated_current = P_N / (3f64.sqrt() * 380.0 * ETA * COS_PHI); // 13.03 A
    for (what, model, catalog, tol) in [
        ("shaft torque [N·m]", ss.shaft_torque_nm, rated_torque, 1e-6),
        (
            "line current [A]",
            ss.stator_current_rms_a,
            rated_current,
            1e-6,
        ),
        ("efficiency", ss.efficiency, ETA, 1e-6),
        ("power factor", ss.power_factor, COS_PHI, 1e-6),
        ("input power [W]", ss.input_power_w, P_N / ETA, 1e-6),
    ] {
        assert!(
            (model / catalog - 1.0).abs() < tol,
            "{what}: model {model} vs catalog {catalog}"
        );
    }
    // Rated slip on the curve: the shaft torque crosses M_n at 910 rpm, not elsewhere.
    let below = m.steady_state(u, w1, 1.0 - 915.0 / 1000.0).shaft_torque_nm;
    let above = m.steady_state(u, w1, 1.0 - 905.0 / 1000.0).shaft_torque_nm;
    assert!(below < rated_torque && above > rated_torque);
    let (breakdown, sk) = m.breakdown(u, w1);
    let shaft_breakdown = breakdown - m.friction_windage_torque((1.0 - sk) * w1 / m.p);
    assert!(
        (shaft_breakdown / M_MAX - 1.0).abs() < 1e-6,
        "breakdown {shaft_breakdown} N·m"
    );
    // The Thevenin breakdown is the maximum of the curve.
    let scanned = (1..2000)
        .map(|k| m.steady_state(u, w1, k as f64 * 1e-3).torque_nm)
        .fold(0.0, f64::max);
    assert!(
        (scanned / breakdown - 1.0).abs() < 1e-4,
        "scan {scanned} vs {breakdown} at {sk}"
    );
}

#[test]
fn dynamic_motor_at_rated_speed_has_the_catalog_efficiency() {
    // The dynamic model (iron loss in the input power, friction and windage on the shaft) at
    // 910 rpm on the 380 V grid: mean shaft power / mean input power = η, and the torque is
    // M_n, from the time series, not from the T-circuit.
    let m = InductionMachine::new(&default_motor());
    let (torque, power) = settled(&m, 1.0 - 910.0 / 1000.0);
    let shaft = torque - m.friction_windage_torque(OMEGA_N);
    assert!((shaft / (P_N / OMEGA_N) - 1.0).abs() < 5e-3, "{shaft} N·m");
    let eta = shaft * OMEGA_N / power;
    assert!((eta / ETA - 1.0).abs() < 5e-3, "efficiency {eta}");
}

#[test]
fn fitted_circuit_reproduces_the_catalog_data_it_was_fitted_to() {
    // The MTF 112-6 catalog row of the same frame (physics reference §3).
    let cat = CatalogData {
        rated_power_w: 5000.0,
        rated_speed_rpm: 930.0,
        breakdown_torque_nm: 137.0,
        ..CatalogData::mth_112_6()
    };
    let fit = fit_motor(&cat).expect("fits");
    let r = fit.rated_point;
    for (what, c) in [
        ("torque", r.torque_nm),
        ("breakdown", r.breakdown_torque_nm),
        ("power factor", r.power_factor),
        ("efficiency", r.efficiency),
        ("current", r.current_a),
        ("output power", r.output_power_w),
    ] {
        assert!(c.residual.abs() < 1e-6, "{what}: {c:?}");
    }
    assert!((r.breakdown_torque_nm.catalog - 137.0).abs() < 1e-12);
    assert!((r.power_factor.model - 0.70).abs() < 1e-6);
    // The loss split follows the assumed shares: iron 20 %, friction and windage 10 % of
    // P/η − P; the rest is copper.
    let losses = 5000.0 / 0.75 - 5000.0;
    let l = fit.rated_losses_w;
    assert!((l.iron / (0.2 * losses) - 1.0).abs() < 1e-9, "{l:?}");
    assert!(
        (l.friction_windage / (0.1 * losses) - 1.0).abs() < 1e-9,
        "{l:?}"
    );
    let copper = l.stator_copper + l.rotor_copper;
    assert!((copper / (0.7 * losses) - 1.0).abs() < 1e-6, "{l:?}");
    // The physics reference's sanity range for the default motor.
    let d = fit_motor(&CatalogData::mth_112_6()).unwrap();
    assert!((1.0..2.0).contains(&d.params.stator_resistance_ohm));
    assert!((1.5..2.5).contains(&d.params.rotor_resistance_ohm));
    assert!((20.0..30.0).contains(&d.magnetising_reactance_ohm));
}

#[test]
fn impossible_catalog_data_is_refused_with_the_field() {
    let bad = CatalogData {
        efficiency: 1.2,
        ..CatalogData::mth_112_6()
    };
    match fit_motor(&bad) {
        Err(FitError::InvalidInput { field, .. }) => assert_eq!(field, "efficiency"),
        other => panic!("expected InvalidInput, got {other:?}"),
    }
    let over_sync = CatalogData {
        rated_speed_rpm: 1010.0,
        ..CatalogData::mth_112_6()
    };
    assert!(matches!(
        fit_motor(&over_sync),
        Err(FitError::InvalidInput {
            field: "rated-speed-rpm",
            ..
        })
    ));
    // A breakdown torque no T-circuit with this power factor can reach.
    let unreachable = CatalogData {
        breakdown_torque_nm: 2000.0,
        ..CatalogData::mth_112_6()
    };
    assert!(matches!(
        fit_motor(&unreachable),
        Err(FitError::NoConvergence { .. })
    ));
}
