//! Control requests, decoded once at the boundary: a wire [`ControlRequest`] becomes a typed
//! [`Timed`] [`Request`] with every value inside its physical bounds, or a [`RequestError`]
//! naming what was wrong. Everything after this point matches the enum exhaustively, so a new
//! kind is a compile error until every place handles it.

use super::sensors::EncoderHealth;
use crate::model::{Disturbance, DriveId};
use crane_controller_sdk::wire::control::{control_kind as kind, control_status as status};
use crane_controller_sdk::wire::ControlRequest;

/// Bounds of the values a request may carry: what the fixed step integrates and a drive's
/// sensors can physically report. Documented in docs/protocol.md (control service).
pub mod bounds {
    /// Largest load mass \[kg\] (100 t; the paper's crane carries 5 t).
    pub const LOAD_MASS_KG: f64 = 1e5;
    /// Largest wind torque on the slewing part [N·m].
    pub const WIND_TORQUE_NM: f64 = 1e7;
    /// Largest wind force on the load, radial or tangential \[N\].
    pub const WIND_FORCE_N: f64 = 1e6;
    /// Largest DC-link voltage \[V\] (a low-voltage drive).
    pub const DC_LINK_V: f64 = 2000.0;
    /// Largest encoder angle noise σ \[rad\] (one revolution).
    pub const ENCODER_SIGMA_RAD: f64 = std::f64::consts::TAU;
    /// Largest current-sensor offset \[A\] (far beyond any over-current trip of these drives).
    pub const CURRENT_OFFSET_A: f64 = 1000.0;
    /// How far ahead of the plant's time a request may be scheduled when the run has no end
    /// \[s\] (about 11.6 days of simulated time).
    pub const SCHEDULE_AHEAD_S: f64 = 1e6;
}

/// What a control request does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Request {
    /// Stop advancing simulated time.
    Pause,
    /// Advance again.
    Resume,
    /// Back to the initial state at period 0.
    Reset,
    /// The load mass becomes this \[kg\].
    LoadMass(f64),
    /// Wind on the slewing part and the load (zeros end it).
    Wind(Disturbance),
    /// Inverter phase a of a drive opens (`true`) or is restored.
    PhaseLoss(DriveId, bool),
    /// The DC-link voltage of a drive becomes this \[V\].
    DcLink(DriveId, f64),
    /// The encoder of a drive.
    Encoder(DriveId, EncoderHealth),
    /// Offsets of a drive's phase a and b current sensors \[A\].
    CurrentOffset(DriveId, [f64; 2]),
    /// Every injected fault cleared.
    ClearFaults,
    /// Cancel scheduled requests.
    Cancel(CancelTarget),
}

/// Which scheduled requests a cancel removes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CancelTarget {
    /// Every scheduled request.
    All,
    /// The one with this id (from its response).
    Id(u32),
}

/// When a request applies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum When {
    /// At the next control-period boundary.
    Now,
    /// At the first control-period boundary at or after this simulated time \[s\].
    At(f64),
}

/// A decoded request with its time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timed {
    /// What it does.
    pub request: Request,
    /// When.
    pub when: When,
}

/// Why a request was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum RequestError {
    /// The kind is not one of `control_kind`.
    #[error("request kind {0} is unknown")]
    UnknownKind(u32),
    /// The drive is not 0 (slewing) or 1 (derricking).
    #[error("drive {0} does not exist: 0 is the slewing drive, 1 the derricking drive")]
    BadDrive(u32),
    /// A value is not finite or outside its bounds.
    #[error("{field} = {value} is invalid: expected {expected}")]
    BadValue {
        /// Which value (`value1`, ...), with its meaning.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Its bounds.
        expected: &'static str,
    },
    /// The time is after the end of the run (or too far ahead of an endless one).
    #[error("at = {at_s} s is after the last time this run reaches ({last_s} s)")]
    BeyondRun {
        /// The time asked for \[s\].
        at_s: f64,
        /// The latest time allowed \[s\].
        last_s: f64,
    },
    /// The schedule of timed requests is full (cancel some first).
    #[error("the schedule already holds {0} timed requests")]
    ScheduleFull(usize),
    /// Immediate requests come faster than periods pass.
    #[error("{0} immediate requests are already waiting for the next period")]
    Busy(usize),
    /// A cancel named an id that is not scheduled.
    #[error("no scheduled request has id {0}")]
    UnknownId(u32),
}

