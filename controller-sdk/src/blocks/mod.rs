//! Building blocks every drive controller needs.

pub mod grid;
pub mod pi;
pub mod ramp;
pub mod svpwm;
pub mod transforms;
