//! Hilltop fit files as a library (`hilltop fit`): muscle parameters from measured joint torques (the chapter's Future
//! Directions item 2, Hasson & Caldwell 2012 style).
//!
//! - [`schema`] / [`resolve`]: the fit file (TOML) and its checks ([`load`]);
//!   [`data`]: trial data files (CSV/.sto) with located errors, windowing, resampling.
//! - [`terms`]: the optimal-control problem, one phase per trial, parameters shared.
//! - [`fit()`]: solve (Gauss-Newton SQP), optional multi-start, predictions of `predict` trials.
//! - [`stats`]: reduced-Hessian covariance, intervals, identifiability warnings.
//! - [`report`]: the output files; [`synth`]: the synthetic-data generator.
//!
//! The format and the statistics are documented in `docs/fit-format.md`.
//!
//! # Example: load a fit file, fit, read the parameters
//! ```
//! let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
//! let problem = hilltop_fit::load(&root.join("problems/fit_synthetic.toml"))?;
//! let result = hilltop_fit::fit(&problem)?;
//! assert!(result.success);
//! for p in &result.params {
//!     println!("{} = {} +- {:?} (95% interval {:?})", p.name, p.value, p.se, p.interval);
//! }
//! let f_max = result.params.iter().find(|p| p.name == "f_max").unwrap();
//! assert!((f_max.value - 4000.0).abs() < 50.0); // the synthetic data's true value [N]
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod data;
pub mod report;
pub mod resolve;
pub mod schema;
pub mod stats;
pub mod synth;
pub mod terms;

use std::sync::Arc;

use hilltop_collocation::{Bounds, CollocationNlp, Scheme, Solution, Trajectory};
use hilltop_sqp::{HessianStrategy, SqpSettings};

pub use resolve::{FitProblem, from_text, load};
use schema::Role;
use terms::{Excitation, FitModel, ParamDef, TrialMesh};

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamResult {
    /// Name.
    pub name: String,
    /// Fitted value.
    pub value: f64,
    /// Starting value.
    pub start: f64,
    /// Bounds.
    pub bounds: Bounds,
    /// Standard error (`None`: on a bound or not identifiable).
    pub se: Option<f64>,
    /// Confidence interval at the requested level.
    pub interval: Option<(f64, f64)>,
    /// On a bound at the solution.
    pub on_bound: bool,
}

/// Goodness of fit of one trial (model torque at the mesh nodes).
#[derive(Clone, Debug, PartialEq)]
pub struct TrialResult {
    /// Name.
    pub name: String,
    /// Fit or predict.
    pub role: Role,
    /// Node times in the data clock [s].
    pub time: Vec<f64>,
    /// Joint angle [rad].
    pub angle: Vec<f64>,
    /// Measured torque [N m].
    pub measured: Vec<f64>,
    /// Model torque [N m].
    pub model: Vec<f64>,
    /// RMS error [N m].
    pub rms: f64,
    /// Coefficient of determination.
    pub r2: f64,
    /// Peak |measured| [N m].
    pub peak: f64,
}

/// An identifiability warning.
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    /// `near_singular`, `high_correlation`, `on_bound`, `not_converged` or `poor_fit` (a
    /// trial's R^2 below [`POOR_R2`]).
    pub kind: &'static str,
    /// Human-readable text.
    pub message: String,
    /// The parameters involved.
    pub parameters: Vec<String>,
    /// For `near_singular`: the direction (in relative units `dp_j / p_j`), per parameter.
    pub direction: Option<Vec<f64>>,
    /// The number behind the warning (eigenvalue ratio, correlation, value).
    pub value: f64,
}

/// One run of a multi-start.
#[derive(Clone, Debug, PartialEq)]
pub struct StartResult {
    /// Starting values.
    pub start: Vec<f64>,
    /// Fitted values.
    pub values: Vec<f64>,
    /// Objective.
    pub objective: f64,
    /// Converged.
    pub success: bool,
}

