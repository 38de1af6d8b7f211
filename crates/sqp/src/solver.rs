//! The SQP driver: [`SqpSolver`].

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::hessian::{DampedBfgs, convexify_block};
use crate::nlp::{CscPattern, Nlp};
use crate::observer::{IterationInfo, SqpObserver};
use crate::qp::{BoundInfo, ClarabelQp, QpLayout, QpOutcome, timed};
use crate::settings::{HessianStrategy, ScalingMethod, SqpSettings};
use crate::solution::{
    Diagnostics, KktResiduals, Multipliers, QpStatus, SqpError, SqpSolution, SqpStats, SqpStatus,
    ViolatedConstraint,
};

/// Resolved Hessian strategy (no `Auto`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Strategy {
    Exact,
    Blocks,
    GaussNewton,
    Bfgs,
}

impl Strategy {
    fn name(self) -> &'static str {
        match self {
            Strategy::Exact => "exact_regularized",
            Strategy::Blocks => "block_convexified",
            Strategy::GaussNewton => "gauss_newton",
            Strategy::Bfgs => "damped_bfgs",
        }
    }
}

/// Block convexification data.
struct Blocks {
    /// (size, offset into the concatenated values).
    dims: Vec<(usize, usize)>,
    /// (index into block values, index into P values) for upper-triangle entries.
    map: Vec<(usize, usize)>,
    vals: Vec<f64>,
    v: Vec<f64>,
    w: Vec<f64>,
    /// Blocks modified in the last evaluation.
    modified: usize,
}

/// Work vectors, allocated once in [`SqpSolver::new`].
struct Work {
    x: Vec<f64>,
    xt: Vec<f64>,
    d: Vec<f64>,
    g: Vec<f64>,
    g_old: Vec<f64>,
    gl: Vec<f64>,
    gl_old: Vec<f64>,
    c: Vec<f64>,
    ct: Vec<f64>,
    cs: Vec<f64>,
    jd: Vec<f64>,
    jv: Vec<f64>,
    jv_old: Vec<f64>,
    h: Vec<f64>,
    pbase: Vec<f64>,
    lam: Vec<f64>,
    lam_qp: Vec<f64>,
    lam_s: Vec<f64>,
    zx: Vec<f64>,
    zx_qp: Vec<f64>,
    sc: Vec<f64>,
    s_bfgs: Vec<f64>,
    /// Per-variable weight of the step damping, `1 / clamp(xu - xl, 1, 1e3)^2` (1 for
    /// unbounded variables) divided by its largest value: damps in a norm scaled by each
    /// variable's range, so that a velocity with range 30 rad/s is not held to the step of an
    /// activation with range 1.
    dscale: Vec<f64>,
}

/// A sparse SQP solver owning its NLP.
///
/// Built once per problem (patterns, QP layout); [`SqpSolver::solve`] can be called repeatedly
/// (e.g. with different starting points). See the crate documentation for the algorithm.
pub struct SqpSolver<N: Nlp> {
    nlp: N,
    settings: SqpSettings,
    observer: Option<Box<dyn SqpObserver + Send>>,
    cancel: Option<Arc<AtomicBool>>,
    n: usize,
    m: usize,
    strategy: Strategy,
    raw: BoundInfo,
    scaled: BoundInfo,
    jp: CscPattern,
    pp: CscPattern,
    p_from_h: Vec<usize>,
    p_diag: Vec<usize>,
    blocks: Option<Blocks>,
    bfgs: Option<DampedBfgs>,
    regular: ClarabelQp,
    elastic: Option<ClarabelQp>,
    elastic_layout: QpLayout,
    w: Work,
    sf: f64,
}

/// What the step computation produced.
struct Step {
    delta: f64,
    elastic: bool,
    theta_lin: f64,
    dpd: f64,
    qp_iterations: usize,
}

