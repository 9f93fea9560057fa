//! The wire contract between the plant and its controllers: payloads, service names, QoS,
//! protocol version and how an instance name maps to an isolated iceoryx2 configuration.
//! `docs/protocol.md` documents the same contract byte by byte for other languages.

pub mod bytes;
pub mod control;
pub mod controller_to_plant;
pub mod location;
pub mod plant_info;
pub mod plant_to_controller;
pub mod schema;

pub use control::{ControlRequest, ControlResponse};
pub use controller_to_plant::{ControllerCommand, DriveCommand};
pub use location::{
    check_instance_name, instance_config, instance_config_in, instance_prefix, instance_root,
    instance_root_in, instance_shm_files, remove_instance_files, remove_instance_files_in,
    root_dir, InvalidInstanceName, LocationError, ROOT_ENV,
};
pub use plant_info::{CraneInfo, DriveInfo, PlantInfo};
pub use plant_to_controller::{CraneState, DriveState, PlantState, TimingCounters};

/// Version of this contract. Any change of a payload's layout or meaning bumps it (and the
/// `.vN` suffix of the changed type names).
pub const PROTOCOL_VERSION: u32 = 2;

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

/// Quality of service of the services. The plant creates them with exactly these values and
/// refuses to serve services somebody else created with other ones; openers ask for no more.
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
    /// Command: no history (a command answers one state).
    pub const COMMAND_HISTORY: usize = 0;
    /// Info: one publisher (the plant).
    pub const INFO_MAX_PUBLISHERS: usize = 1;
    /// Info: any number of readers up to this.
    pub const INFO_MAX_SUBSCRIBERS: usize = 16;
    /// Info: a late subscriber gets the information.
    pub const INFO_HISTORY: usize = 1;
    /// Info: samples buffered per subscriber.
    pub const INFO_BUFFER: usize = 1;
    /// Control: one server (the plant).
    pub const CONTROL_MAX_SERVERS: usize = 1;
    /// Control: clients (test scripts, the CLI) at once.
    pub const CONTROL_MAX_CLIENTS: usize = 8;
    /// Event services: notifiers per event.
    pub const EVENT_MAX_NOTIFIERS: usize = 4;
    /// Event services: listeners per event.
    pub const EVENT_MAX_LISTENERS: usize = 8;
}

/// The default instance name.
pub const DEFAULT_INSTANCE: &str = "default";

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, size_of};

    #[test]
    fn payload_sizes_are_fixed_and_8_byte_aligned() {
        // These numbers are the byte layout of docs/protocol.md; a change here is a protocol
        // change (bump PROTOCOL_VERSION and the type names).
        assert_eq!(size_of::<DriveState>(), 20 * 8 + 6 * 4);
        assert_eq!(size_of::<CraneState>(), 17 * 8);
        assert_eq!(size_of::<TimingCounters>(), 16 * 8);
        assert_eq!(size_of::<PlantState>(), 48 + 2 * 184 + 136 + 128);
        assert_eq!(size_of::<DriveCommand>(), 8 + 8 * 8);
        assert_eq!(size_of::<ControllerCommand>(), 16 + 2 * 72);
        assert_eq!(size_of::<DriveInfo>(), 16 + 26 * 8);
        assert_eq!(size_of::<CraneInfo>(), 15 * 8);
        assert_eq!(size_of::<PlantInfo>(), 48 + 2 * 224 + 120 + 8 + 16);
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

    #[test]
    fn locations_are_per_user_and_follow_the_explicit_root() {
        let uid = crate::clock::effective_uid();
        assert_eq!(instance_prefix("x"), format!("crane_{uid}_x."));
        let root = std::path::Path::new("/somewhere/r/");
        assert_eq!(instance_root_in(Some(root), "x"), "/somewhere/r/x/");
        assert_eq!(root_dir(Some(root)), root);
        let c = instance_config_in(Some(root), "x").unwrap();
        let path = c.global.root_path();
        assert_eq!(
            iceoryx2::prelude::SemanticString::as_bytes(path),
            b"/somewhere/r/x/"
        );
        let relative = std::path::Path::new("rel");
        assert!(matches!(
            instance_config_in(Some(relative), "x"),
            Err(LocationError::InvalidRoot { .. })
        ));
    }
}
