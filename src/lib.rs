//! Hilltop: direct-collocation trajectory optimization for Hill-muscle-driven planar models.
//! This package is the `hilltop` command line: its types ([`cli`]), the handlers that call
//! hilltop-problem and hilltop-fit and print ([`commands`], [`check`]), exit codes ([`exit`])
//! stop signals ([`signal`]) and `hilltop import` ([`import`], calling hilltop-osim). The libraries are `hilltop_problem` (problem files, solving,
//! simulation, writers) and `hilltop_fit` (fit files, fitting, statistics, reports).

pub mod check;
pub mod cli;
pub mod commands;
pub mod exit;
pub mod import;
pub mod signal;
