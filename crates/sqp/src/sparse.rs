//! Sparse kernels on CSC patterns and a sparse symmetric factorization (faer).
//!
//! [`SymFactor`] wraps faer 0.21's sparse Cholesky (the faer that Clarabel's `faer-sparse`
//! feature already links, so no second copy is built): the symbolic analysis (AMD ordering,
//! elimination tree, supernodes when they pay) is done once per pattern, numeric
//! factorizations then reuse it and allocate nothing. `llt` is the positive-definiteness test
//! of the convexified QP Hessian; `ldlt` with expected pivot signs factorizes quasi-definite
//! KKT matrices (active-set QP solves).

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::{LdltParams, LdltRegularization};
use faer::linalg::cholesky::llt::factor::{LltParams, LltRegularization};
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, LltRef, SymbolicCholesky, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side, Spec};

use crate::nlp::CscPattern;

/// out += J' y.
pub(crate) fn jt_mul_add(jp: &CscPattern, jv: &[f64], y: &[f64], out: &mut [f64]) {
    for j in 0..jp.ncols {
        let mut s = 0.0;
        for k in jp.colptr[j]..jp.colptr[j + 1] {
            s += jv[k] * y[jp.rowval[k]];
        }
        out[j] += s;
    }
}

/// out = J d.
pub(crate) fn j_mul(jp: &CscPattern, jv: &[f64], d: &[f64], out: &mut [f64]) {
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

/// out = P d for a symmetric matrix stored as its upper triangle.
pub(crate) fn sym_mul(pp: &CscPattern, p: &[f64], d: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for j in 0..pp.ncols {
        for k in pp.colptr[j]..pp.colptr[j + 1] {
            let r = pp.rowval[k];
            out[r] += p[k] * d[j];
            if r != j {
                out[j] += p[k] * d[r];
            }
        }
    }
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub(crate) fn inf_norm(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

pub(crate) fn all_finite(a: &[f64]) -> bool {
    a.iter().all(|v| v.is_finite())
}

/// Scatter list of `J_R' J_R` (upper triangle) onto a symmetric pattern: for every row of
/// `J_R`, every pair of its entries `(ka <= kb)` adds `J[ka] * J[kb]` at `pos`; rows can be
/// left out at fill time.
#[derive(Debug, Clone, Default)]
pub(crate) struct GramScatter {
    /// (Jacobian value index a, Jacobian value index b, position in the target pattern, row).
    pairs: Vec<(u32, u32, u32, u32)>,
}

impl GramScatter {
    /// Entries (row <= col) of `J_R' J_R` for the rows `R` (`rows[i]` true), for building the
    /// target pattern.
    pub fn entries(jp: &CscPattern, rows: &[bool]) -> Vec<(usize, usize)> {
        let by_row = row_lists(jp, rows);
        let mut e = Vec::new();
        for list in &by_row {
            for (a, &(ca, _)) in list.iter().enumerate() {
                for &(cb, _) in &list[a..] {
                    e.push((ca.min(cb), ca.max(cb)));
                }
            }
        }
        e
    }

    /// The scatter list onto `target` (which must contain [`Self::entries`]).
    pub fn new(jp: &CscPattern, rows: &[bool], target: &CscPattern) -> Self {
        let by_row = row_lists(jp, rows);
        let mut pairs = Vec::new();
        for (i, list) in by_row.iter().enumerate() {
            for (a, &(ca, ka)) in list.iter().enumerate() {
                for &(cb, kb) in &list[a..] {
                    let pos = target
                        .find(ca.min(cb), ca.max(cb))
                        .expect("target pattern contains J'J");
                    pairs.push((ka as u32, kb as u32, pos as u32, i as u32));
                }
            }
        }
        Self { pairs }
    }

    /// out[pos] += w[row] J[a] J[b] for every pair of the rows whose tag passes `select`
    /// (out is not cleared).
    pub fn add(
        &self,
        jv: &[f64],
        w: &[f64],
        tags: &[i8],
        select: impl Fn(i8) -> bool,
        out: &mut [f64],
    ) {
        for &(a, b, p, r) in &self.pairs {
            let r = r as usize;
            if select(tags[r]) {
                out[p as usize] += w[r] * jv[a as usize] * jv[b as usize];
            }
        }
    }
}

/// Per selected row, its (column, Jacobian value index) entries.
fn row_lists(jp: &CscPattern, rows: &[bool]) -> Vec<Vec<(usize, usize)>> {
    let mut by_row: Vec<Vec<(usize, usize)>> = vec![Vec::new(); jp.nrows];
    for j in 0..jp.ncols {
        for k in jp.colptr[j]..jp.colptr[j + 1] {
            let i = jp.rowval[k];
            if rows[i] {
                by_row[i].push((j, k));
            }
        }
    }
    by_row
}

/// Why a numeric factorization failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FactorError {
    /// A pivot was not positive (Cholesky) or zero (LDL'): the matrix is not positive
    /// definite, resp. not quasi-definite in the expected signs.
    Pivot,
}

/// Sparse symmetric factorization with a fixed pattern (upper triangle, CSC).
pub(crate) struct SymFactor {
    n: usize,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    l: Vec<f64>,
    mem: MemBuffer,
    /// Which factorization `l` holds.
    kind: Option<Kind>,
    rhs: Vec<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Llt,
    Ldlt,
}

impl SymFactor {
    /// Symbolic analysis of the upper-triangle pattern `p` (every diagonal entry present).
    pub fn new(p: &CscPattern) -> Self {
        let n = p.ncols;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &p.colptr, None, &p.rowval);
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Upper,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .expect("symbolic Cholesky of a valid pattern");
        let par = Par::Seq;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Spec::<LltParams, f64>::default()),
            symbolic.factorize_numeric_ldlt_scratch::<f64>(par, Spec::<LdltParams, f64>::default()),
            symbolic.solve_in_place_scratch::<f64>(1, par),
        ]);
        let l = vec![0.0; symbolic.len_val()];
        Self {
            n,
            colptr: p.colptr.clone(),
            rowval: p.rowval.clone(),
            symbolic,
            l,
            mem: MemBuffer::new(req),
            kind: None,
            rhs: vec![0.0; n],
        }
    }

    /// Cholesky `A = L L'`; `Err(Pivot)` if `A` (values on the pattern) is not numerically
    /// positive definite.
    pub fn llt(&mut self, values: &[f64]) -> Result<(), FactorError> {
        self.kind = None;
        let sym =
            SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.colptr, None, &self.rowval);
        let a = SparseColMatRef::new(sym, values);
        let r = self.symbolic.factorize_numeric_llt(
            &mut self.l,
            a,
            Side::Upper,
            LltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut self.mem),
            Spec::<LltParams, f64>::default(),
        );
        match r {
            Ok(_) => {
                self.kind = Some(Kind::Llt);
                Ok(())
            }
            Err(_) => Err(FactorError::Pivot),
        }
    }

    /// `A = L D L'` of a quasi-definite matrix with the pivot signs `signs` (+1 / -1 per
    /// row): pivots of the wrong sign or below `eps` are replaced by `delta` with the expected
    /// sign (and counted as a failure only if the result is not finite).
    pub fn ldlt(
        &mut self,
        values: &[f64],
        signs: &[i8],
        eps: f64,
        delta: f64,
    ) -> Result<(), FactorError> {
        self.kind = None;
        let reg = LdltRegularization {
            dynamic_regularization_signs: Some(signs),
            dynamic_regularization_delta: delta,
            dynamic_regularization_epsilon: eps,
        };
        let a = {
            let sym = SymbolicSparseColMatRef::new_checked(
                self.n,
                self.n,
                &self.colptr,
                None,
                &self.rowval,
            );
            SparseColMatRef::new(sym, values)
        };
        let r = self.symbolic.factorize_numeric_ldlt(
            &mut self.l,
            a,
            Side::Upper,
            reg,
            Par::Seq,
            MemStack::new(&mut self.mem),
            Spec::<LdltParams, f64>::default(),
        );
        if r.is_err() || !self.l.iter().all(|v| v.is_finite()) {
            return Err(FactorError::Pivot);
        }
        self.kind = Some(Kind::Ldlt);
        Ok(())
    }

    /// Solves `A x = b` in place with the last successful factorization.
    pub fn solve(&mut self, b: &mut [f64]) {
        debug_assert_eq!(b.len(), self.n);
        let kind = self.kind.expect("a successful factorization");
        self.rhs.copy_from_slice(b);
        let rhs = MatMut::from_column_major_slice_mut(&mut self.rhs[..], self.n, 1);
        let stack = MemStack::new(&mut self.mem);
        match kind {
            Kind::Llt => LltRef::new(&self.symbolic, &self.l).solve_in_place_with_conj(
                Conj::No,
                rhs,
                Par::Seq,
                stack,
            ),
            Kind::Ldlt => LdltRef::new(&self.symbolic, &self.l).solve_in_place_with_conj(
                Conj::No,
                rhs,
                Par::Seq,
                stack,
            ),
        }
        b.copy_from_slice(&self.rhs);
    }

    /// `A x` for `values` on the factor's pattern (upper-triangle storage), for residual
    /// checks and iterative refinement.
    pub fn apply(&self, values: &[f64], x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for j in 0..self.n {
            for k in self.colptr[j]..self.colptr[j + 1] {
                let r = self.rowval[k];
                out[r] += values[k] * x[j];
                if r != j {
                    out[j] += values[k] * x[r];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Upper-triangle pattern and values of a dense symmetric matrix.
    fn upper(a: &[Vec<f64>]) -> (CscPattern, Vec<f64>) {
        let n = a.len();
        let mut e = Vec::new();
        for c in 0..n {
            for r in 0..=c {
                if a[r][c] != 0.0 || r == c {
                    e.push((r, c));
                }
            }
        }
        let p = CscPattern::from_entries(n, n, &e);
        let mut v = vec![0.0; p.nnz()];
        for c in 0..n {
            for k in p.colptr[c]..p.colptr[c + 1] {
                v[k] = a[p.rowval[k]][c];
            }
        }
        (p, v)
    }

    #[test]
    fn llt_detects_definiteness_and_solves() {
        // Tridiagonal 2, -1: positive definite; its solve is checked by the residual.
        let n: usize = 6;
        let a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        if i == j {
                            2.0
                        } else if i.abs_diff(j) == 1 {
                            -1.0
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect();
        let (p, v) = upper(&a);
        let mut f = SymFactor::new(&p);
        assert!(f.llt(&v).is_ok());
        let b: Vec<f64> = (0..n).map(|i| i as f64 + 1.0).collect();
        let mut x = b.clone();
        f.solve(&mut x);
        let mut ax = vec![0.0; n];
        f.apply(&v, &x, &mut ax);
        for (u, w) in ax.iter().zip(&b) {
            assert!((u - w).abs() < 1e-12);
        }
        // Diagonal 1 with off-diagonal -1 is indefinite (eigenvalues 1 - 2 cos(k pi / 7) < 0).
        let w: Vec<f64> = v.iter().map(|x| if *x == 2.0 { 1.0 } else { *x }).collect();
        assert_eq!(f.llt(&w), Err(FactorError::Pivot));
    }

    #[test]
    fn ldlt_solves_a_quasidefinite_kkt() {
        // [H J'; J -eps]: H = diag(1, 2), J = [1, 1], eps = 0.
        let a = vec![
            vec![1.0, 0.0, 1.0],
            vec![0.0, 2.0, 1.0],
            vec![1.0, 1.0, 0.0],
        ];
        let (p, v) = upper(&a);
        let mut f = SymFactor::new(&p);
        f.ldlt(&v, &[1, 1, -1], 1e-14, 1e-10).unwrap();
        // min x1^2/2 + x2^2 s.t. x1 + x2 = 3: x = (2, 1), multiplier -2.
        let mut b = vec![0.0, 0.0, 3.0];
        f.solve(&mut b);
        assert!((b[0] - 2.0).abs() < 1e-12 && (b[1] - 1.0).abs() < 1e-12);
        assert!((b[2] + 2.0).abs() < 1e-12);
    }

    #[test]
    fn gram_scatter_matches_dense_product() {
        // J = [[1, 2, 0], [0, 3, 4]] (2 x 3); rows {0, 1}: J'J upper triangle.
        let jp = CscPattern::from_entries(2, 3, &[(0, 0), (0, 1), (1, 1), (1, 2)]);
        let jv = [1.0, 2.0, 3.0, 4.0];
        let rows = [true, true];
        let mut e = GramScatter::entries(&jp, &rows);
        e.extend((0..3).map(|j| (j, j)));
        let target = CscPattern::from_entries(3, 3, &e);
        let g = GramScatter::new(&jp, &rows, &target);
        let mut out = vec![0.0; target.nnz()];
        g.add(&jv, &[1.0, 1.0], &[1, 1], |t| t != 0, &mut out);
        let want = [[1.0, 2.0, 0.0], [2.0, 13.0, 12.0], [0.0, 12.0, 16.0]];
        for c in 0..3 {
            for k in target.colptr[c]..target.colptr[c + 1] {
                assert_eq!(out[k], want[target.rowval[k]][c]);
            }
        }
    }
}
