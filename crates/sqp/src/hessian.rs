//! The QP Hessian `P`: the Hessian strategies of [`crate::HessianStrategy`] and the convexity
//! test that makes `P` positive definite with as little change to the exact curvature as
//! possible ([`HessianModel`]). Also the dense pieces: block-wise eigenvalue clipping and a
//! dense damped BFGS. All routines work in preallocated buffers (no allocation per call).

use crate::nlp::{CscPattern, HessianBlock, Nlp};
use crate::settings::{HessianStrategy, SqpSettings};
use crate::solution::SqpError;
use crate::sparse::{GramScatter, SymFactor, all_finite};
use crate::step::Activity;

/// Cyclic Jacobi eigen-decomposition of the symmetric `k x k` column-major matrix `a`
/// (overwritten: its diagonal ends up holding the eigenvalues); `v` receives the eigenvectors
/// as columns. Kept by hand over faer's `self_adjoint_evd` (benches/block_eigen.rs, medians
/// with faer's workspace preallocated, 2-core machine under load): Jacobi 1.4 / 11 / 53 / 176 us
/// versus faer 3.0 / 12 / 42 / 104 us at k = 4 / 8 / 16 / 24. The examples' blocks are small
/// (gait2d_track: 1475 of 1725 blocks have k <= 5, 50 have k = 18 or 27; arm26 and pendulum
/// k <= 6), where Jacobi is 1.1-2.2x faster; faer would save ~1 % on gait2d's 50 large ones.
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

/// The face's `rho` may grow this much beyond `augmentation_max`: on the face the augmentation
/// vanishes (no bias), and near-dependent active rows need a large weight.
const FACE_RHO_FACTOR: f64 = 1e6;

/// Resolved Hessian strategy (no `Auto`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Strategy {
    Augmented,
    Regularized,
    Blocks,
    GaussNewton,
    Bfgs,
}

impl Strategy {
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Augmented => "exact_augmented",
            Strategy::Regularized => "exact_regularized",
            Strategy::Blocks => "block_convexified",
            Strategy::GaussNewton => "gauss_newton",
            Strategy::Bfgs => "damped_bfgs",
        }
    }

    pub fn resolve(s: HessianStrategy) -> Self {
        match s {
            HessianStrategy::ExactRegularized => Strategy::Regularized,
            HessianStrategy::BlockConvexified => Strategy::Blocks,
            HessianStrategy::GaussNewton => Strategy::GaussNewton,
            HessianStrategy::DampedBfgs => Strategy::Bfgs,
            _ => Strategy::Augmented,
        }
    }

    /// Whether `P` needs the Cholesky test (the other strategies are PSD by construction).
    fn tested(self) -> bool {
        matches!(self, Strategy::Augmented | Strategy::Regularized)
    }
}

/// Block convexification data.
struct Blocks {
    /// (size, offset into the concatenated values).
    dims: Vec<(usize, usize)>,
    /// (index into block values, index into P values) for upper-triangle entries.
    map: Vec<(usize, usize)>,
    vals: Vec<f64>,
    /// Clipped copy of `vals` (augmented strategy: the fallback Hessian).
    clip: Vec<f64>,
    v: Vec<f64>,
    w: Vec<f64>,
}

impl Blocks {
    /// The NLP's block values at `x` (finite, or an error).
    fn evaluate<N: Nlp>(
        &mut self,
        nlp: &mut N,
        x: &[f64],
        sigma: f64,
        lam: &[f64],
        eval_time: &mut std::time::Duration,
    ) -> Result<(), String> {
        let vals = &mut self.vals;
        crate::qp::timed(eval_time, || nlp.hessian_block_values(x, sigma, lam, vals))
            .map_err(|e| e.to_string())?;
        if !all_finite(&self.vals) {
            return Err("Hessian block values contain NaN/Inf".into());
        }
        Ok(())
    }

    /// Clips the eigenvalues of every block in `vals` at `floor` (in place).
    fn clip(dims: &[(usize, usize)], vals: &mut [f64], floor: f64, v: &mut [f64], w: &mut [f64]) {
        for &(k, off) in dims {
            convexify_block(k, &mut vals[off..off + k * k], floor, v, w);
        }
    }