impl RequestError {
    /// The `control_status` code of the response.
    pub fn status(&self) -> u32 {
        match self {
            Self::UnknownKind(_) => status::UNKNOWN_KIND,
            Self::BadDrive(_) => status::BAD_DRIVE,
            Self::BadValue { .. } => status::BAD_VALUE,
            Self::BeyondRun { .. } => status::BEYOND_RUN,
            Self::ScheduleFull(_) => status::SCHEDULE_FULL,
            Self::Busy(_) => status::BUSY,
            Self::UnknownId(_) => status::UNKNOWN_ID,
        }
    }
}

fn drive(r: &ControlRequest) -> Result<DriveId, RequestError> {
    match r.drive {
        0 => Ok(DriveId::Slewing),
        1 => Ok(DriveId::Derricking),
        other => Err(RequestError::BadDrive(other)),
    }
}

/// `value` finite and |value| ≤ `max` (and > 0 when `positive`).
fn bounded(
    field: &'static str,
    value: f64,
    max: f64,
    positive: bool,
    expected: &'static str,
) -> Result<f64, RequestError> {
    let ok = value.is_finite() && value.abs() <= max && (!positive || value > 0.0);
    if ok {
        Ok(value)
    } else {
        Err(RequestError::BadValue {
            field,
            value,
            expected,
        })
    }
}

fn encoder(r: &ControlRequest) -> Result<EncoderHealth, RequestError> {
    let mode = r.value1;
    if mode == 0.0 {
        Ok(EncoderHealth::Ok)
    } else if mode == 1.0 {
        Ok(EncoderHealth::Frozen)
    } else if mode == 2.0 {
        let sigma = bounded(
            "value2 (encoder noise sigma, rad)",
            r.value2,
            bounds::ENCODER_SIGMA_RAD,
            false,
            "0 to 2π rad",
        )?;
        if sigma < 0.0 {
            return Err(RequestError::BadValue {
                field: "value2 (encoder noise sigma, rad)",
                value: sigma,
                expected: "0 to 2π rad",
            });
        }
        Ok(EncoderHealth::Noisy(sigma))
    } else {
        Err(RequestError::BadValue {
            field: "value1 (encoder mode)",
            value: mode,
            expected: "0 (healthy), 1 (frozen) or 2 (noisy)",
        })
    }
}

impl Request {
    /// Decode the kind and values of a wire request (not its time).
    pub fn decode(r: &ControlRequest) -> Result<Self, RequestError> {
        Ok(match r.kind {
            kind::PAUSE => Self::Pause,
            kind::RESUME => Self::Resume,
            kind::RESET => Self::Reset,
            kind::LOAD_MASS => Self::LoadMass(bounded(
                "value1 (load mass, kg)",
                r.value1,
                bounds::LOAD_MASS_KG,
                true,
                "a mass in (0, 1e5] kg",
            )?),
            kind::WIND => {
                let force =
                    |field, v| bounded(field, v, bounds::WIND_FORCE_N, false, "|F| <= 1e6 N");
                Self::Wind(Disturbance {
                    slewing_torque_nm: bounded(
                        "value1 (wind torque, N·m)",
                        r.value1,
                        bounds::WIND_TORQUE_NM,
                        false,
                        "|M| <= 1e7 N·m",
                    )?,
                    load_radial_force_n: force("value2 (radial wind force, N)", r.value2)?,
                    load_tangential_force_n: force("value3 (tangential wind force, N)", r.value3)?,
                })
            }
            kind::PHASE_LOSS => {
                let open = bounded(
                    "value1 (phase open)",
                    r.value1,
                    f64::MAX,
                    false,
                    "a finite number (0 restores)",
                )?;
                Self::PhaseLoss(drive(r)?, open != 0.0)
            }
            kind::DC_LINK => Self::DcLink(
                drive(r)?,
                bounded(
                    "value1 (DC-link voltage, V)",
                    r.value1,
                    bounds::DC_LINK_V,
                    true,
                    "a voltage in (0, 2000] V",
                )?,
            ),
            kind::ENCODER => Self::Encoder(drive(r)?, encoder(r)?),
            kind::CURRENT_OFFSET => {
                let amps = |field, v| {
                    bounded(
                        field,
                        v,
                        bounds::CURRENT_OFFSET_A,
                        false,
                        "|offset| <= 1000 A",
                    )
                };
                Self::CurrentOffset(
                    drive(r)?,
                    [
                        amps("value1 (phase a offset, A)", r.value1)?,
                        amps("value2 (phase b offset, A)", r.value2)?,
                    ],
                )
            }
            kind::CLEAR_FAULTS => Self::ClearFaults,
            kind::CANCEL => {
                let id = r.value1;
                if id == 0.0 {
                    Self::Cancel(CancelTarget::All)
                } else if id >= 1.0 && id <= f64::from(u32::MAX) && id.fract() == 0.0 {
                    Self::Cancel(CancelTarget::Id(id as u32))
                } else {
                    return Err(RequestError::BadValue {
                        field: "value1 (request id)",
                        value: id,
                        expected: "0 (all) or the id of a scheduled request",
                    });
                }
            }
            other => return Err(RequestError::UnknownKind(other)),
        })
    }
}