/// Everything a fit produces.
#[derive(Clone, Debug)]
pub struct FitResult {
    /// Problem name.
    pub name: String,
    /// Solver status name.
    pub status: String,
    /// Converged (or acceptable).
    pub success: bool,
    /// SQP iterations (main run).
    pub iterations: usize,
    /// Objective at the solution.
    pub objective: f64,
    /// Data part of the objective (sum of scaled squared torque errors).
    pub data_objective: f64,
    /// Parameters.
    pub params: Vec<ParamResult>,
    /// Correlation matrix of the parameters (`None` entries: not available).
    pub correlation: Vec<Vec<Option<f64>>>,
    /// Eigenvalues (ascending, relative to the largest) and directions of the reduced Hessian
    /// in relative units, over the parameters not on a bound.
    pub eigen: Vec<(f64, Vec<f64>)>,
    /// Names of the parameters in `eigen`'s directions.
    pub eigen_names: Vec<String>,
    /// Residual variance of the scaled torque errors.
    pub sigma2: f64,
    /// Observations and degrees of freedom.
    pub observations: usize,
    /// `observations - free parameters`.
    pub dof: usize,
    /// Warnings.
    pub warnings: Vec<Warning>,
    /// Fitted trials.
    pub trials: Vec<TrialResult>,
    /// Predicted trials.
    pub predictions: Vec<TrialResult>,
    /// Multi-start runs (empty without multi-start).
    pub starts: Vec<StartResult>,
    /// Largest relative difference of a converged start's parameters from the main fit.
    pub start_spread: Option<f64>,
    /// Fitted muscles (starting muscles with the fitted values written in).
    pub model: FitModel,
    /// Wall time [s].
    pub seconds: f64,
    /// Why the covariance is missing, if it is.
    pub covariance_note: Option<String>,
}

/// Solver settings of a fit: Gauss-Newton (least squares), the file's tolerance and limit.
pub fn sqp_settings(p: &FitProblem) -> SqpSettings {
    SqpSettings {
        hessian: HessianStrategy::Auto,
        tol: p.settings.tol,
        max_iter: p.settings.max_iter,
        ..SqpSettings::default()
    }
}

/// Evaluation-point times of a phase (scheme dependent).
fn point_times(scheme: Scheme, times: &[f64]) -> Vec<f64> {
    match scheme {
        Scheme::Trapezoidal => times.to_vec(),
        Scheme::BackwardEuler => times[1..].to_vec(),
        Scheme::Midpoint => times.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect(),
        _ => times.to_vec(),
    }
}

/// Factor on the fiber states of a start point that satisfies every collocation row already
/// (see [`solve_run`]).
pub const GUESS_FIBER_OFFSET: f64 = 1.02;

/// Initial guess of one trial: activation by the exact Eq. 11 solution under the prescribed
/// excitation, fibers in static equilibrium (Eq. 41 with zero rates) at every node.
pub fn guess(model: &FitModel, values: &[f64], trial: &TrialMesh, scheme: Scheme) -> Trajectory {
    let times = trial.times();
    let nm = model.muscles.len();
    let mut states = vec![vec![0.0; 2 * nm]; times.len()];
    let values = &model.theta(values)[..];
    for m in 0..nm {
        let (mu, s, l0) = model.muscle(m, values);
        let mut a = trial.excitation.at(0.0).unwrap_or(0.5);
        for (k, row) in states.iter_mut().enumerate() {
            if k > 0 {
                let h = times[k] - times[k - 1];
                if let Some(e) = trial.excitation.at(times[k]) {
                    a = mu.activation_step(a, e, h);
                }
            }
            let lm = model.arms[m].length(trial.angle[k], s, l0);
            let l = mu.equilibrium_fiber_length(a, lm).unwrap_or(1.0);
            row[2 * m] = a.clamp(1e-3, 1.0);
            row[2 * m + 1] = l.clamp(0.3, 2.4);
        }
    }
    let pt = point_times(scheme, &times);
    let free = matches!(trial.excitation, Excitation::Free { .. });
    Trajectory {
        phase: trial.name.clone(),
        duration: trial.duration,
        time: times,
        state_names: model
            .names
            .iter()
            .flat_map(|n| terms::state_names(n))
            .collect(),
        states,
        control_names: if free {
            model.names.iter().map(|n| format!("{n}_e")).collect()
        } else {
            Vec::new()
        },
        controls: vec![if free { vec![0.5; nm] } else { Vec::new() }; pt.len()],
        point_time: pt,
        state_derivatives: Vec::new(),
        parameters: Vec::new(),
    }
}

