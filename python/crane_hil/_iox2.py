"""The iceoryx2 Python binding (the same version as the Rust side) and its error helpers."""

from __future__ import annotations

import ctypes
import time
from typing import Any, TypeVar

try:
    import iceoryx2 as iox2
except ImportError as e:  # pragma: no cover - exercised by the tests' skip logic
    raise ImportError(
        "the Python module 'iceoryx2' is missing: pip install ./python "
        "(or pip install iceoryx2==0.10.0)"
    ) from e

#: The iceoryx2 version the Rust workspace uses; another one fails at connect (VersionMismatch).
IOX2_VERSION = "0.10.0"

T = TypeVar("T", bound=ctypes.Structure)


def error_kind(e: BaseException) -> str:
    """The variant name of an iceoryx2 error: the binding raises e.g.
    `iox2.PublishSubscribeOpenError("DoesNotExist")`, the name being its only argument."""
    return str(e.args[0]) if e.args else type(e).__name__


def copy_payload(t: type[T], sample: Any) -> T:
    """Copy a sample's payload out of shared memory into a fresh structure, then release the
    sample (a subscriber may hold at most 2 samples at once: copy, then release)."""
    v = t()
    ctypes.memmove(ctypes.addressof(v), sample.payload_ptr, ctypes.sizeof(t))
    sample.delete()
    return v


# A node creation can fail with InternalError while the last process out of the instance
# removes its empty directories (docs/protocol.md, "What a run leaves behind"; a Python client
# may be that process too, `_leave`): tried again, 8 attempts 1 ms apart, as the Rust SDK's
# `isolation::create_node` (`CREATE_ATTEMPTS`).
_CREATE_ATTEMPTS = 8


def create_node(config: Any) -> Any:
    """An ipc node with the instance config, without iceoryx2's own signal handling."""
    for attempt in range(_CREATE_ATTEMPTS):
        try:
            return (
                iox2.NodeBuilder.new()
                .config(config)
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
        except iox2.NodeCreationFailure as e:
            if "InternalError" not in str(e) or attempt + 1 == _CREATE_ATTEMPTS:
                raise
            time.sleep(0.001)
    raise AssertionError("unreachable")


class Closing:
    """Context-manager and finaliser behaviour of the classes that own iceoryx2 ports."""

    def close(self) -> None:  # overridden
        raise NotImplementedError

    def __enter__(self: Any) -> Any:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass


__all__ = ["iox2", "IOX2_VERSION", "error_kind", "copy_payload", "create_node", "Closing"]
