//! hilltop-sim: ODE integrators for forward simulation (issue 7).
//!
//! Generic over the system: it knows ODEs y' = f(t, y), not muscles. The musculoskeletal
//! right-hand side (the chapter's forward-dynamics steps 2–6: activation derivative, Eq. 11;
//! SEC length, force and CC velocity; skeleton accelerations) is an [`OdeSystem`] built
//! elsewhere; this crate performs step 7 ("use the derivatives to update the states by
//! numerical integration") with error control.
//!
//! - [`Dopri5`]: explicit Dormand–Prince 5(4), PI control, FSAL, dense output. Non-stiff.
//! - [`Radau5`]: implicit Radau IIA order 5, simplified Newton with real/complex transformed
//!   systems (Hairer & Wanner). Stiff problems (stiff tendons make contraction dynamics stiff).
//! - [`AutoDiff`]: exact Jacobians of a [`GenericOdeSystem`] by forward-mode num-dual.
//! - [`Interpolated`]: sampled excitations with linear or zero-order-hold interpolation and the
//!   breakpoints to pass as `tstops`.
//!
//! ```
//! use hilltop_sim::{Dopri5, Dopri5Settings, OdeSystem, Output, RhsError};
//!
//! struct Decay;
//! impl OdeSystem for Decay {
//!     fn dim(&self) -> usize { 1 }
//!     fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
//!         dy[0] = -y[0];
//!         Ok(())
//!     }
//! }
//! let sol = Dopri5::new(Dopri5Settings::default())?
//!     .solve(&mut Decay, 0.0, &[1.0], 1.0, Output::Times(&[0.5, 1.0]), &[])?;
//! assert!(sol.status.is_success());
//! assert!((sol.y[1][0] - (-1.0f64).exp()).abs() < 1e-6);
//! # Ok::<(), hilltop_sim::SimError>(())
//! ```

// Numerical kernels index several parallel arrays with one loop variable; iterator chains over
// zipped slices would obscure the formulas.
#![allow(clippy::needless_range_loop)]

mod common;
mod dopri5;
mod error;
mod interp;
mod linalg;
mod radau5;
mod settings;
mod solution;
mod system;

pub use dopri5::Dopri5;
pub use error::{RhsError, SimError};
pub use interp::{Extrapolation, Interpolated, Interpolation};
pub use radau5::Radau5;
pub use settings::{Dopri5Settings, IntegratorSettings, Radau5Settings, Tolerance};
pub use solution::{Output, Solution, Stats, Status};
pub use system::{AutoDiff, GenericOdeSystem, OdeSystem, fd_jacobian};

impl IntegratorSettings {
    /// Validates the settings and integrates with the chosen method (see [`Dopri5::solve`] and
    /// [`Radau5::solve`]).
    pub fn solve<S: OdeSystem + ?Sized>(
        &self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        output: Output<'_>,
        tstops: &[f64],
    ) -> Result<Solution, SimError> {
        match self {
            IntegratorSettings::Dopri5(s) => {
                Dopri5::new(s.clone())?.solve(sys, t0, y0, t_end, output, tstops)
            }
            IntegratorSettings::Radau5(s) => {
                Radau5::new(s.clone())?.solve(sys, t0, y0, t_end, output, tstops)
            }
        }
    }
}
