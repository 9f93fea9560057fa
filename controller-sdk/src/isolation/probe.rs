//! Opening an instance on a helper thread with a deadline. iceoryx2 waits without limit for a
//! segment that is empty (a crash between creating and sizing it) and cannot be interrupted, and
//! its ports cannot move between threads: so the node creation and the service openings are
//! first done on a helper thread, and only when that finishes in time does the caller open for
//! real. A helper thread that hangs is left behind (it ends when the segment goes away).

use super::{describe_segments, InstanceCheckError};
use crate::wire::{
    service_name, ControlRequest, ControlResponse, ControllerCommand, PlantInfo, PlantState,
};
use iceoryx2::config::Config;
use iceoryx2::prelude::*;
use std::sync::mpsc;
use std::time::Duration;

fn service(name: &str) -> ServiceName {
    name.try_into()
        .expect("service names of the wire contract are valid")
}

/// Create a node and open every existing service of the instance; results are ignored (the
/// caller's own open reports them), only finishing matters.
fn open_all(instance: &str, config: &Config) {
    let Ok(node) = super::create_node(instance, config) else {
        return;
    };
    let _ = node
        .service_builder(&service(service_name::STATE))
        .publish_subscribe::<PlantState>()
        .open();
    let _ = node
        .service_builder(&service(service_name::COMMAND))
        .publish_subscribe::<ControllerCommand>()
        .open();
    let _ = node
        .service_builder(&service(service_name::INFO))
        .publish_subscribe::<PlantInfo>()
        .open();
    for name in [service_name::STATE, service_name::COMMAND] {
        let _ = node.service_builder(&service(name)).event().open();
    }
    let _ = node
        .service_builder(&service(service_name::CONTROL))
        .request_response::<ControlRequest, ControlResponse>()
        .open();
}

/// Open the instance on a helper thread and wait at most `wait` for it to finish; `Hung` (with
/// the instance's shared-memory files) when it does not.
pub fn probe(instance: &str, config: &Config, wait: Duration) -> Result<(), InstanceCheckError> {
    let (done, finished) = mpsc::channel();
    let cfg = config.clone();
    let inst = instance.to_string();
    std::thread::Builder::new()
        .name("crane-open-probe".to_string())
        .spawn(move || {
            open_all(&inst, &cfg);
            let _ = done.send(());
        })
        .map_err(|source| InstanceCheckError::ProbeThread {
            instance: instance.to_string(),
            source,
        })?;
    match finished.recv_timeout(wait) {
        // A panic on the helper thread is no hang: the caller's own open reports the failure.
        Ok(()) | Err(mpsc::RecvTimeoutError::Disconnected) => Ok(()),
        Err(mpsc::RecvTimeoutError::Timeout) => Err(InstanceCheckError::Hung {
            instance: instance.to_string(),
            waited: wait,
            files: describe_segments(instance),
        }),
    }
}
