//! Zenoh session configurations of the bridge and of remote controllers: an optional Zenoh
//! configuration file, then the endpoints given on the command line. Multicast scouting is
//! always off: peers are found through the endpoints given (or a `zenohd` router), never by
//! multicast on the local network.

use std::path::Path;

/// Why a Zenoh configuration could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ZenohConfigError {
    /// The configuration file could not be read or is not a Zenoh configuration.
    #[error("cannot use Zenoh configuration file {path:?}: {detail}")]
    File {
        /// The file.
        path: std::path::PathBuf,
        /// Zenoh's message.
        detail: String,
    },
    /// A setting was refused (a malformed endpoint?).
    #[error("Zenoh refused {key} = {value}: {detail}")]
    Setting {
        /// The configuration key.
        key: &'static str,
        /// The value given.
        value: String,
        /// Zenoh's message.
        detail: String,
    },
}

/// The role of a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SessionRole {
    /// The bridge: a Zenoh peer that listens (and may also connect to a router).
    Bridge,
    /// A remote controller or client: a Zenoh client that connects.
    Client,
}

/// A configuration: `file` (if any) first, then `mode`, the endpoints and no multicast
/// scouting.
pub fn session_config(
    role: SessionRole,
    file: Option<&Path>,
    listen: &[String],
    connect: &[String],
) -> Result<zenoh::Config, ZenohConfigError> {
    let mut c = match file {
        Some(path) => zenoh::Config::from_file(path).map_err(|e| ZenohConfigError::File {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })?,
        None => zenoh::Config::default(),
    };
    let mut set = |key: &'static str, value: String| {
        c.insert_json5(key, &value)
            .map_err(|e| ZenohConfigError::Setting {
                key,
                value,
                detail: e.to_string(),
            })
    };
    let list = |v: &[String]| {
        let quoted: Vec<String> = v.iter().map(|e| format!("{e:?}")).collect();
        format!("[{}]", quoted.join(","))
    };
    if file.is_none() {
        let mode = match role {
            SessionRole::Bridge => "peer",
            SessionRole::Client => "client",
        };
        set("mode", format!("{mode:?}"))?;
    }
    set("scouting/multicast/enabled", "false".into())?;
    if !listen.is_empty() || (file.is_none() && role == SessionRole::Client) {
        set("listen/endpoints", list(listen))?;
    }
    if !connect.is_empty() {
        set("connect/endpoints", list(connect))?;
    }
    Ok(c)
}
