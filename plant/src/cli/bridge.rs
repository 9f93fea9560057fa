//! `crane-plant bridge`: mirror an instance on Zenoh for a controller on another machine
//! (docs/scale-out.md). Needs a build with the `zenoh` feature.

use std::path::PathBuf;

/// Arguments of `bridge`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Instance to mirror (the plant runs on this machine).
    #[arg(long, default_value = crane_controller_sdk::wire::DEFAULT_INSTANCE)]
    instance: String,
    #[command(flatten)]
    root: super::root::RootArgs,
    /// Zenoh endpoint to listen on for remote controllers (repeatable).
    #[arg(long, value_name = "ENDPOINT", default_value = "tcp/0.0.0.0:7447")]
    listen: Vec<String>,
    /// Zenoh endpoint to connect to, e.g. a zenohd router between subnets (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
    /// Zenoh configuration file (JSON5) laid under --listen / --connect.
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<PathBuf>,
    /// Release a remote controller that owes the answer to a state for longer than this [ms
    /// of wall time]; 0 (the default) never does: a controller is lost when its liveliness
    /// token goes (its process ended, or its link was down for the Zenoh lease, 10 s by
    /// default).
    #[arg(long, default_value_t = 0)]
    silence_timeout_ms: u64,
    /// Exit when the plant goes away (default: wait for it to come back and attach again).
    #[arg(long)]
    once: bool,
}

#[cfg(feature = "zenoh")]
pub fn run(a: Args) -> anyhow::Result<()> {
    use crane_plant::bridge::{run, BridgeOptions};
    use std::time::Duration;
    let opts = BridgeOptions {
        instance: a.instance.clone(),
        root_path: a.root.root_path.clone(),
        listen: a.listen.clone(),
        connect: a.connect.clone(),
        zenoh_config: a.zenoh_config.clone(),
        silence_timeout: (a.silence_timeout_ms > 0)
            .then(|| Duration::from_millis(a.silence_timeout_ms)),
        once: a.once,
    };
    let stop = crane_controller_sdk::controller::ctrl_c_flag();
    let counters = run(&opts, stop, || {
        eprintln!(
            "crane-plant bridge: instance {:?} on Zenoh (listen {:?}, connect {:?}); Ctrl-C stops",
            a.instance, a.listen, a.connect
        );
    })?;
    eprintln!(
        "bridge: states {} forwarded; commands {} forwarded, {} dropped, {} rejected; control {} forwarded, {} rejected; claims {} accepted, {} refused, {} released; plant attached {} times",
        counters.states_forwarded,
        counters.commands_forwarded,
        counters.commands_dropped,
        counters.commands_rejected,
        counters.control_forwarded,
        counters.control_rejected,
        counters.connects_accepted,
        counters.connects_refused,
        counters.releases,
        counters.plant_attaches
    );
    println!(
        "{}",
        serde_json::json!({ "bridge_counters": serde_json::to_value(counters)? })
    );
    Ok(())
}

#[cfg(not(feature = "zenoh"))]
pub fn run(a: Args) -> anyhow::Result<()> {
    anyhow::bail!(
        "bridge (instance {:?}): this crane-plant was built without Zenoh; rebuild it with `cargo build --release -p crane-plant --features zenoh`",
        a.instance
    )
}
