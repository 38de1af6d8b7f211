//! Parallel elastic component (PEC), Eqs. 31-32.
//!
//! The chapter leaves the passive curve open ("a function similar to the SEC force-extension
//! relationship"). Hilltop uses the quadratic of Eq. 6 in normalized form, as in van Soest and
//! Bobbert (1993):
//!
//! `F_PEC = F_o ((l - l_s) / e_p)^2` for `l > l_s`, 0 otherwise,
//!
//! with `l = L_CC / L_o`, slack `l_s` (`pec_slack`, default 1.0) and `e_p` (`pec_strain`, default
//! 0.56): the PEC carries `F_o` at `l = l_s + e_p`. Value and slope are continuous at slack.
//!
//! For the whole-muscle placement (Eq. 32) the same curve acts on the muscle-tendon length:
//! its slack length is `L_u + sqrt((l_s L_o)^2 - h^2)` (the muscle length at which tendon and
//! CC-parallel PEC are both just slack) and its extension is measured in `L_o`.

use crate::{Scalar, c, pennation};

/// Passive force [N] of a PEC parallel to the CC (Eq. 31) at normalized CC length `l`.
pub fn force_cc<T: Scalar>(l: T, f_max: T, pec_slack: T, pec_strain: T) -> T {
    let x = (l - pec_slack) / pec_strain;
    if x.re() > 0.0 { f_max * x * x } else { c(0.0) }
}

/// Muscle-tendon length [m] at which the whole-muscle PEC (Eq. 32) becomes taut.
pub fn muscle_slack_length<T: Scalar>(l_slack: T, l_opt: T, pennation_opt: T, pec_slack: T) -> T {
    l_slack + pennation::projected_length(l_opt * pec_slack, l_opt, pennation_opt)
}

/// Passive force [N] of a PEC parallel to the whole muscle (Eq. 32) at muscle length `l_m` [m].
pub fn force_muscle<T: Scalar>(
    l_m: T,
    f_max: T,
    l_opt: T,
    l_slack: T,
    pennation_opt: T,
    pec_slack: T,
    pec_strain: T,
) -> T {
    let l0 = muscle_slack_length(l_slack, l_opt, pennation_opt, pec_slack);
    let x = (l_m - l0) / (l_opt * pec_strain);
    if x.re() > 0.0 { f_max * x * x } else { c(0.0) }
}
