//! CC force-velocity relations (Eqs. 22-30).
//!
//! Velocities `v` are CC velocities in optimal lengths per second, `v = (dL_CC/dt) / L_o`
//! [L_o/s], negative when shortening. Results are dimensionless factors.

use crate::{Scalar, c};

/// Umberger's Hill constant from fiber type (Eq. 26): `a = 0.1 + 0.4 FT`.
pub fn hill_a_from_ft<T: Scalar>(ft: T) -> T {
    ft * 0.4 + 0.1
}

/// McLean's constants `(nu_1, nu_2, nu_3)` (Eqs. 23-25) from the Hill constants `a`, `b` [L_o/s]
/// (unscaled `b`, used in lengthening), `C_ecc` and `delta`.
pub fn mclean_constants<T: Scalar>(a: T, b: T, cecc: T, delta: T) -> (T, T, T) {
    let d1 = (delta + 1.0).powi(2);
    let nu1 = (cecc - 1.0) * b / (a + 1.0);
    let nu2 = (a + 1.0) / (b * d1);
    let nu3 = (cecc - 1.0) * delta * delta / d1 + 1.0;
    (nu1, nu2, nu3)
}

/// McLean et al. FV (Eq. 22, in the corrected form of issue 2):
/// - shortening `v <= 0`: `(b' + a v) / (b' - v)` with `b' = lambda b` (Eqs. 28-29 act here only);
/// - slow lengthening `0 < v <= delta nu_1`: `(C_ecc v + nu_1) / (v + nu_1)`;
/// - fast lengthening `v > delta nu_1`: `nu_3 + nu_2 v` (linear continuation).
///
/// Value and slope are continuous at `delta nu_1`; at `v = 0` the value is 1 from both sides and
/// the slope `(a + 1) / b` is continuous when `lambda = 1`. The slow branch tends to `C_ecc`.
/// FV reaches 0 at `v = -lambda b / a = -lambda v_max`.
pub fn mclean<T: Scalar>(v: T, a: T, b: T, cecc: T, delta: T, lambda: T) -> T {
    if v.re() <= 0.0 {
        let bs = lambda * b;
        (bs + a * v) / (bs - v)
    } else {
        let (nu1, nu2, nu3) = mclean_constants(a, b, cecc, delta);
        if v.re() <= (delta * nu1).re() {
            (cecc * v + nu1) / (v + nu1)
        } else {
            nu3 + nu2 * v
        }
    }
}

/// Inverse of [`mclean`] in `v` for a required factor `fv` (f64; used by forward simulation).
/// Every `fv > -a` has exactly one velocity; returns `None` otherwise.
pub fn mclean_inverse(fv: f64, a: f64, b: f64, cecc: f64, delta: f64, lambda: f64) -> Option<f64> {
    if fv <= 1.0 {
        if fv > -a {
            let bs = lambda * b;
            Some(bs * (fv - 1.0) / (a + fv))
        } else {
            None
        }
    } else {
        let (nu1, nu2, nu3) = mclean_constants(a, b, cecc, delta);
        let f_delta = (cecc * delta + 1.0) / (delta + 1.0);
        if fv <= f_delta {
            Some(nu1 * (fv - 1.0) / (cecc - fv))
        } else {
            Some((fv - nu3) / nu2)
        }
    }
}

/// Activations below this floor are raised to it inside Eqs. 28-29 (Eq. 29 is infinite and
/// Eq. 28 zero at `a = 0`, which would make FV undefined at `v = 0`).
pub const SCALING_ACTIVATION_FLOOR: f64 = 1e-3;

fn floored<T: Scalar>(a: T) -> T {
    if a.re() < SCALING_ACTIVATION_FLOOR {
        c(SCALING_ACTIVATION_FLOOR)
    } else {
        a
    }
}

/// McLean et al. activation scaling of `b` (Eq. 28): `1 - exp(-3.82 a) + a exp(-3.82)`; 1 at `a = 1`,
/// rising with activation (activation floored at [`SCALING_ACTIVATION_FLOOR`]).
pub fn scaling_mclean<T: Scalar>(a: T) -> T {
    let a = floored(a);
    -((a * -3.82).exp()) + 1.0 + a * (-3.82f64).exp()
}

/// Umberger et al. activation scaling of `b` (Eq. 29) as printed: `a^-0.3`; 1 at `a = 1`, but it
/// *grows* as activation falls (opposite to the chapter's text; see [`crate::ActivationScaling`]).
/// Activation floored at [`SCALING_ACTIVATION_FLOOR`].
pub fn scaling_umberger<T: Scalar>(a: T) -> T {
    floored(a).powf(-0.3)
}

/// Hatze FV (Eq. 30): `C_ecc / 2 (1 + tanh(A_H (v / v_max - B_H)))`, one smooth function for
/// shortening and lengthening. Not 1 at `v = 0` (0.9685 for the defaults `C_ecc = 1.5`,
/// `A_H = 3`, `B_H = -0.1`); between 0 and `C_ecc`.
pub fn hatze<T: Scalar>(v: T, vmax: T, cecc: T, a_h: T, b_h: T) -> T {
    cecc * 0.5 * ((a_h * (v / vmax - b_h)).tanh() + 1.0)
}

/// Inverse of [`hatze`] (closed form via atanh): `v = v_max (B_H + atanh(2 fv / C_ecc - 1) / A_H)`,
/// defined for `0 < fv < C_ecc`; `None` otherwise.
pub fn hatze_inverse(fv: f64, vmax: f64, cecc: f64, a_h: f64, b_h: f64) -> Option<f64> {
    if fv > 0.0 && fv < cecc {
        let v = vmax * (b_h + (2.0 * fv / cecc - 1.0).atanh() / a_h);
        v.is_finite().then_some(v)
    } else {
        None
    }
}
