//! Error types. Every message names what was wrong and what was expected.

use hilltop_muscle::MuscleError;
use hilltop_sim::SimError;

/// A musculoskeletal model that cannot be assembled, or a state the model cannot use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A muscle's parameters (after mapping from the body model) are invalid.
    #[error("muscle `{muscle}`: {source}")]
    Muscle {
        /// Muscle name.
        muscle: String,
        /// What hilltop-muscle rejected.
        source: MuscleError,
    },
    /// A [`crate::MuscleMapping`] field is out of range.
    #[error("muscle mapping: `{field}` = {value}, expected {expected}")]
    InvalidMapping {
        /// Field name.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// The list of muscles given to [`crate::MusculoskeletalModel::with_muscles`] does not
    /// match the body model's muscles.
    #[error("muscles: {0}")]
    MuscleList(String),
    /// A state, derivative or control vector has the wrong length.
    #[error("`{what}` has length {found}, expected {expected}")]
    Dimension {
        /// Which vector.
        what: &'static str,
        /// Its length.
        found: usize,
        /// The required length.
        expected: usize,
    },
    /// A value the model cannot use (non-finite, outside its domain).
    #[error("{what} = {value}: expected {expected}")]
    InvalidValue {
        /// Which value (e.g. "activation of muscle `BIClong`").
        what: String,
        /// The offending value.
        value: f64,
        /// What is accepted.
        expected: String,
    },
    /// No static fiber equilibrium exists for a muscle (initial state).
    #[error(
        "muscle `{muscle}`: no fiber equilibrium at L_m = {muscle_length} m, a = {activation}: {source}"
    )]
    Equilibrium {
        /// Muscle name.
        muscle: String,
        /// Muscle-tendon length \[m\].
        muscle_length: f64,
        /// Activation.
        activation: f64,
        /// hilltop-muscle's diagnosis.
        source: MuscleError,
    },
}

/// Invalid input to [`crate::simulate`]. How a simulation *ended* is not an error but
/// [`crate::SimulationResult::status`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimulationError {
    /// Model-level problem (dimensions, initial state, equilibrium).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Integrator settings, output times or the control signal rejected by hilltop-sim.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The control signal has the wrong number of channels.
    #[error(
        "control signal has {found} channels, expected {expected} (one excitation per muscle, then one control per actuator)"
    )]
    ControlChannels {
        /// Channels of the signal.
        found: usize,
        /// Muscles plus actuators.
        expected: usize,
    },
    /// An excitation sample lies outside [0, 1].
    #[error("excitation of muscle `{muscle}` is {value} at t = {t} s: expected a value in [0, 1]")]
    Excitation {
        /// Muscle name.
        muscle: String,
        /// Sample time \[s\].
        t: f64,
        /// The offending value.
        value: f64,
    },
    /// The output times are unusable.
    #[error("output times: {0}")]
    Times(String),
}
