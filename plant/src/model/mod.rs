//! The pure plant model: no I/O, no clock, no transport. A derivative function and a
//! fixed-step `step()` that never allocates.
//!
//! The parameter structs live in [`params`], the identification of a motor from catalog data
//! in [`identification`]; everything else a user needs is re-exported here, so each type has
//! one path.

mod brake;
mod dc_link;
mod diode_bridge;
mod drive;
mod faults;
pub mod identification;
mod integrator;
mod inverter;
mod mechanics;
mod modulator;
mod motor;
mod outputs;
pub mod params;
mod plant;
mod sensors;
mod state;
mod switching;
mod trig;
mod validate;

pub use brake::BrakeState;
pub use dc_link::DcLinkParams;
pub use integrator::{rk4_step, rk4_step_nodes};
pub use inverter::{CommandOutcome, Fault, InverterStage, InverterStatus, VoltageCommand};
pub use mechanics::{Coordinates, Disturbance};
pub use modulator::{
    duty_to_alpha_beta, CommandMode, Phasor, ReferenceError, VoltageReference, Waveform,
};
pub use motor::{Ab, InductionMachine, MotorParams, SteadyState};
pub use outputs::{CraneOutputs, DriveOutputs, EnergyBalance};
pub use params::InverterModel;
pub use params::PlantParams;
pub use plant::{Model, Plant};
pub use sensors::{phase_currents, Encoder, MAX_WINDOW};
pub use state::{idx, rotor_flux, stator_current, DriveId, StateVector, DOF, N};
pub use switching::{svpwm_duties, Devices, Legs, PeriodAverages, SwitchingModulator};
pub use validate::{fastest_mode, validate, ParamError, STABILITY_MARGIN};