struct Run {
    sol: Solution,
    nlp: CollocationNlp,
}

fn solve_run(
    p: &FitProblem,
    params: &[ParamDef],
    trials: &[TrialMesh],
    prior_weight: f64,
) -> Result<Run, String> {
    let model: Arc<FitModel> = p.model.clone();
    let ocp = terms::ocp(
        &p.name,
        &model,
        params,
        trials,
        prior_weight,
        p.transcription.scheme,
    );
    let start: Vec<f64> = params.iter().map(|d| d.start).collect();
    let guesses: Vec<Trajectory> = trials
        .iter()
        .map(|t| guess(&model, &start, t, p.transcription.scheme))
        .collect();
    let nlp = CollocationNlp::new(&ocp, p.transcription).map_err(|e| e.to_string())?;
    let mut nlp = nlp;
    let mut x0 = nlp.initial_guess(&guesses).map_err(|e| e.to_string())?;
    // From a start that already satisfies every row (static trials: the equilibrium guess is
    // exact) hilltop-sqp's l1-merit line search stalls along the curved constraint manifold
    // (steps of 1e-5 for hundreds of iterations on the plantar-flexor fit). Fibers 2% off
    // equilibrium let the first full step through; the fit then converges in a few steps.
    let mut c = vec![0.0; hilltop_sqp::Nlp::num_constraints(&nlp)];
    hilltop_sqp::Nlp::constraints(&mut nlp, &x0, &mut c).map_err(|e| e.0)?;
    if c.iter().all(|v| v.abs() < 1e-8) {
        for i in 0..trials.len() {
            let lay = nlp.layout(i).clone();
            for k in 0..lay.num_nodes() {
                for m in 0..model.muscles.len() {
                    x0[lay.state(k, 2 * m + 1)] *= GUESS_FIBER_OFFSET;
                }
            }
        }
    }
    // HILLTOP_FIT_TRACE=1 prints the SQP iterations (diagnosing a fit that does not converge)
    let printer =
        std::env::var_os("HILLTOP_FIT_TRACE").map(|_| hilltop_sqp::IterationPrinter::stderr());
    let sol = hilltop_collocation::solve_nlp(nlp, &x0, None, sqp_settings(p), printer)
        .map_err(|e| e.to_string())?;
    let nlp = CollocationNlp::new(&ocp, p.transcription).map_err(|e| e.to_string())?;
    Ok(Run { sol, nlp })
}

/// Model torque of every trial at its nodes, from a solution.
fn trial_results(
    model: &FitModel,
    values: &[f64],
    trials: &[TrialMesh],
    sol: &Solution,
    role: Role,
) -> Vec<TrialResult> {
    let nm = model.muscles.len();
    let theta = model.theta(values);
    trials
        .iter()
        .zip(&sol.trajectories)
        .map(|(t, tr)| {
            let model_tau: Vec<f64> = tr
                .states
                .iter()
                .zip(&t.angle)
                .map(|(x, &q)| {
                    let l: Vec<f64> = (0..nm).map(|m| x[2 * m + 1]).collect();
                    model.torque(q, &l, &theta)
                })
                .collect();
            goodness(t, model_tau, role)
        })
        .collect()
}

/// Per-trial R^2 below which `fit` warns (`poor_fit`): the model explains less than half of the
/// trial's torque variance (below 0: worse than the trial's mean torque).
pub const POOR_R2: f64 = 0.5;

/// A `poor_fit` warning naming each trial whose R^2 is below [`POOR_R2`].
fn poor_fit_warnings<'a>(trials: impl Iterator<Item = &'a TrialResult>) -> Vec<Warning> {
    trials
        .filter(|t| t.r2 < POOR_R2)
        .map(|t| Warning {
            kind: "poor_fit",
            message: format!(
                "{} trial `{}`: R^2 = {:.4} < {POOR_R2}{}",
                if t.role == Role::Fit {
                    "fitted"
                } else {
                    "predicted"
                },
                t.name,
                t.r2,
                if t.r2 < 0.0 {
                    ": the model is worse than the trial's mean torque"
                } else {
                    ": the model explains less than half of the torque variance"
                }
            ),
            parameters: Vec::new(),
            direction: None,
            value: t.r2,
        })
        .collect()
}

