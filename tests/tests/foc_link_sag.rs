//! The vector controller's voltage limit follows the DC link it measures (`foc.rs`
//! `voltage_limit`): on a supply whose link sags under the acceleration current it asks for no
//! voltage the inverter cannot apply at the period's start (the plant clamps none of its
//! commands, so its PIs limit against what the inverter does), and it does use all of it.
//! (Within a period the inverter still cuts the voltage to the link's instantaneous value.)

use crane_examples::foc::{FocController, FocSettings};
use crane_plant::{closed_loop, ClosedLoopOptions, PlantParams};

const DURATION_S: f64 = 3.0;

struct Run {
    clamped: u64,
    final_speeds: [f64; 2],
    /// Lowest measured DC-link voltage of each drive [V].
    lowest_link_v: [f64; 2],
    /// Largest applied voltage over u_dc/√3 of each drive.
    peak_to_limit: [f64; 2],
    tripped: bool,
}

/// Vector control of both drives toward 95 rad/s, with the supply line's resistance [Ω]
/// (0.1 Ω by default).
fn run(line_resistance_ohm: f64) -> Run {
    let mut p = PlantParams::default();
    p.dc_link.line_resistance_ohm = line_resistance_ohm;
    let s = FocSettings::default();
    let mut c = FocController::new([s, s], [95.0, 95.0], None);
    let r =
        closed_loop(&mut c, &p, &ClosedLoopOptions::new(DURATION_S)).expect("the closed loop runs");
    let st = &c.stats;
    Run {
        clamped: r.finished.counters.clamped_commands,
        final_speeds: [
            st.slewing.final_speed_rad_s,
            st.derricking.final_speed_rad_s,
        ],
        lowest_link_v: [st.slewing.lowest_dc_link_v, st.derricking.lowest_dc_link_v],
        peak_to_limit: [
            st.slewing.peak_voltage_to_limit,
            st.derricking.peak_voltage_to_limit,
        ],
        tripped: st.slewing.tripped || st.derricking.tripped,
    }
}

#[test]
fn on_a_sagging_link_no_command_of_the_vector_controller_is_clamped() {
    let stiff = run(0.1);
    let weak = run(1.0);
    assert!(!stiff.tripped && !weak.tripped, "no trip");
    // The weak supply's link sags by tens of volts while the drives accelerate: a limit at the
    // nominal 560 V / √3 would ask for voltage the inverter cannot apply (thousands of
    // clamped commands with the limit of the plant information).
    assert!(
        weak.lowest_link_v[1] < 530.0,
        "the derricking drive's link sags: lowest {:?} V",
        weak.lowest_link_v
    );
    assert_eq!(stiff.clamped, 0, "stiff supply: commands clamped");
    assert_eq!(weak.clamped, 0, "sagging link: commands clamped");
    // Not a more cautious limit either: the current loops reach u_dc/√3 (magnetising, and
    // accelerating on the sagging link).
    for (k, r) in weak.peak_to_limit.iter().enumerate() {
        assert!(
            (0.99..=1.0 + 1e-9).contains(r),
            "drive {k}: largest voltage {r} of the limit"
        );
    }
    // Within what the link can apply, the speed loops reach the stiff supply's speeds.
    for k in 0..2 {
        assert!(
            (weak.final_speeds[k] - stiff.final_speeds[k]).abs() < 0.05,
            "drive {k}: {:?} on the weak supply against {:?}",
            weak.final_speeds,
            stiff.final_speeds
        );
    }
}
