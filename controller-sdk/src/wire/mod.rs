//! The wire contract between the plant and its controllers: payloads, service names, QoS,
//! protocol version and how an instance name maps to an isolated iceoryx2 configuration.
//! `docs/protocol.md` documents the same contract byte by byte for other languages.

pub mod control;
pub mod controller_to_plant;
pub mod plant_info;
pub mod plant_to_controller;

pub use control::{ControlRequest, ControlResponse};
pub use controller_to_plant::{ControllerCommand, DriveCommand};
pub use plant_info::{CraneInfo, DriveInfo, PlantInfo};
pub use plant_to_controller::{CraneState, DriveState, PlantState, TimingCounters};

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, Path, SemanticString};

/// Version of this contract. Any change of a payload's layout or meaning bumps it (and the
/// `.vN` suffix of the changed type names).
pub const PROTOCOL_VERSION: u32 = 1;

/// Values of `clock_mode` in [`PlantInfo`] and [`PlantState`].
pub mod clock_mode {
    /// The plant waits for the command answering each state before it advances.
    pub const LOCKSTEP: u32 = 0;
    /// The plant is paced by the wall clock and uses the latest valid command.
    pub const REALTIME: u32 = 1;
}

/// Values of `wait_mode` in [`PlantInfo`].
pub mod wait_mode {
    /// The plant busy-polls for commands.
    pub const SPIN: u32 = 0;
    /// The plant sleeps on the command event and expects a notification after each command.
    pub const EVENT: u32 = 1;
}

/// Service names inside an instance. A publish-subscribe service and an event service share
/// each name (the event signals "a new sample was published").
pub mod service_name {
    /// Plant → controller: [`super::PlantState`] per control period, plus its event.
    pub const STATE: &str = "crane/state";
    /// Controller → plant: [`super::ControllerCommand`], plus its event.
    pub const COMMAND: &str = "crane/command";
    /// Plant → anyone: [`super::PlantInfo`], published once with history 1.
    pub const INFO: &str = "crane/info";
    /// Anyone → plant: [`super::ControlRequest`] / [`super::ControlResponse`]
    /// (request-response): pause, resume, reset, fault injection.
    pub const CONTROL: &str = "crane/control";
}

/// Quality of service of the services (the plant creates them with these values; openers ask
/// for no more).
pub mod qos {
    /// State: one publisher (the plant).
    pub const STATE_MAX_PUBLISHERS: usize = 1;
    /// State: the controller plus monitors and recorders.
    pub const STATE_MAX_SUBSCRIBERS: usize = 8;
    /// State: a late subscriber gets the latest state.
    pub const STATE_HISTORY: usize = 1;
    /// State: samples buffered per subscriber (oldest overwritten).
    pub const STATE_BUFFER: usize = 4;
    /// Command: exactly one controller per instance.
    pub const COMMAND_MAX_PUBLISHERS: usize = 1;
    /// Command: the plant (and a recorder).
    pub const COMMAND_MAX_SUBSCRIBERS: usize = 2;
    /// Command: samples buffered at the plant (oldest overwritten).
    pub const COMMAND_BUFFER: usize = 8;
    /// Info: any number of readers up to this.
    pub const INFO_MAX_SUBSCRIBERS: usize = 16;
    /// Control: clients (test scripts, the CLI) at once.
    pub const CONTROL_MAX_CLIENTS: usize = 8;
    /// Event services: notifiers per event.
    pub const EVENT_MAX_NOTIFIERS: usize = 4;
    /// Event services: listeners per event.
    pub const EVENT_MAX_LISTENERS: usize = 8;
}

/// The default instance name.
pub const DEFAULT_INSTANCE: &str = "default";

/// Directory under which each instance keeps its iceoryx2 static files.
pub const ROOT_DIR: &str = "/tmp/crane-hil";

/// Why an instance name is not usable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "instance name {name:?} is invalid: use 1 to 40 characters from A-Z, a-z, 0-9, '-' and '_'"
)]
pub struct InvalidInstanceName {
    /// The name given.
    pub name: String,
}

