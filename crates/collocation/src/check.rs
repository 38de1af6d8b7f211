//! Derivative checker: every gradient, Jacobian and Lagrangian-Hessian entry of an [`Nlp`] against
//! central finite differences, with the worst entries reported by name.
//!
//! Works for any [`Nlp`] (names come from [`Nlp::variable_name`] and [`Nlp::constraint_name`]).
//! The Hessian is checked against central differences of the analytic Lagrangian gradient
//! `sigma grad f + J^T lambda`, column by column, over the *whole* matrix, so entries missing from
//! a sparsity pattern show up as errors too. When the NLP offers Hessian blocks, their sum is
//! compared with [`Nlp::hessian_values`].
//!
//! Error measure per entry: `|analytic - fd| / max(|analytic|, |fd|, floor)` (relative for entries
//! larger than `floor`, absolute below it).

use hilltop_sqp::{CscPattern, EvalError, Nlp};
use serde::{Deserialize, Serialize};

/// Checker settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CheckSettings {
    /// Relative step: `h_j = step * max(1, |x_j|)`.
    pub step: f64,
    /// Denominator floor of the error measure.
    pub floor: f64,
    /// How many worst entries to keep per kind.
    pub worst: usize,
    /// Pass threshold on the error measure for gradient and Jacobian entries.
    pub tolerance: f64,
    /// Pass threshold for Hessian entries (finite differences of first derivatives are
    /// noisier: roundoff `eps |grad L| / h`).
    pub hessian_tolerance: f64,
}

impl Default for CheckSettings {
    fn default() -> Self {
        CheckSettings {
            step: 1e-6,
            floor: 1.0,
            worst: 5,
            tolerance: 1e-6,
            hessian_tolerance: 1e-5,
        }
    }
}

impl CheckSettings {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.step > 0.0 && self.step < 1.0) {
            return Err(format!("step = {}; expected 0 < step < 1", self.step));
        }
        if !(self.floor > 0.0 && self.floor.is_finite()) {
            return Err(format!("floor = {}; expected > 0", self.floor));
        }
        if !(self.tolerance > 0.0 && self.hessian_tolerance > 0.0) {
            return Err("tolerances must be > 0".into());
        }
        Ok(())
    }
}

/// Which derivative an entry belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum DerivativeKind {
    /// Objective gradient (`row` is 0).
    Gradient,
    /// Constraint Jacobian.
    Jacobian,
    /// Lagrangian Hessian.
    Hessian,
    /// Sum of the Hessian blocks against the Hessian values.
    HessianBlocks,
}

/// One compared entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EntryError {
    /// Which derivative.
    pub kind: DerivativeKind,
    /// Row (constraint for the Jacobian, variable for the Hessian).
    pub row: usize,
    /// Column (variable).
    pub col: usize,
    /// Name of the row.
    pub row_name: String,
    /// Name of the column.
    pub col_name: String,
    /// Analytic value (0 if the entry is not in the pattern).
    pub analytic: f64,
    /// Finite-difference value (or the reference value for block sums).
    pub reference: f64,
    /// The error measure (see the module docs).
    pub error: f64,
    /// Whether the entry is in the sparsity pattern.
    pub in_pattern: bool,
}

/// Result of a derivative check.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DerivativeReport {
    /// Largest gradient error.
    pub gradient_max: f64,
    /// Largest Jacobian error.
    pub jacobian_max: f64,
    /// Largest Hessian error.
    pub hessian_max: f64,
    /// Largest difference between the block sum and the Hessian values (0 without blocks).
    pub blocks_max: f64,
    /// The worst entries of each kind, worst first.
    pub worst: Vec<EntryError>,
    /// Entries compared.
    pub entries_checked: usize,
    /// Every error within the settings' tolerances (block sums within 1e-12).
    pub passed: bool,
}

impl DerivativeReport {
    /// The largest error of any kind.
    pub fn max_error(&self) -> f64 {
        self.gradient_max
            .max(self.jacobian_max)
            .max(self.hessian_max)
            .max(self.blocks_max)
    }
}

impl std::fmt::Display for DerivativeReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "derivative check ({}): {} entries; max error gradient {:.2e}, Jacobian {:.2e}, \
             Hessian {:.2e}, block sum {:.2e}",
            if self.passed { "passed" } else { "FAILED" },
            self.entries_checked,
            self.gradient_max,
            self.jacobian_max,
            self.hessian_max,
            self.blocks_max
        )?;
        for e in &self.worst {
            writeln!(
                f,
                "  {:?} [{}] x [{}]: analytic {:.6e}, reference {:.6e}, error {:.2e}{}",
                e.kind,
                e.row_name,
                e.col_name,
                e.analytic,
                e.reference,
                e.error,
                if e.in_pattern {
                    ""
                } else {
                    " (NOT IN PATTERN)"
                }
            )?;
        }
        Ok(())
    }
}

