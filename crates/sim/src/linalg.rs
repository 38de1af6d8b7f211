//! Dense LU factorization with partial pivoting, in place, for the real and complex Newton
//! matrices of Radau5 (sizes of a few dozen states: a hand-written kernel keeps the factors in
//! preallocated storage and avoids per-step allocation).
//!
//! Kept by hand after comparing with nalgebra's `DMatrix::lu` + `solve_mut` (issue 14; test
//! `lu_vs_nalgebra`, release, factor + one solve, real systems, 3 runs on the shared 2-core CI
//! machine, microseconds hand-written / nalgebra): n = 4: 0.09-0.21 / 0.11-0.43 (nalgebra
//! 1.2-2.0x slower), n = 6: 0.16-0.38 / 0.27-0.41 (1.1-1.7x slower), n = 16: 1.65-2.2 /
//! 1.0-1.5 (0.5-0.9x), n = 54: 24-30 / 22-28 (0.7-1.2x, within noise). The examples' Radau5
//! systems are 4 (hanging mass), 6 (pendulum) and 16 (arm26) states, where the hand-written
//! kernel is as fast or faster; nalgebra's LU also allocates its factors and permutation per
//! factorization, which the integrators avoid on every step, and this one kernel serves both
//! the real and the complex system.

use std::ops::{Add, Div, Mul, Sub};

use nalgebra::Complex;

/// Scalars the LU works on: `f64` and `Complex<f64>`.
pub(crate) trait LuScalar:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    const ZERO: Self;
    /// Size used for pivot selection.
    fn magnitude(self) -> f64;
}

impl LuScalar for f64 {
    const ZERO: Self = 0.0;
    #[inline]
    fn magnitude(self) -> f64 {
        self.abs()
    }
}

impl LuScalar for Complex<f64> {
    const ZERO: Self = Complex { re: 0.0, im: 0.0 };
    #[inline]
    fn magnitude(self) -> f64 {
        self.re.abs() + self.im.abs()
    }
}

/// The factorization was stopped by a zero (or non-finite) pivot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Singular;

/// Row-major n×n matrix and its LU factors (overwritten in place).
#[derive(Debug, Clone)]
pub(crate) struct Lu<T> {
    n: usize,
    a: Vec<T>,
    piv: Vec<usize>,
}

impl<T: LuScalar> Lu<T> {
    pub fn new(n: usize) -> Self {
        Self {
            n,
            a: vec![T::ZERO; n * n],
            piv: vec![0; n],
        }
    }

