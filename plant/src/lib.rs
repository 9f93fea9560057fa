//! crane-plant: a tower crane's slewing and derricking mechanisms with their induction motor
//! drives (Loveikin et al., 2023), as a pure fixed-step model ([`model`]), a transport-free
//! per-period core ([`runtime`]) and three ways to drive it: runs in one process
//! ([`offline`]: the paper's direct-on-line start, any SDK controller in-process, replay), and
//! the hardware-in-the-loop server over iceoryx2 ([`server`]).
//!
//! Dependencies point one way: `model` ← `runtime` ← {`offline`, `server`} ← `check`
//! (scenario files with expectations, run as processes by `crane-plant check` or in-process
//! by [`check::run_in_process`]; docs/scenarios.md).
//!
//! A controller unit-tested in-process, in milliseconds, exactly as the lockstep HIL server
//! would run it:
//!
//! ```
//! use crane_plant::{closed_loop, ClosedLoopOptions, PlantParams};
//! use crane_controller_sdk::prelude::*;
//!
//! struct Off;
//! impl Controller for Off {
//!     fn step(&mut self, _state: &PlantState) -> DriveCommands {
//!         DriveCommands::default() // both inverters off
//!     }
//! }
//!
//! let run = closed_loop(&mut Off, &PlantParams::default(), &ClosedLoopOptions::new(0.01))?;
//! assert_eq!(run.periods, 100);
//! assert_eq!(run.finished.counters.commands_on_time, 100);
//! # Ok::<(), crane_plant::offline::ClosedLoopError>(())
//! ```
#![warn(missing_docs)]

#[cfg(feature = "zenoh")]
pub mod bridge;
pub mod check;
pub mod config;
pub mod model;
pub mod offline;
pub mod plot;
pub mod record;
pub mod report;
pub mod rt;
pub mod runtime;
pub mod server;
pub mod trace;

pub use model::{Plant, PlantParams};
pub use offline::{closed_loop, ClosedLoopOptions, ClosedLoopRun};
