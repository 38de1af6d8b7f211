//! What a solve returns: [`SqpSolution`], [`SqpStatus`], [`SqpStats`], [`Diagnostics`], and
//! the setup error [`SqpError`].

use std::time::Duration;

/// Clarabel's status of a QP subproblem (re-exported so callers can match on it).
pub use clarabel::solver::SolverStatus as QpStatus;

/// Why the solver could not be set up or started (bad input). How a solve *ended* is never an
/// error: it is [`SqpSolution::status`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SqpError {
    /// A settings field is out of range.
    #[error("invalid setting `{field}` = {value}: expected {expected}")]
    InvalidSettings {
        /// Field name.
        field: &'static str,
        /// The offending value.
        value: String,
        /// What would have been accepted.
        expected: &'static str,
    },
    /// The NLP's description is inconsistent (dimensions, patterns, bounds).
    #[error("invalid problem: {0}")]
    InvalidProblem(String),
    /// A vector passed to `solve` has the wrong length or non-finite entries.
    #[error("invalid input `{what}`: {reason}")]
    InvalidInput {
        /// Which argument.
        what: &'static str,
        /// What was wrong with it.
        reason: String,
    },
    /// The Hessian strategy needs something the NLP does not provide.
    #[error("Hessian strategy {strategy} unavailable: {reason}")]
    StrategyUnavailable {
        /// The requested strategy.
        strategy: &'static str,
        /// Why it cannot be used.
        reason: String,
    },
    /// Clarabel refused the QP data at setup.
    #[error("Clarabel setup failed: {0}")]
    QpSetup(String),
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SqpStatus {
    /// Scaled KKT error below `tol` and unscaled violation below `constr_viol_tol`.
    Converged,
    /// Only the acceptable level was reached (see `SqpSettings::acceptable_tol`).
    Acceptable,
    /// `max_iter` outer iterations done.
    IterationLimit,
    /// `time_limit` exceeded.
    TimeLimit,
    /// Converged to a point that minimizes the constraint violation but is infeasible: the
    /// restoration phase finds no step that reduces the least-squares violation.
    LocallyInfeasible,
    /// The QP subproblem failed even after rebuilding and Hessian shifts.
    QpFailure(QpStatus),
    /// NaN/Inf or an [`crate::EvalError`] that backtracking could not avoid (e.g. at `x0`).
    NumericalError,
    /// Neither the line search nor the restoration phase found an acceptable point.
    LineSearchFailure,
    /// The observer or the cancel flag asked to stop.
    UserStop,
}

impl SqpStatus {
    /// `Converged` or `Acceptable`.
    pub fn is_success(&self) -> bool {
        matches!(self, SqpStatus::Converged | SqpStatus::Acceptable)
    }
}

/// Counters and timings of one solve.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SqpStats {
    /// SQP (outer) iterations taken.
    pub iterations: usize,
    /// QP subproblems solved (including re-solves, second-order corrections).
    pub qp_solves: usize,
    /// Interior-point iterations summed over all QPs.
    pub qp_iterations: usize,
    /// Times Clarabel solvers were built (setup with symbolic factorization).
    pub qp_setups: usize,
    /// Objective evaluations.
    pub objective_evals: usize,
    /// Gradient evaluations.
    pub gradient_evals: usize,
    /// Constraint evaluations.
    pub constraint_evals: usize,
    /// Jacobian evaluations.
    pub jacobian_evals: usize,
    /// Hessian evaluations (exact, block or Gauss-Newton).
    pub hessian_evals: usize,
    /// Second-order corrections tried.
    pub soc_tried: usize,
    /// Second-order corrections accepted.
    pub soc_accepted: usize,
    /// Sparse Cholesky factorizations of the QP Hessian (convexity tests).
    pub hessian_factorizations: usize,
    /// QPs solved on the predicted active set (one LDL' each, no Clarabel call).
    pub active_set_solves: usize,
    /// LDL' factorizations of the active-set KKT matrix pattern (active-set solves and interior
    /// steps, accepted or not).
    pub active_set_factorizations: usize,
    /// QPs Clarabel reported infeasible (each answered by an interior step, or relaxed by the
    /// feasibility QP when that fails).
    pub infeasible_qps: usize,
    /// Interior (barrier Newton) steps taken for inconsistent QPs ([`crate`] docs).
    pub interior_steps: usize,
    /// Times the feasibility restoration phase was entered.
    pub restorations: usize,
    /// Iterations spent in restoration (included in `iterations`).
    pub restoration_iterations: usize,
    /// Time in NLP callbacks.
    pub eval_time: Duration,
    /// Time in Clarabel (setup, updates and solves).
    pub qp_time: Duration,
    /// Total wall time of `solve`.
    pub total_time: Duration,
}

