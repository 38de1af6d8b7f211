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

use crate::error::Result;
use crate::exit::Failure;
use crate::model::{activation_state, excitation_control, fiber_state, speed_state};
use crate::output::{Table, write_files_and_summary};
use crate::plot::{Dash, Figure, Legend, Panel, Series};
use crate::sto::{DataTable, write_trajectory_with};
use crate::{Diagnostic, Problem, build_ocp};

/// Options of a run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Print the iteration table to standard error.
    pub verbose: bool,
    /// A stop request: when set (e.g. by a signal handler), the solver ends after its current
    /// iteration and the run returns the iterate, marked interrupted.
    pub cancel: Option<Arc<AtomicBool>>,
    /// Refuse (bad input) a problem whose estimated memory exceeds this, before anything
    /// large is allocated ([`crate::memory::check_limit`]); `None`: no check.
    pub memory_limit: Option<crate::memory::MemoryLimit>,
    /// Continue an earlier run exactly ([`read_resume`]): its stage, every variable and the
    /// multipliers as saved in its `resume.bin`; stages before it are skipped.
    pub resume: Option<Arc<Resume>>,
}

/// An earlier run's last iterate as saved in `resume.bin` by [`write_outputs`]: the NLP vector
/// `x` (every state, control, parameter and free final time of every phase, in the NLP's
/// order), its constraint and bound multipliers, the stage it belongs to and what identifies
/// that stage's NLP (sizes, a hash of its structure).
#[derive(Clone, Debug, PartialEq)]
pub struct Resume {
    /// The file it came from (for messages).
    pub file: String,
    /// Stage index (0-based) the iterate belongs to.
    pub stage: usize,
    /// Stages of the run that wrote it.
    pub stages: usize,
    /// Scheme name and intervals of that stage.
    pub scheme: String,
    /// Intervals of that stage.
    pub intervals: usize,
    /// Variables, constraints, Jacobian and Hessian nonzeros of that stage's NLP.
    pub sizes: [usize; 4],
    /// [`structure_hash`] of that stage's NLP.
    pub structure_hash: u64,
    /// Status of the run that wrote it.
    pub status: String,
    /// The NLP vector.
    pub x: Vec<f64>,
    /// Constraint multipliers (hilltop-sqp's convention).
    pub lambda: Vec<f64>,
    /// Variable-bound multipliers.
    pub bound_multipliers: Vec<f64>,
}

/// First line of `resume.bin`.
pub const RESUME_MAGIC: &str = "hilltop-resume 1";

/// FNV-1a (64 bit) over the NLP's structure: sizes, Jacobian and Hessian patterns, and every
/// variable and row name; a problem whose NLP differs in any of these cannot take a saved
/// iterate.
pub fn structure_hash(nlp: &CollocationNlp) -> u64 {
    use hilltop_sqp::Nlp;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    let (n, m) = (nlp.num_variables(), nlp.num_constraints());
    eat(&(n as u64).to_le_bytes());
    eat(&(m as u64).to_le_bytes());
    for pat in [nlp.jacobian_pattern(), nlp.hessian_pattern()] {
        for v in pat.colptr.iter().chain(&pat.rowval) {
            eat(&(*v as u64).to_le_bytes());
        }
    }
    for j in 0..n {
        eat(nlp.variable_name(j).as_bytes());
        eat(b"\n");
    }
    for i in 0..m {
        eat(nlp.constraint_name(i).as_bytes());
        eat(b"\n");
    }
    h
}

#[derive(Serialize, serde::Deserialize)]
struct ResumeHeader {
    problem: String,
    stage: usize,
    stages: usize,
    scheme: String,
    intervals: usize,
    variables: usize,
    constraints: usize,
    jacobian_nonzeros: usize,
    hessian_nonzeros: usize,
    structure_hash: String,
    status: String,
}

