//! The fit-file schema (`hilltop fit FILE`): plain serde structs with `deny_unknown_fields`, so
//! a typo is an error with file, line and column (see [`hilltop_problem::diag`]). Checks beyond
//! types (ranges, names, data files) happen in [`super::resolve`]. Documented key by key in
//! `docs/fit-format.md`.

use std::collections::BTreeMap;

use hilltop_muscle::MuscleModel;
use serde::Deserialize;

/// A whole fit file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitFile {
    /// Name (default: the file name without extension).
    pub name: Option<String>,
    /// The joint the muscles cross.
    #[serde(default)]
    pub joint: JointSpec,
    /// The muscles (`[[muscle]]`), at least one.
    #[serde(rename = "muscle")]
    pub muscles: Vec<MuscleSpec>,
    /// The trials (`[[trial]]`), at least one with `role = "fit"`.
    #[serde(rename = "trial")]
    pub trials: Vec<TrialSpec>,
    /// Fitted parameters keyed by name (`f_max`, or `<muscle>.f_max` with several muscles).
    #[serde(default)]
    pub parameters: BTreeMap<String, ParamSpec>,
    /// Transcription, solver and report settings.
    #[serde(default)]
    pub settings: SettingsSpec,
}

/// `[joint]`: one rotational joint.
#[derive(Clone, Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JointSpec {
    /// Name used in outputs.
    pub name: String,
    /// Joint angle `q = data angle - offset_deg` (after converting the data to degrees) [deg].
    pub offset_deg: f64,
    /// Measured torque = `torque_sign` x the muscles' torque in the direction of increasing `q`.
    pub torque_sign: f64,
}

impl Default for JointSpec {
    fn default() -> Self {
        JointSpec {
            name: "joint".into(),
            offset_deg: 0.0,
            torque_sign: 1.0,
        }
    }
}

/// `[[muscle]]`: one (possibly lumped) muscle and its moment-arm function.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleSpec {
    /// Name (states `<name>_a`, `<name>_l`).
    pub name: String,
    /// Library entry with the starting values (`hilltop curves --list-muscles`).
    pub library: Option<String>,
    /// `hilltop_muscle::MuscleParams` fields overriding the library (or the defaults).
    pub params: Option<toml::Table>,
    /// Muscle formalism (keys of `hilltop_muscle::MuscleModel`).
    pub model: Option<MuscleModel>,
    /// Moment arm polynomial `r(q) = c0 + c1 q + c2 q^2 + ...` [m, m/rad, ...], `q` in rad,
    /// with the convention `dL_m/dq = -r(q)` (positive: the muscle shortens as `q` grows and
    /// pulls toward larger `q`).
    pub moment_arm: Vec<f64>,
    /// Muscle-tendon length at `q = 0` [m] (default: `l_opt cos(pennation_opt) + l_slack` of the
    /// starting values, i.e. optimal fibers on a slack tendon at `q = 0`).
    pub length_at_zero: Option<f64>,
}

/// Unit of an angle column or value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AngleUnit {
    /// Degrees.
    Deg,
    /// Radians.
    Rad,
}

impl AngleUnit {
    /// Factor to radians.
    pub fn to_rad(self) -> f64 {
        match self {
            AngleUnit::Deg => std::f64::consts::PI / 180.0,
            AngleUnit::Rad => 1.0,
        }
    }
    /// Name as written in files.
    pub fn name(self) -> &'static str {
        match self {
            AngleUnit::Deg => "deg",
            AngleUnit::Rad => "rad",
        }
    }
}

/// Kind of trial (what the kinematics look like).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrialKind {
    /// Constant angle (an angle column, or `angle`).
    Isometric,
    /// Constant angular velocity after an optional isometric hold (angle column required).
    Isokinetic,
    /// Any prescribed motion (angle column required).
    Free,
}

/// What the trial is used for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Part of the fit.
    #[default]
    Fit,
    /// Predicted with the fitted parameters, not fitted (validation).
    Predict,
}

/// Per-trial normalization of the torque error.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Normalize {
    /// Divide by the trial's peak |measured torque| (default).
    #[default]
    Peak,
    /// Divide by the trial's RMS measured torque.
    Rms,
    /// No normalization (errors in N m).
    None,
}

/// Excitation onset: a time [s] in the data's clock, or `"detect"`.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum Onset {
    /// Time [s] (data clock).
    Time(f64),
    /// `"detect"`: where the torque first exceeds baseline + 10% of its rise.
    Word(String),
}