    /// `out` = the sum of the blocks in `vals`, on the P pattern.
    fn scatter(map: &[(usize, usize)], vals: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for &(bi, pi) in map {
            out[pi] += vals[bi];
        }
    }
}

/// How `P` was made positive definite in the last [`HessianModel::convexify`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Curvature {
    /// Augmentation weight `rho` (absolute, scaled problem): `P = H + rho J_A'J_A + delta I`.
    pub rho: f64,
    /// Shift `delta` (0: the exact curvature on the null space of `J_E` is kept).
    pub delta: f64,
    /// Cholesky factorizations it took.
    pub factorizations: usize,
    /// The exact Hessian could not be made convex and its block-clipped version was used.
    pub clipped: bool,
    /// Shift on the predicted bound-active variables (0: none).
    pub sigma: f64,
}

/// The QP Hessian: evaluation (exact, blocks, Gauss-Newton, BFGS) and convexification.
pub(crate) struct HessianModel {
    pub strategy: Strategy,
    /// Upper-triangle pattern of `P` (n x n): diagonal, Hessian, blocks and `J'J`.
    pub pp: CscPattern,
    /// Position in `pp` of every entry of the NLP's Hessian pattern.
    p_from_h: Vec<usize>,
    /// Position in `pp` of every diagonal entry.
    pub p_diag: Vec<usize>,
    blocks: Option<Blocks>,
    pub bfgs: Option<DampedBfgs>,
    /// `J_A'J_A` scatter over every row (augmented strategy only); the rows used are those
    /// of the active set.
    gram: Option<GramScatter>,
    chol: Option<SymFactor>,
    h: Vec<f64>,
    /// `H` on `pp` (before convexification).
    pub pbase: Vec<f64>,
    /// The block-clipped `H` on `pp` (augmented strategy with blocks).
    pclip: Vec<f64>,
    /// The last convexification fell back to the clipped blocks.
    clipped_last: bool,
    /// `J_E'W J_E + I_F` on `pp`: the equality rows `E` (normalized, `W = diag(1/||J_i||^2)`)
    /// and fixed variables `F` (the augmentation of the Clarabel QP, exact whatever the active
    /// set).
    jtj: Vec<f64>,
    /// Row weights `1 / ||J_i||^2` (0 for empty rows).
    pub rw: Vec<f64>,
    /// Row index of every Jacobian entry.
    jrows: Vec<usize>,
    /// `J_I'J_I + I_B` of the predicted active inequality rows and bounds (added on the face
    /// only: in the Clarabel QP a wrongly predicted constraint would be held active).
    jtj_i: Vec<f64>,
    /// `P` of the active-set solve: `H + rho_f (jtj + jtj_i)`.
    pub pa: Vec<f64>,
    /// `pa` with the rows and columns of bound-active variables replaced by the identity
    /// (the block the active-set KKT matrix holds), for the Cholesky test.
    pa_test: Vec<f64>,
    rho_rel: f64,
    rho_rel_face: f64,
    /// Last bound-active shift.
    sigma_last: f64,
    /// Last uniform shift that went with the bound-active shift (phase 1b; 0: the tiny one).
    face_delta_last: f64,
    /// Augmentation weight of the last successful face convexification.
    pub rho_face: f64,
    delta_last: f64,
    /// Relative eigenvalue floor of block clipping.
    block_floor: f64,
    /// Result of the last convexification.
    pub last: Curvature,
    /// The exact Hessian may be used (set by the solver near a solution; with blocks the
    /// clipped Hessian is used otherwise).
    pub exact_allowed: bool,
}

