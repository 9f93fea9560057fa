//! The Zenoh key space of an instance (docs/protocol.md, "Zenoh key space"). Payloads are the
//! wire structs' bytes ([`crate::wire::bytes`]); texts are UTF-8.

/// `crane/<instance>/state`: the bridge puts every [`crate::wire::PlantState`].
pub fn state(instance: &str) -> String {
    format!("crane/{instance}/state")
}

/// `crane/<instance>/info`: queryable at the bridge, answers [`crate::wire::PlantInfo`].
pub fn info(instance: &str) -> String {
    format!("crane/{instance}/info")
}

/// `crane/<instance>/connect`: queryable at the bridge. The query's payload is the controller's
/// id; the reply is the [`crate::wire::PlantInfo`] (claim accepted) or an error whose text
/// starts with one of [`refusal`]'s codes.
pub fn connect(instance: &str) -> String {
    format!("crane/{instance}/connect")
}

/// `crane/<instance>/controller/<id>`: the liveliness token a remote controller holds while
/// it runs; its disappearance ends the claim.
pub fn controller_token(instance: &str, id: &str) -> String {
    format!("crane/{instance}/controller/{id}")
}

/// All controller tokens of an instance.
pub fn controller_tokens(instance: &str) -> String {
    format!("crane/{instance}/controller/*")
}

/// `crane/<instance>/command/<id>`: the controller `id` puts its
/// [`crate::wire::ControllerCommand`]s here; the bridge forwards only the claimant's.
pub fn command(instance: &str, id: &str) -> String {
    format!("crane/{instance}/command/{id}")
}

/// All command keys of an instance.
pub fn commands(instance: &str) -> String {
    format!("crane/{instance}/command/*")
}

/// `crane/<instance>/released/<id>`: the bridge puts why it released controller `id` (text).
pub fn released(instance: &str, id: &str) -> String {
    format!("crane/{instance}/released/{id}")
}

/// `crane/<instance>/control`: queryable at the bridge, [`crate::wire::ControlRequest`] in,
/// [`crate::wire::ControlResponse`] out (or an error text).
pub fn control(instance: &str) -> String {
    format!("crane/{instance}/control")
}

/// `crane/<instance>/bridge`: the liveliness token of the bridge serving the instance.
pub fn bridge_token(instance: &str) -> String {
    format!("crane/{instance}/bridge")
}

/// The last chunk of a key (the controller id of a token or command key).
pub fn last_chunk(key: &str) -> &str {
    key.rsplit('/').next().unwrap_or(key)
}

/// Whether `id` can be a controller id: 1 to 64 of `[0-9A-Za-z_-]` (a Zenoh id in hex is one).
pub fn valid_id(id: &str) -> bool {
    (1..=64).contains(&id.len())
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

/// Codes that start the text of a refused connect (`<code>: <message>`).
pub mod refusal {
    /// Another controller (remote, or local on the plant's machine) holds the instance.
    pub const ALREADY_CONTROLLED: &str = "already-controlled";
    /// The bridge is up but its plant is not (yet) running.
    pub const PLANT_NOT_RUNNING: &str = "plant-not-running";
    /// The query was malformed (no or a bad controller id, no liveliness token).
    pub const INVALID: &str = "invalid";
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_and_ids() {
        assert_eq!(command("a", "f00"), "crane/a/command/f00");
        assert_eq!(last_chunk(&controller_token("a", "f00")), "f00");
        assert!(valid_id("0123abcdef"));
        for bad in ["", "a/b", "*", "**", "a b", &"x".repeat(65)] {
            assert!(!valid_id(bad), "{bad:?}");
        }
    }
}
