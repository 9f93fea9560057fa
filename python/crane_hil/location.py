"""Where an instance lives: its root directory and shared-memory prefix, by the same rule as the
Rust `wire::location` (docs/protocol.md section 2), and its iceoryx2 configuration."""

from __future__ import annotations

import os
import re
import time
from typing import TYPE_CHECKING, Optional

from ._wire import MAX_SOCKET_PATH, ROOT_ENV, RUNTIME_DIR_ENV, RUNTIME_SUBDIR, TMP_ROOT_PREFIX
from .errors import InvalidInstanceName, UnsafeInstance

if TYPE_CHECKING:
    import iceoryx2 as iox2

_INSTANCE_RE = re.compile(r"^[A-Za-z0-9_-]{1,40}$")


def check_instance_name(name: str) -> None:
    """Raise `InvalidInstanceName` unless `name` is 1 to 40 of `A-Z a-z 0-9 - _`."""
    if not _INSTANCE_RE.match(name):
        raise InvalidInstanceName(
            f"instance name {name!r} is invalid: use 1 to 40 characters from "
            "A-Z, a-z, 0-9, '-' and '_'"
        )


def root_dir(explicit: Optional[str] = None) -> str:
    """The root directory of this user's instances (Rust `wire::root_dir`): `explicit` (a
    --root-path flag), else $CRANE_HIL_ROOT when set and not empty, else
    $XDG_RUNTIME_DIR/crane-hil when $XDG_RUNTIME_DIR is absolute, else /tmp/crane-hil-<euid>."""
    if explicit:
        return str(explicit)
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
    """Root path of the instance's iceoryx2 static files, `root_dir(root)/<name>/`."""
    return f"{root_dir(root).rstrip('/')}/{name}/"


def instance_shm_files(name: str) -> list[str]:
    """The instance's shared-memory files (names in /dev/shm)."""
    prefix = instance_prefix(name)
    try:
        return sorted(f for f in os.listdir("/dev/shm") if f.startswith(prefix))
    except FileNotFoundError:
        return []


def check_instance_location(name: str, root: Optional[str] = None) -> bool:
    """The client's checks of the Rust `isolation::check_root` / `check_segments`: False when
    the instance directory does not exist (no plant ran here); `UnsafeInstance` when it or the
    root directory is another user's or writable by group or others, or a shared-memory file
    of the instance belongs to another user. Removes segments left empty by a crash."""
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
    for f in instance_shm_files(name):
        path = os.path.join("/dev/shm", f)
        try:
            st = os.lstat(path)
        except FileNotFoundError:
            continue
        if st.st_uid == uid and st.st_size == 0 and time.time() - st.st_mtime > 0.3:
            # Empty for 300 ms: left by a crash while it was created; iceoryx2 would wait for
            # it forever (Rust: `isolation::check_segments`).
            try:
                os.unlink(path)
            except FileNotFoundError:
                pass
            continue
        if st.st_uid != uid:
            raise UnsafeInstance(
                f"/dev/shm/{f} (shared memory of instance {name!r}) belongs to uid "
                f"{st.st_uid}, not to you (uid {uid}): remove it or use another instance name"
            )
    return True


def instance_config(name: str, root: Optional[str] = None) -> "iox2.config.Config":
    """The iceoryx2 configuration of an instance: defaults (no config-file lookup) with the
    instance's own prefix and root path, as the Rust `wire::instance_config_in`."""
    import iceoryx2 as iox2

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


def remove_instance_files(name: str, root: Optional[str] = None) -> int:
    """Remove the shared memory and static files of an instance whose processes have all
    ended (Rust `wire::remove_instance_files_in`); returns how many entries went."""
    import shutil

    check_instance_name(name)
    removed = 0
    for f in instance_shm_files(name):
        try:
            os.unlink(os.path.join("/dev/shm", f))
            removed += 1
        except FileNotFoundError:
            pass
    d = instance_root(name, root)
    if os.path.isdir(d):
        shutil.rmtree(d, ignore_errors=True)
        removed += 1
    return removed
