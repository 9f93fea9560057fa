//! Derived quantities of the current plant state: what a drive measures, what the simulation
//! knows, and the energy balance.

use super::mechanics::{sway_along_boom, sway_perpendicular, sway_total};
use super::motor::Ab;
use super::plant::Plant;
use super::state::{idx, rotor_flux, stator_current, DriveId, DOF};

/// One drive at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveOutputs {
    /// Stator current i1 (α, β) \[A\].
    pub stator_current: Ab,
    /// Rotor flux linkage ψ2 (α, β) \[Wb\].
    pub rotor_flux: Ab,
    /// Terminal voltage applied by the inverter (α, β) \[V\].
    pub voltage: Ab,
    /// Electromagnetic torque [N·m].
    pub torque_nm: f64,
    /// Electrical input power (3/2)·u·i \[W\].
    pub power_w: f64,
    /// Mechanical rotor angle \[rad\] (unwrapped).
    pub rotor_angle_rad: f64,
    /// Mechanical rotor speed [rad/s].
    pub rotor_speed_rad_s: f64,
}

/// The crane at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CraneOutputs {
    /// Coordinates α, φ, ψ, x, z, β.
    pub q: [f64; DOF],
    /// Their rates.
    pub v: [f64; DOF],
    /// Sway along the boom (z − x)/H \[rad\].
    pub sway_along_rad: f64,
    /// Sway perpendicular to the boom x(φ − ψ)/H \[rad\].
    pub sway_perpendicular_rad: f64,
    /// Total sway angle ϑ = d/H from the exact trolley–load distance \[rad\].
    pub sway_total_rad: f64,
    /// Elastic-viscous rope force C3(rβ−z) + b3(rβ̇−ż) \[N\].
    pub rope_force_n: f64,
    /// Elastic-viscous tower (slewing drive) torque C1(α−φ) + b1(α̇−φ̇) [N·m].
    pub tower_torque_nm: f64,
    /// Rope elongation rβ − z \[m\].
    pub rope_elongation_m: f64,
    /// Tower twist (slewing drive torsion) α − φ \[rad\].
    pub tower_twist_rad: f64,
}

/// Energy bookkeeping since the initial state \[J\].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyBalance {
    /// Electrical energy drawn from the supply by the rectifiers.
    pub input_j: f64,
    /// Electrical energy into both motors' terminals (negative while they feed back; part of
    /// the internal flows, not of the balance).
    pub motor_input_j: f64,
    /// Brake chopper (braking resistor) losses (part of `dissipated_j`).
    pub chopper_j: f64,
    /// Diode losses: forward drops and conduction stops (part of `dissipated_j`).
    pub diode_j: f64,
    /// Supply line resistance losses (part of `dissipated_j`).
    pub line_j: f64,
    /// Conduction losses of the switching inverters' switches and diodes (part of
    /// `dissipated_j`; 0 for the average-value inverter).
    pub conduction_j: f64,
    /// Switching energy of the switching inverters' commutations (part of `dissipated_j`).
    pub switching_j: f64,
    /// Work of external disturbances on the crane.
    pub external_j: f64,
    /// Change of stored energy (kinetic + potential + magnetic + DC links).
    pub stored_change_j: f64,
    /// Copper, iron, windage, damping, friction, gear, brake, chopper, diode, line and
    /// inverter (conduction, switching) losses.
    pub dissipated_j: f64,
    /// input + external − stored change − dissipated.
    pub residual_j: f64,
}

impl EnergyBalance {
    /// |residual| relative to the energy that went in (or to the largest term).
    pub fn residual_rel(&self) -> f64 {
        let scale = (self.input_j.abs() + self.external_j.abs())
            .max(self.stored_change_j.abs())
            .max(self.dissipated_j.abs());
        if scale > 0.0 {
            self.residual_j / scale
        } else {
            0.0
        }
    }
}

impl Plant {
    /// Outputs of one drive.
    pub fn drive_outputs(&self, d: DriveId) -> DriveOutputs {
        let y = self.state();
        let drive = &self.model().drives[d.index()];
        let (i1, psi2) = (stator_current(y, d), rotor_flux(y, d));
        let (u, power_w) = self.terminal_now(d);
        let c = d.coordinate();
        DriveOutputs {
            stator_current: i1,
            rotor_flux: psi2,
            voltage: u,
            torque_nm: drive.machine.torque(i1, psi2),
            power_w,
            rotor_angle_rad: drive.train.ratio * y[c],
            rotor_speed_rad_s: drive.train.ratio * y[idx::RATE + c],
        }
    }

    /// Outputs of the crane.
    pub fn crane_outputs(&self) -> CraneOutputs {
        let y = self.state();
        let q: [f64; DOF] = std::array::from_fn(|i| y[i]);
        let v: [f64; DOF] = std::array::from_fn(|i| y[idx::RATE + i]);
        let mech = &self.model().mech;
        CraneOutputs {
            q,
            v,
            sway_along_rad: sway_along_boom(&q, mech.h),
            sway_perpendicular_rad: sway_perpendicular(&q, mech.h),
            sway_total_rad: sway_total(&q, mech.h),
            rope_force_n: mech.rope_force(&q, &v),
            tower_torque_nm: mech.tower_torque(&q, &v),
            rope_elongation_m: self.params().crane.drum_radius_m * y[idx::BETA] - y[idx::Z],
            tower_twist_rad: y[idx::ALPHA] - y[idx::PHI],
        }
    }

    /// Energy balance since the initial state.
    pub fn energy_balance(&self) -> EnergyBalance {
        let (y, y0) = (self.state(), self.initial_state());
        let acc = |i: usize| y[i] - y0[i];
        let input_j = acc(idx::E_GRID);
        let external_j = acc(idx::E_EXTERNAL) + self.jump_external_j;
        let chopper_j = acc(idx::E_CHOPPER);
        let diode_j = acc(idx::E_DIODE) + self.diode_jump_loss();
        let line_j = acc(idx::E_LINE);
        let conduction_j = acc(idx::E_CONDUCTION);
        let switching_j = self.switching_loss();
        let dissipated_j = acc(idx::E_COPPER)
            + acc(idx::E_DAMPING)
            + acc(idx::E_FRICTION)
            + acc(idx::E_DRIVE)
            + acc(idx::E_BRAKE)
            + acc(idx::E_ROTOR_COPPER)
            + acc(idx::E_IRON)
            + acc(idx::E_WINDAGE)
            + chopper_j
            + diode_j
            + line_j
            + conduction_j
            + switching_j
            + self.jump_dissipated_j;
        let model = self.model();
        let stored_change_j = model.stored_energy(y) - model.stored_energy(y0);
        EnergyBalance {
            input_j,
            motor_input_j: acc(idx::E_IN_SLEW) + acc(idx::E_IN_DERRICK),
            chopper_j,
            diode_j,
            line_j,
            conduction_j,
            switching_j,
            external_j,
            stored_change_j,
            dissipated_j,
            residual_j: input_j + external_j - stored_change_j - dissipated_j,
        }
    }
}
