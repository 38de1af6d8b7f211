//! Globalization: the filter line search along the QP step, with second-order corrections
//! (Waechter & Biegler 2006, Algorithm A, steps; see [`crate::filter`]).
//!
//! Trial points `x + alpha d` (projected onto the bounds) are judged by the filter; when the
//! full step is rejected because the violation grew, up to `max_soc` second-order corrections
//! (the QP with `c(x + d) - J d` in place of `c`, cheap on the active-set path) are tried
//! before backtracking. Below the smallest step (W-B eq. 23) the restoration phase takes over.
//! The multipliers become the QP's estimates of the accepted step.

use crate::Nlp;
use crate::filter::{Verdict, alpha_min, judge};
use crate::solution::SqpStatus;
use crate::solver::{Run, SqpSolver, Stop};
use crate::sparse::inf_norm;
use crate::step::Step;

/// Second-order corrections stop when the violation shrinks by less than this factor.
const KAPPA_SOC: f64 = 0.99;

impl<N: Nlp> SqpSolver<N> {
    /// Line search along `Work::d` from the current iterate; on success the current iterate is
    /// the accepted trial point.
    pub(crate) fn line_search(&mut self, run: &mut Run, step: &Step) -> Result<(), Stop> {
        let n = self.n;
        let theta_k = self.theta();
        let phi_k = self.w.f;
        let gd = step.gd;
        let dnorm = inf_norm(&self.w.d);
        run.info.step_norm = dnorm;
        run.info.qp_iterations = step.qp_iterations;
        run.info.active_set = step.active_set;
        run.info.restoration = false;
        run.info.relaxed = step.feasibility;
        run.info.second_order_correction = false;
        // Keep the step's multipliers: a rejected correction overwrites them.
        self.w.lam_keep.copy_from_slice(&self.w.lam_qp);
        self.w.zx_keep.copy_from_slice(&self.w.zx_qp);

        // A step at round-off level: nothing to gain here; take it (IPOPT's tiny step).
        let xnorm = inf_norm(&self.w.x);
        if dnorm <= 10.0 * f64::EPSILON * (1.0 + xnorm) {
            self.set_trial(1.0, false);
            let ft = self
                .eval_trial(&mut run.st)
                .map_err(|e| (SqpStatus::NumericalError, e))?;
            return self.commit(run, ft, 1.0, false, Verdict::FType, false);
        }

        let amin = alpha_min(gd, theta_k, run.theta_min, &self.fp).max(self.settings.min_step);
        let mut alpha = 1.0;
        let soc_allowed = self.settings.second_order_correction && self.m > 0;
        loop {
            self.set_trial(alpha, false);
            let trial = self.eval_trial(&mut run.st);
            if trial.is_err() && self.cancelled() {
                // The evaluation was aborted by the cancel flag: backtracking would only
                // repeat that; stop at the accepted iterate.
                return Err((SqpStatus::UserStop, trial.err().unwrap_or_default()));
            }
            let (theta_t, phi_t) = match &trial {
                Ok(ft) => (self.theta_trial(), *ft),
                Err(_) => (f64::INFINITY, f64::INFINITY),
            };
            let mut verdict = judge(
                &self.filter,
                &self.fp,
                run.theta_min,
                theta_k,
                phi_k,
                gd,
                alpha,
                theta_t,
                phi_t,
            );
            // A feasibility step (the linearization could not be satisfied) must reduce the
            // violation, not only the objective.
            if step.feasibility
                && verdict != Verdict::Reject
                && !(theta_t <= (1.0 - self.fp.gamma_theta) * theta_k)
            {
                verdict = Verdict::Reject;
            }
            if verdict != Verdict::Reject {
                if step.damped {
                    // The feasibility QP's damping acts as a trust region.
                    run.zeta = if alpha == 1.0 {
                        (run.zeta / 4.0).max(1e-10)
                    } else {
                        (run.zeta * 4.0).min(1e2)
                    };
                }
                return self.commit(run, phi_t, alpha, false, verdict, step.feasibility);
            }
            if alpha == 1.0
                && soc_allowed
                && !step.feasibility
                && trial.is_ok()
                && theta_t >= theta_k
            {
                let mut theta_prev = theta_t;
                for _ in 0..self.settings.max_soc {
                    if !self.soc_step(run, step.active_set) {
                        break;
                    }
                    self.set_trial(1.0, true);
                    let Ok(fs) = self.eval_trial(&mut run.st) else {
                        break;
                    };
                    let theta_s = self.theta_trial();
                    let v = judge(
                        &self.filter,
                        &self.fp,
                        run.theta_min,
                        theta_k,
                        phi_k,
                        gd,
                        1.0,
                        theta_s,
                        fs,
                    );
                    if v != Verdict::Reject {
                        run.st.soc_accepted += 1;
                        return self.commit(run, fs, 1.0, true, v, step.feasibility);
                    }
                    if theta_s > KAPPA_SOC * theta_prev {
                        break;
                    }
                    theta_prev = theta_s;
                }
                self.w.lam_qp.copy_from_slice(&self.w.lam_keep);
                self.w.zx_qp.copy_from_slice(&self.w.zx_keep);
            }
            alpha *= self.settings.backtrack;
            if alpha < amin {
                break;
            }
        }
        // No acceptable step along d: feasibility restoration (only meaningful when infeasible).
        let _ = n;
        run.info.step_length = 0.0;
        run.diag.message = format!(
            "line search: no acceptable step down to alpha = {amin:.1e} (violation {theta_k:.2e})"
        );
        self.restoration(run)
    }