impl HessianModel {
    /// Patterns and buffers for `strategy` (checked against what the NLP offers).
    pub fn new<N: Nlp>(
        nlp: &N,
        strategy: Strategy,
        jp: &CscPattern,
        settings: &SqpSettings,
    ) -> Result<Self, SqpError> {
        let n = nlp.num_variables();
        if strategy == Strategy::GaussNewton && !nlp.has_gauss_newton() {
            return Err(SqpError::StrategyUnavailable {
                strategy: strategy.name(),
                reason: "the NLP does not offer gauss_newton_values (has_gauss_newton is false)"
                    .into(),
            });
        }
        if strategy == Strategy::Bfgs && n > settings.bfgs_max_variables {
            return Err(SqpError::StrategyUnavailable {
                strategy: strategy.name(),
                reason: format!(
                    "{n} variables exceed bfgs_max_variables = {} (dense BFGS is for small problems)",
                    settings.bfgs_max_variables
                ),
            });
        }
        let hp = if strategy == Strategy::Bfgs {
            CscPattern {
                nrows: n,
                ncols: n,
                colptr: vec![0; n + 1],
                rowval: vec![],
            }
        } else {
            let hp = nlp.hessian_pattern();
            if hp.nrows != n || hp.ncols != n {
                return Err(SqpError::InvalidProblem(format!(
                    "hessian_pattern is {}x{}, expected {n}x{n}",
                    hp.nrows, hp.ncols
                )));
            }
            hp.check()
                .map_err(|e| SqpError::InvalidProblem(format!("hessian_pattern: {e}")))?;
            for j in 0..n {
                for k in hp.colptr[j]..hp.colptr[j + 1] {
                    if hp.rowval[k] > j {
                        return Err(SqpError::InvalidProblem(format!(
                            "hessian_pattern has entry ({}, {j}) below the diagonal: expected the upper triangle (row <= col)",
                            hp.rowval[k]
                        )));
                    }
                }
            }
            hp
        };
        let block_list = match strategy {
            Strategy::Blocks => match nlp.hessian_blocks() {
                Some(b) => Some(b),
                None => {
                    return Err(SqpError::StrategyUnavailable {
                        strategy: strategy.name(),
                        reason: "the NLP does not describe hessian_blocks".into(),
                    });
                }
            },
            // The exact Hessian as the sum of its blocks, with their clipped version as the
            // fallback where the exact one cannot be made convex.
            Strategy::Augmented => nlp.hessian_blocks(),
            _ => None,
        };

        let mut entries: Vec<(usize, usize)> = (0..n).map(|j| (j, j)).collect();
        if strategy == Strategy::Bfgs {
            for c in 0..n {
                for r in 0..c {
                    entries.push((r, c));
                }
            }
        } else {
            for j in 0..n {
                for k in hp.colptr[j]..hp.colptr[j + 1] {
                    entries.push((hp.rowval[k], j));
                }
            }
        }
        if let Some(bl) = &block_list {
            check_blocks(bl, n)?;
            for blk in bl {
                for &r in &blk.vars {
                    for &c in &blk.vars {
                        if r < c {
                            entries.push((r, c));
                        }
                    }
                }
            }
        }
        let augmented = strategy == Strategy::Augmented;
        let all_rows = vec![true; jp.nrows];
        if augmented {
            entries.extend(GramScatter::entries(jp, &all_rows));
        }
        let pp = CscPattern::from_entries(n, n, &entries);
        let mut p_from_h = Vec::with_capacity(hp.nnz());
        for j in 0..n {
            for k in hp.colptr[j]..hp.colptr[j + 1] {
                p_from_h.push(pp.find(hp.rowval[k], j).expect("merged pattern"));
            }
        }
        let p_diag: Vec<usize> = (0..n).map(|j| pp.find(j, j).expect("diagonal")).collect();
        let blocks = block_list.map(|bl| {
            let mut dims = Vec::with_capacity(bl.len());
            let mut map = Vec::new();
            let mut off = 0;
            let mut kmax = 0;
            for blk in &bl {
                let k = blk.vars.len();
                kmax = kmax.max(k);
                dims.push((k, off));
                for (q, &c) in blk.vars.iter().enumerate() {
                    for (p, &r) in blk.vars.iter().enumerate() {
                        if r <= c {
                            map.push((off + p + q * k, pp.find(r, c).expect("merged pattern")));
                        }
                    }
                }
                off += k * k;
            }
            Blocks {
                dims,
                map,
                vals: vec![0.0; off],
                clip: if strategy == Strategy::Augmented {
                    vec![0.0; off]
                } else {
                    Vec::new()
                },
                v: vec![0.0; kmax * kmax],
                w: vec![0.0; kmax * kmax],
            }
        });
        let pclip = if strategy == Strategy::Augmented && blocks.is_some() {
            vec![0.0; pp.nnz()]
        } else {
            Vec::new()
        };
        let gram = augmented.then(|| GramScatter::new(jp, &all_rows, &pp));
        let chol = strategy.tested().then(|| SymFactor::new(&pp));
        Ok(Self {
            strategy,
            p_from_h,
            p_diag,
            blocks,
            bfgs: (strategy == Strategy::Bfgs).then(|| DampedBfgs::new(n)),
            gram,
            chol,
            h: vec![0.0; hp.nnz()],
            pbase: vec![0.0; pp.nnz()],
            pclip,
            clipped_last: false,
            jtj: vec![0.0; pp.nnz()],
            rw: vec![0.0; jp.nrows],
            jrows: jp.rowval.clone(),
            jtj_i: vec![0.0; pp.nnz()],
            pa: vec![0.0; pp.nnz()],
            pa_test: vec![0.0; pp.nnz()],
            pp,
            rho_rel: settings.augmentation_init,
            rho_rel_face: settings.augmentation_init,
            sigma_last: 0.0,
            face_delta_last: 0.0,
            rho_face: 0.0,
            delta_last: 0.0,
            block_floor: settings.eigenvalue_floor,
            last: Curvature::default(),
            exact_allowed: true,
        })
    }

