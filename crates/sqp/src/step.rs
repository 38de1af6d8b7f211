//! The QP step at the current iterate.
//!
//! The QP in the step `d` (scaled problem), with the predicted active set `A` (equality rows,
//! and the inequality rows the last QP had active) and `B` (fixed variables and active bounds),
//! `t` their targets (the active side's bound):
//! ```text
//!   min  g'd + 1/2 d'Hd + rho/2 (||c_A - t_A + J_A d||^2 + ||x_B + d_B - t_B||^2) + delta/2 ||d||^2
//!   s.t. c_L <= c + J d <= c_U,   x_L - x <= d <= x_U - x
//! ```
//! The augmentation vanishes wherever the predicted constraints are active, so with
//! `P = H + rho (J_A'J_A + I_B) + delta I` and `q = g + rho (J_A'(c_A - t_A) + x_B - t_B)` the
//! QP has the exact-Hessian step as solution when the prediction holds and `delta = 0`, and
//! Clarabel gets a convex QP (`rho`, `delta`: [`crate::hessian::HessianModel::convexify`]).
//! Its multipliers are those of the exact-Hessian QP (the augmentation's gradient is zero at
//! its solution). A predicted constraint that the QP releases is held back by the
//! augmentation for this one step (a proximal term); the next prediction drops it.
//!
//! Two ways to solve it:
//! - **active set** ([`ActiveSet`]): the predicted active rows and bounds are taken as
//!   equalities and the equality-constrained QP is solved by one sparse LDL' of the
//!   quasi-definite KKT matrix `[P J_A'; J_A 0]` (faer). The result is accepted only if it
//!   satisfies every optimality condition of the QP (inactive bounds and rows feasible, active
//!   multipliers of the right sign); since the QP is convex, it is then *the* QP solution.
//!   Near a solution the active set settles and each SQP iteration costs one factorization.
//! - **Clarabel** (interior point) otherwise. A QP Clarabel reports primal infeasible is
//!   answered by the interior step ([`crate::interior`]); only if that fails, by the
//!   feasibility QP ([`SqpSolver::feasibility_qp`], a damped least-squares step), or, where that
//!   cannot reduce the linearized violation, by the QP solved again with `c` replaced by
//!   `c - r` (`r` the residual the linearization attains: feasible by construction; if the
//!   report was wrong, `r` is tiny and the relaxed QP is the original one).

use crate::Nlp;
use crate::hessian::Curvature;
use crate::nlp::CscPattern;
use crate::qp::{ClarabelQp, QpLayout, Row, timed};
use crate::solution::{QpStatus, SqpStatus};
use crate::solver::{Run, SqpSolver};
use crate::sparse::{SymFactor, all_finite, dot, inf_norm, j_mul, sym_mul};

/// Status message of a solve cancelled during a QP solve (the iterate before the QP is kept).
const CANCELLED_IN_QP: &str = "cancelled through the cancel flag (during a QP solve)";

/// The least feasibility-QP damping (relative) at which an inconsistent QP's linearization is
/// judged unable to reduce the violation.
const ZETA_CONSISTENCY: f64 = 1e-8;

/// Outcome of one active-set (face) solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(dead_code)]
enum FaceSolve {
    Ok,
    /// Active rows with no free variable left do not hold (listed in `ActiveSet::release`).
    Release,
    Failed,
}

/// Which matrix the active-set solve uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FaceModel {
    /// The exact Hessian, augmented on the face (positive definite there).
    Exact,
    /// The convexified QP Hessian Clarabel would get.
    Convex,
}

/// Why no step was produced: the solve must stop.
pub(crate) enum StepError {
    Stop(SqpStatus, String),
}

/// What the QP step computation produced (the step itself is in `Work::d`, the multiplier
/// estimates in `Work::lam_qp`, `Work::zx_qp`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Step {
    /// Objective slope `g'd`.
    pub gd: f64,
    /// Clarabel iterations it took.
    pub qp_iterations: usize,
    /// Solved by the active-set path.
    pub active_set: bool,
    /// The QP was inconsistent: this is the interior step, the feasibility QP's step, or the QP's
    /// step with its targets moved to what the linearization can attain.
    pub feasibility: bool,
    /// The feasibility QP's damped least-squares step: its damping `zeta` acts as a trust
    /// region, updated by the line search.
    pub damped: bool,
}

/// The predicted active set: equalities, fixed variables, and the bounds and inequality rows
/// the last QP solution had active. It drives the augmentation of the Hessian and the
/// active-set solve.
#[derive(Debug, Clone)]
pub(crate) struct Activity {
    /// Per variable: 0 free, -1 at its lower bound, +1 at its upper bound, 2 fixed (`x_L = x_U`).
    pub xa: Vec<i8>,
    /// Per constraint: 0 inactive inequality, -1 lower side active, +1 upper side active,
    /// 2 equality.
    pub ca: Vec<i8>,
    /// Predicted from a QP (not only equalities and fixed variables).
    pub known: bool,
    /// Active-set solves rejected in a row: after two, one is tried only every fourth
    /// iteration (on gait2d the predicted face never held and its factorizations cost 12 %
    /// of the solve time; on pendulum and hanging_mass it answers every late iteration).
    pub failures: usize,
}

impl Activity {
    pub fn new(layout: &QpLayout, n: usize, m: usize) -> Self {
        let mut xa = vec![0i8; n];
        let mut ca = vec![0i8; m];
        for row in &layout.rows {
            match *row {
                Row::XEq(j) => xa[j] = 2,
                Row::CEq(i) => ca[i] = 2,
                _ => {}
            }
        }
        Self {
            xa,
            ca,
            known: false,
            failures: 0,
        }
    }

    /// Keeps only equalities and fixed variables.
    pub fn forget(&mut self) {
        for a in self.xa.iter_mut().chain(self.ca.iter_mut()) {
            if *a != 2 {
                *a = 0;
            }
        }
        self.known = false;
    }

    /// Target of an active row: its lower bound (lower side or equality) or upper bound.
    #[inline]
    fn target(a: i8, lo: f64, hi: f64) -> f64 {
        if a == 1 { hi } else { lo }
    }
}

