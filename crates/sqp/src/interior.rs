//! The interior (barrier Newton) step, taken while the QP is inconsistent.
//!
//! Far from feasibility the linearized constraints and the bounds often have no common point
//! (collocation guesses violate the dynamics by 1e2). A least-squares step with the bounds held
//! hard then runs variables onto their bounds, where the model can lose the curvature it needs
//! (a fiber at its length bound with a slack tendon has no force gradient: a stationary point of
//! the violation, not a solution). An interior-point method does not get there: it solves the
//! linearized equalities exactly with the bounds replaced by a log barrier and never steps onto
//! a bound. This step does the same, once:
//! ```text
//!   [ P + Sigma   J_E' ] [ d ]   [ -(q - mu/s_L + mu/s_U) ]
//!   [ J_E       -eps I ] [ l ] = [ t_E - c_E               ],   Sigma = mu (1/s_L^2 + 1/s_U^2)
//! ```
//! (`s` the distances to the bounds, `P`, `q` the convex QP's, `E` the equality rows and the
//! violated inequality rows at their nearest bound), then the fraction-to-boundary rule
//! (`x + d` keeps at least `1 - TAU` of every distance to a bound; Waechter & Biegler 2006,
//! eq. 15) scales `d`. The filter line search judges it as a feasibility step; once the QP is
//! consistent the regular SQP step takes over.

use crate::Nlp;
use crate::solver::{Run, SqpSolver};
use crate::sparse::{all_finite, inf_norm};
use crate::step::{ActiveSet, Step};

/// Fraction-to-boundary parameter (IPOPT's tau_min).
const TAU: f64 = 0.99;
/// Barrier parameter of the step (scaled problem).
const MU: f64 = 1e-1;
/// Static regularization of the constraint rows.
const EPS: f64 = 1e-8;

impl<N: Nlp> SqpSolver<N> {
    /// The interior step into `Work::d`, or `None` when its factorization fails or it is not
    /// finite.
    pub(crate) fn interior_step(&mut self, run: &mut Run, qp_iterations: usize) -> Option<Step> {
        let (n, m) = (self.n, self.m);
        if self.active.is_none() {
            self.active = Some(ActiveSet::new(&self.hess.pp, &self.jp));
        }
        let t = std::time::Instant::now();
        let a = self.active.as_mut().expect("active set");
        a.factored = false;
        let sb = &self.scaled;
        let x = &self.w.x;
        let xa = &self.act.xa;
        let pp = &self.hess.pp;
        let p = &self.qp.p;
        let mu = MU;
        // Barrier gradient and curvature per variable (fixed variables are held: d = 0).
        let (bg, bs) = (&mut self.w.tn, &mut self.w.qa);
        for j in 0..n {
            bg[j] = 0.0;
            bs[j] = 0.0;
            if xa[j] == 2 {
                continue;
            }
            let floor = 1e-10 * (1.0 + x[j].abs());
            if sb.xl[j].is_finite() {
                let s = (x[j] - sb.xl[j]).max(floor);
                bg[j] -= mu / s;
                bs[j] += mu / (s * s);
            }
            if sb.xu[j].is_finite() {
                let s = (sb.xu[j] - x[j]).max(floor);
                bg[j] += mu / s;
                bs[j] += mu / (s * s);
            }
        }
        a.vals.fill(0.0);
        for j in 0..n {
            for k in pp.colptr[j]..pp.colptr[j + 1] {
                let r = pp.rowval[k];
                if xa[j] != 2 && xa[r] != 2 {
                    a.vals[a.p_pos[k]] = p[k];
                }
            }
            let kd = a.p_pos[self.hess.p_diag[j]];
            if xa[j] == 2 {
                a.vals[kd] = 1.0;
            } else {
                a.vals[kd] += bs[j];
            }
        }
        // Rows: equalities, and violated inequalities at their nearest bound.
        let c = &self.w.c;
        let target = |i: usize| -> Option<f64> {
            if sb.cl[i] == sb.cu[i] || c[i] < sb.cl[i] {
                Some(sb.cl[i])
            } else if c[i] > sb.cu[i] {
                Some(sb.cu[i])
            } else {
                None
            }
        };
        for j in 0..n {
            if xa[j] == 2 {
                continue;
            }
            for k in self.jp.colptr[j]..self.jp.colptr[j + 1] {
                if target(self.jp.rowval[k]).is_some() {
                    a.vals[a.j_pos[k]] = self.w.jv[k];
                }
            }
        }
        for i in 0..m {
            a.vals[a.c_diag[i]] = if target(i).is_some() { -EPS } else { -1.0 };
        }
        run.st.active_set_factorizations += 1;
        if a.fact.ldlt(&a.vals, &a.signs, 1e-13, 2e-7).is_err() {
            run.st.qp_time += t.elapsed();
            return None;
        }
        let q = &self.qp.q[..n];
        for j in 0..n {
            a.rhs[j] = if xa[j] == 2 { 0.0 } else { -(q[j] + bg[j]) };
        }
        for i in 0..m {
            a.rhs[n + i] = target(i).map_or(0.0, |ti| ti - c[i]);
        }
        a.sol.copy_from_slice(&a.rhs);
        a.fact.solve(&mut a.sol);
        // Two steps of iterative refinement (the regularization is tiny).
        for _ in 0..2 {
            a.fact.apply(&a.vals, &a.sol, &mut a.res);
            for k in 0..n + m {
                a.res[k] = a.rhs[k] - a.res[k];
            }
            a.fact.solve(&mut a.res);
            for k in 0..n + m {
                a.sol[k] += a.res[k];
            }
        }
        run.st.qp_time += t.elapsed();
        if !all_finite(&a.sol) {
            return None;
        }
        // Fraction to the boundary.
        let mut alpha = 1.0f64;
        for j in 0..n {
            let dj = a.sol[j];
            if xa[j] == 2 || dj == 0.0 {
                continue;
            }
            if dj < 0.0 && sb.xl[j].is_finite() {
                let s = x[j] - sb.xl[j];
                alpha = alpha.min(TAU * s / -dj);
            } else if dj > 0.0 && sb.xu[j].is_finite() {
                let s = sb.xu[j] - x[j];
                alpha = alpha.min(TAU * s / dj);
            }
        }
        let alpha = alpha.max(0.0);
        for j in 0..n {
            self.w.d[j] = if xa[j] == 2 { 0.0 } else { alpha * a.sol[j] };
        }
        if !(inf_norm(&self.w.d) > 0.0) {
            return None;
        }
        run.st.interior_steps += 1;
        Some(self.inconsistent_step(qp_iterations, false))
    }
}
