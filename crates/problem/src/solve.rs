//! Solving a problem: run its continuation stages with hilltop-sqp ([`run_stages`]), and write
//! the outputs ([`write_outputs`]: solution.sto, solution.csv, SVG plots, summary.json).

use std::fs;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use hilltop_collocation::{CollocationNlp, NlpSizes, Scheme, Trajectory, Transcription};
use hilltop_sqp::{
    Diagnostics, IterationInfo, IterationPrinter, KktResiduals, SqpObserver, SqpSettings,
    SqpSolver, SqpStats, SqpStatus,
};
use serde::Serialize;

use crate::error::{Context, Result};
use crate::exit::Failure;
use crate::model::{activation_state, excitation_control, fiber_state, speed_state};
use crate::output::{Table, write_files_and_summary};
use crate::plot::{Dash, Figure, Legend, Panel, Series};
use crate::sto::{DataTable, write_trajectory};
use crate::{Diagnostic, Problem, build_guess, build_ocp};

/// Options of a run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Print the iteration table to standard error.
    pub verbose: bool,
    /// A stop request: when set (e.g. by a signal handler), the solver ends after its current
    /// iteration and the run returns the iterate, marked interrupted.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// One stage's outcome.
#[derive(Clone, Debug)]
pub struct StageResult {
    /// Scheme and mesh.
    pub transcription: Transcription,
    /// NLP sizes.
    pub sizes: NlpSizes,
    /// Solver settings used.
    pub settings: SqpSettings,
    /// Time to transcribe (patterns) and build the start point.
    pub setup_time: Duration,
    /// How it ended.
    pub status: SqpStatus,
    /// Objective.
    pub objective: f64,
    /// Objective per goal `(name, value)`.
    pub breakdown: Vec<(String, f64)>,
    /// Counters and timings of the SQP.
    pub stats: SqpStats,
    /// KKT residuals.
    pub kkt: KktResiduals,
    /// Why it stopped, worst constraints.
    pub diagnostics: Diagnostics,
    /// One trajectory per phase.
    pub trajectories: Vec<Trajectory>,
    /// Scaled KKT error of every iterate (iteration 0 first): shows the local convergence rate.
    pub kkt_history: Vec<f64>,
    /// Clarabel iterations of every SQP iteration (iteration 0 first, 0 there).
    pub qp_history: Vec<usize>,
}

/// The outcome of all stages that ran (the last one is the answer).
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Stages in order (stops after the first that fails).
    pub stages: Vec<StageResult>,
    /// Ctrl-C arrived.
    pub interrupted: bool,
}

impl RunResult {
    /// The final stage.
    pub fn last(&self) -> &StageResult {
        self.stages.last().expect("at least one stage runs")
    }
    /// Whether the final stage converged (or reached the acceptable level) and every stage ran.
    pub fn success(&self, p: &Problem) -> bool {
        !self.interrupted && self.stages.len() == p.stages.len() && self.last().status.is_success()
    }
}

/// Status name used in files (`converged`, `acceptable`, `iteration_limit`, ...).
pub fn status_name(s: &SqpStatus) -> String {
    match s {
        SqpStatus::Converged => "converged".into(),
        SqpStatus::Acceptable => "acceptable".into(),
        SqpStatus::IterationLimit => "iteration_limit".into(),
        SqpStatus::TimeLimit => "time_limit".into(),
        SqpStatus::LocallyInfeasible => "locally_infeasible".into(),
        SqpStatus::QpFailure(q) => format!("qp_failure ({q:?})"),
        SqpStatus::NumericalError => "numerical_error".into(),
        SqpStatus::LineSearchFailure => "line_search_failure".into(),
        SqpStatus::UserStop => "interrupted".into(),
        other => format!("{other:?}").to_lowercase(),
    }
}

struct Observer {
    printer: Option<IterationPrinter<std::io::Stderr>>,
    history: std::sync::Arc<std::sync::Mutex<(Vec<f64>, Vec<usize>)>>,
}

impl SqpObserver for Observer {
    fn observe(&mut self, info: &IterationInfo) -> ControlFlow<()> {
        if let Ok(mut h) = self.history.lock() {
            h.0.push(info.kkt_error);
            h.1.push(info.qp_iterations);
        }
        if let Some(p) = &mut self.printer {
            let _ = p.observe(info);
        }
        ControlFlow::Continue(())
    }
}

