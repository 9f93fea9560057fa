"""Python side of the crane-hil wire contract (protocol version 1).

Mirrors `controller-sdk/src/wire/` of the Rust workspace: the payloads as ctypes structures with
the same layout and iceoryx2 type names, the constants, the per-instance iceoryx2 configuration,
a small `PlantConnection` that behaves like the Rust SDK's `PlantConnection`:

    with PlantConnection.connect("default") as conn:
        info = conn.info
        while True:
            st = conn.receive(timeout=2.0)
            if st.plant_flags & PLANT_FINAL:
                break
            if st.plant_flags & PLANT_PAUSED:
                continue  # paused: do not answer (docs/protocol.md 8.9)
            conn.send(ControllerCommand(answers_period=st.period_index, ...))

and a `PlantControl` client of the control service (pause, resume, reset, fault injection; like
the Rust SDK's `fault_injection::PlantControl`):

    with PlantControl.connect("default") as ctl:
        ctl.pause()
        ctl.request(ControlRequest(kind=CONTROL_LOAD_MASS, at_sim_time_s=2.0, value1=3000.0))

The Rust structs are authoritative. Every structure here is plain data with naturally aligned
fields and explicit `_reserved` words (no implicit padding), so ctypes' native layout equals
Rust's `#[repr(C)]` layout; the asserts at the end of this module check the sizes.
"""

from __future__ import annotations

import ctypes
import os
import re
import time
from typing import Optional

try:
    import iceoryx2 as iox2
except ImportError as e:  # pragma: no cover - exercised by the Rust test harness
    raise ImportError(
        "the Python module 'iceoryx2' is missing: "
        "pip install -r examples/python/requirements.txt (iceoryx2==0.10.0)"
    ) from e

_f64 = ctypes.c_double
_u32 = ctypes.c_uint32
_u64 = ctypes.c_uint64

# --------------------------------------------------------------------------------------------
# Constants (controller-sdk/src/wire/*.rs)
# --------------------------------------------------------------------------------------------

#: wire::PROTOCOL_VERSION
PROTOCOL_VERSION = 2

#: wire::clock_mode
CLOCK_LOCKSTEP = 0
CLOCK_REALTIME = 1

#: wire::wait_mode
WAIT_SPIN = 0
WAIT_EVENT = 1

#: plant_to_controller::status (DriveState.status)
STATUS_OFF = 0
STATUS_RUNNING = 1
STATUS_TRIPPED = 2
STATUS_NAMES = {STATUS_OFF: "OFF", STATUS_RUNNING: "RUNNING", STATUS_TRIPPED: "TRIPPED"}

#: plant_to_controller::fault (DriveState.fault)
FAULT_NONE = 0
FAULT_OVERCURRENT = 1
FAULT_COMMAND_TIMEOUT = 2
FAULT_LIMIT_SWITCH = 3
FAULT_OVERVOLTAGE = 4
FAULT_UNDERVOLTAGE = 5
FAULT_NAMES = {
    FAULT_NONE: "NONE",
    FAULT_OVERCURRENT: "OVERCURRENT",
    FAULT_COMMAND_TIMEOUT: "COMMAND_TIMEOUT",
    FAULT_LIMIT_SWITCH: "LIMIT_SWITCH",
    FAULT_OVERVOLTAGE: "OVERVOLTAGE",
    FAULT_UNDERVOLTAGE: "UNDERVOLTAGE",
}

#: plant_to_controller::brake_state (DriveState.brake_state)
BRAKE_ENGAGED = 0
BRAKE_RELEASING = 1
BRAKE_RELEASED = 2
BRAKE_ENGAGING = 3

#: plant_to_controller::command_flags (DriveState.command_flags)
COMMAND_CLAMPED = 1 << 0
COMMAND_REJECTED = 1 << 1

#: plant_to_controller::plant_flags (PlantState.plant_flags)
PLANT_FINAL = 1 << 0  # the plant stops after this state: do not answer it
PLANT_PAUSED = 1 << 1  # simulated time stands still: do not answer this state

#: controller_to_plant::drive_flags (DriveCommand.flags)
DRIVE_ENABLE = 1 << 0
DRIVE_FAULT_RESET = 1 << 1

#: controller_to_plant::command_mode (DriveCommand.mode)
COMMAND_MODE_ALPHA_BETA_HOLD = 0
COMMAND_MODE_ROTATING_PHASOR = 1
COMMAND_MODE_DUTY_CYCLES = 2

#: plant_info::inverter_model (DriveInfo.inverter_model)
INVERTER_AVERAGE = 0
INVERTER_SWITCHING = 1

