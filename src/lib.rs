//! Hilltop: direct-collocation trajectory optimization for Hill-muscle-driven planar models.
//! This library is the facade behind the `hilltop` command line: the CLI ([`cli`]), problem
//! files ([`problem`]), the commands ([`curves`], [`check`], [`solve`]), and reusable writers
//! ([`output`] for CSV and atomic files, [`sto`] for OpenSim storage files, [`plot`] for SVG).

pub mod check;
pub mod cli;
pub mod curves;
pub mod exit;
pub mod fit;
pub mod import;
pub mod output;
pub mod plot;
pub mod problem;
pub mod signal;
pub mod simulate;
pub mod solve;
pub mod sto;
