//! The payloads as bytes, exactly as they lie in shared memory: what `crane-plant bridge` and a
//! remote controller exchange over Zenoh (docs/protocol.md, "Zenoh key space"). Decoding checks
//! the length (and, where the payload has one, the protocol version and finiteness).

use super::{ControlRequest, ControlResponse, ControllerCommand, PlantInfo, PlantState};
use zerocopy::{FromBytes, Immutable, IntoBytes};

/// A wire payload that has a byte form (`#[repr(C)]`, no padding: zerocopy checks it).
pub trait Payload: FromBytes + IntoBytes + Immutable + Copy {
    /// The payload's name in error messages.
    const NAME: &'static str;
}

impl Payload for PlantState {
    const NAME: &'static str = "PlantState";
}
impl Payload for PlantInfo {
    const NAME: &'static str = "PlantInfo";
}
impl Payload for ControllerCommand {
    const NAME: &'static str = "ControllerCommand";
}
impl Payload for ControlRequest {
    const NAME: &'static str = "ControlRequest";
}
impl Payload for ControlResponse {
    const NAME: &'static str = "ControlResponse";
}

/// Why bytes are not a valid payload.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PayloadError {
    /// The length is not the payload's size.
    #[error("{payload} payload of {got} bytes: expected exactly {expected}")]
    WrongSize {
        /// Payload name.
        payload: &'static str,
        /// `size_of` the payload \[B\].
        expected: usize,
        /// Length received \[B\].
        got: usize,
    },
    /// A value that must be finite is not.
    #[error("{payload} field {field} is {value}: expected a finite number")]
    NotFinite {
        /// Payload name.
        payload: &'static str,
        /// Field name.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// The payload's protocol version is not this SDK's.
    #[error("{payload} of protocol version {got}: this build speaks {expected}")]
    ProtocolVersion {
        /// Payload name.
        payload: &'static str,
        /// Version received.
        got: u32,
        /// [`super::PROTOCOL_VERSION`].
        expected: u32,
    },
}

/// The payload's bytes (no copy).
pub fn as_bytes<T: Payload>(value: &T) -> &[u8] {
    value.as_bytes()
}

/// The payload in `bytes`, which must be exactly `size_of::<T>()` long (any alignment).
pub fn from_bytes<T: Payload>(bytes: &[u8]) -> Result<T, PayloadError> {
    T::read_from_bytes(bytes).map_err(|_| PayloadError::WrongSize {
        payload: T::NAME,
        expected: core::mem::size_of::<T>(),
        got: bytes.len(),
    })
}

/// A command from bytes, with finite voltages (what the bridge lets through to the plant).
pub fn command_from_bytes(bytes: &[u8]) -> Result<ControllerCommand, PayloadError> {
    let cmd: ControllerCommand = from_bytes(bytes)?;
    let fields = [
        ("slewing.u_alpha_v", cmd.slewing.u_alpha_v),
        ("slewing.u_beta_v", cmd.slewing.u_beta_v),
        ("derricking.u_alpha_v", cmd.derricking.u_alpha_v),
        ("derricking.u_beta_v", cmd.derricking.u_beta_v),
    ];
    for (field, value) in fields {
        if !value.is_finite() {
            return Err(PayloadError::NotFinite {
                payload: ControllerCommand::NAME,
                field,
                value,
            });
        }
    }
    Ok(cmd)
}

/// A state from bytes, of this SDK's protocol version.
pub fn state_from_bytes(bytes: &[u8]) -> Result<PlantState, PayloadError> {
    let state: PlantState = from_bytes(bytes)?;
    if state.protocol_version != super::PROTOCOL_VERSION {
        return Err(PayloadError::ProtocolVersion {
            payload: PlantState::NAME,
            got: state.protocol_version,
            expected: super::PROTOCOL_VERSION,
        });
    }
    Ok(state)
}

/// Plant information from bytes, of this SDK's protocol version.
pub fn info_from_bytes(bytes: &[u8]) -> Result<PlantInfo, PayloadError> {
    let info: PlantInfo = from_bytes(bytes)?;
    if info.protocol_version != super::PROTOCOL_VERSION {
        return Err(PayloadError::ProtocolVersion {
            payload: PlantInfo::NAME,
            got: info.protocol_version,
            expected: super::PROTOCOL_VERSION,
        });
    }
    Ok(info)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::DriveCommand;

    #[test]
    fn bytes_round_trip_and_wrong_lengths_are_refused() {
        let cmd = ControllerCommand {
            answers_period: 7,
            send_monotonic_ns: 9,
            slewing: DriveCommand::enabled(1.5, -2.0),
            derricking: DriveCommand::disabled(),
        };
        let b = as_bytes(&cmd);
        assert_eq!(b.len(), core::mem::size_of::<ControllerCommand>());
        assert_eq!(command_from_bytes(b), Ok(cmd));
        // Unaligned copies decode too.
        let mut shifted = vec![0u8; b.len() + 1];
        shifted[1..].copy_from_slice(b);
        assert_eq!(command_from_bytes(&shifted[1..]), Ok(cmd));
        for len in [0, b.len() - 1, b.len() + 1] {
            assert!(matches!(
                command_from_bytes(&shifted[..len]),
                Err(PayloadError::WrongSize { got, .. }) if got == len
            ));
        }
    }

    #[test]
    fn non_finite_voltages_and_other_versions_are_refused() {
        let mut cmd = ControllerCommand::default();
        cmd.derricking.u_beta_v = f64::NAN;
        assert!(matches!(
            command_from_bytes(as_bytes(&cmd)),
            Err(PayloadError::NotFinite {
                field: "derricking.u_beta_v",
                ..
            })
        ));
        let info = PlantInfo {
            protocol_version: crate::wire::PROTOCOL_VERSION + 1,
            ..PlantInfo::default()
        };
        assert!(matches!(
            info_from_bytes(as_bytes(&info)),
            Err(PayloadError::ProtocolVersion { .. })
        ));
    }
}
