//! Helpers shared by the switching-inverter tests: parameter sets and the V/f start.

#![allow(dead_code)]

use crane_plant::model::params::InverterModel;
use crane_plant::model::{
    EnergyBalance, Phasor, Plant, PlantParams, VoltageCommand, VoltageReference,
};
use std::f64::consts::PI;

/// Both drives on inverter `model` with dead time `dead_time_s` [s] and plant step `dt_s` [s].
pub fn params(model: InverterModel, dead_time_s: f64, dt_s: f64) -> PlantParams {
    let mut p = PlantParams::default();
    p.simulation.dt_s = dt_s;
    for d in [&mut p.slewing_drive, &mut p.derricking_drive] {
        d.inverter.model = model;
        d.inverter.dead_time_s = dead_time_s;
    }
    p
}

/// Ideal semiconductors: no on-state drops (diodes included), no switching energy; what the
/// average-value model assumes.
pub fn ideal(mut p: PlantParams) -> PlantParams {
    p.dc_link.diode_forward_voltage_v = 0.0;
    for d in [&mut p.slewing_drive, &mut p.derricking_drive] {
        let i = &mut d.inverter;
        i.switch_threshold_v = 0.0;
        i.switch_resistance_ohm = 0.0;
        i.diode_resistance_ohm = 0.0;
        i.turn_on_energy_j = 0.0;
        i.turn_off_energy_j = 0.0;
        i.recovery_energy_j = 0.0;
    }
    p
}

/// A stiff DC link (1 F): its voltage moves by millivolts within a carrier period, so that the
/// leg voltages are d·U_dc with one U_dc.
pub fn stiff(mut p: PlantParams) -> PlantParams {
    p.dc_link.capacitance_f = 1.0;
    p
}

pub fn on(reference: VoltageReference) -> VoltageCommand {
    VoltageCommand {
        reference,
        enable: true,
        fault_reset: false,
    }
}

/// V/f start as a rotating phasor: the frequency ramps at 100 Hz/s to 50 Hz, amplitude
/// 15 V + 310 V·f/50 Hz (boost), the angle the integral of the frequency; direction `dir`.
pub fn vf(t: f64, dir: f64) -> VoltageReference {
    let (ramp, f_max) = (100.0, 50.0);
    let t_end = f_max / ramp;
    let (f, theta) = if t < t_end {
        (ramp * t, PI * ramp * t * t)
    } else {
        (
            f_max,
            PI * ramp * t_end * t_end + 2.0 * PI * f_max * (t - t_end),
        )
    };
    VoltageReference::RotatingPhasor(Phasor {
        amplitude_v: (15.0 + 310.0 * f / f_max).min(310.0),
        angle_rad: dir * theta,
        speed_rad_s: dir * 2.0 * PI * f,
        epoch_s: t,
    })
}

pub fn apply_vf(plant: &mut Plant) {
    if plant.at_control_boundary() {
        let t = plant.time();
        plant.apply_commands([on(vf(t, 1.0)), on(vf(t, -1.0))]);
    }
}

/// Run `steps` plant steps under the V/f commands; the energy balance after them.
pub fn run_vf(plant: &mut Plant, steps: usize) -> EnergyBalance {
    for _ in 0..steps {
        apply_vf(plant);
        plant.step();
    }
    plant.energy_balance()
}
