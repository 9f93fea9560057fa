//! `--root-path`: where the instances' iceoryx2 files live, for every subcommand that talks to
//! a plant.

use std::path::{Path, PathBuf};

/// The root-path option.
#[derive(Debug, Clone, clap::Args)]
pub struct RootArgs {
    /// Root directory of the instances, private to you (mode 0700). Default:
    /// $CRANE_HIL_ROOT, else $XDG_RUNTIME_DIR/crane-hil, else /tmp/crane-hil-<uid>. Plant and
    /// clients must agree on it.
    #[arg(long, value_name = "DIR", global = true)]
    pub root_path: Option<PathBuf>,
}

impl RootArgs {
    /// The explicit root, if given.
    pub fn get(&self) -> Option<&Path> {
        self.root_path.as_deref()
    }
}
