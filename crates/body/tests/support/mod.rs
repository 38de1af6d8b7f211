//! Shared test support.
pub mod osim;
