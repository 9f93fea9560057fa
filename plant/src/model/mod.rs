//! The pure plant model: no I/O, no clock, no transport. A derivative function and a
//! fixed-step `step()` that never allocates.

pub mod drive;
pub mod faults;
pub mod identification;
pub mod integrator;
pub mod inverter;
pub mod mechanics;
pub mod motor;
pub mod outputs;
pub mod params;
pub mod plant;
pub mod sensors;
pub mod state;
pub mod validate;

pub use inverter::{CommandOutcome, Fault, InverterStatus, VoltageCommand};
pub use mechanics::Disturbance;
pub use outputs::{CraneOutputs, DriveOutputs, EnergyBalance};
pub use params::PlantParams;
pub use plant::Plant;
pub use state::{DriveId, StateVector};
pub use validate::ParamError;
