//! Making the QP Hessian positive semidefinite: block-wise eigenvalue clipping and a dense
//! damped BFGS. All routines work in caller-owned buffers (no allocation per call).

/// Cyclic Jacobi eigen-decomposition of the symmetric `k x k` column-major matrix `a`
/// (overwritten: its diagonal ends up holding the eigenvalues); `v` receives the eigenvectors
/// as columns. Jacobi is chosen over nalgebra's `SymmetricEigen` because it runs in place
/// without allocating, and is accurate for the small blocks (k <~ 20) collocation produces.
pub fn jacobi_eigen(k: usize, a: &mut [f64], v: &mut [f64]) {
    debug_assert!(a.len() >= k * k && v.len() >= k * k);
    v[..k * k].fill(0.0);
    for i in 0..k {
        v[i + i * k] = 1.0;
    }
    if k < 2 {
        return;
    }
    let frob: f64 = a[..k * k].iter().map(|x| x * x).sum::<f64>().sqrt();
    if frob == 0.0 || !frob.is_finite() {
        return;
    }
    for _sweep in 0..60 {
        let mut off = 0.0;
        for q in 1..k {
            for p in 0..q {
                off += a[p + q * k] * a[p + q * k];
            }
        }
        if off.sqrt() <= 1e-15 * frob {
            break;
        }
        for q in 1..k {
            for p in 0..q {
                let apq = a[p + q * k];
                if apq.abs() <= 1e-300 {
                    continue;
                }
                let app = a[p + p * k];
                let aqq = a[q + q * k];
                let theta = (aqq - app) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // A <- J' A J with J the rotation in the (p, q) plane.
                for r in 0..k {
                    let arp = a[r + p * k];
                    let arq = a[r + q * k];
                    a[r + p * k] = c * arp - s * arq;
                    a[r + q * k] = s * arp + c * arq;
                }
                for r in 0..k {
                    let apr = a[p + r * k];
                    let aqr = a[q + r * k];
                    a[p + r * k] = c * apr - s * aqr;
                    a[q + r * k] = s * apr + c * aqr;
                }
                a[p + q * k] = 0.0;
                a[q + p * k] = 0.0;
                for r in 0..k {
                    let vrp = v[r + p * k];
                    let vrq = v[r + q * k];
                    v[r + p * k] = c * vrp - s * vrq;
                    v[r + q * k] = s * vrp + c * vrq;
                }
            }
        }
    }
}

/// Dense Cholesky test: is `a - shift I` positive definite? Uses `work` (k*k).
fn is_pd(k: usize, a: &[f64], shift: f64, work: &mut [f64]) -> bool {
    work[..k * k].copy_from_slice(&a[..k * k]);
    for j in 0..k {
        let mut d = work[j + j * k] - shift;
        for p in 0..j {
            d -= work[j + p * k] * work[j + p * k];
        }
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        work[j + j * k] = d;
        for i in j + 1..k {
            let mut s = work[i + j * k];
            for p in 0..j {
                s -= work[i + p * k] * work[j + p * k];
            }
            work[i + j * k] = s / d;
        }
    }
    true
}

/// Replaces the symmetric block `a` (k x k, column-major, full) by `V max(Lambda, floor) V'`
/// where `floor = rel_floor * max(1, max |lambda|)`. Returns true if the block was modified.
/// `v`, `w` are k*k work buffers.
pub fn convexify_block(
    k: usize,
    a: &mut [f64],
    rel_floor: f64,
    v: &mut [f64],
    w: &mut [f64],
) -> bool {
    if k == 0 {
        return false;
    }
    // Symmetrize (guards against round-off in the callback).
    for q in 0..k {
        for p in 0..q {
            let s = 0.5 * (a[p + q * k] + a[q + p * k]);
            a[p + q * k] = s;
            a[q + p * k] = s;
        }
    }
    let amax = a[..k * k].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let floor = rel_floor * amax.max(1.0);
    if is_pd(k, a, floor, w) {
        return false;
    }
    jacobi_eigen(k, a, v);
    // w[i] = clipped eigenvalues
    let lam_max = (0..k).fold(0.0f64, |m, i| m.max(a[i + i * k].abs()));
    let floor = rel_floor * lam_max.max(1.0);
    for i in 0..k {
        w[i] = a[i + i * k].max(floor);
    }
    for q in 0..k {
        for p in 0..=q {
            let mut s = 0.0;
            for i in 0..k {
                s += v[p + i * k] * w[i] * v[q + i * k];
            }
            a[p + q * k] = s;
            a[q + p * k] = s;
        }
    }
    true
}

/// Dense damped BFGS approximation `B` (n x n, full, column-major) of the Lagrangian Hessian.
pub struct DampedBfgs {
    n: usize,
    /// The matrix, full storage.
    pub b: Vec<f64>,
    bs: Vec<f64>,
    initialized: bool,
}

impl DampedBfgs {
    /// Identity start.
    pub fn new(n: usize) -> Self {
        let mut s = Self {
            n,
            b: vec![0.0; n * n],
            bs: vec![0.0; n],
            initialized: false,
        };
        s.reset();
        s
    }

    /// Back to the identity (after a failed line search); the next update rescales it.
    pub fn reset(&mut self) {
        let n = self.n;
        self.b.fill(0.0);
        for i in 0..n {
            self.b[i + i * n] = 1.0;
        }
        self.initialized = false;
    }

