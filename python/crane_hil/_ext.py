"""Hand-written conveniences of the generated payload structures: `_wire.py` bases structure
`S` on the class `SExt` defined here (on `NoExt` when there is none): derived quantities with
units in their names, named codes, the command constructors. No layout here: the fields come
from the generated `_fields_` only."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the generated module imports this one
    from ._wire import ControlStatus, DriveCommand, Fault, Status


class NoExt:
    """Base of the structures without conveniences."""


class DriveStateExt:
    """Derived values of `DriveState`."""

    i_alpha_a: float
    i_beta_a: float
    u_alpha_v: float
    u_beta_v: float
    status: int
    fault: int

    @property
    def current_magnitude_a(self) -> float:
        """|i_αβ| [A] (the peak phase current in steady state)."""
        return math.hypot(self.i_alpha_a, self.i_beta_a)

    @property
    def voltage_magnitude_v(self) -> float:
        """|u_αβ| applied [V]."""
        return math.hypot(self.u_alpha_v, self.u_beta_v)

    @property
    def status_code(self) -> Status:
        """`status` as a `Status` (raises ValueError for an unknown code)."""
        from ._wire import Status

        return Status(self.status)

    @property
    def fault_code(self) -> Fault:
        """`fault` as a `Fault`."""
        from ._wire import Fault

        return Fault(self.fault)

    @property
    def is_tripped(self) -> bool:
        from ._wire import Status

        return self.status == Status.TRIPPED


class PlantStateExt:
    """Flags of `PlantState`."""

    plant_flags: int

    @property
    def is_final(self) -> bool:
        """The plant stops after this state: do not answer it."""
        from ._wire import PlantFlags

        return bool(self.plant_flags & PlantFlags.FINAL)

    @property
    def is_paused(self) -> bool:
        """Simulated time stands still: do not answer this state."""
        from ._wire import PlantFlags

        return bool(self.plant_flags & PlantFlags.PAUSED)


class DriveCommandExt:
    """Constructors of `DriveCommand` (as the Rust `DriveCommand::enabled` etc.)."""

    flags: int

    @classmethod
    def enabled(cls, u_alpha_v: float, u_beta_v: float) -> DriveCommand:
        """An enabled drive with voltage (u_α, u_β) [V]."""
        from ._wire import DriveFlags

        return cls(u_alpha_v=u_alpha_v, u_beta_v=u_beta_v, flags=DriveFlags.ENABLE)  # type: ignore[call-arg,return-value]

    @classmethod
    def rotating_phasor(
        cls, amplitude_v: float, angle_rad: float, speed_rad_s: float
    ) -> DriveCommand:
        """An enabled drive with a rotating voltage phasor: amplitude [V], angle at the start
        of the answered period [rad], speed [rad/s] (protocol.md 8.12)."""
        from ._wire import CommandMode, DriveFlags

        return cls(  # type: ignore[call-arg,return-value]
            mode=CommandMode.ROTATING_PHASOR,
            flags=DriveFlags.ENABLE,
            phasor_amplitude_v=amplitude_v,
            phasor_angle_rad=angle_rad,
            phasor_speed_rad_s=speed_rad_s,
        )

    @classmethod
    def duty_cycles(cls, duty_a: float, duty_b: float, duty_c: float) -> DriveCommand:
        """An enabled drive with three leg duty cycles, each 0..1 (protocol.md 8.12)."""
        from ._wire import CommandMode, DriveFlags

        return cls(  # type: ignore[call-arg,return-value]
            mode=CommandMode.DUTY_CYCLES,
            flags=DriveFlags.ENABLE,
            duty_a=duty_a,
            duty_b=duty_b,
            duty_c=duty_c,
        )

    @classmethod
    def disabled(cls) -> DriveCommand:
        """Inverter off, brake engaged."""
        return cls()  # type: ignore[return-value]

    @classmethod
    def fault_reset(cls) -> DriveCommand:
        """Inverter off and acknowledge a latched fault."""
        from ._wire import DriveFlags

        return cls(flags=DriveFlags.FAULT_RESET)  # type: ignore[call-arg,return-value]

    @property
    def is_enabled(self) -> bool:
        from ._wire import DriveFlags

        return bool(self.flags & DriveFlags.ENABLE)


class ControlResponseExt:
    """Named status of `ControlResponse`."""

    status: int

    @property
    def status_code(self) -> ControlStatus:
        from ._wire import ControlStatus

        return ControlStatus(self.status)