#: control::injected (DriveState.injected_faults)
INJECTED_PHASE_LOSS = 1 << 0  # inverter phase a open
INJECTED_DC_LINK_SAG = 1 << 1  # DC link below its parameter
INJECTED_ENCODER_FROZEN = 1 << 2
INJECTED_ENCODER_NOISY = 1 << 3
INJECTED_CURRENT_OFFSET = 1 << 4

#: control::crane_injected (PlantState.crane_faults)
CRANE_INJECTED_LOAD_MASS = 1 << 0  # load mass differs from its parameter
CRANE_INJECTED_WIND = 1 << 1  # wind is acting

#: control::control_kind (ControlRequest.kind)
CONTROL_PAUSE = 1
CONTROL_RESUME = 2
CONTROL_RESET = 3
CONTROL_LOAD_MASS = 10  # value1 [kg]
CONTROL_WIND = 11  # value1 torque [N·m], value2 radial, value3 tangential force [N]
CONTROL_PHASE_LOSS = 20  # drive; value1 != 0 opens phase a, 0 restores it
CONTROL_DC_LINK = 21  # drive; value1 [V]
CONTROL_ENCODER = 30  # drive; value1 0 healthy, 1 frozen, 2 noisy with sigma value2 [rad]
CONTROL_CURRENT_OFFSET = 31  # drive; value1 offset on phase a, value2 on phase b [A]
CONTROL_CLEAR_FAULTS = 40
CONTROL_CANCEL = 50

#: control::drive_id (ControlRequest.drive)
DRIVE_SLEWING = 0
DRIVE_DERRICKING = 1

#: control::control_status (ControlResponse.status)
CONTROL_ACCEPTED = 0
CONTROL_UNKNOWN_KIND = 1
CONTROL_BAD_DRIVE = 2
CONTROL_BAD_VALUE = 3
CONTROL_SCHEDULE_FULL = 4
CONTROL_BEYOND_RUN = 5
CONTROL_BUSY = 6
CONTROL_UNKNOWN_ID = 7
CONTROL_STATUS_NAMES = {
    CONTROL_ACCEPTED: "ACCEPTED",
    CONTROL_UNKNOWN_KIND: "UNKNOWN_KIND",
    CONTROL_BAD_DRIVE: "BAD_DRIVE",
    CONTROL_BAD_VALUE: "BAD_VALUE",
    CONTROL_SCHEDULE_FULL: "SCHEDULE_FULL",
    CONTROL_BEYOND_RUN: "BEYOND_RUN",
    CONTROL_BUSY: "BUSY",
    CONTROL_UNKNOWN_ID: "UNKNOWN_ID",
}

#: wire::service_name
SERVICE_STATE = "crane/state"
SERVICE_COMMAND = "crane/command"
SERVICE_INFO = "crane/info"
SERVICE_CONTROL = "crane/control"  # request-response

#: wire::qos (the plant creates the services; openers ask for no more than these)
QOS_STATE_MAX_PUBLISHERS = 1
QOS_STATE_MAX_SUBSCRIBERS = 8
QOS_STATE_HISTORY = 1
QOS_STATE_BUFFER = 4
QOS_COMMAND_MAX_PUBLISHERS = 1
QOS_COMMAND_MAX_SUBSCRIBERS = 2
QOS_COMMAND_BUFFER = 8
QOS_INFO_MAX_SUBSCRIBERS = 16
QOS_CONTROL_MAX_CLIENTS = 8
QOS_EVENT_MAX_NOTIFIERS = 4
QOS_EVENT_MAX_LISTENERS = 8

#: wire::DEFAULT_INSTANCE
DEFAULT_INSTANCE = "default"
#: wire::ROOT_ENV, location::RUNTIME_DIR_ENV, location::RUNTIME_SUBDIR,
#: location::TMP_ROOT_PREFIX, location::MAX_SOCKET_PATH
ROOT_ENV = "CRANE_HIL_ROOT"
RUNTIME_DIR_ENV = "XDG_RUNTIME_DIR"
RUNTIME_SUBDIR = "crane-hil"
TMP_ROOT_PREFIX = "/tmp/crane-hil-"
MAX_SOCKET_PATH = 107


# --------------------------------------------------------------------------------------------
# Payloads
# --------------------------------------------------------------------------------------------


class _Plain(ctypes.Structure):
    """Base of the payloads: readable repr and a dict view."""

    def to_dict(self) -> dict:
        out = {}
        for name, _ in self._fields_:
            v = getattr(self, name)
            out[name] = v.to_dict() if isinstance(v, _Plain) else v
        return out

    def __repr__(self) -> str:
        inner = ", ".join(f"{n}={getattr(self, n)!r}" for n, _ in self._fields_)
        return f"{type(self).__name__}({inner})"


