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

/// Dense row-major square matrix helpers (the systems here are a few hundred rows).
struct Lu {
    n: usize,
    a: Vec<f64>,
    piv: Vec<usize>,
}

impl Lu {
    /// LU with partial pivoting; `None` when a pivot is below `tol * max |a|`.
    fn new(n: usize, mut a: Vec<f64>, tol: f64) -> Option<Lu> {
        let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        let mut piv = vec![0; n];
        for k in 0..n {
            let (mut p, mut best) = (k, 0.0);
            for i in k..n {
                let v = a[i * n + k].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if best <= tol * scale {
                return None;
            }
            piv[k] = p;
            if p != k {
                for j in 0..n {
                    a.swap(k * n + j, p * n + j);
                }
            }
            let d = a[k * n + k];
            for i in k + 1..n {
                let f = a[i * n + k] / d;
                if f != 0.0 {
                    a[i * n + k] = f;
                    for j in k + 1..n {
                        a[i * n + j] -= f * a[k * n + j];
                    }
                } else {
                    a[i * n + k] = 0.0;
                }
            }
        }
        Some(Lu { n, a, piv })
    }

    fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        for k in 0..n {
            b.swap(k, self.piv[k]);
        }
        for i in 0..n {
            let mut s = b[i];
            for j in 0..i {
                s -= self.a[i * n + j] * b[j];
            }
            b[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for j in i + 1..n {
                s -= self.a[i * n + j] * b[j];
            }
            b[i] = s / self.a[i * n + i];
        }
    }
}

/// Eigen-decomposition of a symmetric matrix (cyclic Jacobi): eigenvalues ascending with unit
/// eigenvectors.
pub fn symmetric_eigen(a: &[Vec<f64>]) -> Vec<(f64, Vec<f64>)> {
    let n = a.len();
    let mut m: Vec<Vec<f64>> = a.to_vec();
    let mut v: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| f64::from(u8::from(i == j))).collect())
        .collect();
    for _ in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| m[i][j] * m[i][j])
            .sum();
        let diag: f64 = (0..n).map(|i| m[i][i] * m[i][i]).sum();
        if off <= 1e-30 * diag.max(1e-300) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if m[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (m[q][q] - m[p][p]) / (2.0 * m[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (mkp, mkq) = (m[k][p], m[k][q]);
                    m[k][p] = c * mkp - s * mkq;
                    m[k][q] = s * mkp + c * mkq;
                }
                for k in 0..n {
                    let (mpk, mqk) = (m[p][k], m[q][k]);
                    m[p][k] = c * mpk - s * mqk;
                    m[q][k] = s * mpk + c * mqk;
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let mut out: Vec<(f64, Vec<f64>)> = (0..n)
        .map(|i| (m[i][i], (0..n).map(|k| v[k][i]).collect()))
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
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
                 parameters (free excitation without effort penalty?)",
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

/// Inverse of a symmetric positive definite matrix through its eigen-decomposition; `None`
/// when the smallest eigenvalue is below `rel` times the largest.
pub fn spd_inverse(a: &[Vec<f64>], rel: f64) -> Option<Vec<Vec<f64>>> {
    let n = a.len();
    let eig = symmetric_eigen(a);
    let max = eig.last().map_or(0.0, |e| e.0);
    if n == 0 || max <= 0.0 || eig[0].0 <= rel * max {
        return None;
    }
    let mut inv = vec![vec![0.0; n]; n];
    for (lam, v) in &eig {
        for i in 0..n {
            for j in 0..n {
                inv[i][j] += v[i] * v[j] / lam;
            }
        }
    }
    Some(inv)
}

/// Two-sided standard-normal quantile for `confidence` (e.g. 1.96 for 0.95), by bisection on
/// an accurate erf.
pub fn normal_quantile(confidence: f64) -> f64 {
    let target = 0.5 + 0.5 * confidence;
    let (mut lo, mut hi) = (0.0, 10.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if normal_cdf(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Student-t quantile (two-sided `confidence`, `dof` degrees of freedom), by bisection on the
/// regularized incomplete beta function; the normal quantile for large `dof`.
pub fn t_quantile(confidence: f64, dof: f64) -> f64 {
    if dof > 1e4 {
        return normal_quantile(confidence);
    }
    let target = 1.0 - confidence; // two-sided tail mass
    let tail = |t: f64| inc_beta(dof / (dof + t * t), 0.5 * dof, 0.5);
    let (mut lo, mut hi) = (0.0, 1e3);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if tail(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn normal_cdf(x: f64) -> f64 {
    0.5 * (1.0 + erf(x / std::f64::consts::SQRT_2))
}

/// erf by its Taylor series (|x| < 3) or continued fraction (1e-15 accuracy is not needed:
/// 1e-12 is plenty for quantiles).
fn erf(x: f64) -> f64 {
    if x < 0.0 {
        return -erf(-x);
    }
    if x < 3.0 {
        let mut sum = x;
        let mut term = x;
        let x2 = x * x;
        for k in 1..200 {
            term *= -x2 / k as f64;
            let add = term / (2 * k + 1) as f64;
            sum += add;
            if add.abs() < 1e-17 {
                break;
            }
        }
        sum * 2.0 / std::f64::consts::PI.sqrt()
    } else {
        // erfc continued fraction (Lentz)
        let mut f = x;
        let mut cc = x;
        let mut d = 0.0;
        for k in 1..200 {
            let a = k as f64 * 0.5;
            d = x + a * d;
            d = if d.abs() < 1e-300 { 1e-300 } else { 1.0 / d };
            cc = x + a / cc;
            let delta = cc * d;
            f *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        1.0 - (-x * x).exp() / (f * std::f64::consts::PI.sqrt())
    }
}

fn ln_gamma(x: f64) -> f64 {
    // Lanczos (g = 7, n = 9)
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularized incomplete beta `I_x(a, b)` (continued fraction, Numerical Recipes' scheme).
fn inc_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - inc_beta(1.0 - x, b, a);
    }
    let tiny = 1e-300;
    let (mut c, mut d) = (1.0, 1.0 - (a + b) * x / (a + 1.0));
    d = if d.abs() < tiny { tiny } else { d };
    d = 1.0 / d;
    let mut f = d;
    for m in 1..300 {
        let m = m as f64;
        let num = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
        d = 1.0 + num * d;
        d = if d.abs() < tiny { tiny } else { d };
        c = 1.0 + num / c;
        c = if c.abs() < tiny { tiny } else { c };
        d = 1.0 / d;
        f *= d * c;
        let num = -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0));
        d = 1.0 + num * d;
        d = if d.abs() < tiny { tiny } else { d };
        c = 1.0 + num / c;
        c = if c.abs() < tiny { tiny } else { c };
        d = 1.0 / d;
        let delta = d * c;
        f *= delta;
        if (delta - 1.0).abs() < 1e-15 {
            break;
        }
    }
    front * f / a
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
}
