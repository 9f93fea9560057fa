//! `crane-plant params`: the effective parameters as TOML.

use std::path::PathBuf;

/// Arguments of `params`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// TOML file laid over the defaults.
    #[arg(long)]
    config: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let p = crane_plant::config::load(a.config.as_deref())?;
    println!("# crane-plant effective parameters (units in the key names)");
    print!("{}", crane_plant::config::to_toml(&p));
    Ok(())
}
