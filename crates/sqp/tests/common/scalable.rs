//! Scalable sparse test problems with known answers (shared by tests and benches).
#![allow(dead_code)]

use hilltop_sqp::{CscPattern, EvalError, HessianBlock, Nlp};
use num_dual::{Dual64, DualNum, HyperDual64};

/// Discretized linear-quadratic optimal control of a double integrator:
///
/// ```text
/// min  sum_{k<N} h/2 (q1 p_k^2 + q2 v_k^2 + r u_k^2) + 1/2 (qf p_N^2 + qf v_N^2)
/// s.t. p_{k+1} = p_k + h v_k + h^2/2 u_k,  v_{k+1} = v_k + h u_k,  (p_0, v_0) fixed,
///      |u_k| <= u_max (inactive: checked against the unconstrained Riccati solution).
/// ```
/// Variables: `[p_0, v_0, ..., p_N, v_N, u_0, ..., u_{N-1}]`, n = 3N + 2.
pub struct LqControl {
    pub steps: usize,
    pub h: f64,
    pub q: [f64; 2],
    pub r: f64,
    pub qf: f64,
    pub x0: [f64; 2],
    pub u_max: f64,
}

impl LqControl {
    pub fn new(steps: usize) -> Self {
        Self {
            steps,
            h: 10.0 / steps as f64,
            q: [1.0, 0.1],
            r: 0.1,
            qf: 10.0,
            x0: [1.0, 0.0],
            u_max: 1e3,
        }
    }
    fn xi(&self, k: usize) -> usize {
        2 * k
    }
    fn ui(&self, k: usize) -> usize {
        2 * (self.steps + 1) + k
    }

    /// Riccati recursion for the same problem: returns (optimal cost, states, controls).
    pub fn riccati(&self) -> (f64, Vec<[f64; 2]>, Vec<f64>) {
        let h = self.h;
        let a = [[1.0, h], [0.0, 1.0]];
        let b = [h * h / 2.0, h];
        let qd = [h * self.q[0], h * self.q[1]];
        let r = h * self.r;
        let mut p = [[self.qf, 0.0], [0.0, self.qf]];
        let mut gains = vec![[0.0; 2]; self.steps];
        for k in (0..self.steps).rev() {
            // pb = P b, s = r + b'P b, K = (b'P A)/s
            let pb = [
                p[0][0] * b[0] + p[0][1] * b[1],
                p[1][0] * b[0] + p[1][1] * b[1],
            ];
            let s = r + b[0] * pb[0] + b[1] * pb[1];
            let bpa = [
                pb[0] * a[0][0] + pb[1] * a[1][0],
                pb[0] * a[0][1] + pb[1] * a[1][1],
            ];
            let kk = [bpa[0] / s, bpa[1] / s];
            gains[k] = kk;
            // P <- Q + A'P A - A'P b K
            let mut pa = [[0.0; 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    pa[i][j] = p[i][0] * a[0][j] + p[i][1] * a[1][j];
                }
            }
            let mut np = [[0.0; 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    let apa = a[0][i] * pa[0][j] + a[1][i] * pa[1][j];
                    np[i][j] = apa - bpa[i] * kk[j] + if i == j { qd[i] } else { 0.0 };
                }
            }
            p = np;
        }
        let x0 = self.x0;
        let cost = 0.5
            * (x0[0] * (p[0][0] * x0[0] + p[0][1] * x0[1])
                + x0[1] * (p[1][0] * x0[0] + p[1][1] * x0[1]));
        let mut xs = vec![x0];
        let mut us = Vec::with_capacity(self.steps);
        for kk in gains.iter() {
            let x = *xs.last().unwrap();
            let u = -(kk[0] * x[0] + kk[1] * x[1]);
            us.push(u);
            xs.push([x[0] + h * x[1] + h * h / 2.0 * u, x[1] + h * u]);
        }
        (cost, xs, us)
    }
}