/// Active-set solver of the QP: the KKT matrix `[P J'; J -I_inactive]` on a fixed pattern.
pub(crate) struct ActiveSet {
    /// Position in `kp` of every `P` entry (P pattern order).
    pub(crate) p_pos: Vec<usize>,
    /// Position in `kp` of every Jacobian entry (CSC order).
    pub(crate) j_pos: Vec<usize>,
    /// Position in `kp` of the diagonal entry of every constraint row.
    pub(crate) c_diag: Vec<usize>,
    pub(crate) vals: Vec<f64>,
    /// `vals` with the static regularization the factorization gets.
    pub(crate) fvals: Vec<f64>,
    pub(crate) signs: Vec<i8>,
    pub(crate) fact: SymFactor,
    pub(crate) rhs: Vec<f64>,
    pub(crate) sol: Vec<f64>,
    pub(crate) res: Vec<f64>,
    /// The first (regularized) solution, kept when refinement fails.
    pub(crate) sol0: Vec<f64>,
    /// Active rows with no free variable on the current face.
    pub(crate) empty: Vec<bool>,
    /// Active rows without a free variable that do not hold (released together).
    pub(crate) release: Vec<usize>,
    /// The last factorization is valid for the current P, J and active set (SOC re-solves).
    pub factored: bool,
}

impl ActiveSet {
    pub(crate) fn new(pp: &CscPattern, jp: &CscPattern) -> Self {
        let (n, m) = (jp.ncols, jp.nrows);
        let mut e: Vec<(usize, usize)> = Vec::with_capacity(pp.nnz() + jp.nnz() + m);
        for j in 0..n {
            for k in pp.colptr[j]..pp.colptr[j + 1] {
                e.push((pp.rowval[k], j));
            }
        }
        for j in 0..n {
            for k in jp.colptr[j]..jp.colptr[j + 1] {
                e.push((j, n + jp.rowval[k]));
            }
        }
        for i in 0..m {
            e.push((n + i, n + i));
        }
        let kp = CscPattern::from_entries(n + m, n + m, &e);
        let mut p_pos = Vec::with_capacity(pp.nnz());
        for j in 0..n {
            for k in pp.colptr[j]..pp.colptr[j + 1] {
                p_pos.push(kp.find(pp.rowval[k], j).expect("KKT pattern"));
            }
        }
        let mut j_pos = Vec::with_capacity(jp.nnz());
        for j in 0..n {
            for k in jp.colptr[j]..jp.colptr[j + 1] {
                j_pos.push(kp.find(j, n + jp.rowval[k]).expect("KKT pattern"));
            }
        }
        let c_diag = (0..m)
            .map(|i| kp.find(n + i, n + i).expect("KKT pattern"))
            .collect();
        let mut signs = vec![1i8; n + m];
        signs[n..].fill(-1);
        let fact = SymFactor::new(&kp);
        Self {
            vals: vec![0.0; kp.nnz()],
            fvals: vec![0.0; kp.nnz()],
            p_pos,
            j_pos,
            c_diag,
            signs,
            fact,
            rhs: vec![0.0; n + m],
            sol: vec![0.0; n + m],
            res: vec![0.0; n + m],
            sol0: vec![0.0; n + m],
            empty: vec![false; m],
            release: Vec::with_capacity(m),
            factored: false,
        }
    }
}

/// Tolerances of the active-set verification (scaled problem).
const PRIMAL_TOL: f64 = 1e-9;
const DUAL_TOL: f64 = 1e-9;
/// Static regularization of the active rows in the active-set KKT factorization.
const FACE_EPS: f64 = 1e-8;

impl<N: Nlp> SqpSolver<N> {
    /// The current augmentation weight (0 unless the augmented strategy is in use).
    fn rho(&self) -> f64 {
        self.hess.last.rho
    }

    /// `q = g + rho J_E'(cq_E - t_E)` and `b` of the regular QP for the linearization
    /// constraint values `cq` (`c`, or the second-order correction's shift): the gradient of
    /// the augmentation `rho/2 ||cq_E - t_E + J_E d||^2` (fixed variables sit at their value).
    fn load_vectors(&mut self) {
        self.fill_q(self.rho(), false);
        let qp = &mut self.qp;
        qp.layout
            .fill_b(&self.w.cq, &self.w.x, &self.scaled, &mut qp.b);
    }

    /// `q` of the regular QP (`face` false, into the QP) or of the active-set solve.
    fn fill_q(&mut self, rho: f64, face: bool) {
        let n = self.n;
        let q = if face {
            &mut self.w.qa
        } else {
            &mut self.qp.q[..n]
        };
        q.copy_from_slice(&self.w.g);
        if rho == 0.0 {
            return;
        }
        let (ca, xa, sb) = (&self.act.ca, &self.act.xa, &self.scaled);
        let rw = &self.hess.rw;
        for j in 0..n {
            let mut s = 0.0;
            for k in self.jp.colptr[j]..self.jp.colptr[j + 1] {
                let i = self.jp.rowval[k];
                if ca[i] == 2 || (face && ca[i] != 0) {
                    s += rw[i]
                        * self.w.jv[k]
                        * (self.w.cq[i] - Activity::target(ca[i], sb.cl[i], sb.cu[i]));
                }
            }
            if xa[j] == 2 || (face && xa[j] != 0) {
                s += self.w.x[j] - Activity::target(xa[j], sb.xl[j], sb.xu[j]);
            }
            q[j] += rho * s;
        }
    }

    /// Clarabel's tolerance for the next QP (inexact early, exact near the solution).
    fn qp_tolerance(&self, run: &Run) -> f64 {
        let s = &self.settings;
        if s.qp_adaptive_tol {
            (1e-3 * run.kkt).clamp(s.qp_tol, 1e-6_f64.max(s.qp_tol))
        } else {
            s.qp_tol
        }
    }

