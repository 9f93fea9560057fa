//! # crane-controller-sdk
//!
//! What a controller of the crane-hil plant links against: the wire contract (`wire`), a
//! connection to a plant instance over iceoryx2 zero-copy shared memory, a [`Controller`]
//! trait with a runner that does the loop, and the building blocks of drive control
//! (Clarke/Park transforms, PI with anti-windup, ramps).
//!
//! Terminal 1 runs the plant, terminal 2 the controller:
//!
//! ```text
//! crane-plant serve --instance demo --clock lockstep
//! cargo run --release --bin my-controller
//! ```
//!
//! A complete controller: direct-on-line grid voltage on both drives.
//!
//! ```no_run
//! use crane_controller_sdk::prelude::*;
//! use crane_controller_sdk::blocks::grid::{grid_command, phase_amplitude};
//!
//! struct DirectOnLine;
//!
//! impl Controller for DirectOnLine {
//!     fn step(&mut self, state: &PlantState) -> DriveCommands {
//!         let omega = 2.0 * std::f64::consts::PI * 50.0;
//!         // The grid as a rotating phasor: the plant rotates it inside the period.
//!         let u = grid_command(state.sim_time_s, phase_amplitude(380.0), omega, 1.0);
//!         DriveCommands {
//!             slewing: u,
//!             derricking: u,
//!         }
//!     }
//! }
//!
//! fn main() -> Result<(), RunError> {
//!     let mut opts = RunOptions::new("demo").with_ctrl_c();
//!     opts.until_sim_time_s = Some(20.0);
//!     let summary = run(&mut DirectOnLine, &opts)?;
//!     println!("{}", summary.timing_line());
//!     Ok(())
//! }
//! ```
//!
//! ## The same controller in-process, for `cargo test`
//!
//! `crane_plant::closed_loop` runs any [`Controller`] against the plant inside the calling
//! process (no IPC), through the same per-period core and the same wire structs as the
//! lockstep server: the trace and the report are those of the HIL run, bit for bit, in
//! milliseconds. A unit test of a controller:
//!
//! ```
//! use crane_controller_sdk::prelude::*;
//! use crane_plant::{closed_loop, ClosedLoopOptions, PlantParams};
//!
//! /// Holds both inverters at a small constant voltage vector.
//! struct Hold;
//!
//! impl Controller for Hold {
//!     fn step(&mut self, _state: &PlantState) -> DriveCommands {
//!         DriveCommands {
//!             slewing: DriveCommand::enabled(5.0, 0.0),
//!             derricking: DriveCommand::enabled(5.0, 0.0),
//!         }
//!     }
//! }
//!
//! let run = closed_loop(&mut Hold, &PlantParams::default(), &ClosedLoopOptions::new(0.05))?;
//! assert_eq!(run.periods, 500);
//! assert_eq!(run.finished.counters.command_timeouts, 0);
//! let last = run.last_state.expect("states were published");
//! assert!(last.derricking.i_alpha_a > 0.0, "a DC voltage drives a DC current");
//! # Ok::<(), crane_plant::offline::ClosedLoopError>(())
//! ```
#![warn(missing_docs)]

pub mod answer_drops;
pub mod blocks;
pub mod clock;
pub mod connection;
pub mod controller;
pub mod error;
pub mod event_wait;
pub mod fault_injection;
pub mod isolation;
mod os;
pub mod prelude;
#[cfg(feature = "zenoh")]
pub mod remote;
pub mod transport;
pub mod wire;

pub use connection::PlantConnection;
pub use controller::Controller;
pub use transport::ControllerTransport;
