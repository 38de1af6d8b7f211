//! Solver settings ([`SqpSettings`]) with defaults, serde support and validation.

use serde::{Deserialize, Serialize};

use crate::SqpError;

/// How the QP Hessian `P` (which Clarabel needs positive semidefinite) is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum HessianStrategy {
    /// [`HessianStrategy::ExactAugmented`].
    #[default]
    Auto,
    /// Exact Lagrangian Hessian `H` plus the augmented-Lagrangian term `rho J_E' J_E` of the
    /// equality rows (and fixed variables), plus `delta I` only if no `rho` makes it positive
    /// definite (sparse Cholesky test). On the QP's feasible set `rho/2 ||c_E + J_E d||^2`
    /// vanishes, so the step is the exact-Hessian SQP step whenever `H` is positive definite on
    /// the null space of `J_E` (second-order sufficiency); locally quadratic convergence.
    ExactAugmented,
    /// Exact Hessian plus `delta I`, `delta` the smallest shift that passes the Cholesky test
    /// (IPOPT-like rules). Exact only where `H` itself is positive definite.
    ExactRegularized,
    /// Exact Hessian assembled from the NLP's dense blocks, each made positive definite by
    /// clipping its eigenvalues at a floor (always PSD; no re-solves needed; converges
    /// linearly where the clipping removes curvature the solution needs).
    BlockConvexified,
    /// The NLP's Gauss-Newton approximation of the objective Hessian (least squares),
    /// constraint curvature left out.
    GaussNewton,
    /// Dense damped (Powell) BFGS on the Lagrangian; for small problems only.
    DampedBfgs,
}

/// Scaling of objective and constraints, computed once at the starting point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ScalingMethod {
    /// No scaling.
    None,
    /// IPOPT-style: each function is scaled down so that its largest gradient entry at `x0`
    /// is at most [`SqpSettings::scaling_max_gradient`] (never scaled up).
    #[default]
    GradientBased,
}

/// Sparse LDL' factorization Clarabel uses for the QP's KKT system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum QpLinearSolver {
    /// Chosen by Clarabel from the KKT matrix's fill: QDLDL when the factor is sparse
    /// (flops / nonzeros of L below 40), faer's supernodal LDL' when dense blocks make it
    /// pay (the gait2d KKT systems: 1.6-2.4x faster per interior-point iteration).
    #[default]
    Auto,
    /// QDLDL: simplicial (column by column) LDL'.
    Qdldl,
    /// faer's sparse LDL' (supernodal where the fill makes it pay), single-threaded.
    Faer,
}