    /// Computes the QP step at the current iterate into `Work::d`.
    pub(crate) fn qp_step(&mut self, run: &mut Run) -> Result<Step, StepError> {
        // Hessian at (x, lambda) (BFGS keeps its matrix).
        for i in 0..self.m {
            self.w.lam_s[i] = self.w.lam[i] * self.w.sc[i];
        }
        let called = self
            .hess
            .evaluate(
                &mut self.nlp,
                &self.w.x,
                self.sf,
                &self.w.lam_s,
                &self.w.jv,
                &self.act,
                &mut run.st.eval_time,
            )
            .map_err(|e| {
                StepError::Stop(
                    SqpStatus::NumericalError,
                    format!("Hessian evaluation failed: {e}"),
                )
            })?;
        if called {
            run.st.hessian_evals += 1;
        }
        self.w.cq.copy_from_slice(&self.w.c);
        // The convexified Hessian (for Clarabel and the convex face model).
        let mut cur = self
            .hess
            .convexify(&self.settings, 0.0, &self.act.xa, &mut self.qp.p)
            .map_err(|e| StepError::Stop(SqpStatus::QpFailure(QpStatus::Unsolved), e))?;
        run.st.hessian_factorizations += cur.factorizations;
        self.load_vectors();
        if let Some(step) = self.try_active_set(run, &cur) {
            return Ok(step);
        }
        run.info.regularization = cur.delta;
        run.info.augmentation = cur.rho;
        run.info.clipped = cur.clipped;
        let mut min_delta = 0.0;
        let mut rebuilt = false;
        let mut tighten = false;
        let mut relaxed = false;
        let mut qp_iterations = 0usize;
        for attempt in 0..12 {
            if attempt > 0 {
                cur = self
                    .hess
                    .convexify(&self.settings, min_delta, &self.act.xa, &mut self.qp.p)
                    .map_err(|e| StepError::Stop(SqpStatus::QpFailure(QpStatus::Unsolved), e))?;
                run.st.hessian_factorizations += cur.factorizations;
                run.info.regularization = cur.delta;
                run.info.augmentation = cur.rho;
                run.info.clipped = cur.clipped;
                self.load_vectors();
            }
            let tol = if tighten {
                self.settings.qp_tol
            } else {
                self.qp_tolerance(run)
            };
            self.qp.set_tol(tol);
            self.qp.layout.fill_a(&self.w.jv, &mut self.qp.a);
            let out = match timed(&mut run.st.qp_time, || self.qp.solve()) {
                Ok(o) => o,
                Err(e) => {
                    return Err(StepError::Stop(
                        SqpStatus::QpFailure(QpStatus::Unsolved),
                        format!("Clarabel rejected the QP data: {e}"),
                    ));
                }
            };
            run.st.qp_solves += 1;
            run.st.qp_setups += out.setup as usize;
            run.st.qp_iterations += out.iterations as usize;
            qp_iterations += out.iterations as usize;
            run.last_qp = Some(out.status);
            let ok = match out.status {
                QpStatus::CallbackTerminated => {
                    return Err(StepError::Stop(SqpStatus::UserStop, CANCELLED_IN_QP.into()));
                }
                QpStatus::Solved | QpStatus::AlmostSolved => true,
                QpStatus::MaxIterations | QpStatus::InsufficientProgress | QpStatus::MaxTime => {
                    out.r_prim < 1e-8 && out.r_dual < 1e-8
                }
                QpStatus::PrimalInfeasible | QpStatus::AlmostPrimalInfeasible if !relaxed => {
                    run.st.infeasible_qps += 1;
                    // Far from feasibility: the barrier Newton step (crate::interior).
                    if let Some(step) = self.interior_step(run, qp_iterations) {
                        return Ok(step);
                    }
                    let (mut resid, mut theta) = self
                        .feasibility_qp(run, run.zeta)
                        .map_err(|(s, m)| StepError::Stop(s, m))?;
                    // The damping is a trust region for the step, not part of the question
                    // whether the linearization can reduce the violation: ask that at less
                    // damping before giving up on a feasibility step.
                    while resid > 0.9 * theta && run.zeta > ZETA_CONSISTENCY {
                        run.zeta = (run.zeta * 1e-2).max(ZETA_CONSISTENCY);
                        (resid, theta) = self
                            .feasibility_qp(run, run.zeta)
                            .map_err(|(s, m)| StepError::Stop(s, m))?;
                    }
                    if resid <= 0.9 * theta {
                        return Ok(self.inconsistent_step(qp_iterations, true));
                    }
                    // The linearization cannot reduce the violation much (e.g. where the
                    // constraints' Jacobian loses rank): the QP with its targets moved to what
                    // it can attain (c replaced by c - r), feasible by construction, lets the
                    // objective move the iterate elsewhere.
                    for i in 0..self.m {
                        self.w.cq[i] = self.w.c[i] - self.w.cq[i];
                    }
                    relaxed = true;
                    self.load_vectors();
                    continue;
                }
                _ => false,
            };
            let sol_ok = ok && {
                let x = self.qp.x();
                x.len() >= self.n && all_finite(&x[..self.n])
            };
            if !sol_ok {
                if relaxed
                    && matches!(
                        out.status,
                        QpStatus::PrimalInfeasible | QpStatus::AlmostPrimalInfeasible
                    )
                {
                    // Infeasible although feasible by construction: numerical trouble; take
                    // the feasibility step itself.
                    self.feasibility_qp(run, run.zeta)
                        .map_err(|(s, m)| StepError::Stop(s, m))?;
                    return Ok(self.inconsistent_step(qp_iterations, true));
                }
                if !rebuilt {
                    // Fresh equilibration from the current data, same Hessian.
                    rebuilt = true;
                    self.qp.rebuild = true;
                    self.qp.refine = true;
                } else {
                    min_delta = if min_delta == 0.0 {
                        self.settings
                            .regularization_init
                            .max(self.hess.last.delta * 10.0)
                    } else {
                        min_delta * 100.0
                    };
                }
                continue;
            }
            let n = self.n;
            self.w.d.copy_from_slice(&self.qp.x()[..n]);
            // At a point satisfying the linearization (d = 0 is feasible) a convex QP's step
            // has a model value <= 0; a positive one is the inexact solve's error: solve again
            // at the tightest tolerance.
            if !tighten && !relaxed && tol > self.settings.qp_tol && self.theta() == 0.0 {
                sym_mul(&self.hess.pp, &self.qp.p, &self.w.d, &mut self.w.tn);
                let model = dot(&self.qp.q[..n], &self.w.d) + 0.5 * dot(&self.w.tn, &self.w.d);
                if model > 0.0 {
                    tighten = true;
                    continue;
                }
            }
            self.qp
                .layout
                .multipliers(self.qp.z(), &mut self.w.lam_qp, &mut self.w.zx_qp);
            self.unaugment_multipliers(false);
            self.classify_active();
            if let Some(a) = self.active.as_mut() {
                a.factored = false;
            }
            if relaxed {
                // Its multipliers belong to the moved targets; estimate afresh after the step.
                self.w.cq.copy_from_slice(&self.w.c);
                self.act.forget();
            }
            return Ok(Step {
                gd: dot(&self.w.g, &self.w.d),
                qp_iterations,
                active_set: false,
                feasibility: relaxed,
                damped: false,
            });
        }
        let status = run.last_qp.unwrap_or(QpStatus::Unsolved);
        Err(StepError::Stop(
            SqpStatus::QpFailure(status),
            format!(
                "the QP subproblem failed ({status:?}) after rebuilding and shifts up to {:.1e}",
                self.hess.last.delta
            ),
        ))
    }