fn input_error(p: &Problem, what: &str, e: impl std::fmt::Display) -> Failure {
    Failure::from(Diagnostic {
        file: p.source.clone(),
        line: 0,
        column: 0,
        field: String::new(),
        message: format!("{what}: {e}"),
        source_line: None,
    })
}

/// Runs every stage of `p`, the first from `guess` (or the problem's `[guess]`), each later one
/// from the previous stage's solution. Stops early when a stage fails or Ctrl-C arrives.
pub fn run_stages(
    p: &Problem,
    guess: Option<&DataTable>,
    opts: &RunOptions,
) -> Result<RunResult, Failure> {
    let ocp = build_ocp(p);
    let mut start = build_guess(p, &ocp, guess)
        .map_err(|e| input_error(p, "the initial guess cannot be built", e))?;
    let mut stages: Vec<StageResult> = Vec::new();
    let mut interrupted = false;
    for (k, st) in p.stages.iter().enumerate() {
        if opts
            .cancel
            .as_ref()
            .is_some_and(|f| f.load(Ordering::SeqCst))
        {
            interrupted = true;
            break;
        }
        let t0 = Instant::now();
        let nlp = CollocationNlp::new(&ocp, st.transcription)
            .map_err(|e| input_error(p, "the problem cannot be transcribed", e))?;
        let x0 = nlp
            .initial_guess(&start)
            .map_err(|e| input_error(p, "the initial guess does not fit the problem", e))?;
        let sizes = nlp.sizes();
        let mut solver = SqpSolver::new(nlp, st.settings.clone())
            .map_err(|e| input_error(p, "the solver cannot be set up", e))?;
        if let Some(flag) = &opts.cancel {
            solver.set_cancel_flag(flag.clone());
        }
        if opts.verbose {
            eprintln!(
                "stage {}/{}: {} N = {} ({} variables, {} constraints, {} Jacobian and {} Hessian nonzeros)",
                k + 1,
                p.stages.len(),
                st.transcription.scheme.name(),
                st.transcription.intervals,
                sizes.variables,
                sizes.constraints,
                sizes.jacobian_nnz,
                sizes.hessian_nnz
            );
        }
        let history = std::sync::Arc::new(std::sync::Mutex::new((Vec::new(), Vec::new())));
        solver.set_observer(Observer {
            printer: opts.verbose.then(IterationPrinter::stderr),
            history: history.clone(),
        });
        let setup_time = t0.elapsed();
        let sol = solver
            .solve(&x0, None)
            .map_err(|e| input_error(p, "the solver rejected the start point", e))?;
        let breakdown = solver
            .nlp_mut()
            .objective_breakdown(&sol.x)
            .unwrap_or_default();
        let trajectories = solver.nlp().trajectories(&sol.x);
        let ok = sol.status.is_success();
        if sol.status == SqpStatus::UserStop {
            interrupted = true;
        }
        start = trajectories.clone();
        let (kkt_history, qp_history) = history
            .lock()
            .map(|mut h| std::mem::take(&mut *h))
            .unwrap_or_default();
        stages.push(StageResult {
            transcription: st.transcription,
            sizes,
            settings: st.settings.clone(),
            setup_time,
            status: sol.status,
            objective: sol.objective,
            breakdown,
            stats: sol.stats,
            kkt: sol.kkt,
            diagnostics: sol.diagnostics,
            trajectories,
            kkt_history,
            qp_history,
        });
        if !ok || interrupted {
            break;
        }
    }
    if stages.is_empty() {
        return Err(Failure::Interrupted(
            "interrupted before the first stage started".into(),
        ));
    }
    Ok(RunResult {
        stages,
        interrupted,
    })
}

