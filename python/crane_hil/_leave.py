"""The last one out of an instance removes what a clean run leaves: iceoryx2's node counter
(`*global_mgmt`, 16 bytes), the empty instance directory, then the lock file. The Python side of
the Rust SDK's `controller-sdk/src/isolation/leave.rs` (the rules, and why they are safe, are
documented there) and `isolation/lock.rs` (the instance lock), with the same rules:

- a client calls `leave` after its ports and node are released; it takes the instance lock
  `<root>/<instance>.lock` (an exclusive `flock`, the plant's lock) without blocking, waiting at
  most `LEAVE_LOCK_WAIT` while another leaving process holds it; a plant holding it means the
  instance is in use and everything stays;
- holding it, after removing dead nodes' resources, and only when iceoryx2 lists no node at all
  on the instance (alive, dead, inaccessible; a failed listing counts as in use), it removes the
  instance directory and the directories below it with `rmdir` (only empty ones, never
  recursively), and only when the instance directory is gone the node counter;
- the lock file is unlinked by its holder while still locked, so taking it checks after `flock`
  that the path still names the locked inode (device and inode number), else starts over.

Nothing here raises from `leave`: a failed cleanup leaves files for the next plant start.
"""

from __future__ import annotations

import fcntl
import os
import time
from typing import Any, Optional

from .location import instance_config, instance_root, instance_shm_files, root_dir

#: How long a leaving client waits for the instance lock that another leaving process holds [s]
#: (Rust `LEAVE_LOCK_WAIT`).
LEAVE_LOCK_WAIT = 0.1

#: How often `InstanceLock.try_take` starts over because the path was unlinked (and maybe
#: created again) between its open and its lock (Rust `LOCK_ATTEMPTS`).
LOCK_ATTEMPTS = 32


def lock_path(instance: str, root: Optional[str] = None) -> str:
    """The instance's lock file `root_dir(root)/<instance>.lock` (Rust `lock::lock_path`)."""
    return os.path.join(root_dir(root), f"{instance}.lock")


def _names(fd: int, path: str) -> bool:
    """Whether `path` names the open file `fd` (same device and inode); a missing path does
    not. Other errors raise `OSError`."""
    held = os.fstat(fd)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return False
    return st.st_dev == held.st_dev and st.st_ino == held.st_ino


class InstanceLock:
    """The held instance lock; `release()` unlinks the lock file while still holding it, then
    releases it (Rust `lock::InstanceLock`)."""

    def __init__(self, fd: int, path: str) -> None:
        self._fd: Optional[int] = fd
        self.path = path

    @classmethod
    def try_take(cls, path: str) -> Optional["InstanceLock"]:
        """Take the lock at `path` without waiting: None when another process holds it (or the
        path was replaced under every one of `LOCK_ATTEMPTS` tries). Raises `OSError` when the
        file cannot be opened, locked or inspected."""
        for _ in range(LOCK_ATTEMPTS):
            # The Rust side: OpenOptions create + write, mode 0666 before the umask.
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_CLOEXEC, 0o666)
            try:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    os.close(fd)
                    return None
                if _names(fd, path):
                    return cls(fd, path)
            except BaseException:
                os.close(fd)
                raise
            # The previous holder unlinked the path after our open: this lock guards nothing.
            os.close(fd)
        return None

    def release(self) -> None:
        """Unlink the lock file if the path still names our inode, then close it (which
        releases the flock). Idempotent; never raises."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            if _names(fd, self.path):
                os.unlink(self.path)
        except OSError:
            pass
        finally:
            os.close(fd)

    def __enter__(self) -> "InstanceLock":
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def __del__(self) -> None:
        self.release()


def _any_node(config: Any) -> bool:
    """Whether iceoryx2 lists any node (alive, dead, inaccessible) on the instance; a listing
    that fails counts as in use."""
    import iceoryx2 as iox2

    try:
        return len(iox2.Node.list(iox2.ServiceType.Ipc, config)) > 0
    except Exception:
        return True


def _any_node_but_dead(config: Any) -> bool:
    """Whether a node that is not dead is listed on the instance; a listing that fails counts
    as in use. A dead node (a killed process) is not somebody still there: `remove_unused`
    removes what it left, under the lock (Rust `any_node_but_dead`)."""
    import iceoryx2 as iox2

    try:
        nodes = iox2.Node.list(iox2.ServiceType.Ipc, config)
    except Exception:
        return True
    return any(not isinstance(n, iox2.NodeState.Dead) for n in nodes)


def _clean_dead_nodes(config: Any) -> None:
    """Remove the stale resources of dead nodes (Rust `clean_dead_nodes`)."""
    import iceoryx2 as iox2

    try:
        nodes = iox2.Node.list(iox2.ServiceType.Ipc, config)
    except Exception:
        return
    for state in nodes:
        if isinstance(state, iox2.NodeState.Dead):
            try:
                state._0.try_remove_stale_resources()
            except Exception:
                pass


def _remove_empty_dirs(path: str) -> bool:
    """Remove `path` and the directories below it when they hold no file (`rmdir`, never a
    file); True when `path` is gone."""
    try:
        with os.scandir(path) as entries:
            subdirs = [e.path for e in entries if e.is_dir(follow_symlinks=False)]
    except OSError:
        subdirs = []
    for d in subdirs:
        _remove_empty_dirs(d)
    try:
        os.rmdir(path)
    except FileNotFoundError:
        return True
    except OSError:
        return False
    return True


def remove_unused(instance: str, root: Optional[str], held: InstanceLock) -> bool:
    """Holding the instance lock `held`, with this process's own nodes of the instance released:
    when no node is left, remove the empty instance directory and then the node counter.
    Returns whether the instance is gone (False: something still uses it, everything stayed)."""
    del held  # proof of holding only
    try:
        config = instance_config(instance, root)
    except Exception:
        return False
    _clean_dead_nodes(config)
    if _any_node(config):
        return False
    if not _remove_empty_dirs(instance_root(instance, root)):
        return False
    for f in instance_shm_files(instance):
        if f.endswith(".global_mgmt"):
            try:
                os.unlink(os.path.join("/dev/shm", f))
            except OSError:
                pass
    return True


def leave(instance: str, root: Optional[str] = None) -> None:
    """Leave the instance as a client that may be the last one out (after its ports and node
    are released): see the module documentation. Never raises."""
    try:
        config = instance_config(instance, root)
        # Cheap checks first: nothing to remove, or somebody is still there (a dead node, left
        # by a killed process, is not: it would keep the instance until the next plant start).
        if not os.path.exists(instance_root(instance, root)) or _any_node_but_dead(config):
            return
        # Busy: a plant holds the lock (then a node is listed again at once), or another
        # process leaving at the same moment, which may have looked while our node was still
        # there: wait for it briefly, then look again under the lock.
        path = lock_path(instance, root)
        deadline = time.monotonic() + LEAVE_LOCK_WAIT
        while True:
            lock = InstanceLock.try_take(path)
            if lock is not None:
                break
            if time.monotonic() >= deadline or _any_node_but_dead(config):
                return
            time.sleep(0.002)
        try:
            remove_unused(instance, root, lock)
        finally:
            lock.release()
    except Exception:
        # A cleanup that cannot be done leaves the files for the next plant start.
        pass