    /// The QP is inconsistent (Clarabel reports it primal infeasible) and `Work::d` holds the
    /// step that answers it: the feasibility QP's damped least-squares step (`damped`; it also
    /// verifies the report: were the QP feasible, this step would satisfy the linearization)
    /// or the interior step. The line search accepts it only if it reduces the violation; it
    /// has no QP multipliers, so they are estimated afresh (least squares) at the new point.
    pub(crate) fn inconsistent_step(&mut self, qp_iterations: usize, damped: bool) -> Step {
        self.w.cq.copy_from_slice(&self.w.c);
        self.w.lam_qp.fill(0.0);
        self.w.zx_qp.fill(0.0);
        self.act.forget();
        Step {
            gd: dot(&self.w.g, &self.w.d),
            qp_iterations,
            active_set: false,
            feasibility: true,
            damped,
        }
    }

    /// The active-set solve on the predicted face (a few LDL's, no Clarabel): with the exact
    /// Hessian where it is convex on the face (near a solution), else with the convexified
    /// Hessian `cur` the Clarabel QP would get.
    fn try_active_set(&mut self, run: &mut Run, cur: &Curvature) -> Option<Step> {
        if !(self.settings.qp_active_set && self.act.known) {
            return None;
        }
        if self.act.failures >= 2 && !run.iter.is_multiple_of(4) {
            return None;
        }
        let exact = cur.delta == 0.0 && !cur.clipped && cur.sigma == 0.0;
        let models: &[FaceModel] = if exact || !self.hess.exact_allowed {
            &[FaceModel::Convex]
        } else {
            &[FaceModel::Exact, FaceModel::Convex]
        };
        self.w.xa_keep.copy_from_slice(&self.act.xa);
        self.w.ca_keep.copy_from_slice(&self.act.ca);
        for &model in models {
            self.act.xa.copy_from_slice(&self.w.xa_keep);
            self.act.ca.copy_from_slice(&self.w.ca_keep);
            if model == FaceModel::Exact {
                self.hess.set_face(&self.w.jv, &self.act);
            }
            if let Some(step) = self.active_set_solve(run, false, model) {
                let exact_step = model == FaceModel::Exact || exact;
                run.info.regularization = if exact_step { 0.0 } else { cur.delta };
                run.info.clipped = !exact_step && cur.clipped;
                if model == FaceModel::Convex {
                    run.info.augmentation = cur.rho;
                }
                self.act.failures = 0;
                return Some(step);
            }
        }
        self.act.failures += 1;
        self.act.xa.copy_from_slice(&self.w.xa_keep);
        self.act.ca.copy_from_slice(&self.w.ca_keep);
        None
    }

    /// Second-order correction: the QP again with the constraint values
    /// `cq = c(x + d) - J d` (c at the trial point in `ct`), solution in `Work::dsoc`. Uses the
    /// same route as the step (`active_set`).
    pub(crate) fn soc_step(&mut self, run: &mut Run, active_set: bool) -> bool {
        j_mul(&self.jp, &self.w.jv, &self.w.d, &mut self.w.jd);
        for i in 0..self.m {
            self.w.cq[i] = self.w.ct[i] - self.w.jd[i];
        }
        run.st.soc_tried += 1;
        if active_set {
            if self.face_model == FaceModel::Exact {
                self.fill_q(self.hess.rho_face, true);
            } else {
                self.load_vectors();
            }
            return self.active_set_solve(run, true, self.face_model).is_some();
        }
        self.load_vectors();
        self.qp.set_tol(self.qp_tolerance(run));
        let Ok(out) = timed(&mut run.st.qp_time, || self.qp.solve()) else {
            return false;
        };
        run.st.qp_solves += 1;
        run.st.qp_iterations += out.iterations as usize;
        if !matches!(out.status, QpStatus::Solved | QpStatus::AlmostSolved) {
            return false;
        }
        let n = self.n;
        let x = self.qp.x();
        if x.len() < n || !all_finite(&x[..n]) {
            return false;
        }
        self.w.dsoc.copy_from_slice(&x[..n]);
        self.qp
            .layout
            .multipliers(self.qp.z(), &mut self.w.lam_qp, &mut self.w.zx_qp);
        self.unaugment_multipliers(true);
        true
    }

    /// Turns Clarabel's multipliers of the augmented QP into those of the exact-Hessian QP at the
    /// computed step: stationarity `(H + rho J_E'WJ_E) d + g + rho J_E'W(c_E - t_E) + J'l + z = 0`
    /// is `H d + g + J'(l + rho W r) + z = 0` with `r = c_E - t_E + J_E d` (and alike for fixed
    /// and bound-held variables). `r` is zero only up to Clarabel's tolerance, and `rho` can be
    /// large (1e5 on gait2d): without this the dual error stalls at `rho` times the QP's primal
    /// residual. Likewise the shift `sigma` on predicted bound-active variables
    /// ([`crate::hessian::HessianModel::convexify`], phase 1b) adds `sigma d_j` to their
    /// stationarity: where such a bound is degenerate (multiplier ~0) Clarabel leaves the variable
    /// a hair off it, and without the correction the dual error stalls at `sigma d_j` (seen on
    /// gait2d_predict: 1.6e-6 for 10 iterations, ending `acceptable`; with it, converged in 23).
    /// `soc`: the step is `Work::dsoc`, else `Work::d`.
    fn unaugment_multipliers(&mut self, soc: bool) {
        let rho = self.rho();
        if rho == 0.0 {
            return;
        }
        let d = if soc { &self.w.dsoc } else { &self.w.d };
        j_mul(&self.jp, &self.w.jv, d, &mut self.w.jd);
        let (ca, xa, sb) = (&self.act.ca, &self.act.xa, &self.scaled);
        let rw = &self.hess.rw;
        for i in 0..self.m {
            if ca[i] == 2 {
                let r = self.w.cq[i] - Activity::target(ca[i], sb.cl[i], sb.cu[i]) + self.w.jd[i];
                self.w.lam_qp[i] += rho * rw[i] * r;
            }
        }
        let sigma = self.hess.last.sigma;
        for j in 0..self.n {
            if xa[j] == 2 {
                let r = self.w.x[j] + d[j] - Activity::target(xa[j], sb.xl[j], sb.xu[j]);
                self.w.zx_qp[j] += rho * r;
            } else if sigma > 0.0 && xa[j] != 0 {
                self.w.zx_qp[j] += sigma * d[j];
            }
        }
    }

    /// Classifies the bounds and inequality rows of the last Clarabel solution as active
    /// (slack smaller than multiplier) or not, for the next active-set attempt.
    fn classify_active(&mut self) {
        let (n, m) = (self.n, self.m);
        j_mul(&self.jp, &self.w.jv, &self.w.d, &mut self.w.jd);
        let a = &mut self.act;
        let sb = &self.scaled;
        for j in 0..n {
            if a.xa[j] == 2 {
                continue;
            }
            let z = self.w.zx_qp[j];
            let xn = self.w.x[j] + self.w.d[j];
            // Active: slack below the multiplier.
            let (sl, su) = (xn - sb.xl[j], sb.xu[j] - xn);
            a.xa[j] = if z < 0.0 && sl < -z {
                -1
            } else if z > 0.0 && su < z {
                1
            } else {
                0
            };
        }
        for i in 0..m {
            if a.ca[i] == 2 {
                continue;
            }
            let l = self.w.lam_qp[i];
            let v = self.w.cq[i] + self.w.jd[i];
            a.ca[i] = if l < 0.0 && v - sb.cl[i] < -l {
                -1
            } else if l > 0.0 && sb.cu[i] - v < l {
                1
            } else {
                0
            };
        }
        a.known = true;
    }

