//! The two test problems of issue 4, built directly from hilltop-muscle (SI units, g = 9.81).
//!
//! Default muscle model (both problems): Gaussian force-length `W_2 = 0.3` (Eq. 19), Hatze
//! force-velocity `C_ecc = 1.5, A_H = 3, B_H = -0.1, v_max = 12 L_o/s` (Eq. 30), K0-regularized
//! quadratic SEC `U_0 = 0.04, K_0 = 10 N/m` (Eqs. 7-8), no pennation, no PEC, He activation
//! (Eq. 11) with time constants from FT (Eqs. 14-15). States `a` and `l = L_CC / L_o`;
//! bounds `e, a in [0.01, 1]`, `l in [0.3, 1.7]`.
//!
//! Stated initial guess: coordinates linear from start to end value, speeds constant (the
//! average speed), `a = 0.1`, `l = 1.0`, `e = 0.1`.

mod hanging_mass;
pub mod muscle_terms;
mod pendulum;

pub use hanging_mass::HangingMass;
pub use pendulum::{Pendulum, PendulumMuscle};

use hilltop_muscle::{Muscle, MuscleModel, MuscleParams};

use crate::error::{CollocationError, invalid_model};
use crate::trajectory::Trajectory;

/// Replaces the fiber lengths of a guess by their static-equilibrium values (hilltop-muscle's
/// `equilibrium_fiber_length`, shortest-fiber root, Eq. 41 with zero velocities) at the guessed
/// activation and muscle length of every node, with finite-difference derivatives
/// ([`Trajectory::set_state_with`]).
///
/// `muscles[i] = (muscle, path, activation state, fiber state, coordinate state)`.
pub(crate) fn equilibrate_fibers(
    guess: &mut Trajectory,
    muscles: &[(Muscle, muscle_terms::LinearPath, usize, usize, usize)],
) -> Result<(), CollocationError> {
    for (m, path, a, l, q) in muscles {
        guess.set_state_with(*l, |_, s| {
            let lm = path.l0 + path.dl_dq * s[*q];
            m.equilibrium_fiber_length(s[*a].clamp(0.0, 1.0), lm)
                .map_err(|e| invalid_model("muscle", format!("equilibrium guess: {e}")))
        })?;
    }
    Ok(())
}

/// Gravity [m/s^2].
pub const G: f64 = 9.81;

/// The default muscle with the given `F_o` [N], `L_o` [m], `L_u` [m] and FT [-].
pub fn default_muscle(
    f_max: f64,
    l_opt: f64,
    l_slack: f64,
    ft: f64,
) -> Result<Muscle, CollocationError> {
    let params = MuscleParams {
        f_max,
        l_opt,
        l_slack,
        ft,
        pennation_opt: 0.0,
        ..MuscleParams::DEFAULT
    };
    let model = MuscleModel {
        pennation: false,
        ..MuscleModel::default()
    };
    Muscle::new(params, model).map_err(|e| invalid_model("muscle", e.to_string()))
}