struct Worst {
    keep: usize,
    list: Vec<(f64, DerivativeKind, usize, usize, f64, f64, bool)>,
    max: f64,
}

impl Worst {
    fn new(keep: usize) -> Self {
        Worst {
            keep,
            list: Vec::new(),
            max: 0.0,
        }
    }
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        err: f64,
        kind: DerivativeKind,
        row: usize,
        col: usize,
        a: f64,
        r: f64,
        in_pattern: bool,
    ) {
        let err = if err.is_nan() { f64::INFINITY } else { err };
        self.max = self.max.max(err);
        if self.keep == 0 || err == 0.0 {
            return;
        }
        if self.list.len() < self.keep || err > self.list[self.list.len() - 1].0 {
            self.list.push((err, kind, row, col, a, r, in_pattern));
            self.list.sort_by(|x, y| y.0.total_cmp(&x.0));
            self.list.truncate(self.keep);
        }
    }
}

fn dense_column(p: &CscPattern, vals: &[f64], col: usize, out: &mut [f64], mask: &mut [bool]) {
    out.iter_mut().for_each(|v| *v = 0.0);
    mask.iter_mut().for_each(|v| *v = false);
    for k in p.colptr[col]..p.colptr[col + 1] {
        out[p.rowval[k]] = vals[k];
        mask[p.rowval[k]] = true;
    }
}

fn lagrangian_gradient<N: Nlp + ?Sized>(
    nlp: &mut N,
    jp: &CscPattern,
    x: &[f64],
    sigma: f64,
    lambda: &[f64],
    jv: &mut [f64],
    out: &mut [f64],
) -> Result<(), EvalError> {
    nlp.gradient(x, out)?;
    out.iter_mut().for_each(|g| *g *= sigma);
    nlp.jacobian_values(x, jv)?;
    for (j, o) in out.iter_mut().enumerate().take(jp.ncols) {
        for k in jp.colptr[j]..jp.colptr[j + 1] {
            *o += jv[k] * lambda[jp.rowval[k]];
        }
    }
    Ok(())
}

