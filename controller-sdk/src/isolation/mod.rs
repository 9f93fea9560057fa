//! Guards of an instance against other users, corrupt leftovers and hangs, shared by the plant
//! and every client: the root directory must be this user's own and private, the instance's
//! shared-memory files must be this user's, empty segments left by a crash are removed, and
//! opening is first tried on a helper thread with a deadline ([`fn@probe`]). The instance lock
//! ([`InstanceLock`]) keeps a second plant out, and the last one out of a cleanly ended
//! instance removes its files ([`fn@leave`]).

mod leave;
mod lock;
mod probe;
pub mod qos;

pub use crate::connection::clean_dead_nodes;
pub use leave::{leave, remove_unused, Leave};
pub use lock::{lock_path, InstanceLock, LockError, LOCK_ATTEMPTS};
pub use probe::probe;

use crate::clock::effective_uid;
use crate::wire::{self, LocationError};
use iceoryx2::config::Config;
use iceoryx2::node::{NodeCreationFailure, NodeView};
use iceoryx2::prelude::*;
use std::os::unix::fs::{DirBuilderExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// A segment that stayed empty this long was left by a crash during its creation (iceoryx2
/// sizes a new segment right after creating it).
pub const EMPTY_SEGMENT_GRACE: Duration = Duration::from_millis(300);

/// Why an instance is not safe to use.
#[derive(Debug, thiserror::Error)]
pub enum InstanceCheckError {
    /// The instance name or root path is invalid.
    #[error(transparent)]
    Location(#[from] LocationError),
    /// The root path (or the instance's directory below it) belongs to another user.
    #[error(
        "{path:?} (root path of instance {instance:?}) belongs to uid {owner}, not to you (uid \
         {uid}): another user may have created it to take the instance over; remove it, or choose \
         another root path with --root-path or {}",
        wire::ROOT_ENV
    )]
    RootNotOwned {
        /// Instance name.
        instance: String,
        /// The directory.
        path: PathBuf,
        /// Its owner.
        owner: u32,
        /// This process's effective uid.
        uid: u32,
    },
    /// The root path is writable by group or others.
    #[error(
        "{path:?} (root path of instance {instance:?}) is writable by group or others (mode \
         {mode:o}): run `chmod 700 {path:?}`, or choose another root path with --root-path or {}",
        wire::ROOT_ENV
    )]
    RootWritable {
        /// Instance name.
        instance: String,
        /// The directory.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
    /// The root path exists but is no directory.
    #[error("{path:?} (root path of instance {instance:?}) is not a directory: remove it or choose another root path")]
    RootNotADirectory {
        /// Instance name.
        instance: String,
        /// The path.
        path: PathBuf,
    },
    /// The root path could not be created or inspected.
    #[error("cannot {what} {path:?} (root path of instance {instance:?})")]
    RootIo {
        /// Instance name.
        instance: String,
        /// The path.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A shared-memory file with this user's prefix of the instance belongs to someone else.
    #[error(
        "/dev/shm/{file} (shared memory of instance {instance:?}) belongs to uid {owner}, not to \
         you (uid {uid}): another user planted it; remove it (as root or as that user) or use \
         another instance name"
    )]
    ForeignSegment {
        /// Instance name.
        instance: String,
        /// File name in `/dev/shm`.
        file: String,
        /// Its owner.
        owner: u32,
        /// This process's effective uid.
        uid: u32,
    },
    /// No helper thread could be started for the bounded open.
    #[error("cannot start the helper thread that opens instance {instance:?}")]
    ProbeThread {
        /// Instance name.
        instance: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Opening the instance did not finish in time.
    #[error(
        "opening instance {instance:?} did not finish within {waited:?}: its shared memory is \
         corrupt or held by a hung process (files: {files}); stop the instance's processes, remove \
         these files, or use another instance name"
    )]
    Hung {
        /// Instance name.
        instance: String,
        /// How long we waited.
        waited: Duration,
        /// The instance's shared-memory files with size and owner.
        files: String,
    },
}