class DriveState(_Plain):
    """One drive: what a drive controller measures, then the simulation truth."""

    _fields_ = [
        # measured
        ("i_a_a", _f64),
        ("i_b_a", _f64),
        ("i_c_a", _f64),
        ("i_alpha_a", _f64),
        ("i_beta_a", _f64),
        ("encoder_angle_rad", _f64),
        ("encoder_speed_rad_s", _f64),
        ("dc_link_voltage_v", _f64),
        ("current_sample_time_s", _f64),
        ("chopper_duty", _f64),
        ("status", _u32),
        ("fault", _u32),
        ("command_flags", _u32),
        ("injected_faults", _u32),  # INJECTED_* bits
        ("brake_state", _u32),
        ("command_mode", _u32),
        # simulation truth
        ("rotor_flux_alpha_wb", _f64),
        ("rotor_flux_beta_wb", _f64),
        ("torque_nm", _f64),
        ("u_alpha_v", _f64),
        ("u_beta_v", _f64),
        ("power_w", _f64),
        ("rotor_speed_rad_s", _f64),
        ("rotor_angle_rad", _f64),
        ("dc_link_true_voltage_v", _f64),
        ("rectifier_current_a", _f64),
    ]

    @staticmethod
    def type_name() -> str:
        return "crane_hil.DriveState.v2"


class CraneState(_Plain):
    """The crane: six coordinates, their rates and the derived loads (simulation truth)."""

    _fields_ = [
        ("alpha_rad", _f64),
        ("phi_rad", _f64),
        ("psi_rad", _f64),
        ("x_m", _f64),
        ("z_m", _f64),
        ("beta_rad", _f64),
        ("alpha_rate_rad_s", _f64),
        ("phi_rate_rad_s", _f64),
        ("psi_rate_rad_s", _f64),
        ("x_rate_m_s", _f64),
        ("z_rate_m_s", _f64),
        ("beta_rate_rad_s", _f64),
        ("sway_along_rad", _f64),
        ("sway_perpendicular_rad", _f64),
        ("sway_total_rad", _f64),
        ("rope_force_n", _f64),
        ("tower_torque_nm", _f64),
    ]

    @staticmethod
    def type_name() -> str:
        return "crane_hil.CraneState.v1"


class TimingCounters(_Plain):
    """Counters of the plant's command handling and timing, since the plant started."""

    _fields_ = [
        ("commands_received", _u64),
        ("commands_on_time", _u64),
        ("late_commands", _u64),
        ("stale_commands", _u64),
        ("missing_commands", _u64),
        ("rejected_commands", _u64),
        ("clamped_commands", _u64),
        ("deadline_overruns", _u64),
        ("command_timeouts", _u64),
        ("trace_rows_dropped", _u64),
        ("last_wakeup_latency_ns", _u64),
        ("max_wakeup_latency_ns", _u64),
        ("overruns_woken_late", _u64),
        ("overruns_work_too_long", _u64),
        ("overruns_waited_for_command", _u64),
        ("skipped_periods", _u64),
    ]

    @staticmethod
    def type_name() -> str:
        return "crane_hil.TimingCounters.v2"


class PlantState(_Plain):
    """The state of control period k, published at its start (service crane/state)."""

    _fields_ = [
        ("protocol_version", _u32),
        ("clock_mode", _u32),
        ("period_index", _u64),
        ("step_index", _u64),
        ("sim_time_s", _f64),
        ("publish_monotonic_ns", _u64),
        ("plant_flags", _u32),
        ("crane_faults", _u32),  # CRANE_INJECTED_* bits
        ("slewing", DriveState),
        ("derricking", DriveState),
        ("crane", CraneState),
        ("timing", TimingCounters),
    ]

    @staticmethod
    def type_name() -> str:
        return "crane_hil.PlantState.v2"


class DriveCommand(_Plain):
    """Stator voltage reference of one drive (amplitude-invariant αβ frame)."""

    _fields_ = [
        ("mode", _u32),  # COMMAND_MODE_*
        ("flags", _u32),
        ("u_alpha_v", _f64),
        ("u_beta_v", _f64),
        ("phasor_amplitude_v", _f64),
        ("phasor_angle_rad", _f64),
        ("phasor_speed_rad_s", _f64),
        ("duty_a", _f64),
        ("duty_b", _f64),
        ("duty_c", _f64),
    ]

    @staticmethod
    def type_name() -> str:
        return "crane_hil.DriveCommand.v2"

    @classmethod
    def enabled(cls, u_alpha_v: float, u_beta_v: float) -> "DriveCommand":
        """An enabled drive with voltage (u_α, u_β) [V] (mode αβ hold)."""
        return cls(mode=COMMAND_MODE_ALPHA_BETA_HOLD, flags=DRIVE_ENABLE, u_alpha_v=u_alpha_v, u_beta_v=u_beta_v)

    @classmethod
    def disabled(cls) -> "DriveCommand":
        """Inverter off, brake engaged."""
        return cls()

    @classmethod
    def fault_reset(cls) -> "DriveCommand":
        """Inverter off and acknowledge a latched fault."""
        return cls(flags=DRIVE_FAULT_RESET)