enum StepFailure {
    Status(SqpStatus, String),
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

/// Distance of `v` to `[lo, hi]`.
#[inline]
fn viol(v: f64, lo: f64, hi: f64) -> f64 {
    if v < lo {
        lo - v
    } else if v > hi {
        v - hi
    } else {
        0.0
    }
}

/// out += J' y.
fn jt_mul_add(jp: &CscPattern, jv: &[f64], y: &[f64], out: &mut [f64]) {
    for j in 0..jp.ncols {
        let mut s = 0.0;
        for k in jp.colptr[j]..jp.colptr[j + 1] {
            s += jv[k] * y[jp.rowval[k]];
        }
        out[j] += s;
    }
}

/// out = J d.
fn j_mul(jp: &CscPattern, jv: &[f64], d: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for j in 0..jp.ncols {
        let dj = d[j];
        if dj != 0.0 {
            for k in jp.colptr[j]..jp.colptr[j + 1] {
                out[jp.rowval[k]] += jv[k] * dj;
            }
        }
    }
}

/// d' P d for an upper-triangle pattern.
fn sym_quad(pp: &CscPattern, p: &[f64], d: &[f64]) -> f64 {
    let mut s = 0.0;
    for j in 0..pp.ncols {
        for k in pp.colptr[j]..pp.colptr[j + 1] {
            let r = pp.rowval[k];
            let v = p[k] * d[r] * d[j];
            s += if r == j { v } else { 2.0 * v };
        }
    }
    s
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn inf_norm(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

fn all_finite(a: &[f64]) -> bool {
    a.iter().all(|v| v.is_finite())
}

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
        normalize(&mut xl, settings.infinity);
        normalize(&mut xu, settings.infinity);
        normalize(&mut cl, settings.infinity);
        normalize(&mut cu, settings.infinity);
        for j in 0..n {
            if xl[j].is_nan()
                || xu[j].is_nan()
                || xl[j] > xu[j]
                || xl[j] == f64::INFINITY
                || xu[j] == f64::NEG_INFINITY
            {
                return Err(SqpError::InvalidProblem(format!(
                    "variable {} has bounds [{}, {}]: expected lower <= upper, no NaN",
                    nlp.variable_name(j),
                    xl[j],
                    xu[j]
                )));
            }
        }
        for i in 0..m {
            if cl[i].is_nan()
                || cu[i].is_nan()
                || cl[i] > cu[i]
                || cl[i] == f64::INFINITY
                || cu[i] == f64::NEG_INFINITY
            {
                return Err(SqpError::InvalidProblem(format!(
                    "constraint {} has bounds [{}, {}]: expected lower <= upper, no NaN",
                    nlp.constraint_name(i),
                    cl[i],
                    cu[i]
                )));
            }
        }
        let jp = nlp.jacobian_pattern();
        if jp.nrows != m || jp.ncols != n {
            return Err(SqpError::InvalidProblem(format!(
                "jacobian_pattern is {}x{}, expected {m}x{n}",
                jp.nrows, jp.ncols
            )));
        }
        jp.check()
            .map_err(|e| SqpError::InvalidProblem(format!("jacobian_pattern: {e}")))?;

        let strategy = match settings.hessian {
            HessianStrategy::Auto => {
                if nlp.hessian_blocks().is_some() {
                    Strategy::Blocks
                } else {
                    Strategy::Exact
                }
            }
            HessianStrategy::ExactRegularized => Strategy::Exact,
            HessianStrategy::BlockConvexified => Strategy::Blocks,
            HessianStrategy::GaussNewton => Strategy::GaussNewton,
            HessianStrategy::DampedBfgs => Strategy::Bfgs,
        };
        if strategy == Strategy::GaussNewton && !nlp.has_gauss_newton() {
            return Err(SqpError::StrategyUnavailable {
                strategy: strategy.name(),
                reason: "the NLP does not offer gauss_newton_values (has_gauss_newton is false)"
                    .into(),
            });
        }
        if strategy == Strategy::Bfgs && n > settings.bfgs_max_variables {
            return Err(SqpError::StrategyUnavailable {
                strategy: strategy.name(),
                reason: format!(
                    "{n} variables exceed bfgs_max_variables = {} (dense BFGS is for small problems)",
                    settings.bfgs_max_variables
                ),
            });
        }

        // Hessian pattern (not needed by BFGS, which uses a dense pattern).
        let hp = if strategy == Strategy::Bfgs {
            CscPattern {
                nrows: n,
                ncols: n,
                colptr: vec![0; n + 1],
                rowval: vec![],
            }
        } else {
            let hp = nlp.hessian_pattern();
            if hp.nrows != n || hp.ncols != n {
                return Err(SqpError::InvalidProblem(format!(
                    "hessian_pattern is {}x{}, expected {n}x{n}",
                    hp.nrows, hp.ncols
                )));
            }
            hp.check()
                .map_err(|e| SqpError::InvalidProblem(format!("hessian_pattern: {e}")))?;
            for j in 0..n {
                for k in hp.colptr[j]..hp.colptr[j + 1] {
                    if hp.rowval[k] > j {
                        return Err(SqpError::InvalidProblem(format!(
                            "hessian_pattern has entry ({}, {j}) below the diagonal: expected the upper triangle (row <= col)",
                            hp.rowval[k]
                        )));
                    }
                }
            }
            hp
        };

        let mut entries: Vec<(usize, usize)> = (0..n).map(|j| (j, j)).collect();
        let block_list = if strategy == Strategy::Blocks {
            match nlp.hessian_blocks() {
                Some(b) => Some(b),
                None => {
                    return Err(SqpError::StrategyUnavailable {
                        strategy: strategy.name(),
                        reason: "the NLP does not describe hessian_blocks".into(),
                    });
                }
            }
        } else {
            None
        };
        if strategy == Strategy::Bfgs {
            for c in 0..n {
                for r in 0..c {
                    entries.push((r, c));
                }
            }
        } else {
            for j in 0..n {
                for k in hp.colptr[j]..hp.colptr[j + 1] {
                    entries.push((hp.rowval[k], j));
                }
            }
        }
        if let Some(bl) = &block_list {
            for (b, blk) in bl.iter().enumerate() {
                let mut seen = blk.vars.clone();
                seen.sort_unstable();
                if seen.windows(2).any(|w| w[0] == w[1]) || seen.last().is_some_and(|&v| v >= n) {
                    return Err(SqpError::InvalidProblem(format!(
                        "hessian block {b}: variable indices must be distinct and < {n}, got {:?}",
                        blk.vars
                    )));
                }
                for &r in &blk.vars {
                    for &c in &blk.vars {
                        if r < c {
                            entries.push((r, c));
                        }
                    }
                }
            }
        }
        let pp = CscPattern::from_entries(n, n, &entries);
        let mut p_from_h = Vec::with_capacity(hp.nnz());
        for j in 0..n {
            for k in hp.colptr[j]..hp.colptr[j + 1] {
                p_from_h.push(pp.find(hp.rowval[k], j).expect("merged pattern"));
            }
        }
        let p_diag: Vec<usize> = (0..n).map(|j| pp.find(j, j).expect("diagonal")).collect();
        let blocks = block_list.map(|bl| {
            let mut dims = Vec::with_capacity(bl.len());
            let mut map = Vec::new();
            let mut off = 0;
            let mut kmax = 0;
            for blk in &bl {
                let k = blk.vars.len();
                kmax = kmax.max(k);
                dims.push((k, off));
                for (q, &c) in blk.vars.iter().enumerate() {
                    for (p, &r) in blk.vars.iter().enumerate() {
                        if r <= c {
                            map.push((off + p + q * k, pp.find(r, c).expect("merged pattern")));
                        }
                    }
                }
                off += k * k;
            }
            Blocks {
                dims,
                map,
                vals: vec![0.0; off],
                v: vec![0.0; kmax * kmax],
                w: vec![0.0; kmax * kmax],
                modified: 0,
            }
        });
        let bfgs = (strategy == Strategy::Bfgs).then(|| DampedBfgs::new(n));

        let mut dscale: Vec<f64> = xl
            .iter()
            .zip(&xu)
            .map(|(&l, &u)| {
                let r = u - l;
                if r.is_finite() {
                    1.0 / r.clamp(1.0, 1e3).powi(2)
                } else {
                    1.0
                }
            })
            .collect();
        let dmax = dscale.iter().fold(0.0f64, |m, &v| m.max(v));
        if dmax > 0.0 {
            dscale.iter_mut().for_each(|v| *v /= dmax);
        }
        let raw = BoundInfo { xl, xu, cl, cu };
        let layout = QpLayout::new(&jp, &raw, false);
        let elastic_layout = QpLayout::new(&jp, &raw, true);
        let regular = ClarabelQp::new(
            layout,
            &pp,
            settings.qp_max_iter,
            settings.qp_tol,
            settings.qp_linear_solver,
        );
        let w = Work {
            x: vec![0.0; n],
            xt: vec![0.0; n],
            d: vec![0.0; n],
            g: vec![0.0; n],
            g_old: vec![0.0; n],
            gl: vec![0.0; n],
            gl_old: vec![0.0; n],
            c: vec![0.0; m],
            ct: vec![0.0; m],
            cs: vec![0.0; m],
            jd: vec![0.0; m],
            jv: vec![0.0; jp.nnz()],
            jv_old: vec![0.0; jp.nnz()],
            h: vec![0.0; hp.nnz()],
            pbase: vec![0.0; pp.nnz()],
            lam: vec![0.0; m],
            lam_qp: vec![0.0; m],
            lam_s: vec![0.0; m],
            zx: vec![0.0; n],
            zx_qp: vec![0.0; n],
            sc: vec![1.0; m],
            s_bfgs: vec![0.0; n],
            dscale,
        };
        Ok(Self {
            nlp,
            settings,
            observer: None,
            cancel: None,
            n,
            m,
            strategy,
            scaled: raw.clone(),
            raw,
            jp,
            pp,
            p_from_h,
            p_diag,
            blocks,
            bfgs,
            regular,
            elastic: None,
            elastic_layout,
            w,
            sf: 1.0,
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

    /// Name of the Hessian strategy in use (after resolving `Auto`), e.g. `"block_convexified"`.
    pub fn hessian_strategy(&self) -> &'static str {
        self.strategy.name()
    }

    /// Installs an observer called every iteration (replaces any previous one).
    pub fn set_observer(&mut self, observer: impl SqpObserver + Send + 'static) {
        self.observer = Some(Box::new(observer));
    }

    /// Removes the observer.
    pub fn clear_observer(&mut self) {
        self.observer = None;
    }

    /// A flag checked every iteration; setting it to true stops the solve with `UserStop`
    /// (e.g. from a Ctrl-C handler).
    pub fn set_cancel_flag(&mut self, flag: Arc<AtomicBool>) {
        self.cancel = Some(flag);
    }

    // ---------------------------------------------------------------- evaluations (scaled)

    fn eval_f(&mut self, x_trial: bool, st: &mut SqpStats) -> Result<f64, String> {
        let x = if x_trial { &self.w.xt } else { &self.w.x };
        st.objective_evals += 1;
        let nlp = &mut self.nlp;
        let r = timed(&mut st.eval_time, || nlp.objective(x));
        match r {
            Ok(v) if v.is_finite() => Ok(v * self.sf),
            Ok(v) => Err(format!("objective is {v}")),
            Err(e) => Err(e.to_string()),
        }
    }

    fn eval_c(&mut self, x_trial: bool, st: &mut SqpStats) -> Result<(), String> {
        if self.m == 0 {
            return Ok(());
        }
        let (x, out) = if x_trial {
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

    fn eval_derivs(&mut self, st: &mut SqpStats) -> Result<(), String> {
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
        Ok(())
    }

    /// Fills `pbase` (P without regularization) at the current x and multipliers.
    fn eval_hessian(&mut self, st: &mut SqpStats) -> Result<(), String> {
        for i in 0..self.m {
            self.w.lam_s[i] = self.w.lam[i] * self.w.sc[i];
        }
        let x = &self.w.x;
        let nlp = &mut self.nlp;
        let pbase = &mut self.w.pbase;
        match self.strategy {
            Strategy::Exact | Strategy::GaussNewton => {
                st.hessian_evals += 1;
                let h = &mut self.w.h;
                let (sf, lam) = (self.sf, &self.w.lam_s);
                let r = if self.strategy == Strategy::Exact {
                    timed(&mut st.eval_time, || nlp.hessian_values(x, sf, lam, h))
                } else {
                    timed(&mut st.eval_time, || nlp.gauss_newton_values(x, sf, h))
                };
                r.map_err(|e| e.to_string())?;
                pbase.fill(0.0);
                for (k, &pk) in self.p_from_h.iter().enumerate() {
                    pbase[pk] += h[k];
                }
            }
            Strategy::Blocks => {
                st.hessian_evals += 1;
                let b = self.blocks.as_mut().expect("blocks");
                let (sf, lam) = (self.sf, &self.w.lam_s);
                timed(&mut st.eval_time, || {
                    nlp.hessian_block_values(x, sf, lam, &mut b.vals)
                })
                .map_err(|e| e.to_string())?;
                if !all_finite(&b.vals) {
                    return Err("Hessian block values contain NaN/Inf".into());
                }
                b.modified = 0;
                for &(k, off) in &b.dims {
                    if convexify_block(
                        k,
                        &mut b.vals[off..off + k * k],
                        self.settings.eigenvalue_floor,
                        &mut b.v,
                        &mut b.w,
                    ) {
                        b.modified += 1;
                    }
                }
                pbase.fill(0.0);
                for &(bi, pi) in &b.map {
                    pbase[pi] += b.vals[bi];
                }
            }
            Strategy::Bfgs => {
                let b = self.bfgs.as_ref().expect("bfgs");
                let n = self.n;
                let mut k = 0;
                for c in 0..n {
                    for r in 0..=c {
                        pbase[k] = b.b[r + c * n];
                        k += 1;
                    }
                }
            }
        }
        if !all_finite(pbase) {
            return Err("Hessian contains NaN/Inf".into());
        }
        Ok(())
    }

    // ---------------------------------------------------------------- measures

    /// Sum and max of the scaled constraint violation of `c`.
    fn theta(&self, c: &[f64]) -> (f64, f64) {
        let mut s = 0.0;
        let mut mx = 0.0f64;
        for i in 0..self.m {
            let v = viol(c[i], self.scaled.cl[i], self.scaled.cu[i]);
            s += v;
            mx = mx.max(v);
        }
        (s, mx)
    }

    /// Scaled KKT residuals at the current x with multipliers (lam, zx) (given as the `qp`
    /// flag: false = current, true = QP estimates). Uses `gl` as work.
    fn kkt(&mut self, qp: bool) -> KktResiduals {
        let smax = 100.0;
        let (lam, zx) = if qp {
            (&self.w.lam_qp, &self.w.zx_qp)
        } else {
            (&self.w.lam, &self.w.zx)
        };
        let x = &self.w.x;
        let c = &self.w.c;
        let gl = &mut self.w.gl;
        gl.copy_from_slice(&self.w.g);
        jt_mul_add(&self.jp, &self.w.jv, lam, gl);
        for (a, b) in gl.iter_mut().zip(zx) {
            *a += b;
        }
        let l1 = lam.iter().map(|v| v.abs()).sum::<f64>() + zx.iter().map(|v| v.abs()).sum::<f64>();
        let sd = (l1 / (self.n + self.m) as f64).max(smax) / smax;
        let dual = inf_norm(gl) / sd;
        let mut primal = 0.0f64;
        let mut compl = 0.0f64;
        let mut viol_raw = 0.0f64;
        let sb = &self.scaled;
        for i in 0..self.m {
            primal = primal.max(viol(c[i], sb.cl[i], sb.cu[i]));
            let craw = c[i] / self.w.sc[i];
            viol_raw = viol_raw.max(viol(craw, self.raw.cl[i], self.raw.cu[i]));
            let l = lam[i];
            if sb.cl[i] == sb.cu[i] {
                continue;
            }
            let slack = if l > 0.0 {
                sb.cu[i] - c[i]
            } else {
                c[i] - sb.cl[i]
            };
            compl = compl.max(l.abs() * slack.abs());
        }
        for j in 0..self.n {
            let z = zx[j];
            if sb.xl[j] == sb.xu[j] {
                continue;
            }
            let slack = if z > 0.0 {
                sb.xu[j] - x[j]
            } else {
                x[j] - sb.xl[j]
            };
            compl = compl.max(z.abs() * slack.abs());
        }
        let compl = compl / sd;
        let compl = if compl.is_nan() { f64::INFINITY } else { compl };
        KktResiduals {
            primal,
            dual,
            complementarity: compl,
            overall: primal.max(dual).max(compl),
            constraint_violation: viol_raw,
        }
    }

    // ---------------------------------------------------------------- the QP step

    /// Loads P + delta I + damping D (D = [`Work::dscale`]), q, A and b into the QP.
    #[allow(clippy::too_many_arguments)]
    fn load_qp(
        qp: &mut ClarabelQp,
        w: &Work,
        p_diag: &[usize],
        delta: f64,
        damping: f64,
        mu: f64,
        bd: &BoundInfo,
    ) {
        qp.p.copy_from_slice(&w.pbase);
        if delta > 0.0 || damping > 0.0 {
            for (&k, &dj) in p_diag.iter().zip(&w.dscale) {
                qp.p[k] += delta + damping * dj;
            }
        }
        let n = w.g.len();
        qp.q[..n].copy_from_slice(&w.g);
        qp.q[n..].fill(mu);
        qp.layout.fill_a(&w.jv, &mut qp.a);
        qp.layout.fill_b(&w.c, &w.x, bd, &mut qp.b);
    }

    /// Diagonal shift that makes `pbase` diagonally dominant (Gershgorin), hence PSD.
    /// Only used after repeated QP failures, so its allocation is off the hot path.
    fn gershgorin_shift(&self) -> f64 {
        let n = self.n;
        let (pp, p) = (&self.pp, &self.w.pbase);
        let mut r = vec![0.0; n];
        for j in 0..n {
            for k in pp.colptr[j]..pp.colptr[j + 1] {
                let i = pp.rowval[k];
                if i != j {
                    r[i] += p[k].abs();
                    r[j] += p[k].abs();
                }
            }
        }
        (0..n).fold(0.0f64, |s, j| s.max(r[j] - p[self.p_diag[j]]))
    }

    #[allow(clippy::too_many_arguments)]
    fn compute_step(
        &mut self,
        st: &mut SqpStats,
        delta_start: f64,
        damping: f64,
        mu: &mut f64,
        elastic_mode: &mut bool,
        theta1: f64,
        last_qp: &mut Option<QpStatus>,
    ) -> Result<Step, StepFailure> {
        let s = &self.settings;
        let (d_init, d_min, d_max, d_inc) = (
            s.regularization_init,
            s.regularization_min,
            s.regularization_max,
            s.regularization_increase,
        );
        let mut delta = delta_start;
        let mut rebuilt = false;
        let mut qp_iterations = 0usize;
        let mut bumps = 0usize;
        let mut steering = 0usize;
        let mut attempts = 0usize;
        let bump = |delta: f64, bumps: &mut usize| -> f64 {
            *bumps += 1;
            if delta <= 0.0 {
                d_init.max(d_min)
            } else {
                delta * d_inc
            }
        };
        loop {
            attempts += 1;
            if attempts > 40 || delta > d_max {
                let status = last_qp.unwrap_or(QpStatus::Unsolved);
                return Err(StepFailure::Status(
                    SqpStatus::QpFailure(status),
                    format!(
                        "the QP subproblem failed ({status:?}) after {attempts} attempts, regularization up to {delta:.1e}"
                    ),
                ));
            }
            if *elastic_mode && self.elastic.is_none() {
                let layout = self.elastic_layout.clone();
                self.elastic = Some(ClarabelQp::new(
                    layout,
                    &self.pp,
                    self.settings.qp_max_iter,
                    self.settings.qp_tol,
                    self.settings.qp_linear_solver,
                ));
            }
            let qp = if *elastic_mode {
                self.elastic.as_mut().expect("elastic")
            } else {
                &mut self.regular
            };
            Self::load_qp(qp, &self.w, &self.p_diag, delta, damping, *mu, &self.scaled);
            let out: QpOutcome = match timed(&mut st.qp_time, || qp.solve()) {
                Ok(o) => o,
                Err(e) => {
                    return Err(StepFailure::Status(
                        SqpStatus::QpFailure(QpStatus::Unsolved),
                        format!("Clarabel rejected the QP data: {e}"),
                    ));
                }
            };
            st.qp_solves += 1;
            st.qp_setups += out.setup as usize;
            st.qp_iterations += out.iterations as usize;
            st.factorizations += out.iterations as usize + 1;
            qp_iterations += out.iterations as usize;
            *last_qp = Some(out.status);
            let ok = match out.status {
                QpStatus::Solved => true,
                // Reduced accuracy: Clarabel's equilibration (computed once, at setup) may no
                // longer fit the data; rebuild once with fresh scaling before accepting it.
                QpStatus::AlmostSolved
                | QpStatus::MaxIterations
                | QpStatus::InsufficientProgress
                    if !rebuilt =>
                {
                    rebuilt = true;
                    qp.rebuild = true;
                    continue;
                }
                QpStatus::AlmostSolved => true,
                QpStatus::MaxIterations | QpStatus::InsufficientProgress | QpStatus::MaxTime => {
                    out.r_prim < 1e-6 && out.r_dual < 1e-6
                }
                QpStatus::PrimalInfeasible | QpStatus::AlmostPrimalInfeasible => {
                    if !*elastic_mode {
                        *elastic_mode = true;
                        continue;
                    }
                    false
                }
                _ => false,
            };
            if !ok {
                match out.status {
                    QpStatus::DualInfeasible | QpStatus::AlmostDualInfeasible => {}
                    _ if !rebuilt => {
                        // Fresh equilibration from the current data, same delta.
                        rebuilt = true;
                        qp.rebuild = true;
                        continue;
                    }
                    _ => {}
                }
                delta = bump(delta, &mut bumps);
                if self.strategy == Strategy::Exact && bumps == 4 {
                    delta = delta.max(self.gershgorin_shift() + d_init);
                }
                continue;
            }
            let n = self.n;
            let sol = qp.x();
            if sol.len() < n || !all_finite(&sol[..n]) {
                delta = bump(delta, &mut bumps);
                continue;
            }
            self.w.d.copy_from_slice(&sol[..n]);
            qp.layout
                .multipliers(qp.z(), &mut self.w.lam_qp, &mut self.w.zx_qp);
            let dpd = sym_quad(&self.pp, &qp.p, &self.w.d);
            let dd = dot(&self.w.d, &self.w.d);
            if self.strategy == Strategy::Exact
                && dd > 1e-24 * (1.0 + inf_norm(&self.w.x)).powi(2)
                && dpd < self.settings.curvature_threshold * dd
            {
                delta = bump(delta, &mut bumps);
                if bumps == 4 {
                    delta = delta.max(self.gershgorin_shift() + d_init);
                }
                continue;
            }
            let mut theta_lin = 0.0;
            if *elastic_mode {
                j_mul(&self.jp, &self.w.jv, &self.w.d, &mut self.w.jd);
                let mut mx = 0.0f64;
                for i in 0..self.m {
                    let v = viol(
                        self.w.c[i] + self.w.jd[i],
                        self.scaled.cl[i],
                        self.scaled.cu[i],
                    );
                    theta_lin += v;
                    mx = mx.max(v);
                }
                let consistent = mx <= 1e-9_f64.max(1e-7 * theta1);
                if !consistent && theta1 > 0.0 {
                    let progress = (theta1 - theta_lin) / theta1;
                    if progress < 0.1 {
                        if *mu < self.settings.penalty_max && steering < 8 {
                            steering += 1;
                            *mu = (*mu * 10.0).min(self.settings.penalty_max);
                            continue;
                        }
                        if progress < 1e-6 && *mu >= self.settings.penalty_max {
                            return Err(StepFailure::Status(
                                SqpStatus::LocallyInfeasible,
                                format!(
                                    "the linearized constraints cannot be satisfied and the elastic QP cannot reduce their l1 violation {theta1:.3e} (penalty {:.1e})",
                                    *mu
                                ),
                            ));
                        }
                    }
                }
            }
            return Ok(Step {
                delta,
                elastic: *elastic_mode,
                theta_lin,
                dpd,
                qp_iterations,
            });
        }
    }

    // ---------------------------------------------------------------- solve

    /// Solves from `x0` (projected onto the variable bounds), optionally with starting
    /// multipliers. Errors only for malformed input; how the solve ended is in the status.
    pub fn solve(
        &mut self,
        x0: &[f64],
        multipliers: Option<&Multipliers>,
    ) -> Result<SqpSolution, SqpError> {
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
        let t0 = Instant::now();
        let mut st = SqpStats::default();
        let mut diag = Diagnostics::default();
        for j in 0..n {
            self.w.x[j] = x0[j].clamp(self.raw.xl[j], self.raw.xu[j]);
        }
        self.sf = 1.0;
        self.w.sc.fill(1.0);
        self.scaled = self.raw.clone();
        self.elastic = None;
        self.regular.rebuild = true;
        if let Some(b) = self.bfgs.as_mut() {
            b.reset();
        }

        // Initial evaluation (unscaled), then scaling.
        let init = self
            .eval_f(false, &mut st)
            .and_then(|f| self.eval_c(false, &mut st).map(|_| f))
            .and_then(|f| self.eval_derivs(&mut st).map(|_| f));
        let mut f = match init {
            Ok(f) => f,
            Err(e) => {
                diag.message = format!("evaluation at the starting point failed: {e}");
                return Ok(self.finish(SqpStatus::NumericalError, f64::NAN, st, diag, t0));
            }
        };
        if self.settings.scaling == ScalingMethod::GradientBased {
            let gmax = self.settings.scaling_max_gradient;
            let fmin = self.settings.scaling_min_factor;
            let gn = inf_norm(&self.w.g);
            self.sf = if gn > gmax {
                (gmax / gn).max(fmin)
            } else {
                1.0
            };
            let mut rowmax = std::mem::take(&mut self.w.cs);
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
            self.w.cs = rowmax;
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
        }

        let s = self.settings.clone();
        let mut mu = s.penalty_init;
        let mut delta_last = 0.0f64;
        let mut elastic_mode = false;
        let mut acceptable_count = 0usize;
        let mut acceptable_ref = f64::INFINITY;
        let mut delta_bumped = false;
        // Step damping (see `SqpSettings::step_damping`): `damping * D` added to P in the QP
        // only; `nu` is its growth factor over consecutive short steps.
        let mut damping = 0.0f64;
        let mut nu = 2.0f64;
        let mut ls_failures = 0usize;
        let mut tiny_steps = 0usize;
        let mut last = IterationInfo {
            iteration: 0,
            objective: f / self.sf,
            constraint_violation: 0.0,
            stationarity: 0.0,
            complementarity: 0.0,
            kkt_error: 0.0,
            step_length: 0.0,
            step_norm: 0.0,
            penalty: mu,
            qp_iterations: 0,
            regularization: 0.0,
            elastic: false,
            second_order_correction: false,
            elapsed: 0.0,
        };
        let mut last_qp: Option<QpStatus> = None;
        let mut iter = 0usize;
        let status = loop {
            let kkt = self.kkt(false);
            last.iteration = iter;
            last.objective = f / self.sf;
            last.constraint_violation = kkt.constraint_violation;
            last.stationarity = kkt.dual;
            last.complementarity = kkt.complementarity;
            last.kkt_error = kkt.overall;
            last.penalty = mu;
            last.elapsed = t0.elapsed().as_secs_f64();
            if let Some(obs) = self.observer.as_mut()
                && obs.observe(&last) == ControlFlow::Break(())
            {
                diag.message = "stopped by the observer".into();
                break SqpStatus::UserStop;
            }
            if kkt.overall <= s.tol && kkt.constraint_violation <= s.constr_viol_tol {
                diag.message = format!("KKT error {:.2e} <= tol {:.1e}", kkt.overall, s.tol);
                break SqpStatus::Converged;
            }
            let acceptable = kkt.overall <= s.acceptable_tol
                && kkt.constraint_violation <= s.acceptable_constr_viol_tol;
            // Count acceptable iterations that stagnate: a tenfold KKT decrease restarts the
            // count, so slow but steady (linear) convergence is not cut short.
            if !acceptable {
                acceptable_count = 0;
            } else if acceptable_count == 0 || kkt.overall < 0.1 * acceptable_ref {
                acceptable_count = 1;
                acceptable_ref = kkt.overall;
            } else {
                acceptable_count += 1;
            }
            if s.acceptable_iter > 0 && acceptable_count >= s.acceptable_iter {
                diag.message = format!(
                    "KKT error {:.2e} stayed below acceptable_tol {:.1e} for {} iterations",
                    kkt.overall, s.acceptable_tol, acceptable_count
                );
                break SqpStatus::Acceptable;
            }
            if iter >= s.max_iter {
                diag.message = format!(
                    "iteration limit {} reached (KKT error {:.2e})",
                    s.max_iter, kkt.overall
                );
                break SqpStatus::IterationLimit;
            }
            if let Some(tl) = s.time_limit
                && t0.elapsed().as_secs_f64() > tl
            {
                diag.message = format!("time limit {tl} s reached (KKT error {:.2e})", kkt.overall);
                break SqpStatus::TimeLimit;
            }
            if self
                .cancel
                .as_ref()
                .is_some_and(|c| c.load(Ordering::Relaxed))
            {
                diag.message = "cancelled through the cancel flag".into();
                break SqpStatus::UserStop;
            }
            iter += 1;

            if let Err(e) = self.eval_hessian(&mut st) {
                diag.message = format!("Hessian evaluation failed: {e}");
                break SqpStatus::NumericalError;
            }
            let (theta1, _) = self.theta(&self.w.c);
            // Keep the last delta if it had to be raised (the Hessian is likely still
            // indefinite there); otherwise try a smaller one.
            let delta_start = if delta_last > 0.0 && delta_bumped {
                delta_last
            } else if delta_last > 0.0 {
                let d = delta_last * s.regularization_decrease;
                if d < s.regularization_min { 0.0 } else { d }
            } else {
                0.0
            };
            let step = match self.compute_step(
                &mut st,
                delta_start,
                damping,
                &mut mu,
                &mut elastic_mode,
                theta1,
                &mut last_qp,
            ) {
                Ok(step) => step,
                Err(StepFailure::Status(status, msg)) => {
                    diag.message = msg;
                    break if acceptable {
                        SqpStatus::Acceptable
                    } else {
                        status
                    };
                }
            };
            delta_bumped = step.delta > delta_start;
            delta_last = step.delta;
            if step.elastic {
                st.elastic_iterations += 1;
            }
            // Multipliers from the QP may already certify optimality at x.
            let kkt_qp = self.kkt(true);
            // For the step damping: |grad f + J' lambda| at the QP multipliers, the force behind
            // the step. The bound multipliers are left out: they are what stops a step at a
            // bound, which a damped step need not reach.
            let force = if s.step_damping {
                self.w
                    .gl
                    .iter()
                    .zip(&self.w.zx_qp)
                    .fold(0.0f64, |m, (gl, z)| m.max((gl - z).abs()))
            } else {
                0.0
            };
            if kkt_qp.overall <= s.tol && kkt_qp.constraint_violation <= s.constr_viol_tol {
                self.w.lam.copy_from_slice(&self.w.lam_qp);
                self.w.zx.copy_from_slice(&self.w.zx_qp);
                diag.message = format!(
                    "KKT error {:.2e} <= tol {:.1e} (QP multipliers)",
                    kkt_qp.overall, s.tol
                );
                break SqpStatus::Converged;
            }
            // Elastic mode ends once the linearization is consistent again.
            if step.elastic && step.theta_lin <= 1e-9_f64.max(1e-7 * theta1) * m.max(1) as f64 {
                elastic_mode = false;
            }
            // Penalty update (Nocedal & Wright 18.36, plus mu >= ||lambda||_inf).
            let gd = dot(&self.w.g, &self.w.d);
            let red = theta1 - step.theta_lin;
            let mut req = inf_norm(&self.w.lam_qp);
            if red > 0.0 {
                req = req.max((gd + 0.5 * step.dpd.max(0.0)) / (0.9 * red));
            }
            if mu < req {
                mu = (1.5 * req).min(s.penalty_max).max(mu);
            }
            let dnorm = inf_norm(&self.w.d);
            last.qp_iterations = step.qp_iterations;
            last.regularization = step.delta + damping;
            last.elastic = step.elastic;
            last.second_order_correction = false;
            last.step_norm = dnorm;
            // Tiny step: the QP says there is nothing to gain at this x.
            let xnorm = inf_norm(&self.w.x);
            if dnorm <= 1e-14 * (1.0 + xnorm) {
                tiny_steps += 1;
                self.w.lam.copy_from_slice(&self.w.lam_qp);
                self.w.zx.copy_from_slice(&self.w.zx_qp);
                last.step_length = 1.0;
                if tiny_steps >= 3 {
                    let kkt = self.kkt(false);
                    let acc = kkt.overall <= s.acceptable_tol
                        && kkt.constraint_violation <= s.acceptable_constr_viol_tol;
                    diag.message = format!(
                        "search direction below machine precision (KKT error {:.2e})",
                        kkt.overall
                    );
                    break if acc {
                        SqpStatus::Acceptable
                    } else {
                        SqpStatus::LineSearchFailure
                    };
                }
                continue;
            }
            tiny_steps = 0;

            // ---- line search on phi = f + mu * theta1
            let ddir = gd - mu * red;
            let phi0 = f + mu * theta1;
            let mut alpha = 1.0;
            let mut accepted: Option<f64> = None;
            let mut soc_done = !s.second_order_correction || m == 0;
            let mut used_soc = false;
            let mut phi_acc = phi0;
            while alpha >= s.min_step {
                for j in 0..n {
                    self.w.xt[j] =
                        (self.w.x[j] + alpha * self.w.d[j]).clamp(self.raw.xl[j], self.raw.xu[j]);
                }
                let ft = self
                    .eval_f(true, &mut st)
                    .and_then(|ft| self.eval_c(true, &mut st).map(|_| ft));
                let phit = match &ft {
                    Ok(ft) => ft + mu * self.theta(&self.w.ct).0,
                    Err(_) => f64::INFINITY,
                };
                if (ddir < 0.0 && phit <= phi0 + s.armijo * alpha * ddir)
                    || (ddir >= 0.0 && phit < phi0)
                {
                    accepted = ft.ok();
                    phi_acc = phit;
                    break;
                }
                if alpha == 1.0 && !soc_done && phit.is_finite() {
                    soc_done = true;
                    st.soc_tried += 1;
                    // Second-order correction: c_eff = c(x + d) - J d.
                    j_mul(&self.jp, &self.w.jv, &self.w.d, &mut self.w.jd);
                    for i in 0..m {
                        self.w.cs[i] = self.w.ct[i] - self.w.jd[i];
                    }
                    let qp = if step.elastic {
                        self.elastic.as_mut().expect("elastic")
                    } else {
                        &mut self.regular
                    };
                    qp.layout
                        .fill_b(&self.w.cs, &self.w.x, &self.scaled, &mut qp.b);
                    if let Ok(out) = timed(&mut st.qp_time, || qp.resolve_b()) {
                        st.qp_solves += 1;
                        st.qp_iterations += out.iterations as usize;
                        st.factorizations += out.iterations as usize + 1;
                        if matches!(out.status, QpStatus::Solved | QpStatus::AlmostSolved)
                            && all_finite(&qp.x()[..n])
                        {
                            let dsoc = &qp.x()[..n];
                            for j in 0..n {
                                self.w.xt[j] =
                                    (self.w.x[j] + dsoc[j]).clamp(self.raw.xl[j], self.raw.xu[j]);
                            }
                            let fs = self
                                .eval_f(true, &mut st)
                                .and_then(|fs| self.eval_c(true, &mut st).map(|_| fs));
                            if let Ok(fs) = fs {
                                let phis = fs + mu * self.theta(&self.w.ct).0;
                                if phis <= phi0 + s.armijo * ddir.min(0.0) {
                                    st.soc_accepted += 1;
                                    used_soc = true;
                                    phi_acc = phis;
                                    accepted = Some(fs);
                                    break;
                                }
                            }
                        }
                    }
                }
                alpha *= s.backtrack;
            }
            let Some(ft) = accepted else {
                ls_failures += 1;
                let kkt = self.kkt(false);
                let acc = kkt.overall <= s.acceptable_tol
                    && kkt.constraint_violation <= s.acceptable_constr_viol_tol;
                if ls_failures >= 4 {
                    diag.message = format!(
                        "line search failed {ls_failures} times in a row (KKT error {:.2e}, penalty {mu:.1e})",
                        kkt.overall
                    );
                    break if acc {
                        SqpStatus::Acceptable
                    } else {
                        SqpStatus::LineSearchFailure
                    };
                }
                // Recover: more regularization (or a BFGS reset) and try again from x.
                if s.step_damping {
                    damping = (damping * 1e3).clamp(s.damping_min, s.damping_max);
                }
                if let Some(b) = self.bfgs.as_mut() {
                    b.reset();
                }
                delta_last = (step.delta * 100.0).max(s.regularization_init * 100.0)
                    / s.regularization_decrease;
                last.step_length = 0.0;
                continue;
            };
            ls_failures = 0;
            // Fraction of d taken (an accepted second-order correction counts as a full step).
            let taken = if used_soc { 1.0 } else { alpha };
            if s.step_damping {
                // Trust-region-like update of the damping from how well the QP model predicted
                // the merit change (ratio = actual / predicted decrease, the model without its
                // damping term). A step the line search cut to <= 1/8 means the model was
                // trusted too far: the first time, size the damping so that a step along a
                // direction without model curvature (|d| ~ force / damping) has the accepted
                // length; afterwards multiply it by nu, which doubles per consecutive cut (at
                // the maximum already: restart undamped). A full step (or an accepted
                // second-order correction) relaxes it by 3 when the model was good
                // (ratio > 3/4), keeps it when fair, doubles it when poor (< 1/4). Steps whose
                // predicted decrease is at round-off leave it alone (only noise is seen).
                let noise = -ddir <= 1e-10 * (1.0 + phi0.abs());
                let dd: f64 = self
                    .w
                    .d
                    .iter()
                    .zip(&self.w.dscale)
                    .map(|(d, s)| d * d * s)
                    .sum();
                let dpd_model = step.dpd - damping * dd - step.delta * dot(&self.w.d, &self.w.d);
                let pred = -taken * ddir - 0.5 * taken * taken * dpd_model;
                let ratio = (phi0 - phi_acc) / pred;
                if alpha <= 0.125 && !used_soc && !noise {
                    damping = if damping >= s.damping_max {
                        0.0
                    } else if damping == 0.0 {
                        (force / (alpha * dnorm)).clamp(s.damping_min, s.damping_max)
                    } else {
                        (damping * nu).clamp(s.damping_min, s.damping_max)
                    };
                    nu *= 2.0;
                } else if alpha == 1.0 && pred > 0.0 && ratio.is_finite() && !noise {
                    if ratio > 0.75 {
                        damping /= 3.0;
                    } else if ratio < 0.25 {
                        damping *= 2.0;
                    }
                    nu = 2.0;
                    if damping < s.damping_min {
                        damping = 0.0;
                    }
                }
            }
            last.step_length = alpha;
            last.second_order_correction = used_soc;
            // Accept: x <- xt, multipliers move by alpha. Exception: without starting
            // multipliers the zeros they start from are no estimate at all, so the first QP's
            // multipliers are taken whole. Otherwise a start at a solution (a `--guess` from a
            // previous solve: primal values only) keeps a Hessian without constraint curvature,
            // whose flat QP steps the line search cuts to nothing, and never sees its KKT error.
            let a = if iter == 1 && multipliers.is_none() {
                1.0
            } else {
                taken
            };
            for i in 0..m {
                self.w.lam[i] += a * (self.w.lam_qp[i] - self.w.lam[i]);
            }
            for j in 0..n {
                self.w.zx[j] += a * (self.w.zx_qp[j] - self.w.zx[j]);
            }
            if self.bfgs.is_some() {
                // gl_old = grad L(x_old, lam_new) with the old derivatives.
                self.w.gl_old.copy_from_slice(&self.w.g);
                jt_mul_add(&self.jp, &self.w.jv, &self.w.lam, &mut self.w.gl_old);
                for j in 0..n {
                    self.w.s_bfgs[j] = self.w.xt[j] - self.w.x[j];
                }
                self.w.g_old.copy_from_slice(&self.w.g);
                self.w.jv_old.copy_from_slice(&self.w.jv);
            }
            std::mem::swap(&mut self.w.x, &mut self.w.xt);
            std::mem::swap(&mut self.w.c, &mut self.w.ct);
            f = ft;
            if let Err(e) = self.eval_derivs(&mut st) {
                diag.message = format!("derivative evaluation failed at an accepted point: {e}");
                break SqpStatus::NumericalError;
            }
            if let Some(b) = self.bfgs.as_mut() {
                let gl = &mut self.w.gl;
                gl.copy_from_slice(&self.w.g);
                jt_mul_add(&self.jp, &self.w.jv, &self.w.lam, gl);
                for j in 0..n {
                    gl[j] -= self.w.gl_old[j];
                }
                b.update(&self.w.s_bfgs, gl);
            }
        };
        diag.last_qp_status = last_qp;
        st.iterations = iter;
        Ok(self.finish(status, f, st, diag, t0))
    }

    /// Builds the solution (unscaled) from the current work vectors.
    fn finish(
        &mut self,
        status: SqpStatus,
        f_scaled: f64,
        mut st: SqpStats,
        mut diag: Diagnostics,
        t0: Instant,
    ) -> SqpSolution {
        let kkt = if f_scaled.is_nan() {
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
        diag.most_violated = violated;
        st.total_time = t0.elapsed();
        SqpSolution {
            x: self.w.x.clone(),
            lambda,
            bound_multipliers,
            objective: f_scaled / sf,
            objective_scale: sf,
            constraint_scale: self.w.sc.clone(),
            status,
            kkt,
            stats: st,
            diagnostics: diag,
        }
    }
}
