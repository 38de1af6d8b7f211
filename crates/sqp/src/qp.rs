//! The QP subproblem and its Clarabel backend.
//!
//! At iterate `x` (scaled problem, Jacobian `J`, constraint values `c`) the QP in the step `d` is
//! ```text
//!   min  g'd + 1/2 d'Pd   s.t.   cL <= c + J d <= cU,   xL - x <= d <= xU - x
//! ```
//! written in Clarabel's form `A d + s = b`, `s` in a cone: one ZeroCone row per equality
//! (and per fixed variable), one NonnegativeCone row per finite bound. With Clarabel's sign
//! convention (`P d + q + A'z = 0`, `z >= 0` on nonnegative rows) the multipliers of the
//! Lagrangian `f + lambda'c + z_x'x` are `+z` on rows `A = J` (upper bounds, equalities) and
//! `-z` on rows `A = -J` (lower bounds).
//!
//! The feasibility variant (Levenberg-Marquardt step of the restoration phase and the check of
//! a reported infeasibility) appends one free residual `r_i` per constraint, in every QP row of
//! that constraint: `c + J d - r` must satisfy the bounds, and the objective is
//! `1/2 ||r||^2 + zeta/2 d' D d`. It is always feasible (r absorbs everything) and strictly
//! convex.
//!
//! The Clarabel solver is built once with the fixed pattern (explicit zeros kept; presolve and
//! zero-dropping off) and then refilled with `update_P/A/q/b`.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SupportedConeT, ZeroConeT,
};

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::nlp::CscPattern;
use crate::settings::QpLinearSolver;
use crate::solution::QpStatus;

/// What a QP row stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Row {
    /// `c_i + J_i d = cL_i` (equality).
    CEq(usize),
    /// `c_i + J_i d <= cU_i`.
    CUp(usize),
    /// `c_i + J_i d >= cL_i`.
    CLo(usize),
    /// `d_j = xL_j - x_j` (fixed variable).
    XEq(usize),
    /// `d_j <= xU_j - x_j`.
    XUp(usize),
    /// `d_j >= xL_j - x_j`.
    XLo(usize),
}

/// Where a value of `A` comes from.
#[derive(Debug, Clone, Copy)]
enum Src {
    Jac(usize, f64),
    Const(f64),
}

/// Row and column structure of the QP (fixed for the solver's life).
#[derive(Debug, Clone)]
pub(crate) struct QpLayout {
    /// Step variables n.
    pub n: usize,
    /// Residual columns (0 for the regular QP, m for the feasibility QP).
    pub n_slack: usize,
    /// Rows in order (ZeroCone rows first).
    pub rows: Vec<Row>,
    /// Number of ZeroCone rows.
    pub n_eq: usize,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    /// Initial values (constants filled, Jacobian entries zero).
    a_init: Vec<f64>,
    /// (index into A nzval, index into Jacobian values, sign).
    a_jac: Vec<(usize, usize, f64)>,
}

/// Finite-bound classification of rows and variables, shared by both QP variants.
#[derive(Debug, Clone)]
pub(crate) struct BoundInfo {
    pub xl: Vec<f64>,
    pub xu: Vec<f64>,
    pub cl: Vec<f64>,
    pub cu: Vec<f64>,
}

impl BoundInfo {
    fn x_fixed(&self, j: usize) -> bool {
        self.xl[j].is_finite() && self.xl[j] == self.xu[j]
    }
    fn c_eq(&self, i: usize) -> bool {
        self.cl[i].is_finite() && self.cl[i] == self.cu[i]
    }
}

