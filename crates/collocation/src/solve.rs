//! Solving a transcribed problem with hilltop-sqp.

use hilltop_sqp::{
    Diagnostics, KktResiduals, Multipliers, SqpObserver, SqpSettings, SqpSolver, SqpStats,
    SqpStatus,
};

use crate::error::CollocationError;
use crate::nlp::{CollocationNlp, NlpSizes};
use crate::problem::Ocp;
use crate::trajectory::Trajectory;
use crate::transcription::Transcription;

/// Result of [`solve`]: trajectories, parameters and how the solve went.
#[derive(Clone, Debug)]
pub struct Solution {
    /// One trajectory per phase.
    pub trajectories: Vec<Trajectory>,
    /// Static parameters `(name, value)`, in [`Ocp::parameters`] order.
    pub parameters: Vec<(String, f64)>,
    /// Objective value.
    pub objective: f64,
    /// How the solve ended (success: [`SqpStatus::is_success`]).
    pub status: SqpStatus,
    /// Scaled KKT residuals at the returned point.
    pub kkt: KktResiduals,
    /// Iterations, evaluations, timings.
    pub stats: SqpStats,
    /// Most violated constraints (by name), last QP status, message.
    pub diagnostics: Diagnostics,
    /// The transcription used.
    pub transcription: Transcription,
    /// Sizes of the NLP.
    pub sizes: NlpSizes,
    /// The raw decision vector (layout: [`crate::transcription`]).
    pub x: Vec<f64>,
    /// Constraint multipliers (hilltop-sqp convention: `L = f + lambda' c`).
    pub lambda: Vec<f64>,
}

/// Transcribes `ocp`, builds the start point from `guess` (one trajectory per phase, any mesh),
/// and solves with hilltop-sqp.
pub fn solve(
    ocp: &Ocp,
    transcription: Transcription,
    guess: &[Trajectory],
    settings: SqpSettings,
) -> Result<Solution, CollocationError> {
    solve_observed(ocp, transcription, guess, settings, None::<fn(&_) -> _>)
}

/// [`solve`] with an iteration observer (e.g. [`hilltop_sqp::IterationPrinter`]).
pub fn solve_observed<O: SqpObserver + Send + 'static>(
    ocp: &Ocp,
    transcription: Transcription,
    guess: &[Trajectory],
    settings: SqpSettings,
    observer: Option<O>,
) -> Result<Solution, CollocationError> {
    let nlp = CollocationNlp::new(ocp, transcription)?;
    let x0 = nlp.initial_guess(guess)?;
    solve_nlp(nlp, &x0, None, settings, observer)
}

/// Solves an already transcribed problem from `x0` (optionally warm-started multipliers).
pub fn solve_nlp<O: SqpObserver + Send + 'static>(
    nlp: CollocationNlp,
    x0: &[f64],
    multipliers: Option<&Multipliers>,
    settings: SqpSettings,
    observer: Option<O>,
) -> Result<Solution, CollocationError> {
    let sizes = nlp.sizes();
    let transcription = nlp.transcription();
    let mut solver =
        SqpSolver::new(nlp, settings).map_err(|e| CollocationError::Solver(e.to_string()))?;
    if let Some(o) = observer {
        solver.set_observer(o);
    }
    let sol = solver
        .solve(x0, multipliers)
        .map_err(|e| CollocationError::Solver(e.to_string()))?;
    let nlp = solver.nlp();
    let trajectories = nlp.trajectories(&sol.x);
    let parameters = nlp
        .param_names
        .iter()
        .enumerate()
        .map(|(j, n)| (n.clone(), sol.x[nlp.param_offset + j]))
        .collect();
    Ok(Solution {
        trajectories,
        parameters,
        objective: sol.objective,
        status: sol.status,
        kkt: sol.kkt,
        stats: sol.stats,
        diagnostics: sol.diagnostics,
        transcription,
        sizes,
        x: sol.x,
        lambda: sol.lambda,
    })
}
