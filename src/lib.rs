//! Hilltop: direct-collocation trajectory optimization for Hill-muscle-driven planar models.
//! This library is the facade behind the `hilltop` command line: the CLI ([`cli`]), the commands
//! ([`curves`]), and reusable writers ([`output`] for CSV and atomic files, [`plot`] for SVG).

pub mod cli;
pub mod curves;
pub mod output;
pub mod plot;
