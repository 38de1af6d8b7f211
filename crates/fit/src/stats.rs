//! Parameter uncertainty at the solution: the Gauss-Newton reduced Hessian, standard errors,
//! correlations, and identifiability warnings.
//!
//! The fit is `min F(x, p) = sum_k r_k(x, p)^2` subject to the collocation equations
//! `c(x, p) = 0`, with `x` the muscle states of every trial and `p` the fitted parameters.
//! With the Gauss-Newton Hessian `H = 2 J_r' J_r` (plus the priors' curvature) and the Jacobian
//! `A` of the equality rows and active bounds, the parameter block of the inverse KKT matrix
//! `[[H, A'], [A, 0]]^-1` equals `(Z' H Z)^-1`, the inverse of the reduced Hessian on the null
//! space `Z` of `A` (the directions along which the states follow the parameters). The KKT
//! matrix is block-arrow: trials couple only through `p`, so the reduction is done trial by
//! trial with the Schur complement `S = H_pp - sum_i B_i' K_i^-1 B_i` (`K_i` the trial's KKT
//! block, `B_i` its coupling to `p`), all dense and small. The covariance is
//! `2 sigma^2 S^-1` with `sigma^2 = F_data / (n_obs - n_p)` the residual variance of the
//! scaled torque errors.

// dense linear algebra reads clearer with explicit indices
#![allow(clippy::needless_range_loop)]

use hilltop_collocation::CollocationNlp;
use hilltop_sqp::Nlp;
use nalgebra::{DMatrix, DVector};
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

/// LU factors (nalgebra, partial pivoting) of a dense square matrix: the trial KKT blocks here
/// are a few hundred rows.
struct Lu {
    lu: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
}

impl Lu {
    /// Factors the row-major `n x n` matrix `a`; `None` when a pivot is below `tol * max |a|`
    /// (or not finite).
    fn new(n: usize, a: Vec<f64>, tol: f64) -> Option<Lu> {
        let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        let lu = DMatrix::from_row_slice(n, n, &a).lu();
        let u = lu.u();
        if !(0..n).all(|k| u[(k, k)].abs() > tol * scale) {
            return None;
        }
        Some(Lu { lu })
    }

    /// Solves `A x = b` in place.
    fn solve(&self, b: &mut [f64]) {
        let mut x = DVector::from_column_slice(b);
        if self.lu.solve_mut(&mut x) {
            b.copy_from_slice(x.as_slice());
        } else {
            b.fill(f64::NAN); // unreachable: `new` refuses singular factors
        }
    }
}

