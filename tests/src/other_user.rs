//! A throwaway second unix user for the isolation tests: created with `useradd`, removed with
//! `userdel` on drop together with its crane-hil files. Needs root; [`OtherUser::create`]
//! prints why it skips otherwise.

use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};

/// A second user and the directory of binaries it can execute.
pub struct OtherUser {
    /// User name.
    pub name: String,
    /// Its uid.
    pub uid: u32,
    /// Its primary gid.
    pub gid: u32,
    bin_dir: PathBuf,
    copied: bool,
}

fn id(flag: &str, name: &str) -> Option<u32> {
    let out = Command::new("id").args([flag, name]).output().ok()?;
    String::from_utf8_lossy(&out.stdout).trim().parse().ok()
}

fn tool(name: &str) -> bool {
    ["/usr/sbin", "/usr/bin", "/sbin", "/bin"]
        .iter()
        .any(|d| Path::new(d).join(name).exists())
}

/// Whether `path` and every directory above it let others in (execute bit for others).
fn reachable_by_others(path: &Path) -> bool {
    path.ancestors()
        .all(|p| std::fs::metadata(p).is_ok_and(|m| m.permissions().mode() & 0o001 != 0))
}

impl OtherUser {
    /// Create a user for `test`, or `None` after printing why the test is skipped.
    pub fn create(test: &str) -> Option<Self> {
        static COUNTER: AtomicU32 = AtomicU32::new(0);
        if crane_controller_sdk::clock::effective_uid() != 0 {
            println!("SKIP {test}: needs root to create a second unix user");
            return None;
        }
        if let Some(missing) = ["useradd", "userdel", "id"].into_iter().find(|t| !tool(t)) {
            println!("SKIP {test}: the tool {missing} is missing");
            return None;
        }
        let n = COUNTER.fetch_add(1, Ordering::SeqCst);
        let name = format!("crane-iso-{}-{n}", std::process::id() % 1_000_000);
        let ok = Command::new("useradd")
            .args(["--system", "--no-create-home", "--user-group"])
            .args(["--shell", "/usr/sbin/nologin", "--home-dir", "/nonexistent"])
            .arg(&name)
            .stdout(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        let (Some(uid), Some(gid)) = (id("-u", &name), id("-g", &name)) else {
            println!("SKIP {test}: useradd {name} failed (ok: {ok})");
            return None;
        };
        let release = crate::bin_dir();
        let mut user = Self {
            name,
            uid,
            gid,
            bin_dir: release.clone(),
            copied: false,
        };
        if !reachable_by_others(&release.join("crane-plant")) {
            // Copy what the user runs into a directory everyone can read.
            let dir =
                std::env::temp_dir().join(format!("crane-iso-bin-{}-{n}", std::process::id()));
            std::fs::create_dir_all(&dir).expect("binary dir");
            std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).expect("chmod");
            for b in ["crane-plant", "dol-controller", "crane-squatter"] {
                std::fs::copy(release.join(b), dir.join(b)).expect("copy binary");
            }
            user.bin_dir = dir;
            user.copied = true;
        }
        Some(user)
    }

    /// A command running `binary` (a workspace binary) as this user, with no root-path
    /// environment (so the per-user default applies), in `/`.
    pub fn command(&self, binary: &str) -> Command {
        self.program(self.bin_dir.join(binary))
    }

    /// A command running any program (`mkdir`, `truncate`, ...) as this user, like
    /// [`OtherUser::command`].
    pub fn program(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut cmd = Command::new(program);
        cmd.uid(self.uid)
            .gid(self.gid)
            .env_remove(crane_controller_sdk::wire::ROOT_ENV)
            .env_remove("XDG_RUNTIME_DIR")
            .env("HOME", "/tmp")
            .current_dir("/");
        cmd
    }

    /// This user's default root directory (no `$XDG_RUNTIME_DIR`).
    pub fn default_root(&self) -> PathBuf {
        PathBuf::from(format!("/tmp/crane-hil-{}", self.uid))
    }

    /// This user's shared-memory prefix of `instance`.
    pub fn prefix(&self, instance: &str) -> String {
        format!("crane_{}_{instance}.", self.uid)
    }

    /// Remove every crane-hil file of this user (shared memory and default root).
    pub fn remove_files(&self) {
        let mine = format!("crane_{}_", self.uid);
        if let Ok(d) = std::fs::read_dir("/dev/shm") {
            for e in d.flatten() {
                if e.file_name().to_string_lossy().starts_with(&mine) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        let _ = std::fs::remove_dir_all(self.default_root());
    }
}

impl Drop for OtherUser {
    fn drop(&mut self) {
        self.remove_files();
        if self.copied {
            let _ = std::fs::remove_dir_all(&self.bin_dir);
        }
        let _ = Command::new("userdel")
            .arg(&self.name)
            .stderr(Stdio::null())
            .status();
    }
}
