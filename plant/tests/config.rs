//! Configuration files: laid over the defaults, bad input refused with the field's name.

use crane_plant::config::{params_from_toml, to_toml, ConfigError};
use crane_plant::model::PlantParams;
use std::path::Path;

fn load(text: &str) -> Result<PlantParams, ConfigError> {
    params_from_toml(text, Path::new("test.toml"))
}

fn message(text: &str) -> String {
    load(text).expect_err("refused").to_string()
}

#[test]
fn a_partial_table_keeps_the_other_defaults_of_that_drive() {
    let p = load("[slewing-drive]\nbrake-torque-nm = 80.0\n").unwrap();
    assert_eq!(p.slewing_drive.brake_torque_nm, 80.0);
    assert_eq!(
        p.slewing_drive.gear_ratio, 1429.0,
        "slewing keeps its own gear ratio"
    );
    assert_eq!(p.derricking_drive.gear_ratio, 17.0);
}

#[test]
fn printed_parameters_load_back_to_the_same_set() {
    let d = PlantParams::default();
    assert_eq!(load(&to_toml(&d)).unwrap(), d);
}

#[test]
fn unknown_key_is_refused_by_name() {
    let m = message("[crane]\nload-mass = 5000.0\n");
    assert!(m.contains("load-mass"), "{m}");
    let m = message("[cran]\nload-mass-kg = 1.0\n");
    assert!(m.contains("cran"), "{m}");
}

#[test]
fn negative_mass_is_refused_by_name() {
    let m = message("[crane]\nload-mass-kg = -5000.0\n");
    assert!(
        m.contains("crane.load-mass-kg") && m.contains("-5000"),
        "{m}"
    );
}

#[test]
fn nan_is_refused_by_name() {
    let m = message("[derricking-drive.motor]\nrotor-resistance-ohm = nan\n");
    assert!(
        m.contains("derricking-drive.motor.rotor-resistance-ohm"),
        "{m}"
    );
}

#[test]
fn wrong_type_is_refused_by_name() {
    let m = message("[simulation]\ndt-s = \"fast\"\n");
    assert!(m.contains("dt-s") || m.contains("invalid type"), "{m}");
}

#[test]
fn step_above_the_stability_limit_is_refused() {
    let m = message("[simulation]\ndt-s = 1e-3\ncontrol-period-s = 1e-3\n");
    assert!(
        m.contains("simulation.dt-s") && m.contains("stability"),
        "{m}"
    );
    // The default step is well inside the limit.
    assert!(load("").is_ok());
}

#[test]
fn control_period_must_be_a_multiple_of_the_step() {
    let m = message("[simulation]\ncontrol-period-s = 7.5e-5\n");
    assert!(m.contains("control-period-s"), "{m}");
}

#[test]
fn malformed_toml_is_refused_with_the_file() {
    let m = message("[crane\nload-mass-kg = 1");
    assert!(m.contains("test.toml"), "{m}");
}

#[test]
fn physically_absurd_values_are_refused_by_name() {
    for (toml, field) in [
        (
            "[simulation]\ndt-s = 1e-15\ncontrol-period-s = 1e-4",
            "simulation.dt-s",
        ),
        (
            "[simulation]\ndt-s = 1e-7\ncontrol-period-s = 0.01",
            "simulation.control-period-s",
        ),
        (
            "[slewing-drive.inverter]\ndc-link-voltage-v = 1e300",
            "slewing-drive.inverter.dc-link-voltage-v",
        ),
        (
            "[derricking-drive.inverter]\novercurrent-trip-a = 1e9",
            "derricking-drive.inverter.overcurrent-trip-a",
        ),
        ("[crane]\nload-mass-kg = 1e200", "crane.load-mass-kg"),
        (
            "[crane]\nrope-stiffness-n-per-m = 1e300",
            "crane.rope-stiffness-n-per-m",
        ),
        ("[crane]\ntrolley-mass-kg = 1e30", "crane.trolley-mass-kg"),
        ("[grid]\nline-voltage-v = 1e6", "grid.line-voltage-v"),
        ("[grid]\nfrequency-hz = 1e9", "grid.frequency-hz"),
    ] {
        let m = message(toml);
        assert!(m.contains(field), "{toml:?}: {m}");
    }
}

#[test]
fn dc_link_levels_out_of_order_are_refused_by_name() {
    let m = message("[dc-link]\nchopper-on-v = 850.0\n");
    assert!(m.contains("dc-link.overvoltage-trip-v"), "{m}");
    let m = message("[dc-link]\nchopper-off-v = 780.0\n");
    assert!(m.contains("dc-link.chopper-on-v"), "{m}");
    let m = message("[dc-link]\nundervoltage-trip-v = 600.0\n");
    assert!(m.contains("dc-link.undervoltage-trip-v"), "{m}");
    let m = message("[dc-link]\ncapacitance-f = 0.0\n");
    assert!(m.contains("dc-link.capacitance-f"), "{m}");
    let m = message("[slewing-drive]\nbrake-engage-delay-s = -0.1\n");
    assert!(m.contains("slewing-drive.brake-engage-delay-s"), "{m}");
    // The old off-state resistance is gone: the inverter is a diode bridge when off.
    let m = message("[slewing-drive.inverter]\noff-state-resistance-ohm = 10.0\n");
    assert!(m.contains("off-state-resistance-ohm"), "{m}");
    let p = load("[dc-link]\nshared = true\ncapacitance-f = 1e-3\n").unwrap();
    assert!(p.dc_link.shared && p.dc_link.capacitance_f == 1e-3);
}
