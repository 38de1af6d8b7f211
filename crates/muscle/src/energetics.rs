//! Metabolic energy rate (Eqs. 33-35).

use crate::Scalar;

/// Published coefficient of the linear numerator term of Minetti and Alexander (1997). The
/// chapter's Eq. 33 prints 0.0506; 0.506 is the published value used here.
pub const MINETTI_ALEXANDER_B1: f64 = 0.506;

/// The dimensionless Minetti-Alexander rate `phi(s)` of Eq. 33, where `s` is the shortening speed
/// over `v_max` (Eq. 34 with **shortening positive**):
/// `(0.054 + 0.506 s + 2.46 s^2) / (1 - 1.13 s + 12.8 s^2 - 1.64 s^3)`.
/// 0.054 in isometric contraction; positive for all lengthening speeds and for shortening up to
/// well beyond `v_max`.
pub fn minetti_alexander_phi<T: Scalar>(s: T) -> T {
    let num = s * s * 2.46 + s * MINETTI_ALEXANDER_B1 + 0.054;
    let den = s * s * s * -1.64 + s * s * 12.8 - s * 1.13 + 1.0;
    num / den
}

/// Minetti-Alexander metabolic rate [W] (Eqs. 33-34): `a F_o L_o v_max phi(s)` with
/// `s = -v / v_max`, `v = (dL_CC/dt) / L_o` [L_o/s] (negative when shortening), `v_max` [L_o/s],
/// `F_o` [N], `L_o` [m].
pub fn minetti_alexander<T: Scalar>(a: T, v: T, f_max: T, l_opt: T, vmax: T) -> T {
    let s = -v / vmax;
    a * f_max * l_opt * vmax * minetti_alexander_phi(s)
}

/// First-law energy rate (Eq. 35) [W]: `E_dot = H_dot - F_CC dL_CC/dt`, with the heat rate
/// `H_dot` [W] supplied by the caller, `F_CC` [N] and `dL_CC/dt` [m/s] negative when shortening
/// (so shortening adds the positive mechanical power `-F_CC dL_CC/dt`).
pub fn first_law<T: Scalar>(heat_rate: T, f_cc: T, l_cc_dot: T) -> T {
    heat_rate - f_cc * l_cc_dot
}
