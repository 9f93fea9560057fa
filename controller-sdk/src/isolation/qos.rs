//! Checks that a service has exactly the quality of service of the contract ([`crate::wire::qos`]).
//! Opening an existing iceoryx2 service only checks minimums, so a service that somebody else
//! created first with looser settings (say four command publishers) would be accepted.

use crate::wire::{qos, service_name};
use iceoryx2::service::static_config::{event, publish_subscribe, request_response};

/// A service's setting differs from the contract.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("service {service:?} has {setting} = {found}, the contract requires {expected}")]
pub struct QosMismatch {
    /// Service name.
    pub service: &'static str,
    /// The setting.
    pub setting: &'static str,
    /// The contract's value.
    pub expected: usize,
    /// The service's value.
    pub found: usize,
}

fn expect(
    service: &'static str,
    checks: &[(&'static str, usize, usize)],
) -> Result<(), QosMismatch> {
    match checks.iter().find(|(_, expected, found)| expected != found) {
        Some(&(setting, expected, found)) => Err(QosMismatch {
            service,
            setting,
            expected,
            found,
        }),
        None => Ok(()),
    }
}

fn pubsub(
    service: &'static str,
    c: &publish_subscribe::StaticConfig,
    publishers: usize,
    subscribers: usize,
    history: usize,
    buffer: usize,
) -> Result<(), QosMismatch> {
    expect(
        service,
        &[
            ("max_publishers", publishers, c.max_publishers()),
            ("max_subscribers", subscribers, c.max_subscribers()),
            ("history_size", history, c.history_size()),
            (
                "subscriber_max_buffer_size",
                buffer,
                c.subscriber_max_buffer_size(),
            ),
            ("safe_overflow", 1, usize::from(c.has_safe_overflow())),
        ],
    )
}

/// The state service (`crane/state`, publish-subscribe).
pub fn check_state(c: &publish_subscribe::StaticConfig) -> Result<(), QosMismatch> {
    pubsub(
        service_name::STATE,
        c,
        qos::STATE_MAX_PUBLISHERS,
        qos::STATE_MAX_SUBSCRIBERS,
        qos::STATE_HISTORY,
        qos::STATE_BUFFER,
    )
}

/// The command service (`crane/command`, publish-subscribe).
pub fn check_command(c: &publish_subscribe::StaticConfig) -> Result<(), QosMismatch> {
    pubsub(
        service_name::COMMAND,
        c,
        qos::COMMAND_MAX_PUBLISHERS,
        qos::COMMAND_MAX_SUBSCRIBERS,
        qos::COMMAND_HISTORY,
        qos::COMMAND_BUFFER,
    )
}

/// The information service (`crane/info`, publish-subscribe).
pub fn check_info(c: &publish_subscribe::StaticConfig) -> Result<(), QosMismatch> {
    pubsub(
        service_name::INFO,
        c,
        qos::INFO_MAX_PUBLISHERS,
        qos::INFO_MAX_SUBSCRIBERS,
        qos::INFO_HISTORY,
        qos::INFO_BUFFER,
    )
}

/// An event service (`crane/state` or `crane/command`).
pub fn check_event(service: &'static str, c: &event::StaticConfig) -> Result<(), QosMismatch> {
    expect(
        service,
        &[
            ("max_notifiers", qos::EVENT_MAX_NOTIFIERS, c.max_notifiers()),
            ("max_listeners", qos::EVENT_MAX_LISTENERS, c.max_listeners()),
        ],
    )
}

/// The control service (`crane/control`, request-response).
pub fn check_control(c: &request_response::StaticConfig) -> Result<(), QosMismatch> {
    expect(
        service_name::CONTROL,
        &[
            ("max_servers", qos::CONTROL_MAX_SERVERS, c.max_servers()),
            ("max_clients", qos::CONTROL_MAX_CLIENTS, c.max_clients()),
        ],
    )
}
