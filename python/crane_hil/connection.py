"""`PlantConnection`: a controller's (or observer's) connection to one plant instance, as the
Rust SDK's `PlantConnection` (docs/protocol.md section 3, "Connecting, step by step")."""

from __future__ import annotations

import ctypes
import time
from typing import Any, Optional

from ._iox2 import Closing, copy_payload, create_node, error_kind, iox2
from ._leave import leave
from ._wire import (
    DEFAULT_INSTANCE,
    PROTOCOL_VERSION,
    ControllerCommand,
    PlantInfo,
    PlantState,
    ServiceName,
    WaitMode,
)
from .errors import (
    AlreadyControlled,
    ConnectError,
    NoPlantInfo,
    PlantGone,
    PlantNotRunning,
    ProtocolMismatch,
)
from .location import check_instance_location, check_instance_name, instance_config

_MISMATCH = ("IncompatibleTypes", "VersionMismatch", "InvalidTypeDefinition")


class PlantConnection(Closing):
    """A live connection to one plant instance (controller or observer).

    Create it with `PlantConnection.connect(...)` and release it with `close()` (or use it as
    a context manager): a Python process that just exits leaves its iceoryx2 node behind as a
    dead node until another process cleans up.
    """

    def __init__(self) -> None:
        self.instance = ""
        self.info: PlantInfo = PlantInfo()
        self.wait_mode = WaitMode.SPIN
        self._node: Any = None
        self._services: list[Any] = []
        self._info_sub: Any = None
        self._state_sub: Any = None
        self._state_listener: Any = None
        self._publisher: Any = None
        self._notifier: Any = None
        # Set once connected: `close()` then leaves the instance (`_leave.leave`).
        self._leave_root: Optional[tuple[str, Optional[str]]] = None

    @classmethod
    def connect(
        cls,
        instance: str = DEFAULT_INSTANCE,
        timeout: float = 5.0,
        controller: bool = True,
        root: Optional[str] = None,
    ) -> "PlantConnection":
        """Connect to `instance` under `root_dir(root)`. A plant that is not (yet) running is
        waited for up to `timeout` seconds (wall time), so plant and controller can start in
        either order. `controller=False` connects as a read-only observer. Only opens
        services, never creates them. Raises a `ConnectError`."""
        check_instance_name(instance)
        deadline = time.monotonic() + timeout
        while True:
            conn = cls()
            try:
                if not check_instance_location(instance, root):
                    raise PlantNotRunning(f"no plant is running on instance {instance!r}")
                conn._connect_once(instance, controller, deadline, timeout, root)
                conn._leave_root = (instance, root)
                return conn
            except PlantNotRunning as e:
                message = str(e)
            except BaseException:
                conn.close()
                raise
            # Outside the handler, so that the exception's traceback (whose frames may hold
            # services of this attempt, and through them its node) is released first.
            conn.close()
            if time.monotonic() >= deadline:
                # No plant came: this connect's node may have found an instance nobody uses
                # any more (a plant that ended under an observer); the last one out removes
                # its files (Rust: `PlantConnection::connect`).
                leave(instance, root)
                raise PlantNotRunning(message)
            time.sleep(0.02)

    def _open_ps(self, name: str, t: type[ctypes.Structure]) -> Any:
        try:
            s = (
                self._node.service_builder(iox2.ServiceName.new(name))
                .publish_subscribe(t)
                .open()
            )
        except iox2.PublishSubscribeOpenError as e:
            kind = error_kind(e)
            if kind == "DoesNotExist":
                raise PlantNotRunning(
                    f"no plant is running on instance {self.instance!r}"
                ) from None
            if kind in _MISMATCH:
                raise ProtocolMismatch(
                    f"instance {self.instance!r}, service {name}: {kind}: the plant speaks "
                    f"another protocol version (this module: {getattr(t, 'TYPE_NAME', t)}, "
                    f"{ctypes.sizeof(t)} bytes)"
                ) from None
            raise ConnectError(f"instance {self.instance!r}: opening {name}: {kind}") from None
        self._services.append(s)
        return s

    def _open_event(self, name: str) -> Any:
        try:
            s = self._node.service_builder(iox2.ServiceName.new(name)).event().open()
        except iox2.EventOpenError as e:
            if error_kind(e) == "DoesNotExist":
                raise PlantNotRunning(
                    f"no plant is running on instance {self.instance!r}"
                ) from None
            raise ConnectError(
                f"instance {self.instance!r}: opening event {name}: {error_kind(e)}"
            ) from None
        self._services.append(s)
        return s

    def _connect_once(
        self,
        instance: str,
        controller: bool,
        deadline: float,
        timeout: float,
        root: Optional[str],
    ) -> None:
        self.instance = instance
        self._node = create_node(instance_config(instance, root))
        info_service = self._open_ps(ServiceName.INFO, PlantInfo)
        state_service = self._open_ps(ServiceName.STATE, PlantState)
        state_event = self._open_event(ServiceName.STATE)

        # The command publisher first: a second controller is refused before it touches
        # anything else.
        if controller:
            command_service = self._open_ps(ServiceName.COMMAND, ControllerCommand)
            try:
                self._publisher = command_service.publisher_builder().create()
            except iox2.PublisherCreateError as e:
                if error_kind(e) == "ExceedsMaxSupportedPublishers":
                    raise AlreadyControlled(
                        f"instance {instance!r} is already controlled by another controller"
                    ) from None
                raise ConnectError(
                    f"instance {instance!r}: creating the command publisher: {error_kind(e)}"
                ) from None
            self._notifier = self._open_event(ServiceName.COMMAND).notifier_builder().create()

        self._info_sub = info_service.subscriber_builder().create()
        self._state_sub = state_service.subscriber_builder().create()
        self._state_listener = state_event.listener_builder().create()

        # The plant published its information once, with history 1: it arrives when the plant
        # next refreshes its connections (every few ms while it waits).
        while True:
            sample = self._info_sub.receive()
            if sample is not None:
                self.info = copy_payload(PlantInfo, sample)
                break
            if time.monotonic() >= deadline:
                raise NoPlantInfo(
                    f"instance {instance!r}: no plant information within {timeout:.3f} s"
                )
            time.sleep(200e-6)
        if self.info.protocol_version != PROTOCOL_VERSION:
            raise ProtocolMismatch(
                f"instance {instance!r}: plant protocol version {self.info.protocol_version}, "
                f"this module speaks {PROTOCOL_VERSION}"
            )
        # The plant notifies (and expects notifications) only in event mode.
        self.wait_mode = WaitMode.EVENT if self.info.wait_mode == WaitMode.EVENT else WaitMode.SPIN

    def try_receive(self) -> Optional[PlantState]:
        """The newest state received since the last call, if any (older ones are skipped)."""
        newest = None
        while True:
            sample = self._state_sub.receive()
            if sample is None:
                break
            if newest is not None:
                newest.delete()
            newest = sample
        return None if newest is None else copy_payload(PlantState, newest)

    def receive(self, timeout: float = 2.0, spin_s: float = 0.002) -> PlantState:
        """Wait for the next state for at most `timeout` s; raise `PlantGone` when none comes.

        Spin mode busy-polls for `spin_s`, then polls with 50 µs sleeps (a plant that is
        waiting for us answers within microseconds; one that is gone should not keep a core
        busy). Event mode sleeps on the state event."""
        start = time.monotonic()
        spin_until = start + spin_s
        sub = self._state_sub
        polled_after_timeout = False
        while True:
            sample = sub.receive()
            if sample is not None:
                newest = sample
                while True:  # skip to the newest (hold at most 2 samples at once)
                    more = sub.receive()
                    if more is None:
                        break
                    newest.delete()
                    newest = more
                return copy_payload(PlantState, newest)
            now = time.monotonic()
            waited = now - start
            if waited >= timeout and not polled_after_timeout:
                # Poll once more: this process may itself have been stopped past the timeout
                # while the plant kept publishing (Rust: `PlantConnection::receive`).
                polled_after_timeout = True
                continue
            if waited >= timeout:
                raise PlantGone(
                    f"plant of instance {self.instance!r} is gone: no state for {waited:.3f} s"
                )
            if self.wait_mode == WaitMode.EVENT:
                left = min(timeout - waited, 0.01)
                self._state_listener.timed_wait(iox2.Duration.from_secs_f64(left))
            elif now >= spin_until:
                time.sleep(50e-6)

    def send(self, cmd: ControllerCommand) -> None:
        """Send a command (stamping `send_monotonic_ns` if 0; notifying the plant's command
        event in event mode)."""
        if self._publisher is None:
            raise RuntimeError(f"instance {self.instance!r}: an observer cannot send commands")
        if cmd.send_monotonic_ns == 0:
            cmd.send_monotonic_ns = time.monotonic_ns()  # CLOCK_MONOTONIC, as the plant's
        self._publisher.loan_uninit().write_payload(cmd).send()
        if self.wait_mode == WaitMode.EVENT:
            self._notifier.notify()

    def close(self) -> None:
        """Delete every port, then drop the services and the node, then leave the instance:
        the last one out removes its files (`_leave.leave`; never raises). Idempotent. In the
        0.10 binding ports have `delete()`; services and nodes do not and are released when
        the last reference goes."""
        for attr in ("_publisher", "_notifier", "_state_listener", "_state_sub", "_info_sub"):
            port = getattr(self, attr)
            if port is not None:
                try:
                    port.delete()
                except Exception:
                    pass
                setattr(self, attr, None)
        self._services.clear()
        self._node = None
        left, self._leave_root = self._leave_root, None
        if left is not None:
            leave(*left)