class ControllerCommand(_Plain):
    """The command of one control period for both drives (service crane/command)."""

    _fields_ = [
        ("answers_period", _u64),
        ("send_monotonic_ns", _u64),
        ("slewing", DriveCommand),
        ("derricking", DriveCommand),
    ]

    @staticmethod
    def type_name() -> str:
        return "crane_hil.ControllerCommand.v2"


class DriveInfo(_Plain):
    """One drive's parameters."""

    _fields_ = [
        ("pole_pairs", _u32),
        ("encoder_counts_per_rev", _u32),
        ("inverter_model", _u32),
        ("dc_link_shared", _u32),
        ("stator_resistance_ohm", _f64),
        ("rotor_resistance_ohm", _f64),
        ("stator_leakage_inductance_h", _f64),
        ("rotor_leakage_inductance_h", _f64),
        ("mutual_inductance_h", _f64),
        ("gear_ratio", _f64),
        ("gear_efficiency", _f64),
        ("reduced_inertia_kgm2", _f64),
        ("reduced_resistance_nm", _f64),
        ("brake_torque_nm", _f64),
        ("dc_link_voltage_v", _f64),
        ("voltage_limit_v", _f64),
        ("overcurrent_trip_a", _f64),
        ("encoder_speed_window_s", _f64),
        ("rotor_inertia_kgm2", _f64),
        ("grid_direction", _f64),
        ("carrier_frequency_hz", _f64),
        ("dead_time_s", _f64),
        ("dc_link_capacitance_f", _f64),
        ("overvoltage_trip_v", _f64),
        ("undervoltage_trip_v", _f64),
        ("chopper_on_v", _f64),
        ("chopper_off_v", _f64),
        ("chopper_resistance_ohm", _f64),
        ("brake_engage_delay_s", _f64),
        ("brake_release_delay_s", _f64),
    ]

    @staticmethod
    def type_name() -> str:
        return "crane_hil.DriveInfo.v2"


class CraneInfo(_Plain):
    """The crane's parameters."""

    _fields_ = [
        ("load_mass_kg", _f64),
        ("trolley_mass_kg", _f64),
        ("slewing_drive_inertia_kgm2", _f64),
        ("slewing_part_inertia_kgm2", _f64),
        ("derricking_drive_inertia_kgm2", _f64),
        ("slewing_stiffness_nm_per_rad", _f64),
        ("slewing_damping_nms_per_rad", _f64),
        ("rope_stiffness_n_per_m", _f64),
        ("rope_damping_ns_per_m", _f64),
        ("drum_radius_m", _f64),
        ("suspension_length_m", _f64),
        ("gravity_m_per_s2", _f64),
        ("slewing_resistance_nm", _f64),
        ("trolley_resistance_n", _f64),
        ("initial_outreach_m", _f64),
    ]

    @staticmethod
    def type_name() -> str:
        return "crane_hil.CraneInfo.v1"


class PlantInfo(_Plain):
    """Everything a controller may want to know about the plant (service crane/info)."""

    _fields_ = [
        ("protocol_version", _u32),
        ("clock_mode", _u32),
        ("steps_per_period", _u32),
        ("wait_mode", _u32),
        ("dt_s", _f64),
        ("control_period_s", _f64),
        ("command_timeout_s", _f64),
        ("plant_pid", _u64),
        ("slewing", DriveInfo),
        ("derricking", DriveInfo),
        ("crane", CraneInfo),
        ("slewing_command_delay_periods", _u32),
        ("derricking_command_delay_periods", _u32),
        ("grid_line_voltage_v", _f64),
        ("grid_frequency_hz", _f64),
    ]

    @staticmethod
    def type_name() -> str:
        return "crane_hil.PlantInfo.v2"


class ControlRequest(_Plain):
    """A control request (service crane/control, request-response): see CONTROL_*."""

    _fields_ = [
        ("kind", _u32),
        ("drive", _u32),  # DRIVE_* for the drive kinds, ignored by the others
        ("at_sim_time_s", _f64),  # < 0 or not finite: at the next control period
        ("value1", _f64),
        ("value2", _f64),
        ("value3", _f64),
    ]

    @staticmethod
    def type_name() -> str:
        return "crane_hil.ControlRequest.v1"