    /// Solves the QP on the predicted face by a primal-dual active-set iteration
    /// (Hintermueller, Ito & Kunisch, SIAM J. Optim. 13, 2003): each pass solves the
    /// equality-constrained QP with the current active bounds and rows as equalities
    /// ([`Self::face_solve`], one LDL') and moves to the active set its solution indicates
    /// (a bound or row enters when violated, leaves when its multiplier has the wrong sign),
    /// until the set repeats; the solution then satisfies every optimality condition of the QP
    /// with the exact Hessian on the face (positive definite there; [`Self::face_check`]).
    /// Gives up (`None`: Clarabel takes over) when a face is not convex, after a few passes,
    /// or when the result is no descent direction. `soc`: one solve on the factorization of the
    /// last step (second-order correction), no active-set changes.
    fn active_set_solve(&mut self, run: &mut Run, soc: bool, model: FaceModel) -> Option<Step> {
        if !self.act.known {
            return None;
        }
        self.face_model = model;
        if self.active.is_none() {
            self.active = Some(ActiveSet::new(&self.hess.pp, &self.jp));
        }
        if soc {
            if self.face_solve(run, true) != FaceSolve::Ok {
                return None;
            }
            return (self.face_check(true) == 0 && !self.face_degenerate).then_some(Step {
                gd: dot(&self.w.g, &self.w.dsoc),
                qp_iterations: 0,
                active_set: true,
                feasibility: false,
                damped: false,
            });
        }
        const PASSES: usize = 4;
        for pass in 0..PASSES {
            let mut rho = self.hess.last.rho;
            if model == FaceModel::Exact {
                if pass > 0 {
                    self.hess.set_face(&self.w.jv, &self.act);
                }
                let mut f = 0;
                let r = self
                    .hess
                    .convexify_face(&self.settings, &self.act.xa, &mut f);
                run.st.hessian_factorizations += f;
                rho = r?;
                self.hess.rho_face = rho;
                self.fill_q(rho, true);
            }
            match self.face_solve(run, false) {
                FaceSolve::Ok => {}
                FaceSolve::Release => {
                    // Active rows whose variables are all held at bounds cannot hold: in each,
                    // release the variable with the smallest bound multiplier.
                    let rows =
                        std::mem::take(&mut self.active.as_mut().expect("active set").release);
                    let mut ok = true;
                    for &i in &rows {
                        ok &= self.release_in_row(i);
                    }
                    self.active.as_mut().expect("active set").release = rows;
                    if !ok {
                        return None;
                    }
                    continue;
                }
                FaceSolve::Failed => return None,
            }
            if self.face_check(false) > 0 {
                continue;
            }
            if self.face_degenerate {
                return None;
            }
            // A face solution of a nonconvex QP need not be a descent direction: when it
            // neither decreases f nor the linearized violation, leave it to the convex QP.
            let gd = dot(&self.w.g, &self.w.d);
            if gd > 0.0 {
                let sb = &self.scaled;
                let (mut lin, mut theta) = (0.0, 0.0);
                for i in 0..self.m {
                    lin +=
                        crate::termination::viol(self.w.cq[i] + self.w.jd[i], sb.cl[i], sb.cu[i]);
                    theta += crate::termination::viol(self.w.cq[i], sb.cl[i], sb.cu[i]);
                }
                if lin >= (1.0 - 1e-3) * theta {
                    return None;
                }
            }
            run.st.active_set_solves += 1;
            run.info.augmentation = rho;
            return Some(Step {
                gd,
                qp_iterations: 0,
                active_set: true,
                feasibility: false,
                damped: false,
            });
        }
        None
    }