fn check_dir(instance: &str, path: &Path) -> Result<(), InstanceCheckError> {
    let uid = effective_uid();
    let io = |what, source| InstanceCheckError::RootIo {
        instance: instance.to_string(),
        path: path.to_path_buf(),
        what,
        source,
    };
    // A symbolic link must be ours too (else its owner chooses where we write).
    let link = std::fs::symlink_metadata(path).map_err(|e| io("inspect", e))?;
    let meta = std::fs::metadata(path).map_err(|e| io("inspect", e))?;
    for m in [&link, &meta] {
        if m.uid() != uid {
            return Err(InstanceCheckError::RootNotOwned {
                instance: instance.to_string(),
                path: path.to_path_buf(),
                owner: m.uid(),
                uid,
            });
        }
    }
    if !meta.is_dir() {
        return Err(InstanceCheckError::RootNotADirectory {
            instance: instance.to_string(),
            path: path.to_path_buf(),
        });
    }
    let mode = meta.mode() & 0o7777;
    if mode & 0o022 != 0 {
        return Err(InstanceCheckError::RootWritable {
            instance: instance.to_string(),
            path: path.to_path_buf(),
            mode,
        });
    }
    Ok(())
}

/// Check the root directory `root_dir(root)` and the instance's directory below it: both must
/// belong to this user and be writable by nobody else. With `create` (the plant) missing ones
/// are created with mode 0700; without (a client) a missing one returns `Ok(false)` (no plant
/// has run here).
pub fn check_root(
    root: Option<&Path>,
    instance: &str,
    create: bool,
) -> Result<bool, InstanceCheckError> {
    wire::instance_config_in(root, instance)?;
    let top = wire::root_dir(root);
    let dir = PathBuf::from(wire::instance_root_in(root, instance));
    for path in [&top, &dir] {
        if std::fs::symlink_metadata(path).is_err() {
            if !create {
                return Ok(false);
            }
            std::fs::DirBuilder::new()
                .recursive(true)
                .mode(0o700)
                .create(path)
                .map_err(|source| InstanceCheckError::RootIo {
                    instance: instance.to_string(),
                    path: path.to_path_buf(),
                    what: "create",
                    source,
                })?;
        }
        check_dir(instance, path)?;
    }
    Ok(true)
}

/// One of the instance's shared-memory files.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Segment {
    /// File name in `/dev/shm`.
    pub file: String,
    /// Size \[bytes\].
    pub size: u64,
    /// Owner.
    pub owner: u32,
    /// Time since its last modification.
    pub age: Duration,
}

/// The instance's shared-memory files (of this user's prefix).
pub fn segments(instance: &str) -> Vec<Segment> {
    let now = SystemTime::now();
    wire::instance_shm_files(instance)
        .into_iter()
        .filter_map(|file| {
            let m = std::fs::symlink_metadata(Path::new("/dev/shm").join(&file)).ok()?;
            let age = m
                .modified()
                .ok()
                .and_then(|t| now.duration_since(t).ok())
                .unwrap_or_default();
            Some(Segment {
                file,
                size: m.len(),
                owner: m.uid(),
                age,
            })
        })
        .collect()
}

/// The instance's shared-memory files as one line of text (for error messages).
pub fn describe_segments(instance: &str) -> String {
    let list: Vec<String> = segments(instance)
        .iter()
        .map(|s| format!("/dev/shm/{} ({} bytes, uid {})", s.file, s.size, s.owner))
        .collect();
    if list.is_empty() {
        "none".to_string()
    } else {
        list.join(", ")
    }
}

/// Check the instance's shared-memory files: refuse files of another owner, and remove empty
/// segments older than [`EMPTY_SEGMENT_GRACE`] (a crash between creating and sizing one; iceoryx2
/// would wait for it forever, and nothing can use an empty segment). Returns the removed files.
pub fn check_segments(instance: &str) -> Result<Vec<String>, InstanceCheckError> {
    let uid = effective_uid();
    let mut removed = Vec::new();
    for s in segments(instance) {
        if s.owner != uid {
            return Err(InstanceCheckError::ForeignSegment {
                instance: instance.to_string(),
                file: s.file,
                owner: s.owner,
                uid,
            });
        }
        if s.size != 0 {
            continue;
        }
        if s.age < EMPTY_SEGMENT_GRACE {
            std::thread::sleep(EMPTY_SEGMENT_GRACE - s.age);
        }
        let path = Path::new("/dev/shm").join(&s.file);
        let still_empty = std::fs::symlink_metadata(&path).is_ok_and(|m| m.len() == 0);
        if still_empty && std::fs::remove_file(&path).is_ok() {
            removed.push(s.file);
        }
    }
    Ok(removed)
}

