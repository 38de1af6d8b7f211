//! The filter of the line search (Waechter & Biegler, "On the implementation of an
//! interior-point filter line-search algorithm", Math. Program. 106, 2006, section 2.3, with
//! the parameter values given there).
//!
//! A trial point is judged by the pair (`theta`, `phi`): the l1 constraint violation and the
//! objective of the scaled problem. It is accepted if the filter does not dominate it and it
//! improves on the current iterate in one of the two measures ([`Filter::accepts`]), or, when
//! the step is a descent step for `phi` that is large compared with the infeasibility (the
//! switching condition), if it satisfies the Armijo condition on `phi` alone. Iterations that
//! are not such "f-type" steps add the current iterate's corner to the filter.

/// Constants of the filter line search (W-B 2006, section 2.3 / IPOPT defaults).
#[derive(Debug, Clone, Copy)]
pub(crate) struct FilterParams {
    /// Margin in `theta`: `theta_t <= (1 - gamma_theta) theta_k`.
    pub gamma_theta: f64,
    /// Margin in `phi`: `phi_t <= phi_k - gamma_phi theta_k`.
    pub gamma_phi: f64,
    /// Switching condition `alpha (-g'd)^s_phi > delta theta^s_theta`.
    pub delta: f64,
    pub s_theta: f64,
    pub s_phi: f64,
    /// Armijo constant of f-type steps.
    pub eta_phi: f64,
    /// Safety factor of the smallest step before restoration.
    pub gamma_alpha: f64,
}

impl Default for FilterParams {
    fn default() -> Self {
        Self {
            gamma_theta: 1e-5,
            gamma_phi: 1e-8,
            delta: 1.0,
            s_theta: 1.1,
            s_phi: 2.3,
            eta_phi: 1e-4,
            gamma_alpha: 0.05,
        }
    }
}

/// The filter: corner points `(theta_j, phi_j)`; a pair is dominated if `theta >= theta_j` and
/// `phi >= phi_j` for some entry, or if `theta > theta_max`.
#[derive(Debug, Clone, Default)]
pub(crate) struct Filter {
    entries: Vec<(f64, f64)>,
    /// Upper limit on the constraint violation.
    pub theta_max: f64,
}

impl Filter {
    /// An empty filter with the infeasibility limit `theta_max`.
    pub fn new(theta_max: f64) -> Self {
        Self {
            entries: Vec::new(),
            theta_max,
        }
    }

    /// Removes every entry (a new solve).
    pub fn reset(&mut self, theta_max: f64) {
        self.entries.clear();
        self.theta_max = theta_max;
    }

    /// Number of entries.
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether `(theta, phi)` is acceptable to the filter (not dominated by any entry).
    pub fn acceptable(&self, theta: f64, phi: f64) -> bool {
        if !(theta <= self.theta_max) || !phi.is_finite() {
            return false;
        }
        self.entries.iter().all(|&(t, p)| theta < t || phi < p)
    }

    /// Adds the corner of the iterate `(theta_k, phi_k)` with the margins of `p`, removing
    /// entries it dominates.
    pub fn add(&mut self, theta_k: f64, phi_k: f64, p: &FilterParams) {
        let t = (1.0 - p.gamma_theta) * theta_k;
        let f = phi_k - p.gamma_phi * theta_k;
        self.entries.retain(|&(te, pe)| !(te >= t && pe >= f));
        self.entries.push((t, f));
    }
}

/// The line-search decision at one trial point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// Accepted as an f-type step (Armijo on `phi`; the filter is not augmented).
    FType,
    /// Accepted as an h-type step (sufficient decrease in `theta` or `phi`; augment the filter).
    HType,
    /// Rejected.
    Reject,
}

/// Whether the switching condition holds at step `alpha` with directional derivative `gd`.
pub(crate) fn switching(alpha: f64, gd: f64, theta_k: f64, p: &FilterParams) -> bool {
    gd < 0.0 && alpha * (-gd).powf(p.s_phi) > p.delta * theta_k.powf(p.s_theta)
}