    /// `xt = clamp(x + alpha d)` (or `x + dsoc` for a correction).
    pub(crate) fn set_trial(&mut self, alpha: f64, soc: bool) {
        let dir = if soc { &self.w.dsoc } else { &self.w.d };
        for j in 0..self.n {
            self.w.xt[j] = (self.w.x[j] + alpha * dir[j]).clamp(self.raw.xl[j], self.raw.xu[j]);
        }
    }

    /// Accepts the trial point: filter update (h-type steps), multipliers, derivatives. After a
    /// feasibility step (which has no multipliers) they are the least-squares estimate at the
    /// new point.
    #[allow(clippy::too_many_arguments)]
    fn commit(
        &mut self,
        run: &mut Run,
        ft: f64,
        alpha: f64,
        soc: bool,
        verdict: Verdict,
        relaxed: bool,
    ) -> Result<(), Stop> {
        if verdict == Verdict::HType {
            let (t, p) = (self.theta(), self.w.f);
            self.filter.add(t, p, &self.fp);
        }
        run.info.step_length = alpha;
        run.info.second_order_correction = soc;
        // Multipliers move with the step towards the QP's estimates (an accepted second-order
        // correction counts as a full step).
        let a = if soc { 1.0 } else { alpha };
        for (l, q) in self.w.lam.iter_mut().zip(&self.w.lam_qp) {
            *l += a * (q - *l);
        }
        for (z, q) in self.w.zx.iter_mut().zip(&self.w.zx_qp) {
            *z += a * (q - *z);
        }
        self.accept_trial(ft, &mut run.st).map_err(|e| {
            (
                SqpStatus::NumericalError,
                format!("derivative evaluation failed at an accepted point: {e}"),
            )
        })?;
        if relaxed {
            self.reset_multipliers(run);
        }
        Ok(())
    }

    /// Multipliers from scratch at the current point: least squares on the equality rows,
    /// zero elsewhere (as at a start without multipliers).
    pub(crate) fn reset_multipliers(&mut self, run: &mut Run) {
        self.w.lam.fill(0.0);
        self.w.zx.fill(0.0);
        if self.hess.strategy != crate::hessian::Strategy::GaussNewton {
            self.least_squares_multipliers(run);
        }
    }
}
