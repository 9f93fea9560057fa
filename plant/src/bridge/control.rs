//! The control service on Zenoh: a queryable at `crane/<instance>/control` whose queries are
//! checked and passed to the plant's iceoryx2 control service, on a thread of its own (its
//! node is its own; a slow answer never holds up states and commands).

use super::counters::{bump, Counters};
use crane_controller_sdk::fault_injection::PlantControl;
use crane_controller_sdk::remote::keys;
use crane_controller_sdk::wire::bytes::{as_bytes, from_bytes};
use crane_controller_sdk::wire::ControlRequest;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use zenoh::handlers::FifoChannelHandler;
use zenoh::query::{Query, Queryable};
use zenoh::Wait;

/// How long the plant may take to answer one forwarded request.
const ANSWER_BOUND: Duration = Duration::from_secs(2);

/// Serve control queries until `stop`.
pub fn serve(
    instance: String,
    root: Option<PathBuf>,
    queries: Queryable<FifoChannelHandler<Query>>,
    counters: Arc<Counters>,
    stop: Arc<AtomicBool>,
) {
    let mut plant: Option<PlantControl> = None;
    while !stop.load(Ordering::Relaxed) {
        let Ok(Some(query)) = queries.recv_timeout(Duration::from_millis(100)) else {
            continue;
        };
        let answer = answer(&instance, root.as_deref(), &mut plant, &query);
        let sent = match &answer {
            Ok(bytes) => query.reply(keys::control(&instance), bytes.clone()).wait(),
            Err(text) => query.reply_err(text.clone()).wait(),
        };
        match (answer, sent) {
            (Ok(_), Ok(())) => bump(&counters.control_forwarded),
            _ => bump(&counters.control_rejected),
        }
    }
}

fn answer(
    instance: &str,
    root: Option<&std::path::Path>,
    plant: &mut Option<PlantControl>,
    query: &Query,
) -> Result<Vec<u8>, String> {
    let payload = query.payload().map(|p| p.to_bytes().into_owned());
    let request: ControlRequest =
        from_bytes(payload.as_deref().unwrap_or_default()).map_err(|e| e.to_string())?;
    if plant.is_none() {
        *plant = Some(PlantControl::connect_in(root, instance).map_err(|e| e.to_string())?);
    }
    let client = plant.as_ref().expect("connected above");
    match client.exchange(&request, ANSWER_BOUND) {
        Ok(response) => Ok(as_bytes(&response).to_vec()),
        Err(e) => {
            // A plant that went away: connect afresh next time.
            *plant = None;
            Err(e.to_string())
        }
    }
}
