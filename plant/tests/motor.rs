//! The induction machine against its analytic steady state, and the catalog identification.

use crane_plant::model::identification::{default_motor, fit_motor, CatalogData, FitError};
use crane_plant::model::rk4_step;
use crane_plant::model::InductionMachine;
use nalgebra::SVector;
use std::f64::consts::PI;

/// Run the machine at a fixed mechanical speed on a 380 V / 50 Hz supply until it settles and
/// return the mean torque over the last supply period.
fn settled_torque(m: &InductionMachine, slip: f64) -> f64 {
    let (um, w1) = (220.0 * 2f64.sqrt(), 2.0 * PI * 50.0);
    let omega_m = (1.0 - slip) * w1 / m.p;
    let h = 20e-6;
    let mut y = SVector::<f64, 5>::zeros(); // i1α, i1β, ψ2α, ψ2β, time
    let f = |_t: f64, y: &SVector<f64, 5>| {
        let u = [um * (w1 * y[4]).cos(), um * (w1 * y[4]).sin()];
        let r = m.rates([y[0], y[1]], [y[2], y[3]], u, omega_m);
        SVector::<f64, 5>::new(r.di1[0], r.di1[1], r.dpsi2[0], r.dpsi2[1], 1.0)
    };
    let settle = 1.5; // > 30 rotor time constants L2/R2 ≈ 42 ms
    for _ in 0..(settle / h) as u64 {
        rk4_step(&mut y, 0.0, h, f);
    }
    let per_period = (0.02 / h) as u64;
    let mut sum = 0.0;
    for _ in 0..per_period {
        rk4_step(&mut y, 0.0, h, f);
        sum += m.torque([y[0], y[1]], [y[2], y[3]]);
    }
    sum / per_period as f64
}

#[test]
fn dynamic_motor_settles_on_the_t_circuit_torque_slip_curve() {
    let m = InductionMachine::new(&default_motor());
    for slip in [0.02, 0.09, 0.25, 0.53, 1.0, -0.05] {
        let analytic = m.steady_state(220.0, 2.0 * PI * 50.0, slip).torque_nm;
        let dynamic = settled_torque(&m, slip);
        let rel = (dynamic - analytic).abs() / analytic.abs();
        assert!(
            rel < 0.005,
            "slip {slip}: dynamic {dynamic} vs analytic {analytic} ({rel:e})"
        );
    }
}

#[test]
fn default_motor_has_the_catalog_rated_and_breakdown_torque() {
    let m = InductionMachine::new(&default_motor());
    let (u, w1) = (220.0, 2.0 * PI * 50.0);
    let rated = m.steady_state(u, w1, 1.0 - 910.0 / 1000.0).torque_nm;
    assert!(
        (rated / 47.3 - 1.0).abs() < 0.01,
        "rated torque {rated} N·m at 910 rpm"
    );
    let (breakdown, sk) = m.breakdown(u, w1);
    assert!(
        (breakdown / 120.0 - 1.0).abs() < 0.01,
        "breakdown {breakdown} N·m"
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
fn fitted_circuit_reproduces_the_catalog_data_it_was_fitted_to() {
    // The MTF 112-6 catalog row of the same frame (physics reference §3).
    let cat = CatalogData {
        rated_power_w: 5000.0,
        rated_speed_rpm: 930.0,
        breakdown_torque_nm: 137.0,
        ..CatalogData::mth_112_6()
    };
    let fit = fit_motor(&cat).expect("fits");
    assert!((fit.rated_torque_nm / cat.rated_torque() - 1.0).abs() < 0.01);
    assert!((fit.breakdown_torque_nm / 137.0 - 1.0).abs() < 0.01);
    assert!((fit.rated_power_factor - 0.70).abs() < 1e-6);
    // Rated input power: P/η minus the non-copper share of the losses.
    let m = InductionMachine::new(&fit.params);
    let ss = m.steady_state(cat.phase_voltage(), cat.omega1(), cat.rated_slip());
    let losses = 5000.0 / 0.75 - 5000.0;
    let expected_in = 5000.0 / 0.75 - cat.non_copper_loss_share * losses;
    assert!(
        (ss.input_power_w / expected_in - 1.0).abs() < 1e-6,
        "{}",
        ss.input_power_w
    );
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
