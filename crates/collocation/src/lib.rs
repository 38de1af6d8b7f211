//! hilltop-collocation: implicit direct collocation of optimal-control problems with an
//! automatic-differentiation constraint builder.
//!
//! # Pieces
//! - [`Term`]: a small vector function generic over the scalar (`f64`, `DualSVec64<N>`,
//!   `Dual2SVec64<N>`), bound by a [`TermSpec`] to the variables it reads ([`Var`]) and the
//!   residual rows it adds into. Everything differentiable is a term: model residual pieces,
//!   goal integrands, endpoint goals, path and endpoint constraints, transcription defects.
//! - [`Model`]: the implicit dynamics `F(x, xdot, u, p) = 0` (one row per state) as a sum of terms;
//!   several terms may add into one row (e.g. inertia, gravity and one term per muscle).
//! - [`Phase`] / [`Ocp`]: bounds, boundary conditions (fixed values or ranges at the ends,
//!   equilibrium rows at the start, periodicity/symmetry maps), goals ([`Goal`]), path and endpoint
//!   constraints, fixed or free duration; phases share static parameters by name.
//! - [`CollocationNlp`]: the transcribed sparse NLP ([`hilltop_sqp::Nlp`]), patterns built once.
//! - [`check_derivatives`]: finite-difference check of every derivative entry, worst by name.
//! - [`Trajectory`]: solution read-back and initial guesses from any previous trajectory.
//! - [`musculoskeletal`]: any hilltop-model musculoskeletal model (skeleton, paths, contacts,
//!   muscles) as dynamics, one term per residual piece.
//! - [`models`]: the two test problems of issue 4 (hanging mass, pendulum with two muscles).
//!
//! # Transcription and variable layout
//! See [`transcription`]: backward Euler, midpoint and trapezoidal (with derivative variables),
//! exactly as issue 4 states them. Per phase the decision vector is
//! `[X_0 .. X_N, U, V_0 .. V_N (trapezoidal), T (free duration)]`, phases in order, static
//! parameters last. Constraint rows per phase: for each evaluation point `c` in order, the
//! trapezoidal defects of interval `c` (state order), the `nx` dynamics rows (model residual
//! order), the path-constraint rows; then the equilibrium rows, periodicity rows and endpoint
//! constraint rows; after every phase, the link rows of each phase to the previous one
//! ([`Link`]: `x_0` of phase k `=` `x_N` of phase k - 1).
//!
//! # Derivatives
//! Each term instance (term at one evaluation point) is differentiated in its own small set of
//! directions: its distinct non-constant inputs (a state, a finite-difference rate, a midpoint
//! average or a control, each a fixed linear combination of decision variables), plus the
//! duration when it is free. Jacobians use `DualSVec64<N>`, the Lagrangian Hessian
//! `Dual2SVec64<N>` of `sum_r lambda_r out_r`, with `N` rounded up to a size class
//! ([`term::SIZE_CLASSES`], at most [`term::MAX_DIRECTIONS`] = 32). The NLP Hessian is the sum of
//! the instances' dense blocks `C^T H C`, handed to the SQP through
//! [`hilltop_sqp::Nlp::hessian_blocks`] for block-wise convexification. Goals that are sums of
//! squares (effort, tracking, priors, squared integrands) also give a Gauss-Newton Hessian.
//!
//! # Scaling
//! Models should make residual rows and states O(1). The muscle terms of [`models`] use
//! hilltop-muscle's dimensionless contraction residual (Eq. 41 divided by `F_o`) and the
//! normalized fiber length `l = L_CC / L_o`; activation rows are in 1/s, mechanical rows in N or
//! N m, kinematic rows in m/s or rad/s. Nothing is rescaled behind the user's back: constraint
//! values and multipliers are those of the rows as written.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod builtin;
pub mod check;
mod error;
pub mod models;
pub mod musculoskeletal;
mod nlp;
mod problem;
mod solve;
pub mod term;
mod trajectory;
pub mod transcription;

pub use builtin::EffortTerm;
pub use check::{
    CheckSettings, DerivativeKind, DerivativeReport, EntryError, check_derivatives, random_point,
};
pub use error::CollocationError;
pub use nlp::{CANCEL_CHECK_EVERY, CANCELLED_EVALUATION, CollocationNlp, NlpSizes};
pub use problem::{
    Bounds, Constraint, Duration, Goal, Link, Model, Ocp, ParameterInfo, Periodic, Phase, Prior,
    Tracked, Var, VarInfo,
};
pub use solve::{Solution, solve, solve_nlp, solve_observed};
pub use term::{LinearTerm, Scalar, Term, TermSpec};
pub use trajectory::Trajectory;
pub use transcription::{PhaseLayout, Scheme, Transcription};