/// Muscle force on the skeleton [N] per muscle at every node of `tr` (hilltop-muscle
/// `muscle_force`: SEC force plus a PEC parallel to the whole muscle), with the fiber rate taken
/// from the scheme's derivative at the nearest evaluation point.
pub fn muscle_forces(p: &Problem, tr: &Trajectory) -> Vec<Vec<f64>> {
    let body = &p.model.body;
    let nq = body.nq();
    let coords = p.model.coordinate_names();
    let idx = |n: &str| tr.state_names.iter().position(|s| s == n);
    let qi: Vec<Option<usize>> = coords.iter().map(|c| idx(c)).collect();
    let vi: Vec<Option<usize>> = coords.iter().map(|c| idx(&speed_state(c))).collect();
    let nearest_point = |t: f64| -> usize {
        let mut best = 0;
        for (c, &pt) in tr.point_time.iter().enumerate() {
            if (pt - t).abs() < (tr.point_time[best] - t).abs() {
                best = c;
            }
        }
        best
    };
    p.model
        .muscle_names()
        .iter()
        .enumerate()
        .map(|(m, name)| {
            let li = idx(&fiber_state(name));
            tr.time
                .iter()
                .enumerate()
                .map(|(k, &t)| {
                    let Some(li) = li else { return f64::NAN };
                    let x = &tr.states[k];
                    let q: Vec<f64> = (0..nq).map(|j| qi[j].map_or(0.0, |i| x[i])).collect();
                    let qd: Vec<f64> = (0..nq).map(|j| vi[j].map_or(0.0, |i| x[i])).collect();
                    let (lm, lm_dot) = body.muscle_length_velocity(m, &q, &qd);
                    let l_dot = if tr.state_derivatives.is_empty() {
                        0.0
                    } else {
                        tr.state_derivatives[nearest_point(t)][li]
                    };
                    p.model.muscles[m].muscle_force(x[li], l_dot, lm, lm_dot)
                })
                .collect()
        })
        .collect()
}

fn column(rows: &[Vec<f64>], i: usize) -> Vec<f64> {
    rows.iter().map(|r| r[i]).collect()
}

/// The node-aligned table of `solution.csv`: time, states, controls (row k holds evaluation
/// point k as in `solution.sto`), muscle forces `<muscle>_force` [N].
pub fn solution_table(p: &Problem, tr: &Trajectory, scheme: Scheme) -> Table {
    let mut t = Table::new();
    let _ = t.push("time", tr.time.clone());
    for (i, n) in tr.state_names.iter().enumerate() {
        let _ = t.push(n.clone(), column(&tr.states, i));
    }
    let rows = tr.time.len();
    for (j, n) in tr.control_names.iter().enumerate() {
        let c = column(&tr.controls, j);
        let v = (0..rows)
            .map(|k| match scheme {
                Scheme::Trapezoidal => c[k],
                _ => c[k.max(1) - 1],
            })
            .collect();
        let _ = t.push(n.clone(), v);
    }
    for (name, f) in p.model.muscle_names().iter().zip(muscle_forces(p, tr)) {
        let _ = t.push(format!("{name}_force"), f);
    }
    t
}

/// The SVG plots of one phase: `(file name, svg)`.
pub fn plots(p: &Problem, tr: &Trajectory, suffix: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let coords = p.model.coordinate_names();
    let body = &p.model.body;
    let mut panels = Vec::new();
    for (k, c) in coords.iter().enumerate() {
        let Some(v) = tr.state(c) else { continue };
        let unit = if body.coordinates()[k].rotational {
            "rad"
        } else {
            "m"
        };
        panels.push(
            Panel::new(c.clone(), "time [s]", format!("{c} [{unit}]"))
                .with(Series::new(c.clone(), tr.time.clone(), v))
                .legend(Legend::None),
        );
    }
    if !panels.is_empty() {
        let cols = panels.len().clamp(1, 3);
        out.push((
            format!("coordinates{suffix}.svg"),
            Figure::new(panels)
                .columns(cols)
                .title(format!("{}: coordinates", p.name))
                .to_svg(),
        ));
    }
    let muscles = p.model.muscle_names();
    if !muscles.is_empty() {
        let mut panels = Vec::new();
        for m in &muscles {
            let mut panel = Panel::new(m.clone(), "time [s]", "[-]")
                .y_range(0.0, 1.05)
                .legend(Legend::TopRight);
            if let Some(a) = tr.state(&activation_state(m)) {
                panel = panel.with(Series::new("activation", tr.time.clone(), a));
            }
            if let Some(e) = tr.control(&excitation_control(m)) {
                panel = panel
                    .with(Series::new("excitation", tr.point_time.clone(), e).dash(Dash::Dashed));
            }
            panels.push(panel);
        }
        let cols = panels.len().clamp(1, 3);
        out.push((
            format!("activations{suffix}.svg"),
            Figure::new(panels)
                .columns(cols)
                .title(format!("{}: activations and excitations", p.name))
                .to_svg(),
        ));
        let mut panel = Panel::new("muscle forces", "time [s]", "force [N]");
        for (m, f) in muscles.iter().zip(muscle_forces(p, tr)) {
            panel = panel.with(Series::new(m.clone(), tr.time.clone(), f));
        }
        out.push((
            format!("muscle_forces{suffix}.svg"),
            Figure::new(vec![panel])
                .title(format!("{}: muscle forces", p.name))
                .to_svg(),
        ));
    }
    out
}

