//! The instance lock `<root>/<instance>.lock`: an exclusive `flock` that a plant holds while it
//! serves (and that the last process out of an instance takes while it removes the instance's
//! files, [`fn@super::leave`]).
//!
//! The lock file is unlinked by its holder while still locked, so a cleanly ended instance
//! leaves no lock file. That makes a plain "open, then lock" unsafe: a process that opened the
//! path just before the holder unlinked it locks an inode nobody else can find any more, while
//! a third process creates a new file under the path and locks that one — two holders. So after
//! locking, [`InstanceLock::try_take`] checks that the path still names the locked inode (device
//! and inode number) and otherwise drops it and starts over.

use std::fs::File;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// How often [`InstanceLock::try_take`] starts over because the path was unlinked (and maybe
/// created again) between its open and its lock. Each retry needs another holder to have come
/// and gone in that window; when they are used up the lock counts as held by another process.
pub const LOCK_ATTEMPTS: usize = 32;

/// The lock file could not be opened, locked or inspected.
#[derive(Debug, thiserror::Error)]
#[error("cannot lock {path:?}")]
pub struct LockError {
    /// The lock file.
    pub path: PathBuf,
    /// The OS error.
    #[source]
    pub source: std::io::Error,
}

/// The instance's lock file below `root` (an existing root directory).
pub fn lock_path(root: &Path, instance: &str) -> PathBuf {
    root.join(format!("{instance}.lock"))
}

/// The held lock; dropping it unlinks the lock file (while still holding it), then releases it.
#[derive(Debug)]
pub struct InstanceLock {
    file: File,
    path: PathBuf,
}

/// Whether `path` names the open `file` (same device and inode). A missing path does not.
fn names(file: &File, path: &Path) -> std::io::Result<bool> {
    let open = file.metadata()?;
    match std::fs::symlink_metadata(path) {
        Ok(m) => Ok(m.dev() == open.dev() && m.ino() == open.ino()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(e),
    }
}

impl InstanceLock {
    /// Take the lock at `path` without waiting: `Ok(None)` when another process holds it.
    pub fn try_take(path: &Path) -> Result<Option<Self>, LockError> {
        let err = |source| LockError {
            path: path.to_path_buf(),
            source,
        };
        for _ in 0..LOCK_ATTEMPTS {
            let file = std::fs::OpenOptions::new()
                .create(true)
                .truncate(false)
                .write(true)
                .open(path)
                .map_err(err)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => return Ok(None),
                Err(std::fs::TryLockError::Error(e)) => return Err(err(e)),
            }
            if names(&file, path).map_err(err)? {
                return Ok(Some(Self {
                    file,
                    path: path.to_path_buf(),
                }));
            }
            // The previous holder unlinked the path after our open: this lock guards nothing.
        }
        Ok(None)
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for InstanceLock {
    fn drop(&mut self) {
        // Unlinked while held: whoever opened the old inode meanwhile finds it unlinked after
        // locking and starts over. Only our own inode is unlinked (the path is ours as long as
        // we hold the lock, unless someone removed it by hand).
        if names(&self.file, &self.path).unwrap_or(false) {
            let _ = std::fs::remove_file(&self.path);
        }
        // Closing the file releases the flock.
    }
}
