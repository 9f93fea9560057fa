//! crane-plant: a tower crane's slewing and derricking mechanisms with their induction motor
//! drives (Loveikin et al., 2023), as a pure fixed-step model (`model`), offline runs
//! (`simulate`), and a hardware-in-the-loop server over iceoryx2 (`server`).
#![warn(missing_docs)]

pub mod config;
pub mod control;
pub mod model;
pub mod offline;
pub mod plot;
pub mod record;
pub mod report;
pub mod rt;
pub mod server;
pub mod steplog;
pub mod trace;