/// RMS and R^2 of a trial.
pub fn goodness(t: &TrialMesh, model_tau: Vec<f64>, role: Role) -> TrialResult {
    let n = t.torque.len() as f64;
    let mean = t.torque.iter().sum::<f64>() / n;
    let ss_res: f64 = t
        .torque
        .iter()
        .zip(&model_tau)
        .map(|(a, b)| (a - b) * (a - b))
        .sum();
    let ss_tot: f64 = t.torque.iter().map(|a| (a - mean) * (a - mean)).sum();
    TrialResult {
        name: t.name.clone(),
        role,
        time: t.times().iter().map(|s| s + t.t0).collect(),
        angle: t.angle.clone(),
        measured: t.torque.clone(),
        rms: (ss_res / n).sqrt(),
        r2: if ss_tot > 0.0 {
            1.0 - ss_res / ss_tot
        } else {
            f64::NAN
        },
        peak: t.torque.iter().fold(0.0f64, |m, v| m.max(v.abs())),
        model: model_tau,
    }
}

/// A small deterministic RNG (SplitMix64) for multi-starts and synthetic noise.
#[derive(Clone, Debug)]
pub struct SplitMix(pub u64);

impl SplitMix {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// Why a fit could not run (its problem cannot be transcribed, or the solver refuses the start).
/// A fit that runs but does not converge is a [`FitResult`] with `success == false`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// The message says what failed.
    #[error("{0}")]
    Solve(String),
}

impl From<String> for FitError {
    fn from(message: String) -> Self {
        FitError::Solve(message)
    }
}

/// Runs the fit: solve (twice when priors are given: first without them to estimate the noise
/// variance that weights them), covariance and warnings, multi-start, predictions.
/// The covariance note when a trial's KKT block is singular (`stats::reduced_hessian`'s
/// error `e`): a hint at a free excitation only where some trial has one.
pub fn singular_kkt_note(e: &str, trials: &[TrialMesh]) -> String {
    let hint = if trials
        .iter()
        .any(|t| matches!(t.excitation, Excitation::Free { .. }))
    {
        " (free excitation without effort penalty?)"
    } else {
        ""
    };
    format!("{e}{hint}")
}