/// Eigen-decomposition of a symmetric matrix (nalgebra's `SymmetricEigen`): eigenvalues
/// ascending with unit eigenvectors, each signed so that its largest-magnitude component is
/// positive (the sign is otherwise arbitrary; this keeps reports stable). NaN everywhere when
/// the decomposition does not converge.
pub fn symmetric_eigen(a: &[Vec<f64>]) -> Vec<(f64, Vec<f64>)> {
    let n = a.len();
    if n == 0 {
        return Vec::new();
    }
    let Some(e) = eigen(a) else {
        return vec![(f64::NAN, vec![f64::NAN; n]); n];
    };
    let mut out: Vec<(f64, Vec<f64>)> = (0..n)
        .map(|k| {
            let mut v: Vec<f64> = e.eigenvectors.column(k).iter().copied().collect();
            let big = v
                .iter()
                .fold(0.0f64, |b, &c| if c.abs() > b.abs() { c } else { b });
            if big < 0.0 {
                v.iter_mut().for_each(|c| *c = -*c);
            }
            (e.eigenvalues[k], v)
        })
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// nalgebra's symmetric eigen-decomposition of `a`; `None` for non-finite entries or when it
/// does not converge in 1000 QR sweeps (nalgebra's default would loop for ever).
fn eigen(a: &[Vec<f64>]) -> Option<nalgebra::SymmetricEigen<f64, nalgebra::Dyn>> {
    let n = a.len();
    if a.iter().flatten().any(|v| !v.is_finite()) {
        return None;
    }
    DMatrix::from_fn(n, n, |i, j| a[i][j]).try_symmetric_eigen(f64::EPSILON, 1000)
}

/// Which variables sit on a bound at `x` (relative tolerance `1e-7`).
pub fn at_bound(lo: f64, hi: f64, x: f64) -> bool {
    let tol = 1e-7 * (1.0 + x.abs());
    (x - lo).abs() <= tol || (hi - x).abs() <= tol
}

/// The reduced Gauss-Newton Hessian `S` over the parameters not on a bound (`free[j]`), at
/// `x`. Errors when a trial's KKT block is singular (its states are not determined by the
/// parameters, e.g. a free excitation without effort penalty).
pub fn reduced_hessian(
    nlp: &mut CollocationNlp,
    x: &[f64],
    free: &[bool],
    nphases: usize,
) -> Result<Vec<Vec<f64>>, String> {
    let n = nlp.num_variables();
    let m = nlp.num_constraints();
    let (xl, xu) = {
        let (l, u) = nlp.bounds();
        (l.to_vec(), u.to_vec())
    };
    let (cl, cu) = {
        let (l, u) = nlp.row_bounds();
        (l.to_vec(), u.to_vec())
    };
    let p0 = nlp.parameter_offset();
    let np = n - p0;
    let jp = nlp.jacobian_pattern();
    let mut jv = vec![0.0; jp.nnz()];
    nlp.jacobian_values(x, &mut jv).map_err(|e| e.0)?;
    let hp = nlp.hessian_pattern();
    let mut hv = vec![0.0; hp.nnz()];
    nlp.gauss_newton_values(x, 1.0, &mut hv).map_err(|e| e.0)?;
    let mut c = vec![0.0; m];
    nlp.constraints(x, &mut c).map_err(|e| e.0)?;
    let active_row: Vec<bool> = (0..m)
        .map(|r| cl[r] == cu[r] || at_bound(cl[r], cu[r], c[r]))
        .collect();
    // parameter map (free parameters only)
    let pcol: Vec<Option<usize>> = {
        let mut k = 0;
        (0..np)
            .map(|j| {
                free[j].then(|| {
                    k += 1;
                    k - 1
                })
            })
            .collect()
    };
    let nf = free.iter().filter(|f| **f).count();
    let mut s = vec![vec![0.0; nf]; nf];
    // H_pp
    for col in p0..n {
        for e in hp.colptr[col]..hp.colptr[col + 1] {
            let row = hp.rowval[e];
            if row >= p0
                && let (Some(a), Some(b)) = (pcol[row - p0], pcol[col - p0])
            {
                s[a][b] += hv[e];
                if a != b {
                    s[b][a] += hv[e];
                }
            }
        }
    }
    // row -> phase
    let ranges: Vec<(usize, usize)> = (0..nphases)
        .map(|i| {
            let l = nlp.layout(i);
            (l.states, l.end)
        })
        .collect();
    let phase_of = |j: usize| ranges.iter().position(|&(a, b)| j >= a && j < b);
    let mut row_phase = vec![usize::MAX; m];
    for col in 0..p0 {
        for e in jp.colptr[col]..jp.colptr[col + 1] {
            if let Some(ph) = phase_of(col) {
                row_phase[jp.rowval[e]] = ph;
            }
        }
    }
    for (ph, &(a, b)) in ranges.iter().enumerate() {
        let vars: Vec<usize> = (a..b)
            // fixed variables drop out; state bounds are left out of the active set: the
            // collocation rows determine the states, and a state resting on a bound it does
            // not press against (a = 1 under maximal excitation) would make the rows dependent
            .filter(|&j| xl[j] != xu[j])
            .collect();
        let rows: Vec<usize> = (0..m)
            .filter(|&r| row_phase[r] == ph && active_row[r])
            .collect();
        let nv = vars.len();
        let nk = nv + rows.len();
        let mut vloc = vec![usize::MAX; n];
        for (k, &j) in vars.iter().enumerate() {
            vloc[j] = k;
        }
        let mut rloc = vec![usize::MAX; m];
        for (k, &r) in rows.iter().enumerate() {
            rloc[r] = nv + k;
        }
        let mut kk = vec![0.0; nk * nk];
        let mut bb = vec![vec![0.0; nk]; nf]; // columns of B
        // H entries
        for col in 0..n {
            for e in hp.colptr[col]..hp.colptr[col + 1] {
                let row = hp.rowval[e];
                let v = hv[e];
                let (lr, lc) = (vloc[row], vloc[col]);
                if lr != usize::MAX && lc != usize::MAX {
                    kk[lr * nk + lc] += v;
                    if lr != lc {
                        kk[lc * nk + lr] += v;
                    }
                } else if lr != usize::MAX && col >= p0 {
                    if let Some(f) = pcol[col - p0] {
                        bb[f][lr] += v;
                    }
                } else if lc != usize::MAX
                    && row >= p0
                    && let Some(f) = pcol[row - p0]
                {
                    bb[f][lc] += v;
                }
            }
        }
        // A entries
        for col in 0..n {
            for e in jp.colptr[col]..jp.colptr[col + 1] {
                let r = rloc[jp.rowval[e]];
                if r == usize::MAX {
                    continue;
                }
                let v = jv[e];
                if vloc[col] != usize::MAX {
                    let lc = vloc[col];
                    kk[r * nk + lc] += v;
                    kk[lc * nk + r] += v;
                } else if col >= p0
                    && let Some(f) = pcol[col - p0]
                {
                    bb[f][r] += v;
                }
            }
        }
        let lu = Lu::new(nk, kk, 1e-13).ok_or_else(|| {
            format!(
                "the KKT block of trial {} is singular: its states are not determined by the \
                 parameters",
                ph + 1
            )
        })?;
        let sol: Vec<Vec<f64>> = bb
            .iter()
            .map(|b| {
                let mut y = b.clone();
                lu.solve(&mut y);
                y
            })
            .collect();
        for a in 0..nf {
            for b in 0..nf {
                let d: f64 = bb[a].iter().zip(&sol[b]).map(|(u, v)| u * v).sum();
                s[a][b] -= d;
            }
        }
    }
    // symmetrize
    for a in 0..nf {
        for b in a + 1..nf {
            let v = 0.5 * (s[a][b] + s[b][a]);
            s[a][b] = v;
            s[b][a] = v;
        }
    }
    Ok(s)
}

/// Inverse `V diag(1/lambda) V'` of a symmetric positive definite matrix through its
/// eigen-decomposition (nalgebra); `None` when the smallest eigenvalue is below `rel` times the
/// largest.
pub fn spd_inverse(a: &[Vec<f64>], rel: f64) -> Option<Vec<Vec<f64>>> {
    let n = a.len();
    if n == 0 {
        return None;
    }
    let e = eigen(a)?;
    let (min, max) = (e.eigenvalues.min(), e.eigenvalues.max());
    if !(max > 0.0 && min > rel * max) {
        return None;
    }
    let v = &e.eigenvectors;
    let inv = v * DMatrix::from_diagonal(&e.eigenvalues.map(|l| 1.0 / l)) * v.transpose();
    Some(
        (0..n)
            .map(|i| (0..n).map(|j| inv[(i, j)]).collect())
            .collect(),
    )
}

/// Two-sided standard-normal quantile for `confidence` (e.g. 1.96 for 0.95), from statrs.
pub fn normal_quantile(confidence: f64) -> f64 {
    Normal::standard().inverse_cdf(0.5 + 0.5 * confidence)
}

/// Student-t quantile (two-sided `confidence`, `dof` > 0 degrees of freedom), from statrs;
/// NaN for `dof <= 0`.
pub fn t_quantile(confidence: f64, dof: f64) -> f64 {
    StudentsT::new(0.0, 1.0, dof).map_or(f64::NAN, |t| t.inverse_cdf(0.5 + 0.5 * confidence))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_tables() {
        // standard tables: z_0.975 = 1.959964, t_0.975(10) = 2.228139, t_0.975(3) = 3.182446
        assert!((normal_quantile(0.95) - 1.959964).abs() < 1e-5);
        assert!((t_quantile(0.95, 10.0) - 2.228139).abs() < 1e-4);
        assert!((t_quantile(0.95, 3.0) - 3.182446).abs() < 1e-4);
    }

    #[test]
    fn eigen_and_inverse() {
        let a = vec![vec![4.0, 1.0], vec![1.0, 3.0]];
        let e = symmetric_eigen(&a);
        // closed form: (7 -+ sqrt(5)) / 2
        assert!((e[0].0 - (7.0 - 5f64.sqrt()) / 2.0).abs() < 1e-12);
        assert!((e[1].0 - (7.0 + 5f64.sqrt()) / 2.0).abs() < 1e-12);
        let inv = spd_inverse(&a, 1e-12).unwrap();
        assert!((inv[0][0] - 3.0 / 11.0).abs() < 1e-12 && (inv[0][1] + 1.0 / 11.0).abs() < 1e-12);
        let mut b = vec![1.0, 2.0];
        Lu::new(2, vec![4.0, 1.0, 1.0, 3.0], 1e-14)
            .unwrap()
            .solve(&mut b);
        assert!((b[0] - 1.0 / 11.0).abs() < 1e-12 && (b[1] - 7.0 / 11.0).abs() < 1e-12);
    }

    #[test]
    fn non_finite_input_neither_hangs_nor_panics() {
        let a = vec![vec![f64::NAN, 1.0], vec![1.0, 3.0]];
        assert!(symmetric_eigen(&a).iter().all(|(l, _)| l.is_nan()));
        assert!(spd_inverse(&a, 1e-12).is_none());
        assert!(Lu::new(2, vec![f64::NAN, 1.0, 1.0, 3.0], 1e-14).is_none());
        assert!(t_quantile(0.95, 0.0).is_nan());
    }
}
