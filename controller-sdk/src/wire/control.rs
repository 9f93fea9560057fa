//! Anyone → plant: the control service (request-response) to pause, resume, reset and inject
//! faults, now or at a simulated time.

use iceoryx2::prelude::ZeroCopySend;
use zerocopy::{FromBytes, Immutable, IntoBytes};

/// Values of [`ControlRequest::kind`].
pub mod control_kind {
    /// Stop advancing simulated time (states keep being published, flagged PAUSED).
    pub const PAUSE: u32 = 1;
    /// Advance again.
    pub const RESUME: u32 = 2;
    /// Back to the initial state at period 0, inverters off, injected faults cleared.
    pub const RESET: u32 = 3;
    /// Load mass changes to `value1` \[kg\] (a load picked up or dropped).
    pub const LOAD_MASS: u32 = 10;
    /// Wind: `value1` torque on the slewing part [N·m], `value2` radial and `value3`
    /// tangential force on the load \[N\]; zeros end it.
    pub const WIND: u32 = 11;
    /// Loss of inverter phase a of `drive` (`value1` = 0 restores it).
    pub const PHASE_LOSS: u32 = 20;
    /// DC-link voltage of `drive` becomes `value1` \[V\] (a sag, or its recovery).
    pub const DC_LINK: u32 = 21;
    /// Encoder of `drive`: `value1` = 0 healthy, 1 frozen, 2 noisy with σ = `value2` \[rad\].
    pub const ENCODER: u32 = 30;
    /// Current-sensor offsets of `drive`: `value1` on phase a, `value2` on phase b \[A\].
    pub const CURRENT_OFFSET: u32 = 31;
    /// Clear every injected fault (load mass back to its parameter, wind off, sensors healthy).
    pub const CLEAR_FAULTS: u32 = 40;
    /// Cancel scheduled requests: `value1` = the `request_id` of one, or 0 for all. Always
    /// applies at once.
    pub const CANCEL: u32 = 50;
}

/// Values of [`ControlRequest::drive`].
pub mod drive_id {
    /// The slewing drive.
    pub const SLEWING: u32 = 0;
    /// The derricking drive.
    pub const DERRICKING: u32 = 1;
}

/// Bits of `DriveState::injected_faults`.
pub mod injected {
    /// Inverter phase a open.
    pub const PHASE_LOSS: u32 = 1 << 0;
    /// DC link below its parameter.
    pub const DC_LINK_SAG: u32 = 1 << 1;
    /// Encoder frozen.
    pub const ENCODER_FROZEN: u32 = 1 << 2;
    /// Encoder noisy.
    pub const ENCODER_NOISY: u32 = 1 << 3;
    /// Current-sensor offset.
    pub const CURRENT_OFFSET: u32 = 1 << 4;
}

/// Bits of `PlantState::crane_faults`.
pub mod crane_injected {
    /// The load mass differs from its parameter.
    pub const LOAD_MASS: u32 = 1 << 0;
    /// Wind is acting.
    pub const WIND: u32 = 1 << 1;
}

/// Values of [`ControlResponse::status`].
pub mod control_status {
    /// Done (or scheduled, for a future time).
    pub const ACCEPTED: u32 = 0;
    /// Unknown kind.
    pub const UNKNOWN_KIND: u32 = 1;
    /// Drive index not 0 or 1.
    pub const BAD_DRIVE: u32 = 2;
    /// A value is not finite or out of its range.
    pub const BAD_VALUE: u32 = 3;
    /// The schedule of future requests is full (cancel some first).
    pub const SCHEDULE_FULL: u32 = 4;
    /// The time is after the end of the run (or too far ahead of an endless run).
    pub const BEYOND_RUN: u32 = 5;
    /// Too many immediate requests are waiting for the next control period.
    pub const BUSY: u32 = 6;
    /// A cancel named an id that is not scheduled.
    pub const UNKNOWN_ID: u32 = 7;
}

/// A control request.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.ControlRequest.v1")]
pub struct ControlRequest {
    /// See [`control_kind`].
    pub kind: u32,
    /// See [`drive_id`] (ignored by crane-wide kinds).
    pub drive: u32,
    /// Apply at this simulated time \[s\]; a negative or non-finite value, or a time already
    /// passed, means at the next control-period boundary.
    pub at_sim_time_s: f64,
    /// First value (meaning by kind).
    pub value1: f64,
    /// Second value.
    pub value2: f64,
    /// Third value.
    pub value3: f64,
}

/// The plant's answer.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, FromBytes, IntoBytes, Immutable)]
#[repr(C)]
#[type_name("crane_hil.ControlResponse.v1")]
pub struct ControlResponse {
    /// See [`control_status`].
    pub status: u32,
    /// Id of the scheduled request (1, 2, ...; cancel it with `control_kind::CANCEL`), or 0
    /// for a request that applies at the next control period.
    pub request_id: u32,
    /// Simulated time of the plant when it answered \[s\].
    pub sim_time_s: f64,
    /// Control period of the plant when it answered.
    pub period_index: u64,
}
