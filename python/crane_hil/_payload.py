"""Base of the generated payload structures (`_wire.py`): plain ctypes data with a readable
repr, a dict view and bit-for-bit equality."""

from __future__ import annotations

import ctypes
from typing import Any, TypeVar

T = TypeVar("T", bound="Payload")


class Payload(ctypes.Structure):
    """A `#[repr(C)]` wire struct. Fields are read and written as attributes (units in the
    names); nested structs are attributes of their own payload type."""

    def to_dict(self) -> dict[str, Any]:
        """Every field by name, nested structs as dicts (e.g. for JSON)."""
        out: dict[str, Any] = {}
        for f in self._fields_:
            v = getattr(self, f[0])
            out[f[0]] = v.to_dict() if isinstance(v, Payload) else v
        return out

    def copy(self: T) -> T:
        """An independent copy."""
        return type(self).from_buffer_copy(self)

    @classmethod
    def from_bytes(cls: type[T], data: bytes) -> T:
        """The payload of exactly `sizeof` bytes as they are on the wire."""
        if len(data) != ctypes.sizeof(cls):
            raise ValueError(
                f"{cls.__name__} takes {ctypes.sizeof(cls)} bytes, got {len(data)}"
            )
        return cls.from_buffer_copy(data)

    def __eq__(self, other: object) -> bool:
        # Bit-for-bit, like the wire: 0.0 and -0.0 differ, a NaN equals the same NaN.
        if type(other) is not type(self):
            return NotImplemented
        return bytes(self) == bytes(other)

    __hash__ = None  # type: ignore[assignment]  # mutable

    def __repr__(self) -> str:
        inner = ", ".join(f"{f[0]}={getattr(self, f[0])!r}" for f in self._fields_)
        return f"{type(self).__name__}({inner})"