class ControlResponse(_Plain):
    """The plant's answer to a control request."""

    _fields_ = [
        ("status", _u32),  # CONTROL_ACCEPTED or the reason of a refusal
        ("request_id", _u32),
        ("sim_time_s", _f64),  # plant's simulated time when it answered
        ("period_index", _u64),  # plant's control period when it answered
    ]

    @staticmethod
    def type_name() -> str:
        return "crane_hil.ControlResponse.v1"


# Byte layout, computed field by field from the Rust structs (all fields naturally aligned, no
# implicit padding), as in the Rust test `payload_sizes_are_fixed_and_8_byte_aligned` and
# docs/protocol.md. iceoryx2 compares the top-level type name, size and alignment: a wrong size
# fails opening the plant's services with IncompatibleTypes (checked: a 600-byte PlantState is
# refused, the right size accepted).
_SIZES = {
    DriveState: 20 * 8 + 6 * 4,  # 184
    CraneState: 17 * 8,  # 136
    TimingCounters: 16 * 8,  # 128
    PlantState: 48 + 2 * 184 + 136 + 128,  # 680
    DriveCommand: 8 + 8 * 8,  # 72
    ControllerCommand: 16 + 2 * 72,  # 160
    DriveInfo: 16 + 26 * 8,  # 224
    CraneInfo: 15 * 8,  # 120
    PlantInfo: 48 + 2 * 224 + 120 + 8 + 16,  # 640
    ControlRequest: 8 + 4 * 8,  # 40
    ControlResponse: 8 + 2 * 8,  # 24
}
for _t, _n in _SIZES.items():
    assert ctypes.sizeof(_t) == _n, f"{_t.__name__}: {ctypes.sizeof(_t)} != {_n} bytes"
    assert ctypes.alignment(_t) == 8, f"{_t.__name__} is not 8-byte aligned"
del _t, _n


# --------------------------------------------------------------------------------------------
# Instance configuration (wire::instance_config)
# --------------------------------------------------------------------------------------------

_INSTANCE_RE = re.compile(r"^[A-Za-z0-9_-]{1,40}$")


class InvalidInstanceName(ValueError):
    pass


def check_instance_name(name: str) -> None:
    if not _INSTANCE_RE.match(name):
        raise InvalidInstanceName(
            f"instance name {name!r} is invalid: use 1 to 40 characters from "
            "A-Z, a-z, 0-9, '-' and '_'"
        )


class UnsafeInstance(RuntimeError):
    """The root path is another user's or writable by others, or a shared-memory file of the
    instance belongs to another user (Rust: `isolation::InstanceCheckError`)."""


def root_dir(explicit: Optional[str] = None) -> str:
    """The root directory of this user's instances, by the rule of the Rust `wire::root_dir`:
    `explicit` (a --root-path flag), else $CRANE_HIL_ROOT when set and not empty, else
    $XDG_RUNTIME_DIR/crane-hil when $XDG_RUNTIME_DIR is absolute, else /tmp/crane-hil-<euid>."""
    if explicit:
        return explicit
    env = os.environ.get(ROOT_ENV, "")
    if env:
        return env
    runtime = os.environ.get(RUNTIME_DIR_ENV, "")
    if runtime.startswith("/"):
        return os.path.join(runtime, RUNTIME_SUBDIR)
    return f"{TMP_ROOT_PREFIX}{os.geteuid()}"


def instance_prefix(name: str) -> str:
    """Shared-memory file prefix `crane_<euid>_<name>.`: files appear as /dev/shm/<prefix>*."""
    return f"crane_{os.geteuid()}_{name}."


def instance_root(name: str, root: Optional[str] = None) -> str:
    """Root path of the instance's iceoryx2 static files below `root_dir(root)` (with a
    trailing '/')."""
    return f"{root_dir(root).rstrip('/')}/{name}/"