    /// Entry (i, j) of the matrix before `factor`.
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, v: T) {
        self.a[i * self.n + j] = v;
    }

    /// Factors P A = L U in place.
    pub fn factor(&mut self) -> Result<(), Singular> {
        let n = self.n;
        let a = &mut self.a;
        for k in 0..n {
            let mut p = k;
            let mut best = a[k * n + k].magnitude();
            for i in k + 1..n {
                let m = a[i * n + k].magnitude();
                if m > best {
                    best = m;
                    p = i;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return Err(Singular);
            }
            self.piv[k] = p;
            if p != k {
                for j in 0..n {
                    a.swap(k * n + j, p * n + j);
                }
            }
            // Eliminate below the pivot, row by row on slices (no bounds checks in the
            // inner loop).
            let (upper, lower) = a.split_at_mut((k + 1) * n);
            let row_k = &upper[k * n..(k + 1) * n];
            let pivot = row_k[k];
            for row_i in lower.chunks_exact_mut(n) {
                let l = row_i[k] / pivot;
                row_i[k] = l;
                if l.magnitude() != 0.0 {
                    for (x, &r) in row_i[k + 1..].iter_mut().zip(&row_k[k + 1..]) {
                        *x = *x - l * r;
                    }
                }
            }
        }
        Ok(())
    }

    /// Solves A x = b in place (after a successful `factor`).
    pub fn solve(&self, b: &mut [T]) {
        let n = self.n;
        let a = &self.a;
        for k in 0..n {
            b.swap(k, self.piv[k]);
        }
        for i in 1..n {
            let row = &a[i * n..i * n + i];
            let s = row.iter().zip(&b[..i]).fold(b[i], |s, (&l, &x)| s - l * x);
            b[i] = s;
        }
        for i in (0..n).rev() {
            let row = &a[i * n..(i + 1) * n];
            let s = row[i + 1..]
                .iter()
                .zip(&b[i + 1..])
                .fold(b[i], |s, (&u, &x)| s - u * x);
            b[i] = s / row[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_real_and_complex_systems_needing_pivoting() {
        // A with a zero leading entry (pivoting required); x known, b = A x.
        let a = [[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 4.0]];
        let x = [1.0, -2.0, 0.5];
        let mut lu = Lu::<f64>::new(3);
        let mut b = [0.0; 3];
        for i in 0..3 {
            for j in 0..3 {
                lu.set(i, j, a[i][j]);
                b[i] += a[i][j] * x[j];
            }
        }
        lu.factor().unwrap();
        lu.solve(&mut b);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14);
        }

        let ac = |i: usize, j: usize| Complex::new(a[i][j], (i as f64) - (j as f64) * 0.5);
        let xc = [
            Complex::new(1.0, 1.0),
            Complex::new(0.0, -2.0),
            Complex::new(3.0, 0.25),
        ];
        let mut luc = Lu::<Complex<f64>>::new(3);
        let mut bc = [Complex::new(0.0, 0.0); 3];
        for i in 0..3 {
            for j in 0..3 {
                luc.set(i, j, ac(i, j));
                bc[i] += ac(i, j) * xc[j];
            }
        }
        luc.factor().unwrap();
        luc.solve(&mut bc);
        for i in 0..3 {
            assert!((bc[i] - xc[i]).norm() < 1e-13);
        }
    }

    #[test]
    fn reports_singular_matrix() {
        let mut lu = Lu::<f64>::new(2);
        lu.set(0, 0, 1.0);
        lu.set(0, 1, 2.0);
        lu.set(1, 0, 2.0);
        lu.set(1, 1, 4.0);
        assert_eq!(lu.factor(), Err(Singular));
    }

    /// Hand-written LU against nalgebra's (`DMatrix::lu`, then `solve_mut`), factor + one
    /// solve, on diagonally dominant random systems of Radau5's sizes (hanging mass 4, pendulum
    /// 6, arm26 16 states, and a larger 54). Run with
    /// `cargo test -p hilltop-sim --release --lib lu_vs_nalgebra -- --ignored --nocapture`;
    /// the figures are in the module's comment.
    #[test]
    #[ignore = "benchmark"]
    fn lu_vs_nalgebra() {
        use std::hint::black_box;
        use std::time::Instant;
        let mut seed = 1u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in [4usize, 6, 16, 54] {
            let a: Vec<f64> = (0..n * n)
                .map(|k| rnd() + if k % (n + 1) == 0 { n as f64 } else { 0.0 })
                .collect();
            let b: Vec<f64> = (0..n).map(|_| rnd()).collect();
            let reps = 2_000_000 / (n * n);
            let mut lu = Lu::<f64>::new(n);
            let mut x = b.clone();
            let t0 = Instant::now();
            for _ in 0..reps {
                for i in 0..n {
                    for j in 0..n {
                        lu.set(i, j, a[i * n + j]);
                    }
                }
                lu.factor().unwrap();
                x.copy_from_slice(&b);
                lu.solve(&mut x);
                black_box(&x);
            }
            let ours = t0.elapsed().as_secs_f64() / reps as f64;
            let mut m = nalgebra::DMatrix::<f64>::zeros(n, n);
            let mut y = nalgebra::DVector::from_column_slice(&b);
            let t0 = Instant::now();
            for _ in 0..reps {
                for i in 0..n {
                    for j in 0..n {
                        m[(i, j)] = a[i * n + j];
                    }
                }
                let f = m.clone().lu();
                y.copy_from_slice(&b);
                assert!(f.solve_mut(&mut y));
                black_box(&y);
            }
            let theirs = t0.elapsed().as_secs_f64() / reps as f64;
            let d: f64 = x
                .iter()
                .zip(y.iter())
                .map(|(u, v)| (u - v).abs())
                .fold(0.0, f64::max);
            println!(
                "n = {n:2}: hand-written {:8.3} us, nalgebra {:8.3} us ({:.2}x), max |dx| {d:.1e}",
                ours * 1e6,
                theirs * 1e6,
                theirs / ours
            );
        }
    }
}
