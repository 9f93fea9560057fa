//! # crane-controller-ffi: the C ABI of the crane-hil controller SDK
//!
//! Built as `libcrane_hil.so` and `libcrane_hil.a` (`cargo build --release -p
//! crane-controller-ffi`), declared by `include/crane_hil.h`, which cbindgen generates from
//! this crate and the SDK's wire structs (`controller-sdk/src/wire/`): the C payload types
//! *are* the wire structs. Regenerate the header with
//! `CRANE_BLESS=1 cargo test --release -p crane-controller-ffi --test header`.
//!
//! The C API: `crane_connect` / `crane_info` / `crane_receive` / `crane_send` /
//! `crane_disconnect` for an explicit loop, `crane_run` for a firmware-style controller that
//! only supplies `control_step`, `crane_control_*` for the control service, and a status code
//! from every call with `crane_last_error_message()` (thread-local) saying what went wrong.
//! See docs/c-cpp.md.
//!
//! All `unsafe` code of the crate is in [`exports`]; no panic crosses into C.

pub mod exports;
pub mod handles;
pub mod runner;
pub mod status;

pub use handles::{CraneConnection, CraneControl};
pub use runner::{CraneRunOptions, CraneRunSummary, CraneStopReason};
pub use status::CraneStatus;
