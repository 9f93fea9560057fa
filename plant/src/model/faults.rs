//! Faults that change the plant itself (the sensor faults live with the sensors): a load
//! picked up or dropped, a lost inverter phase, a supply sag on a DC link. Discontinuous changes keep the
//! energy balance closed by booking their energy jump.

use super::plant::Plant;
use super::state::DriveId;

impl Plant {
    /// The load mass in force \[kg\].
    pub fn load_mass(&self) -> f64 {
        self.model.mech.m
    }

    /// Change the load mass (a load picked up or dropped) with the velocities unchanged; the
    /// change of stored energy is booked as external work. `kg` must be finite and > 0.
    pub fn set_load_mass(&mut self, kg: f64) -> bool {
        if !(kg.is_finite() && kg > 0.0) {
            return false;
        }
        let before = self.model.stored_energy(&self.y);
        self.model.mech.set_load_mass(kg);
        self.jump_external_j += self.model.stored_energy(&self.y) - before;
        true
    }

    /// Open (or restore) inverter phase a of a drive. Opening it under current forces
    /// i_a = i_α = 0 at once; the magnetic energy this releases is booked as dissipated (the
    /// arc or the freewheeling path).
    pub fn set_phase_loss(&mut self, d: DriveId, open: bool) {
        let inv = &mut self.inverters[d.index()];
        if open && !inv.phase_a_open() {
            let before = self.model.stored_energy(&self.y);
            self.y[d.motor_offset()] = 0.0;
            self.jump_dissipated_j += before - self.model.stored_energy(&self.y);
        }
        self.inverters[d.index()].set_phase_a_open(open);
    }

    /// A supply sag (or its recovery) on a drive's DC link: the link is set to `v` \[V\]
    /// (finite, > 0) at once and the rectifier's source to the value that holds it there at
    /// no load; the capacitor's energy change is booked as external work. With a shared link
    /// both drives see it.
    pub fn set_dc_link_voltage(&mut self, d: DriveId, v: f64) -> bool {
        if !(v.is_finite() && v > 0.0) {
            return false;
        }
        self.force_dc_link(d, v);
        true
    }

    /// The load mass of the parameters \[kg\].
    pub fn nominal_load_mass(&self) -> f64 {
        self.params.crane.load_mass_kg
    }
}