#[derive(Serialize)]
struct GoalOut {
    name: String,
    #[serde(rename = "type")]
    kind: &'static str,
    weight: f64,
    value: f64,
}

#[derive(Serialize)]
struct StageOut {
    scheme: &'static str,
    intervals: usize,
    variables: usize,
    constraints: usize,
    jacobian_nonzeros: usize,
    hessian_nonzeros: usize,
    status: String,
    objective: f64,
    iterations: usize,
    qp_iterations: usize,
    max_constraint_violation: f64,
    kkt_error: f64,
    setup_s: f64,
    solve_s: f64,
    evaluation_s: f64,
    qp_s: f64,
    other_s: f64,
}

#[derive(Serialize)]
struct ViolOut {
    name: String,
    value: f64,
    lower: f64,
    upper: f64,
    violation: f64,
}

#[derive(Serialize)]
struct Timings {
    total_s: f64,
    setup_s: f64,
    solve_s: f64,
    evaluation_s: f64,
    qp_s: f64,
    other_s: f64,
}

#[derive(Serialize)]
struct Summary<'a> {
    hilltop_version: &'static str,
    problem: &'a str,
    problem_file: &'a str,
    problem_hash: String,
    description: &'a str,
    model: String,
    status: String,
    success: bool,
    interrupted: bool,
    exit_code: u8,
    message: &'a str,
    objective: f64,
    goals: Vec<GoalOut>,
    iterations: usize,
    qp_iterations: usize,
    max_constraint_violation: f64,
    kkt: KktOut,
    timings: Timings,
    transcription: TranscriptionOut,
    sizes: SizesOut,
    settings: &'a SqpSettings,
    stages: Vec<StageOut>,
    most_violated: Vec<ViolOut>,
    /// Per phase: name, duration and final time (free durations are decision variables).
    phases: Vec<PhaseTime>,
    /// Re-simulation check of the optimal controls (`crate::simulate`).
    resimulation: &'a crate::simulate::ResimulationReport,
    outputs: Vec<String>,
}

/// One phase's timing in a solution (console and summary.json `phases`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PhaseTime {
    /// Phase name.
    pub name: String,
    /// Whether the duration was free (optimized within its bounds).
    pub free_duration: bool,
    /// The bounds of a free duration \[s\].
    #[serde(skip)]
    pub bounds: Option<(f64, f64)>,
    /// Duration of the solution \[s\].
    pub duration: f64,
    /// Time of the phase's last node \[s\].
    pub final_time: f64,
}

/// Every phase's timing in the last stage's solution.
pub fn phase_times(p: &Problem, r: &RunResult) -> Vec<PhaseTime> {
    r.last()
        .trajectories
        .iter()
        .zip(&p.phases)
        .map(|(tr, ph)| {
            let t0 = tr.time.first().copied().unwrap_or(f64::NAN);
            let t1 = tr.time.last().copied().unwrap_or(f64::NAN);
            let bounds = match ph.duration {
                hilltop_collocation::Duration::Free { bounds, .. } => {
                    Some((bounds.lower, bounds.upper))
                }
                _ => None,
            };
            PhaseTime {
                name: ph.name.clone(),
                free_duration: bounds.is_some(),
                bounds,
                duration: t1 - t0,
                final_time: t1,
            }
        })
        .collect()
}