pub fn fit(p: &FitProblem) -> Result<FitResult, FitError> {
    let t0 = std::time::Instant::now();
    let has_priors = p.params.iter().any(|d| d.prior.is_some());
    let nfit = p.trials.len();
    let npts = match p.transcription.scheme {
        Scheme::Trapezoidal => p.transcription.intervals + 1,
        _ => p.transcription.intervals,
    };
    let observations = nfit * npts;
    let data_part = |run: &mut Run| -> Result<f64, String> {
        let b = run.nlp.objective_breakdown(&run.sol.x).map_err(|e| e.0)?;
        Ok(b.iter()
            .filter(|(l, _)| l.starts_with("torque error"))
            .map(|x| x.1)
            .sum())
    };
    let mut run = solve_run(p, &p.params, &p.trials, 0.0)?;
    let mut prior_weight = 0.0;
    if has_priors {
        let f = data_part(&mut run)?;
        prior_weight = f / (observations.saturating_sub(p.params.len())).max(1) as f64;
        let warm: Vec<ParamDef> = p
            .params
            .iter()
            .zip(&run.sol.parameters)
            .zip(&p.model.scales)
            .map(|((d, (_, v)), s)| ParamDef {
                start: *v * s,
                ..d.clone()
            })
            .collect();
        let mut r2 = solve_run(p, &warm, &p.trials, prior_weight)?;
        r2.sol.stats.iterations += run.sol.stats.iterations;
        run = r2;
    }
    let values: Vec<f64> = run
        .sol
        .parameters
        .iter()
        .zip(&p.model.scales)
        .map(|(x, s)| x.1 * s)
        .collect();
    let success = run.sol.status.is_success();
    let data_objective = data_part(&mut run)?;
    let np = p.params.len();
    let on_bound: Vec<bool> = p
        .params
        .iter()
        .zip(&values)
        .map(|(d, &v)| stats::at_bound(d.bounds.lower, d.bounds.upper, v))
        .collect();
    let free: Vec<bool> = on_bound.iter().map(|b| !b).collect();
    let nfree = free.iter().filter(|f| **f).count();
    let dof = observations.saturating_sub(nfree).max(1);
    let sigma2 = data_objective / dof as f64;
    let free_idx: Vec<usize> = (0..np).filter(|&j| free[j]).collect();
    let mut warnings = Vec::new();
    let mut se = vec![None; np];
    let mut correlation = vec![vec![None; np]; np];
    let mut eigen = Vec::new();
    let mut covariance_note = None;
    if !success {
        warnings.push(Warning {
            kind: "not_converged",
            message: format!(
                "the solver stopped without converging ({:?}): the values and intervals \
                 below are not a fit",
                run.sol.status
            ),
            parameters: Vec::new(),
            direction: None,
            value: f64::NAN,
        });
    }
    // An iterate that never converged says nothing about where the data put a parameter.
    for (j, d) in p.params.iter().enumerate() {
        if success && on_bound[j] {
            warnings.push(Warning {
                kind: "on_bound",
                message: format!(
                    "`{}` = {} is on its bound [{}, {}]: the data push it further; no \
                     interval (the bound, not the data, determines it)",
                    d.name,
                    report::num(values[j]),
                    d.bounds.lower,
                    d.bounds.upper
                ),
                parameters: vec![d.name.clone()],
                direction: None,
                value: values[j],
            });
        }
    }
    let mut z = 0.0;
    if nfree > 0 {
        match stats::reduced_hessian(&mut run.nlp, &run.sol.x, &free, nfit) {
            Err(e) => covariance_note = Some(singular_kkt_note(&e, &p.trials)),
            Ok(s) => {
                // relative units: S_rel = D S D with D = |p| (or the bound range near zero)
                let scale: Vec<f64> = free_idx
                    .iter()
                    .map(|&j| {
                        let d = &p.params[j];
                        let r = 1e-3 * (d.bounds.upper - d.bounds.lower);
                        values[j].abs().max(r) / p.model.scales[j]
                    })
                    .collect();
                let unit: Vec<f64> = free_idx.iter().map(|&j| p.model.scales[j]).collect();
                let srel: Vec<Vec<f64>> = (0..nfree)
                    .map(|a| (0..nfree).map(|b| s[a][b] * scale[a] * scale[b]).collect())
                    .collect();
                let eig = stats::symmetric_eigen(&srel);
                let lmax = eig.last().map_or(1.0, |e| e.0).max(1e-300);
                eigen = eig.iter().map(|(l, v)| (l / lmax, v.clone())).collect();
                for (l, v) in &eigen {
                    if *l < p.settings.condition_warning {
                        let names: Vec<String> = v
                            .iter()
                            .enumerate()
                            .filter(|(_, c)| c.abs() >= 0.1)
                            .map(|(k, _)| p.params[free_idx[k]].name.clone())
                            .collect();
                        let dir: Vec<String> = v
                            .iter()
                            .enumerate()
                            .map(|(k, c)| format!("{:+.3} {}", c, p.params[free_idx[k]].name))
                            .collect();
                        warnings.push(Warning {
                            kind: "near_singular",
                            message: format!(
                                "not identifiable: the reduced Hessian is (near) singular \
                                 (eigenvalue {:.1e} of the largest) along dp/p = [{}]; the \
                                 data cannot separate {}",
                                l,
                                dir.join(", "),
                                names.join(" and ")
                            ),
                            parameters: names,
                            direction: Some(v.clone()),
                            value: *l,
                        });
                    }
                }
                match stats::spd_inverse(&srel, 1e-13) {
                    None => {
                        covariance_note = Some(
                            "the reduced Hessian is singular: no standard errors (see the \
                             near_singular warning)"
                                .into(),
                        )
                    }
                    Some(inv) => {
                        z = stats::t_quantile(p.settings.confidence, dof as f64);
                        let cov = |a: usize, b: usize| {
                            2.0 * sigma2 * inv[a][b] * scale[a] * scale[b] * unit[a] * unit[b]
                        };
                        for (a, &ja) in free_idx.iter().enumerate() {
                            se[ja] = Some(cov(a, a).sqrt());
                            for (b, &jb) in free_idx.iter().enumerate() {
                                correlation[ja][jb] =
                                    Some(cov(a, b) / (cov(a, a) * cov(b, b)).sqrt());
                            }
                        }
                        for (a, &ja) in free_idx.iter().enumerate() {
                            for &jb in free_idx.iter().skip(a + 1) {
                                let r = correlation[ja][jb].unwrap_or(0.0);
                                if r.abs() > p.settings.correlation_warning {
                                    warnings.push(Warning {
                                        kind: "high_correlation",
                                        message: format!(
                                            "`{}` and `{}` are correlated ({:+.3}): the data \
                                             determine mainly a combination of the two",
                                            p.params[ja].name, p.params[jb].name, r
                                        ),
                                        parameters: vec![
                                            p.params[ja].name.clone(),
                                            p.params[jb].name.clone(),
                                        ],
                                        direction: None,
                                        value: r,
                                    });
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    let params: Vec<ParamResult> = p
        .params
        .iter()
        .enumerate()
        .map(|(j, d)| ParamResult {
            name: d.name.clone(),
            value: values[j],
            start: d.start,
            bounds: d.bounds,
            se: se[j],
            interval: se[j].map(|s| (values[j] - z * s, values[j] + z * s)),
            on_bound: on_bound[j],
        })
        .collect();
    let fitted = p.model.with_values(&values);
    let trials = trial_results(&p.model, &values, &p.trials, &run.sol, Role::Fit);
    // multi-start
    let mut starts = Vec::new();
    let mut rng = SplitMix(p.settings.seed);
    for _ in 0..p.settings.multistart {
        let defs: Vec<ParamDef> = p
            .params
            .iter()
            .map(|d| {
                let f = 1.0 + p.settings.multistart_spread * (2.0 * rng.uniform() - 1.0);
                ParamDef {
                    start: d.bounds.clamp(d.start * f),
                    ..d.clone()
                }
            })
            .collect();
        let r = solve_run(p, &defs, &p.trials, prior_weight)?;
        starts.push(StartResult {
            start: defs.iter().map(|d| d.start).collect(),
            values: r
                .sol
                .parameters
                .iter()
                .zip(&p.model.scales)
                .map(|(x, s)| x.1 * s)
                .collect(),
            objective: r.sol.objective,
            success: r.sol.status.is_success(),
        });
    }
    let start_spread = (!starts.is_empty()).then(|| {
        starts
            .iter()
            .filter(|s| s.success)
            .flat_map(|s| {
                s.values
                    .iter()
                    .zip(&values)
                    .map(|(a, b)| ((a - b) / b.abs().max(1e-12)).abs())
            })
            .fold(0.0f64, f64::max)
    });
    // predictions with the fitted values held fixed
    let predictions = if p.predict.is_empty() {
        Vec::new()
    } else {
        let fixed: Vec<ParamDef> = p
            .params
            .iter()
            .zip(&values)
            .map(|(d, &v)| ParamDef {
                bounds: Bounds::fixed(v),
                start: v,
                prior: None,
                ..d.clone()
            })
            .collect();
        let r = solve_run(p, &fixed, &p.predict, 0.0)?;
        if !r.sol.status.is_success() {
            warnings.push(Warning {
                kind: "not_converged",
                message: format!(
                    "the prediction of the `predict` trials did not converge ({:?})",
                    r.sol.status
                ),
                parameters: Vec::new(),
                direction: None,
                value: f64::NAN,
            });
        }
        trial_results(&p.model, &values, &p.predict, &r.sol, Role::Predict)
    };
    warnings.extend(poor_fit_warnings(trials.iter().chain(&predictions)));
    Ok(FitResult {
        name: p.name.clone(),
        status: format!("{:?}", run.sol.status),
        success,
        iterations: run.sol.stats.iterations,
        objective: run.sol.objective,
        data_objective,
        params,
        correlation,
        eigen,
        eigen_names: free_idx.iter().map(|&j| p.params[j].name.clone()).collect(),
        sigma2,
        observations,
        dof,
        warnings,
        trials,
        predictions,
        starts,
        start_spread,
        model: fitted,
        seconds: t0.elapsed().as_secs_f64(),
        covariance_note,
    })
}
