//! Errors: bad input to a solver call or an interpolator ([`SimError`]), and the error a
//! right-hand side may return ([`RhsError`]).
//!
//! How an integration *ended* (success, step size too small, Newton failure, ...) is not an
//! error but data: see [`crate::Status`].

/// Invalid input: settings, initial state, time span, output times, stops or sampled data.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A settings field is out of range.
    #[error("invalid setting `{field}`: {found} (expected {expected})")]
    InvalidSetting {
        /// Field name as written in a settings file.
        field: &'static str,
        /// What is accepted.
        expected: &'static str,
        /// The offending value.
        found: String,
    },
    /// A vector has the wrong length for the system.
    #[error("`{what}` has length {found}, expected {expected}")]
    DimensionMismatch {
        /// Which vector.
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Actual length.
        found: usize,
    },
    /// The time span, output times, stops or initial state are unusable.
    #[error("invalid {what}: {reason}")]
    InvalidInput {
        /// Which input (`t0`, `t_end`, `y0`, `output times`, `tstops`, ...).
        what: &'static str,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// A sampled signal ([`crate::Interpolated`]) is malformed.
    #[error("invalid sampled signal: {0}")]
    InvalidSignal(String),
    /// A sampled signal was evaluated outside its time range with
    /// [`crate::Extrapolation::Error`].
    #[error("time {t} is outside the signal's range [{start}, {end}]")]
    OutOfRange {
        /// Requested time (s).
        t: f64,
        /// First sample time (s).
        start: f64,
        /// Last sample time (s).
        end: f64,
    },
}

/// Error returned by a right-hand side that cannot be evaluated at the given state, e.g. a
/// muscle whose tendon force exceeds what any contraction velocity can balance.
///
/// During a trial step the integrator treats it like a non-finite result: it rejects the step
/// and retries with a smaller one (stage states are not solution states). If it persists, or if
/// it happens at an accepted state, integration ends with [`crate::Status::RhsError`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error, serde::Serialize)]
#[error("{message}")]
pub struct RhsError {
    /// Human-readable diagnosis.
    pub message: String,
}

impl RhsError {
    /// An error with the given diagnosis.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
        }
    }

    /// Wraps any error (its `Display` text becomes the message).
    pub fn from_error(error: &dyn std::error::Error) -> Self {
        Self::new(error.to_string())
    }
}
