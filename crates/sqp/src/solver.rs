//! The SQP driver: [`SqpSolver`] and its iteration loop.
//!
//! One iteration, each part in its own module:
//! 1. termination test on the scaled KKT error ([`crate::termination`]);
//! 2. the QP Hessian `P`, positive definite with as much exact curvature as possible
//!    ([`crate::hessian::HessianModel`]);
//! 3. the QP step: active-set solve or Clarabel, checked infeasibility ([`crate::step`]);
//! 4. the filter line search with second-order corrections ([`crate::linesearch`]);
//! 5. when the QP is infeasible or the line search fails: feasibility restoration
//!    ([`crate::restoration`]).

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::filter::{Filter, FilterParams};
use crate::hessian::{HessianModel, Strategy};
use crate::nlp::{CscPattern, Nlp};
use crate::observer::{IterationInfo, SqpObserver};
use crate::qp::{BoundInfo, ClarabelQp, QpLayout, timed};
use crate::settings::{ScalingMethod, SqpSettings};
use crate::solution::{
    Diagnostics, KktResiduals, Multipliers, QpStatus, SqpError, SqpSolution, SqpStats, SqpStatus,
    ViolatedConstraint,
};
use crate::sparse::{all_finite, inf_norm, jt_mul_add};
use crate::step::{ActiveSet, Activity};
use crate::termination::{self, AcceptableCounter, KktInput, viol};

/// Work vectors, allocated once in [`SqpSolver::new`].
pub(crate) struct Work {
    /// Current iterate and its (scaled) values and derivatives.
    pub x: Vec<f64>,
    pub f: f64,
    pub c: Vec<f64>,
    pub g: Vec<f64>,
    pub jv: Vec<f64>,
    /// Trial point and its values.
    pub xt: Vec<f64>,
    pub ct: Vec<f64>,
    /// QP step, second-order correction step.
    pub d: Vec<f64>,
    pub dsoc: Vec<f64>,
    /// Constraint values the QP linearizes (c, or the second-order correction's shift).
    pub cq: Vec<f64>,
    pub jd: Vec<f64>,
    /// Multipliers (scaled problem) and the QP's estimates.
    pub lam: Vec<f64>,
    pub zx: Vec<f64>,
    pub lam_qp: Vec<f64>,
    pub zx_qp: Vec<f64>,
    /// The main step's QP multipliers while second-order corrections are tried.
    pub lam_keep: Vec<f64>,
    pub zx_keep: Vec<f64>,
    /// lambda * constraint scale (what the NLP's Hessian callback receives).
    pub lam_s: Vec<f64>,
    /// Constraint scaling factors.
    pub sc: Vec<f64>,
    /// Gradient of the Lagrangian (work).
    pub gl: Vec<f64>,
    /// n-vector work.
    pub tn: Vec<f64>,
    /// `q` of the active-set solve.
    pub qa: Vec<f64>,
    /// The predicted active set while the active-set solve tries its models.
    pub xa_keep: Vec<i8>,
    pub ca_keep: Vec<i8>,
    /// Least-squares multipliers: variables left out of the fit, rows fitted.
    pub lsq_out: Vec<bool>,
    pub lsq_rows: Vec<bool>,
    /// BFGS: previous gradient of the Lagrangian and step.
    pub gl_old: Vec<f64>,
    pub s_bfgs: Vec<f64>,
}

/// A sparse SQP solver owning its NLP.
///
/// Built once per problem (patterns, QP layouts, symbolic factorizations);
/// [`SqpSolver::solve`] can be called repeatedly (e.g. with different starting points). See the
/// crate documentation for the algorithm.
pub struct SqpSolver<N: Nlp> {
    pub(crate) nlp: N,
    pub(crate) settings: SqpSettings,
    observer: Option<Box<dyn SqpObserver + Send>>,
    pub(crate) cancel: Option<Arc<AtomicBool>>,
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) raw: BoundInfo,
    pub(crate) scaled: BoundInfo,
    pub(crate) jp: CscPattern,
    pub(crate) hess: HessianModel,
    /// The regular QP (Clarabel).
    pub(crate) qp: ClarabelQp,
    /// The feasibility QP of the restoration phase (built on first use).
    pub(crate) feas: Option<ClarabelQp>,
    pub(crate) feas_layout: QpLayout,
    /// Active-set solver of the QP (warm start), built on first use.
    pub(crate) active: Option<ActiveSet>,
    /// The predicted active set (from the last QP).
    pub(crate) act: Activity,
    pub(crate) w: Work,
    /// Objective scaling factor.
    pub(crate) sf: f64,
    pub(crate) filter: Filter,
    pub(crate) fp: FilterParams,
    /// The last active-set solve left an active row violated (a degenerate face).
    pub(crate) face_degenerate: bool,
    /// The model of the last active-set solve.
    pub(crate) face_model: crate::step::FaceModel,
    /// `Work::g` and `Work::jv` hold the derivatives at `Work::x` (false while an evaluation
    /// is under way or after one failed or was cancelled half-way: the final KKT error is then
    /// not computed from half-filled arrays).
    pub(crate) derivs_ok: bool,
}