    /// Forgets the convexification history (a new solve).
    pub fn reset(&mut self, settings: &SqpSettings) {
        self.rho_rel = settings.augmentation_init;
        self.rho_rel_face = settings.augmentation_init;
        self.delta_last = 0.0;
        self.sigma_last = 0.0;
        self.face_delta_last = 0.0;
        self.clipped_last = false;
        self.last = Curvature::default();
        if let Some(b) = self.bfgs.as_mut() {
            b.reset();
        }
    }

    /// Evaluates the Hessian part of `P` at `x` with objective factor `sigma` and (scaled)
    /// multipliers `lam`, and `J_A'J_A` from the Jacobian values `jv` for the rows and bounds
    /// active in `act` (equalities, fixed variables and the last QP's active set). Returns
    /// whether the NLP was called.
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate<N: Nlp>(
        &mut self,
        nlp: &mut N,
        x: &[f64],
        sigma: f64,
        lam: &[f64],
        jv: &[f64],
        act: &Activity,
        eval_time: &mut std::time::Duration,
    ) -> Result<bool, String> {
        let pbase = &mut self.pbase;
        let called = match self.strategy {
            Strategy::Augmented if self.blocks.is_some() => {
                let b = self.blocks.as_mut().expect("blocks");
                b.evaluate(nlp, x, sigma, lam, eval_time)?;
                Blocks::scatter(&b.map, &b.vals, pbase);
                b.clip.copy_from_slice(&b.vals);
                Blocks::clip(&b.dims, &mut b.clip, self.block_floor, &mut b.v, &mut b.w);
                Blocks::scatter(&b.map, &b.clip, &mut self.pclip);
                true
            }
            Strategy::Augmented | Strategy::Regularized | Strategy::GaussNewton => {
                let h = &mut self.h;
                let r = if self.strategy == Strategy::GaussNewton {
                    crate::qp::timed(eval_time, || nlp.gauss_newton_values(x, sigma, h))
                } else {
                    crate::qp::timed(eval_time, || nlp.hessian_values(x, sigma, lam, h))
                };
                r.map_err(|e| e.to_string())?;
                pbase.fill(0.0);
                for (k, &pk) in self.p_from_h.iter().enumerate() {
                    pbase[pk] += h[k];
                }
                true
            }
            Strategy::Blocks => {
                let b = self.blocks.as_mut().expect("blocks");
                b.evaluate(nlp, x, sigma, lam, eval_time)?;
                Blocks::clip(&b.dims, &mut b.vals, self.block_floor, &mut b.v, &mut b.w);
                Blocks::scatter(&b.map, &b.vals, pbase);
                true
            }
            Strategy::Bfgs => {
                let b = self.bfgs.as_ref().expect("bfgs");
                let n = self.p_diag.len();
                let mut k = 0;
                for c in 0..n {
                    for r in 0..=c {
                        pbase[k] = b.b[r + c * n];
                        k += 1;
                    }
                }
                false
            }
        };
        if !all_finite(pbase) {
            return Err("Hessian contains NaN/Inf".into());
        }
        if let Some(g) = &self.gram {
            // Rows enter normalized (weight 1 / ||J_i||^2), so that one rho suits rows of any
            // scale.
            self.rw.fill(0.0);
            for (k, &i) in self.jrows.iter().enumerate() {
                self.rw[i] += jv[k] * jv[k];
            }
            for w in self.rw.iter_mut() {
                *w = if *w > 0.0 { 1.0 / *w } else { 0.0 };
            }
            self.jtj.fill(0.0);
            g.add(jv, &self.rw, &act.ca, |t| t == 2, &mut self.jtj);
            for (j, &a) in act.xa.iter().enumerate() {
                if a == 2 {
                    self.jtj[self.p_diag[j]] += 1.0;
                }
            }
            self.set_face(jv, act);
        }
        Ok(called)
    }