def check_instance_location(name: str, root: Optional[str] = None) -> bool:
    """The checks of the Rust `isolation::check_root` and `check_segments` for a client:
    False when the instance directory does not exist (no plant ran here); raise
    `UnsafeInstance` when it or the root directory is another user's or writable by group or
    others, or a shared-memory file of the instance belongs to another user."""
    uid = os.geteuid()
    for path in (root_dir(root), instance_root(name, root)):
        try:
            link, st = os.lstat(path), os.stat(path)
        except FileNotFoundError:
            return False
        for s in (link, st):
            if s.st_uid != uid:
                raise UnsafeInstance(
                    f"{path!r} (root path of instance {name!r}) belongs to uid {s.st_uid}, "
                    f"not to you (uid {uid}): remove it, or choose another root path with "
                    f"--root-path or {ROOT_ENV}"
                )
        if st.st_mode & 0o022:
            raise UnsafeInstance(
                f"{path!r} (root path of instance {name!r}) is writable by group or others "
                f"(mode {st.st_mode & 0o7777:o}): run `chmod 700 {path}`"
            )
    prefix = instance_prefix(name)
    for f in os.listdir("/dev/shm"):
        if f.startswith(prefix):
            path = os.path.join("/dev/shm", f)
            try:
                st = os.lstat(path)
            except FileNotFoundError:
                continue
            owner = st.st_uid
            if owner == uid and st.st_size == 0 and time.time() - st.st_mtime > 0.3:
                # Empty for 300 ms: left by a crash while it was created; iceoryx2 would wait
                # for it forever (Rust: `isolation::check_segments`).
                try:
                    os.unlink(path)
                except FileNotFoundError:
                    pass
                continue
            if owner != uid:
                raise UnsafeInstance(
                    f"/dev/shm/{f} (shared memory of instance {name!r}) belongs to uid {owner}, "
                    f"not to you (uid {uid}): remove it or use another instance name"
                )
    return True


def instance_config(name: str, root: Optional[str] = None) -> "iox2.config.Config":
    """The iceoryx2 configuration of an instance: defaults (no config-file lookup) with the
    instance's own prefix and root path, exactly as the Rust `wire::instance_config_in`."""
    check_instance_name(name)
    base = root_dir(root)
    if not base.startswith("/"):
        raise InvalidInstanceName(f"root path {base!r} is unusable: it is not absolute")
    need = len(instance_root(name, root)) + len(instance_prefix(name)) + 30 + len(".event")
    if need > MAX_SOCKET_PATH:
        raise InvalidInstanceName(
            f"root path {base!r} and instance name {name!r} are too long together: the "
            f"instance's event socket would need a path of about {need} bytes, unix sockets "
            f"allow {MAX_SOCKET_PATH}; use a shorter instance name or root path"
        )
    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(instance_prefix(name))
    config.global_cfg.root_path = iox2.Path.new(instance_root(name, root))
    return config


# --------------------------------------------------------------------------------------------
# Connection
# --------------------------------------------------------------------------------------------


class ConnectError(RuntimeError):
    pass


class PlantNotRunning(ConnectError):
    pass


class AlreadyControlled(ConnectError):
    pass


class ProtocolMismatch(ConnectError):
    pass


class NoPlantInfo(ConnectError):
    pass


class PlantGone(TimeoutError):
    """No state came within the receive timeout."""


def _error_kind(e: Exception) -> str:
    """The variant name of an iceoryx2 error (e.g. 'DoesNotExist')."""
    return str(e.args[0]) if e.args else type(e).__name__


def _copy(t, sample):
    """Copy a sample's payload out of shared memory into a fresh ctypes object, then release
    the sample."""
    v = t()
    ctypes.memmove(ctypes.addressof(v), sample.payload_ptr, ctypes.sizeof(t))
    sample.delete()
    return v


class _Closing:
    """Context-manager and finaliser behaviour of the classes that own iceoryx2 ports."""

    def close(self) -> None:  # overridden
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass


