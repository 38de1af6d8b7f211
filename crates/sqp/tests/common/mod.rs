//! Test helpers: a dense NLP whose derivatives come from num-dual (forward-mode dual and
//! hyper-dual numbers), and an independent KKT check of a returned solution.
#![allow(dead_code, clippy::needless_range_loop)]

use hilltop_sqp::{CscPattern, EvalError, Nlp, SqpSolution};
use num_dual::{Dual64, DualNum, HyperDual64};

pub mod scalable;

pub const INF: f64 = f64::INFINITY;

/// Residual function of a least-squares objective `f = sum r_k^2`.
pub type Residuals = fn(&[Dual64], &mut [Dual64]);

/// Objective at three scalar types (the same generic function instantiated).
pub struct Funcs {
    pub f0: fn(&[f64]) -> f64,
    pub f1: fn(&[Dual64]) -> Dual64,
    pub f2: fn(&[HyperDual64]) -> HyperDual64,
    pub c0: fn(&[f64], &mut [f64]),
    pub c1: fn(&[Dual64], &mut [Dual64]),
    pub c2: fn(&[HyperDual64], &mut [HyperDual64]),
}

/// A small dense NLP differentiated exactly with dual numbers.
pub struct DenseNlp {
    pub name: &'static str,
    pub n: usize,
    pub m: usize,
    pub xl: Vec<f64>,
    pub xu: Vec<f64>,
    pub cl: Vec<f64>,
    pub cu: Vec<f64>,
    pub funcs: Funcs,
    pub least_squares: Option<Residuals>,
    pub n_residuals: usize,
    bx1: Vec<Dual64>,
    bc1: Vec<Dual64>,
    bx2: Vec<HyperDual64>,
    bc2: Vec<HyperDual64>,
}

impl DenseNlp {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: &'static str,
        n: usize,
        m: usize,
        xl: Vec<f64>,
        xu: Vec<f64>,
        cl: Vec<f64>,
        cu: Vec<f64>,
        funcs: Funcs,
    ) -> Self {
        assert_eq!(xl.len(), n);
        assert_eq!(xu.len(), n);
        assert_eq!(cl.len(), m);
        assert_eq!(cu.len(), m);
        Self {
            name,
            n,
            m,
            xl,
            xu,
            cl,
            cu,
            funcs,
            least_squares: None,
            n_residuals: 0,
            bx1: vec![Dual64::from_re(0.0); n],
            bc1: vec![Dual64::from_re(0.0); m],
            bx2: vec![HyperDual64::from_re(0.0); n],
            bc2: vec![HyperDual64::from_re(0.0); m],
        }
    }

    /// Dense Jacobian (row-major m x n) at x, for the KKT check.
    pub fn dense_jacobian(&mut self, x: &[f64]) -> Vec<f64> {
        let mut v = vec![0.0; self.m * self.n];
        self.jacobian_values(x, &mut v).unwrap();
        // stored column-major (col j rows 0..m) -> row-major
        let mut out = vec![0.0; self.m * self.n];
        for j in 0..self.n {
            for i in 0..self.m {
                out[i * self.n + j] = v[j * self.m + i];
            }
        }
        out
    }
}

impl Nlp for DenseNlp {
    fn num_variables(&self) -> usize {
        self.n
    }
    fn num_constraints(&self) -> usize {
        self.m
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&self.xl);
        upper.copy_from_slice(&self.xu);
    }
    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&self.cl);
        upper.copy_from_slice(&self.cu);
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok((self.funcs.f0)(x))
    }
    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        for j in 0..self.n {
            for k in 0..self.n {
                self.bx1[k] = Dual64::new(x[k], if k == j { 1.0 } else { 0.0 });
            }
            grad[j] = (self.funcs.f1)(&self.bx1).eps;
        }
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> Result<(), EvalError> {
        (self.funcs.c0)(x, c);
        Ok(())
    }
    fn jacobian_pattern(&self) -> CscPattern {
        let e: Vec<(usize, usize)> = (0..self.n)
            .flat_map(|j| (0..self.m).map(move |i| (i, j)))
            .collect();
        CscPattern::from_entries(self.m, self.n, &e)
    }
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError> {
        for j in 0..self.n {
            for k in 0..self.n {
                self.bx1[k] = Dual64::new(x[k], if k == j { 1.0 } else { 0.0 });
            }
            (self.funcs.c1)(&self.bx1, &mut self.bc1);
            for i in 0..self.m {
                values[j * self.m + i] = self.bc1[i].eps;
            }
        }
        Ok(())
    }
    fn hessian_pattern(&self) -> CscPattern {
        let e: Vec<(usize, usize)> = (0..self.n)
            .flat_map(|j| (0..=j).map(move |i| (i, j)))
            .collect();
        CscPattern::from_entries(self.n, self.n, &e)
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        let mut idx = 0;
        for j in 0..self.n {
            for i in 0..=j {
                for k in 0..self.n {
                    let e1 = if k == i { 1.0 } else { 0.0 };
                    let e2 = if k == j { 1.0 } else { 0.0 };
                    self.bx2[k] = HyperDual64::new(x[k], e1, e2, 0.0);
                }
                let mut l = (self.funcs.f2)(&self.bx2).eps1eps2 * sigma;
                if self.m > 0 {
                    (self.funcs.c2)(&self.bx2, &mut self.bc2);
                    for r in 0..self.m {
                        l += lambda[r] * self.bc2[r].eps1eps2;
                    }
                }
                values[idx] = l;
                idx += 1;
            }
        }
        Ok(())
    }
    fn has_gauss_newton(&self) -> bool {
        self.least_squares.is_some()
    }
    fn gauss_newton_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        // f = sum r_k^2 -> GN Hessian 2 R'R.
        let res = self
            .least_squares
            .ok_or_else(|| EvalError("no residuals".into()))?;
        let nr = self.n_residuals;
        let mut jr = vec![0.0; nr * self.n];
        let mut rb = vec![Dual64::from_re(0.0); nr];
        for j in 0..self.n {
            for k in 0..self.n {
                self.bx1[k] = Dual64::new(x[k], if k == j { 1.0 } else { 0.0 });
            }
            res(&self.bx1, &mut rb);
            for r in 0..nr {
                jr[r * self.n + j] = rb[r].eps;
            }
        }
        let mut idx = 0;
        for j in 0..self.n {
            for i in 0..=j {
                let s: f64 = (0..nr)
                    .map(|r| jr[r * self.n + i] * jr[r * self.n + j])
                    .sum();
                values[idx] = 2.0 * sigma * s;
                idx += 1;
            }
        }
        Ok(())
    }
    fn constraint_name(&self, index: usize) -> String {
        format!("{} c{}", self.name, index + 1)
    }
}