    /// Recomputes the face's extra augmentation `J_I'J_I + I_B` for the active set `act`.
    pub fn set_face(&mut self, jv: &[f64], act: &Activity) {
        if let Some(g) = &self.gram {
            self.jtj_i.fill(0.0);
            g.add(
                jv,
                &self.rw,
                &act.ca,
                |t| t == 1 || t == -1,
                &mut self.jtj_i,
            );
            for (j, &a) in act.xa.iter().enumerate() {
                if a == 1 || a == -1 {
                    self.jtj_i[self.p_diag[j]] += 1.0;
                }
            }
        }
    }

    /// The block-clipped Hessian plus the equality augmentation (small `rho`) and a tiny shift.
    fn clipped(
        &mut self,
        s: &SqpSettings,
        min_delta: f64,
        hscale: f64,
        unit: f64,
        cur: &mut Curvature,
        out: &mut [f64],
    ) -> Curvature {
        let rho = (self.rho_rel / 4.0).max(s.augmentation_init) * unit;
        out.copy_from_slice(&self.pclip);
        for (o, v) in out.iter_mut().zip(&self.jtj) {
            *o += rho * v;
        }
        let d = min_delta.max(1e-10 * hscale);
        for &k in &self.p_diag {
            out[k] += d;
        }
        cur.rho = rho;
        cur.delta = d;
        cur.clipped = true;
        self.clipped_last = true;
        self.delta_last = 0.0;
        self.last = *cur;
        *cur
    }

    /// `out = pbase + rho jtj + delta I`.
    fn assemble(&self, rho: f64, delta: f64, out: &mut [f64]) {
        out.copy_from_slice(&self.pbase);
        if rho != 0.0 {
            for (o, v) in out.iter_mut().zip(&self.jtj) {
                *o += rho * v;
            }
        }
        if delta != 0.0 {
            for &k in &self.p_diag {
                out[k] += delta;
            }
        }
    }

    fn test(&mut self, out: &[f64], cur: &mut Curvature) -> bool {
        cur.factorizations += 1;
        self.chol
            .as_mut()
            .expect("tested strategy")
            .llt(out)
            .is_ok()
    }

