//! Exit codes of the `hilltop` binary (defined in [`hilltop_problem::exit`], which also records
//! them in `summary.json`) and the code of an error returned by `commands::run`.

pub use hilltop_problem::exit::*;

/// The exit code for an error returned by `commands::run`.
pub fn code_of(e: &anyhow::Error) -> u8 {
    e.downcast_ref::<Failure>().map_or(OTHER, Failure::code)
}