/// Per-solve state shared by the parts of an iteration.
pub(crate) struct Run {
    pub st: SqpStats,
    pub diag: Diagnostics,
    pub t0: Instant,
    /// Iterations so far (regular and restoration).
    pub iter: usize,
    /// Filter bounds on the violation.
    pub theta_min: f64,
    /// Restoration damping (relative), kept across calls.
    pub zeta: f64,
    /// What the observer sees.
    pub info: IterationInfo,
    pub last_qp: Option<QpStatus>,
    /// Current KKT error (drives the QP tolerance).
    pub kkt: f64,
}

fn normalize(v: &mut [f64], inf: f64) {
    for x in v {
        if *x >= inf {
            *x = f64::INFINITY;
        } else if *x <= -inf {
            *x = f64::NEG_INFINITY;
        }
    }
}

fn check_bounds<N: Nlp>(
    nlp: &N,
    lo: &[f64],
    hi: &[f64],
    what: &str,
    name: impl Fn(&N, usize) -> String,
) -> Result<(), SqpError> {
    for i in 0..lo.len() {
        if lo[i].is_nan()
            || hi[i].is_nan()
            || lo[i] > hi[i]
            || lo[i] == f64::INFINITY
            || hi[i] == f64::NEG_INFINITY
        {
            return Err(SqpError::InvalidProblem(format!(
                "{what} {} has bounds [{}, {}]: expected lower <= upper, no NaN",
                name(nlp, i),
                lo[i],
                hi[i]
            )));
        }
    }
    Ok(())
}

/// How an iteration ended, when it ends the solve.
pub(crate) type Stop = (SqpStatus, String);

impl<N: Nlp> SqpSolver<N> {
    /// Checks the NLP and settings, computes the fixed QP patterns.
    pub fn new(nlp: N, settings: SqpSettings) -> Result<Self, SqpError> {
        settings.validate()?;
        let n = nlp.num_variables();
        let m = nlp.num_constraints();
        if n == 0 {
            return Err(SqpError::InvalidProblem("the NLP has no variables".into()));
        }
        let mut xl = vec![0.0; n];
        let mut xu = vec![0.0; n];
        let mut cl = vec![0.0; m];
        let mut cu = vec![0.0; m];
        nlp.variable_bounds(&mut xl, &mut xu);
        nlp.constraint_bounds(&mut cl, &mut cu);
        for v in [&mut xl, &mut xu, &mut cl, &mut cu] {
            normalize(v, settings.infinity);
        }
        check_bounds(&nlp, &xl, &xu, "variable", |p, i| p.variable_name(i))?;
        check_bounds(&nlp, &cl, &cu, "constraint", |p, i| p.constraint_name(i))?;
        let jp = nlp.jacobian_pattern();
        if jp.nrows != m || jp.ncols != n {
            return Err(SqpError::InvalidProblem(format!(
                "jacobian_pattern is {}x{}, expected {m}x{n}",
                jp.nrows, jp.ncols
            )));
        }
        jp.check()
            .map_err(|e| SqpError::InvalidProblem(format!("jacobian_pattern: {e}")))?;

        let strategy = Strategy::resolve(settings.hessian);
        let hess = HessianModel::new(&nlp, strategy, &jp, &settings)?;

        let raw = BoundInfo { xl, xu, cl, cu };
        let layout = QpLayout::new(&jp, &raw, false);
        let feas_layout = QpLayout::new(&jp, &raw, true);
        let act = Activity::new(&layout, n, m);
        let qp = ClarabelQp::new(
            layout,
            &hess.pp,
            settings.qp_max_iter,
            settings.qp_tol,
            settings.qp_linear_solver,
        );
        let w = Work {
            x: vec![0.0; n],
            f: 0.0,
            c: vec![0.0; m],
            g: vec![0.0; n],
            jv: vec![0.0; jp.nnz()],
            xt: vec![0.0; n],
            ct: vec![0.0; m],
            d: vec![0.0; n],
            dsoc: vec![0.0; n],
            cq: vec![0.0; m],
            jd: vec![0.0; m],
            lam: vec![0.0; m],
            zx: vec![0.0; n],
            lam_qp: vec![0.0; m],
            zx_qp: vec![0.0; n],
            lam_keep: vec![0.0; m],
            zx_keep: vec![0.0; n],
            lam_s: vec![0.0; m],
            sc: vec![1.0; m],
            gl: vec![0.0; n],
            tn: vec![0.0; n],
            qa: vec![0.0; n],
            xa_keep: vec![0; n],
            ca_keep: vec![0; m],
            lsq_out: vec![false; n],
            lsq_rows: vec![false; m],
            gl_old: vec![0.0; n],
            s_bfgs: vec![0.0; n],
        };
        Ok(Self {
            nlp,
            settings,
            observer: None,
            cancel: None,
            n,
            m,
            scaled: raw.clone(),
            raw,
            jp,
            hess,
            qp,
            feas: None,
            feas_layout,
            active: None,
            act,
            w,
            sf: 1.0,
            derivs_ok: false,
            filter: Filter::new(f64::INFINITY),
            fp: FilterParams::default(),
            face_degenerate: false,
            face_model: crate::step::FaceModel::Convex,
        })
    }

