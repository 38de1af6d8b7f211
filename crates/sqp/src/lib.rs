//! # hilltop-sqp: sparse SQP with Clarabel QP subproblems
//!
//! ## The problem
//! ```text
//!   min f(x)   s.t.   c_L <= c(x) <= c_U,   x_L <= x <= x_U
//! ```
//! given by an implementation of [`Nlp`]: dimensions, bounds (`c_L = c_U` makes an equality,
//! `+-inf` or magnitudes >= [`SqpSettings::infinity`] mean "no bound"), values, and sparse
//! first and second derivatives whose CSC patterns are asked for once.
//!
//! ## The algorithm
//! Sequential quadratic programming with an l1 exact-penalty merit function:
//! 1. **QP subproblem** at `x_k`: `min g'd + 1/2 d'Pd` subject to the linearized constraints
//!    `c_L <= c + J d <= c_U` and the bounds `x_L - x <= d <= x_U - x`, solved by Clarabel
//!    (ZeroCone rows for equalities and fixed variables, NonnegativeCone rows for every finite
//!    inequality side and bound). One Clarabel solver is built with the fixed patterns
//!    (explicit zeros kept; presolve and zero-dropping off; chordal decomposition only exists
//!    for PSD cones and is not compiled in) and refilled every iteration with
//!    `update_P/A/q/b`. Bounds enter as bounds on the step, so **every iterate satisfies the
//!    variable bounds** (trial points are also projected onto them).
//! 2. **Positive semidefinite P** ([`HessianStrategy`]): exact Hessian with block-wise eigenvalue
//!    clipping (when [`Nlp::hessian_blocks`] is given), exact Hessian plus an adaptive `delta I`
//!    (raised when the QP fails or the step fails the curvature test `d'Pd >= kappa d'd`,
//!    with a Gershgorin shift as a last resort; lowered by `regularization_decrease` each
//!    iteration), Gauss-Newton, or a dense damped (Powell) BFGS.
//!    **Default (`Auto`)**: block convexification when the NLP provides blocks, else exact
//!    with adaptive regularization. Blocks are PSD by construction at a cost of
//!    `sum k^3` per iteration and never need a QP re-solve; collocation NLPs naturally come as
//!    small blocks. Without blocks the exact Hessian keeps Newton-like local convergence when
//!    the QP is convex on its own and costs extra QP solves only where it is not.
//! 3. **Elastic mode**: if Clarabel reports the QP primal infeasible (inconsistent
//!    linearization), the solver switches to an l1-relaxed QP with slacks on every linearized
//!    constraint, weighted by the penalty `mu` (always feasible; it minimizes the merit
//!    model). `mu` is raised until the linearized violation drops by a tenth; if even the
//!    largest penalty cannot reduce it, the status is `LocallyInfeasible`. Once the
//!    linearization is consistent the regular QP is used again.
//! 4. **Globalization**: backtracking Armijo line search on `phi = f + mu * ||viol(c)||_1`
//!    (scaled problem) with the penalty update `mu >= max(||lambda_QP||_inf,
//!    (g'd + d'Pd/2) / ((1 - 0.1) (theta - theta_lin)))` (Nocedal & Wright, eq. 18.36); one
//!    second-order correction (a QP with `b` shifted by `c(x+d) - c(x) - J d`) when the full step
//!    is rejected, against the Maratos effect; NaN/Inf or an [`EvalError`] at a trial point
//!    counts as an infinite merit (backtrack). After a failed line search the regularization
//!    is raised (or BFGS reset) and the iteration repeated.
//! 5. **Termination** on the scaled KKT error (IPOPT-style): with
//!    `s_d = max(100, (||lambda||_1 + ||z||_1)/(n+m)) / 100`,
//!    primal `= max_i viol_i(c)`, dual `= ||grad f + J'lambda + z||_inf / s_d`,
//!    complementarity `= max |multiplier * slack| / s_d`; converged when all three are below
//!    `tol` (1e-6) and the unscaled violation is below `constr_viol_tol`. The QP multipliers
//!    are also tried as estimates at `x_k`. `Acceptable` after `acceptable_iter` iterations at
//!    `acceptable_tol`, or when the solve has to stop early at that level.
//! 6. **Scaling** (optional, on by default): objective and each constraint are scaled so the
//!    largest gradient entry at `x0` is at most 100 (IPOPT's gradient-based scaling).
//!
//! ## Settings
//! [`SqpSettings`] (`Default`, `serde(default)`, [`SqpSettings::validate`]): tolerances, limits,
//! Hessian strategy, scaling, regularization, penalty, line search and Clarabel (`qp_max_iter`,
//! `qp_tol`) parameters. Observers ([`SqpObserver`], e.g. [`IterationPrinter`]) see every
//! iteration and can stop the solve; [`SqpSolver::set_cancel_flag`] takes an
//! `Arc<AtomicBool>` (Ctrl-C).
//!
//! ## Statuses
//! [`SqpStatus`]: `Converged`, `Acceptable`, `IterationLimit`, `TimeLimit`,
//! `LocallyInfeasible`, `QpFailure(clarabel status)`, `NumericalError`, `LineSearchFailure`,
//! `UserStop`. Every solution carries [`SqpStats`] (iterations, QP and interior-point
//! iterations, factorizations, evaluation counts, time in callbacks / Clarabel / the rest) and
//! [`Diagnostics`] (most violated constraints by [`Nlp::constraint_name`], last QP status, a
//! message).
//!
//! ## Example
//! ```
//! use hilltop_sqp::{CscPattern, EvalError, Nlp, SqpSettings, SqpSolver, SqpStatus};
//!
//! /// min (x0 - 1)^2 + (x1 - 2)^2  s.t.  x0 + x1 = 1  (solution (0, 1), lambda = 2).
//! struct Tiny;
//! impl Nlp for Tiny {
//!     fn num_variables(&self) -> usize { 2 }
//!     fn num_constraints(&self) -> usize { 1 }
//!     fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) {
//!         l.fill(f64::NEG_INFINITY);
//!         u.fill(f64::INFINITY);
//!     }
//!     fn constraint_bounds(&self, l: &mut [f64], u: &mut [f64]) { l[0] = 1.0; u[0] = 1.0; }
//!     fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
//!         Ok((x[0] - 1.0).powi(2) + (x[1] - 2.0).powi(2))
//!     }
//!     fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
//!         g[0] = 2.0 * (x[0] - 1.0);
//!         g[1] = 2.0 * (x[1] - 2.0);
//!         Ok(())
//!     }
//!     fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> Result<(), EvalError> {
//!         c[0] = x[0] + x[1];
//!         Ok(())
//!     }
//!     fn jacobian_pattern(&self) -> CscPattern { CscPattern::from_entries(1, 2, &[(0, 0), (0, 1)]) }
//!     fn jacobian_values(&mut self, _x: &[f64], v: &mut [f64]) -> Result<(), EvalError> {
//!         v.fill(1.0);
//!         Ok(())
//!     }
//!     fn hessian_pattern(&self) -> CscPattern { CscPattern::from_entries(2, 2, &[(0, 0), (1, 1)]) }
//!     fn hessian_values(&mut self, _x: &[f64], sigma: f64, _l: &[f64], v: &mut [f64])
//!         -> Result<(), EvalError> {
//!         v.fill(2.0 * sigma);
//!         Ok(())
//!     }
//! }
//!
//! let mut solver = SqpSolver::new(Tiny, SqpSettings::default()).unwrap();
//! let sol = solver.solve(&[5.0, 5.0], None).unwrap();
//! assert_eq!(sol.status, SqpStatus::Converged);
//! assert!((sol.x[0] - 0.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6);
//! assert!((sol.lambda[0] - 2.0).abs() < 1e-6);
//! ```
#![warn(missing_docs)]
// Index loops mirror the math in this numeric code; `!(a > b)` is used on purpose to treat NaN
// as failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod hessian;
pub mod nlp;
mod observer;
mod qp;
mod settings;
mod solution;
mod solver;

pub use hessian::{convexify_block, jacobi_eigen};
pub use nlp::{CscPattern, EvalError, HessianBlock, Nlp};
pub use observer::{IterationInfo, IterationPrinter, SqpObserver};
pub use settings::{HessianStrategy, QpLinearSolver, ScalingMethod, SqpSettings};
pub use solution::{
    Diagnostics, KktResiduals, Multipliers, QpStatus, SqpError, SqpSolution, SqpStats, SqpStatus,
    ViolatedConstraint,
};
pub use solver::SqpSolver;