/// Independent KKT check of `sol` for `nlp` with the solver's own scaling factors applied
/// (so the tolerance means the same as the solver's `tol`): returns (primal, dual, compl,
/// sign violation), all in the scaled problem, IPOPT-style `s_d` with `s_max = 100`.
pub fn kkt_check(nlp: &mut DenseNlp, sol: &SqpSolution) -> (f64, f64, f64, f64) {
    let (n, m) = (nlp.n, nlp.m);
    let x = &sol.x;
    let sf = sol.objective_scale;
    let sc = &sol.constraint_scale;
    let mut g = vec![0.0; n];
    nlp.gradient(x, &mut g).unwrap();
    let jac = nlp.dense_jacobian(x);
    let mut c = vec![0.0; m];
    nlp.constraints(x, &mut c).unwrap();
    // scaled multipliers
    let lam: Vec<f64> = (0..m).map(|i| sol.lambda[i] * sf / sc[i]).collect();
    let z: Vec<f64> = sol.bound_multipliers.iter().map(|v| v * sf).collect();
    let l1: f64 = lam.iter().chain(&z).map(|v| v.abs()).sum();
    let sd = (l1 / (n + m) as f64).max(100.0) / 100.0;
    let mut dual = 0.0f64;
    for j in 0..n {
        let mut r = sf * g[j] + z[j];
        for i in 0..m {
            r += sc[i] * jac[i * n + j] * lam[i];
        }
        dual = dual.max(r.abs());
    }
    let mut primal = 0.0f64;
    let mut compl = 0.0f64;
    let mut sign = 0.0f64;
    for i in 0..m {
        let (lo, hi) = (nlp.cl[i] * sc[i], nlp.cu[i] * sc[i]);
        let v = c[i] * sc[i];
        primal = primal.max((lo - v).max(v - hi).max(0.0));
        if lo == hi {
            continue;
        }
        let l = lam[i];
        if l > 0.0 {
            if hi.is_finite() {
                compl = compl.max(l * (hi - v).abs());
            } else {
                sign = sign.max(l);
            }
        } else if l < 0.0 {
            if lo.is_finite() {
                compl = compl.max(-l * (v - lo).abs());
            } else {
                sign = sign.max(-l);
            }
        }
    }
    for j in 0..n {
        assert!(
            x[j] >= nlp.xl[j] && x[j] <= nlp.xu[j],
            "iterate leaves the bounds"
        );
        if nlp.xl[j] == nlp.xu[j] {
            continue;
        }
        let zj = z[j];
        if zj > 0.0 {
            if nlp.xu[j].is_finite() {
                compl = compl.max(zj * (nlp.xu[j] - x[j]));
            } else {
                sign = sign.max(zj);
            }
        } else if zj < 0.0 {
            if nlp.xl[j].is_finite() {
                compl = compl.max(-zj * (x[j] - nlp.xl[j]));
            } else {
                sign = sign.max(-zj);
            }
        }
    }
    (primal, dual / sd, compl / sd, sign / sd)
}

/// Makes a generic function usable at the three scalar types.
#[macro_export]
macro_rules! funcs {
    (f: |$x:ident| $fbody:expr, c: |$xc:ident, $c:ident| $cbody:block) => {{
        fn f<T: DualNum<Primitive = f64> + Copy>($x: &[T]) -> T {
            $fbody
        }
        #[allow(unused_variables)]
        fn c<T: DualNum<Primitive = f64> + Copy>($xc: &[T], $c: &mut [T]) {
            $cbody
        }
        $crate::common::Funcs {
            f0: f::<f64>,
            f1: f::<num_dual::Dual64>,
            f2: f::<num_dual::HyperDual64>,
            c0: c::<f64>,
            c1: c::<num_dual::Dual64>,
            c2: c::<num_dual::HyperDual64>,
        }
    }};
}

/// Silences "unused" for DualNum in files that only use the macro.
pub fn _use_dualnum<T: DualNum<Primitive = f64>>(_: T) {}