impl QpLayout {
    /// Builds the layout; `bounds` must use +-inf for absent bounds. `feasibility` adds the
    /// residual columns of the feasibility QP.
    pub fn new(jac: &CscPattern, bounds: &BoundInfo, feasibility: bool) -> Self {
        let n = jac.ncols;
        let m = jac.nrows;
        let mut rows = Vec::new();
        // Row indices per constraint: (eq/up, lo) rows.
        let mut c_rows: Vec<[usize; 2]> = vec![[usize::MAX; 2]; m];
        let mut x_rows: Vec<[usize; 2]> = vec![[usize::MAX; 2]; n];
        for (i, cr) in c_rows.iter_mut().enumerate() {
            if bounds.c_eq(i) {
                cr[0] = rows.len();
                rows.push(Row::CEq(i));
            }
        }
        for (j, xr) in x_rows.iter_mut().enumerate() {
            if bounds.x_fixed(j) {
                xr[0] = rows.len();
                rows.push(Row::XEq(j));
            }
        }
        let n_eq = rows.len();
        for (i, cr) in c_rows.iter_mut().enumerate() {
            if bounds.c_eq(i) {
                continue;
            }
            if bounds.cu[i].is_finite() {
                cr[0] = rows.len();
                rows.push(Row::CUp(i));
            }
            if bounds.cl[i].is_finite() {
                cr[1] = rows.len();
                rows.push(Row::CLo(i));
            }
        }
        for (j, xr) in x_rows.iter_mut().enumerate() {
            if bounds.x_fixed(j) {
                continue;
            }
            if bounds.xu[j].is_finite() {
                xr[0] = rows.len();
                rows.push(Row::XUp(j));
            }
            if bounds.xl[j].is_finite() {
                xr[1] = rows.len();
                rows.push(Row::XLo(j));
            }
        }
        // Entries (col, row, src).
        let mut entries: Vec<(usize, usize, Src)> = Vec::with_capacity(2 * jac.nnz() + 2 * n);
        for j in 0..n {
            for k in jac.colptr[j]..jac.colptr[j + 1] {
                let i = jac.rowval[k];
                let [r0, r1] = c_rows[i];
                if r0 != usize::MAX {
                    entries.push((j, r0, Src::Jac(k, 1.0)));
                }
                if r1 != usize::MAX {
                    entries.push((j, r1, Src::Jac(k, -1.0)));
                }
            }
            let [r0, r1] = x_rows[j];
            if r0 != usize::MAX {
                entries.push((j, r0, Src::Const(1.0)));
            }
            if r1 != usize::MAX {
                entries.push((j, r1, Src::Const(-1.0)));
            }
        }
        let mut n_slack = 0;
        if feasibility {
            n_slack = m;
            for (r, row) in rows.iter().enumerate() {
                // Rows A = +J get -r, rows A = -J (lower bounds) get +r: c + J d - r in bounds.
                match *row {
                    Row::CEq(i) | Row::CUp(i) => entries.push((n + i, r, Src::Const(-1.0))),
                    Row::CLo(i) => entries.push((n + i, r, Src::Const(1.0))),
                    _ => {}
                }
            }
        }
        entries.sort_unstable_by_key(|e| (e.0, e.1));
        let ncols = n + n_slack;
        let mut a_colptr = vec![0usize; ncols + 1];
        let mut a_rowval = Vec::with_capacity(entries.len());
        let mut a_init = Vec::with_capacity(entries.len());
        let mut a_jac = Vec::with_capacity(entries.len());
        for (idx, &(col, row, src)) in entries.iter().enumerate() {
            a_colptr[col + 1] += 1;
            a_rowval.push(row);
            match src {
                Src::Jac(k, s) => {
                    a_init.push(0.0);
                    a_jac.push((idx, k, s));
                }
                Src::Const(v) => a_init.push(v),
            }
        }
        for j in 0..ncols {
            a_colptr[j + 1] += a_colptr[j];
        }
        Self {
            n,
            n_slack,
            rows,
            n_eq,
            a_colptr,
            a_rowval,
            a_init,
            a_jac,
        }
    }

    /// Number of QP variables (steps plus slacks).
    pub fn nvars(&self) -> usize {
        self.n + self.n_slack
    }

    /// Fills `a` (length nnz(A)) from Jacobian values.
    pub fn fill_a(&self, jac_values: &[f64], a: &mut [f64]) {
        for &(ia, ij, s) in &self.a_jac {
            a[ia] = s * jac_values[ij];
        }
    }

    /// Fills `b` from constraint values `c` at `x` (bounds as in [`BoundInfo`]).
    pub fn fill_b(&self, c: &[f64], x: &[f64], bd: &BoundInfo, b: &mut [f64]) {
        for (r, row) in self.rows.iter().enumerate() {
            b[r] = match *row {
                Row::CEq(i) => bd.cl[i] - c[i],
                Row::CUp(i) => bd.cu[i] - c[i],
                Row::CLo(i) => c[i] - bd.cl[i],
                Row::XEq(j) => bd.xl[j] - x[j],
                Row::XUp(j) => bd.xu[j] - x[j],
                Row::XLo(j) => x[j] - bd.xl[j],
            };
        }
    }

