//! CC force-length relations (Eqs. 18-21). `l` is the CC length relative to the optimum in force
//! (`L_CC / L_o`); results are dimensionless factors (1 at the optimum).

use crate::{Scalar, c};

/// Parabolic FL (Eq. 18): `max(1 - ((l - 1) / W_1)^2, 0)`; zero outside `1 +- W_1`, with a slope
/// jump at the two zero crossings.
pub fn parabolic<T: Scalar>(l: T, w1: T) -> T {
    let x = (l - 1.0) / w1;
    let f = -(x * x) + 1.0;
    if f.re() > 0.0 { f } else { c(0.0) }
}

/// Gaussian FL (Eq. 19): `exp(-(l - 1)^2 / W_2)`, smooth everywhere.
pub fn gaussian<T: Scalar>(l: T, w2: T) -> T {
    let x = l - 1.0;
    (-(x * x) / w2).exp()
}

/// Hatze's FL (Eq. 20): `0.32 + 0.71 exp(-1.112 (l - 1)) sin(3.722 (l - 0.656))`, fitted to
/// sarcomere data on `l` in [0.58, 1.80]; 1.0002 at `l = 1`.
pub fn hatze<T: Scalar>(l: T) -> T {
    ((l - 1.0) * -1.112).exp() * ((l - 0.656) * 3.722).sin() * 0.71 + 0.32
}

/// Activation-dependent optimal length (Eq. 21) as a ratio: `L_o(a) / L_alpha = gamma (1 - a) + 1`,
/// where `L_alpha` is the optimum at full activation (1 at `a = 1`, `1 + gamma` at `a = 0`).
pub fn optimal_length_factor<T: Scalar>(a: T, gamma: T) -> T {
    gamma * (-a + 1.0) + 1.0
}