impl Nlp for LqControl {
    fn num_variables(&self) -> usize {
        3 * self.steps + 2
    }
    fn num_constraints(&self) -> usize {
        2 * self.steps
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
        lower[0] = self.x0[0];
        upper[0] = self.x0[0];
        lower[1] = self.x0[1];
        upper[1] = self.x0[1];
        for k in 0..self.steps {
            lower[self.ui(k)] = -self.u_max;
            upper[self.ui(k)] = self.u_max;
        }
    }
    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(0.0);
        upper.fill(0.0);
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let h = self.h;
        let mut f = 0.0;
        for k in 0..self.steps {
            let (p, v, u) = (x[self.xi(k)], x[self.xi(k) + 1], x[self.ui(k)]);
            f += 0.5 * h * (self.q[0] * p * p + self.q[1] * v * v + self.r * u * u);
        }
        let n = self.xi(self.steps);
        f += 0.5 * self.qf * (x[n] * x[n] + x[n + 1] * x[n + 1]);
        Ok(f)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        let h = self.h;
        for k in 0..self.steps {
            g[self.xi(k)] = h * self.q[0] * x[self.xi(k)];
            g[self.xi(k) + 1] = h * self.q[1] * x[self.xi(k) + 1];
            g[self.ui(k)] = h * self.r * x[self.ui(k)];
        }
        let n = self.xi(self.steps);
        g[n] = self.qf * x[n];
        g[n + 1] = self.qf * x[n + 1];
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> Result<(), EvalError> {
        let h = self.h;
        for k in 0..self.steps {
            let (p, v, u) = (x[self.xi(k)], x[self.xi(k) + 1], x[self.ui(k)]);
            let (pn, vn) = (x[self.xi(k + 1)], x[self.xi(k + 1) + 1]);
            c[2 * k] = pn - p - h * v - h * h / 2.0 * u;
            c[2 * k + 1] = vn - v - h * u;
        }
        Ok(())
    }
    fn jacobian_pattern(&self) -> CscPattern {
        let mut e = Vec::new();
        for k in 0..self.steps {
            let (r0, r1) = (2 * k, 2 * k + 1);
            e.extend([
                (r0, self.xi(k)),
                (r0, self.xi(k) + 1),
                (r0, self.ui(k)),
                (r0, self.xi(k + 1)),
            ]);
            e.extend([
                (r1, self.xi(k) + 1),
                (r1, self.ui(k)),
                (r1, self.xi(k + 1) + 1),
            ]);
        }
        CscPattern::from_entries(self.num_constraints(), self.num_variables(), &e)
    }
    fn jacobian_values(&mut self, _x: &[f64], values: &mut [f64]) -> Result<(), EvalError> {
        // Linear constraints: fill through the pattern (values are constant).
        let pat = self.jacobian_pattern();
        let h = self.h;
        for j in 0..pat.ncols {
            for k in pat.colptr[j]..pat.colptr[j + 1] {
                let row = pat.rowval[k];
                let step = row / 2;
                let pos = row.is_multiple_of(2);
                values[k] = if j == self.ui(step) {
                    if pos { -h * h / 2.0 } else { -h }
                } else if j == self.xi(step + 1) || j == self.xi(step + 1) + 1 {
                    1.0
                } else if j == self.xi(step) {
                    -1.0
                } else if pos {
                    -h
                } else {
                    -1.0
                };
            }
        }
        Ok(())
    }
    fn hessian_pattern(&self) -> CscPattern {
        let n = self.num_variables();
        let e: Vec<(usize, usize)> = (0..n).map(|j| (j, j)).collect();
        CscPattern::from_entries(n, n, &e)
    }
    fn hessian_values(
        &mut self,
        _x: &[f64],
        sigma: f64,
        _l: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        let h = self.h;
        for k in 0..self.steps {
            values[self.xi(k)] = sigma * h * self.q[0];
            values[self.xi(k) + 1] = sigma * h * self.q[1];
            values[self.ui(k)] = sigma * h * self.r;
        }
        let n = self.xi(self.steps);
        values[n] = sigma * self.qf;
        values[n + 1] = sigma * self.qf;
        Ok(())
    }
}

/// Chained Rosenbrock function with trigonometric-exponential equality constraints
/// (Lukšan & Vlček 1999, "Sparse and partially separable test problems for unconstrained and
/// equality constrained optimization", problem 5.1):
///
/// ```text
/// min  sum_{i<n-1} 100 (x_i^2 - x_{i+1})^2 + (x_i - 1)^2
/// s.t. 3 x_{k+1}^3 + 2 x_{k+2} - 5 + sin(x_{k+1} - x_{k+2}) sin(x_{k+1} + x_{k+2})
///        + 4 x_{k+1} - x_k exp(x_k - x_{k+1}) - 3 = 0,   k = 0..n-3,
///      -5 <= x_i <= 5.
/// ```
/// Known solution: `x* = (1, ..., 1)`, `f* = 0` (f >= 0 everywhere and x* is feasible:
/// 3 + 2 - 5 + 0 + 4 - 1 - 3 = 0). The Hessian is offered as 2x2 objective blocks and 3x3
/// constraint blocks, so the default strategy is block convexification.
pub struct ChainedRosenbrock {
    pub n: usize,
}

fn rosen_term<T: DualNum<Primitive = f64> + Copy>(a: T, b: T) -> T {
    (a * a - b).powi(2) * 100.0 + (a - 1.0).powi(2)
}

fn lv_constraint<T: DualNum<Primitive = f64> + Copy>(a: T, b: T, c: T) -> T {
    b.powi(3) * 3.0 + c * 2.0 - 5.0 + (b - c).sin() * (b + c).sin() + b * 4.0
        - a * (a - b).exp()
        - 3.0
}

