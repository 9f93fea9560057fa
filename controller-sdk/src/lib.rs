//! crane-controller-sdk: the wire contract of crane-hil and what a controller author links.
#![warn(missing_docs)]

pub mod control;