/// Check an instance name.
pub fn check_instance_name(name: &str) -> Result<(), InvalidInstanceName> {
    let ok = !name.is_empty()
        && name.len() <= 40
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if ok {
        Ok(())
    } else {
        Err(InvalidInstanceName {
            name: name.to_string(),
        })
    }
}

/// Shared-memory file prefix of an instance: files appear as `/dev/shm/<prefix>*`. It ends
/// with `.`, which names cannot contain, so one instance's prefix never matches another's
/// (`crane_a.` vs `crane_a_b.`).
pub fn instance_prefix(name: &str) -> String {
    format!("crane_{name}.")
}

/// Root path of an instance's iceoryx2 static files (with trailing `/`).
pub fn instance_root(name: &str) -> String {
    format!("{ROOT_DIR}/{name}/")
}

/// The iceoryx2 configuration of an instance: its own prefix and root path, so that several
/// plants (and parallel test runs) on one machine never meet.
pub fn instance_config(name: &str) -> Result<Config, InvalidInstanceName> {
    check_instance_name(name)?;
    let bad = || InvalidInstanceName {
        name: name.to_string(),
    };
    let mut config = Config::default();
    config.global.prefix = FileName::new(instance_prefix(name).as_bytes()).map_err(|_| bad())?;
    let root = Path::new(instance_root(name).as_bytes()).map_err(|_| bad())?;
    config.global.set_root_path(&root);
    Ok(config)
}

/// Remove every shared-memory segment and static file of an instance (after its processes have
/// ended). Returns how many entries were removed.
pub fn remove_instance_files(name: &str) -> std::io::Result<usize> {
    check_instance_name(name)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
    let prefix = instance_prefix(name);
    let mut removed = 0;
    for entry in std::fs::read_dir("/dev/shm")?.flatten() {
        if entry.file_name().to_string_lossy().starts_with(&prefix)
            && std::fs::remove_file(entry.path()).is_ok()
        {
            removed += 1;
        }
    }
    let root = std::path::PathBuf::from(instance_root(name));
    if root.exists() {
        std::fs::remove_dir_all(&root)?;
        removed += 1;
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, size_of};

    #[test]
    fn payload_sizes_are_fixed_and_8_byte_aligned() {
        // These numbers are the byte layout of docs/protocol.md; a change here is a protocol
        // change (bump PROTOCOL_VERSION and the type names).
        assert_eq!(size_of::<DriveState>(), 16 * 8 + 4 * 4);
        assert_eq!(size_of::<CraneState>(), 17 * 8);
        assert_eq!(size_of::<TimingCounters>(), 12 * 8);
        assert_eq!(size_of::<PlantState>(), 48 + 2 * 144 + 136 + 96);
        assert_eq!(size_of::<DriveCommand>(), 24);
        assert_eq!(size_of::<ControllerCommand>(), 64);
        assert_eq!(size_of::<DriveInfo>(), 8 + 14 * 8);
        assert_eq!(size_of::<CraneInfo>(), 15 * 8);
        assert_eq!(size_of::<PlantInfo>(), 48 + 2 * 120 + 120 + 8);
        for a in [
            align_of::<PlantState>(),
            align_of::<ControllerCommand>(),
            align_of::<PlantInfo>(),
        ] {
            assert_eq!(a, 8);
        }
    }

    #[test]
    fn instance_names_are_checked_and_isolated() {
        assert!(check_instance_name("test-01_a").is_ok());
        for bad in ["", "a/b", "a b", "ü", &"x".repeat(41)] {
            assert!(check_instance_name(bad).is_err(), "{bad:?}");
        }
        let a = instance_config("a").unwrap();
        let b = instance_config("b").unwrap();
        assert_ne!(a.global.prefix, b.global.prefix);
        assert_ne!(a.global.root_path(), b.global.root_path());
    }
}
