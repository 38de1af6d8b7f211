//! Formalism choices (no numbers): which of the chapter's curves a muscle uses.

use serde::{Deserialize, Serialize};

use crate::MuscleError;

/// Series elastic component force-extension relation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum SecModel {
    /// Quadratic, zero below slack (Eqs. 6-7).
    Quadratic,
    /// Quadratic plus a linear `K_0` term, nonzero slope everywhere (Eq. 8). Default.
    #[default]
    QuadraticRegularized,
    /// Exponential (Eq. 9).
    Exponential,
}

/// CC force-length relation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ForceLengthModel {
    /// Parabola clipped at zero (Eq. 18).
    Parabolic,
    /// Gaussian (Eq. 19). Default.
    #[default]
    Gaussian,
    /// Hatze's sarcomere fit (Eq. 20).
    Hatze,
}

/// CC force-velocity relation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ForceVelocityModel {
    /// McLean et al. piecewise hyperbola/line (Eqs. 22-27).
    #[serde(rename = "mclean")]
    McLean,
    /// Hatze tanh (Eq. 30). Default.
    #[default]
    Hatze,
}

/// Activation dependence of the maximum shortening velocity: a factor `lambda(a)` on `b` during
/// shortening only (McLean FV).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ActivationScaling {
    /// No scaling (`lambda = 1`). Default.
    #[default]
    None,
    /// McLean et al. (Eq. 28): `lambda = 1 - exp(-3.82 a) + a exp(-3.82)`, rising with activation.
    /// The recommended choice when scaling is wanted.
    #[serde(rename = "mclean")]
    McLean,
    /// Umberger et al. (Eq. 29) as printed: `lambda = a^-0.3`. Note that it makes `v_max` *rise*
    /// as activation falls, opposite to the chapter's preceding sentence (and to Eq. 28).
    Umberger,
}

/// Parallel elastic component placement.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum PecModel {
    /// No PEC. Default.
    #[default]
    None,
    /// Parallel to the CC, a function of CC length (Eq. 31).
    ParallelToCc,
    /// Parallel to the whole muscle-tendon unit, a function of `L_m` (Eq. 32).
    ParallelToMuscle,
}

/// The formalism of each muscle element. `Default` is the design card's smooth choice:
/// K0-regularized quadratic SEC, Gaussian FL, Hatze FV, no activation scaling, no PEC, constant
/// optimal length, pennation as given by `pennation_opt`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MuscleModel {
    /// SEC force-extension relation.
    pub sec: SecModel,
    /// CC force-length relation.
    pub force_length: ForceLengthModel,
    /// CC force-velocity relation.
    pub force_velocity: ForceVelocityModel,
    /// Activation scaling of `b` in shortening (McLean FV only).
    pub activation_scaling: ActivationScaling,
    /// Parallel elastic component.
    pub pec: PecModel,
    /// Activation-dependent optimal length (Eq. 21).
    pub optimal_length_depends_on_activation: bool,
    /// Pennation with constant thickness (Eqs. 3-5); `false` treats the CC as parallel to the SEC
    /// whatever `pennation_opt` says.
    pub pennation: bool,
}

impl Default for MuscleModel {
    fn default() -> Self {
        MuscleModel {
            sec: SecModel::default(),
            force_length: ForceLengthModel::default(),
            force_velocity: ForceVelocityModel::default(),
            activation_scaling: ActivationScaling::default(),
            pec: PecModel::default(),
            optimal_length_depends_on_activation: false,
            pennation: true,
        }
    }
}

impl MuscleModel {
    /// Reject combinations the chapter does not define.
    pub fn validate(&self) -> Result<(), MuscleError> {
        if self.activation_scaling != ActivationScaling::None
            && self.force_velocity != ForceVelocityModel::McLean
        {
            return Err(MuscleError::InvalidModel(
                "activation_scaling (Eqs. 28-29) scales the McLean parameter b; \
                 set force_velocity = \"mclean\" or activation_scaling = \"none\"",
            ));
        }
        Ok(())
    }
}