    /// Converts Clarabel's `z` into constraint multipliers `lambda` (m) and bound multipliers
    /// `zx` (n) of the Lagrangian `f + lambda'c + zx'x`.
    pub fn multipliers(&self, z: &[f64], lambda: &mut [f64], zx: &mut [f64]) {
        lambda.fill(0.0);
        zx.fill(0.0);
        for (r, row) in self.rows.iter().enumerate() {
            match *row {
                Row::CEq(i) | Row::CUp(i) => lambda[i] += z[r],
                Row::CLo(i) => lambda[i] -= z[r],
                Row::XEq(j) | Row::XUp(j) => zx[j] += z[r],
                Row::XLo(j) => zx[j] -= z[r],
            }
        }
    }

    fn cones(&self) -> Vec<SupportedConeT<f64>> {
        let mut cones = Vec::new();
        if self.n_eq > 0 {
            cones.push(ZeroConeT(self.n_eq));
        }
        if self.rows.len() > self.n_eq {
            cones.push(NonnegativeConeT(self.rows.len() - self.n_eq));
        }
        cones
    }
}

/// Outcome of one QP solve.
#[derive(Debug, Clone, Copy)]
pub(crate) struct QpOutcome {
    pub status: QpStatus,
    pub iterations: u32,
    /// Clarabel's primal and dual residuals (for accepting inexact solves).
    pub r_prim: f64,
    pub r_dual: f64,
    /// A Clarabel solver was built (setup with symbolic factorization) for this solve.
    pub setup: bool,
}

/// One Clarabel solver with a fixed pattern, refilled per solve.
pub(crate) struct ClarabelQp {
    pub layout: QpLayout,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    /// P values (upper triangle, on the pattern given to [`ClarabelQp::new`]); the caller
    /// fills them.
    pub p: Vec<f64>,
    /// q (length nvars); the caller fills it.
    pub q: Vec<f64>,
    /// A values; the caller fills Jacobian entries via [`QpLayout::fill_a`].
    pub a: Vec<f64>,
    /// b (length rows); the caller fills it.
    pub b: Vec<f64>,
    settings: DefaultSettings<f64>,
    solver: Option<DefaultSolver<f64>>,
    /// Force a rebuild (fresh equilibration) at the next solve.
    pub rebuild: bool,
    /// Iterative refinement of the KKT solves from the next build on (set after a failed
    /// solve; off by default, see [`ClarabelQp::new`]).
    pub refine: bool,
    /// Tolerance of the next solve (applied with `update_settings`).
    tol: f64,
    /// Checked by Clarabel after every interior-point iteration ([`Self::set_cancel_flag`]).
    cancel: Option<Arc<AtomicBool>>,
}

impl ClarabelQp {
    /// `p_pattern` is the upper-triangle pattern of the whole `nvars x nvars` QP Hessian
    /// (columns beyond its size get no entries).
    pub fn new(
        layout: QpLayout,
        p_pattern: &CscPattern,
        max_iter: u32,
        tol: f64,
        linear_solver: QpLinearSolver,
    ) -> Self {
        let nv = layout.nvars();
        let mut p_colptr = p_pattern.colptr.clone();
        p_colptr.resize(nv + 1, p_pattern.nnz());
        let mut settings = DefaultSettings::<f64> {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            max_iter,
            direct_solve_method: match linear_solver {
                QpLinearSolver::Qdldl => "qdldl",
                QpLinearSolver::Faer => "faer",
                _ => "auto",
            }
            .to_string(),
            // faer otherwise uses rayon's global pool (all cores): single-threaded was as fast
            // on gait2d (2 cores) and keeps results independent of the machine's core count.
            max_threads: 1,
            // No iterative refinement of the KKT solves: on gait2d_track and arm26_reach it
            // cost 25-30 % of the CPU time (one or two extra triangular solves per solve)
            // with the same SQP and QP iteration counts. A QP that fails is rebuilt with it
            // (`refine`), so only hard systems pay for it.
            iterative_refinement_enable: false,
            ..DefaultSettings::default()
        };
        set_tolerances(&mut settings, tol);
        let a = layout.a_init.clone();
        let nrows = layout.rows.len();
        Self {
            p: vec![0.0; p_pattern.nnz()],
            q: vec![0.0; nv],
            a,
            b: vec![0.0; nrows],
            p_colptr,
            p_rowval: p_pattern.rowval.clone(),
            layout,
            settings,
            solver: None,
            rebuild: false,
            refine: false,
            tol,
            cancel: None,
        }
    }

