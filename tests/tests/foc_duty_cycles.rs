//! The vector controller sending duty cycles (`foc-controller --modulation duty-cycles`, the
//! SDK's SVPWM at the measured DC-link voltage), in-process: on the average-value inverter it
//! runs as the αβ command does (the duty cycles' average voltage is the αβ reference), and on
//! the switching inverter (carrier, dead time) it still reaches its speeds without a trip.

use crane_examples::foc::{FocController, FocModulation, FocSettings};
use crane_plant::model::InverterModel;
use crane_plant::{closed_loop, ClosedLoopOptions, PlantParams};

const DURATION_S: f64 = 3.0;
const TARGETS: [f64; 2] = [95.0, 95.0];

fn foc(modulation: FocModulation) -> FocController {
    let s = FocSettings {
        modulation,
        ..FocSettings::default()
    };
    FocController::new([s, s], TARGETS, None)
}

/// Final encoder speeds, peak currents [A], counters (rejected, clamped), trips.
fn run(modulation: FocModulation, model: InverterModel) -> ([f64; 2], [f64; 2], [u64; 2], bool) {
    let mut p = PlantParams::default();
    p.slewing_drive.inverter.model = model;
    p.derricking_drive.inverter.model = model;
    let mut c = foc(modulation);
    let r = closed_loop(&mut c, &p, &ClosedLoopOptions::new(DURATION_S)).expect("runs");
    let st = &c.stats;
    let counters = &r.finished.counters;
    (
        [
            st.slewing.final_speed_rad_s,
            st.derricking.final_speed_rad_s,
        ],
        [st.slewing.peak_current_a, st.derricking.peak_current_a],
        [counters.rejected_commands, counters.clamped_commands],
        st.slewing.tripped || st.derricking.tripped,
    )
}

#[test]
fn duty_cycles_on_the_average_inverter_run_as_the_alpha_beta_command() {
    let (w_ab, i_ab, _, trip_ab) = run(FocModulation::AlphaBeta, InverterModel::Average);
    let (w_d, i_d, counts, trip_d) = run(FocModulation::DutyCycles, InverterModel::Average);
    assert!(!trip_ab && !trip_d);
    assert_eq!(counts[0], 0, "no duty cycle rejected");
    for k in 0..2 {
        // The duty cycles apply d·u_dc at the actual link voltage inside the period, the αβ
        // vector does not depend on it: the runs differ only by the link's ripple.
        assert!(
            (w_d[k] - w_ab[k]).abs() < 0.05,
            "speed {k}: {w_d:?} vs {w_ab:?}"
        );
        assert!(
            (i_d[k] - i_ab[k]).abs() < 0.02 * i_ab[k],
            "current {k}: {i_d:?} vs {i_ab:?}"
        );
    }
}

#[test]
fn duty_cycles_drive_the_switching_inverter_to_speed() {
    let (w_ab, _, _, _) = run(FocModulation::AlphaBeta, InverterModel::Average);
    let (w, i, counts, trip) = run(FocModulation::DutyCycles, InverterModel::Switching);
    assert!(!trip, "no trip on the switching inverter");
    assert_eq!(counts[0], 0, "no duty cycle rejected");
    for k in 0..2 {
        // Dead time (≈ 11 V of error per leg) and the current ripple move the operating point
        // a little; the speed loop corrects it.
        assert!(
            (w[k] - w_ab[k]).abs() < 1.0,
            "speed {k}: {w:?} vs average {w_ab:?}"
        );
        assert!(
            i[k] < 45.0 * 1.2,
            "current {k} within the FOC's 45 A limit plus ripple: {i:?}"
        );
    }
}
