"""pytest plugin: the fixture `crane_plant` starts `crane-plant serve` instances for a test and
cleans them up afterwards (children ended and reaped, shared memory and files removed).

    def test_lockstep(crane_plant):
        plant = crane_plant("--duration", "0.01")          # serve arguments
        with plant.connect() as conn:                      # a PlantConnection
            ...
        assert plant.wait() == 0

Each instance gets a unique short name (`py<pid>x<n>`, at most 20 characters: unix socket
paths are short) and its own private root directory below /tmp, so tests never meet each
other or a plant of the user's. The binary is `$CRANE_PLANT`, else `crane-plant` on PATH, else
`target/release/crane-plant` of the source tree this package lives in; without one the test is
skipped with a message. Installed with the package (entry point `pytest11`); in a source
tree without installing, add `pytest_plugins = ["crane_hil.testing"]` to a conftest.py.
"""

from __future__ import annotations

import itertools
import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Iterator, Optional

import pytest

from .errors import PlantNotRunning
from .location import remove_instance_files

if TYPE_CHECKING:
    from .connection import PlantConnection
    from .control import PlantControl

#: Generous wall-time bound for waits on a loaded machine [s].
LONG_S = 300.0

_counter = itertools.count()


def plant_binary() -> Optional[str]:
    """The crane-plant binary to run, or None."""
    env = os.environ.get("CRANE_PLANT")
    if env:
        return env
    found = shutil.which("crane-plant")
    if found:
        return found
    tree = Path(__file__).resolve().parents[2] / "target" / "release" / "crane-plant"
    return str(tree) if tree.is_file() else None


def unique_instance_name() -> str:
    """`py<pid hex>x<n>`: unique per process and call, at most 20 characters."""
    return f"py{os.getpid():x}x{next(_counter)}"[:20]


class PlantInstance:
    """One running `crane-plant serve` child on its own instance and root directory."""

    def __init__(self, binary: str, args: tuple[str, ...], name: Optional[str] = None) -> None:
        self.name = name or unique_instance_name()
        self.root = tempfile.mkdtemp(prefix="chil-", dir="/tmp")  # mode 0700
        self.args = [binary, "serve", "--instance", self.name, "--root-path", self.root, *args]
        self._out = open(os.path.join(self.root, "plant.stdout"), "w+b")
        self._err = open(os.path.join(self.root, "plant.stderr"), "w+b")
        self.process = subprocess.Popen(
            self.args, stdin=subprocess.DEVNULL, stdout=self._out, stderr=self._err
        )
        self.returncode: Optional[int] = None

    def _log(self, f) -> str:
        f.flush()
        f.seek(0)
        return f.read().decode(errors="replace")

    @property
    def stdout(self) -> str:
        """What the plant printed on stdout so far."""
        return self._log(self._out)

    @property
    def stderr(self) -> str:
        """What the plant printed on stderr so far."""
        return self._log(self._err)

    def _check_alive(self) -> None:
        if self.process.poll() is not None:
            raise RuntimeError(
                f"plant of instance {self.name!r} exited with {self.process.returncode}: "
                f"{self.stderr.strip()}"
            )

    def connect(self, controller: bool = True, timeout: float = LONG_S) -> "PlantConnection":
        """A `PlantConnection` to this plant (waits for it to come up; fails at once, with
        its stderr, when the plant has exited)."""
        from .connection import PlantConnection

        deadline = time.monotonic() + timeout
        while True:
            self._check_alive()
            try:
                return PlantConnection.connect(
                    self.name, timeout=1.0, controller=controller, root=self.root
                )
            except PlantNotRunning:
                if time.monotonic() >= deadline:
                    raise

    def control(self, timeout: float = LONG_S) -> "PlantControl":
        """A `PlantControl` client of this plant (waits for it to come up)."""
        from .control import PlantControl

        deadline = time.monotonic() + timeout
        while True:
            self._check_alive()
            try:
                return PlantControl.connect(self.name, root=self.root)
            except PlantNotRunning:
                if time.monotonic() >= deadline:
                    raise
                time.sleep(0.02)

    def wait(self, timeout: float = LONG_S) -> int:
        """Wait for the plant to exit; its exit status."""
        self.returncode = self.process.wait(timeout)
        return self.returncode

    def stop(self, timeout: float = LONG_S) -> int:
        """SIGTERM (the plant publishes its FINAL state and exits), SIGKILL if it hangs."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.returncode = self.process.returncode
        return self.returncode

    def cleanup(self) -> None:
        """End the plant, then remove the instance's shared memory and the root directory."""
        try:
            self.stop()
        finally:
            remove_instance_files(self.name, self.root)
            self._out.close()
            self._err.close()
            shutil.rmtree(self.root, ignore_errors=True)


@pytest.fixture
def crane_plant() -> Iterator[Callable[..., PlantInstance]]:
    """A factory: `crane_plant(*serve_args, name=None)` starts a plant and returns its
    `PlantInstance`; every plant started is ended and cleaned up after the test."""
    binary = plant_binary()
    if binary is None:
        pytest.skip(
            "crane-plant binary not found: set CRANE_PLANT, put crane-plant on PATH or "
            "build it (cargo build --release -p crane-plant)"
        )
    started: list[PlantInstance] = []

    def start(*args: str, name: Optional[str] = None) -> PlantInstance:
        p = PlantInstance(binary, tuple(args), name)
        started.append(p)
        return p

    try:
        yield start
    finally:
        for p in started:
            p.cleanup()
