"""Errors of the crane_hil client. Every error of an operation derives from one base class per
operation: `ConnectError` for connecting, `PlantGone` (a `TimeoutError`) for receiving,
`ControlError` for the control service."""

from __future__ import annotations


class InvalidInstanceName(ValueError):
    """The instance name, or the root path together with it, is unusable."""


class UnsafeInstance(RuntimeError):
    """The root path is another user's or writable by others, or a shared-memory file of the
    instance belongs to another user (Rust: `isolation::InstanceCheckError`)."""


class ConnectError(RuntimeError):
    """Connecting to a plant failed (base of the reasons below)."""


class PlantNotRunning(ConnectError):
    """No plant serves the instance (its services do not exist) within the connect timeout."""


class AlreadyControlled(ConnectError):
    """Another controller holds the instance's single command publisher."""


class ProtocolMismatch(ConnectError):
    """The plant speaks another protocol version (or another iceoryx2 version)."""


class NoPlantInfo(ConnectError):
    """The plant's information did not arrive within the connect timeout."""


class PlantGone(TimeoutError):
    """No state came within the receive timeout."""


class ControlError(RuntimeError):
    """A control request failed (base of the reasons below)."""


class ControlRefused(ControlError):
    """The plant refused a control request; `status` is its `ControlStatus`."""

    def __init__(self, message: str, status: int) -> None:
        super().__init__(message)
        self.status = status


class ControlNoAnswer(ControlError, TimeoutError):
    """The plant did not answer a control request in time."""