    /// One solve of the QP on the current face (`Work::d`, or `Work::dsoc` for `soc`, which
    /// reuses the last factorization): the active rows and bounds as equalities, `P` the
    /// face's `H + rho (J_A'J_A + I_B)` ([`crate::hessian::HessianModel::convexify_face`]),
    /// `q` in `Work::qa`; one LDL' of the quasi-definite KKT matrix, iterative refinement
    /// against the unregularized one. Row multipliers into `Work::lam_qp`, bound multipliers
    /// `z = -(H d + g + J' lambda)` (the exact `H`: the augmentation's gradient vanishes on the
    /// face) into `Work::zx_qp`, `J d` into `Work::jd`. False if the factorization fails or
    /// the solve is inaccurate.
    fn face_solve(&mut self, run: &mut Run, soc: bool) -> FaceSolve {
        let (n, m) = (self.n, self.m);
        let Some(a) = self.active.as_mut() else {
            return FaceSolve::Failed;
        };
        let (xa, ca) = (&self.act.xa, &self.act.ca);
        let t = std::time::Instant::now();
        let pp = &self.hess.pp;
        let (p, q) = match self.face_model {
            FaceModel::Exact => (&self.hess.pa[..], &self.w.qa[..]),
            FaceModel::Convex => (&self.qp.p[..], &self.qp.q[..n]),
        };
        let sb = &self.scaled;
        let x = &self.w.x;
        // Known step components: active bounds and fixed variables.
        let dfix = &mut self.w.tn;
        for j in 0..n {
            dfix[j] = match xa[j] {
                -1 | 2 => sb.xl[j] - x[j],
                1 => sb.xu[j] - x[j],
                _ => 0.0,
            };
        }
        if !(soc && a.factored) {
            a.vals.fill(0.0);
            for j in 0..n {
                for k in pp.colptr[j]..pp.colptr[j + 1] {
                    let r = pp.rowval[k];
                    if xa[j] == 0 && xa[r] == 0 {
                        a.vals[a.p_pos[k]] = p[k];
                    }
                }
                if xa[j] != 0 {
                    a.vals[a.p_pos[self.hess.p_diag[j]]] = 1.0;
                }
            }
            for j in 0..n {
                if xa[j] != 0 {
                    continue;
                }
                for k in self.jp.colptr[j]..self.jp.colptr[j + 1] {
                    if ca[self.jp.rowval[k]] != 0 {
                        a.vals[a.j_pos[k]] = self.w.jv[k];
                    }
                }
            }
            // Active rows without a free variable (all theirs fixed by bounds) are left out:
            // they hold at the bounds or the face is infeasible (checked below).
            a.empty.fill(true);
            for j in 0..n {
                if xa[j] == 0 {
                    for k in self.jp.colptr[j]..self.jp.colptr[j + 1] {
                        a.empty[self.jp.rowval[k]] = false;
                    }
                }
            }
            for i in 0..m {
                a.vals[a.c_diag[i]] = if ca[i] == 0 || a.empty[i] { -1.0 } else { 0.0 };
            }
            // The factorization gets a static regularization of the active rows (as Clarabel
            // does), which keeps it stable in any pivot order; iterative refinement against
            // the unregularized matrix removes its effect, and fails (a degenerate face) when
            // the active rows are (nearly) dependent.
            // Active rows left without a free variable must hold at the known bound steps;
            // those that do not are released together, before paying for a factorization.
            if !soc {
                j_mul(&self.jp, &self.w.jv, dfix, &mut a.res[n..]);
                a.release.clear();
                for i in 0..m {
                    if a.empty[i] && ca[i] != 0 {
                        let t = if ca[i] == 1 { sb.cu[i] } else { sb.cl[i] };
                        let r = t - self.w.cq[i] - a.res[n + i];
                        if r.abs() > PRIMAL_TOL * (1.0 + sb.cl[i].abs().min(sb.cu[i].abs())) {
                            a.release.push(i);
                        }
                    }
                }
                if !a.release.is_empty() {
                    a.factored = false;
                    run.st.qp_time += t.elapsed();
                    return FaceSolve::Release;
                }
            }
            a.fvals.copy_from_slice(&a.vals);
            for i in 0..m {
                if ca[i] != 0 && !a.empty[i] {
                    a.fvals[a.c_diag[i]] = -FACE_EPS;
                }
            }
            run.st.active_set_factorizations += 1;
            if a.fact.ldlt(&a.fvals, &a.signs, 1e-13, 2e-7).is_err() {
                a.factored = false;
                run.st.qp_time += t.elapsed();
                return FaceSolve::Failed;
            }
            a.factored = true;
        }
        // Right-hand side: -q - P dfix on free rows, dfix on known rows, targets on active rows.
        sym_mul(pp, p, dfix, &mut a.res[..n]);
        for j in 0..n {
            a.rhs[j] = if xa[j] == 0 {
                -q[j] - a.res[j]
            } else {
                dfix[j]
            };
        }
        if soc {
            // (Otherwise computed by the release check above; the factorization and `sym_mul`
            // leave `a.res[n..]` alone.)
            j_mul(&self.jp, &self.w.jv, dfix, &mut a.res[n..]);
        }
        for i in 0..m {
            let r = match ca[i] {
                0 => 0.0,
                -1 | 2 => sb.cl[i] - self.w.cq[i] - a.res[n + i],
                _ => sb.cu[i] - self.w.cq[i] - a.res[n + i],
            };
            if a.empty[i] && ca[i] != 0 {
                if r.abs() > PRIMAL_TOL * (1.0 + sb.cl[i].abs().min(sb.cu[i].abs())) {
                    // Only a second-order correction (same face, kept factorization) gets here.
                    run.st.qp_time += t.elapsed();
                    return FaceSolve::Failed;
                }
                a.rhs[n + i] = 0.0;
            } else {
                a.rhs[n + i] = r;
            }
        }
        a.sol.copy_from_slice(&a.rhs);
        a.fact.solve(&mut a.sol);
        // Iterative refinement against the unregularized matrix; on a degenerate face it does
        // not converge, and the regularized solution (first solve) is kept instead.
        a.sol0.copy_from_slice(&a.sol);
        let rnorm = inf_norm(&a.rhs).max(1.0);
        let mut resid0 = f64::INFINITY;
        let mut resid = f64::INFINITY;
        for it in 0..10 {
            a.fact.apply(&a.vals, &a.sol, &mut a.res);
            for k in 0..n + m {
                a.res[k] = a.rhs[k] - a.res[k];
            }
            resid = inf_norm(&a.res);
            if it == 0 {
                resid0 = resid;
            }
            if resid <= 1e-12 * rnorm || !(resid <= 10.0 * resid0) {
                break;
            }
            a.fact.solve(&mut a.res);
            for k in 0..n + m {
                a.sol[k] += a.res[k];
            }
        }
        run.st.qp_time += t.elapsed();
        if !(resid <= 10.0 * resid0) || !all_finite(&a.sol) {
            a.sol.copy_from_slice(&a.sol0);
        }
        if !all_finite(&a.sol) {
            return FaceSolve::Failed;
        }
        self.face_degenerate = !(resid <= 1e-9 * rnorm);
        let dir = if soc { &mut self.w.dsoc } else { &mut self.w.d };
        for j in 0..n {
            dir[j] = if xa[j] == 0 { a.sol[j] } else { dfix[j] };
        }
        j_mul(&self.jp, &self.w.jv, dir, &mut self.w.jd);
        for i in 0..m {
            self.w.lam_qp[i] = if ca[i] == 0 { 0.0 } else { a.sol[n + i] };
        }
        // Bound multipliers from the model's stationarity (with the exact face model the
        // augmentation's gradient vanishes, so this is the exact Hessian's).
        sym_mul(pp, p, dir, &mut a.res[..n]);
        for j in 0..n {
            a.res[j] += q[j];
        }
        crate::sparse::jt_mul_add(&self.jp, &self.w.jv, &self.w.lam_qp, &mut a.res[..n]);
        for j in 0..n {
            self.w.zx_qp[j] = if xa[j] == 0 { 0.0 } else { -a.res[j] };
        }
        FaceSolve::Ok
    }

    /// Frees the bound-active variable of row `i` with the smallest bound multiplier. False if
    /// the row has none.
    fn release_in_row(&mut self, i: usize) -> bool {
        let mut best: Option<(usize, f64)> = None;
        for j in 0..self.n {
            if self.act.xa[j] != 1 && self.act.xa[j] != -1 {
                continue;
            }
            if let Some(k) = self.jp.find(i, j)
                && self.w.jv[k] != 0.0
            {
                let z = self.w.zx_qp[j].abs();
                if best.is_none_or(|(_, b)| z < b) {
                    best = Some((j, z));
                }
            }
        }
        match best {
            Some((j, _)) => {
                self.act.xa[j] = 0;
                true
            }
            None => false,
        }
    }

