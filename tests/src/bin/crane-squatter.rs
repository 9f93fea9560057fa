//! Test helper that plays a buggy or hostile client: it creates an instance's services itself
//! (`open_or_create`, as a careless client might) with the contract's QoS except N publishers
//! (and control servers), before any plant, and holds
//! them until it is killed or its time is up.
//!
//! `crane-squatter --instance NAME [--root-path DIR] [--prefix PREFIX] [--publishers N]
//! [--hold-ms MS]`; prints `ready` on stdout once every service exists.

use crane_controller_sdk::wire::{
    self, qos, service_name, ControlRequest, ControlResponse, ControllerCommand, PlantInfo,
    PlantState,
};
use iceoryx2::prelude::*;
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

struct Args {
    instance: String,
    root: Option<PathBuf>,
    prefix: Option<String>,
    publishers: usize,
    hold: Duration,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        instance: wire::DEFAULT_INSTANCE.to_string(),
        root: None,
        prefix: None,
        publishers: 4,
        hold: Duration::from_secs(60),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().ok_or(format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--instance" => a.instance = value,
            "--root-path" => a.root = Some(PathBuf::from(value)),
            "--prefix" => a.prefix = Some(value),
            "--publishers" => a.publishers = value.parse().map_err(|e| format!("{e}"))?,
            "--hold-ms" => {
                a.hold = Duration::from_millis(value.parse().map_err(|e| format!("{e}"))?)
            }
            other => return Err(format!("unknown option {other}")),
        }
    }
    Ok(a)
}

fn name(n: &str) -> ServiceName {
    n.try_into().expect("valid service name")
}

fn run(a: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let mut config = wire::instance_config_in(a.root.as_deref(), &a.instance)?;
    if let Some(p) = &a.prefix {
        config.global.prefix = FileName::new(p.as_bytes())?;
    }
    std::fs::create_dir_all(wire::instance_root_in(a.root.as_deref(), &a.instance))?;
    let node = NodeBuilder::new()
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()?;
    let n = a.publishers;
    let state = node
        .service_builder(&name(service_name::STATE))
        .publish_subscribe::<PlantState>()
        .max_publishers(n)
        .max_subscribers(qos::STATE_MAX_SUBSCRIBERS)
        .history_size(qos::STATE_HISTORY)
        .subscriber_max_buffer_size(qos::STATE_BUFFER)
        .open_or_create()?;
    let command = node
        .service_builder(&name(service_name::COMMAND))
        .publish_subscribe::<ControllerCommand>()
        .max_publishers(n)
        .max_subscribers(qos::COMMAND_MAX_SUBSCRIBERS)
        .subscriber_max_buffer_size(qos::COMMAND_BUFFER)
        .open_or_create()?;
    let info = node
        .service_builder(&name(service_name::INFO))
        .publish_subscribe::<PlantInfo>()
        .max_publishers(n)
        .max_subscribers(qos::INFO_MAX_SUBSCRIBERS)
        .history_size(qos::INFO_HISTORY)
        .subscriber_max_buffer_size(qos::INFO_BUFFER)
        .open_or_create()?;
    let events: Vec<_> = [service_name::STATE, service_name::COMMAND]
        .iter()
        .map(|s| {
            node.service_builder(&name(s))
                .event()
                .max_notifiers(qos::EVENT_MAX_NOTIFIERS)
                .max_listeners(qos::EVENT_MAX_LISTENERS)
                .open_or_create()
        })
        .collect::<Result<_, _>>()?;
    let control = node
        .service_builder(&name(service_name::CONTROL))
        .request_response::<ControlRequest, ControlResponse>()
        .max_servers(n)
        .max_clients(qos::CONTROL_MAX_CLIENTS)
        .open_or_create()?;
    println!("ready");
    std::io::stdout().flush()?;
    std::thread::sleep(a.hold);
    drop((state, command, info, events, control));
    Ok(())
}

fn main() -> std::process::ExitCode {
    match parse().map_err(Into::into).and_then(|a| run(&a)) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("crane-squatter: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