    /// A flag Clarabel checks after every interior-point iteration: once set, the solve ends
    /// with `CallbackTerminated` (a run stops within one iteration, not one QP).
    pub fn set_cancel_flag(&mut self, flag: Arc<AtomicBool>) {
        if let Some(s) = self.solver.as_mut() {
            Self::install_cancel(s, &flag);
        }
        self.cancel = Some(flag);
    }

    fn install_cancel(s: &mut DefaultSolver<f64>, flag: &Arc<AtomicBool>) {
        let flag = flag.clone();
        s.set_termination_callback(move |_| flag.load(Ordering::Relaxed));
    }

    /// Sets the gap and feasibility tolerance of the following solves.
    pub fn set_tol(&mut self, tol: f64) {
        self.tol = tol;
    }

    fn build(&mut self) -> Result<(), String> {
        let nv = self.layout.nvars();
        let p = CscMatrix::new(
            nv,
            nv,
            self.p_colptr.clone(),
            self.p_rowval.clone(),
            self.p.clone(),
        );
        let a = CscMatrix::new(
            self.layout.rows.len(),
            nv,
            self.layout.a_colptr.clone(),
            self.layout.a_rowval.clone(),
            self.a.clone(),
        );
        set_tolerances(&mut self.settings, self.tol);
        self.settings.iterative_refinement_enable = self.refine;
        let mut solver = DefaultSolver::new(
            &p,
            &self.q,
            &a,
            &self.b,
            &self.layout.cones(),
            self.settings.clone(),
        )
        .map_err(|e| e.to_string())?;
        if let Some(flag) = &self.cancel {
            Self::install_cancel(&mut solver, flag);
        }
        self.solver = Some(solver);
        self.rebuild = false;
        Ok(())
    }

    /// Solves with the current `p, q, a, b` (refill, or build on first use / after a rebuild
    /// request). Returns the outcome; the solution is read with [`Self::x`] and [`Self::z`].
    pub fn solve(&mut self) -> Result<QpOutcome, String> {
        let mut setup = false;
        match self.solver.as_mut() {
            Some(s) if !self.rebuild => {
                s.update_P(&self.p).map_err(|e| e.to_string())?;
                s.update_A(&self.a).map_err(|e| e.to_string())?;
                s.update_q(&self.q).map_err(|e| e.to_string())?;
                s.update_b(&self.b).map_err(|e| e.to_string())?;
                if self.settings.tol_feas != self.tol {
                    set_tolerances(&mut self.settings, self.tol);
                    s.update_settings(self.settings.clone())
                        .map_err(|e| e.to_string())?;
                }
            }
            _ => {
                self.build()?;
                setup = true;
            }
        }
        let s = self.solver.as_mut().expect("solver built");
        s.solve();
        let sol = &s.solution;
        Ok(QpOutcome {
            status: sol.status,
            iterations: sol.iterations,
            r_prim: sol.r_prim,
            r_dual: sol.r_dual,
            setup,
        })
    }

    /// Primal solution of the last solve (steps then residuals).
    pub fn x(&self) -> &[f64] {
        self.solver.as_ref().map_or(&[], |s| &s.solution.x)
    }

    /// Dual solution of the last solve (one per row).
    pub fn z(&self) -> &[f64] {
        self.solver.as_ref().map_or(&[], |s| &s.solution.z)
    }
}

fn set_tolerances(s: &mut DefaultSettings<f64>, tol: f64) {
    s.tol_gap_abs = tol;
    s.tol_gap_rel = tol;
    s.tol_feas = tol;
    s.tol_ktratio = 1e-6_f64.max(tol);
}

/// Measures `f` and adds the elapsed time to `acc`.
#[inline]
pub(crate) fn timed<R>(acc: &mut std::time::Duration, f: impl FnOnce() -> R) -> R {
    let t = Instant::now();
    let r = f();
    *acc += t.elapsed();
    r
}