/// Judges a trial point `(theta_t, phi_t)` at step `alpha` from `(theta_k, phi_k)` along a
/// direction with `phi` slope `gd` (W-B 2006, Algorithm A, steps ).
#[allow(clippy::too_many_arguments)]
pub(crate) fn judge(
    filter: &Filter,
    p: &FilterParams,
    theta_min: f64,
    theta_k: f64,
    phi_k: f64,
    gd: f64,
    alpha: f64,
    theta_t: f64,
    phi_t: f64,
) -> Verdict {
    if !filter.acceptable(theta_t, phi_t) {
        return Verdict::Reject;
    }
    if theta_k <= theta_min && switching(alpha, gd, theta_k, p) {
        // Case I: f-type step, Armijo on phi (with a round-off allowance).
        let tol = 10.0 * f64::EPSILON * phi_k.abs().max(1.0);
        if phi_t - phi_k <= p.eta_phi * alpha * gd + tol {
            return Verdict::FType;
        }
        return Verdict::Reject;
    }
    // Case II: sufficient decrease with respect to the current iterate (at a feasible iterate
    // only a decrease of phi counts).
    if (theta_k > 0.0 && theta_t <= (1.0 - p.gamma_theta) * theta_k)
        || phi_t <= phi_k - p.gamma_phi * theta_k
    {
        return Verdict::HType;
    }
    Verdict::Reject
}

/// Smallest step length before the restoration phase (W-B 2006, eq. 23).
pub(crate) fn alpha_min(gd: f64, theta_k: f64, theta_min: f64, p: &FilterParams) -> f64 {
    let a = if gd < 0.0 {
        let mut a = p.gamma_theta;
        a = a.min(p.gamma_phi * theta_k / (-gd));
        if theta_k <= theta_min {
            a = a.min(p.delta * theta_k.powf(p.s_theta) / (-gd).powf(p.s_phi));
        }
        a
    } else {
        p.gamma_theta
    };
    p.gamma_alpha * a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_dominance_and_pruning() {
        let p = FilterParams::default();
        let mut f = Filter::new(100.0);
        assert!(f.acceptable(50.0, 1e9));
        assert!(!f.acceptable(200.0, -1e9), "above theta_max");
        f.add(1.0, 10.0, &p);
        // Dominated: worse in both measures than the corner (1 - 1e-5, 10 - 1e-8).
        assert!(!f.acceptable(1.0, 10.0));
        assert!(!f.acceptable(2.0, 11.0));
        // Better in one measure.
        assert!(f.acceptable(0.5, 20.0));
        assert!(f.acceptable(3.0, 9.0));
        // A corner dominating the old one replaces it.
        f.add(0.5, 5.0, &p);
        assert_eq!(f.len(), 1);
        assert!(!f.acceptable(0.9, 9.0));
        f.add(2.0, 1.0, &p);
        assert_eq!(f.len(), 2);
    }

    #[test]
    fn judge_cases() {
        let p = FilterParams::default();
        let f = Filter::new(1e4);
        // Feasible iterate, descent direction: switching holds, Armijo decides.
        let (theta_min, tk, fk, gd) = (1e-4, 0.0, 1.0, -1.0);
        assert_eq!(
            judge(&f, &p, theta_min, tk, fk, gd, 1.0, 0.0, 0.5),
            Verdict::FType
        );
        assert_eq!(
            judge(&f, &p, theta_min, tk, fk, gd, 1.0, 0.0, 1.0),
            Verdict::Reject,
            "no decrease"
        );
        // Infeasible iterate: h-type when theta decreases, even if phi rises.
        let (tk, fk) = (1.0, 1.0);
        assert_eq!(
            judge(&f, &p, theta_min, tk, fk, gd, 1.0, 0.5, 2.0),
            Verdict::HType
        );
        assert_eq!(
            judge(&f, &p, theta_min, tk, fk, gd, 1.0, 1.5, 2.0),
            Verdict::Reject
        );
        // Switching: alpha (-gd)^2.3 > theta^1.1.
        assert!(switching(1.0, -1.0, 0.5, &p));
        assert!(!switching(1.0, -0.1, 0.5, &p));
        assert!(!switching(1.0, 0.1, 0.0, &p));
    }

    #[test]
    fn alpha_min_is_small_but_positive() {
        let p = FilterParams::default();
        let a = alpha_min(-1.0, 1e-3, 1e-4, &p);
        assert!(a > 0.0 && a <= 0.05 * 1e-5);
        assert_eq!(alpha_min(1.0, 1.0, 1e-4, &p), 0.05 * 1e-5);
    }
}
