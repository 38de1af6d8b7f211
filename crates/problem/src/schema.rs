//! The problem-file schema: plain serde structs, `deny_unknown_fields` everywhere, so a typo is
//! an error (with a suggestion, see [`super::diag`]). Field documentation states units; angles
//! are radians unless a field says degrees. `docs/problem-format.md` documents every key with
//! an example.
//!
//! Values that need checks beyond their type (ranges, names, files) are checked in
//! [`super::resolve`], which looks their spans up by key path for its messages.

use std::collections::BTreeMap;
use std::fmt;

use hilltop_body::ModelDescription;
use hilltop_collocation::Scheme;
use hilltop_muscle::MuscleModel;
use hilltop_sqp::SqpSettings;
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};

/// A whole problem file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemFile {
    /// Problem name (default: the file name without extension).
    #[serde(default)]
    pub name: Option<String>,
    /// Free text: what the problem is and where its data come from.
    #[serde(default)]
    pub description: String,
    /// The model.
    pub model: ModelSection,
    /// Scheme and mesh (every phase uses the same).
    #[serde(default)]
    pub transcription: TranscriptionSection,
    /// One or more phases (`[[phase]]`; a single `[phase]` table is accepted too).
    pub phase: OneOrMany<PhaseSection>,
    /// Goals (`[[goal]]`), summed.
    #[serde(default)]
    pub goal: Vec<GoalSection>,
    /// Constraints (`[[constraint]]`).
    #[serde(default)]
    pub constraint: Vec<ConstraintSection>,
    /// Initial guess.
    #[serde(default)]
    pub guess: GuessSection,
    /// SQP settings (every field of `hilltop_sqp::SqpSettings`, all optional).
    #[serde(default)]
    pub solver: SqpSettings,
    /// Continuation: solve these stages in order, each from the previous stage's solution.
    #[serde(default)]
    pub stage: Vec<StageSection>,
    /// What `solve` writes besides the solution.
    #[serde(default)]
    pub output: OutputSection,
    /// Thresholds of the re-simulation check of `hilltop solve`, per state kind.
    #[serde(default)]
    pub resimulation: crate::simulate::ResimulationThresholds,
}

/// `[output]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSection {
    /// Ground reaction forces (.sto/.mot or .csv with OpenSim external-loads columns such as
    /// `ground_force_r_vy`) to compare the solution's with (RMS per component in summary.json);
    /// relative to the problem file. Default: the file of the first `track_grf` goal.
    pub grf_reference: Option<String>,
}

/// `[model]`: a model file or an inline model, muscle formalism and per-muscle parameters.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSection {
    /// A hilltop-body model file (TOML), relative to the problem file.
    #[serde(default)]
    pub file: Option<String>,
    /// The model written inline (`[model.inline]`, same keys as a model file).
    #[serde(default)]
    pub inline: Option<ModelDescription>,
    /// Muscle formalism of every muscle (keys of `hilltop_muscle::MuscleModel`).
    #[serde(default)]
    pub muscle_model: Option<MuscleModel>,
    /// Numbers used where the model file gives none.
    #[serde(default)]
    pub defaults: MuscleDefaults,
    /// Per-muscle settings, keyed by muscle name: `library`, `model` and any
    /// `hilltop_muscle::MuscleParams` field. Checked key by key in resolution.
    #[serde(default)]
    pub muscles: BTreeMap<String, toml::Table>,
    /// How the implicit dynamics are built: `pieces` (default) or `builtin`.
    #[serde(default)]
    pub dynamics: DynamicsBackend,
}

/// `[model] dynamics`: which code evaluates the implicit dynamics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DynamicsBackend {
    /// hilltop-model's residual pieces (hilltop-body RNEA, paths, contacts; hilltop-muscle
    /// Eqs. 40-41), any model.
    #[default]
    Pieces,
    /// hilltop-collocation's hand-written hanging mass or pendulum (issue 4), for models shaped
    /// like them: an independent implementation to cross-check the first.
    Builtin,
}

/// `[model.defaults]`: muscle numbers for fields a model file leaves out.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MuscleDefaults {
    /// Maximum shortening velocity `v_max` [L_o/s] (default 12).
    pub vmax: f64,
    /// Fast-twitch fraction `FT` [-] (default 0.5).
    pub ft: f64,
    /// SEC strain at `F_o`, `U_0` [-] (Eq. 7; default 0.04).
    pub u0: f64,
}

