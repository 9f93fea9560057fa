#!/usr/bin/env python3
"""A remote controller connection over Zenoh (eclipse-zenoh), through `crane-plant bridge`.

The plant runs on another machine; its bridge mirrors the instance on Zenoh (docs/scale-out.md,
key space in docs/protocol.md appendix B). Payloads are the shared-memory bytes of the wire
structs (`crane_hil`'s ctypes classes), so a Python controller runs remote exactly as local:

    conn = RemoteConnection("lab", "tcp/192.0.2.10:7447")
    while True:
        state = conn.receive(2.0)
        if state.is_final:
            break
        conn.send(my_command(state))

Run as a script, it holds both drives at a constant voltage (`--u-alpha`, `--enable`) until the
plant's final state or `--periods`, and prints a JSON summary:

    python3 examples/python/remote.py --instance lab --remote tcp/192.0.2.10:7447 --periods 1000
"""

from __future__ import annotations

import argparse
import ctypes
import json
import queue
import sys
import time

sys.dont_write_bytecode = True  # keep the source tree free of __pycache__

import zenoh  # noqa: E402

try:
    import crane_hil as ch  # noqa: E402  (the wire structs; iceoryx2 is not used here)
except ImportError as e:
    print(
        f"error: {e}: install the crane_hil package (pip install ./python from the "
        "repository root)",
        file=sys.stderr,
    )
    sys.exit(2)

# Codes that start the text of a refused connect (controller-sdk/src/remote/keys.rs).
ALREADY_CONTROLLED = "already-controlled"
PLANT_NOT_RUNNING = "plant-not-running"


class RemoteError(RuntimeError):
    """The bridge refused, was not found, or sent something that is not a payload."""


def _decode(cls, data: bytes):
    if len(data) != ctypes.sizeof(cls):
        raise RemoteError(f"{cls.__name__} payload of {len(data)} bytes: expected {ctypes.sizeof(cls)}")
    value = cls.from_buffer_copy(data)
    version = getattr(value, "protocol_version", ch.PROTOCOL_VERSION)
    if version != ch.PROTOCOL_VERSION:
        raise RemoteError(f"{cls.__name__} of protocol version {version}: this client speaks {ch.PROTOCOL_VERSION}")
    return value


class RemoteConnection:
    """The controller of `instance`, reached through the bridge at `endpoint`."""

    def __init__(self, instance: str, endpoint: str, connect_timeout_s: float = 5.0):
        ch.check_instance_name(instance)
        self.instance = instance
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        deadline = time.monotonic() + connect_timeout_s
        while True:
            try:
                self._session = zenoh.open(conf)
                break
            except zenoh.ZError as e:
                if time.monotonic() >= deadline:
                    raise RemoteError(f"no crane-plant bridge reachable at {endpoint}: {e}") from e
                time.sleep(0.1)
        self.id = str(self._session.zid())
        base = f"crane/{instance}"
        self._token = self._session.liveliness().declare_token(f"{base}/controller/{self.id}")
        self._states: queue.Queue = queue.Queue()
        self._states_sub = self._session.declare_subscriber(
            f"{base}/state", lambda s: self._states.put(s.payload.to_bytes())
        )
        self._released = self._session.declare_subscriber(f"{base}/released/{self.id}")
        self._commands = self._session.declare_publisher(
            f"{base}/command/{self.id}",
            congestion_control=zenoh.CongestionControl.BLOCK,
            priority=zenoh.Priority.REAL_TIME,
            express=True,
        )
        self._last = None
        self.info = self._claim(base, endpoint, deadline)

    def _claim(self, base: str, endpoint: str, deadline: float) -> "ch.PlantInfo":
        reason = f"no crane-plant bridge of instance {self.instance!r} answered through {endpoint}"
        while True:
            left = max(0.2, min(1.0, deadline - time.monotonic()))
            for reply in self._session.get(f"{base}/connect", payload=self.id, timeout=left):
                if reply.ok is not None:
                    return _decode(ch.PlantInfo, reply.ok.payload.to_bytes())
                text = reply.err.payload.to_bytes().decode("utf-8", "replace")
                code, _, message = text.partition(": ")
                if code == ALREADY_CONTROLLED:
                    raise ch.AlreadyControlled(f"instance {self.instance!r} is already controlled by another controller ({message})")
                if code != PLANT_NOT_RUNNING:
                    raise RemoteError(f"the bridge refused this controller: {text}")
                reason = f"no plant runs on instance {self.instance!r}"
            if time.monotonic() >= deadline:
                raise RemoteError(reason)
            time.sleep(0.05)

    def receive(self, timeout_s: float) -> "ch.PlantState":
        """The next state (the newest if several came); RemoteError when none within the timeout
        or the bridge released this controller."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                data = self._states.get(timeout=min(0.05, max(0.0, deadline - time.monotonic())))
                while not self._states.empty():
                    data = self._states.get_nowait()
                state = _decode(ch.PlantState, data)
                key = (state.period_index, state.publish_monotonic_ns)
                if key != self._last:  # the bridge repeats the latest state to a new claimant
                    self._last = key
                    return state
            except queue.Empty:
                pass
            notice = self._released.try_recv()
            if notice is not None:
                raise RemoteError("released by the bridge: " + notice.payload.to_bytes().decode("utf-8", "replace"))
            if time.monotonic() >= deadline:
                raise RemoteError(f"plant on instance {self.instance!r} is gone: no state for {timeout_s} s")

    def send(self, cmd: "ch.ControllerCommand") -> None:
        """Send a command answering a state."""
        if cmd.send_monotonic_ns == 0:
            cmd.send_monotonic_ns = time.monotonic_ns()
        self._commands.put(bytes(cmd))

    def close(self) -> None:
        """Leave: the bridge releases the claim when the token goes."""
        self._session.close()


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--instance", default="default")
    p.add_argument("--remote", required=True, metavar="ENDPOINT")
    p.add_argument("--u-alpha", type=float, default=0.0)
    p.add_argument("--enable", action="store_true")
    p.add_argument("--periods", type=int, default=None)
    p.add_argument("--connect-timeout-ms", type=float, default=5000.0)
    a = p.parse_args()
    try:
        conn = RemoteConnection(a.instance, a.remote, a.connect_timeout_ms / 1000.0)
    except (RemoteError, ch.ConnectError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    drive = ch.DriveCommand.enabled(a.u_alpha, 0.0) if a.enable else ch.DriveCommand.disabled()
    answered, last = 0, None
    try:
        while a.periods is None or answered < a.periods:
            state = conn.receive(2.0)
            if state.is_final:
                break
            if state.is_paused:
                continue
            conn.send(
                ch.ControllerCommand(
                    answers_period=state.period_index, slewing=drive, derricking=drive
                )
            )
            answered, last = answered + 1, state.period_index
    except RemoteError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    finally:
        conn.close()
    print(json.dumps({"periods": answered, "last_period": last}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