/// How often a node creation that failed with `InternalError` is tried again: the last one out
/// of the instance ([`fn@leave`]) may have removed an empty directory between iceoryx2's check
/// for it and its `mkdir` below it. Attempts right after each other fail together while the
/// removal goes on (92 of 2000 creations against a cleanup in a tight loop failed three
/// immediate attempts, 23 of 2000 five attempts 1 ms apart): they are [`CREATE_RETRY_PAUSE`]
/// apart, and a real cleanup runs once, when a process leaves.
const CREATE_ATTEMPTS: usize = 8;

/// The pause between two attempts of a node creation (see [`CREATE_ATTEMPTS`]).
const CREATE_RETRY_PAUSE: Duration = Duration::from_millis(1);

/// Create a node on the instance. A node-counter segment (`*global_mgmt`) that iceoryx2 cannot
/// read (garbled by a crash or another process) is removed and the creation tried once more: it
/// only numbers nodes, and processes that have it mapped keep their mapping. An `InternalError`
/// is tried again up to `CREATE_ATTEMPTS` times in all (a directory removed meanwhile).
pub fn create_node(
    instance: &str,
    config: &Config,
) -> Result<Node<ipc::Service>, NodeCreationFailure> {
    create_node_of::<ipc::Service>(instance, config)
}

/// [`create_node`] for any iceoryx2 service variant (`ipc_threadsafe::Service`).
pub fn create_node_of<S: iceoryx2::service::Service>(
    instance: &str,
    config: &Config,
) -> Result<Node<S>, NodeCreationFailure> {
    let create = || {
        let attempt = || {
            NodeBuilder::new()
                .config(config)
                .signal_handling_mode(SignalHandlingMode::Disabled)
                .create::<S>()
        };
        let mut result = attempt();
        for _ in 1..CREATE_ATTEMPTS {
            if !matches!(result, Err(NodeCreationFailure::InternalError)) {
                break;
            }
            std::thread::sleep(CREATE_RETRY_PAUSE);
            result = attempt();
        }
        result
    };
    match create() {
        Err(NodeCreationFailure::UnableToGenerateUniqueNodeId) => {
            for s in segments(instance) {
                if s.file.ends_with(".global_mgmt") {
                    let _ = std::fs::remove_file(Path::new("/dev/shm").join(&s.file));
                }
            }
            create()
        }
        other => other,
    }
}

/// A live process that has a node on the instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LiveNode {
    /// Its process id.
    pub pid: i32,
    /// Its executable's name.
    pub executable: String,
}

/// The live nodes of other processes on an instance (read from its root path; touches no shared
/// memory).
pub fn live_nodes(config: &Config) -> Vec<LiveNode> {
    let own = i32::try_from(std::process::id()).unwrap_or(i32::MAX);
    let mut live = Vec::new();
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Alive(view) = &state {
            let (pid, executable) = match view.details() {
                Some(d) => (
                    d.process_id().value(),
                    String::from_utf8_lossy(d.executable().as_bytes()).into_owned(),
                ),
                None => (0, "?".to_string()),
            };
            if pid != own {
                live.push(LiveNode { pid, executable });
            }
        }
        CallbackProgression::Continue
    });
    live
}

/// Live nodes as text for error messages.
pub fn describe_nodes(nodes: &[LiveNode]) -> String {
    if nodes.is_empty() {
        return "none".to_string();
    }
    let list: Vec<String> = nodes
        .iter()
        .map(|n| format!("{} (pid {})", n.executable, n.pid))
        .collect();
    list.join(", ")
}
