//! Activation dynamics of He et al. (Eqs. 11-15). Time in s, activation and excitation in [0, 1].

use crate::{Scalar, c};

/// Umberger's time constants from the fast-twitch fraction (Eqs. 14-15):
/// `tau_1 = 0.080 - 0.050 FT` (rising), `tau_2 = 0.095 - 0.060 FT` (falling) [s].
pub fn time_constants_from_ft<T: Scalar>(ft: T) -> (T, T) {
    (c::<T>(0.080) - ft * 0.050, c::<T>(0.095) - ft * 0.060)
}

/// Rate constants `(c_1, c_2)` [1/s]: `c_2 = 1/tau_2` (Eq. 12), `c_1 = 1/tau_1 - c_2` (Eq. 13).
pub fn rate_constants<T: Scalar>(tau1: T, tau2: T) -> (T, T) {
    let c2 = tau2.recip();
    (tau1.recip() - c2, c2)
}

/// Eq. 11: `da/dt = (u - a)(c_1 u + c_2)` [1/s]. At `u = 1` activation rises with time constant
/// `tau_1`; at `u = 0` it falls with `tau_2`.
pub fn derivative<T: Scalar>(a: T, u: T, tau1: T, tau2: T) -> T {
    let (c1, c2) = rate_constants(tau1, tau2);
    (u - a) * (c1 * u + c2)
}

/// Exact solution of Eq. 11 over a step `dt` [s] with constant excitation `u`: the equation is
/// linear in `a` with rate `k = c_1 u + c_2`, so `a(dt) = u + (a_0 - u) exp(-k dt)`.
pub fn step_exact<T: Scalar>(a0: T, u: T, tau1: T, tau2: T, dt: T) -> T {
    let (c1, c2) = rate_constants(tau1, tau2);
    let k = c1 * u + c2;
    u + (a0 - u) * (-(k * dt)).exp()
}
