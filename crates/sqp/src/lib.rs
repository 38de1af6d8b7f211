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
//! Sequential quadratic programming with a filter line search; each part of an iteration is
//! a module:
//! 1. **QP Hessian** ([`HessianStrategy`], `hessian.rs`). Default: the exact Lagrangian
//!    Hessian `H` made convex by the augmented-Lagrangian term of the equality rows,
//!    `P = H + rho J_E'W J_E` (`W` normalizes the rows): on the QP's feasible set the term
//!    `rho/2 ||c_E - t_E + J_E d||^2` vanishes, so the step is the exact-Hessian SQP step
//!    whenever `H` is positive definite on the null space of `J_E` (second-order
//!    sufficiency). The smallest working `rho` is found by sparse Cholesky tests (faer);
//!    where none works, a shift on the predicted bound-active variables only (exact while they
//!    stay at their bounds), then the block-clipped Hessian (NLPs with
//!    [`Nlp::hessian_blocks`]) or a uniform shift `delta I` (IPOPT's rules). NLPs with blocks
//!    use the block-clipped Hessian until the KKT error reaches
//!    [`SqpSettings::exact_hessian_tol`]: far from a solution the exact model's nearly flat
//!    directions give long, poor steps. Gauss-Newton and dense damped BFGS are options.
//! 2. **QP step** (`step.rs`): `min g'd + 1/2 d'Pd` subject to the linearized constraints
//!    `c_L <= c + J d <= c_U` and the bounds `x_L - x <= d <= x_U - x`. First by an active-set
//!    solve on the face the last QP predicted (primal-dual active-set passes, one sparse LDL'
//!    each, accepted only when every optimality condition of the QP holds), else by Clarabel
//!    (ZeroCone rows for equalities and fixed variables, NonnegativeCone rows for finite
//!    inequality sides and bounds; one solver built with the fixed patterns and refilled with
//!    `update_P/A/q/b`; tolerance tied to the KKT error). Its multipliers are corrected for the
//!    convexification (`rho` times the QP's row residual, the bound shift times the step), so
//!    they are the exact-Hessian QP's. Bounds enter as bounds on the step,
//!    so **every iterate satisfies the variable bounds**.
//! 3. **Inconsistent linearization**: when Clarabel reports the QP primal infeasible (usual
//!    far from feasibility: collocation guesses violate the dynamics by 1e2), the **interior
//!    step** (`interior.rs`) answers: one barrier Newton step on the linearized equalities
//!    (and violated inequality rows) with the bounds as a log barrier, `mu = 0.1`, cut by the
//!    fraction-to-boundary rule (Waechter & Biegler 2006, eq. 15), so no variable lands on a
//!    bound where the model may have lost the curvature it needs (a fiber at its length bound
//!    with a slack tendon). Only if its factorization fails: the feasibility QP
//!    `min 1/2 ||r||^2 + zeta/2 d'Dd` s.t. `c + J d - r` within the row bounds (a
//!    Levenberg-Marquardt step with Marquardt scaling, always feasible); if that cannot reduce
//!    the linearized violation much even at small damping, the QP with its targets moved to
//!    what it attains. Such steps must reduce the violation; the multipliers are then
//!    re-estimated by least squares. The next iteration tries the regular QP again (so the
//!    solver leaves this mode as soon as the linearization is consistent).
//! 4. **Globalization** (`linesearch.rs`, `filter.rs`): the line-search filter method of
//!    Waechter & Biegler (2006) on the pair (l1 violation, objective) of the scaled problem,
//!    with up to `max_soc` second-order corrections against the Maratos effect (cheap on the
//!    active-set path). NaN/Inf or an [`EvalError`] at a trial point is a rejection.
//! 5. **Restoration** (`restoration.rs`): below the filter's smallest step, Levenberg-Marquardt
//!    steps on `1/2 ||viol(c)||^2` with the bounds kept, until the filter accepts the point;
//!    if no step can reduce the violation, the status is `LocallyInfeasible`.
//! 6. **Termination** (`termination.rs`) on the scaled KKT error (IPOPT-style): with
//!    `s_d = max(100, (||lambda||_1 + ||z||_1)/(n+m)) / 100`,
//!    primal `= max_i viol_i(c)`, dual `= ||grad f + J'lambda + z||_inf / s_d`,
//!    complementarity `= max |multiplier * slack| / s_d` (a multiplier on a side without a
//!    bound counts with its own size); converged when all three are below
//!    `tol` (1e-6) and the unscaled violation is below `constr_viol_tol`. The QP multipliers
//!    are also tried as estimates at `x_k`. `Acceptable` after `acceptable_iter` iterations at
//!    `acceptable_tol`, or when the solve has to stop early at that level.
//! 7. **Scaling** (optional, on by default): objective and each constraint are scaled so the
//!    largest gradient entry at `x0` is at most 100 (IPOPT's gradient-based scaling). Without
//!    starting multipliers, the equality multipliers start at their least-squares estimate; a
//!    start that already meets the constraints to `tol` (a saved solution as the guess) also
//!    gets bound multipliers from the stationarity residual, kept only if they pass the KKT
//!    test (the solve then ends at iteration 0).
//!
//! ## Settings
//! [`SqpSettings`] (`Default`, `serde(default)`, [`SqpSettings::validate`]): tolerances, limits,
//! Hessian strategy, scaling, convexification, line search and QP (`qp_max_iter`, `qp_tol`,
//! `qp_adaptive_tol`, `qp_active_set`, `qp_linear_solver`) parameters. Observers ([`SqpObserver`], e.g. [`IterationPrinter`]) see every
//! iteration and can stop the solve; [`SqpSolver::set_cancel_flag`] takes an
//! `Arc<AtomicBool>` (Ctrl-C), checked every iteration and after every interior-point iteration
//! of a QP solve.
//!
//! ## Statuses
//! [`SqpStatus`]: `Converged`, `Acceptable`, `IterationLimit`, `TimeLimit`,
//! `LocallyInfeasible`, `QpFailure(clarabel status)`, `NumericalError`, `LineSearchFailure`,
//! `UserStop`. Every solution carries [`SqpStats`] (iterations, QP and interior-point
//! iterations, active-set solves, Cholesky tests, restorations, evaluation counts, time in
//! callbacks / QP solves / the rest) and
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

mod filter;
mod hessian;
mod interior;
mod linesearch;
pub mod nlp;
mod observer;
mod qp;
mod restoration;
mod settings;
mod solution;
mod solver;
mod sparse;
mod step;
mod termination;

pub use hessian::{convexify_block, jacobi_eigen};
pub use nlp::{CscPattern, EvalError, HessianBlock, Nlp};
pub use observer::{IterationInfo, IterationPrinter, SqpObserver};
pub use settings::{HessianStrategy, QpLinearSolver, ScalingMethod, SqpSettings};
pub use solution::{
    Diagnostics, KktResiduals, Multipliers, QpStatus, SqpError, SqpSolution, SqpStats, SqpStatus,
    ViolatedConstraint,
};
pub use solver::SqpSolver;