impl Default for MuscleDefaults {
    fn default() -> Self {
        MuscleDefaults {
            vmax: 12.0,
            ft: 0.5,
            u0: 0.04,
        }
    }
}

/// `[transcription]`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TranscriptionSection {
    /// `backward_euler` (default), `midpoint` or `trapezoidal`.
    pub scheme: Scheme,
    /// Number of mesh intervals N >= 1 (default 50).
    pub intervals: i64,
}

impl Default for TranscriptionSection {
    fn default() -> Self {
        TranscriptionSection {
            scheme: Scheme::BackwardEuler,
            intervals: 50,
        }
    }
}

/// `[[phase]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseSection {
    /// Name (default: the problem name for a single phase, else `phase<i>`).
    #[serde(default)]
    pub name: Option<String>,
    /// Fixed duration [s] (a number) or free (`{ min, max, guess }`).
    pub duration: DurationSpec,
    /// Path bounds `[lower, upper]` per variable name or pattern (`*` matches any text).
    #[serde(default)]
    pub bounds: BTreeMap<String, Range>,
    /// Values (fixed) or `[lower, upper]` ranges of states at the start.
    #[serde(default)]
    pub start: BTreeMap<String, ValueOrRange>,
    /// Values or ranges of states at the end.
    #[serde(default)]
    pub end: BTreeMap<String, ValueOrRange>,
    /// Residual rows imposed at the start with all state derivatives zero.
    #[serde(default)]
    pub equilibrium: EquilibriumSection,
    /// Periodicity and symmetry maps `x_end[end_i] = sign * x_start[start_i] + offset`.
    #[serde(default)]
    pub periodic: Vec<PeriodicSection>,
    /// How this phase starts from the previous one: absent or `"states"` (every state
    /// continuous, time continuous), `"none"` (independent; its time restarts at 0), or
    /// `{ swap = ["l", "r"] }` (continuous with the two name segments exchanged). Read by
    /// `resolve` for its messages.
    #[serde(default)]
    pub link: Option<toml::Value>,
}

/// Phase duration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DurationSpec {
    /// Fixed [s].
    Fixed(f64),
    /// Free in `[min, max]` [s], starting from `guess` (default: the midpoint).
    Free {
        /// Lower bound [s].
        min: f64,
        /// Upper bound [s].
        max: f64,
        /// Initial guess [s].
        guess: Option<f64>,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FreeDuration {
    min: f64,
    max: f64,
    #[serde(default)]
    guess: Option<f64>,
}

impl<'de> Deserialize<'de> for DurationSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = DurationSpec;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a duration in seconds or a table `{ min = .., max = .., guess = .. }`")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
                Ok(DurationSpec::Fixed(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
                Ok(DurationSpec::Fixed(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
                Ok(DurationSpec::Fixed(v as f64))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
                let f = FreeDuration::deserialize(de::value::MapAccessDeserializer::new(map))?;
                Ok(DurationSpec::Free {
                    min: f.min,
                    max: f.max,
                    guess: f.guess,
                })
            }
        }
        d.deserialize_any(V)
    }
}

/// `[lower, upper]`: exactly two numbers (`-inf`/`inf` allowed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range(pub f64, pub f64);

struct Numbers(Vec<f64>);

impl<'de> Deserialize<'de> for Numbers {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Numbers;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an array of numbers")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(Numbers(v))
            }
        }
        d.deserialize_seq(V)
    }
}

fn two<E: de::Error>(v: Vec<f64>) -> Result<Range, E> {
    if v.len() != 2 {
        return Err(E::custom(format!(
            "expected `[lower, upper]` (2 numbers), found {} number{}",
            v.len(),
            if v.len() == 1 { "" } else { "s" }
        )));
    }
    Ok(Range(v[0], v[1]))
}

impl<'de> Deserialize<'de> for Range {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Range;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("`[lower, upper]` (2 numbers)")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Self::Value, A::Error> {
                let n = Numbers::deserialize(de::value::SeqAccessDeserializer::new(seq))?;
                two(n.0)
            }
        }
        d.deserialize_seq(V)
    }
}

/// A fixed value or a `[lower, upper]` range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ValueOrRange {
    /// Fixed value.
    Value(f64),
    /// Range.
    Range(Range),
}

