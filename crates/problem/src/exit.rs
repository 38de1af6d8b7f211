//! Exit codes of the `hilltop` binary (also recorded in `summary.json`) and the errors that map
//! to them.
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success (`solve`: converged, or the acceptable level was reached) |
//! | 1 | other error (cannot write outputs, internal error) |
//! | 2 | bad command line (unknown option, missing argument) |
//! | 3 | invalid input: problem file, model file, data or guess file |
//! | 4 | the solver did not converge (outputs written, marked `failed`) |
//! | 5 | interrupted by Ctrl-C (outputs written, marked `interrupted`) |

use crate::Diagnostic;

/// Success.
pub const SUCCESS: u8 = 0;
/// Other errors.
pub const OTHER: u8 = 1;
/// Command-line usage errors (clap's code).
pub const USAGE: u8 = 2;
/// Invalid input files.
pub const INPUT: u8 = 3;
/// Solver failure.
pub const SOLVER_FAILED: u8 = 4;
/// Interrupted by SIGINT.
pub const INTERRUPTED: u8 = 5;

/// An error with a known exit code.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Failure {
    /// Bad input (exit 3).
    #[error("{0}")]
    Input(Box<Diagnostic>),
    /// The solver stopped without converging (exit 4); the message says why and where the
    /// outputs are.
    #[error("{0}")]
    Solver(String),
    /// Ctrl-C (exit 5).
    #[error("{0}")]
    Interrupted(String),
}

impl Failure {
    /// The exit code.
    pub fn code(&self) -> u8 {
        match self {
            Failure::Input(_) => INPUT,
            Failure::Solver(_) => SOLVER_FAILED,
            Failure::Interrupted(_) => INTERRUPTED,
        }
    }
}

impl From<Diagnostic> for Failure {
    fn from(d: Diagnostic) -> Self {
        Failure::Input(Box::new(d))
    }
}
