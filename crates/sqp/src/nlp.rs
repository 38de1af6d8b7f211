//! The sparse nonlinear program the SQP solver works on.
//!
//! ```text
//!   min f(x)   s.t.   c_L <= c(x) <= c_U,   x_L <= x <= x_U
//! ```
//! Rows with `c_L[i] == c_U[i]` are equalities. Infinite bounds are `f64::INFINITY` /
//! `f64::NEG_INFINITY`.
//!
//! Sparsity patterns are asked for once, when the solver is built; value callbacks then fill
//! preallocated slices in the order of those patterns, so a well-written NLP never allocates
//! while the solver iterates.

/// A compressed-sparse-column pattern (no values): `colptr.len() == ncols + 1`, row indices of
/// column `j` in `rowval[colptr[j]..colptr[j + 1]]`, strictly increasing within a column.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct CscPattern {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Column pointers, length `ncols + 1`.
    pub colptr: Vec<usize>,
    /// Row index of every stored entry, length `colptr[ncols]`.
    pub rowval: Vec<usize>,
}

impl CscPattern {
    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.rowval.len()
    }

    /// Checks the structural invariants; returns a description of the first violation.
    pub fn check(&self) -> Result<(), String> {
        if self.colptr.len() != self.ncols + 1 {
            return Err(format!(
                "colptr has length {}, expected ncols + 1 = {}",
                self.colptr.len(),
                self.ncols + 1
            ));
        }
        if self.colptr[0] != 0 || self.colptr[self.ncols] != self.rowval.len() {
            return Err("colptr must start at 0 and end at rowval.len()".into());
        }
        for j in 0..self.ncols {
            let (a, b) = (self.colptr[j], self.colptr[j + 1]);
            if a > b {
                return Err(format!("colptr decreases at column {j}"));
            }
            for k in a..b {
                if self.rowval[k] >= self.nrows {
                    return Err(format!(
                        "row index {} out of range in column {j}",
                        self.rowval[k]
                    ));
                }
                if k > a && self.rowval[k] <= self.rowval[k - 1] {
                    return Err(format!("row indices not strictly increasing in column {j}"));
                }
            }
        }
        Ok(())
    }

    /// Builds a pattern from (row, col) pairs in any order; duplicates are merged.
    pub fn from_entries(nrows: usize, ncols: usize, entries: &[(usize, usize)]) -> Self {
        let mut sorted: Vec<(usize, usize)> = entries.iter().map(|&(r, c)| (c, r)).collect();
        sorted.sort_unstable();
        sorted.dedup();
        let mut colptr = vec![0usize; ncols + 1];
        let mut rowval = Vec::with_capacity(sorted.len());
        for &(c, r) in &sorted {
            colptr[c + 1] += 1;
            rowval.push(r);
        }
        for j in 0..ncols {
            colptr[j + 1] += colptr[j];
        }
        Self {
            nrows,
            ncols,
            colptr,
            rowval,
        }
    }

    /// Position of entry (row, col) in `rowval`, if stored (binary search in the column).
    pub fn find(&self, row: usize, col: usize) -> Option<usize> {
        let (a, b) = (self.colptr[col], self.colptr[col + 1]);
        self.rowval[a..b].binary_search(&row).ok().map(|k| a + k)
    }
}

/// Why an evaluation could not produce a value (e.g. a model left its domain).
/// The solver treats it like a NaN: it backtracks, and reports
/// [`crate::SqpStatus`]`::NumericalError` if it cannot recover.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("evaluation failed: {0}")]
pub struct EvalError(pub String);

/// One small dense block of the Lagrangian Hessian: the Hessian is the sum over blocks of
/// `H_b` scattered to the rows/columns `vars`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HessianBlock {
    /// Variable indices this block couples (distinct; any order).
    pub vars: Vec<usize>,
}

/// A sparse NLP. Implementors: dimensions and patterns are fixed for the life of the object.
///
/// All value callbacks receive the full primal vector `x` (length [`Nlp::num_variables`]) and
/// fill a caller-owned slice whose length is fixed by the corresponding pattern.
pub trait Nlp {
    /// Number of variables `n`.
    fn num_variables(&self) -> usize;
    /// Number of general constraints `m` (rows of `c`).
    fn num_constraints(&self) -> usize;

    /// Fills the variable bounds (length `n` each).
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]);
    /// Fills the constraint bounds (length `m` each); equal entries make an equality row.
    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]);

    /// Objective value f(x).
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError>;
    /// Dense objective gradient (length `n`).
    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError>;
    /// Constraint values c(x) (length `m`).
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> Result<(), EvalError>;

    /// Pattern of the constraint Jacobian dc/dx, `m x n`, CSC.
    fn jacobian_pattern(&self) -> CscPattern;
    /// Jacobian values in the order of [`Nlp::jacobian_pattern`]'s `rowval`.
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError>;

    /// Pattern of the **upper triangle** (row <= col) of the Lagrangian Hessian, `n x n`, CSC.
    /// Must contain every entry that [`Nlp::hessian_values`], the blocks of
    /// [`Nlp::hessian_blocks`] and [`Nlp::gauss_newton_values`] can produce.
    fn hessian_pattern(&self) -> CscPattern;
    /// Upper-triangle values of `sigma * Hess f(x) + sum_i lambda_i * Hess c_i(x)`, in the order
    /// of [`Nlp::hessian_pattern`].
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError>;

    /// Optional block structure of the Lagrangian Hessian, for block-wise convexification.
    /// When `Some`, the Lagrangian Hessian equals exactly the sum of the blocks and
    /// [`Nlp::hessian_block_values`] must be implemented. Called once.
    fn hessian_blocks(&self) -> Option<Vec<HessianBlock>> {
        None
    }
    /// Fills the dense blocks, concatenated in the order of [`Nlp::hessian_blocks`], each stored
    /// full (both triangles) and column-major, `k * k` values for a block with `k` variables.
    fn hessian_block_values(
        &mut self,
        _x: &[f64],
        _sigma: f64,
        _lambda: &[f64],
        _values: &mut [f64],
    ) -> Result<(), EvalError> {
        Err(EvalError("hessian_block_values not implemented".into()))
    }

    /// Whether [`Nlp::gauss_newton_values`] is available (least-squares objectives).
    fn has_gauss_newton(&self) -> bool {
        false
    }
    /// A positive semidefinite Gauss-Newton approximation of `sigma * Hess f(x)` (constraint
    /// curvature left out), upper triangle, in the order of [`Nlp::hessian_pattern`].
    fn gauss_newton_values(
        &mut self,
        _x: &[f64],
        _sigma: f64,
        _values: &mut [f64],
    ) -> Result<(), EvalError> {
        Err(EvalError("gauss_newton_values not implemented".into()))
    }

    /// Optional names for diagnostics (e.g. "pendulum: defect q, node 12").
    fn variable_name(&self, index: usize) -> String {
        format!("x[{index}]")
    }
    /// Optional names for diagnostics.
    fn constraint_name(&self, index: usize) -> String {
        format!("c[{index}]")
    }
}