    /// Fills `out` with a positive definite (tested strategies) or positive semidefinite `P`.
    /// Augmented: `P = H + rho (J_E'J_E + I_F) + delta I` over the equality rows `E` and the
    /// fixed variables `F`; the smallest tried `rho` (relative to
    /// `max|H| / max diag(J_E'J_E + I_F)`, x10 steps
    /// from a quarter of the last one) for which the Cholesky test passes without a shift;
    /// only if `rho` reaches `augmentation_max`, a shift `delta` by IPOPT's rules (first
    /// `max(delta_min, delta_last / 3)` or `regularization_init`, then x100 once and x
    /// `regularization_increase`). `min_delta` forces a shift at least that large (after a
    /// failed QP).
    pub fn convexify(
        &mut self,
        s: &SqpSettings,
        min_delta: f64,
        xa: &[i8],
        out: &mut [f64],
    ) -> Result<Curvature, String> {
        let mut cur = Curvature::default();
        if !self.strategy.tested() {
            self.assemble(0.0, min_delta, out);
            cur.delta = min_delta;
            self.last = cur;
            return Ok(cur);
        }
        let hscale = self.pbase.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let jscale = self.p_diag.iter().fold(0.0f64, |m, &k| m.max(self.jtj[k]));
        let augmented = self.strategy == Strategy::Augmented && self.gram.is_some() && jscale > 0.0;
        let unit = if augmented { hscale / jscale } else { 0.0 };
        // Phase 1: no shift. rho from a quarter of the last successful one up by x10 until the
        // Cholesky test passes; if the last iteration needed a shift (the reduced Hessian was
        // indefinite there and likely still is), only its rho x10 is tried.
        let mut rho_rel = if augmented {
            (self.rho_rel / 4.0).max(s.augmentation_init)
        } else {
            0.0
        };
        // Far from a solution (see `exact_allowed`) the block-clipped Hessian is used when the
        // NLP has blocks: exact curvature there gives long steps along nearly flat directions.
        if !self.exact_allowed && !self.pclip.is_empty() {
            return Ok(self.clipped(s, min_delta, hscale, unit, &mut cur, out));
        }
        // After a shift or a clipped fallback, the reduced Hessian was indefinite: only the
        // largest rho is tried (one factorization), it is the one most likely to pass.
        let short = self.delta_last > 0.0 || self.clipped_last || self.sigma_last > 0.0;
        if min_delta == 0.0 {
            if augmented && short {
                rho_rel = s.augmentation_max;
            }
            loop {
                self.assemble(rho_rel * unit, 0.0, out);
                if self.test(out, &mut cur) {
                    cur.rho = rho_rel * unit;
                    if augmented {
                        self.rho_rel = rho_rel;
                    }
                    self.delta_last = 0.0;
                    self.clipped_last = false;
                    self.last = cur;
                    return Ok(cur);
                }
                if !augmented || rho_rel >= s.augmentation_max || short {
                    break;
                }
                rho_rel = (rho_rel * 10.0).min(s.augmentation_max);
            }
        }
        // Phase 1b: a shift `sigma` on the predicted bound-active variables only. While they
        // stay at their bounds it changes nothing (their step is fixed), so the step is still
        // the exact-Hessian one; a released bound is damped for one step (a proximal term, the
        // counterpart of an interior-point method's barrier curvature z/s). Where the reduced
        // Hessian on the face is still slightly indefinite (gait2392_swing: 13 eigenvalues
        // down to -3e-6 max|H| among 388 face directions, from redundant muscles), `sigma`
        // stops growing at 1e2 max|H| and a small uniform shift `delta` grows instead (x
        // `regularization_increase`, up to 1e-2 max|H|), IPOPT's rule on the face: the step
        // stays close to the exact one, where block clipping would discard every block's
        // negative curvature and converge linearly.
        let nb = xa.iter().filter(|&&a| a == 1 || a == -1).count();
        if min_delta == 0.0 && nb > 0 {
            let rho = s.augmentation_max * unit;
            let sig_cap = 1e2 * hscale;
            let mut sig = if self.sigma_last > 0.0 {
                (self.sigma_last * s.regularization_decrease).max(s.regularization_min)
            } else {
                s.regularization_init * hscale
            };
            let first = sig;
            // A tiny uniform shift makes merely semidefinite free blocks (directions without
            // curvature, e.g. linear objectives) definite without changing the step measurably.
            let tiny = 1e-8 * hscale;
            let delta_cap = 1e-2 * hscale;
            let mut dl = (self.face_delta_last * s.regularization_decrease).max(tiny);
            loop {
                self.assemble(rho, dl, out);
                for (j, &a) in xa.iter().enumerate() {
                    if a == 1 || a == -1 {
                        out[self.p_diag[j]] += sig;
                    }
                }
                if self.test(out, &mut cur) {
                    cur.rho = rho;
                    cur.sigma = sig;
                    cur.delta = dl;
                    self.rho_rel = s.augmentation_max;
                    self.sigma_last = sig;
                    self.face_delta_last = if dl > tiny { dl } else { 0.0 };
                    self.delta_last = 0.0;
                    self.clipped_last = false;
                    self.last = cur;
                    return Ok(cur);
                }
                if sig < sig_cap {
                    sig = grown_shift(sig, first, self.sigma_last, s);
                } else if dl < delta_cap {
                    dl *= s.regularization_increase;
                } else {
                    break;
                }
            }
        }
        self.sigma_last = 0.0;
        self.face_delta_last = 0.0;
        // Fallback with blocks: the block-clipped Hessian (PSD by construction; the negative
        // curvature is removed block by block instead of by a uniform shift, which would
        // distort every direction and inflate the QP multipliers).
        if !self.pclip.is_empty() {
            return Ok(self.clipped(s, min_delta, hscale, unit, &mut cur, out));
        }
        // Phase 2: a shift, with rho back at its first value (a larger rho did not help and
        // only worsens the QP's conditioning).
        if augmented {
            rho_rel = (self.rho_rel / 4.0).max(s.augmentation_init);
        }
        let first = if min_delta > 0.0 {
            min_delta
        } else if self.delta_last > 0.0 {
            (self.delta_last * s.regularization_decrease).max(s.regularization_min)
        } else {
            s.regularization_init
        };
        let mut d = first;
        loop {
            if d > s.regularization_max {
                self.last = cur;
                return Err(format!(
                    "no Hessian shift up to regularization_max = {:.1e} makes the QP convex",
                    s.regularization_max
                ));
            }
            self.assemble(rho_rel * unit, d, out);
            if self.test(out, &mut cur) {
                cur.rho = rho_rel * unit;
                cur.delta = d;
                if augmented {
                    self.rho_rel = rho_rel;
                }
                self.delta_last = d;
                self.last = cur;
                return Ok(cur);
            }
            d = grown_shift(d, first, self.delta_last, s);
        }
    }
    /// `P` of the active-set solve into [`Self::pa`]: `H + rho (J_A'J_A + I_B)` over the
    /// predicted active rows `A` (equalities included) and bounds `B`, with the smallest tried
    /// `rho` for which the block of the free variables passes the Cholesky test (no shift: on
    /// the face every augmented constraint is an equality, so the augmentation vanishes and the
    /// active-set step is the exact-Hessian step). `None` if no `rho` up to
    /// `augmentation_max` makes it positive definite (the reduced Hessian on the face is not)
    /// or the strategy has no exact Hessian; `factorizations` counts the tests either way.
    pub fn convexify_face(
        &mut self,
        s: &SqpSettings,
        xa: &[i8],
        factorizations: &mut usize,
    ) -> Option<f64> {
        if self.strategy != Strategy::Augmented || self.gram.is_none() {
            return None;
        }
        let hscale = self.pbase.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let jscale = self
            .p_diag
            .iter()
            .fold(0.0f64, |m, &k| m.max(self.jtj[k] + self.jtj_i[k]));
        let unit = if jscale > 0.0 { hscale / jscale } else { 0.0 };
        let mut rho_rel = (self.rho_rel_face / 4.0).max(s.augmentation_init);
        loop {
            let rho = rho_rel * unit;
            for k in 0..self.pa.len() {
                self.pa[k] = self.pbase[k] + rho * (self.jtj[k] + self.jtj_i[k]);
            }
            self.pa_test.copy_from_slice(&self.pa);
            for j in 0..self.pp.ncols {
                for k in self.pp.colptr[j]..self.pp.colptr[j + 1] {
                    let r = self.pp.rowval[k];
                    if xa[j] != 0 || xa[r] != 0 {
                        self.pa_test[k] = if r == j { 1.0 } else { 0.0 };
                    }
                }
            }
            *factorizations += 1;
            let chol = self.chol.as_mut().expect("tested strategy");
            if chol.llt(&self.pa_test).is_ok() {
                self.rho_rel_face = rho_rel;
                self.rho_face = rho;
                return Some(rho);
            }
            if unit == 0.0 || rho_rel >= s.augmentation_max * FACE_RHO_FACTOR {
                return None;
            }
            rho_rel = (rho_rel * 10.0).min(s.augmentation_max * FACE_RHO_FACTOR);
        }
    }
}