/// Checks all first and second derivatives of `nlp` at `x` (Lagrangian weights `sigma`,
/// `lambda`). Costs `2n` evaluations of constraints, objective, gradient and Jacobian.
pub fn check_derivatives<N: Nlp + ?Sized>(
    nlp: &mut N,
    x: &[f64],
    sigma: f64,
    lambda: &[f64],
    settings: &CheckSettings,
) -> Result<DerivativeReport, EvalError> {
    settings.validate().map_err(EvalError)?;
    let (n, m) = (nlp.num_variables(), nlp.num_constraints());
    if x.len() != n || lambda.len() != m {
        return Err(EvalError(format!(
            "check_derivatives: x has {} entries (expected {n}), lambda {} (expected {m})",
            x.len(),
            lambda.len()
        )));
    }
    let jp = nlp.jacobian_pattern();
    let hp = nlp.hessian_pattern();
    let mut grad = vec![0.0; n];
    nlp.gradient(x, &mut grad)?;
    let mut jv = vec![0.0; jp.nnz()];
    nlp.jacobian_values(x, &mut jv)?;
    let mut hv = vec![0.0; hp.nnz()];
    nlp.hessian_values(x, sigma, lambda, &mut hv)?;
    // Full symmetric Hessian columns from the upper triangle: H[i][j] for i in col j.
    let mut hcols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for j in 0..n {
        for (&i, &v) in hp.rowval[hp.colptr[j]..hp.colptr[j + 1]]
            .iter()
            .zip(&hv[hp.colptr[j]..hp.colptr[j + 1]])
        {
            hcols[j].push((i, v));
            if i != j {
                hcols[i].push((j, v));
            }
        }
    }

    let mut wg = Worst::new(settings.worst);
    let mut wj = Worst::new(settings.worst);
    let mut wh = Worst::new(settings.worst);
    let mut wb = Worst::new(settings.worst);
    let err = |a: f64, r: f64| (a - r).abs() / a.abs().max(r.abs()).max(settings.floor);
    let mut checked = 0usize;

    let (mut cp, mut cm) = (vec![0.0; m], vec![0.0; m]);
    let (mut lp, mut lm) = (vec![0.0; n], vec![0.0; n]);
    let mut jtmp = vec![0.0; jp.nnz()];
    let mut col = vec![0.0; m];
    let mut mask = vec![false; m];
    let mut hcol = vec![0.0; n];
    let mut hmask = vec![false; n];
    let mut xp = x.to_vec();
    for j in 0..n {
        let h = settings.step * x[j].abs().max(1.0);
        xp[j] = x[j] + h;
        let fp = nlp.objective(&xp)?;
        nlp.constraints(&xp, &mut cp)?;
        lagrangian_gradient(nlp, &jp, &xp, sigma, lambda, &mut jtmp, &mut lp)?;
        xp[j] = x[j] - h;
        let fm = nlp.objective(&xp)?;
        nlp.constraints(&xp, &mut cm)?;
        lagrangian_gradient(nlp, &jp, &xp, sigma, lambda, &mut jtmp, &mut lm)?;
        xp[j] = x[j];

        let gfd = (fp - fm) / (2.0 * h);
        wg.push(
            err(grad[j], gfd),
            DerivativeKind::Gradient,
            0,
            j,
            grad[j],
            gfd,
            true,
        );
        dense_column(&jp, &jv, j, &mut col, &mut mask);
        for i in 0..m {
            let fd = (cp[i] - cm[i]) / (2.0 * h);
            wj.push(
                err(col[i], fd),
                DerivativeKind::Jacobian,
                i,
                j,
                col[i],
                fd,
                mask[i],
            );
        }
        hcol.iter_mut().for_each(|v| *v = 0.0);
        hmask.iter_mut().for_each(|v| *v = false);
        for &(i, v) in &hcols[j] {
            hcol[i] = v;
            hmask[i] = true;
        }
        for i in 0..n {
            let fd = (lp[i] - lm[i]) / (2.0 * h);
            wh.push(
                err(hcol[i], fd),
                DerivativeKind::Hessian,
                i,
                j,
                hcol[i],
                fd,
                hmask[i],
            );
        }
        checked += 1 + m + n;
    }

    if let Some(blocks) = nlp.hessian_blocks() {
        let total: usize = blocks.iter().map(|b| b.vars.len().pow(2)).sum();
        let mut bv = vec![0.0; total];
        nlp.hessian_block_values(x, sigma, lambda, &mut bv)?;
        let mut sum = vec![0.0; hp.nnz()];
        let mut off = 0;
        let mut missing = None;
        for b in &blocks {
            let k = b.vars.len();
            for (cj, &q) in b.vars.iter().enumerate() {
                for (ci, &p) in b.vars.iter().enumerate() {
                    if p <= q {
                        match hp.find(p, q) {
                            Some(pos) => sum[pos] += bv[off + cj * k + ci],
                            None => missing = Some((p, q)),
                        }
                    }
                }
            }
            off += k * k;
        }
        if let Some((p, q)) = missing {
            wb.push(
                f64::INFINITY,
                DerivativeKind::HessianBlocks,
                p,
                q,
                0.0,
                0.0,
                false,
            );
        }
        for j in 0..n {
            for k in hp.colptr[j]..hp.colptr[j + 1] {
                let i = hp.rowval[k];
                wb.push(
                    err(sum[k], hv[k]),
                    DerivativeKind::HessianBlocks,
                    i,
                    j,
                    sum[k],
                    hv[k],
                    true,
                );
                checked += 1;
            }
        }
    }

    let mut worst = Vec::new();
    for w in [&wg, &wj, &wh, &wb] {
        for &(e, kind, row, col, a, r, in_pattern) in &w.list {
            let row_name = match kind {
                DerivativeKind::Gradient => "objective".to_string(),
                DerivativeKind::Jacobian => nlp.constraint_name(row),
                _ => nlp.variable_name(row),
            };
            worst.push(EntryError {
                kind,
                row,
                col,
                row_name,
                col_name: nlp.variable_name(col),
                analytic: a,
                reference: r,
                error: e,
                in_pattern,
            });
        }
    }
    let passed = wg.max.max(wj.max) <= settings.tolerance
        && wh.max <= settings.hessian_tolerance
        && wb.max <= 1e-12;
    Ok(DerivativeReport {
        passed,
        gradient_max: wg.max,
        jacobian_max: wj.max,
        hessian_max: wh.max,
        blocks_max: wb.max,
        worst,
        entries_checked: checked,
    })
}

/// A reproducible pseudo-random point for derivative checks: each variable uniform within its
/// bounds (infinite sides replaced by `[-1, 1]` around the finite one), multipliers uniform in
/// `[-1, 1]`.
pub fn random_point<N: Nlp + ?Sized>(nlp: &N, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let (n, m) = (nlp.num_variables(), nlp.num_constraints());
    let (mut lo, mut hi) = (vec![0.0; n], vec![0.0; n]);
    nlp.variable_bounds(&mut lo, &mut hi);
    let mut rng = SplitMix(seed);
    let x = (0..n)
        .map(|i| {
            let u = rng.uniform();
            let (a, b) = match (lo[i].is_finite(), hi[i].is_finite()) {
                (true, true) => (lo[i], hi[i]),
                (true, false) => (lo[i], lo[i] + 2.0),
                (false, true) => (hi[i] - 2.0, hi[i]),
                (false, false) => (-1.0, 1.0),
            };
            a + u * (b - a)
        })
        .collect();
    let lambda = (0..m).map(|_| 2.0 * rng.uniform() - 1.0).collect();
    (x, lambda)
}

/// SplitMix64 (small, deterministic, dependency-free).
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}