/// Settings of the SQP solver. All tolerances refer to the scaled problem unless said otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SqpSettings {
    /// Convergence tolerance on the scaled KKT error (max of primal infeasibility,
    /// stationarity, complementarity; see the crate docs).
    pub tol: f64,
    /// Largest unscaled constraint violation accepted at convergence. Tighter than IPOPT's 1e-4:
    /// near the solution the SQP's primal error falls quadratically, so it costs at most one
    /// iteration, and users read the violation unscaled.
    pub constr_viol_tol: f64,
    /// "Acceptable" KKT level: reached for [`Self::acceptable_iter`] consecutive iterations,
    /// or when the solver has to stop early, the status is `Acceptable`.
    pub acceptable_tol: f64,
    /// Unscaled constraint violation accepted at the acceptable level.
    pub acceptable_constr_viol_tol: f64,
    /// Consecutive acceptable iterations that end the solve (0 disables this stop).
    pub acceptable_iter: usize,
    /// Maximum number of SQP (outer) iterations, restoration iterations included.
    pub max_iter: usize,
    /// Wall-clock limit in seconds (`None`: no limit).
    pub time_limit: Option<f64>,
    /// Hessian strategy; see [`HessianStrategy`].
    pub hessian: HessianStrategy,
    /// Objective and constraint scaling.
    pub scaling: ScalingMethod,
    /// Largest gradient entry after gradient-based scaling (IPOPT: 100).
    pub scaling_max_gradient: f64,
    /// Smallest scaling factor gradient-based scaling may use.
    pub scaling_min_factor: f64,
    /// Bounds with magnitude at or above this are infinite.
    pub infinity: f64,
    /// Eigenvalue floor for block convexification (relative to `max(1, largest |eigenvalue|)`).
    pub eigenvalue_floor: f64,
    /// First augmentation weight `rho` tried by [`HessianStrategy::ExactAugmented`], relative to
    /// `max|H_ij| / max diag(J_E' J_E)`.
    pub augmentation_init: f64,
    /// Largest relative `rho` before a shift `delta` is added instead.
    pub augmentation_max: f64,
    /// NLPs with Hessian blocks ([`crate::Nlp::hessian_blocks`]): the exact Hessian is used
    /// once the scaled KKT error has fallen below this (before, the block-clipped one: far
    /// from a solution the exact model's nearly flat directions give long, poor steps).
    /// Without blocks the exact Hessian is used from the start.
    pub exact_hessian_tol: f64,
    /// First nonzero Hessian shift `delta` tried (IPOPT's `first_hessian_perturbation`).
    pub regularization_init: f64,
    /// Smallest nonzero `delta`; below it the next iteration starts at zero.
    pub regularization_min: f64,
    /// Largest `delta` before the QP is declared failed.
    pub regularization_max: f64,
    /// Factor by which `delta` grows when the Cholesky test fails.
    pub regularization_increase: f64,
    /// Factor applied to the last `delta` as first trial in the next iteration.
    pub regularization_decrease: f64,
    /// Largest problem (variables) for which [`HessianStrategy::DampedBfgs`] is allowed.
    pub bfgs_max_variables: usize,
    /// Armijo constant of the filter line search's f-type steps (0 < eta < 0.5).
    pub armijo: f64,
    /// Backtracking factor of the line search (0 < factor < 1).
    pub backtrack: f64,
    /// Smallest step length; below the filter's own minimum step (or this) the feasibility
    /// restoration phase starts.
    pub min_step: f64,
    /// Second-order corrections (against the Maratos effect) when a full step is rejected.
    pub second_order_correction: bool,
    /// Most second-order corrections per iteration.
    pub max_soc: usize,
    /// Iteration limit of one call of the feasibility restoration phase.
    pub restoration_max_iter: usize,
    /// Clarabel's iteration limit per QP.
    pub qp_max_iter: u32,
    /// Clarabel's tightest gap and feasibility tolerance (absolute and relative) per QP.
    pub qp_tol: f64,
    /// Inexact QP solves: the QP tolerance follows the current KKT error
    /// (`clamp(1e-3 * kkt, qp_tol, 1e-6)`), exact near the solution. Tighter than the KKT
    /// error so that the QP's active set is clean (a loose interior-point solution leaves
    /// variables a hair off their bounds with nonzero multipliers).
    pub qp_adaptive_tol: bool,
    /// Active-set warm start: the QP is first solved on the previous QP's active set by one
    /// sparse LDL' solve, accepted only if it satisfies every optimality condition of the QP
    /// (bounds, inequality rows, multiplier signs); otherwise Clarabel solves it.
    pub qp_active_set: bool,
    /// Clarabel's sparse LDL' factorization of the QP KKT system.
    pub qp_linear_solver: QpLinearSolver,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            tol: 1e-6,
            constr_viol_tol: 1e-6,
            acceptable_tol: 1e-4,
            acceptable_constr_viol_tol: 1e-2,
            acceptable_iter: 15,
            max_iter: 500,
            time_limit: None,
            hessian: HessianStrategy::Auto,
            scaling: ScalingMethod::GradientBased,
            scaling_max_gradient: 100.0,
            scaling_min_factor: 1e-8,
            infinity: 1e20,
            eigenvalue_floor: 1e-8,
            augmentation_init: 1e-2,
            augmentation_max: 1e4,
            exact_hessian_tol: 1e-2,
            regularization_init: 1e-4,
            regularization_min: 1e-20,
            regularization_max: 1e20,
            regularization_increase: 8.0,
            regularization_decrease: 1.0 / 3.0,
            bfgs_max_variables: 500,
            armijo: 1e-4,
            backtrack: 0.5,
            min_step: 1e-12,
            second_order_correction: true,
            max_soc: 2,
            restoration_max_iter: 300,
            qp_max_iter: 100,
            qp_tol: 1e-9,
            qp_adaptive_tol: true,
            qp_active_set: true,
            qp_linear_solver: QpLinearSolver::Auto,
        }
    }
}