fn check_blocks(bl: &[HessianBlock], n: usize) -> Result<(), SqpError> {
    for (b, blk) in bl.iter().enumerate() {
        let mut seen = blk.vars.clone();
        seen.sort_unstable();
        if seen.windows(2).any(|w| w[0] == w[1]) || seen.last().is_some_and(|&v| v >= n) {
            return Err(SqpError::InvalidProblem(format!(
                "hessian block {b}: variable indices must be distinct and < {n}, got {:?}",
                blk.vars
            )));
        }
    }
    Ok(())
}

/// The next trial of a shift: IPOPT lets a first shift (no shift in the last iteration) grow
/// fast (x100), later ones by `regularization_increase`.
fn grown_shift(v: f64, first: f64, last: f64, s: &SqpSettings) -> f64 {
    v * if last == 0.0 && v == first {
        100.0
    } else {
        s.regularization_increase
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

    /// Three 1x1 Hessian blocks `diag(-1e-6, 1, -1)`, no constraints, `x2` at its lower bound:
    /// the free directions (x0, x1) carry a tiny negative eigenvalue, the bound-held x2 a large one.
    struct SlightlyIndefinite;

    impl Nlp for SlightlyIndefinite {
        fn num_variables(&self) -> usize {
            3
        }
        fn num_constraints(&self) -> usize {
            0
        }
        fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
            lower.fill(0.0);
            upper.fill(1.0);
        }
        fn constraint_bounds(&self, _: &mut [f64], _: &mut [f64]) {}
        fn objective(&mut self, _: &[f64]) -> Result<f64, crate::nlp::EvalError> {
            Ok(0.0)
        }
        fn gradient(&mut self, _: &[f64], g: &mut [f64]) -> Result<(), crate::nlp::EvalError> {
            g.fill(0.0);
            Ok(())
        }
        fn constraints(&mut self, _: &[f64], _: &mut [f64]) -> Result<(), crate::nlp::EvalError> {
            Ok(())
        }
        fn jacobian_pattern(&self) -> CscPattern {
            CscPattern::from_entries(0, 3, &[])
        }
        fn jacobian_values(
            &mut self,
            _: &[f64],
            _: &mut [f64],
        ) -> Result<(), crate::nlp::EvalError> {
            Ok(())
        }
        fn hessian_pattern(&self) -> CscPattern {
            CscPattern::from_entries(3, 3, &[(0, 0), (1, 1), (2, 2)])
        }
        fn hessian_values(
            &mut self,
            _: &[f64],
            sigma: f64,
            _: &[f64],
            v: &mut [f64],
        ) -> Result<(), crate::nlp::EvalError> {
            v.copy_from_slice(&[-1e-6 * sigma, sigma, -sigma]);
            Ok(())
        }
        fn hessian_blocks(&self) -> Option<Vec<HessianBlock>> {
            Some((0..3).map(|j| HessianBlock { vars: vec![j] }).collect())
        }
        fn hessian_block_values(
            &mut self,
            x: &[f64],
            sigma: f64,
            lam: &[f64],
            v: &mut [f64],
        ) -> Result<(), crate::nlp::EvalError> {
            self.hessian_values(x, sigma, lam, v)
        }
    }

    /// Phase 1b: the bound-active shift covers x2, and the tiny negative curvature left on the
    /// free directions gets a uniform shift just above it (x8 steps from 1e-8 max|H|: 5.1e-6),
    /// not block clipping (which would also replace it, but then every block's curvature, and
    /// was the fallback before).
    #[test]
    fn slightly_indefinite_face_gets_a_small_shift_not_clipping() {
        let mut nlp = SlightlyIndefinite;
        let s = SqpSettings::default();
        let jp = nlp.jacobian_pattern();
        let mut h = HessianModel::new(&nlp, Strategy::Augmented, &jp, &s).unwrap();
        let act = Activity {
            xa: vec![0, 0, -1],
            ca: vec![],
            known: true,
            failures: 0,
        };
        let mut t = std::time::Duration::ZERO;
        h.evaluate(&mut nlp, &[0.5, 0.5, 0.0], 1.0, &[], &[], &act, &mut t)
            .unwrap();
        let mut out = vec![0.0; h.pp.nnz()];
        let cur = h.convexify(&s, 0.0, &act.xa, &mut out).unwrap();
        assert!(!cur.clipped, "{cur:?}");
        assert!(
            cur.sigma > 1.0,
            "x2's curvature -1 needs sigma > 1: {cur:?}"
        );
        assert!(
            cur.delta > 1e-6 && cur.delta < 1e-5,
            "the shift should be the first x8 step above 1e-6: {cur:?}"
        );
        // The next call starts from a third of both and passes again without clipping.
        let cur2 = h.convexify(&s, 0.0, &act.xa, &mut out).unwrap();
        assert!(
            !cur2.clipped && cur2.delta > 1e-6 && cur2.delta < 1e-4,
            "{cur2:?}"
        );
    }
}