    /// The NLP (e.g. to read its state after a solve).
    pub fn nlp(&self) -> &N {
        &self.nlp
    }

    /// Mutable access to the NLP (its dimensions and patterns must not change).
    pub fn nlp_mut(&mut self) -> &mut N {
        &mut self.nlp
    }

    /// Gives the NLP back.
    pub fn into_nlp(self) -> N {
        self.nlp
    }

    /// The settings in use.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// Name of the Hessian strategy in use (after resolving `Auto`), e.g. `"exact_augmented"`.
    pub fn hessian_strategy(&self) -> &'static str {
        self.hess.strategy.name()
    }

    /// Installs an observer called every iteration (replaces any previous one).
    pub fn set_observer(&mut self, observer: impl SqpObserver + Send + 'static) {
        self.observer = Some(Box::new(observer));
    }

    /// Removes the observer.
    pub fn clear_observer(&mut self) {
        self.observer = None;
    }

    /// A flag checked every iteration and after every interior-point iteration of a QP solve;
    /// setting it to true stops the solve with `UserStop` at the current iterate (e.g. from a
    /// Ctrl-C handler).
    pub fn set_cancel_flag(&mut self, flag: Arc<AtomicBool>) {
        self.qp.set_cancel_flag(flag.clone());
        self.cancel = Some(flag);
    }

    // ---------------------------------------------------------------- evaluations (scaled)

    /// f at the trial point (`trial`) or the current point, scaled.
    pub(crate) fn eval_f(&mut self, trial: bool, st: &mut SqpStats) -> Result<f64, String> {
        let x = if trial { &self.w.xt } else { &self.w.x };
        st.objective_evals += 1;
        let nlp = &mut self.nlp;
        match timed(&mut st.eval_time, || nlp.objective(x)) {
            Ok(v) if v.is_finite() => Ok(v * self.sf),
            Ok(v) => Err(format!("objective is {v}")),
            Err(e) => Err(e.to_string()),
        }
    }

    /// c at the trial point (into `ct`) or the current point (into `c`), scaled.
    pub(crate) fn eval_c(&mut self, trial: bool, st: &mut SqpStats) -> Result<(), String> {
        if self.m == 0 {
            return Ok(());
        }
        let (x, out) = if trial {
            (&self.w.xt, &mut self.w.ct)
        } else {
            (&self.w.x, &mut self.w.c)
        };
        st.constraint_evals += 1;
        let nlp = &mut self.nlp;
        timed(&mut st.eval_time, || nlp.constraints(x, out)).map_err(|e| e.to_string())?;
        for (v, s) in out.iter_mut().zip(&self.w.sc) {
            *v *= s;
        }
        if !all_finite(out) {
            return Err("constraint values contain NaN/Inf".into());
        }
        Ok(())
    }

    /// f and c at the trial point `xt`.
    pub(crate) fn eval_trial(&mut self, st: &mut SqpStats) -> Result<f64, String> {
        let f = self.eval_f(true, st)?;
        self.eval_c(true, st)?;
        Ok(f)
    }

    /// Gradient and Jacobian at the current point, scaled.
    pub(crate) fn eval_derivs(&mut self, st: &mut SqpStats) -> Result<(), String> {
        self.derivs_ok = false;
        let x = &self.w.x;
        st.gradient_evals += 1;
        let nlp = &mut self.nlp;
        let g = &mut self.w.g;
        timed(&mut st.eval_time, || nlp.gradient(x, g)).map_err(|e| e.to_string())?;
        for v in g.iter_mut() {
            *v *= self.sf;
        }
        if !all_finite(g) {
            return Err("gradient contains NaN/Inf".into());
        }
        if self.m > 0 {
            st.jacobian_evals += 1;
            let jv = &mut self.w.jv;
            timed(&mut st.eval_time, || nlp.jacobian_values(x, jv)).map_err(|e| e.to_string())?;
            for (k, v) in jv.iter_mut().enumerate() {
                *v *= self.w.sc[self.jp.rowval[k]];
            }
            if !all_finite(jv) {
                return Err("Jacobian contains NaN/Inf".into());
            }
        }
        self.derivs_ok = true;
        Ok(())
    }

    /// Moves the trial point (`xt`, `ct`, value `f`) into the current point and evaluates the
    /// derivatives there.
    pub(crate) fn accept_trial(&mut self, f: f64, st: &mut SqpStats) -> Result<(), String> {
        if self.hess.bfgs.is_some() {
            // gl_old = grad L(x_old, lambda) with the old derivatives, before they change.
            self.w.gl_old.copy_from_slice(&self.w.g);
            jt_mul_add(&self.jp, &self.w.jv, &self.w.lam, &mut self.w.gl_old);
            for j in 0..self.n {
                self.w.s_bfgs[j] = self.w.xt[j] - self.w.x[j];
            }
        }
        std::mem::swap(&mut self.w.x, &mut self.w.xt);
        std::mem::swap(&mut self.w.c, &mut self.w.ct);
        self.w.f = f;
        self.eval_derivs(st)?;
        if let Some(b) = self.hess.bfgs.as_mut() {
            let gl = &mut self.w.gl;
            gl.copy_from_slice(&self.w.g);
            jt_mul_add(&self.jp, &self.w.jv, &self.w.lam, gl);
            for j in 0..self.n {
                gl[j] -= self.w.gl_old[j];
            }
            b.update(&self.w.s_bfgs, gl);
        }
        Ok(())
    }

    // ---------------------------------------------------------------- measures

    /// l1 and max of the scaled constraint violation of `c`.
    pub(crate) fn theta_of(&self, c: &[f64]) -> (f64, f64) {
        let mut s = 0.0;
        let mut mx = 0.0f64;
        for i in 0..self.m {
            let v = viol(c[i], self.scaled.cl[i], self.scaled.cu[i]);
            s += v;
            mx = mx.max(v);
        }
        (s, mx)
    }

    /// l1 violation at the current point.
    pub(crate) fn theta(&self) -> f64 {
        self.theta_of(&self.w.c).0
    }

    /// l1 violation at the trial point.
    pub(crate) fn theta_trial(&self) -> f64 {
        self.theta_of(&self.w.ct).0
    }

    /// Scaled KKT residuals at the current point with the current multipliers (`qp` false) or
    /// the QP's estimates (`qp` true).
    /// The KKT error at the current iterate (its multipliers), recorded in `run` and its
    /// iteration info.
    pub(crate) fn record_kkt(&mut self, run: &mut Run) -> KktResiduals {
        let kkt = self.kkt(false);
        run.kkt = kkt.overall;
        run.info.constraint_violation = kkt.constraint_violation;
        run.info.stationarity = kkt.dual;
        run.info.complementarity = kkt.complementarity;
        run.info.kkt_error = kkt.overall;
        kkt
    }

    pub(crate) fn kkt(&mut self, qp: bool) -> KktResiduals {
        let (lam, zx) = if qp {
            (&self.w.lam_qp, &self.w.zx_qp)
        } else {
            (&self.w.lam, &self.w.zx)
        };
        let k = KktInput {
            x: &self.w.x,
            c: &self.w.c,
            g: &self.w.g,
            jp: &self.jp,
            jv: &self.w.jv,
            lam,
            zx,
            scaled: &self.scaled,
            raw: &self.raw,
            sc: &self.w.sc,
        };
        termination::kkt_residuals(&k, &mut self.w.gl)
    }

    /// Whether the cancel flag is set.
    pub(crate) fn cancelled(&self) -> bool {
        self.cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// Observer call, limits and the cancel flag; `Some` ends the solve.
    pub(crate) fn checkpoint(&mut self, run: &mut Run) -> Option<Stop> {
        run.info.iteration = run.iter;
        run.info.objective = self.w.f / self.sf;
        run.info.elapsed = run.t0.elapsed().as_secs_f64();
        if let Some(obs) = self.observer.as_mut()
            && obs.observe(&run.info) == ControlFlow::Break(())
        {
            return Some((SqpStatus::UserStop, "stopped by the observer".into()));
        }
        let s = &self.settings;
        if run.iter >= s.max_iter {
            return Some((
                SqpStatus::IterationLimit,
                format!(
                    "iteration limit {} reached (KKT error {:.2e})",
                    s.max_iter, run.kkt
                ),
            ));
        }
        if let Some(tl) = s.time_limit
            && run.t0.elapsed().as_secs_f64() > tl
        {
            return Some((
                SqpStatus::TimeLimit,
                format!("time limit {tl} s reached (KKT error {:.2e})", run.kkt),
            ));
        }
        if self.cancelled() {
            return Some((
                SqpStatus::UserStop,
                "cancelled through the cancel flag".into(),
            ));
        }
        None
    }

    // ---------------------------------------------------------------- solve

    /// Solves from `x0` (projected onto the variable bounds), optionally with starting
    /// multipliers. Errors only for malformed input; how the solve ended is in the status.
    pub fn solve(
        &mut self,
        x0: &[f64],
        multipliers: Option<&Multipliers>,
    ) -> Result<SqpSolution, SqpError> {
        let n = self.n;
        self.check_input(x0, multipliers)?;
        let mut run = Run {
            st: SqpStats::default(),
            diag: Diagnostics::default(),
            t0: Instant::now(),
            iter: 0,
            theta_min: 0.0,
            zeta: 1e-3,
            info: IterationInfo::default(),
            last_qp: None,
            kkt: f64::INFINITY,
        };
        for j in 0..n {
            self.w.x[j] = x0[j].clamp(self.raw.xl[j], self.raw.xu[j]);
        }
        self.hess.reset(&self.settings);
        self.hess.exact_allowed = false;
        self.act.forget();
        self.act.failures = 0;
        if let Some(a) = self.active.as_mut() {
            a.factored = false;
        }
        self.qp.rebuild = true;
        self.qp.refine = false;
        if let Some(f) = self.feas.as_mut() {
            f.rebuild = true;
            f.refine = false;
        }
        if let Err(e) = self.initialize(multipliers, &mut run) {
            run.diag.message = format!("evaluation at the starting point failed: {e}");
            // An NLP that checks the cancel flag inside its evaluations fails them once it is
            // set: that is a stop request, not a numerical error.
            let status = if self.cancelled() {
                SqpStatus::UserStop
            } else {
                SqpStatus::NumericalError
            };
            return Ok(self.finish(status, f64::NAN, run));
        }
        let theta0 = self.theta();
        self.filter.reset(1e4 * theta0.max(1.0));
        run.theta_min = 1e-4 * theta0.max(1.0);

        let mut acceptable = AcceptableCounter::default();
        let status = loop {
            let kkt = self.record_kkt(&mut run);
            let count = acceptable.record(&kkt, &self.settings);
            let done = if termination::converged(&kkt, &self.settings) {
                Some((
                    SqpStatus::Converged,
                    format!(
                        "KKT error {:.2e} <= tol {:.1e}",
                        kkt.overall, self.settings.tol
                    ),
                ))
            } else if self.settings.acceptable_iter > 0 && count >= self.settings.acceptable_iter {
                Some((
                    SqpStatus::Acceptable,
                    format!(
                        "KKT error {:.2e} stayed below acceptable_tol {:.1e} for {count} iterations",
                        kkt.overall, self.settings.acceptable_tol
                    ),
                ))
            } else {
                None
            };
            if let Some((status, message)) = done {
                // The observer sees the final iterate (and may still stop the run).
                let (status, message) = self
                    .checkpoint_observe_only(&mut run)
                    .unwrap_or((status, message));
                run.diag.message = message;
                break status;
            }
            if let Some((st, msg)) = self.checkpoint(&mut run) {
                run.diag.message = msg;
                break if st != SqpStatus::UserStop && termination::acceptable(&kkt, &self.settings)
                {
                    SqpStatus::Acceptable
                } else {
                    st
                };
            }
            run.iter += 1;
            // Exact curvature once the iterate is close to a KKT point (block-structured NLPs;
            // see HessianModel::exact_allowed).
            if kkt.overall <= self.settings.exact_hessian_tol {
                self.hess.exact_allowed = true;
            }
            match self.iteration(&mut run) {
                Ok(()) => {}
                Err((st, msg)) => {
                    run.diag.message = msg;
                    if self.cancelled() {
                        // Whatever failed (an evaluation aborted by the flag, a QP), the run
                        // was asked to stop: the accepted iterate is the answer.
                        break SqpStatus::UserStop;
                    }
                    let kkt = self.kkt(false);
                    break if matches!(st, SqpStatus::LineSearchFailure | SqpStatus::QpFailure(_))
                        && termination::acceptable(&kkt, &self.settings)
                    {
                        SqpStatus::Acceptable
                    } else {
                        st
                    };
                }
            }
        };
        run.diag.last_qp_status = run.last_qp;
        let f = self.w.f;
        Ok(self.finish(status, f, run))
    }

    /// The observer sees the final iterate (the loop ends before `checkpoint`).
    fn checkpoint_observe_only(&mut self, run: &mut Run) -> Option<Stop> {
        run.info.iteration = run.iter;
        run.info.objective = self.w.f / self.sf;
        run.info.elapsed = run.t0.elapsed().as_secs_f64();
        if let Some(obs) = self.observer.as_mut()
            && obs.observe(&run.info) == ControlFlow::Break(())
        {
            return Some((SqpStatus::UserStop, "stopped by the observer".into()));
        }
        None
    }

    fn check_input(&self, x0: &[f64], multipliers: Option<&Multipliers>) -> Result<(), SqpError> {
        let (n, m) = (self.n, self.m);
        if x0.len() != n {
            return Err(SqpError::InvalidInput {
                what: "x0",
                reason: format!("length {} but the NLP has {n} variables", x0.len()),
            });
        }
        if let Some(j) = x0.iter().position(|v| !v.is_finite()) {
            return Err(SqpError::InvalidInput {
                what: "x0",
                reason: format!("entry {j} ({}) is {}", self.nlp.variable_name(j), x0[j]),
            });
        }
        if let Some(mu) = multipliers {
            if mu.lambda.len() != m || !all_finite(&mu.lambda) {
                return Err(SqpError::InvalidInput {
                    what: "multipliers.lambda",
                    reason: format!("expected {m} finite values, got {}", mu.lambda.len()),
                });
            }
            if !(mu.bound_multipliers.is_empty() || mu.bound_multipliers.len() == n)
                || !all_finite(&mu.bound_multipliers)
            {
                return Err(SqpError::InvalidInput {
                    what: "multipliers.bound_multipliers",
                    reason: format!(
                        "expected {n} finite values (or none), got {}",
                        mu.bound_multipliers.len()
                    ),
                });
            }
        }
        Ok(())
    }

    /// Evaluates at the (projected) start, computes the scaling and the starting multipliers.
    fn initialize(
        &mut self,
        multipliers: Option<&Multipliers>,
        run: &mut Run,
    ) -> Result<(), String> {
        let m = self.m;
        self.sf = 1.0;
        self.w.sc.fill(1.0);
        self.scaled = self.raw.clone();
        let st = &mut run.st;
        let f = self.eval_f(false, st)?;
        self.eval_c(false, st)?;
        self.eval_derivs(st)?;
        let mut f = f;
        if self.settings.scaling == ScalingMethod::GradientBased {
            let gmax = self.settings.scaling_max_gradient;
            let fmin = self.settings.scaling_min_factor;
            let gn = inf_norm(&self.w.g);
            self.sf = if gn > gmax {
                (gmax / gn).max(fmin)
            } else {
                1.0
            };
            let rowmax = &mut self.w.cq;
            rowmax.fill(0.0);
            for (k, &r) in self.jp.rowval.iter().enumerate() {
                rowmax[r] = rowmax[r].max(self.w.jv[k].abs());
            }
            for i in 0..m {
                self.w.sc[i] = if rowmax[i] > gmax {
                    (gmax / rowmax[i]).max(fmin)
                } else {
                    1.0
                };
            }
            f *= self.sf;
            for v in self.w.g.iter_mut() {
                *v *= self.sf;
            }
            for i in 0..m {
                self.w.c[i] *= self.w.sc[i];
            }
            for (k, &r) in self.jp.rowval.iter().enumerate() {
                self.w.jv[k] *= self.w.sc[r];
            }
            for i in 0..m {
                self.scaled.cl[i] = self.raw.cl[i] * self.w.sc[i];
                self.scaled.cu[i] = self.raw.cu[i] * self.w.sc[i];
            }
        }
        self.w.f = f;
        // Multipliers in the scaled problem: lambda~ = lambda * sf / sc, z~ = z * sf.
        self.w.lam.fill(0.0);
        self.w.zx.fill(0.0);
        if let Some(mu) = multipliers {
            for i in 0..m {
                self.w.lam[i] = mu.lambda[i] * self.sf / self.w.sc[i];
            }
            for j in 0..mu.bound_multipliers.len() {
                self.w.zx[j] = mu.bound_multipliers[j] * self.sf;
            }
        } else if self.hess.strategy != Strategy::GaussNewton {
            self.least_squares_multipliers(run);
            // A start that already satisfies the constraints may be a solution (a saved
            // solution as the guess): its multipliers are estimated before the first step.
            if self.kkt(false).primal <= self.settings.tol {
                self.certify_start(run);
            }
        }
        run.info = IterationInfo {
            objective: f / self.sf,
            ..IterationInfo::default()
        };
        Ok(())
    }

    /// One iteration: Hessian, QP step, line search (or restoration), acceptance.
    fn iteration(&mut self, run: &mut Run) -> Result<(), Stop> {
        let step = match self.qp_step(run) {
            Ok(step) => step,
            Err(crate::step::StepError::Stop(st, msg)) => return Err((st, msg)),
        };
        // The QP multipliers may already certify optimality at x.
        let kkt_qp = self.kkt(true);
        if termination::converged(&kkt_qp, &self.settings) {
            self.w.lam.copy_from_slice(&self.w.lam_qp);
            self.w.zx.copy_from_slice(&self.w.zx_qp);
            return Ok(());
        }
        self.line_search(run, &step)
    }

    /// Builds the solution (unscaled) from the current work vectors.
    fn finish(&mut self, status: SqpStatus, f_scaled: f64, mut run: Run) -> SqpSolution {
        let kkt = if f_scaled.is_nan() || !self.derivs_ok {
            KktResiduals {
                overall: f64::NAN,
                ..Default::default()
            }
        } else {
            self.kkt(false)
        };
        let (n, m) = (self.n, self.m);
        let sf = self.sf;
        let lambda: Vec<f64> = (0..m).map(|i| self.w.lam[i] * self.w.sc[i] / sf).collect();
        let bound_multipliers: Vec<f64> = (0..n).map(|j| self.w.zx[j] / sf).collect();
        let mut violated: Vec<ViolatedConstraint> = (0..m)
            .filter_map(|i| {
                let v = self.w.c[i] / self.w.sc[i];
                let vi = viol(v, self.raw.cl[i], self.raw.cu[i]);
                (vi > 0.0 || v.is_nan()).then(|| ViolatedConstraint {
                    index: i,
                    name: String::new(),
                    value: v,
                    lower: self.raw.cl[i],
                    upper: self.raw.cu[i],
                    violation: if v.is_nan() { f64::INFINITY } else { vi },
                })
            })
            .collect();
        violated.sort_by(|a, b| b.violation.total_cmp(&a.violation));
        violated.truncate(10);
        for v in &mut violated {
            v.name = self.nlp.constraint_name(v.index);
        }
        run.diag.most_violated = violated;
        run.st.iterations = run.iter;
        run.st.total_time = run.t0.elapsed();
        SqpSolution {
            x: self.w.x.clone(),
            lambda,
            bound_multipliers,
            objective: f_scaled / sf,
            objective_scale: sf,
            constraint_scale: self.w.sc.clone(),
            status,
            kkt,
            stats: run.st,
            diagnostics: run.diag,
        }
    }
}