    /// Powell-damped update with step `s` and gradient-of-Lagrangian change `y`.
    /// Returns false if skipped (tiny step).
    pub fn update(&mut self, s: &[f64], y: &[f64]) -> bool {
        let n = self.n;
        let ss: f64 = s.iter().map(|v| v * v).sum();
        if ss <= 1e-300 {
            return false;
        }
        let sy: f64 = s.iter().zip(y).map(|(a, b)| a * b).sum();
        if !self.initialized {
            // Shanno-Phua scaling of the initial matrix.
            let yy: f64 = y.iter().map(|v| v * v).sum();
            if sy > 0.0 && yy > 0.0 {
                let g = (yy / sy).clamp(1e-6, 1e6);
                for i in 0..n {
                    self.b[i + i * n] = g;
                }
            }
            self.initialized = true;
        }
        for i in 0..n {
            let mut v = 0.0;
            for j in 0..n {
                v += self.b[i + j * n] * s[j];
            }
            self.bs[i] = v;
        }
        let sbs: f64 = s.iter().zip(&self.bs).map(|(a, b)| a * b).sum();
        if !(sbs > 0.0) || !sbs.is_finite() {
            self.reset();
            return false;
        }
        // Powell damping: r = theta y + (1 - theta) B s with s'r >= 0.2 s'Bs.
        let theta = if sy >= 0.2 * sbs {
            1.0
        } else {
            0.8 * sbs / (sbs - sy)
        };
        let sr = theta * sy + (1.0 - theta) * sbs;
        if !(sr > 0.0) || !sr.is_finite() {
            return false;
        }
        for j in 0..n {
            let rj = theta * y[j] + (1.0 - theta) * self.bs[j];
            for i in 0..n {
                let ri = theta * y[i] + (1.0 - theta) * self.bs[i];
                self.b[i + j * n] += ri * rj / sr - self.bs[i] * self.bs[j] / sbs;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_reconstructs_and_diagonalizes() {
        // A symmetric 4x4 with known eigenvalues: Q diag(3, -1, 0.5, 2) Q' where Q is a
        // Householder reflection (orthogonal by construction).
        let u = [1.0, 2.0, -1.0, 0.5];
        let uu: f64 = u.iter().map(|x| x * x).sum();
        let k = 4;
        let mut q = [0.0; 16];
        for i in 0..k {
            for j in 0..k {
                q[i + j * k] = if i == j { 1.0 } else { 0.0 } - 2.0 * u[i] * u[j] / uu;
            }
        }
        let lam = [3.0, -1.0, 0.5, 2.0];
        let mut a = vec![0.0; 16];
        for i in 0..k {
            for j in 0..k {
                a[i + j * k] = (0..k).map(|p| q[i + p * k] * lam[p] * q[j + p * k]).sum();
            }
        }
        let mut v = vec![0.0; 16];
        let mut ev = a.clone();
        jacobi_eigen(k, &mut ev, &mut v);
        let mut got: Vec<f64> = (0..k).map(|i| ev[i + i * k]).collect();
        got.sort_by(|x, y| x.partial_cmp(y).unwrap());
        let mut want = lam.to_vec();
        want.sort_by(|x, y| x.partial_cmp(y).unwrap());
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-12, "{got:?} vs {want:?}");
        }
        // A v_i = lambda_i v_i
        for i in 0..k {
            for r in 0..k {
                let av: f64 = (0..k).map(|c| a[r + c * k] * v[c + i * k]).sum();
                assert!((av - ev[i + i * k] * v[r + i * k]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn convexify_clips_only_indefinite_blocks() {
        let k = 2;
        // PD block stays as is.
        let mut a = vec![2.0, 1.0, 1.0, 2.0];
        let (mut v, mut w) = (vec![0.0; 4], vec![0.0; 4]);
        assert!(!convexify_block(k, &mut a, 1e-8, &mut v, &mut w));
        assert_eq!(a, vec![2.0, 1.0, 1.0, 2.0]);
        // [[1, 2], [2, 1]] has eigenvalues 3 and -1 with vectors (1,1)/sqrt2, (1,-1)/sqrt2:
        // clipping gives 3/2 [[1,1],[1,1]] + floor/2 [[1,-1],[-1,1]].
        let mut a = vec![1.0, 2.0, 2.0, 1.0];
        assert!(convexify_block(k, &mut a, 1e-8, &mut v, &mut w));
        let fl = 1e-8 * 3.0;
        let want = [
            1.5 + fl / 2.0,
            1.5 - fl / 2.0,
            1.5 - fl / 2.0,
            1.5 + fl / 2.0,
        ];
        for (g, w) in a.iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{a:?}");
        }
    }

    #[test]
    fn bfgs_satisfies_secant_and_stays_pd() {
        let n = 3;
        let mut b = DampedBfgs::new(n);
        // Quadratic with Hessian H = diag(1, 4, 9): y = H s exactly.
        let h = [1.0, 4.0, 9.0];
        let steps = [[1.0, 0.0, 0.5], [0.0, 1.0, -1.0], [0.3, -0.2, 1.0]];
        for s in steps {
            let y: Vec<f64> = s.iter().zip(h).map(|(a, b)| a * b).collect();
            assert!(b.update(&s, &y));
            // Secant condition B s = y (undamped since s'y > 0.2 s'Bs here).
            for i in 0..n {
                let bs: f64 = (0..n).map(|j| b.b[i + j * n] * s[j]).sum();
                assert!((bs - y[i]).abs() < 1e-10, "secant fails");
            }
        }
        let mut w = vec![0.0; 9];
        assert!(is_pd(n, &b.b, 0.0, &mut w));
    }
}