impl SqpStats {
    /// Time neither in callbacks nor in Clarabel (the SQP's own linear algebra).
    pub fn other_time(&self) -> Duration {
        self.total_time
            .saturating_sub(self.eval_time + self.qp_time)
    }
}

/// A constraint and how much it is violated (unscaled), for diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub struct ViolatedConstraint {
    /// Row index.
    pub index: usize,
    /// [`crate::Nlp::constraint_name`].
    pub name: String,
    /// c_i(x).
    pub value: f64,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Distance to [lower, upper].
    pub violation: f64,
}

/// Extra information, filled on every solve; most useful when it failed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Diagnostics {
    /// The most violated constraints at the returned point (largest first, at most 10).
    pub most_violated: Vec<ViolatedConstraint>,
    /// Status of the last QP solved.
    pub last_qp_status: Option<QpStatus>,
    /// A sentence on why the solve stopped.
    pub message: String,
}

/// Scaled KKT residuals at the returned point (see the crate docs for the definitions).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct KktResiduals {
    /// Max constraint violation of the scaled problem.
    pub primal: f64,
    /// Scaled stationarity `||grad f + J' lambda + z||_inf / s_d`.
    pub dual: f64,
    /// Scaled complementarity.
    pub complementarity: f64,
    /// Max of the three.
    pub overall: f64,
    /// Unscaled max constraint violation.
    pub constraint_violation: f64,
}

/// Result of [`crate::SqpSolver::solve`].
///
/// Multiplier convention: the Lagrangian is `f + lambda' c + z' x`, so at a solution
/// `grad f + J' lambda + z = 0`; `lambda_i > 0` where the upper bound of `c_i` is active and
/// `< 0` at an active lower bound (equalities: either sign); likewise `z_j` for the bounds of `x_j`.
#[derive(Debug, Clone, PartialEq)]
pub struct SqpSolution {
    /// Final primal point (always within the variable bounds).
    pub x: Vec<f64>,
    /// Constraint multipliers (length m).
    pub lambda: Vec<f64>,
    /// Variable-bound multipliers (length n), signed as described above.
    pub bound_multipliers: Vec<f64>,
    /// f(x) (unscaled).
    pub objective: f64,
    /// Objective scaling factor used (the solver minimized `objective_scale * f`).
    pub objective_scale: f64,
    /// Constraint scaling factors used (row i was `constraint_scale[i] * c_i`).
    pub constraint_scale: Vec<f64>,
    /// How the solve ended.
    pub status: SqpStatus,
    /// Residuals at `x`.
    pub kkt: KktResiduals,
    /// Counters and timings.
    pub stats: SqpStats,
    /// Why it stopped, most violated constraints, QP status.
    pub diagnostics: Diagnostics,
}

/// Optional starting multipliers for [`crate::SqpSolver::solve`] (same convention as
/// [`SqpSolution`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Multipliers {
    /// Constraint multipliers, length m.
    pub lambda: Vec<f64>,
    /// Bound multipliers, length n (empty: zeros).
    pub bound_multipliers: Vec<f64>,
}
