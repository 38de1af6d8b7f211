//! hilltop-body: planar multibody dynamics in implicit form, the muscle-skeleton coupling of the
//! chapter (R. H. Miller, Hill-Based Muscle Modeling, Eqs. 36-39), smooth ground contact, and
//! the model description the small 2D models are written in.
//!
//! # Model
//! A [`ModelDescription`] (serde/TOML, [`ModelDescription::from_toml_str`],
//! [`ModelDescription::validate`]) is frozen into a [`Model`] by [`Model::new`]. Bodies form a
//! tree of revolute, prismatic and planar (x, y, rotation) joints; coordinates are numbered in
//! joint order. Muscles carry plain parameters ([`MuscleParameters`]; the collocation crate
//! turns them into `hilltop-muscle` objects) and a path: constant moment arms, a polynomial
//! (Eq. 38) or via points (Eq. 36). Passive joint moments, ideal actuators and contact spheres
//! complete the model.
//!
//! # Implicit residual, in pieces
//! Everything the optimizer differentiates is generic over `T: DualNum<Primitive = f64> + Copy`
//! ([`Scalar`]) and writes into caller-provided slices without allocating:
//!
//! ```text
//! R(q, qd, qdd, u, F) = skeleton_residual(q, qd, qdd, u)         RNEA - tau_passive - tau_act
//!                     - sum_m muscle_generalized_force(m, q, F_m)  r_m(q) F_m
//!                     - sum_c contact_generalized_force(c, q, qd)  J_c(q)^T f_c(q, qd)
//!                     = 0
//! ```
//!
//! * [`Model::skeleton_residual`]: row k reads q, qd, qdd at
//!   [`Model::skeleton_row_dependencies`]`(k)` (the coordinates on k's branch) and the controls of
//!   the actuators on k. Needs a [`Workspace`] made once by [`Model::workspace`].
//! * [`Model::muscle_generalized_force`], [`Model::muscle_length_velocity`],
//!   [`Model::muscle_moment_arms`]: read and write only [`Model::muscle_dependencies`]`(m)`
//!   (a polynomial's coordinates; for via points the joints between the point bodies).
//! * [`Model::contact_generalized_force`], [`Model::contact_force`]: read q and qd at, and write,
//!   [`Model::contact_dependencies`]`(c)` (root to the contact's body: floating base and leg).
//!
//! Entries outside a piece's dependencies are exactly zero and are never read, so a caller can
//! seed duals on the dependencies only and build small dense blocks.
//!
//! # Simulation side (f64)
//! [`Model::mass_matrix`] (composite rigid body), [`Model::bias_forces`],
//! [`Model::forward_dynamics`] (Cholesky), [`Model::applied_forces`], [`Model::energy`].
//!
//! # Tools
//! [`fit::fit_polynomial_path`] fits Eq. 38 to any length function and reports RMS and maximum
//! length and moment-arm errors; [`sto::StoTable`] reads `.sto`/`.mot` files and maps reference
//! coordinates onto a model.

pub mod contact;
pub mod desc;
pub mod dynamics;
pub mod error;
pub mod fit;
pub mod model;
pub mod path;
pub mod spatial;
pub mod sto;
mod validate;

pub use contact::{ContactForce, ContactGroup, GroundReaction};
pub use desc::{
    ActuatorDesc, BodyDesc, ContactDesc, ContactParams, CoordinateDesc, GROUND, JointDesc,
    JointType, LimitDesc, ModelDescription, MomentArmDesc, MuscleDesc, PassiveMomentDesc, PathDesc,
    PathPointDesc, PolynomialPathDesc, PolynomialTerm, SourceCoordinate, SourceDesc,
};
pub use dynamics::Workspace;
pub use error::{DynamicsError, FieldStep, FitError, LoadError, ModelError, ParseError, StoError};
pub use model::{
    Actuator, Body, Contact, Coordinate, Model, Muscle, MuscleParameters, PathKind, PathRange,
    PathRangeViolation,
};
pub use spatial::Pose;

use num_dual::DualNum;

/// The scalar every differentiated function is generic over: `f64` or a num-dual 0.15 dual
/// number with `f64` primitives.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}