    /// The optimality conditions of the QP for the last face solution: inactive bounds and
    /// rows feasible, active ones with multipliers of the right sign (lower side nonpositive,
    /// upper nonnegative; tolerances relative). Returns the number of violations; unless `keep`, the active
    /// set is moved to the one the solution indicates (the primal-dual active-set update).
    fn face_check(&mut self, keep: bool) -> usize {
        let (n, m) = (self.n, self.m);
        let soc = keep;
        let dir = if soc { &self.w.dsoc } else { &self.w.d };
        let (xa, ca) = (&mut self.act.xa, &mut self.act.ca);
        let sb = &self.scaled;
        let x = &self.w.x;
        let lmax = inf_norm(&self.w.lam_qp).max(1.0);
        let mut changes = 0;
        for j in 0..n {
            if xa[j] == 2 {
                continue;
            }
            let z = self.w.zx_qp[j];
            let xn = x[j] + dir[j];
            let tol = PRIMAL_TOL * (1.0 + xn.abs());
            let new = match xa[j] {
                -1 if z > DUAL_TOL * lmax => 0,
                1 if z < -DUAL_TOL * lmax => 0,
                0 if xn < sb.xl[j] - tol => -1,
                0 if xn > sb.xu[j] + tol => 1,
                a => a,
            };
            if new != xa[j] {
                changes += 1;
                if !keep {
                    xa[j] = new;
                }
            }
        }
        for i in 0..m {
            if ca[i] == 2 {
                continue;
            }
            let v = self.w.cq[i] + self.w.jd[i];
            let tol = PRIMAL_TOL * (1.0 + v.abs());
            let l = self.w.lam_qp[i];
            let new = match ca[i] {
                -1 if l > DUAL_TOL * lmax => 0,
                1 if l < -DUAL_TOL * lmax => 0,
                0 if v < sb.cl[i] - tol => -1,
                0 if v > sb.cu[i] + tol => 1,
                a => a,
            };
            if new != ca[i] {
                changes += 1;
                if !keep {
                    ca[i] = new;
                }
            } else if ca[i] != 0 {
                // An active row must hold (the regularization relaxes degenerate ones).
                let t = if ca[i] == 1 { sb.cu[i] } else { sb.cl[i] };
                if (v - t).abs() > 1e2 * tol {
                    self.face_degenerate = true;
                }
            }
        }
        changes
    }

    /// Starting multipliers of the equality rows (IPOPT's least-squares estimate):
    /// `lambda = argmin ||g + J_E' lambda||` over the variables not at a bound (whose bound
    /// multipliers absorb the rest), from one LDL' of `[I J_E'; J_E 0]`. Rejected (zeros kept)
    /// if `||lambda||_inf > 1e3` (IPOPT's `constr_mult_init_max`) or the solve is inaccurate.
    pub(crate) fn least_squares_multipliers(&mut self, run: &mut Run) {
        let mut out = std::mem::take(&mut self.w.lsq_out);
        let mut rows = std::mem::take(&mut self.w.lsq_rows);
        let (x, sb) = (&self.w.x, &self.scaled);
        for (j, o) in out.iter_mut().enumerate() {
            *o = x[j] <= sb.xl[j] || x[j] >= sb.xu[j];
        }
        for (r, &a) in rows.iter_mut().zip(&self.act.ca) {
            *r = a == 2;
        }
        self.least_squares_multipliers_with(run, &out, &rows);
        self.w.lsq_out = out;
        self.w.lsq_rows = rows;
    }

    /// [`Self::least_squares_multipliers`] with the variables left out of the fit (those
    /// whose bound multipliers absorb their part) marked in `left_out` and the rows whose
    /// multipliers are fitted in `fitted` (the others get 0).
    fn least_squares_multipliers_with(
        &mut self,
        run: &mut Run,
        left_out: &[bool],
        fitted: &[bool],
    ) {
        let (n, m) = (self.n, self.m);
        if m == 0 || !fitted.contains(&true) {
            return;
        }
        if self.active.is_none() {
            self.active = Some(ActiveSet::new(&self.hess.pp, &self.jp));
        }
        let a = self.active.as_mut().expect("active set");
        a.factored = false;
        a.vals.fill(0.0);
        for j in 0..n {
            a.vals[a.p_pos[self.hess.p_diag[j]]] = 1.0;
        }
        for j in 0..n {
            if left_out[j] {
                continue;
            }
            for k in self.jp.colptr[j]..self.jp.colptr[j + 1] {
                if fitted[self.jp.rowval[k]] {
                    a.vals[a.j_pos[k]] = self.w.jv[k];
                }
            }
        }
        for i in 0..m {
            a.vals[a.c_diag[i]] = if fitted[i] { 0.0 } else { -1.0 };
        }
        a.fvals.copy_from_slice(&a.vals);
        for i in 0..m {
            if fitted[i] {
                a.fvals[a.c_diag[i]] = -FACE_EPS;
            }
        }
        run.st.active_set_factorizations += 1;
        if a.fact.ldlt(&a.fvals, &a.signs, 1e-13, 2e-7).is_err() {
            return;
        }
        for j in 0..n {
            a.rhs[j] = if left_out[j] { 0.0 } else { -self.w.g[j] };
        }
        a.rhs[n..].fill(0.0);
        a.sol.copy_from_slice(&a.rhs);
        a.fact.solve(&mut a.sol);
        let mut err = f64::INFINITY;
        for _ in 0..5 {
            a.fact.apply(&a.vals, &a.sol, &mut a.res);
            for k in 0..n + m {
                a.res[k] = a.rhs[k] - a.res[k];
            }
            err = inf_norm(&a.res);
            if err <= 1e-12 * inf_norm(&a.rhs).max(1.0) {
                break;
            }
            a.fact.solve(&mut a.res);
            for k in 0..n + m {
                a.sol[k] += a.res[k];
            }
        }
        let lam = &a.sol[n..];
        if err <= 1e-8 * inf_norm(&a.rhs).max(1.0) && inf_norm(lam) <= 1e3 && all_finite(lam) {
            self.w.lam.copy_from_slice(lam);
        }
    }