/// The bytes of `resume.bin` for the last stage of `r`: the line [`RESUME_MAGIC`], one line of
/// JSON (the header: stage, sizes, structure hash, status), then `x`, `lambda` and the bound
/// multipliers as little-endian f64 (exact).
pub fn resume_bytes(p: &Problem, r: &RunResult) -> Vec<u8> {
    let last = r.last();
    let header = ResumeHeader {
        problem: p.name.clone(),
        stage: r.first_stage + r.stages.len() - 1,
        stages: p.stages.len(),
        scheme: last.transcription.scheme.name().to_string(),
        intervals: last.transcription.intervals,
        variables: last.sizes.variables,
        constraints: last.sizes.constraints,
        jacobian_nonzeros: last.sizes.jacobian_nnz,
        hessian_nonzeros: last.sizes.hessian_nnz,
        structure_hash: format!("{:016x}", last.structure_hash),
        status: outcome(p, r).to_string(),
    };
    let mut out = format!(
        "{RESUME_MAGIC}\n{}\n",
        serde_json::to_string(&header).unwrap_or_default()
    )
    .into_bytes();
    for v in last
        .x
        .iter()
        .chain(&last.lambda)
        .chain(&last.bound_multipliers)
    {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Reads `DIR/resume.bin` (written by every solve). Errors name the file and what is wrong.
pub fn read_resume(dir: &Path) -> Result<Resume, Failure> {
    let path = dir.join("resume.bin");
    let file = path.display().to_string();
    let bad = |msg: String| Failure::from(Diagnostic::file(&file, msg));
    let bytes = fs::read(&path).map_err(|e| {
        bad(if e.kind() == std::io::ErrorKind::NotFound {
            "cannot read the resume file: no such file (a folder written by `hilltop solve` \
             holds one)"
                .into()
        } else {
            format!("cannot read the resume file: {e}")
        })
    })?;
    let mut lines = bytes.splitn(3, |&b| b == b'\n');
    let (Some(magic), Some(head), Some(data)) = (lines.next(), lines.next(), lines.next()) else {
        return Err(bad(
            "expected a Hilltop resume file (a header and the data)".into(),
        ));
    };
    if magic != RESUME_MAGIC.as_bytes() {
        return Err(bad(format!(
            "expected the first line `{RESUME_MAGIC}` of a Hilltop resume file"
        )));
    }
    let h: ResumeHeader = serde_json::from_slice(head)
        .map_err(|e| bad(format!("line 2: the header is not valid: {e}")))?;
    let (n, m) = (h.variables, h.constraints);
    let count = 2 * n + m;
    if data.len() != 8 * count {
        return Err(bad(format!(
            "expected {count} numbers ({n} variables, {m} multipliers, {n} bound multipliers) \
             after the header, found {} bytes",
            data.len()
        )));
    }
    let vals: Vec<f64> = data
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    if let Some(k) = vals.iter().position(|v| !v.is_finite()) {
        return Err(bad(format!("number {k} after the header is {}", vals[k])));
    }
    let structure_hash = u64::from_str_radix(&h.structure_hash, 16).map_err(|_| {
        bad(format!(
            "line 2: `structure_hash` `{}` is not 16 hex digits",
            h.structure_hash
        ))
    })?;
    Ok(Resume {
        file,
        stage: h.stage,
        stages: h.stages,
        scheme: h.scheme,
        intervals: h.intervals,
        sizes: [n, m, h.jacobian_nonzeros, h.hessian_nonzeros],
        structure_hash,
        status: h.status,
        x: vals[..n].to_vec(),
        lambda: vals[n..n + m].to_vec(),
        bound_multipliers: vals[n + m..].to_vec(),
    })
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
    /// The final NLP vector.
    pub x: Vec<f64>,
    /// Its constraint multipliers.
    pub lambda: Vec<f64>,
    /// Its variable-bound multipliers.
    pub bound_multipliers: Vec<f64>,
    /// [`structure_hash`] of this stage's NLP.
    pub structure_hash: u64,
}

/// The outcome of all stages that ran (the last one is the answer).
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Stages in order (stops after the first that fails).
    pub stages: Vec<StageResult>,
    /// Index of the first stage in `stages` (0, or the stage a resumed run started at).
    pub first_stage: usize,
    /// Which variables of the first stage's start came from a guess table (`None`: no table).
    pub guess_sources: Option<crate::GuessSources>,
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
        !self.interrupted
            && self.first_stage + self.stages.len() == p.stages.len()
            && self.last().status.is_success()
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
    if let Some(limit) = &opts.memory_limit {
        crate::memory::check_limit(p, &ocp, limit)?;
    }
    let cancelled = || {
        opts.cancel
            .as_ref()
            .is_some_and(|f| f.load(Ordering::SeqCst))
    };
    let resume = opts.resume.as_deref();
    // A resumed stage starts from the saved iterate; later stages from the previous solution.
    let (mut start, guess_sources) = if resume.is_some() {
        (Vec::new(), None)
    } else {
        crate::build_guess_sources(p, &ocp, guess)
            .map_err(|e| input_error(p, "the initial guess cannot be built", e))?
    };
    let mut stages: Vec<StageResult> = Vec::new();
    let mut interrupted = false;
    if let Some(rs) = resume
        && (rs.stages != p.stages.len() || rs.stage >= p.stages.len())
    {
        return Err(Failure::from(Diagnostic::file(
            &rs.file,
            format!(
                "saved at stage {}/{}, but this problem has {} stages; resume only with the \
                 problem file that wrote it",
                rs.stage + 1,
                rs.stages,
                p.stages.len()
            ),
        )));
    }
    let first_stage = resume.map_or(0, |r| r.stage);
    for (k, st) in p.stages.iter().enumerate().skip(first_stage) {
        if cancelled() {
            interrupted = true;
            break;
        }
        let t0 = Instant::now();
        let nlp = match CollocationNlp::new_cancellable(&ocp, st.transcription, opts.cancel.clone())
        {
            Ok(nlp) => nlp,
            Err(hilltop_collocation::CollocationError::Cancelled) => {
                if stages.is_empty() {
                    return Err(Failure::Interrupted(format!(
                        "interrupted during setup (transcribing stage {}/{}), before the first \
                         iterate existed; nothing was written",
                        k + 1,
                        p.stages.len()
                    )));
                }
                interrupted = true;
                break;
            }
            Err(e) => return Err(input_error(p, "the problem cannot be transcribed", e)),
        };
        let sizes = nlp.sizes();
        let structure = structure_hash(&nlp);
        let resumed = resume.filter(|r| r.stage == k);
        let x0 = match resumed {
            Some(rs) => {
                let have = [
                    sizes.variables,
                    sizes.constraints,
                    sizes.jacobian_nnz,
                    sizes.hessian_nnz,
                ];
                if have != rs.sizes
                    || structure != rs.structure_hash
                    || st.transcription.intervals != rs.intervals
                    || st.transcription.scheme.name() != rs.scheme
                {
                    return Err(Failure::from(Diagnostic::file(
                        &rs.file,
                        format!(
                            "saved for a different NLP: stage {}/{} {} N = {} with {} variables, \
                             {} constraints, {} Jacobian and {} Hessian nonzeros, structure \
                             {:016x}; this problem's stage is {} N = {} with {} variables, {} \
                             constraints, {} Jacobian and {} Hessian nonzeros, structure \
                             {structure:016x}; resume only with the problem file that wrote it",
                            rs.stage + 1,
                            rs.stages,
                            rs.scheme,
                            rs.intervals,
                            rs.sizes[0],
                            rs.sizes[1],
                            rs.sizes[2],
                            rs.sizes[3],
                            rs.structure_hash,
                            st.transcription.scheme.name(),
                            st.transcription.intervals,
                            have[0],
                            have[1],
                            have[2],
                            have[3]
                        ),
                    )));
                }
                rs.x.clone()
            }
            None => nlp
                .initial_guess(&start)
                .map_err(|e| input_error(p, "the initial guess does not fit the problem", e))?,
        };
        let multipliers = resumed.map(|rs| hilltop_sqp::Multipliers {
            lambda: rs.lambda.clone(),
            bound_multipliers: rs.bound_multipliers.clone(),
        });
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
            .solve(&x0, multipliers.as_ref())
            .map_err(|e| input_error(p, "the solver rejected the start point", e))?;
        let breakdown = solver
            .nlp_mut()
            .objective_breakdown(&sol.x)
            .unwrap_or_default();
        let trajectories = solver.nlp().trajectories(&sol.x);
        let ok = sol.status.is_success();
        // Stopped by the flag: in a QP, between iterations, or an evaluation aborted by it.
        if sol.status == SqpStatus::UserStop || cancelled() {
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
            x: sol.x,
            lambda: sol.lambda,
            bound_multipliers: sol.bound_multipliers,
            structure_hash: structure,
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
        first_stage,
        guess_sources,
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
/// point k as in `solution.sto`), muscle forces `<muscle>_force` [N], then the ground
/// reactions `grf` ([`crate::grf::table`] of `tr`).
pub fn solution_table(
    p: &Problem,
    tr: &Trajectory,
    scheme: Scheme,
    grf: &[(String, Vec<f64>)],
) -> Table {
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
    for (label, v) in grf {
        let _ = t.push(label.clone(), v.clone());
    }
    t
}

/// The reference of the first `track_states` goal that tracks state `state`.
fn tracked_reference(p: &Problem, state: usize) -> Option<&crate::terms::Reference> {
    p.goals.iter().find_map(|g| match &g.detail {
        crate::GoalDetail::TrackStates { items } => items
            .iter()
            .find(|it| it.state == state)
            .map(|it| &it.reference),
        _ => None,
    })
}

/// `grf.svg`: per contact group one panel of the ground-reaction force components `F_x`,
/// `F_y` \[N\] at the nodes, with the reference's (dashed) when the problem has one; `None`
/// for a model without contacts. `table` is [`crate::grf::table`] of `tr`.
pub fn grf_plot(p: &Problem, tr: &Trajectory, table: &[(String, Vec<f64>)]) -> Option<String> {
    let groups = p.model.body.contact_groups();
    if groups.is_empty() {
        return None;
    }
    let t_end = tr.time.last().copied().unwrap_or(1.0);
    let mut panels = Vec::new();
    for g in &groups {
        let mut panel = Panel::new(
            match &p.grf_reference {
                Some(r) => format!(
                    "ground reaction {} (dashed: {})",
                    g.name,
                    short_name(&r.file)
                ),
                None => format!("ground reaction {}", g.name),
            },
            "time [s]",
            "force [N]",
        )
        .x_range(tr.time.first().copied().unwrap_or(0.0), t_end);
        for (k, comp) in ["vx", "vy"].iter().enumerate() {
            let label = format!("ground_force_{}_{comp}", g.name);
            let color = crate::plot::PALETTE[k];
            if let Some((_, v)) = table.iter().find(|(l, _)| *l == label) {
                panel = panel.with(
                    Series::new(format!("F_{}", &comp[1..]), tr.time.clone(), v.clone())
                        .color(color),
                );
            }
            if let Some(r) = &p.grf_reference
                && let Some(v) = r.table.column(&label)
            {
                panel = panel.with(
                    Series::new(
                        format!("F_{} reference", &comp[1..]),
                        r.table.time.clone(),
                        v.to_vec(),
                    )
                    .color(color)
                    .dash(Dash::Dashed),
                );
            }
        }
        panels.push(panel);
    }
    let cols = panels.len().min(2);
    Some(
        Figure::new(panels)
            .columns(cols)
            .title(format!("{}: ground reaction forces", p.name))
            .to_svg(),
    )
}

/// The file name of a path as written in a problem file.
fn short_name(f: &str) -> &str {
    f.rsplit(['/', '\\']).next().unwrap_or(f)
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
        let reference = p
            .dynamics
            .state(c)
            .ok()
            .and_then(|i| tracked_reference(p, i));
        let mut panel = Panel::new(c.clone(), "time [s]", format!("{c} [{unit}]"))
            .with(Series::new("solution", tr.time.clone(), v).color(crate::plot::PALETTE[0]));
        match reference {
            Some(r) => {
                let t0 = tr.time.first().copied().unwrap_or(0.0);
                let t1 = tr.time.last().copied().unwrap_or(1.0);
                panel = panel
                    .with(
                        Series::new("reference", r.times.to_vec(), r.values.to_vec())
                            .color(crate::plot::PALETTE[0])
                            .dash(Dash::Dashed),
                    )
                    .x_range(t0, t1);
            }
            None => panel = panel.legend(Legend::None),
        }
        panels.push(panel);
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
        let panels = crate::plot::split_panel(panel, crate::plot::MAX_CURVES);
        let cols = panels.len().min(2);
        out.push((
            format!("muscle_forces{suffix}.svg"),
            Figure::new(panels)
                .columns(cols)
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
    /// The loader's warnings (e.g. bounds tightened to a fitted path's valid range).
    warnings: &'a [String],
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
    /// The ground-reaction reference file (models with contact and a reference only).
    #[serde(skip_serializing_if = "Option::is_none")]
    grf_reference: Option<String>,
    /// RMS [N, m or N m] of the first phase's ground reactions against the reference, per column.
    #[serde(skip_serializing_if = "Option::is_none")]
    grf_rms: Option<Ordered>,
    /// Shared columns the reference has no data for (0 throughout).
    #[serde(skip_serializing_if = "Option::is_none")]
    grf_not_compared: Option<Vec<String>>,
    outputs: Vec<String>,
}

/// `(key, value)` pairs serialized as a JSON object in their order.
struct Ordered(Vec<(String, f64)>);

impl Serialize for Ordered {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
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

/// Every phase's timing in the last stage's solution; final times on the output clock (a
/// linked phase continues the previous one's, [`phase_start_times`]).
pub fn phase_times(p: &Problem, r: &RunResult) -> Vec<PhaseTime> {
    let trajectories = &r.last().trajectories;
    let starts = phase_start_times(p, trajectories);
    trajectories
        .iter()
        .zip(&p.phases)
        .zip(starts)
        .map(|((tr, ph), start)| {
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
                final_time: start + t1 - t0,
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

/// Start time [s] of every phase on the output clock: a linked phase (`PhaseSpec::link`)
/// starts where the previous one ends (its solved duration), an unlinked one at 0.
pub fn phase_start_times(p: &Problem, trajectories: &[Trajectory]) -> Vec<f64> {
    let mut starts: Vec<f64> = Vec::with_capacity(trajectories.len());
    for (i, _) in trajectories.iter().enumerate() {
        let linked = p.phases.get(i).is_some_and(|ph| ph.link.is_some());
        let t = match (linked, i.checked_sub(1)) {
            (true, Some(j)) => starts[j] + trajectories[j].duration,
            _ => 0.0,
        };
        starts.push(t);
    }
    starts
}

/// Writes one run into `dir`: `solution.sto` (and `solution_<phase>.sto` for further phases),
/// `solution.csv` (and per phase), the SVG plots `coordinates.svg`, `activations.svg`,
/// `muscle_forces.svg` (and `grf.svg` for models with contacts), `resume.bin` ([`resume_bytes`], for `--resume`) and `summary.json`.
/// As [`write_outputs_with`] without `overwrite`; returns the file names.
pub fn write_outputs(
    p: &Problem,
    r: &RunResult,
    dir: &Path,
    total: Duration,
) -> Result<Vec<String>> {
    write_outputs_with(p, r, dir, total, false, &resimulation_summary(p, r)).map(|w| w.files)
}

/// [`write_outputs`] with the re-simulation report given (callers that also print it compute
/// it once), returning where the run went: all files are written into a temporary
/// folder that replaces `dir` as a whole (no stale file of an earlier run remains), except
/// that a failed or interrupted run into a folder holding a converged one goes beside it
/// (`<dir>.failed-<n>`, `<dir>.interrupted-<n>`) unless `overwrite`
/// ([`crate::output::write_files_and_summary`]).
pub fn write_outputs_with(
    p: &Problem,
    r: &RunResult,
    dir: &Path,
    total: Duration,
    overwrite: bool,
    resimulation: &crate::simulate::ResimulationReport,
) -> Result<crate::output::Written> {
    let last = r.last();
    let marker = outcome(p, r);
    let scheme = last.transcription.scheme;
    let mut files: Vec<(String, String)> = Vec::new();
    let starts = phase_start_times(p, &last.trajectories);
    let mut grf = None;
    for (i, tr) in last.trajectories.iter().enumerate() {
        // Linked phases continue the previous phase's clock (also with free durations).
        let shifted;
        let tr = if starts[i] != 0.0 {
            let mut t = tr.clone();
            t.time.iter_mut().for_each(|x| *x += starts[i]);
            t.point_time.iter_mut().for_each(|x| *x += starts[i]);
            shifted = t;
            &shifted
        } else {
            tr
        };
        let suffix = if i == 0 {
            String::new()
        } else {
            format!("_{}", sanitize(&tr.phase))
        };
        // The ground reactions at the nodes, once for the .sto, .csv, plot and comparison.
        let grf_table = crate::grf::table(&p.model.body, tr);
        files.push((
            format!("solution{suffix}.sto"),
            write_trajectory_with(&p.name, tr, &p.labels, scheme, marker, &grf_table),
        ));
        files.push((
            format!("solution{suffix}.csv"),
            solution_table(p, tr, scheme, &grf_table).to_csv(),
        ));
        files.extend(plots(p, tr, &suffix));
        if let Some(svg) = grf_plot(p, tr, &grf_table) {
            files.push((format!("grf{suffix}.svg"), svg));
        }
        if i == 0 {
            // The first phase on its own clock (the reference's times start at the phase).
            grf = crate::grf::problem_comparison_with(p, &last.trajectories[0], &grf_table);
        }
    }
    let mut names: Vec<String> = files.iter().map(|(n, _)| n.clone()).collect();
    names.push("resume.bin".into());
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
        warnings: &p.warnings,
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
        grf_reference: grf.as_ref().map(|c| c.file.clone()),
        grf_rms: grf.as_ref().map(|c| Ordered(c.rms.clone())),
        grf_not_compared: grf.as_ref().map(|c| c.skipped.clone()),
        outputs: names,
    };
    let binary = [("resume.bin".to_string(), resume_bytes(p, r))];
    write_files_and_summary(dir, &files, &binary, &summary, overwrite)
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
    let table = crate::sto::parse_table_in(&text, csv, &name)?;
    if table.time.len() < 2 {
        return Err(Failure::from(Diagnostic::file(
            &name,
            "expected at least 2 rows (time samples) in a guess file",
        )));
    }
    Ok(table)
}

/// The default output directory: `out/<file stem>-<8 hex digits>`, the digits from the FNV-1a
/// hash of the problem file's canonical path: the same file always goes to the same folder,
/// two files never share one (even with the same `name` or the same file name in different
/// folders).
pub fn default_out_dir(p: &Problem) -> PathBuf {
    default_out_dir_for(Path::new(&p.source), &p.name)
}

/// [`default_out_dir`] of the input file `path` (a problem or fit file); `name` stands in for a
/// path without a file name.
pub fn default_out_dir_for(path: &Path, name: &str) -> PathBuf {
    let canonical = fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    let hash = crate::resolve::fnv1a(&[canonical.to_string_lossy().as_bytes()]);
    let stem = path
        .file_stem()
        .map_or_else(|| name.to_string(), |s| s.to_string_lossy().into_owned());
    Path::new("out").join(format!("{}-{:08x}", sanitize(&stem), hash >> 32))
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

#[cfg(test)]
mod tests {
    use super::default_out_dir_for;
    use std::path::Path;

    /// Same file, same folder; the same file name in two folders, two folders.
    #[test]
    fn default_folders_follow_the_canonical_path() {
        let a = Path::new("/nonexistent/a/fit.toml");
        let b = Path::new("/nonexistent/b/fit.toml");
        assert_eq!(default_out_dir_for(a, "x"), default_out_dir_for(a, "y"));
        assert_ne!(default_out_dir_for(a, "x"), default_out_dir_for(b, "x"));
        let d = default_out_dir_for(a, "x");
        let s = d.to_string_lossy();
        assert!(
            s.starts_with("out/fit-") && s.len() == "out/fit-".len() + 8,
            "{s}"
        );
    }
}
