//! Error type of the muscle crate.

/// Everything that can go wrong in hilltop-muscle: bad parameters or model choices, and states for
/// which a forward-simulation helper has no answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MuscleError {
    /// A parameter is outside its valid range (or not finite).
    #[error("invalid muscle parameter `{field}` = {value}: expected {expected}")]
    InvalidParameter {
        /// Field name as written in [`crate::MuscleParams`] (and in TOML files).
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What a valid value looks like.
        expected: &'static str,
    },
    /// A combination of formalisms that the chapter does not define.
    #[error("invalid muscle model: {0}")]
    InvalidModel(&'static str),
    /// A state argument (activation, length, ...) is outside the domain of the model.
    #[error("invalid muscle state `{name}` = {value}: expected {expected}")]
    InvalidState {
        /// Argument name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What a valid value looks like.
        expected: &'static str,
    },
    /// Inverting the force-velocity relation failed: no CC velocity makes the CC (plus PEC) force
    /// balance the SEC force.
    #[error(
        "no contractile velocity satisfies equilibrium: {reason} (required FV = {required_fv:.6}, \
         attainable FV in ({fv_min:.6}, {fv_max:.6}))"
    )]
    NoEquilibriumVelocity {
        /// Why there is no solution.
        reason: &'static str,
        /// FV needed: CC force demanded by the SEC divided by `F_o a FL`.
        required_fv: f64,
        /// Infimum of the FV curve.
        fv_min: f64,
        /// Supremum of the FV curve.
        fv_max: f64,
    },
    /// No normalized fiber length gives static equilibrium (zero CC velocity).
    #[error("no equilibrium fiber length: {0}")]
    NoEquilibriumLength(String),
    /// The embedded parameter library is malformed (a bug in the crate's data files).
    #[error("muscle library data, line {line}: {message}")]
    LibraryData {
        /// 1-based line in the embedded CSV.
        line: usize,
        /// What was wrong.
        message: String,
    },
}
