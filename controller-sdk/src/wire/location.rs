//! Where an instance lives: its root directory (static files) and its shared-memory prefix.
//! Both are per user, so two users running the same instance name never meet, and the plant
//! and every client find them by the same rule ([`root_dir`], mirrored by `root_dir()` of the
//! Python client).

use crate::clock::effective_uid;
use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, SemanticString};
use std::path::{Path, PathBuf};

/// Environment variable that sets the root directory (a `--root-path` flag wins over it).
pub const ROOT_ENV: &str = "CRANE_HIL_ROOT";

/// The per-user runtime directory; the default root directory is `crane-hil` inside it.
pub const RUNTIME_DIR_ENV: &str = "XDG_RUNTIME_DIR";

/// Name of the root directory inside `$XDG_RUNTIME_DIR`.
pub const RUNTIME_SUBDIR: &str = "crane-hil";

/// Without `$XDG_RUNTIME_DIR` the root directory is this followed by the effective uid
/// (`/tmp/crane-hil-1000`).
pub const TMP_ROOT_PREFIX: &str = "/tmp/crane-hil-";

/// Why an instance has no usable location.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LocationError {
    /// The instance name is invalid.
    #[error(transparent)]
    InvalidName(#[from] InvalidInstanceName),
    /// The root directory cannot be an iceoryx2 root path.
    #[error(
        "root path {root:?} is unusable: {reason} (set --root-path or {ROOT_ENV} to an absolute \
         directory path of at most 200 bytes)"
    )]
    InvalidRoot {
        /// The root directory.
        root: PathBuf,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// Root path and instance name are too long together for the instance's event socket.
    #[error(
        "root path {root:?} and instance name {name:?} are too long together: the instance's \
         event socket would need a path of about {len} bytes, unix sockets allow {MAX_SOCKET_PATH}; \
         use a shorter instance name or a shorter --root-path / {ROOT_ENV}"
    )]
    TooLong {
        /// The root directory.
        root: PathBuf,
        /// The instance name.
        name: String,
        /// Estimated socket path length.
        len: usize,
    },
}

/// Longest path of a unix socket (`sun_path` without its terminating zero).
pub const MAX_SOCKET_PATH: usize = 107;

/// Why an instance name is not usable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "instance name {name:?} is invalid: use 1 to 40 characters from A-Z, a-z, 0-9, '-' and '_'"
)]
pub struct InvalidInstanceName {
    /// The name given.
    pub name: String,
}

/// Check an instance name.
pub fn check_instance_name(name: &str) -> Result<(), InvalidInstanceName> {
    let ok = !name.is_empty()
        && name.len() <= 40
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if ok {
        Ok(())
    } else {
        Err(InvalidInstanceName {
            name: name.to_string(),
        })
    }
}

/// The root directory under which every instance of this user keeps its static files. The one
/// rule plant and clients share: `explicit` (a `--root-path` flag) when given, else
/// `$CRANE_HIL_ROOT` when set and not empty, else `$XDG_RUNTIME_DIR/crane-hil` when
/// `$XDG_RUNTIME_DIR` is set to an absolute path, else `/tmp/crane-hil-<euid>`.
pub fn root_dir(explicit: Option<&Path>) -> PathBuf {
    if let Some(p) = explicit {
        return p.to_path_buf();
    }
    if let Some(p) = std::env::var_os(ROOT_ENV).filter(|v| !v.is_empty()) {
        return PathBuf::from(p);
    }
    if let Some(p) = std::env::var_os(RUNTIME_DIR_ENV)
        .map(PathBuf::from)
        .filter(|p| p.is_absolute())
    {
        return p.join(RUNTIME_SUBDIR);
    }
    PathBuf::from(format!("{TMP_ROOT_PREFIX}{}", effective_uid()))
}

/// Shared-memory file prefix of an instance: files appear as `/dev/shm/<prefix>*`.
/// `crane_<euid>_<name>.`: the uid keeps users apart in the shared `/dev/shm`; the final `.`,
/// which names cannot contain, keeps instances apart (`crane_0_a.` vs `crane_0_a_b.`).
pub fn instance_prefix(name: &str) -> String {
    format!("crane_{}_{name}.", effective_uid())
}

/// Root path of an instance's iceoryx2 static files below the default [`root_dir`] (with
/// trailing `/`).
pub fn instance_root(name: &str) -> String {
    instance_root_in(None, name)
}

/// Root path of an instance's iceoryx2 static files below `root_dir(root)` (with trailing `/`).
pub fn instance_root_in(root: Option<&Path>, name: &str) -> String {
    let root = root_dir(root);
    let root = root.to_string_lossy();
    format!("{}/{name}/", root.trim_end_matches('/'))
}

/// [`instance_config_in`] below the default [`root_dir`].
pub fn instance_config(name: &str) -> Result<Config, LocationError> {
    instance_config_in(None, name)
}

/// The iceoryx2 configuration of an instance: the default config (no config file is read) with
/// the instance's own prefix and root path below `root_dir(root)`, so several plants (and
/// parallel test runs, and other users) on one machine never meet.
pub fn instance_config_in(root: Option<&Path>, name: &str) -> Result<Config, LocationError> {
    check_instance_name(name)?;
    let dir = root_dir(root);
    let invalid = |reason| LocationError::InvalidRoot {
        root: dir.clone(),
        reason,
    };
    if !dir.is_absolute() {
        return Err(invalid("it is not absolute"));
    }
    let text = dir.to_str().ok_or_else(|| invalid("it is not UTF-8"))?;
    if text.len() > 200 {
        return Err(invalid("it is too long"));
    }
    let len = event_socket_path_len(root, name);
    if len > MAX_SOCKET_PATH {
        return Err(LocationError::TooLong {
            root: dir,
            name: name.to_string(),
            len,
        });
    }
    let mut config = Config::default();
    config.global.prefix = FileName::new(instance_prefix(name).as_bytes())
        .expect("a checked instance name makes a valid prefix");
    let path = iceoryx2::prelude::Path::new(instance_root_in(root, name).as_bytes())
        .map_err(|_| invalid("iceoryx2 refuses it as a path"))?;
    config.global.set_root_path(&path);
    Ok(config)
}

/// Typical length of the path of an instance's event socket (`<root>/<name>/<prefix><id>.event`,
/// the id about 30 digits): unix socket paths are limited to 108 bytes, so a long root path
/// and instance name together break event listeners.
pub fn event_socket_path_len(root: Option<&Path>, name: &str) -> usize {
    instance_root_in(root, name).len() + instance_prefix(name).len() + 30 + ".event".len()
}

/// The instance's shared-memory files (names in `/dev/shm`).
pub fn instance_shm_files(name: &str) -> Vec<String> {
    let prefix = instance_prefix(name);
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(&prefix))
                .collect()
        })
        .unwrap_or_default()
}

/// [`remove_instance_files_in`] below the default [`root_dir`].
pub fn remove_instance_files(name: &str) -> std::io::Result<usize> {
    remove_instance_files_in(None, name)
}

/// Remove every shared-memory segment and static file of an instance (after its processes have
/// ended). Returns how many entries were removed.
pub fn remove_instance_files_in(root: Option<&Path>, name: &str) -> std::io::Result<usize> {
    check_instance_name(name)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
    let mut removed = 0;
    for file in instance_shm_files(name) {
        if std::fs::remove_file(Path::new("/dev/shm").join(file)).is_ok() {
            removed += 1;
        }
    }
    let dir = PathBuf::from(instance_root_in(root, name));
    if dir.exists() {
        std::fs::remove_dir_all(&dir)?;
        removed += 1;
    }
    Ok(removed)
}
