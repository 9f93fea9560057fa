//! The last one out of an instance removes what a clean run leaves: iceoryx2's node counter
//! (`*global_mgmt`, 16 bytes) and the empty instance directory, then the lock file.
//!
//! Put a [`Leave`] after the node in a struct that owns a node of the instance (plant ports,
//! a controller's connection): on drop, once the node is gone, it removes those files only
//! while holding the instance lock, only when iceoryx2 lists no node of any process (alive,
//! dead, inaccessible) on the instance, and only when nothing but empty directories is left
//! below the instance directory (a node being created has its files there before it is
//! listed). The plant already holds the lock; a client takes it without waiting and leaves
//! everything as it is when a plant holds it.
//!
//! Why removing the node counter is safe then: iceoryx2 0.10 maps the segment only while it
//! generates a node id (`UniqueSystemId::from_counter`: open or create, one `fetch_add`,
//! unmap; it is created without ownership and never removed by iceoryx2), and the id is the
//! process id, the counter and the creation time in seconds and nanoseconds. A node created
//! at the same moment either mapped the old segment (it keeps the mapping, takes its number and
//! goes on) or finds none and creates a new one that counts from 0 again; its id stays unique
//! because of the process id and the time. Only empty directories are removed (`rmdir`, never
//! recursively): a node or service that has any file below the instance directory keeps it,
//! and then the counter stays too. iceoryx2 creates missing directories itself (`mkdir` level
//! by level after checking each), so a node being created whose parent directory is removed
//! between that check and its `mkdir` fails with `InternalError`: [`super::create_node`] tries
//! that again, 1 ms apart (a cleanup every millisecond against 2000 node creations: 253 and
//! 317 failed at the first attempt, none after eight attempts in 6 runs), and the SDK's connect
//! retries node creation until its timeout.

use super::lock::{lock_path, InstanceLock};
use crate::wire;
use iceoryx2::config::Config;
use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How long a leaving client waits for the instance lock that another leaving process holds.
const LEAVE_LOCK_WAIT: Duration = Duration::from_millis(100);

/// Whether any node (alive, dead, inaccessible) is listed on the instance; an unreadable list
/// counts as in use.
fn any_node(config: &Config) -> bool {
    let mut any = false;
    let listed = Node::<ipc::Service>::list(config, |_| {
        any = true;
        CallbackProgression::Stop
    });
    any || listed.is_err()
}

/// Whether a node that is not dead (alive, inaccessible, undefined) is listed on the instance;
/// an unreadable list counts as in use. A dead node (a killed process) is not somebody still
/// there: [`remove_unused`] removes what it left, under the lock.
fn any_node_but_dead(config: &Config) -> bool {
    let mut any = false;
    let listed = Node::<ipc::Service>::list(config, |state| {
        if matches!(state, NodeState::Dead(_)) {
            return CallbackProgression::Continue;
        }
        any = true;
        CallbackProgression::Stop
    });
    any || listed.is_err()
}

/// Remove `dir` and the directories below it when they hold no file; true when `dir` is gone.
fn remove_empty_dirs(dir: &Path) -> bool {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                remove_empty_dirs(&e.path());
            }
        }
    }
    match std::fs::remove_dir(dir) {
        Ok(()) => true,
        Err(e) => e.kind() == std::io::ErrorKind::NotFound,
    }
}

/// Holding the instance lock, with this process's own nodes of the instance dropped: when no
/// node is left, remove the empty instance directory and then the node counter. Returns
/// whether the instance is gone (false: something still uses it, everything was left).
pub fn remove_unused(root: Option<&Path>, instance: &str, _held: &InstanceLock) -> bool {
    let Ok(config) = wire::instance_config_in(root, instance) else {
        return false;
    };
    super::clean_dead_nodes(&config);
    if any_node(&config) {
        return false;
    }
    if !remove_empty_dirs(Path::new(&wire::instance_root_in(root, instance))) {
        return false;
    }
    for s in super::segments(instance) {
        if s.file.ends_with(".global_mgmt") {
            let _ = std::fs::remove_file(Path::new("/dev/shm").join(&s.file));
        }
    }
    true
}

/// Leave the instance as the last one out: see the module documentation. `held` is the
/// instance lock when this process holds it (the plant); else it is taken here without
/// waiting, and a plant holding it means the instance is in use.
pub fn leave(root: Option<&Path>, instance: &str, held: Option<InstanceLock>) {
    let lock = match held {
        Some(lock) => lock,
        None => {
            let dir = wire::instance_root_in(root, instance);
            let Ok(config) = wire::instance_config_in(root, instance) else {
                return;
            };
            // Cheap checks first: nothing to remove, or somebody is still there (a dead node,
            // left by a killed process, is not: it would keep the instance until the next
            // plant start).
            let in_use = || any_node_but_dead(&config);
            if !Path::new(&dir).exists() || in_use() {
                return;
            }
            // Busy: a plant holds the lock (then a node is listed again at once), or another
            // process leaving at the same moment, which may have looked while our node was
            // still there: wait for it briefly, then look again under the lock.
            let path = lock_path(&wire::root_dir(root), instance);
            let deadline = Instant::now() + LEAVE_LOCK_WAIT;
            loop {
                match InstanceLock::try_take(&path) {
                    Ok(Some(lock)) => break lock,
                    Ok(None) if Instant::now() < deadline && !in_use() => {
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    // In use, or nothing to be done about a lock that cannot be taken: the
                    // files stay for the next start to look at.
                    Ok(None) | Err(_) => return,
                }
            }
        }
    };
    remove_unused(root, instance, &lock);
    // Dropping the lock unlinks the lock file.
}

/// Leaves the instance when dropped ([`leave`]); declare it after the node it follows.
#[derive(Debug)]
pub struct Leave {
    root: Option<PathBuf>,
    instance: String,
    lock: Option<InstanceLock>,
}

impl Leave {
    /// A client's: takes the lock on drop if no plant holds it.
    pub fn client(root: Option<&Path>, instance: &str) -> Self {
        Self {
            root: root.map(Path::to_path_buf),
            instance: instance.to_string(),
            lock: None,
        }
    }

    /// The plant's: holds the instance lock until dropped.
    pub fn holding(lock: InstanceLock, root: Option<&Path>, instance: &str) -> Self {
        let mut leave = Self::client(root, instance);
        leave.lock = Some(lock);
        leave
    }
}

impl Drop for Leave {
    fn drop(&mut self) {
        leave(self.root.as_deref(), &self.instance, self.lock.take());
    }
}