class PlantConnection(_Closing):
    """A live connection to one plant instance (controller or observer).

    Create it with `PlantConnection.connect(...)` and release it with `close()` (or use it as
    a context manager): a Python process that just exits leaves its iceoryx2 node behind as a
    dead node until someone cleans up.
    """

    def __init__(self) -> None:
        self.instance = ""
        self.info: PlantInfo | None = None
        self.wait_mode = WAIT_SPIN
        self._node = None
        self._services: list = []
        self._info_sub = None
        self._state_sub = None
        self._state_listener = None
        self._publisher = None
        self._notifier = None

    # -- connect ---------------------------------------------------------------------------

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
        services, never creates them."""
        deadline = time.monotonic() + timeout
        while True:
            conn = cls()
            try:
                if not check_instance_location(instance, root):
                    raise PlantNotRunning(f"no plant is running on instance {instance!r}")
                conn._connect_once(instance, controller, deadline, timeout, root)
                return conn
            except PlantNotRunning:
                conn.close()
                if time.monotonic() >= deadline:
                    raise
                time.sleep(0.02)
            except BaseException:
                conn.close()
                raise

    def _connect_once(
        self, instance: str, controller: bool, deadline: float, timeout: float, root=None
    ):
        config = instance_config(instance, root)
        self.instance = instance
        self._node = (
            iox2.NodeBuilder.new()
            .config(config)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )

        def not_running():
            return PlantNotRunning(f"no plant is running on instance {instance!r}")

        def open_ps(name, t):
            try:
                s = self._node.service_builder(iox2.ServiceName.new(name)).publish_subscribe(t).open()
            except iox2.PublishSubscribeOpenError as e:
                kind = _error_kind(e)
                if kind == "DoesNotExist":
                    raise not_running() from None
                if kind in ("IncompatibleTypes", "VersionMismatch", "InvalidTypeDefinition"):
                    raise ProtocolMismatch(
                        f"instance {instance!r}, service {name}: {kind}: the plant speaks "
                        f"another protocol version (this module: {t.type_name()}, "
                        f"{ctypes.sizeof(t)} bytes)"
                    ) from None
                raise ConnectError(f"instance {instance!r}: opening {name}: {kind}") from None
            self._services.append(s)
            return s

        def open_event(name):
            try:
                s = self._node.service_builder(iox2.ServiceName.new(name)).event().open()
            except iox2.EventOpenError as e:
                if _error_kind(e) == "DoesNotExist":
                    raise not_running() from None
                raise ConnectError(
                    f"instance {instance!r}: opening event {name}: {_error_kind(e)}"
                ) from None
            self._services.append(s)
            return s

        info_service = open_ps(SERVICE_INFO, PlantInfo)
        state_service = open_ps(SERVICE_STATE, PlantState)
        state_event = open_event(SERVICE_STATE)

        # The command publisher first: a second controller is refused before it touches
        # anything else.
        if controller:
            command_service = open_ps(SERVICE_COMMAND, ControllerCommand)
            try:
                self._publisher = command_service.publisher_builder().create()
            except iox2.PublisherCreateError as e:
                if _error_kind(e) == "ExceedsMaxSupportedPublishers":
                    raise AlreadyControlled(
                        f"instance {instance!r} is already controlled by another controller"
                    ) from None
                raise ConnectError(
                    f"instance {instance!r}: creating the command publisher: {_error_kind(e)}"
                ) from None
            self._notifier = open_event(SERVICE_COMMAND).notifier_builder().create()

        self._info_sub = info_service.subscriber_builder().create()
        self._state_sub = state_service.subscriber_builder().create()
        self._state_listener = state_event.listener_builder().create()

        # The plant published its information once, with history 1: it arrives when the plant
        # next refreshes its connections (every few ms while it waits).
        while True:
            sample = self._info_sub.receive()
            if sample is not None:
                self.info = _copy(PlantInfo, sample)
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
        # The wait mode is the instance's: the plant notifies (and expects notifications)
        # only in event mode.
        self.wait_mode = WAIT_EVENT if self.info.wait_mode == WAIT_EVENT else WAIT_SPIN

    # -- receive ---------------------------------------------------------------------------

    def try_receive(self) -> PlantState | None:
        """The newest state received since the last call, if any (older ones are skipped)."""
        newest = None
        while True:
            sample = self._state_sub.receive()
            if sample is None:
                break
            if newest is not None:
                newest.delete()
            newest = sample
        return None if newest is None else _copy(PlantState, newest)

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
                while True:  # skip to the newest
                    more = sub.receive()
                    if more is None:
                        break
                    newest.delete()
                    newest = more
                return _copy(PlantState, newest)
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
            if self.wait_mode == WAIT_EVENT:
                left = min(timeout - waited, 0.01)
                self._state_listener.timed_wait(iox2.Duration.from_secs_f64(left))
            elif now >= spin_until:
                time.sleep(50e-6)

    # -- send ------------------------------------------------------------------------------

    def send(self, cmd: ControllerCommand) -> None:
        """Send a command (and notify the plant's command event in event mode)."""
        if self._publisher is None:
            raise RuntimeError(f"instance {self.instance!r}: an observer cannot send commands")
        if cmd.send_monotonic_ns == 0:
            cmd.send_monotonic_ns = time.monotonic_ns()  # CLOCK_MONOTONIC, as the plant's
        self._publisher.loan_uninit().write_payload(cmd).send()
        if self.wait_mode == WAIT_EVENT:
            self._notifier.notify()

    # -- cleanup ---------------------------------------------------------------------------

    def close(self) -> None:
        """Release every port, then the services, then the node (idempotent)."""
        for attr in ("_publisher", "_notifier", "_state_listener", "_state_sub", "_info_sub"):
            port = getattr(self, attr)
            if port is not None:
                try:
                    port.delete()
                except Exception:
                    pass
                setattr(self, attr, None)
        self._services.clear()
        # iceoryx2's Python Node has no delete(): dropping the last reference releases it.
        self._node = None



# --------------------------------------------------------------------------------------------
# Control service (fault_injection::PlantControl)
# --------------------------------------------------------------------------------------------


class ControlRefused(RuntimeError):
    """The plant refused a control request; `status` is its CONTROL_* code."""

    def __init__(self, message: str, status: int) -> None:
        super().__init__(message)
        self.status = status


class ControlNoAnswer(TimeoutError):
    """The plant did not answer a control request in time."""


class PlantControl(_Closing):
    """A client of one plant's control service: pause, resume, reset, fault injection (now, or
    at a simulated time). Release it with `close()` or use it as a context manager."""

    def __init__(self) -> None:
        self.instance = ""
        self._node = None
        self._service = None
        self._client = None

    @classmethod
    def connect(cls, instance: str = DEFAULT_INSTANCE, root: Optional[str] = None) -> "PlantControl":
        """Connect to the control service of `instance` under `root_dir(root)` (raises
        `PlantNotRunning`; only opens, never creates)."""
        if not check_instance_location(instance, root):
            raise PlantNotRunning(f"no plant is running on instance {instance!r}")
        c = cls()
        try:
            c.instance = instance
            c._node = (
                iox2.NodeBuilder.new()
                .config(instance_config(instance, root))
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
            try:
                c._service = (
                    c._node.service_builder(iox2.ServiceName.new(SERVICE_CONTROL))
                    .request_response(ControlRequest, ControlResponse)
                    .open()
                )
            except iox2.RequestResponseOpenError as e:
                kind = _error_kind(e)
                if kind == "DoesNotExist":
                    raise PlantNotRunning(
                        f"no plant is running on instance {instance!r}"
                    ) from None
                if kind in ("IncompatibleTypes", "VersionMismatch", "InvalidTypeDefinition"):
                    raise ProtocolMismatch(
                        f"instance {instance!r}, service {SERVICE_CONTROL}: {kind}"
                    ) from None
                raise ConnectError(
                    f"instance {instance!r}: opening {SERVICE_CONTROL}: {kind}"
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
                    resp = _copy(ControlResponse, response)
                    break
                if time.monotonic() >= deadline:
                    raise ControlNoAnswer(
                        f"plant on instance {self.instance!r} did not answer within {timeout} s"
                    )
                time.sleep(100e-6)
        finally:
            pending.delete()
        if resp.status != CONTROL_ACCEPTED:
            name = CONTROL_STATUS_NAMES.get(resp.status, "unknown status")
            raise ControlRefused(
                f"plant on instance {self.instance!r} refused the request "
                f"(status {resp.status}: {name})",
                resp.status,
            )
        return resp

    def _send(self, kind: int, drive: int = 0, at: float | None = None, v1=0.0, v2=0.0, v3=0.0):
        at_s = -1.0 if at is None else at
        return self.request(ControlRequest(kind, drive, at_s, v1, v2, v3))

    def pause(self, at: float | None = None) -> ControlResponse:
        return self._send(CONTROL_PAUSE, at=at)

    def resume(self) -> ControlResponse:
        # A RESUME with a future time never becomes due on a paused plant.
        return self._send(CONTROL_RESUME)

    def reset(self, at: float | None = None) -> ControlResponse:
        return self._send(CONTROL_RESET, at=at)

    def load_mass(self, kg: float, at: float | None = None) -> ControlResponse:
        return self._send(CONTROL_LOAD_MASS, at=at, v1=kg)

    def wind(
        self, torque_nm: float, radial_n: float, tangential_n: float, at: float | None = None
    ) -> ControlResponse:
        return self._send(CONTROL_WIND, at=at, v1=torque_nm, v2=radial_n, v3=tangential_n)

    def phase_loss(self, drive: int, open_: bool = True, at: float | None = None):
        return self._send(CONTROL_PHASE_LOSS, drive, at, 1.0 if open_ else 0.0)

    def dc_link(self, drive: int, volts: float, at: float | None = None) -> ControlResponse:
        return self._send(CONTROL_DC_LINK, drive, at, volts)

    def encoder(self, drive: int, mode: int, sigma_rad: float = 0.0, at: float | None = None):
        return self._send(CONTROL_ENCODER, drive, at, float(mode), sigma_rad)

    def current_offset(self, drive: int, a: float, b: float = 0.0, at: float | None = None):
        return self._send(CONTROL_CURRENT_OFFSET, drive, at, a, b)

    def clear_faults(self, at: float | None = None) -> ControlResponse:
        return self._send(CONTROL_CLEAR_FAULTS, at=at)

    def close(self) -> None:
        """Release the client, the service and the node (idempotent)."""
        if self._client is not None:
            try:
                self._client.delete()
            except Exception:
                pass
            self._client = None
        self._service = None
        self._node = None

