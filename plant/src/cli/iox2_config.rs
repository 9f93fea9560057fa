//! `crane-plant iox2-config`: an iceoryx2 config file for an instance, so that the standard
//! `iox2` tools (crate iceoryx2-cli 0.10: `iox2 service list`, `service details`, `node list`,
//! `service hz`) see that instance. They read `config/iceoryx2.toml` of their working directory
//! (iceoryx2's project-local config file); the file written here is the instance's config
//! (`wire::instance_config_in`: the iceoryx2 defaults with the instance's prefix and root path).

use anyhow::Context;
use crane_controller_sdk::wire::{instance_config_in, DEFAULT_INSTANCE};
use std::path::PathBuf;

/// Where iceoryx2 looks for a project-local config file, relative to the working directory.
pub const LOCAL_CONFIG_FILE: &str = "config/iceoryx2.toml";

/// Arguments of `iox2-config`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Instance name.
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    instance: String,
    #[command(flatten)]
    root: super::root::RootArgs,
    /// File to write (its directory is created); `-` prints it on stdout.
    #[arg(long, default_value = LOCAL_CONFIG_FILE)]
    output: PathBuf,
    /// Replace an existing file (without it an existing file is left alone and is an error).
    #[arg(long)]
    force: bool,
}

/// The instance's iceoryx2 config as the TOML iceoryx2's config loader reads.
pub fn config_toml(root: Option<&std::path::Path>, instance: &str) -> anyhow::Result<String> {
    let config = instance_config_in(root, instance)?;
    let body = toml::to_string(&config).context("cannot write the iceoryx2 config as TOML")?;
    Ok(format!(
        "# iceoryx2 config of crane-hil instance {instance:?}, written by `crane-plant \
         iox2-config`:\n# the iceoryx2 0.10 defaults with the instance's prefix and root path. \
         Run the iox2 tools\n# in the directory that holds config/ (e.g. `iox2 service list`).\n\
         {body}"
    ))
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let text = config_toml(a.root.get(), &a.instance)?;
    if a.output.as_os_str() == "-" {
        print!("{text}");
        return Ok(());
    }
    if a.output.exists() && !a.force {
        anyhow::bail!(
            "{} exists: not replaced (give --force to replace it, or --output another file)",
            a.output.display()
        );
    }
    if let Some(dir) = a.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    std::fs::write(&a.output, text)
        .with_context(|| format!("cannot write {}", a.output.display()))?;
    eprintln!(
        "wrote {} for instance {:?}; run the iox2 tools where config/ is, e.g. `iox2 service list`",
        a.output.display(),
        a.instance
    );
    Ok(())
}