impl ChainedRosenbrock {
    /// Starting point (0.5, 1.5, 0.5, 1.5, ...). From the classic Rosenbrock start
    /// (-1.2, 1, ...) or from 0 the solver converges to a different KKT point of this nonconvex
    /// problem (max |x - 1| = 1.95), so those starts cannot test the known answer.
    pub fn start(&self) -> Vec<f64> {
        (0..self.n)
            .map(|i| if i % 2 == 0 { 0.5 } else { 1.5 })
            .collect()
    }
}

impl Nlp for ChainedRosenbrock {
    fn num_variables(&self) -> usize {
        self.n
    }
    fn num_constraints(&self) -> usize {
        self.n - 2
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(-5.0);
        upper.fill(5.0);
    }
    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(0.0);
        upper.fill(0.0);
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok((0..self.n - 1).map(|i| rosen_term(x[i], x[i + 1])).sum())
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g.fill(0.0);
        for i in 0..self.n - 1 {
            let a = rosen_term(Dual64::new(x[i], 1.0), Dual64::from_re(x[i + 1]));
            let b = rosen_term(Dual64::from_re(x[i]), Dual64::new(x[i + 1], 1.0));
            g[i] += a.eps;
            g[i + 1] += b.eps;
        }
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> Result<(), EvalError> {
        for k in 0..self.n - 2 {
            c[k] = lv_constraint(x[k], x[k + 1], x[k + 2]);
        }
        Ok(())
    }
    fn jacobian_pattern(&self) -> CscPattern {
        let e: Vec<(usize, usize)> = (0..self.n - 2)
            .flat_map(|k| [(k, k), (k, k + 1), (k, k + 2)])
            .collect();
        CscPattern::from_entries(self.n - 2, self.n, &e)
    }
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError> {
        // Column j holds rows j-2, j-1, j (those that exist), in increasing order.
        let m = self.n - 2;
        let mut idx = 0;
        for j in 0..self.n {
            for k in j.saturating_sub(2)..=j.min(m - 1) {
                let slot = j - k;
                let mut v = [
                    Dual64::from_re(x[k]),
                    Dual64::from_re(x[k + 1]),
                    Dual64::from_re(x[k + 2]),
                ];
                v[slot].eps = 1.0;
                values[idx] = lv_constraint(v[0], v[1], v[2]).eps;
                idx += 1;
            }
        }
        Ok(())
    }
    fn hessian_pattern(&self) -> CscPattern {
        let e: Vec<(usize, usize)> = (0..self.n)
            .flat_map(|j| (j.saturating_sub(2)..=j).map(move |i| (i, j)))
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
        // Assemble from the blocks (same numbers, scattered into the banded pattern).
        let blocks = self.hessian_blocks().unwrap();
        let total: usize = blocks.iter().map(|b| b.vars.len().pow(2)).sum();
        let mut bv = vec![0.0; total];
        self.hessian_block_values(x, sigma, lambda, &mut bv)?;
        let pat = self.hessian_pattern();
        values.fill(0.0);
        let mut off = 0;
        for b in &blocks {
            let k = b.vars.len();
            for q in 0..k {
                for p in 0..=q {
                    let (r, c) = (b.vars[p], b.vars[q]);
                    values[pat.find(r, c).unwrap()] += bv[off + p + q * k];
                }
            }
            off += k * k;
        }
        Ok(())
    }
    fn hessian_blocks(&self) -> Option<Vec<HessianBlock>> {
        let mut b: Vec<HessianBlock> = (0..self.n - 1)
            .map(|i| HessianBlock {
                vars: vec![i, i + 1],
            })
            .collect();
        b.extend((0..self.n - 2).map(|k| HessianBlock {
            vars: vec![k, k + 1, k + 2],
        }));
        Some(b)
    }
    fn hessian_block_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        let mut off = 0;
        for i in 0..self.n - 1 {
            for q in 0..2 {
                for p in 0..2 {
                    let mut v = [HyperDual64::from_re(x[i]), HyperDual64::from_re(x[i + 1])];
                    v[p].eps1 = 1.0;
                    v[q].eps2 = 1.0;
                    values[off + p + 2 * q] = sigma * rosen_term(v[0], v[1]).eps1eps2;
                }
            }
            off += 4;
        }
        for k in 0..self.n - 2 {
            for q in 0..3 {
                for p in 0..3 {
                    let mut v = [
                        HyperDual64::from_re(x[k]),
                        HyperDual64::from_re(x[k + 1]),
                        HyperDual64::from_re(x[k + 2]),
                    ];
                    v[p].eps1 = 1.0;
                    v[q].eps2 = 1.0;
                    values[off + p + 3 * q] = lambda[k] * lv_constraint(v[0], v[1], v[2]).eps1eps2;
                }
            }
            off += 9;
        }
        Ok(())
    }
}