impl<'de> Deserialize<'de> for ValueOrRange {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ValueOrRange;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number (fixed value) or `[lower, upper]` (a range)")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
                Ok(ValueOrRange::Value(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
                Ok(ValueOrRange::Value(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
                Ok(ValueOrRange::Value(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Self::Value, A::Error> {
                let n = Numbers::deserialize(de::value::SeqAccessDeserializer::new(seq))?;
                Ok(ValueOrRange::Range(two(n.0)?))
            }
        }
        d.deserialize_any(V)
    }
}

/// `true` (all), `false` (none) or a list of names.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Selection {
    /// Nothing (default).
    #[default]
    None,
    /// Everything of that kind.
    All,
    /// These names (patterns allowed).
    Names(Vec<String>),
}

impl<'de> Deserialize<'de> for Selection {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Selection;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("`true` (all), `false` (none) or a list of names")
            }
            fn visit_bool<E: de::Error>(self, v: bool) -> Result<Self::Value, E> {
                Ok(if v { Selection::All } else { Selection::None })
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<String>()? {
                    v.push(x);
                }
                Ok(Selection::Names(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[phase.equilibrium]`: which implicit-dynamics rows hold at the start with all state
/// derivatives zero.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EquilibriumSection {
    /// Fiber (contraction) equilibrium of these muscles (Eq. 41 with zero rates).
    pub fibers: Selection,
    /// Activation equilibrium (`a = e`) of these muscles (Eq. 40 with `a_dot = 0`).
    pub activations: Selection,
    /// Static equilibrium (dynamics row with zero accelerations) of these coordinates.
    pub coordinates: Selection,
}

/// One `[[phase.periodic]]` map.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeriodicSection {
    /// States at the end (names or patterns).
    pub end: Vec<String>,
    /// States at the start, one per entry of `end` (default: the same names: periodicity).
    /// A pattern's `*` takes the text the matching `end` pattern's `*` matched.
    #[serde(default)]
    pub start: Option<Vec<String>>,
    /// Sign (default 1; -1 for mirrored quantities).
    #[serde(default = "one")]
    pub sign: f64,
    /// Offset (default 0), in the state's unit.
    #[serde(default)]
    pub offset: f64,
}

fn one() -> f64 {
    1.0
}

/// Goal types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalKind {
    /// `weight * integral sum_j w_j u_j^2 dt` over controls.
    Effort,
    /// `weight * integral sum_i w_i (x_i - r_i(t))^2 dt` against a .sto or CSV file.
    TrackStates,
    /// `weight * integral (tau_k(x) - tau_ref(t))^2 dt`: muscle-generated generalized force at a
    /// coordinate against a measured torque.
    TrackTorque,
    /// `weight * integral sum_c w_c ((F_c(x) - F_ref,c(t)) / (m g))^2 dt`: ground-reaction force
    /// components (OpenSim external-loads columns) against a .sto or CSV file, in body weights.
    TrackGrf,
    /// `weight * integral sum_m E_dot_m dt` (Minetti-Alexander, Eqs. 33-34) [J], optionally per
    /// body mass [J/kg].
    MetabolicEnergy,
    /// `weight * T` [s].
    FinalTime,
}

impl GoalKind {
    /// Name as written in files.
    pub fn name(self) -> &'static str {
        match self {
            GoalKind::Effort => "effort",
            GoalKind::TrackStates => "track_states",
            GoalKind::TrackTorque => "track_torque",
            GoalKind::TrackGrf => "track_grf",
            GoalKind::MetabolicEnergy => "metabolic_energy",
            GoalKind::FinalTime => "final_time",
        }
    }
}

/// Normalization of the metabolic goal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Normalize {
    /// Joules (default).
    #[default]
    None,
    /// Joules per kilogram of model mass.
    BodyMass,
}

/// `[[goal]]`. Which keys apply depends on `type` (see the docs); others are rejected.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSection {
    /// Goal type.
    #[serde(rename = "type")]
    pub kind: GoalKind,
    /// Name in summaries (default: the type, numbered if repeated).
    #[serde(default)]
    pub name: Option<String>,
    /// Weight >= 0 (default 1).
    #[serde(default)]
    pub weight: Option<f64>,
    /// The phase it applies to (default: every phase).
    #[serde(default)]
    pub phase: Option<String>,
    /// effort: controls (names or patterns; default all).
    #[serde(default)]
    pub controls: Option<Vec<String>>,
    /// effort, track_states, track_grf: per-variable weight factors (names or patterns; default 1).
    #[serde(default)]
    pub weights: Option<BTreeMap<String, f64>>,
    /// track_grf: the ground-reaction columns to track (`ground_force_<side>_vx` / `_vy`; names
    /// or patterns; default: every such column of the model the file has).
    #[serde(default)]
    pub columns: Option<Vec<String>>,
    /// track_states, track_torque, track_grf: the data file (.sto/.mot or .csv), relative to the problem.
    #[serde(default)]
    pub file: Option<String>,
    /// track_states: states to track (names or patterns; default: every state the file has).
    #[serde(default)]
    pub states: Option<Vec<String>>,
    /// track_states, track_torque: the file's angles are in degrees (default: a .sto header's
    /// `inDegrees`, else radians).
    #[serde(default)]
    pub degrees: Option<bool>,
    /// track_torque: the coordinate whose generalized muscle force is tracked.
    #[serde(default)]
    pub coordinate: Option<String>,
    /// track_torque: the data column holding the torque [N m or N] (default `torque`).
    #[serde(default)]
    pub column: Option<String>,
    /// metabolic_energy: muscles (names or patterns; default all).
    #[serde(default)]
    pub muscles: Option<Vec<String>>,
    /// metabolic_energy: `none` (J, default) or `body_mass` (J/kg).
    #[serde(default)]
    pub normalize: Option<Normalize>,
}

/// Constraint types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConstraintKind {
    /// `min <= (q(T) - q(0)) / T <= max` for a coordinate `q` [m/s or rad/s].
    AverageSpeed,
}

/// `[[constraint]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintSection {
    /// Constraint type.
    #[serde(rename = "type")]
    pub kind: ConstraintKind,
    /// The phase (default: every phase).
    #[serde(default)]
    pub phase: Option<String>,
    /// average_speed: the coordinate (e.g. `pelvis_tx`).
    pub coordinate: String,
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
}

/// Guess types.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GuessKind {
    /// Every variable constant.
    Constant,
    /// States linear from their start to their end value (default).
    #[default]
    Linear,
    /// From a file (a previous `solution.sto`, any .sto/.mot or a CSV).
    File,
}

/// How coordinate speeds are guessed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeedGuess {
    /// `(end - start) / T` of the coordinate (default for `linear`).
    #[default]
    Average,
    /// Like any other state (values, boundary values or 0).
    Values,
}

/// How fiber lengths are guessed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FiberGuess {
    /// A fiber length the guess gives a value (`values`, `start`, `end` or a file column) keeps
    /// it; every other one is put at static equilibrium as with `Equilibrium` (default: a fiber
    /// length of 1 with a slack or overstretched tendon violates the dynamics by its whole
    /// force, the equilibrium does not).
    #[default]
    Auto,
    /// Like any other state (values, boundary values or 1).
    Values,
    /// Static fiber equilibrium (Eq. 41 with zero velocities, hilltop-muscle's
    /// `equilibrium_fiber_length`) at the guessed activation and muscle length of every node.
    Equilibrium,
}

/// `[guess]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GuessSection {
    /// `constant`, `linear` (default) or `file`.
    #[serde(rename = "type")]
    pub kind: GuessKind,
    /// Constant values per variable name or pattern (states and controls).
    pub values: BTreeMap<String, f64>,
    /// Start values of linearly varying states (default: fixed start values, `values`, 0).
    pub start: BTreeMap<String, f64>,
    /// End values of linearly varying states.
    pub end: BTreeMap<String, f64>,
    /// `average` (default) or `values`.
    pub speeds: SpeedGuess,
    /// `auto` (default), `values` or `equilibrium` (the guess is then sampled at 101 nodes).
    pub fibers: FiberGuess,
    /// type = "file": the file, relative to the problem file.
    pub file: Option<String>,
}

/// One `[[stage]]` of a continuation.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StageSection {
    /// Mesh intervals (default: `[transcription]`'s).
    pub intervals: Option<i64>,
    /// Scheme (default: `[transcription]`'s).
    pub scheme: Option<Scheme>,
    /// Solver settings that differ from `[solver]`.
    pub solver: toml::Table,
}

/// One item, or an array of items (`[phase]` or `[[phase]]`).
#[derive(Clone, Debug, PartialEq)]
pub struct OneOrMany<T>(pub Vec<T>);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for OneOrMany<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = OneOrMany<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a table or an array of tables")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
                Ok(OneOrMany(vec![T::deserialize(
                    de::value::MapAccessDeserializer::new(map),
                )?]))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<T>()? {
                    v.push(x);
                }
                Ok(OneOrMany(v))
            }
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}
