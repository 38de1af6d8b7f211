//! hilltop-model: musculoskeletal models, a hilltop-body skeleton driven by hilltop-muscle Hill
//! muscles (R. H. Miller, *Hill-Based Muscle Modeling*; equation numbers are the chapter's), in
//! implicit form for collocation and explicit form for forward simulation.
//!
//! - [`MusculoskeletalModel`]: a [`hilltop_body::Model`] plus one [`hilltop_muscle::Muscle`] per
//!   body muscle, made by [`MuscleMapping`] (documented defaults for the fields a model file
//!   leaves out) or given directly. State `x = [q, qd, a, l = L_CC / L_o]`, controls
//!   `u = [e per muscle, actuator controls]`; names and indices in the type's docs.
//! - [`implicit`]: `F(x, xdot, u) = 0` as small pieces generic over the scalar
//!   ([`MusculoskeletalModel::pieces`], [`MusculoskeletalModel::eval_piece`]), each naming the
//!   entries it reads, and the reference [`MusculoskeletalModel::implicit_residual`].
//! - [`explicit`]: `xdot = f(x, u)` following the chapter's forward-dynamics steps 2-6
//!   ([`MusculoskeletalModel::explicit_rhs`]), its exact Jacobian, and [`ForwardSystem`], the
//!   hilltop-sim [`hilltop_sim::OdeSystem`] of a model under a control signal.
//! - [`simulate`]: integrate from a given or static-equilibrium initial state with Dopri5 or
//!   Radau5 and report states, [`MuscleOutput`]s, statistics and a status.
//!
//! ```
//! use hilltop_body::Model;
//! use hilltop_model::{InitialState, MuscleMapping, MusculoskeletalModel, simulate};
//! use hilltop_sim::{Extrapolation, IntegratorSettings, Interpolated, Interpolation};
//!
//! let toml = include_str!("../../../problems/models/pendulum.toml");
//! let model = MusculoskeletalModel::new(Model::from_toml_str(toml).unwrap(), &MuscleMapping::default()).unwrap();
//! // muscle 1 at 30 % excitation, muscle 2 at 5 %, held for 0.2 s
//! let u = Interpolated::new(vec![0.0], &[vec![0.3, 0.05]], Interpolation::ZeroOrderHold, Extrapolation::Clamp).unwrap();
//! let start = InitialState::Equilibrium { q: vec![0.0], qd: vec![0.0] };
//! let r = simulate(&model, Some(&u), &start, &IntegratorSettings::default(), &[0.0, 0.1, 0.2]).unwrap();
//! assert!(r.status.is_success());
//! assert!(r.states[2][0] > 0.0); // the stronger flexor (moment arm +0.04 m) lifts the pendulum
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod error;
pub mod explicit;
pub mod implicit;
mod model;
mod outputs;
mod simulate;

pub use error::{ModelError, SimulationError};
pub use explicit::{ExplicitScratch, ForwardSystem};
pub use implicit::{Input, Piece, PieceKind, Scratch};
pub use model::{MuscleMapping, MusculoskeletalModel};
pub use outputs::MuscleOutput;
pub use simulate::{InitialState, Resimulation, SimulationResult, resimulate, simulate};

/// The scalar every differentiable function accepts: `f64` or a `Copy` num-dual number over
/// `f64` (the same bound as [`hilltop_muscle::Scalar`] and [`hilltop_body::Scalar`]).
pub use hilltop_muscle::Scalar;