impl SqpSettings {
    /// Checks every field; the error names the field, its value and what is expected.
    pub fn validate(&self) -> Result<(), SqpError> {
        fn bad(field: &'static str, value: f64, expected: &'static str) -> SqpError {
            SqpError::InvalidSettings {
                field,
                value: value.to_string(),
                expected,
            }
        }
        let positive = [
            ("tol", self.tol),
            ("constr_viol_tol", self.constr_viol_tol),
            ("acceptable_tol", self.acceptable_tol),
            (
                "acceptable_constr_viol_tol",
                self.acceptable_constr_viol_tol,
            ),
            ("scaling_max_gradient", self.scaling_max_gradient),
            ("scaling_min_factor", self.scaling_min_factor),
            ("infinity", self.infinity),
            ("eigenvalue_floor", self.eigenvalue_floor),
            ("augmentation_init", self.augmentation_init),
            ("augmentation_max", self.augmentation_max),
            ("exact_hessian_tol", self.exact_hessian_tol),
            ("regularization_init", self.regularization_init),
            ("regularization_min", self.regularization_min),
            ("regularization_max", self.regularization_max),
            ("min_step", self.min_step),
            ("qp_tol", self.qp_tol),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, v, "a finite number > 0"));
            }
        }
        if self.acceptable_tol < self.tol {
            return Err(bad("acceptable_tol", self.acceptable_tol, "a value >= tol"));
        }
        if self.scaling_min_factor > 1.0 {
            return Err(bad(
                "scaling_min_factor",
                self.scaling_min_factor,
                "a value <= 1",
            ));
        }
        if self.augmentation_init > self.augmentation_max {
            return Err(bad(
                "augmentation_init",
                self.augmentation_init,
                "a value <= augmentation_max",
            ));
        }
        if self.regularization_min > self.regularization_init
            || self.regularization_init > self.regularization_max
        {
            return Err(bad(
                "regularization_init",
                self.regularization_init,
                "regularization_min <= regularization_init <= regularization_max",
            ));
        }
        if !(self.regularization_increase.is_finite() && self.regularization_increase > 1.0) {
            return Err(bad(
                "regularization_increase",
                self.regularization_increase,
                "a finite number > 1",
            ));
        }
        if !(self.regularization_decrease > 0.0 && self.regularization_decrease < 1.0) {
            return Err(bad(
                "regularization_decrease",
                self.regularization_decrease,
                "a number in (0, 1)",
            ));
        }
        if !(self.armijo > 0.0 && self.armijo < 0.5) {
            return Err(bad("armijo", self.armijo, "a number in (0, 0.5)"));
        }
        if !(self.backtrack > 0.0 && self.backtrack < 1.0) {
            return Err(bad("backtrack", self.backtrack, "a number in (0, 1)"));
        }
        if self.min_step >= 1.0 {
            return Err(bad("min_step", self.min_step, "a number in (0, 1)"));
        }
        if self.max_iter == 0 {
            return Err(bad("max_iter", 0.0, "at least 1"));
        }
        if self.qp_max_iter == 0 {
            return Err(bad("qp_max_iter", 0.0, "at least 1"));
        }
        if let Some(t) = self.time_limit
            && (t <= 0.0 || t.is_nan())
        {
            return Err(bad(
                "time_limit",
                t,
                "a number of seconds > 0 (or no limit)",
            ));
        }
        Ok(())
    }
}
