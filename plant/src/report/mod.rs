//! Run reports: the paper's Table 1 characteristics and the energy balance, as JSON and text.

pub mod characteristics;
pub mod from_trace;
pub mod paper;

pub use characteristics::{Characteristics, CharacteristicsAccumulator, Sample};

use crate::model::{DriveId, EnergyBalance, Plant};
use serde::{Deserialize, Serialize};

/// Energy section of a report \[J\].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EnergyReport {
    /// Electrical energy drawn from the supply by the rectifiers.
    pub input_j: f64,
    /// Electrical energy into both motors' terminals (internal flow, from the DC links).
    #[serde(default)]
    pub motor_input_j: f64,
    /// Brake chopper losses (part of `dissipated_j`).
    #[serde(default)]
    pub chopper_j: f64,
    /// Diode losses (part of `dissipated_j`).
    #[serde(default)]
    pub diode_j: f64,
    /// Supply line resistance losses (part of `dissipated_j`).
    #[serde(default)]
    pub line_j: f64,
    /// Switching inverters' conduction losses, switches and diodes (part of `dissipated_j`).
    #[serde(default)]
    pub inverter_conduction_j: f64,
    /// Switching inverters' switching energy (part of `dissipated_j`).
    #[serde(default)]
    pub inverter_switching_j: f64,
    /// Work of external disturbances.
    pub external_j: f64,
    /// Change of stored (kinetic + potential + magnetic + DC-link) energy.
    pub stored_change_j: f64,
    /// All losses.
    pub dissipated_j: f64,
    /// Residual of the balance relative to the input.
    pub residual_rel: f64,
}

impl From<EnergyBalance> for EnergyReport {
    fn from(e: EnergyBalance) -> Self {
        Self {
            input_j: e.input_j,
            motor_input_j: e.motor_input_j,
            chopper_j: e.chopper_j,
            diode_j: e.diode_j,
            line_j: e.line_j,
            inverter_conduction_j: e.conduction_j,
            inverter_switching_j: e.switching_j,
            external_j: e.external_j,
            stored_change_j: e.stored_change_j,
            dissipated_j: e.dissipated_j,
            residual_rel: e.residual_rel(),
        }
    }
}

/// The JSON report of an offline or HIL run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    /// Simulated duration \[s\].
    pub duration_s: f64,
    /// Plant step \[s\].
    pub dt_s: f64,
    /// Plant steps taken.
    pub steps: u64,
    /// Wall-clock time of the run \[s\].
    pub wall_s: f64,
    /// Table 1.
    pub characteristics: Characteristics,
    /// Energy balance.
    pub energy: EnergyReport,
    /// Largest peak-to-peak phase-current ripple within a carrier period, slewing and
    /// derricking drive \[A\] (switching inverter, docs/model.md §7.6; 0 for the average-value
    /// inverter).
    #[serde(default)]
    pub current_ripple_pp_a: [f64; 2],
}

impl RunReport {
    /// The report of a run that has brought `plant` to its current state from step 0.
    pub fn of(plant: &Plant, wall_s: f64, characteristics: Characteristics) -> Self {
        Self {
            duration_s: plant.time(),
            dt_s: plant.dt(),
            steps: plant.step_index(),
            wall_s,
            characteristics,
            energy: plant.energy_balance().into(),
            current_ripple_pp_a: [
                plant.max_current_ripple(crate::model::DriveId::Slewing),
                plant.max_current_ripple(crate::model::DriveId::Derricking),
            ],
        }
    }
}

/// The Table 1 sample of the plant's current state.
pub fn sample(plant: &Plant) -> Sample {
    let crane = plant.crane_outputs();
    let slew = plant.drive_outputs(DriveId::Slewing);
    let derrick = plant.drive_outputs(DriveId::Derricking);
    Sample {
        sway_along_rad: crane.sway_along_rad,
        sway_perpendicular_rad: crane.sway_perpendicular_rad,
        rope_elongation_m: crane.rope_elongation_m,
        tower_twist_rad: crane.tower_twist_rad,
        derrick_torque_nm: derrick.torque_nm,
        slew_torque_nm: slew.torque_nm,
        rope_force_n: crane.rope_force_n,
        tower_torque_nm: crane.tower_torque_nm,
        derrick_power_w: derrick.power_w,
        slew_power_w: slew.power_w,
    }
}

/// Table 1 of one run, as aligned text, without the paper's values (a run whose scenario
/// is not known to be the paper's; see [`paper::format_comparison`]).
pub fn format_table(c: &Characteristics) -> String {
    paper::format_comparison(&[("this run", c)], false)
}

fn fmt_num(v: f64) -> String {
    match v.abs() {
        a if a >= 100.0 => fmt_fixed(v, 0),
        a if a >= 1.0 => fmt_fixed(v, 2),
        _ => fmt_fixed(v, 4),
    }
}

/// `v` with `decimals` decimals, without the sign of a value that prints as zero (a disabled
/// drive's power of −1e-9 W is "0.0000", not "-0.0000").
pub fn fmt_fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_that_print_as_zero_have_no_sign() {
        assert_eq!(fmt_num(-1e-9), "0.0000");
        assert_eq!(fmt_num(-0.0), "0.0000");
        assert_eq!(fmt_fixed(-0.4, 0), "0");
        assert_eq!(fmt_num(-0.00005), "-0.0001");
        assert_eq!(fmt_num(-123.4), "-123");
        assert_eq!(fmt_fixed(-0.004, 2), "0.00");
    }
}
