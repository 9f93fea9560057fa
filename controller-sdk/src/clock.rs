//! The monotonic clock both sides stamp messages with.

pub use crate::os::{effective_uid, monotonic_ns};
