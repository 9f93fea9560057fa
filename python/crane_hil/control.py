"""`PlantControl`: a client of a plant's control service `crane/control` (pause, resume, reset,
fault injection, now or at a simulated time), as the Rust SDK's `fault_injection::PlantControl`
(docs/protocol.md 8.8)."""

from __future__ import annotations

import time
from typing import Any, Optional

from ._iox2 import Closing, copy_payload, create_node, error_kind, iox2
from ._leave import leave
from ._wire import (
    DEFAULT_INSTANCE,
    ControlKind,
    ControlRequest,
    ControlResponse,
    ControlStatus,
    DriveId,
    ServiceName,
)
from .errors import (
    ConnectError,
    ControlNoAnswer,
    ControlRefused,
    PlantNotRunning,
    ProtocolMismatch,
)
from .location import check_instance_location, check_instance_name, instance_config


class PlantControl(Closing):
    """A client of one plant's control service. Release it with `close()` or use it as a
    context manager. Every request method returns the `ControlResponse` and raises
    `ControlRefused` (with the status) or `ControlNoAnswer`."""

    def __init__(self) -> None:
        self.instance = ""
        self._node: Any = None
        self._service: Any = None
        self._client: Any = None
        # Set before the node is created: `close()` then leaves the instance (`_leave.leave`),
        # on a failed connect too.
        self._leave_root: Optional[tuple[str, Optional[str]]] = None

    @classmethod
    def connect(cls, instance: str = DEFAULT_INSTANCE, root: Optional[str] = None) -> "PlantControl":
        """Connect to the control service of `instance` under `root_dir(root)` (raises
        `PlantNotRunning`, `ProtocolMismatch`, `ConnectError`; only opens, never creates)."""
        check_instance_name(instance)
        if not check_instance_location(instance, root):
            raise PlantNotRunning(f"no plant is running on instance {instance!r}")
        c = cls()
        try:
            c.instance = instance
            c._leave_root = (instance, root)
            c._node = create_node(instance_config(instance, root))
            try:
                c._service = (
                    c._node.service_builder(iox2.ServiceName.new(ServiceName.CONTROL))
                    .request_response(ControlRequest, ControlResponse)
                    .open()
                )
            except iox2.RequestResponseOpenError as e:
                kind = error_kind(e)
                if kind == "DoesNotExist":
                    raise PlantNotRunning(
                        f"no plant is running on instance {instance!r}"
                    ) from None
                if kind in ("IncompatibleTypes", "VersionMismatch", "InvalidTypeDefinition"):
                    raise ProtocolMismatch(
                        f"instance {instance!r}, service {ServiceName.CONTROL}: {kind}"
                    ) from None
                raise ConnectError(
                    f"instance {instance!r}: opening {ServiceName.CONTROL}: {kind}"
                ) from None
            c._client = c._service.client_builder().create()
            return c
        except BaseException:
            c.close()
            raise

    def request(self, r: ControlRequest, timeout: float = 2.0) -> ControlResponse:
        """Send `r` and wait for the answer; raise `ControlRefused` unless it is accepted."""
        pending = self._client.loan_uninit().write_payload(r).send()
        deadline = time.monotonic() + timeout
        try:
            while True:
                response = pending.receive()
                if response is not None:
                    resp = copy_payload(ControlResponse, response)
                    break
                if time.monotonic() >= deadline:
                    raise ControlNoAnswer(
                        f"plant on instance {self.instance!r} did not answer within {timeout} s"
                    )
                time.sleep(100e-6)
        finally:
            pending.delete()
        if resp.status != ControlStatus.ACCEPTED:
            try:
                name = ControlStatus(resp.status).name
            except ValueError:
                name = "unknown status"
            raise ControlRefused(
                f"plant on instance {self.instance!r} refused the request "
                f"(status {resp.status}: {name})",
                resp.status,
            )
        return resp

    def _send(
        self,
        kind: ControlKind,
        drive: int = 0,
        at: Optional[float] = None,
        v1: float = 0.0,
        v2: float = 0.0,
        v3: float = 0.0,
    ) -> ControlResponse:
        return self.request(
            ControlRequest(
                kind=kind,
                drive=drive,
                at_sim_time_s=-1.0 if at is None else at,
                value1=v1,
                value2=v2,
                value3=v3,
            )
        )

    def pause(self, at: Optional[float] = None) -> ControlResponse:
        return self._send(ControlKind.PAUSE, at=at)

    def resume(self) -> ControlResponse:
        # A RESUME with a future time never becomes due on a paused plant.
        return self._send(ControlKind.RESUME)

    def reset(self, at: Optional[float] = None) -> ControlResponse:
        return self._send(ControlKind.RESET, at=at)

    def load_mass(self, kg: float, at: Optional[float] = None) -> ControlResponse:
        return self._send(ControlKind.LOAD_MASS, at=at, v1=kg)

    def wind(
        self, torque_nm: float, radial_n: float, tangential_n: float, at: Optional[float] = None
    ) -> ControlResponse:
        return self._send(ControlKind.WIND, at=at, v1=torque_nm, v2=radial_n, v3=tangential_n)

    def phase_loss(self, drive: DriveId, open_: bool = True, at: Optional[float] = None) -> ControlResponse:
        return self._send(ControlKind.PHASE_LOSS, drive, at, 1.0 if open_ else 0.0)

    def dc_link(self, drive: DriveId, volts: float, at: Optional[float] = None) -> ControlResponse:
        return self._send(ControlKind.DC_LINK, drive, at, volts)

    def encoder(
        self, drive: DriveId, mode: int, sigma_rad: float = 0.0, at: Optional[float] = None
    ) -> ControlResponse:
        return self._send(ControlKind.ENCODER, drive, at, float(mode), sigma_rad)

    def current_offset(
        self, drive: DriveId, a_a: float, b_a: float = 0.0, at: Optional[float] = None
    ) -> ControlResponse:
        return self._send(ControlKind.CURRENT_OFFSET, drive, at, a_a, b_a)

    def clear_faults(self, at: Optional[float] = None) -> ControlResponse:
        return self._send(ControlKind.CLEAR_FAULTS, at=at)

    def cancel(self, request_id: int = 0) -> ControlResponse:
        """Cancel the scheduled request `request_id`, or all with 0."""
        return self._send(ControlKind.CANCEL, v1=float(request_id))

    def close(self) -> None:
        """Delete the client port, then drop the service and the node, then leave the
        instance: the last one out removes its files (`_leave.leave`; never raises).
        Idempotent."""
        if self._client is not None:
            try:
                self._client.delete()
            except Exception:
                pass
            self._client = None
        self._service = None
        self._node = None
        left, self._leave_root = self._leave_root, None
        if left is not None:
            leave(*left)
