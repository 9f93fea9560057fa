//! Building blocks every drive controller needs.

pub mod grid;
