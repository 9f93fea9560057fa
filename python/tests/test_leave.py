"""The last one out (`crane_hil._leave`, the rules of the Rust `isolation::leave`): a Python
controller, observer or control client that leaves an instance last removes the lock file, the
node counter `*global_mgmt` and the empty instance directory; nothing goes while another node
is on the instance or while somebody else holds the instance lock; the Python lock is the
plant's lock."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Iterator

import pytest

import crane_hil as ch
from crane_hil._iox2 import create_node, iox2
from crane_hil._leave import InstanceLock, leave, lock_path
from crane_hil.location import instance_root
from crane_hil.testing import LONG_S, plant_binary

from test_plant import answer_until_final


def leftovers(name: str, root: str) -> dict[str, object]:
    """What of instance `name` is on disk: shared memory, instance directory, lock file."""
    return {
        "shm": ch.instance_shm_files(name),
        "dir": os.path.exists(instance_root(name, root)),
        "lock": os.path.exists(lock_path(name, root)),
    }


def assert_nothing_left(name: str, root: str, what: str) -> None:
    left = leftovers(name, root)
    assert left == {"shm": [], "dir": False, "lock": False}, f"{what}: left {left}"


def counter_and_dir_stay(name: str, root: str) -> bool:
    """The node counter and the instance directory are there (what a node still uses)."""
    left = leftovers(name, root)
    shm = left["shm"]
    assert isinstance(shm, list)
    return any(f.endswith(".global_mgmt") for f in shm) and bool(left["dir"])


def test_a_controller_that_leaves_after_the_plant_removes_the_instance(crane_plant):
    plant = crane_plant("--duration", "0.02")
    conn = plant.connect()
    answer_until_final(conn)
    assert plant.wait() == 0, plant.stderr
    # The plant unlinked its lock; what the controller's node uses stays.
    assert not os.path.exists(lock_path(plant.name, plant.root)), "the plant unlinked its lock"
    assert counter_and_dir_stay(plant.name, plant.root), leftovers(plant.name, plant.root)
    conn.close()
    assert_nothing_left(plant.name, plant.root, "controller left last")


def test_an_observer_keeps_the_instance_until_it_closes(crane_plant):
    plant = crane_plant("--duration", "0.02")
    with plant.connect(controller=False) as observer:
        with plant.connect() as conn:
            answer_until_final(conn)
        assert plant.wait() == 0, plant.stderr
        with pytest.raises(ch.PlantGone):
            while True:
                observer.receive(timeout=0.1)
        # Controller and plant are gone: the observer's node keeps counter and directory.
        assert counter_and_dir_stay(plant.name, plant.root), leftovers(plant.name, plant.root)
        assert not os.path.exists(lock_path(plant.name, plant.root))
    assert_nothing_left(plant.name, plant.root, "observer left last")


def test_a_control_client_that_leaves_last_removes_the_instance(crane_plant):
    plant = crane_plant()
    ctl = plant.control()
    assert plant.stop() == 0, plant.stderr
    assert counter_and_dir_stay(plant.name, plant.root), leftovers(plant.name, plant.root)
    ctl.close()
    assert_nothing_left(plant.name, plant.root, "control client left last")


def leave_a_bare_node(name: str, root: str) -> None:
    """What a client that created a bare iceoryx2 node leaves: the node counter and the
    directories."""
    os.makedirs(instance_root(name, root), mode=0o700)
    node = create_node(ch.instance_config(name, root))
    del node
    assert counter_and_dir_stay(name, root), leftovers(name, root)


@pytest.fixture
def private_root() -> Iterator[str]:
    """A short private root directory below /tmp (unix socket paths are short); removed with
    what any instance left there after the test."""
    root = tempfile.mkdtemp(prefix="chil-", dir="/tmp")  # mode 0700
    try:
        yield root
    finally:
        for name in os.listdir(root):
            if os.path.isdir(os.path.join(root, name)):
                ch.remove_instance_files(name, root)
        shutil.rmtree(root, ignore_errors=True)


def test_a_client_that_finds_no_plant_removes_an_instance_nobody_uses(private_root):
    name = f"pyleave{os.getpid():x}"
    leave_a_bare_node(name, private_root)
    with pytest.raises(ch.PlantNotRunning):
        ch.PlantConnection.connect(name, timeout=0.1, controller=False, root=private_root)
    assert_nothing_left(name, private_root, "a connect that found no plant")
    leave_a_bare_node(name, private_root)
    with pytest.raises(ch.PlantNotRunning):
        ch.PlantControl.connect(name, root=private_root)
    assert_nothing_left(name, private_root, "a control client that found no plant")


def test_nothing_is_removed_while_another_process_holds_the_lock(private_root):
    name = f"pylock{os.getpid():x}"
    leave_a_bare_node(name, private_root)
    lock = InstanceLock.try_take(lock_path(name, private_root))
    assert lock is not None
    # A second take in this process is a second open file: refused like another process.
    assert InstanceLock.try_take(lock_path(name, private_root)) is None
    with pytest.raises(ch.PlantNotRunning):
        ch.PlantConnection.connect(name, timeout=0.1, controller=False, root=private_root)
    assert counter_and_dir_stay(name, private_root), leftovers(name, private_root)
    lock.release()
    assert not os.path.exists(lock_path(name, private_root)), "the holder unlinks the lock"
    with pytest.raises(ch.PlantNotRunning):
        ch.PlantConnection.connect(name, timeout=0.1, controller=False, root=private_root)
    assert_nothing_left(name, private_root, "after the lock was released")


def test_the_python_lock_keeps_a_plant_out(private_root):
    binary = plant_binary()
    if binary is None:
        pytest.skip("crane-plant binary not found (set CRANE_PLANT)")
    name = f"pyplk{os.getpid():x}"
    serve = [binary, "serve", "--instance", name, "--root-path", private_root]
    lock = InstanceLock.try_take(lock_path(name, private_root))
    assert lock is not None
    # Realtime: a plant that wrongly serves ends by itself after 50 ms.
    refused = subprocess.run(
        [*serve, "--clock", "realtime", "--duration", "0.05"],
        capture_output=True,
        text=True,
        timeout=LONG_S,
    )
    assert refused.returncode != 0 and "already served" in refused.stderr, refused.stderr
    lock.release()
    # Released (and unlinked): a plant serves, and its run leaves nothing.
    plant = subprocess.Popen(
        [*serve, "--duration", "0.02"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    try:
        with ch.PlantConnection.connect(name, timeout=LONG_S, root=private_root) as conn:
            answer_until_final(conn)
        assert plant.wait(LONG_S) == 0
    finally:
        plant.kill()
        plant.wait()
    assert_nothing_left(name, private_root, "a run after the lock was released")


def test_the_instance_lock_has_one_holder_at_any_time(private_root):
    """4 threads take and release one lock file (each take is its own open file, so they
    exclude each other as processes do) while every holder unlinks it."""
    path = lock_path("onelock", private_root)
    guard = threading.Lock()
    holders = [0]
    worst = [0]
    taken = [0]

    def take_and_release() -> None:
        for _ in range(3000):
            lock = InstanceLock.try_take(path)
            if lock is None:
                continue
            with guard:
                holders[0] += 1
                worst[0] = max(worst[0], holders[0])
                taken[0] += 1
            time.sleep(0)  # let the others run while this one holds the lock
            with guard:
                holders[0] -= 1
            lock.release()

    threads = [threading.Thread(target=take_and_release) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert worst[0] == 1, f"{worst[0]} holders at once"
    assert taken[0] > 0
    assert not os.path.exists(path), "free and unlinked after"


def test_a_failing_cleanup_never_fails_the_close(crane_plant, monkeypatch):
    from crane_hil import _leave

    def broken(_config: object) -> None:
        raise OSError("planted failure of the cleanup")

    plant = crane_plant("--duration", "0.02")
    conn = plant.connect()
    answer_until_final(conn)
    assert plant.wait() == 0, plant.stderr
    monkeypatch.setattr(_leave, "_clean_dead_nodes", broken)
    conn.close()  # no exception: the close is done, the files stay
    assert counter_and_dir_stay(plant.name, plant.root), leftovers(plant.name, plant.root)
    assert not os.path.exists(lock_path(plant.name, plant.root)), "the lock is released"
    monkeypatch.undo()
    # The next client out removes them.
    with pytest.raises(ch.PlantNotRunning):
        ch.PlantConnection.connect(plant.name, timeout=0.1, controller=False, root=plant.root)
    assert_nothing_left(plant.name, plant.root, "the next client out")


def test_the_last_one_out_removes_a_dead_nodes_resources_first(private_root):
    name = f"pydead{os.getpid():x}"
    os.makedirs(instance_root(name, private_root), mode=0o700)
    # A process that creates a node and is SIGKILLed: its node stays listed as dead.
    killed = subprocess.run(
        [
            sys.executable,
            "-c",
            "import os, signal, sys; import crane_hil as ch; "
            "from crane_hil._iox2 import create_node; "
            "n = create_node(ch.instance_config(sys.argv[1], sys.argv[2])); "
            "os.kill(os.getpid(), signal.SIGKILL)",
            name,
            private_root,
        ],
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
        timeout=LONG_S,
    )
    assert killed.returncode == -signal.SIGKILL
    nodes = iox2.Node.list(iox2.ServiceType.Ipc, ch.instance_config(name, private_root))
    assert [type(n).__name__ for n in nodes] == ["Dead"], nodes
    # (A node created now would remove it itself: iceoryx2 cleans dead nodes on creation.) The
    # last one out leaving after it: the dead node does not keep the instance.
    leave(name, private_root)
    assert_nothing_left(name, private_root, "a dead node's leftovers")


def test_nodes_created_while_the_last_one_out_cleans_up_get_unique_ids(private_root):
    """Another process leaves the instance in a tight loop (hundreds of thousands of last-one-out
    passes; a real one runs once per exit) while this one creates and drops 1000 nodes: at most
    1 % of the creations fail (iceoryx2's InternalError when a directory goes between its check
    and its mkdir, tried again by `create_node`), no node id twice, nothing left after."""
    name = f"pyrace{os.getpid():x}"
    stop = os.path.join(private_root, "stop")
    loop = (
        "import os, sys\n"
        "from crane_hil._leave import leave\n"
        "n = 0\n"
        "while not os.path.exists(sys.argv[1]):\n"
        "    leave(sys.argv[2], sys.argv[3])\n"
        "    n += 1\n"
        "print(n)\n"
    )
    cleaner = subprocess.Popen(
        [sys.executable, "-c", loop, stop, name, private_root],
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
        stdout=subprocess.PIPE,
        text=True,
    )
    config = ch.instance_config(name, private_root)
    ids: set[int] = set()
    failed: list[str] = []
    # The node counter in each id (iceoryx2 0.10: seconds, nanoseconds, process id, counter,
    # 32 bits each from the low end) starts from 0 again whenever the cleanup removed it.
    last_counter = -1
    restarts = 0
    try:
        os.makedirs(instance_root(name, private_root), mode=0o700)
        for _ in range(1000):
            try:
                node = create_node(config)
            except iox2.NodeCreationFailure as e:
                failed.append(repr(e))
                continue
            ids.add(node.id.value)
            counter = node.id.value >> 96
            restarts += counter <= last_counter
            last_counter = counter
            del node
    finally:
        open(stop, "w").close()
        passes, _ = cleaner.communicate(timeout=LONG_S)
    assert cleaner.returncode == 0
    assert int(passes) > 0
    assert len(failed) <= 10, f"{len(failed)} of 1000 creations failed: {failed[:3]}"
    assert restarts > 0, "the cleanup never removed the node counter under the creations"
    assert len(ids) == 1000 - len(failed), "a node id twice"
    leave(name, private_root)
    assert_nothing_left(name, private_root, "after the race")
