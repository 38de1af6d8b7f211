//! Termination: the scaled KKT error (IPOPT's definition, Waechter & Biegler 2006, eq. 5) and
//! the stopping tests built on it.

use crate::qp::BoundInfo;
use crate::solution::KktResiduals;
use crate::sparse::{inf_norm, jt_mul_add};
use crate::{CscPattern, SqpSettings};

/// Distance of `v` to `[lo, hi]`.
#[inline]
pub(crate) fn viol(v: f64, lo: f64, hi: f64) -> f64 {
    if v < lo {
        lo - v
    } else if v > hi {
        v - hi
    } else {
        0.0
    }
}

/// Everything the KKT error needs at one point of the scaled problem.
pub(crate) struct KktInput<'a> {
    pub x: &'a [f64],
    pub c: &'a [f64],
    pub g: &'a [f64],
    pub jp: &'a CscPattern,
    pub jv: &'a [f64],
    pub lam: &'a [f64],
    pub zx: &'a [f64],
    /// Bounds of the scaled problem.
    pub scaled: &'a BoundInfo,
    /// Bounds of the original problem (for the unscaled violation).
    pub raw: &'a BoundInfo,
    /// Constraint scaling factors.
    pub sc: &'a [f64],
}

/// `|multiplier * slack|`; a multiplier on a side without a bound (infinite slack: a wrong sign)
/// counts with its own size.
#[inline]
fn compl_term(mult: f64, slack: f64) -> f64 {
    if slack.is_finite() {
        (mult * slack).abs()
    } else {
        mult.abs()
    }
}

/// Scaled KKT residuals with
/// `s_d = max(100, (||lambda||_1 + ||z||_1) / (n + m)) / 100`: primal `max_i viol_i(c)`,
/// dual `||grad f + J' lambda + z||_inf / s_d`, complementarity `max |multiplier * slack| / s_d`
/// over inequality rows and non-fixed bounds. `gl` is work (length n; holds the Lagrangian
/// gradient afterwards).
pub(crate) fn kkt_residuals(k: &KktInput<'_>, gl: &mut [f64]) -> KktResiduals {
    let (n, m) = (k.x.len(), k.c.len());
    let smax = 100.0;
    gl.copy_from_slice(k.g);
    jt_mul_add(k.jp, k.jv, k.lam, gl);
    for (a, b) in gl.iter_mut().zip(k.zx) {
        *a += b;
    }
    let l1 = k.lam.iter().map(|v| v.abs()).sum::<f64>() + k.zx.iter().map(|v| v.abs()).sum::<f64>();
    let sd = (l1 / (n + m).max(1) as f64).max(smax) / smax;
    let dual = inf_norm(gl) / sd;
    let mut primal = 0.0f64;
    let mut compl = 0.0f64;
    let mut viol_raw = 0.0f64;
    let sb = k.scaled;
    for i in 0..m {
        primal = primal.max(viol(k.c[i], sb.cl[i], sb.cu[i]));
        let craw = k.c[i] / k.sc[i];
        viol_raw = viol_raw.max(viol(craw, k.raw.cl[i], k.raw.cu[i]));
        let l = k.lam[i];
        if sb.cl[i] == sb.cu[i] {
            continue;
        }
        let slack = if l > 0.0 {
            sb.cu[i] - k.c[i]
        } else {
            k.c[i] - sb.cl[i]
        };
        compl = compl.max(compl_term(l, slack));
    }
    for j in 0..n {
        let z = k.zx[j];
        if sb.xl[j] == sb.xu[j] || z == 0.0 {
            continue;
        }
        let slack = if z > 0.0 {
            sb.xu[j] - k.x[j]
        } else {
            k.x[j] - sb.xl[j]
        };
        compl = compl.max(compl_term(z, slack));
    }
    let compl = compl / sd;
    let compl = if compl.is_nan() { f64::INFINITY } else { compl };
    let dual = if dual.is_nan() { f64::INFINITY } else { dual };
    KktResiduals {
        primal,
        dual,
        complementarity: compl,
        overall: primal.max(dual).max(compl),
        constraint_violation: viol_raw,
    }
}

/// Converged at `tol` (scaled KKT error and unscaled violation).
pub(crate) fn converged(k: &KktResiduals, s: &SqpSettings) -> bool {
    k.overall <= s.tol && k.constraint_violation <= s.constr_viol_tol
}

/// At the acceptable level.
pub(crate) fn acceptable(k: &KktResiduals, s: &SqpSettings) -> bool {
    k.overall <= s.acceptable_tol && k.constraint_violation <= s.acceptable_constr_viol_tol
}

/// Counts consecutive acceptable iterations that stagnate: a tenfold KKT decrease restarts the
/// count, so steady convergence is never cut short.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct AcceptableCounter {
    count: usize,
    reference: f64,
}

impl AcceptableCounter {
    /// Records one iteration; returns the current count.
    pub fn record(&mut self, k: &KktResiduals, s: &SqpSettings) -> usize {
        if !acceptable(k, s) {
            self.count = 0;
        } else if self.count == 0 || k.overall < 0.1 * self.reference {
            self.count = 1;
            self.reference = k.overall;
        } else {
            self.count += 1;
        }
        self.count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kkt_of_a_known_point() {
        // min x0 + x1 s.t. x0 + x1 >= 1 (c = x0 + x1), x in [0, 2]^2, at x = (0.5, 0.5) with
        // lambda = -1 (lower side active): stationarity 1 + (-1) = 0 in both components.
        let jp = CscPattern::from_entries(1, 2, &[(0, 0), (0, 1)]);
        let b = BoundInfo {
            xl: vec![0.0; 2],
            xu: vec![2.0; 2],
            cl: vec![1.0],
            cu: vec![f64::INFINITY],
        };
        let mut gl = vec![0.0; 2];
        let k = KktInput {
            x: &[0.5, 0.5],
            c: &[1.0],
            g: &[1.0, 1.0],
            jp: &jp,
            jv: &[1.0, 1.0],
            lam: &[-1.0],
            zx: &[0.0, 0.0],
            scaled: &b,
            raw: &b,
            sc: &[1.0],
        };
        let r = kkt_residuals(&k, &mut gl);
        assert_eq!(r.overall, 0.0);
        // A wrong multiplier shows as a dual error; a violated row as a primal error.
        let k2 = KktInput {
            lam: &[-0.5],
            c: &[0.9],
            ..k
        };
        let r = kkt_residuals(&k2, &mut gl);
        assert!((r.dual - 0.5).abs() < 1e-15);
        assert!((r.primal - 0.1).abs() < 1e-15);
        // lambda * slack with the row inactive: c = 1.5, slack 0.5.
        let k3 = KktInput { c: &[1.5], ..k };
        assert!((kkt_residuals(&k3, &mut gl).complementarity - 0.5).abs() < 1e-15);
    }

    #[test]
    fn acceptable_counter_restarts_on_progress() {
        let s = SqpSettings::default();
        let mut c = AcceptableCounter::default();
        let r = |v: f64| KktResiduals {
            overall: v,
            ..Default::default()
        };
        assert_eq!(c.record(&r(1.0), &s), 0);
        assert_eq!(c.record(&r(5e-5), &s), 1);
        assert_eq!(c.record(&r(4e-5), &s), 2);
        assert_eq!(c.record(&r(1e-6 * 3.0), &s), 1, "tenfold decrease restarts");
    }
}
