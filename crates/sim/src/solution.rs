//! What a solver call returns: how it ended ([`Status`]), what it cost ([`Stats`]) and the
//! trajectory ([`Solution`]).

use serde::Serialize;

use crate::RhsError;

/// How an integration ended. Everything except `Success` carries the time reached and a
/// diagnosis; the trajectory up to that time is still returned.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[non_exhaustive]
pub enum Status {
    /// Reached `t_end`.
    Success,
    /// `max_steps` attempted steps were not enough.
    MaxSteps {
        /// Time reached (s).
        t: f64,
        /// The limit that was hit.
        max_steps: usize,
    },
    /// The error control asked for a step below `h_min` or 10·eps·|t|: a singularity, or
    /// tolerances too tight for double precision.
    StepSizeTooSmall {
        /// Time reached (s).
        t: f64,
        /// The step that was asked for (s).
        h: f64,
    },
    /// The simplified Newton iteration of the implicit method kept failing (diverging or too
    /// slow) as the step was reduced.
    NewtonFailure {
        /// Time reached (s).
        t: f64,
        /// Last step tried (s).
        h: f64,
    },
    /// The Newton matrix was repeatedly singular.
    SingularMatrix {
        /// Time reached (s).
        t: f64,
        /// Last step tried (s).
        h: f64,
    },
    /// The right-hand side (or Jacobian) kept returning NaN or infinity, even with smaller steps,
    /// or returned one at an accepted state.
    NonFinite {
        /// Time reached (s).
        t: f64,
        /// First non-finite component seen.
        component: usize,
    },
    /// The right-hand side (or Jacobian) returned an error, even with smaller steps, or at an
    /// accepted state.
    RhsError {
        /// Time reached (s).
        t: f64,
        /// The system's diagnosis.
        error: RhsError,
    },
}

impl Status {
    /// True for [`Status::Success`].
    pub fn is_success(&self) -> bool {
        matches!(self, Status::Success)
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Status::Success => write!(f, "success"),
            Status::MaxSteps { t, max_steps } => {
                write!(
                    f,
                    "stopped at t = {t}: {max_steps} steps were not enough (raise max_steps)"
                )
            }
            Status::StepSizeTooSmall { t, h } => write!(
                f,
                "stopped at t = {t}: step size {h:e} too small (singularity, or tolerances too tight)"
            ),
            Status::NewtonFailure { t, h } => write!(
                f,
                "stopped at t = {t}: Newton iteration failed repeatedly down to step {h:e}"
            ),
            Status::SingularMatrix { t, h } => {
                write!(
                    f,
                    "stopped at t = {t}: Newton matrix repeatedly singular (step {h:e})"
                )
            }
            Status::NonFinite { t, component } => write!(
                f,
                "stopped at t = {t}: right-hand side gave NaN/Inf (component {component}) even with smaller steps"
            ),
            Status::RhsError { t, error } => {
                write!(f, "stopped at t = {t}: right-hand side failed: {error}")
            }
        }
    }
}

/// Work counters of one solver call.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Stats {
    /// Attempted steps (accepted + rejected).
    pub steps: usize,
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps (error test, Newton failure, non-finite values or rhs errors).
    pub rejected: usize,
    /// Evaluations of the right-hand side (including those of finite-difference Jacobians).
    pub rhs_evals: usize,
    /// Jacobian evaluations (analytic, AD or finite differences).
    pub jacobian_evals: usize,
    /// LU decompositions (each is one real and one complex factorization for Radau5).
    pub lu_decompositions: usize,
    /// Simplified-Newton iterations.
    pub newton_iterations: usize,
    /// Rejections caused by non-finite values or rhs errors (a subset of `rejected`).
    pub retries: usize,
    /// Restarts at stops (segments after the first).
    pub restarts: usize,
}

/// Which states a call records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Output<'a> {
    /// t0 and every accepted step.
    Steps,
    /// Dense output at these times: non-decreasing, within [t0, t_end].
    Times(&'a [f64]),
    /// Only the final state ([`Solution::y_final`]).
    Final,
}

/// The result of a solver call.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Solution {
    /// How the integration ended.
    pub status: Status,
    /// Work counters.
    pub stats: Stats,
    /// Output times (s), as requested by [`Output`]; on failure only those reached.
    pub t: Vec<f64>,
    /// States at `t`, one vector of length n per time.
    pub y: Vec<Vec<f64>>,
    /// Time reached (s): `t_end` on success.
    pub t_final: f64,
    /// State at `t_final`.
    pub y_final: Vec<f64>,
    /// Step size the controller proposed last (s): a good `h_init` for a continuation call.
    pub h_next: f64,
}
