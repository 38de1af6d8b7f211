//! Solver settings ([`SqpSettings`]) with defaults, serde support and validation.

use serde::{Deserialize, Serialize};

use crate::SqpError;

/// How the QP Hessian `P` (which Clarabel needs positive semidefinite) is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum HessianStrategy {
    /// [`HessianStrategy::BlockConvexified`] when the NLP describes its Hessian as blocks
    /// ([`crate::Nlp::hessian_blocks`]), otherwise [`HessianStrategy::ExactRegularized`].
    #[default]
    Auto,
    /// Exact Lagrangian Hessian plus `delta * I`; `delta` is raised when the QP fails or the
    /// step shows too little curvature (`d' P d < kappa * d' d`), and lowered again afterwards.
    ExactRegularized,
    /// Exact Hessian assembled from the NLP's dense blocks, each made positive definite by
    /// clipping its eigenvalues at a floor (always PSD; no re-solves needed).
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

/// Sparse LDL factorization Clarabel uses for the QP's KKT system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum QpLinearSolver {
    /// QDLDL: simplicial (column by column) LDL'; cheap for small, very sparse KKT systems.
    #[default]
    Qdldl,
    /// faer's sparse LDL': supernodal (dense-block kernels) when the fill makes it pay,
    /// so faster on KKT systems with dense per-node blocks (gait2d: 1.5x per Clarabel
    /// iteration at 25 intervals, 2.4x at 50). Runs single-threaded. Not the default: HS078
    /// ends in a QP `NumericalError` with it (QDLDL solves it).
    Faer,
}

/// Settings of the SQP solver. All tolerances refer to the scaled problem unless said otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SqpSettings {
    /// Convergence tolerance on the scaled KKT error (max of primal infeasibility,
    /// stationarity, complementarity; see the crate docs).
    pub tol: f64,
    /// Largest unscaled constraint violation accepted at convergence.
    pub constr_viol_tol: f64,
    /// "Acceptable" KKT level: reached for [`Self::acceptable_iter`] consecutive iterations,
    /// or when the solver has to stop early, the status is `Acceptable`.
    pub acceptable_tol: f64,
    /// Unscaled constraint violation accepted at the acceptable level.
    pub acceptable_constr_viol_tol: f64,
    /// Consecutive acceptable iterations that end the solve (0 disables this stop).
    pub acceptable_iter: usize,
    /// Maximum number of SQP (outer) iterations.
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
    /// First nonzero Hessian regularization `delta` tried.
    pub regularization_init: f64,
    /// Smallest nonzero `delta`; below it the next iteration starts at zero.
    pub regularization_min: f64,
    /// Largest `delta` before the QP is declared failed.
    pub regularization_max: f64,
    /// Factor by which `delta` grows on a failed QP or curvature test.
    pub regularization_increase: f64,
    /// Factor applied to the last `delta` as first trial in the next iteration.
    pub regularization_decrease: f64,
    /// Curvature test of [`HessianStrategy::ExactRegularized`]: require `d'Pd >= kappa d'd`.
    pub curvature_threshold: f64,
    /// Largest problem (variables) for which [`HessianStrategy::DampedBfgs`] is allowed.
    pub bfgs_max_variables: usize,
    /// Initial l1 penalty parameter of the merit function (scaled problem).
    pub penalty_init: f64,
    /// Largest l1 penalty (and elastic weight) before the problem is declared locally infeasible.
    pub penalty_max: f64,
    /// Armijo sufficient-decrease constant (0 < eta < 0.5).
    pub armijo: f64,
    /// Backtracking factor of the line search (0 < factor < 1).
    pub backtrack: f64,
    /// Smallest step length before the line search gives up.
    pub min_step: f64,
    /// Try a second-order correction when the full step is rejected (Maratos effect).
    pub second_order_correction: bool,
    /// Adaptive step damping (a Levenberg-Marquardt-like trust region): `damping * D` is added to
    /// the QP Hessian, `D` the diagonal `1 / clamp(xu - xl, 1, 1e3)^2` (1 where unbounded)
    /// divided by its largest entry, so the damping acts in a norm scaled by the variables'
    /// ranges. After a step the line search cut to `alpha <= 1/8` it is sized so that a step
    /// along a direction without model curvature has the accepted length (later cuts multiply it
    /// by `nu`, which doubles per consecutive cut); after a full step it follows the ratio of
    /// actual to predicted merit decrease (/3 above 3/4, x2 below 1/4, kept between); a failed
    /// line search multiplies it by 1000. For convexified models that are poor far from the
    /// solution, e.g. effort-only goals with constraint curvature the clipping removes. Off by
    /// default: it changes the path of problems whose short steps are harmless.
    pub step_damping: bool,
    /// Smallest nonzero damping (scaled problem): the floor of its first sizing; a damping
    /// relaxed below it drops to zero.
    pub damping_min: f64,
    /// Largest damping; a short step taken at it resets the damping to zero.
    pub damping_max: f64,
    /// Clarabel's iteration limit per QP.
    pub qp_max_iter: u32,
    /// Clarabel's gap and feasibility tolerances (absolute and relative) per QP.
    pub qp_tol: f64,
    /// Clarabel's sparse LDL factorization of the QP KKT system.
    pub qp_linear_solver: QpLinearSolver,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            tol: 1e-6,
            constr_viol_tol: 1e-4,
            acceptable_tol: 1e-4,
            acceptable_constr_viol_tol: 1e-2,
            acceptable_iter: 10,
            max_iter: 500,
            time_limit: None,
            hessian: HessianStrategy::Auto,
            scaling: ScalingMethod::GradientBased,
            scaling_max_gradient: 100.0,
            scaling_min_factor: 1e-8,
            infinity: 1e20,
            eigenvalue_floor: 1e-8,
            regularization_init: 1e-4,
            regularization_min: 1e-12,
            regularization_max: 1e12,
            regularization_increase: 8.0,
            regularization_decrease: 1.0 / 3.0,
            curvature_threshold: 1e-8,
            bfgs_max_variables: 500,
            penalty_init: 1.0,
            penalty_max: 1e8,
            armijo: 1e-4,
            backtrack: 0.5,
            min_step: 1e-12,
            second_order_correction: true,
            step_damping: false,
            damping_min: 1e-4,
            damping_max: 1e8,
            qp_max_iter: 100,
            qp_tol: 1e-9,
            qp_linear_solver: QpLinearSolver::Qdldl,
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
            ("regularization_init", self.regularization_init),
            ("regularization_min", self.regularization_min),
            ("regularization_max", self.regularization_max),
            ("curvature_threshold", self.curvature_threshold),
            ("penalty_init", self.penalty_init),
            ("penalty_max", self.penalty_max),
            ("min_step", self.min_step),
            ("qp_tol", self.qp_tol),
            ("damping_min", self.damping_min),
            ("damping_max", self.damping_max),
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
        if self.damping_min > self.damping_max {
            return Err(bad(
                "damping_min",
                self.damping_min,
                "a value <= damping_max",
            ));
        }
        if self.penalty_init > self.penalty_max {
            return Err(bad(
                "penalty_init",
                self.penalty_init,
                "a value <= penalty_max",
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
