//! hilltop-muscle: Hill-type muscle physics, following R. H. Miller, *Hill-Based Muscle Modeling*
//! (equation numbers in these docs are the chapter's).
//!
//! Physics only, no I/O. Everything a solver differentiates is generic over the scalar
//! `T: DualNum<Primitive = f64> + Copy` (num-dual 0.15; the [`Scalar`] trait is that bound) and works
//! for plain `f64` as well.
//!
//! Layout:
//! - [`sec`] series elastic component (Eqs. 6-10), [`activation`] (Eqs. 11-15),
//!   [`force_length`] (Eqs. 18-21), [`force_velocity`] (Eqs. 22-30), [`pennation`] (Eqs. 3-5),
//!   [`pec`] parallel elastic component (Eqs. 31-32), [`energetics`] (Eqs. 33-35): free functions,
//!   one per curve, taking their parameters explicitly.
//! - [`MuscleParams`] (numbers, serde, `validate`) and [`MuscleModel`] (formalism choices), combined
//!   in [`Muscle`], whose methods give the collocation residuals (Eqs. 40-41), forces and the
//!   forward-simulation helpers (fiber velocity by inverting FV, equilibrium fiber length).
//! - [`library`] named lower-limb parameter sets; [`convert`] the conversions of Eqs. 42-45.
//!
//! Units are SI unless stated; the contractile state is the normalized CC length
//! `l = L_CC / L_o` and its rate `l_dot` [1/s] (= CC velocity in optimal lengths per second).
//!
//! ```
//! use hilltop_muscle::{Muscle, MuscleModel, MuscleParams, library, num_dual::Dual64};
//!
//! let params = library::get("gait10dof18musc/soleus_r").unwrap();
//! let m = Muscle::new(params, MuscleModel::default()).unwrap();
//! // static equilibrium at half activation, muscle-tendon length 0.30 m
//! let (a, lm) = (0.5, 0.30);
//! let l = m.equilibrium_fiber_length(a, lm).unwrap();
//! assert!(m.contraction_residual(a, l, 0.0, lm, 0.0).abs() < 1e-9);
//! // the same residual with a dual number gives d(residual)/dl exactly
//! let md = m.cast::<Dual64>();
//! let r = md.contraction_residual(a.into(), Dual64::from(l).derivative(), 0.0.into(), lm.into(), 0.0.into());
//! assert!(r.eps < 0.0); // a longer fiber slackens the tendon
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod activation;
pub mod convert;
pub mod energetics;
mod error;
pub mod force_length;
pub mod force_velocity;
pub mod library;

mod model;
mod muscle;
mod params;
pub mod pec;
pub mod pennation;
pub mod sec;

pub use error::MuscleError;
pub use model::{
    ActivationScaling, ForceLengthModel, ForceVelocityModel, MuscleModel, PecModel, SecModel,
};
pub use muscle::Muscle;
pub use params::MuscleParams;

pub use num_dual;
pub use num_dual::DualNum;

/// The scalar every differentiable function accepts: `f64` or any `Copy` num-dual number over `f64`
/// (`Dual64`, `DualSVec64<N>`, `Dual2SVec64<N>`, `HyperDual64`, ...).
///
/// Blanket-implemented: a bound `T: DualNum<Primitive = f64> + Copy` in downstream code satisfies it.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// Lift an `f64` constant into the scalar type.
#[inline(always)]
pub(crate) fn c<T: Scalar>(x: f64) -> T {
    T::from(x)
}