/// The excitation assumption of a trial.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ExcitationSpec {
    /// `level` from `onset` on, `rest` before it.
    Maximal {
        /// Onset [s] (data clock) or `"detect"`; default: the start of the (windowed) trial.
        onset: Option<Onset>,
        /// Excitation after the onset (default 1).
        level: Option<f64>,
        /// Excitation before the onset (default 0.01).
        rest: Option<f64>,
    },
    /// Excitation is a free control with an effort penalty `effort * mean(e^2)`.
    Free {
        /// Weight of the effort penalty (default 1e-3).
        effort: Option<f64>,
    },
}

/// `[[trial]]`: one measured trial.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialSpec {
    /// Name (unique).
    pub name: String,
    /// Data file (CSV with a header row, or .sto/.mot), relative to the fit file.
    pub file: String,
    /// Isometric, isokinetic or free.
    pub kind: TrialKind,
    /// Fit (default) or predict.
    #[serde(default)]
    pub role: Role,
    /// Time column (default `time`) [s].
    pub time_column: Option<String>,
    /// Torque column (default `torque`).
    pub torque_column: Option<String>,
    /// Torque unit: `N m` (default) or `N mm`.
    pub torque_unit: Option<String>,
    /// Angle column (required unless `angle` is given for an isometric trial).
    pub angle_column: Option<String>,
    /// Constant angle of an isometric trial without an angle column, in `angle_unit`.
    pub angle: Option<f64>,
    /// Unit of the angle column or value (required: `deg` or `rad`).
    pub angle_unit: AngleUnit,
    /// Data window `[t0, t1]` [s] to fit (default: the whole file).
    pub window: Option<[f64; 2]>,
    /// Alternatively a window of this length [s] centered on the torque peak.
    pub peak_window: Option<f64>,
    /// Excitation assumption (default maximal from the start).
    pub excitation: Option<ExcitationSpec>,
    /// Weight of the trial's torque error (default 1).
    pub weight: Option<f64>,
    /// Normalization of the torque error (default `peak`).
    #[serde(default)]
    pub normalize: Normalize,
}

/// `[parameters.<name>]`: one fitted parameter.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamSpec {
    /// Lower bound (required).
    pub lower: f64,
    /// Upper bound (required).
    pub upper: f64,
    /// Starting value (default: the muscle's value).
    pub start: Option<f64>,
    /// Gaussian prior `((p - mean) / sd)^2` added to the objective.
    pub prior: Option<PriorSpec>,
}

/// A Gaussian prior.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorSpec {
    /// Mean.
    pub mean: f64,
    /// Standard deviation (> 0).
    pub sd: f64,
}

/// Transcription scheme names.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SchemeSpec {
    /// Backward Euler.
    BackwardEuler,
    /// Midpoint.
    Midpoint,
    /// Trapezoidal (default).
    #[default]
    Trapezoidal,
}

/// `[settings]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SettingsSpec {
    /// Mesh intervals per trial (every trial is resampled onto `intervals + 1` nodes).
    pub intervals: usize,
    /// Transcription scheme.
    pub scheme: SchemeSpec,
    /// SQP iteration limit.
    pub max_iter: usize,
    /// SQP tolerance (scaled KKT error).
    pub tol: f64,
    /// Extra starts from perturbed starting values (0: none).
    pub multistart: usize,
    /// Relative spread of the multi-start perturbations (uniform in `[1 - s, 1 + s]`).
    pub multistart_spread: f64,
    /// Seed of the multi-start perturbations.
    pub seed: u64,
    /// Confidence level of the reported intervals.
    pub confidence: f64,
    /// |correlation| above which a pair is flagged.
    pub correlation_warning: f64,
    /// Smallest / largest eigenvalue of the scaled reduced Hessian below which a direction
    /// is flagged as (near) unidentifiable.
    pub condition_warning: f64,
}

impl Default for SettingsSpec {
    fn default() -> Self {
        SettingsSpec {
            intervals: 50,
            scheme: SchemeSpec::Trapezoidal,
            max_iter: 300,
            tol: 1e-8,
            multistart: 0,
            multistart_spread: 0.2,
            seed: 1,
            confidence: 0.95,
            correlation_warning: 0.95,
            condition_warning: 1e-8,
        }
    }
}