impl Timed {
    /// Decode a wire request received at simulated time `now_s`; `last_s` is the last time the
    /// run reaches (its end), if it has one. A negative or non-finite time, or one already
    /// passed, means now; a cancel always applies now.
    pub fn decode(
        r: &ControlRequest,
        now_s: f64,
        last_s: Option<f64>,
    ) -> Result<Self, RequestError> {
        let request = Request::decode(r)?;
        let at = r.at_sim_time_s;
        let when = if matches!(request, Request::Cancel(_)) || !(at.is_finite() && at > now_s) {
            When::Now
        } else {
            let last = last_s.unwrap_or(now_s + bounds::SCHEDULE_AHEAD_S);
            if at > last {
                return Err(RequestError::BeyondRun {
                    at_s: at,
                    last_s: last,
                });
            }
            When::At(at)
        };
        Ok(Self { request, when })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn req(kind: u32, drive: u32, v: [f64; 3]) -> ControlRequest {
        ControlRequest {
            kind,
            drive,
            at_sim_time_s: -1.0,
            value1: v[0],
            value2: v[1],
            value3: v[2],
        }
    }

    #[test]
    fn every_valued_kind_refuses_extreme_and_non_finite_values() {
        let extremes = [
            f64::NAN,
            f64::INFINITY,
            -f64::INFINITY,
            1e300,
            -1e300,
            1e308,
        ];
        for k in [
            kind::LOAD_MASS,
            kind::WIND,
            kind::DC_LINK,
            kind::CURRENT_OFFSET,
        ] {
            for x in extremes {
                for slot in 0..3 {
                    let mut v = [1.0; 3];
                    v[slot] = x;
                    let r = Request::decode(&req(k, 0, v));
                    let used = match k {
                        kind::LOAD_MASS | kind::DC_LINK => slot == 0,
                        kind::CURRENT_OFFSET => slot < 2,
                        _ => true,
                    };
                    assert_eq!(r.is_err(), used, "kind {k} slot {slot} value {x}: {r:?}");
                }
            }
        }
        for x in extremes {
            assert!(Request::decode(&req(kind::ENCODER, 0, [2.0, x, 0.0])).is_err());
            assert!(Request::decode(&req(kind::ENCODER, 0, [x, 0.1, 0.0])).is_err());
            assert!(
                Request::decode(&req(kind::PHASE_LOSS, 1, [x, 0.0, 0.0])).is_err() != x.is_finite()
            );
        }
        assert!(Request::decode(&req(kind::ENCODER, 0, [2.0, -0.1, 0.0])).is_err());
        assert_eq!(
            Request::decode(&req(kind::DC_LINK, 2, [500.0, 0.0, 0.0])),
            Err(RequestError::BadDrive(2))
        );
        assert_eq!(
            Request::decode(&req(999, 0, [0.0; 3])),
            Err(RequestError::UnknownKind(999))
        );
    }

    #[test]
    fn times_are_bounded_to_the_run() {
        let mut r = req(kind::WIND, 0, [0.0; 3]);
        r.at_sim_time_s = 1e300;
        assert!(matches!(
            Timed::decode(&r, 0.0, Some(10.0)),
            Err(RequestError::BeyondRun { .. })
        ));
        assert!(matches!(
            Timed::decode(&r, 0.0, None),
            Err(RequestError::BeyondRun { .. })
        ));
        r.at_sim_time_s = 5.0;
        assert_eq!(
            Timed::decode(&r, 0.0, Some(10.0)).unwrap().when,
            When::At(5.0)
        );
        assert_eq!(Timed::decode(&r, 6.0, Some(10.0)).unwrap().when, When::Now);
        r.at_sim_time_s = f64::NAN;
        assert_eq!(Timed::decode(&r, 0.0, Some(10.0)).unwrap().when, When::Now);
    }
}