    /// Whether the starting point is already a KKT point with estimated multipliers (e.g. a
    /// saved solution given as the guess, without its multipliers): least-squares multipliers
    /// of the equality rows and of the inequality rows at a bound, with the variables within
    /// 1e-6 (relative) of a bound left out of the fit (an interior-point solution stops short
    /// of its bounds), and their bound multipliers from the rest of the stationarity residual;
    /// a variable or row whose multiplier comes out with the wrong sign for its bound is put
    /// back into (variable) or taken out of (row) the fit (a few passes). Kept only if the KKT
    /// test passes; otherwise the equality multipliers are restored and the bound multipliers
    /// zero, so no other start changes.
    pub(crate) fn certify_start(&mut self, run: &mut Run) -> bool {
        const NEAR: f64 = 1e-6;
        const PASSES: usize = 4;
        let n = self.n;
        let lam = self.w.lam.clone();
        let sb = &self.scaled;
        let x = &self.w.x;
        let (lower, upper) = near_bounds(x, &sb.xl, &sb.xu, NEAR);
        let mut out: Vec<bool> = (0..n).map(|j| lower[j] || upper[j]).collect();
        // Rows: the equalities, and the inequalities at one of their bounds (then lambda < 0
        // at the lower, > 0 at the upper bound).
        let m = self.m;
        let c = &self.w.c;
        let equality: Vec<bool> = (0..m).map(|i| self.act.ca[i] == 2).collect();
        let (row_lower, row_upper) = near_bounds(c, &sb.cl, &sb.cu, NEAR);
        let mut fitted: Vec<bool> = (0..m)
            .map(|i| equality[i] || row_lower[i] || row_upper[i])
            .collect();
        let mut r = vec![0.0; n];
        for _ in 0..PASSES {
            self.w.lam.fill(0.0);
            self.least_squares_multipliers_with(run, &out, &fitted);
            let mut changed = false;
            for i in 0..m {
                let l = self.w.lam[i];
                let fits = equality[i] || sign_fits(row_lower[i], row_upper[i], l);
                if fitted[i] && !fits {
                    fitted[i] = false;
                    self.w.lam[i] = 0.0;
                    changed = true;
                }
            }
            r.copy_from_slice(&self.w.g);
            crate::sparse::jt_mul_add(&self.jp, &self.w.jv, &self.w.lam, &mut r);
            for j in 0..n {
                let z = -r[j];
                let fits = sign_fits(lower[j], upper[j], z);
                self.w.zx[j] = if out[j] && fits { z } else { 0.0 };
                if out[j] && !fits {
                    out[j] = false;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let k = self.kkt(false);
        if crate::termination::converged(&k, &self.settings) {
            return true;
        }
        self.w.lam.copy_from_slice(&lam);
        self.w.zx.fill(0.0);
        false
    }

    /// The feasibility QP at the current iterate:
    /// `min 1/2 ||r||^2 + zeta/2 d'Dd  s.t.  c + J d - r in [c_L, c_U], x + d in bounds`,
    /// `D = diag(J'J)` (Marquardt). Step in `Work::d`, residual in
    /// `Work::cq` (signed, per constraint). Returns (`||r||_1`, the current l1 violation).
    pub(crate) fn feasibility_qp(
        &mut self,
        run: &mut Run,
        zeta_rel: f64,
    ) -> Result<(f64, f64), (SqpStatus, String)> {
        let (n, m) = (self.n, self.m);
        if self.feas.is_none() {
            let nv = n + m;
            let diag = CscPattern {
                nrows: nv,
                ncols: nv,
                colptr: (0..=nv).collect(),
                rowval: (0..nv).collect(),
            };
            let mut qp = ClarabelQp::new(
                self.feas_layout.clone(),
                &diag,
                self.settings.qp_max_iter,
                self.settings.qp_tol,
                self.settings.qp_linear_solver,
            );
            if let Some(flag) = &self.cancel {
                qp.set_cancel_flag(flag.clone());
            }
            self.feas = Some(qp);
        }
        // Marquardt scaling: the damping of d_j is zeta times column j's squared norm (floored
        // at 1e-8 of the largest), so the step is invariant to the variables' units.
        let theta = self.theta_of(&self.w.c).0;
        let dj = &mut self.w.tn;
        let mut colmax = 0.0f64;
        for j in 0..n {
            dj[j] = (self.jp.colptr[j]..self.jp.colptr[j + 1])
                .map(|k| self.w.jv[k] * self.w.jv[k])
                .sum();
            colmax = colmax.max(dj[j]);
        }
        let floor = 1e-8 * colmax.max(1e-8);
        let qp = self.feas.as_mut().expect("feasibility QP");
        qp.q.fill(0.0);
        for j in 0..n {
            qp.p[j] = zeta_rel * dj[j].max(floor);
        }
        qp.p[n..].fill(1.0);
        qp.layout.fill_a(&self.w.jv, &mut qp.a);
        qp.layout
            .fill_b(&self.w.c, &self.w.x, &self.scaled, &mut qp.b);
        qp.set_tol(self.settings.qp_tol);
        let mut rebuilt = false;
        loop {
            let out = timed(&mut run.st.qp_time, || qp.solve()).map_err(|e| {
                (
                    SqpStatus::QpFailure(QpStatus::Unsolved),
                    format!("Clarabel rejected the feasibility QP: {e}"),
                )
            })?;
            run.st.qp_solves += 1;
            run.st.qp_setups += out.setup as usize;
            run.st.qp_iterations += out.iterations as usize;
            run.last_qp = Some(out.status);
            if out.status == QpStatus::CallbackTerminated {
                return Err((SqpStatus::UserStop, CANCELLED_IN_QP.into()));
            }
            let ok = matches!(out.status, QpStatus::Solved | QpStatus::AlmostSolved)
                && qp.x().len() == n + m
                && all_finite(qp.x());
            if ok {
                break;
            }
            if rebuilt {
                return Err((
                    SqpStatus::QpFailure(out.status),
                    format!(
                        "the feasibility QP failed ({:?}); it is feasible by construction, so the problem data are numerically degenerate here",
                        out.status
                    ),
                ));
            }
            rebuilt = true;
            qp.rebuild = true;
            qp.refine = true;
        }
        let sol = qp.x();
        self.w.d.copy_from_slice(&sol[..n]);
        self.w.cq.copy_from_slice(&sol[n..]);
        let resid = self.w.cq.iter().map(|v| v.abs()).sum::<f64>();
        Ok((resid, theta))
    }
}

/// Which entries of `v` lie within `near` (relative, at least absolute) of their lower and of
/// their upper bound.
fn near_bounds(v: &[f64], lo: &[f64], hi: &[f64], near: f64) -> (Vec<bool>, Vec<bool>) {
    let lower = (0..v.len())
        .map(|i| v[i] <= lo[i] + near * lo[i].abs().max(1.0))
        .collect();
    let upper = (0..v.len())
        .map(|i| v[i] >= hi[i] - near * hi[i].abs().max(1.0))
        .collect();
    (lower, upper)
}

/// Whether a multiplier has the sign that holds its variable or row at the bound it is near
/// (KKT convention: negative at a lower, positive at an upper bound; either at both, an
/// equality; none away from both).
fn sign_fits(at_lower: bool, at_upper: bool, mult: f64) -> bool {
    match (at_lower, at_upper) {
        (true, true) => true,
        (true, false) => mult <= 0.0,
        (false, true) => mult >= 0.0,
        (false, false) => false,
    }
}
