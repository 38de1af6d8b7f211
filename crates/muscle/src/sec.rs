//! Series elastic component (SEC) force-extension relations, Eqs. 6-10.
//!
//! Lengths in m, forces in N. `l_sec` is the SEC length `L_SEC = L_m - L_CC cos(theta)` (Eq. 3).

use crate::{Scalar, c};

/// Quadratic stiffness `K_1 = F_o / (U_o L_u)^2` [N/m^2] (Eq. 7).
pub fn stiffness_k1<T: Scalar>(f_max: T, u0: T, l_slack: T) -> T {
    f_max / (u0 * l_slack).powi(2)
}

/// Quadratic SEC (Eqs. 6-7): `K_1 (L_SEC - L_u)^2` above slack, 0 below. Value and slope are
/// continuous at `L_u` (both 0); `F = F_o` exactly at strain `U_o`.
pub fn force_quadratic<T: Scalar>(l_sec: T, l_slack: T, f_max: T, u0: T) -> T {
    let x = l_sec - l_slack;
    if x.re() > 0.0 {
        stiffness_k1(f_max, u0, l_slack) * x * x
    } else {
        c(0.0)
    }
}

/// K0-regularized quadratic SEC (Eq. 8): Eq. 6 plus `K_0 (L_SEC - L_u)` on both sides of slack, so
/// the slope is never zero (gradient-based solvers). Slightly negative (compressive) below slack.
pub fn force_quadratic_regularized<T: Scalar>(l_sec: T, l_slack: T, f_max: T, u0: T, k0: T) -> T {
    k0 * (l_sec - l_slack) + force_quadratic(l_sec, l_slack, f_max, u0)
}

/// Exponential SEC (Eq. 9): `F_o C_o (exp(K_2 (L_SEC / L_u - 1)) - 1)`, as printed: smooth, and
/// below slack it tends to `-C_o F_o` (a small compressive force). With `C_o = 0.0258`,
/// `K_2 = 92.08` it reaches `F_o` at 4.0 % strain.
pub fn force_exponential<T: Scalar>(l_sec: T, l_slack: T, f_max: T, c0: T, k2: T) -> T {
    f_max * c0 * ((k2 * (l_sec / l_slack - 1.0)).exp() - 1.0)
}

/// Strain `L_SEC / L_u - 1` at which the exponential SEC carries `F_o` (inverse of Eq. 9).
pub fn exponential_strain_at_f_max<T: Scalar>(c0: T, k2: T) -> T {
    (c0.recip() + 1.0).ln() / k2
}

/// Linear parallel damper of Eq. 10, `D_SEC dL_SEC/dt` [N], added to any of the elastic curves.
pub fn damper_force<T: Scalar>(d_sec: T, l_sec_dot: T) -> T {
    d_sec * l_sec_dot
}
