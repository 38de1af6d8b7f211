//! Errors of problem construction and transcription.

/// What was wrong with a model, problem or guess (evaluation and solver outcomes are statuses,
/// not errors).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CollocationError {
    /// A model is inconsistent (e.g. a term reads a state that does not exist).
    #[error("model '{model}': {reason}")]
    InvalidModel {
        /// Model name.
        model: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// A problem (phase, goal, constraint, bound) is inconsistent.
    #[error("problem '{problem}': {reason}")]
    InvalidProblem {
        /// Problem or phase name.
        problem: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// A name did not match any variable of the given kind.
    #[error("unknown {kind} '{name}' in '{owner}'; expected one of: {available}")]
    UnknownName {
        /// "state", "control", "parameter", "residual".
        kind: &'static str,
        /// The name asked for.
        name: String,
        /// Model or phase name.
        owner: String,
        /// The names that exist, comma separated.
        available: String,
    },
    /// A term has more varying inputs than the largest static dual size.
    #[error(
        "term '{term}' has {directions} derivative directions at one node; at most {max} are \
         supported: split it into smaller terms"
    )]
    TooManyDirections {
        /// Term name.
        term: String,
        /// Number of directions it needs.
        directions: usize,
        /// [`crate::term::MAX_DIRECTIONS`].
        max: usize,
    },
    /// A guess or trajectory does not fit the problem.
    #[error("initial guess: {0}")]
    InvalidGuess(String),
    /// The solver could not be set up.
    #[error("solver setup failed: {0}")]
    Solver(String),
    /// The cancel flag was set while the problem was being transcribed
    /// ([`crate::CollocationNlp::new_cancellable`]).
    #[error("cancelled during transcription")]
    Cancelled,
}

pub(crate) fn invalid_problem(problem: &str, reason: impl Into<String>) -> CollocationError {
    CollocationError::InvalidProblem {
        problem: problem.to_string(),
        reason: reason.into(),
    }
}

pub(crate) fn invalid_model(model: &str, reason: impl Into<String>) -> CollocationError {
    CollocationError::InvalidModel {
        model: model.to_string(),
        reason: reason.into(),
    }
}
