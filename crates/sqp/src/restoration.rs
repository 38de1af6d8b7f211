//! Feasibility restoration: when the linearized constraints are inconsistent (verified) or the
//! line search finds no acceptable step, the solver minimizes the constraint violation
//! `psi(x) = 1/2 ||viol(c(x))||^2` alone, by Levenberg-Marquardt steps with the bounds kept
//! (the feasibility QP of [`crate::step`]) and an Armijo line search on `psi`, until the point
//! is acceptable to the filter with at most `0.9` of the violation where restoration started
//! (W-B 2006, section 3.3, with a Gauss-Newton restoration instead of an interior point one).
//! The damping `zeta` shrinks after good full steps (quadratic convergence to a feasible point
//! when the Jacobian has full row rank) and grows after short ones. If no step reduces the
//! violation even at the smallest damping, the problem is locally infeasible there.

use crate::Nlp;
use crate::solution::SqpStatus;
use crate::solver::{Run, SqpSolver, Stop};
use crate::sparse::{inf_norm, j_mul};
use crate::termination::viol;

const ZETA_MIN: f64 = 1e-12;
const ZETA_MAX: f64 = 1e4;

impl<N: Nlp> SqpSolver<N> {
    /// Signed violation of row `i` of `c` (positive above the upper bound).
    fn signed_viol(&self, c: &[f64], i: usize) -> f64 {
        let (lo, hi) = (self.scaled.cl[i], self.scaled.cu[i]);
        if c[i] > hi {
            c[i] - hi
        } else if c[i] < lo {
            c[i] - lo
        } else {
            0.0
        }
    }

    /// 1/2 ||viol(c)||^2.
    fn psi(&self, c: &[f64]) -> f64 {
        (0..self.m)
            .map(|i| {
                let v = viol(c[i], self.scaled.cl[i], self.scaled.cu[i]);
                0.5 * v * v
            })
            .sum()
    }

    /// Runs the restoration phase from the current iterate. `Ok` when the filter accepts the
    /// point it reached (the next QP's multipliers are then taken whole).
    pub(crate) fn restoration(&mut self, run: &mut Run) -> Result<(), Stop> {
        let theta_r = self.theta();
        let f_r = self.w.f;
        if theta_r <= 1e-3 * run.theta_min {
            return Err((
                SqpStatus::LineSearchFailure,
                format!(
                    "{}; the point is feasible (violation {theta_r:.2e}), so restoration cannot help",
                    run.diag.message
                ),
            ));
        }
        self.filter.add(theta_r, f_r, &self.fp);
        run.st.restorations += 1;
        let (n, m) = (self.n, self.m);
        for _ in 0..self.settings.restoration_max_iter {
            self.record_kkt(run);
            if let Some(stop) = self.checkpoint(run) {
                return Err(stop);
            }
            run.iter += 1;
            run.st.restoration_iterations += 1;
            let (_, _) = self.feasibility_qp(run, run.zeta)?;
            let psi0 = self.psi(&self.w.c);
            let psi_lin = 0.5 * self.w.cq.iter().map(|r| r * r).sum::<f64>();
            let pred = psi0 - psi_lin;
            // Slope of psi along d: sum_i v_i (J d)_i.
            j_mul(&self.jp, &self.w.jv, &self.w.d, &mut self.w.jd);
            let slope: f64 = (0..m)
                .map(|i| self.signed_viol(&self.w.c, i) * self.w.jd[i])
                .sum();
            run.info.restoration = true;
            run.info.relaxed = false;
            run.info.clipped = false;
            run.info.active_set = false;
            run.info.second_order_correction = false;
            run.info.step_norm = inf_norm(&self.w.d);
            run.info.augmentation = 0.0;
            run.info.regularization = run.zeta;
            if !(pred > 1e-12 * psi0) || !(slope < 0.0) {
                if run.zeta <= 10.0 * ZETA_MIN {
                    return Err((
                        SqpStatus::LocallyInfeasible,
                        format!(
                            "the constraint violation {:.3e} (l1) cannot be reduced: a stationary point of the least-squares violation within the bounds",
                            self.theta()
                        ),
                    ));
                }
                run.zeta = (run.zeta * 1e-3).max(ZETA_MIN);
                continue;
            }
            let mut alpha = 1.0;
            let accepted = loop {
                self.set_trial(alpha, false);
                if let Ok(ft) = self.eval_trial(&mut run.st) {
                    let psit = self.psi(&self.w.ct);
                    if psit <= psi0 + 1e-4 * alpha * slope {
                        break Some((ft, psit));
                    }
                }
                alpha *= 0.5;
                if alpha < 1e-10 {
                    break None;
                }
            };
            let Some((ft, psit)) = accepted else {
                run.zeta = (run.zeta * 100.0).min(ZETA_MAX);
                continue;
            };
            let ratio = (psi0 - psit) / pred;
            if alpha == 1.0 && ratio > 0.5 {
                run.zeta = (run.zeta / 10.0).max(ZETA_MIN);
            } else if alpha < 1.0 {
                run.zeta = (run.zeta * 4.0).min(ZETA_MAX);
            }
            run.info.step_length = alpha;
            self.accept_trial(ft, &mut run.st).map_err(|e| {
                (
                    SqpStatus::NumericalError,
                    format!("derivative evaluation failed in restoration: {e}"),
                )
            })?;
            let theta = self.theta();
            if theta <= 0.9 * theta_r && self.filter.acceptable(theta, self.w.f) {
                let _ = n;
                self.reset_multipliers(run);
                return Ok(());
            }
        }
        Err((
            SqpStatus::LineSearchFailure,
            format!(
                "feasibility restoration did not reach a point acceptable to the filter in {} iterations (violation {:.2e}, was {theta_r:.2e})",
                self.settings.restoration_max_iter,
                self.theta()
            ),
        ))
    }
}
