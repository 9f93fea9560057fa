"""crane_hil: Python client of the crane-hil plant server (wire protocol, iceoryx2 0.10).

    import crane_hil as ch

    with ch.PlantConnection.connect("py", timeout=5.0) as conn:
        info = conn.info                               # PlantInfo, read at connect
        while True:
            st = conn.receive(timeout=2.0)             # newest PlantState
            if st.is_final:
                break                                  # the plant has stopped
            if st.is_paused:
                continue                               # paused: do not answer
            cmd = ch.ControllerCommand(answers_period=st.period_index)
            cmd.derricking = ch.DriveCommand.enabled(100.0, 0.0)
            conn.send(cmd)

The payload structures and constants (`_wire`) are generated from the Rust wire structs
(`crane-plant wire-schema --json`, `python/tools/gen_wire.py`); `crane_hil.testing` is a
pytest plugin with a fixture that starts a plant instance for a test.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ._wire import *  # noqa: F401,F403  (payloads, enums, constants: generated)
from .errors import (  # noqa: F401
    AlreadyControlled,
    ConnectError,
    ControlError,
    ControlNoAnswer,
    ControlRefused,
    InvalidInstanceName,
    NoPlantInfo,
    PlantGone,
    PlantNotRunning,
    ProtocolMismatch,
    UnsafeInstance,
)
from .location import (  # noqa: F401
    check_instance_location,
    check_instance_name,
    instance_config,
    instance_prefix,
    instance_root,
    instance_shm_files,
    remove_instance_files,
    root_dir,
)

if TYPE_CHECKING:
    from .connection import PlantConnection
    from .control import PlantControl


def __getattr__(name: str):  # the iceoryx2-dependent parts load on first use
    if name == "PlantConnection":
        from .connection import PlantConnection

        return PlantConnection
    if name == "PlantControl":
        from .control import PlantControl

        return PlantControl
    raise AttributeError(f"module 'crane_hil' has no attribute {name!r}")