#[derive(Serialize)]
struct KktOut {
    primal: f64,
    dual: f64,
    complementarity: f64,
    overall: f64,
}

#[derive(Serialize)]
struct TranscriptionOut {
    scheme: &'static str,
    intervals: usize,
}

#[derive(Serialize)]
struct SizesOut {
    variables: usize,
    constraints: usize,
    jacobian_nonzeros: usize,
    hessian_nonzeros: usize,
}

/// Marker written into file headers and summary: `converged`, `failed` or `interrupted`.
pub fn outcome(p: &Problem, r: &RunResult) -> &'static str {
    if r.interrupted {
        "interrupted"
    } else if r.success(p) {
        "converged"
    } else {
        "failed"
    }
}

/// The exit code of a run.
pub fn exit_code(p: &Problem, r: &RunResult) -> u8 {
    if r.interrupted {
        crate::exit::INTERRUPTED
    } else if r.success(p) {
        crate::exit::SUCCESS
    } else {
        crate::exit::SOLVER_FAILED
    }
}

/// Writes into `dir` (atomically, file by file): `solution.sto` (and `solution_<phase>.sto` for
/// further phases), `solution.csv` (and per phase), `summary.json`, and the SVG plots
/// `coordinates.svg`, `activations.svg`, `muscle_forces.svg`. Returns the file names. The
/// summary's re-simulation check is computed here ([`resimulation_summary`]); callers that
/// also print it compute it once and use [`write_outputs_with`].
pub fn write_outputs(
    p: &Problem,
    r: &RunResult,
    dir: &Path,
    total: Duration,
) -> Result<Vec<String>> {
    write_outputs_with(p, r, dir, total, &resimulation_summary(p, r))
}

/// [`write_outputs`] with the re-simulation report given.
pub fn write_outputs_with(
    p: &Problem,
    r: &RunResult,
    dir: &Path,
    total: Duration,
    resimulation: &crate::simulate::ResimulationReport,
) -> Result<Vec<String>> {
    fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    let last = r.last();
    let marker = outcome(p, r);
    let scheme = last.transcription.scheme;
    let mut files: Vec<(String, String)> = Vec::new();
    for (i, tr) in last.trajectories.iter().enumerate() {
        let suffix = if i == 0 {
            String::new()
        } else {
            format!("_{}", sanitize(&tr.phase))
        };
        files.push((
            format!("solution{suffix}.sto"),
            write_trajectory(&p.name, tr, &p.labels, scheme, marker),
        ));
        files.push((
            format!("solution{suffix}.csv"),
            solution_table(p, tr, scheme).to_csv(),
        ));
        files.extend(plots(p, tr, &suffix));
    }
    let mut names: Vec<String> = files.iter().map(|(n, _)| n.clone()).collect();
    names.push("summary.json".into());
    let stages: Vec<StageOut> = r
        .stages
        .iter()
        .map(|s| StageOut {
            scheme: s.transcription.scheme.name(),
            intervals: s.transcription.intervals,
            variables: s.sizes.variables,
            constraints: s.sizes.constraints,
            jacobian_nonzeros: s.sizes.jacobian_nnz,
            hessian_nonzeros: s.sizes.hessian_nnz,
            status: status_name(&s.status),
            objective: s.objective,
            iterations: s.stats.iterations,
            qp_iterations: s.stats.qp_iterations,
            max_constraint_violation: s.kkt.constraint_violation,
            kkt_error: s.kkt.overall,
            setup_s: s.setup_time.as_secs_f64(),
            solve_s: s.stats.total_time.as_secs_f64(),
            evaluation_s: s.stats.eval_time.as_secs_f64(),
            qp_s: s.stats.qp_time.as_secs_f64(),
            other_s: s.stats.other_time().as_secs_f64(),
        })
        .collect();
    let sum = |f: &dyn Fn(&StageResult) -> f64| r.stages.iter().map(f).sum::<f64>();
    let goals = p
        .goals
        .iter()
        .map(|g| GoalOut {
            name: g.name.clone(),
            kind: g.kind.name(),
            weight: g.weight,
            value: last
                .breakdown
                .iter()
                .filter(|(n, _)| *n == g.name)
                .map(|(_, v)| v)
                .sum(),
        })
        .collect();
    let summary = Summary {
        hilltop_version: env!("CARGO_PKG_VERSION"),
        problem: &p.name,
        problem_file: &p.source,
        problem_hash: p.hash_hex(),
        description: &p.description,
        model: format!("{} ({})", p.model.origin, p.backend),
        status: if r.interrupted {
            "interrupted".into()
        } else {
            status_name(&last.status)
        },
        success: r.success(p),
        interrupted: r.interrupted,
        exit_code: exit_code(p, r),
        message: &last.diagnostics.message,
        objective: last.objective,
        goals,
        iterations: r.stages.iter().map(|s| s.stats.iterations).sum(),
        qp_iterations: r.stages.iter().map(|s| s.stats.qp_iterations).sum(),
        max_constraint_violation: last.kkt.constraint_violation,
        kkt: KktOut {
            primal: last.kkt.primal,
            dual: last.kkt.dual,
            complementarity: last.kkt.complementarity,
            overall: last.kkt.overall,
        },
        timings: Timings {
            total_s: total.as_secs_f64(),
            setup_s: sum(&|s| s.setup_time.as_secs_f64()),
            solve_s: sum(&|s| s.stats.total_time.as_secs_f64()),
            evaluation_s: sum(&|s| s.stats.eval_time.as_secs_f64()),
            qp_s: sum(&|s| s.stats.qp_time.as_secs_f64()),
            other_s: sum(&|s| s.stats.other_time().as_secs_f64()),
        },
        transcription: TranscriptionOut {
            scheme: scheme.name(),
            intervals: last.transcription.intervals,
        },
        sizes: SizesOut {
            variables: last.sizes.variables,
            constraints: last.sizes.constraints,
            jacobian_nonzeros: last.sizes.jacobian_nnz,
            hessian_nonzeros: last.sizes.hessian_nnz,
        },
        settings: &last.settings,
        stages,
        most_violated: last
            .diagnostics
            .most_violated
            .iter()
            .map(|v| ViolOut {
                name: v.name.clone(),
                value: v.value,
                lower: v.lower,
                upper: v.upper,
                violation: v.violation,
            })
            .collect(),
        phases: phase_times(p, r),
        resimulation,
        outputs: names.clone(),
    };
    write_files_and_summary(dir, &files, &summary)?;
    Ok(names)
}

fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Reads a `--guess` file (a previous `solution.sto`, any .sto/.mot, or .csv).
pub fn read_guess_file(path: &Path) -> Result<DataTable, Failure> {
    let name = path.display().to_string();
    let text = Diagnostic::read_text(path, "the guess file")?;
    let csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let table = crate::sto::parse_table(&text, csv).map_err(|(line, msg)| {
        let mut d = Diagnostic::file(&name, msg);
        d.line = line;
        d.column = usize::from(line > 0);
        Failure::from(d)
    })?;
    if table.time.len() < 2 {
        return Err(Failure::from(Diagnostic::file(
            &name,
            "expected at least 2 rows (time samples) in a guess file",
        )));
    }
    Ok(table)
}

/// The default output directory: `out/<problem name>`.
pub fn default_out_dir(p: &Problem) -> PathBuf {
    Path::new("out").join(sanitize(&p.name))
}

/// The re-simulation check of a `hilltop solve` run (first phase of the last stage, default
/// integrator settings, the problem's `[resimulation]` thresholds); skipped when the run was
/// interrupted.
pub fn resimulation_summary(p: &Problem, r: &RunResult) -> crate::simulate::ResimulationReport {
    let last = r.last();
    let settings = crate::simulate::resimulation_settings();
    let Some(tr) = last.trajectories.first() else {
        let mut rep =
            crate::simulate::ResimulationReport::new("", last.transcription.scheme, &settings);
        rep.message = "no trajectory".into();
        rep.thresholds = p.resimulation;
        return rep;
    };
    if r.interrupted {
        let mut rep = crate::simulate::ResimulationReport::new(
            &tr.phase,
            last.transcription.scheme,
            &settings,
        );
        rep.message = "the solve was interrupted".into();
        rep.thresholds = p.resimulation;
        return rep;
    }
    crate::simulate::resimulation_check(p, tr, last.transcription.scheme, &settings)
}
