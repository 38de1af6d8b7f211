//! CC pennation with constant thickness (Eqs. 3-5).
//!
//! Eq. 5 keeps the fiber "height" `h = L_o sin(theta_o)` constant, so at CC length `L_CC`
//! `sin(theta) = h / L_CC` and the CC's projection on the muscle line is `sqrt(L_CC^2 - h^2)`.
//! Requires `L_CC > h` (fibers cannot stand perpendicular to the tendon); below that these
//! functions return NaN, so keep the CC length bounded away from [`min_cc_length`].

use crate::{Scalar, c};

/// Fiber height `h = L_o sin(theta_o)` [m] (Eq. 5).
pub fn height<T: Scalar>(l_opt: T, pennation_opt: T) -> T {
    l_opt * pennation_opt.sin()
}

/// Shortest admissible CC length [m], where `theta` reaches 90 degrees: `h`.
pub fn min_cc_length<T: Scalar>(l_opt: T, pennation_opt: T) -> T {
    height(l_opt, pennation_opt)
}

/// `cos(theta)` at CC length `l_cc` [m] (Eq. 5): `sqrt(1 - (h / L_CC)^2)`.
pub fn cos_angle<T: Scalar>(l_cc: T, l_opt: T, pennation_opt: T) -> T {
    let s = height(l_opt, pennation_opt) / l_cc;
    (-(s * s) + 1.0).sqrt()
}

/// Pennation angle `theta` [rad] at CC length `l_cc` [m] (Eq. 5).
pub fn angle<T: Scalar>(l_cc: T, l_opt: T, pennation_opt: T) -> T {
    (height(l_opt, pennation_opt) / l_cc).asin()
}

/// CC length projected on the muscle line, `L_CC cos(theta)` [m] (Eq. 3).
pub fn projected_length<T: Scalar>(l_cc: T, l_opt: T, pennation_opt: T) -> T {
    l_cc * cos_angle(l_cc, l_opt, pennation_opt)
}

/// CC length [m] whose projection is `x` [m] (inverse of [`projected_length`]):
/// `sqrt(x^2 + h^2)`.
pub fn cc_length_from_projection<T: Scalar>(x: T, l_opt: T, pennation_opt: T) -> T {
    let h = height(l_opt, pennation_opt);
    (x * x + h * h).sqrt()
}

/// Rate of the projected length: `d(L_CC cos(theta))/dt = (dL_CC/dt) / cos(theta)` (from Eq. 5).
pub fn projected_velocity<T: Scalar>(l_cc_dot: T, cos_theta: T) -> T {
    l_cc_dot / cos_theta
}

/// `cos(theta)` of an unpennated muscle (1), for code that switches pennation off.
pub fn unpennated<T: Scalar>() -> T {
    c(1.0)
}
