//! The per-period core, free of any transport: what happens in one control period, whoever
//! drives it. It owns the command rules (which command is taken, validation, clamp, trip,
//! watchdog, staleness), the counters, the typed control requests and their schedule, the
//! sensor layer (measured vs. truth), the step log (Table 1 + trace) and the record. The
//! iceoryx2 server, the in-process closed loop, `simulate` and `replay` all run the plant
//! through it, so their bit-for-bit agreement follows from the structure.
//!
//! One period, as every driver performs it:
//!
//! 1. [`Runtime::submit`] the control requests that came (answered at once);
//! 2. [`Runtime::begin_period`]: the due requests apply;
//! 3. [`Runtime::state`]: the state to publish (sensors sampled once);
//! 4. [`Runtime::offer`] each command that came for it;
//! 5. [`Runtime::close_period`] with what the driver knows of the controller's
//!    [`Liveness`]: the command taken applies, the watchdog runs, the plant advances.
//!
//! Time inside the core is simulated time only; wall-clock facts enter as [`Liveness`].

mod commands;
mod core;
mod overruns;
mod requests;
mod schedule;
mod sensors;
mod steplog;
mod wire_map;

pub use self::core::{Closed, Finished, Runtime, RuntimeError, RuntimeOptions};
pub use commands::{Liveness, Offer, Pacing};
pub use overruns::{classify_overrun, count_overrun, OverrunCause, PeriodShares, PeriodStamps};
pub use requests::{bounds, CancelTarget, Request, RequestError, Timed, When};
pub use schedule::{IMMEDIATE_CAPACITY, TIMED_CAPACITY};
pub use sensors::{EncoderHealth, SensorFaults};
pub use steplog::StepLog;
pub use wire_map::{fault_code, plant_info, request_to_wire, status_code, voltage_command};
