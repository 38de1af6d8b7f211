//! `hilltop simulate` (forward simulation of a problem's model under given excitations, the
//! chapter's Implementation steps 1-8) and the re-simulation check of `hilltop solve`.
//!
//! # Simulation
//! [`run`] builds the hilltop-model [`MusculoskeletalModel`] of a problem (its skeleton and its
//! resolved muscles), reads the controls ([`read_controls`]: a CSV or .sto table, one column per
//! muscle excitation `<muscle>_e` or `/forceset/<muscle>` and per actuator, linear or
//! zero-order-hold interpolation; or a solution directory's `solution.sto` via
//! [`solution_controls`]), sets the initial state ([`initial_state`]: the problem's fixed
//! `[phase.start]` values, activation equilibrium `a = e(t0)` (Eq. 11) and fiber equilibrium
//! (Eq. 41 with zero CC velocity) for what the start leaves open; or the solution's first row)
//! and integrates with Dopri5 or Radau5 (hilltop-sim). [`write_outputs`] writes `states.sto`,
//! `states.csv`, `muscles.sto`, `muscles.csv`, the plots `coordinates.svg`, `activations.svg`,
//! `muscle_forces.svg` and `summary.json`, each atomically.
//!
//! # Re-simulation check
//! [`resimulation_check`] integrates a collocation solution's controls from its first node state
//! and reports per-state RMS and maximum deviation from the node states. The controls are
//! interpolated as the transcription treats them ([`scheme_interpolation`]): backward Euler and
//! midpoint hold one control value per mesh interval (zero-order hold on `[t_k, t_(k+1))`),
//! trapezoidal has controls at the nodes and interpolates them linearly.

use std::collections::BTreeMap;

use std::path::{Path, PathBuf};
use std::time::{Duration as WallTime, Instant};

use hilltop_collocation::{Duration, Scheme, Trajectory};
use hilltop_model::{
    InitialState, MuscleOutput, MusculoskeletalModel, SimulationResult, resimulate, simulate,
};
use hilltop_sim::{
    Dopri5Settings, Extrapolation, IntegratorSettings, Interpolated, Interpolation, Radau5Settings,
    Stats, Tolerance,
};
use serde::Serialize;

use crate::error::Result;
use crate::exit::Failure;
use crate::output::{Table, write_files_and_summary};
use crate::plot::{Dash, Figure, Legend, Panel, Series};
use crate::sto::{DataTable, VarRef, num, read_solution};
use crate::{Diagnostic, Problem};

/// Relative tolerance of the re-simulation check (Radau5).
pub const RESIMULATION_RTOL: f64 = 1e-8;
/// Absolute tolerance of the re-simulation check (Radau5).
pub const RESIMULATION_ATOL: f64 = 1e-8;

/// Integrator choice.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Explicit Dormand-Prince 5(4).
    Dopri5,
    /// Implicit Radau IIA order 5 (stiff tendons).
    #[default]
    Radau5,
}

/// Where the controls come from.
#[derive(Clone, Debug, PartialEq)]
pub enum ControlSource {
    /// A CSV (`.csv`) or OpenSim storage (`.sto`, `.mot`) table.
    Table(PathBuf),
    /// A `hilltop solve` output directory (its `solution.sto`).
    Solution(PathBuf),
}

/// Options of [`run`].
#[derive(Clone, Debug)]
pub struct SimulateOptions {
    /// Controls.
    pub controls: ControlSource,
    /// Interpolation (default: linear for tables, the scheme's for solutions).
    pub interpolation: Option<Interpolation>,
    /// Integrator.
    pub method: Method,
    /// Relative tolerance (default: hilltop-sim's, 1e-6).
    pub rtol: Option<f64>,
    /// Absolute tolerance (default: hilltop-sim's, 1e-8).
    pub atol: Option<f64>,
    /// End time \[s\] (default: the last control sample, or the solution's duration).
    pub t_end: Option<f64>,
    /// Output interval \[s\] (default: 500 intervals; a solution's node times for solutions).
    pub dt: Option<f64>,
}

/// The integrator settings for `method` with optional tolerances.
pub fn integrator_settings(
    method: Method,
    rtol: Option<f64>,
    atol: Option<f64>,
) -> IntegratorSettings {
    let mut s = match method {
        Method::Dopri5 => IntegratorSettings::Dopri5(Dopri5Settings::default()),
        Method::Radau5 => IntegratorSettings::Radau5(Radau5Settings::default()),
    };
    let (r, a) = tolerances(&s);
    s.set_tolerances(rtol.unwrap_or(r), atol.unwrap_or(a));
    s
}

/// Scalar tolerances `(rtol, atol)` of the settings (NaN if per component).
pub fn tolerances(s: &IntegratorSettings) -> (f64, f64) {
    let (r, a) = match s {
        IntegratorSettings::Dopri5(d) => (&d.rtol, &d.atol),
        IntegratorSettings::Radau5(d) => (&d.rtol, &d.atol),
        _ => return (f64::NAN, f64::NAN),
    };
    let one = |t: &Tolerance| match t {
        Tolerance::Scalar(v) => *v,
        _ => f64::NAN,
    };
    (one(r), one(a))
}

/// The integrator's name in outputs (`dopri5`, `radau5`).
pub fn method_name(s: &IntegratorSettings) -> &'static str {
    match s {
        IntegratorSettings::Dopri5(_) => "dopri5",
        IntegratorSettings::Radau5(_) => "radau5",
        _ => "unknown",
    }
}

fn interpolation_name(i: Interpolation) -> &'static str {
    match i {
        Interpolation::Linear => "linear",
        Interpolation::ZeroOrderHold => "zero_order_hold",
    }
}

fn input(file: &str, msg: impl Into<String>) -> Failure {
    Failure::from(Diagnostic::file(file, msg))
}

/// The hilltop-model model of a problem: its skeleton and its resolved muscles.
pub fn model_of(p: &Problem) -> Result<MusculoskeletalModel, String> {
    MusculoskeletalModel::with_muscles((*p.model.body).clone(), p.model.muscles.clone())
        .map_err(|e| format!("the model cannot be simulated: {e}"))
}

/// How a transcription treats controls between evaluation points: backward Euler (controls at
/// nodes 1..N, each acting on the interval ending there) and midpoint (one control per interval
/// midpoint) are piecewise constant per interval: zero-order hold. Trapezoidal has controls at
/// the nodes and integrates their values with the trapezoid rule: linear.
pub fn scheme_interpolation(scheme: Scheme) -> Interpolation {
    match scheme {
        Scheme::Trapezoidal => Interpolation::Linear,
        _ => Interpolation::ZeroOrderHold,
    }
}

/// The controls of a collocation trajectory as a signal in the model's control layout, sampled at
/// the interval starts (backward Euler, midpoint: value of interval k on `[t_k, t_(k+1))`) or the
/// nodes (trapezoidal); `interpolation` defaults to [`scheme_interpolation`]. Excitations are
/// clipped to [0, 1] when they exceed it by at most 1e-6 (solver tolerance on the bounds).
pub fn solution_controls(
    tr: &Trajectory,
    scheme: Scheme,
    model: &MusculoskeletalModel,
    interpolation: Option<Interpolation>,
) -> Result<Option<Interpolated>, String> {
    let nu = model.n_controls();
    if nu == 0 {
        return Ok(None);
    }
    let map: Vec<usize> = model
        .control_names()
        .iter()
        .map(|n| {
            tr.control_names.iter().position(|c| c == n).ok_or_else(|| {
                format!(
                    "the solution has no control `{n}` (it has: {})",
                    tr.control_names.join(", ")
                )
            })
        })
        .collect::<Result<_, _>>()?;
    let n = tr.time.len().saturating_sub(1);
    let (times, points): (Vec<f64>, Vec<usize>) = match scheme {
        Scheme::Trapezoidal => (tr.time.clone(), (0..=n).collect()),
        _ => (tr.time[..n].to_vec(), (0..n).collect()),
    };
    if points.iter().any(|&c| c >= tr.controls.len()) || times.is_empty() {
        return Err(format!(
            "the solution has {} control rows for {n} intervals of scheme {}",
            tr.controls.len(),
            scheme.name()
        ));
    }
    let nm = model.n_muscles();
    let rows: Vec<Vec<f64>> = points
        .iter()
        .map(|&c| {
            map.iter()
                .enumerate()
                .map(|(j, &i)| {
                    let v = tr.controls[c][i];
                    if j < nm && (-1e-6..=1.0 + 1e-6).contains(&v) {
                        v.clamp(0.0, 1.0)
                    } else {
                        v
                    }
                })
                .collect()
        })
        .collect();
    Interpolated::new(
        times,
        &rows,
        interpolation.unwrap_or(scheme_interpolation(scheme)),
        Extrapolation::Clamp,
    )
    .map(Some)
    .map_err(|e| format!("the solution's controls: {e}"))
}

/// A trajectory's node states in the model's layout (`[q, qd, a, l]`), matched by name.
pub fn trajectory_states(
    tr: &Trajectory,
    model: &MusculoskeletalModel,
) -> Result<Vec<Vec<f64>>, String> {
    let map: Vec<usize> = model
        .state_names()
        .iter()
        .map(|n| {
            tr.state_names.iter().position(|s| s == n).ok_or_else(|| {
                format!(
                    "the solution has no state `{n}` (it has: {})",
                    tr.state_names.join(", ")
                )
            })
        })
        .collect::<Result<_, _>>()?;
    Ok(tr
        .states
        .iter()
        .map(|x| map.iter().map(|&i| x[i]).collect())
        .collect())
}

/// A controls table read for simulation.
#[derive(Clone, Debug)]
pub struct ControlTable {
    /// The signal (model control layout; `None` for a model without controls).
    pub signal: Option<Interpolated>,
    /// First and last sample time \[s\].
    pub range: (f64, f64),
    /// The column used for each control (model order).
    pub columns: Vec<String>,
    /// Columns that were not used.
    pub ignored: Vec<String>,
}

/// Reads a controls table (CSV with a header row whose first column is `time`, or .sto/.mot):
/// one column per model control, labelled `<muscle>_e` or `/forceset/<muscle>` for excitations
/// and `<actuator>` or `/forceset/<actuator>` for actuators. Times strictly increasing, values
/// finite, excitations in [0, 1]. Other columns (e.g. states of a solution file) are ignored.
pub fn read_controls(
    path: &Path,
    p: &Problem,
    model: &MusculoskeletalModel,
    interpolation: Interpolation,
) -> Result<ControlTable, Failure> {
    let name = path.display().to_string();
    let text = Diagnostic::read_text(path, "the controls file")?;
    let csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let table = crate::sto::parse_table_in(&text, csv, &name)?;
    controls_from_table(&table, &name, p, model, interpolation)
}

/// The controls of a parsed table (see [`read_controls`]); `name` appears in messages.
pub fn controls_from_table(
    table: &DataTable,
    name: &str,
    p: &Problem,
    model: &MusculoskeletalModel,
    interpolation: Interpolation,
) -> Result<ControlTable, Failure> {
    let nu = model.n_controls();
    let mut col_of: Vec<Option<usize>> = vec![None; nu];
    let mut ignored = Vec::new();
    for (c, label) in table.labels.iter().enumerate() {
        let target = match p.labels.lookup(label) {
            Some(VarRef::Control(j)) => model.control_index(&p.labels.control_names[j]),
            _ => model.control_index(label),
        };
        match target {
            Some(j) => {
                if let Some(prev) = col_of[j] {
                    return Err(input(
                        name,
                        format!(
                            "columns `{}` and `{label}` both give control `{}`; expected one column per control",
                            table.labels[prev],
                            model.control_names()[j]
                        ),
                    ));
                }
                col_of[j] = Some(c);
            }
            None => ignored.push(label.clone()),
        }
    }
    let missing: Vec<String> = (0..nu)
        .filter(|&j| col_of[j].is_none())
        .map(|j| {
            let n = &model.control_names()[j];
            match n.strip_suffix("_e") {
                Some(m) if j < model.n_muscles() => format!("`{n}` (or `/forceset/{m}`)"),
                _ => format!("`{n}` (or `/forceset/{n}`)"),
            }
        })
        .collect();
    if !missing.is_empty() {
        return Err(input(
            name,
            format!(
                "no column for {}; expected one column per muscle excitation and actuator control (columns found: {})",
                missing.join(", "),
                if table.labels.is_empty() {
                    "none besides time".to_string()
                } else {
                    table.labels.join(", ")
                }
            ),
        ));
    }
    let cols: Vec<usize> = col_of.into_iter().map(|c| c.expect("checked")).collect();
    for (j, &c) in cols.iter().enumerate().take(model.n_muscles()) {
        if let Some(k) = table.columns[c]
            .iter()
            .position(|v| !(0.0..=1.0).contains(v))
        {
            return Err(input(
                name,
                format!(
                    "column `{}` (excitation of muscle `{}`) is {} at t = {} s; expected excitations in [0, 1]",
                    table.labels[c],
                    model.muscle_name(j),
                    table.columns[c][k],
                    table.time[k]
                ),
            ));
        }
    }
    let range = (table.time[0], table.time[table.time.len() - 1]);
    let signal = if nu == 0 {
        None
    } else {
        let rows: Vec<Vec<f64>> = (0..table.time.len())
            .map(|k| cols.iter().map(|&c| table.columns[c][k]).collect())
            .collect();
        Some(
            Interpolated::new(
                table.time.clone(),
                &rows,
                interpolation,
                Extrapolation::Clamp,
            )
            .map_err(|e| input(name, format!("the controls: {e}")))?,
        )
    };
    Ok(ControlTable {
        signal,
        range,
        columns: cols.iter().map(|&c| table.labels[c].clone()).collect(),
        ignored,
    })
}

/// Where each initial state value came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialSource {
    /// A fixed `[phase.start]` value of the problem.
    Start,
    /// Not fixed at the start: 0 (coordinates and speeds).
    Zero,
    /// Activation equilibrium `a = e(t0)` (Eq. 11).
    ActivationEquilibrium,
    /// Fiber equilibrium at `L_m(q)` and the activation (Eq. 41, zero CC velocity).
    FiberEquilibrium,
    /// The first row of a solution.
    Solution,
}

/// The initial state for a simulation of `p` with initial controls `u0`: fixed `[phase.start]`
/// values of the first phase; coordinates and speeds not fixed there are 0; activations not
/// fixed are `e(t0)` (activation equilibrium, Eq. 11); fiber lengths not fixed are at static
/// equilibrium for that activation at `L_m(q)`.
pub fn initial_state(
    p: &Problem,
    model: &MusculoskeletalModel,
    u0: &[f64],
) -> Result<(Vec<f64>, Vec<InitialSource>), Failure> {
    let n = model.n_states();
    let mut fixed: Vec<Option<f64>> = vec![None; n];
    if let Some(ph) = p.phases.first() {
        for (i, v) in p.dynamics.states.iter().enumerate() {
            if let (Some(b), Some(j)) = (ph.initial_bounds.get(i), model.state_index(&v.name))
                && b.lower == b.upper
                && b.lower.is_finite()
            {
                fixed[j] = Some(b.lower);
            }
        }
    }
    let (nq, nm) = (model.nq(), model.n_muscles());
    let mut src = vec![InitialSource::Zero; n];
    let val = |i: usize, dflt: f64, s: InitialSource, src: &mut Vec<InitialSource>| {
        src[i] = if fixed[i].is_some() {
            InitialSource::Start
        } else {
            s
        };
        fixed[i].unwrap_or(dflt)
    };
    let q: Vec<f64> = (0..nq)
        .map(|k| val(model.q_index(k), 0.0, InitialSource::Zero, &mut src))
        .collect();
    let qd: Vec<f64> = (0..nq)
        .map(|k| val(model.qd_index(k), 0.0, InitialSource::Zero, &mut src))
        .collect();
    let a: Vec<f64> = (0..nm)
        .map(|m| {
            val(
                model.activation_index(m),
                u0[model.excitation_index(m)],
                InitialSource::ActivationEquilibrium,
                &mut src,
            )
        })
        .collect();
    let mut x = model.equilibrium_state(&q, &qd, &a).map_err(|e| {
        input(
            &p.source,
            format!("the initial state (static equilibrium) cannot be computed: {e}"),
        )
    })?;
    for m in 0..nm {
        let i = model.fiber_index(m);
        x[i] = val(i, x[i], InitialSource::FiberEquilibrium, &mut src);
    }
    Ok((x, src))
}

/// A finished simulation with what it was run from.
#[derive(Clone, Debug)]
pub struct SimulateRun {
    /// The model.
    pub model: MusculoskeletalModel,
    /// The result (status, statistics, states, controls, muscle outputs).
    pub result: SimulationResult,
    /// Integrator settings used.
    pub settings: IntegratorSettings,
    /// Interpolation of the controls.
    pub interpolation: Interpolation,
    /// Where the controls came from (file) and the columns used.
    pub controls_file: String,
    /// Control columns used (model order) and ignored.
    pub columns: (Vec<String>, Vec<String>),
    /// Source of each initial state value.
    pub initial_sources: Vec<InitialSource>,
    /// For `--from-solution`: the solution's node times and states (model layout).
    pub reference: Option<(Vec<f64>, Vec<Vec<f64>>)>,
    /// Requested end time \[s\].
    pub t_end: f64,
    /// Wall time of the integration.
    pub wall: WallTime,
    /// For `--from-solution`: the solution's `hilltop_status` header (`converged`, `failed`,
    /// `interrupted`; `None` when absent or for a controls table).
    pub source_status: Option<String>,
    /// The first output time \[s\] at which the trajectory leaves a fitted muscle path's
    /// valid range, and where (the CLI warns: the path extrapolates there).
    pub path_range: Option<(f64, hilltop_body::PathRangeViolation)>,
}

impl SimulateRun {
    /// The source solution's status when it is not `converged` (the CLI warns: its controls
    /// are not an optimum).
    pub fn unconverged_source(&self) -> Option<&str> {
        self.source_status
            .as_deref()
            .filter(|s| !s.eq_ignore_ascii_case("converged"))
    }
}

/// Runs a simulation of `p`'s model (see the module docs). `Err` for bad input (exit 3);
/// numerical failure is `result.status`.
pub fn run(p: &Problem, opts: &SimulateOptions) -> Result<SimulateRun, Failure> {
    let model = model_of(p).map_err(|m| input(&p.source, m))?;
    let settings = integrator_settings(opts.method, opts.rtol, opts.atol);
    settings
        .validate()
        .map_err(|e| input("command line", format!("integrator settings: {e}")))?;
    let mut source_status = None;
    let (signal, interpolation, controls_file, columns, t_range, x0, sources, reference) =
        match &opts.controls {
            ControlSource::Table(path) => {
                let interp = opts.interpolation.unwrap_or(Interpolation::Linear);
                let ct = read_controls(path, p, &model, interp)?;
                let t0 = ct.range.0;
                let mut u0 = vec![0.0; model.n_controls()];
                if let Some(s) = &ct.signal {
                    s.eval(t0, &mut u0)
                        .map_err(|e| input(&path.display().to_string(), e.to_string()))?;
                }
                let (x0, src) = initial_state(p, &model, &u0)?;
                let t_end = match (opts.t_end, p.phases.first().map(|ph| ph.duration)) {
                    (Some(t), _) => t,
                    _ if ct.range.1 > t0 => ct.range.1,
                    (None, Some(Duration::Fixed(d))) => t0 + d,
                    _ => {
                        return Err(input(
                            &path.display().to_string(),
                            "the controls have a single sample and the phase duration is free; \
                             expected --t-end",
                        ));
                    }
                };
                (
                    ct.signal,
                    interp,
                    path.display().to_string(),
                    (ct.columns, ct.ignored),
                    (t0, t_end),
                    x0,
                    src,
                    None,
                )
            }
            ControlSource::Solution(dir) => {
                let file = dir.join("solution.sto");
                let fname = file.display().to_string();
                let (table, tr) = read_solution(
                    &file,
                    &p.labels,
                    "this problem's model",
                    "; expected a `hilltop solve` output directory",
                )?;
                source_status = table.header_value("hilltop_status").map(str::to_string);
                let scheme = match table.header_value("hilltop_scheme") {
                    Some("midpoint") => Scheme::Midpoint,
                    Some("trapezoidal") => Scheme::Trapezoidal,
                    _ => Scheme::BackwardEuler,
                };
                let interp = opts.interpolation.unwrap_or(scheme_interpolation(scheme));
                let signal = solution_controls(&tr, scheme, &model, Some(interp))
                    .map_err(|m| input(&fname, m))?;
                let states = trajectory_states(&tr, &model).map_err(|m| input(&fname, m))?;
                let t0 = tr.time[0];
                let t_end = opts.t_end.unwrap_or(tr.time[tr.time.len() - 1]);
                let n = model.n_states();
                (
                    signal,
                    interp,
                    fname,
                    (model.control_names().to_vec(), Vec::new()),
                    (t0, t_end),
                    states[0].clone(),
                    vec![InitialSource::Solution; n],
                    Some((tr.time.clone(), states)),
                )
            }
        };
    let (t0, t_end) = t_range;
    if !(t_end.is_finite() && t_end > t0) {
        return Err(input(
            "command line",
            format!("--t-end {t_end} is not after the start time {t0} s of the controls"),
        ));
    }
    let times: Vec<f64> = match (opts.dt, &reference) {
        (None, Some((t, _))) if opts.t_end.is_none() => t.clone(),
        (dt, _) => {
            let dt = dt.unwrap_or((t_end - t0) / 500.0);
            if !(dt.is_finite() && dt > 0.0) {
                return Err(input(
                    "command line",
                    format!("--dt {dt}: expected a positive output interval in seconds"),
                ));
            }
            let k = ((t_end - t0) / dt - 1e-9).ceil().max(1.0) as usize;
            if k > 10_000_000 {
                return Err(input(
                    "command line",
                    format!("--dt {dt} gives {k} output times; expected at most 10^7"),
                ));
            }
            (0..=k)
                .map(|i| if i == k { t_end } else { t0 + i as f64 * dt })
                .collect()
        }
    };
    let start = Instant::now();
    let result = simulate(
        &model,
        signal.as_ref(),
        &InitialState::State(x0),
        &settings,
        &times,
    )
    .map_err(|e| input(&controls_file, format!("cannot simulate: {e}")))?;
    let nq = model.body().nq();
    let path_range = result
        .times
        .iter()
        .zip(&result.states)
        .find_map(|(&t, x)| model.body().path_range_violation(&x[..nq]).map(|v| (t, v)));
    Ok(SimulateRun {
        model,
        result,
        settings,
        interpolation,
        controls_file,
        columns,
        initial_sources: sources,
        reference,
        t_end,
        wall: start.elapsed(),
        source_status,
        path_range,
    })
}

/// RMS and maximum deviation of one state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Deviation {
    /// Root mean square over the compared times.
    pub rms: f64,
    /// Largest absolute deviation.
    pub max: f64,
}

/// Integrator work counters as written to JSON.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StatsOut {
    /// Attempted steps.
    pub steps: usize,
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: usize,
    /// Jacobian evaluations.
    pub jacobian_evaluations: usize,
    /// LU decompositions.
    pub lu_decompositions: usize,
    /// Newton iterations.
    pub newton_iterations: usize,
}

impl From<Stats> for StatsOut {
    fn from(s: Stats) -> Self {
        StatsOut {
            steps: s.steps,
            accepted: s.accepted,
            rejected: s.rejected,
            rhs_evaluations: s.rhs_evals,
            jacobian_evaluations: s.jacobian_evals,
            lu_decompositions: s.lu_decompositions,
            newton_iterations: s.newton_iterations,
        }
    }
}

fn deviation(
    model: &MusculoskeletalModel,
    states: &[Vec<f64>],
    reference: &[Vec<f64>],
) -> BTreeMap<String, Deviation> {
    let n = model.n_states();
    let mut sq = vec![0.0; n];
    let mut mx = vec![0.0f64; n];
    for (x, r) in states.iter().zip(reference) {
        for i in 0..n {
            let d = (x[i] - r[i]).abs();
            sq[i] += d * d;
            mx[i] = mx[i].max(d);
        }
    }
    let count = states.len().min(reference.len()).max(1) as f64;
    model
        .state_names()
        .iter()
        .enumerate()
        .map(|(i, name)| {
            (
                name.clone(),
                Deviation {
                    rms: (sq[i] / count).sqrt(),
                    max: mx[i],
                },
            )
        })
        .collect()
}

/// `[resimulation]` of a problem file: the largest deviation per state kind that the
/// re-simulation check of `hilltop solve` accepts (maximum over the nodes of
/// `|simulated - collocation|`). The defaults accept the backward-Euler pendulum at N = 50
/// (0.046 rad) and reject a trajectory that the optimal controls do not reproduce.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ResimulationThresholds {
    /// Coordinates \[rad or m\] (default 0.05).
    pub max_coordinate_error: f64,
    /// Coordinate speeds \[rad/s or m/s\] (default 0.5).
    pub max_speed_error: f64,
    /// Activations \[-\] (default 0.05).
    pub max_activation_error: f64,
    /// Normalized fiber lengths `L_CC / L_o` \[-\] (default 0.05).
    pub max_fiber_length_error: f64,
}

impl Default for ResimulationThresholds {
    fn default() -> Self {
        ResimulationThresholds {
            max_coordinate_error: 0.05,
            max_speed_error: 0.5,
            max_activation_error: 0.05,
            max_fiber_length_error: 0.05,
        }
    }
}

impl ResimulationThresholds {
    /// Checks every threshold is a finite number > 0; the error names the field and the value.
    pub fn validate(&self) -> Result<(), (&'static str, f64)> {
        for (field, v) in [
            ("max_coordinate_error", self.max_coordinate_error),
            ("max_speed_error", self.max_speed_error),
            ("max_activation_error", self.max_activation_error),
            ("max_fiber_length_error", self.max_fiber_length_error),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((field, v));
            }
        }
        Ok(())
    }
}

/// One state's largest deviation judged against its kind's threshold.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Judged {
    /// State name.
    pub state: String,
    /// Largest deviation over the nodes (units of the state).
    pub max: f64,
    /// Unit of the state (`rad`, `m`, `rad/s`, `m/s`, `-`, `L_o`).
    pub unit: &'static str,
    /// The threshold it is judged against.
    pub threshold: f64,
    /// The `[resimulation]` field of that threshold.
    pub setting: &'static str,
}

impl Judged {
    /// `max / threshold`: above 1 the state deviates.
    pub fn ratio(&self) -> f64 {
        self.max / self.threshold
    }
}

/// The `resimulation` object of `hilltop solve`'s summary.json.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResimulationReport {
    /// The verdict: `within_thresholds` (integrated to the end, every state within its
    /// `[resimulation]` threshold), `deviates` (integrated to the end, some state beyond its
    /// threshold: see `exceeded`), `failed` (the integration stopped early; deviations cover
    /// the times reached), `error` (could not start: see `message`) or `skipped`.
    pub status: &'static str,
    /// Diagnosis (empty on success).
    pub message: String,
    /// Phase checked (the first).
    pub phase: String,
    /// Integrator.
    pub integrator: &'static str,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// How the controls were interpolated (`zero_order_hold` or `linear`).
    pub controls: &'static str,
    /// Why that interpolation.
    pub controls_note: &'static str,
    /// Nodes compared.
    pub nodes_compared: usize,
    /// Time reached \[s\].
    pub t_reached: f64,
    /// Integrator statistics.
    pub stats: Option<StatsOut>,
    /// Per state (`<coordinate>`, `<coordinate>_dot`, `<muscle>_a`, `<muscle>_l`): RMS and
    /// maximum of `simulated - collocation` over the nodes (units of the state).
    pub deviation: BTreeMap<String, Deviation>,
    /// Largest maximum deviation over the coordinates (rad or m).
    pub max_coordinate_deviation: f64,
    /// The thresholds used (`[resimulation]`).
    pub thresholds: ResimulationThresholds,
    /// The state closest to (or furthest beyond) its threshold, by `max / threshold`.
    pub worst: Option<Judged>,
    /// Every state beyond its threshold, furthest first.
    pub exceeded: Vec<Judged>,
    /// Wall time \[s\].
    pub wall_s: f64,
    /// Where the re-simulated trajectory first leaves a fitted path's valid range (time and
    /// what; lengths and moment arms are extrapolated there); absent when it stays inside.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path_range: Option<String>,
}

impl ResimulationReport {
    pub(crate) fn new(phase: &str, scheme: Scheme, settings: &IntegratorSettings) -> Self {
        let (rtol, atol) = tolerances(settings);
        ResimulationReport {
            status: "skipped",
            message: String::new(),
            phase: phase.to_string(),
            integrator: method_name(settings),
            rtol,
            atol,
            controls: interpolation_name(scheme_interpolation(scheme)),
            controls_note: match scheme {
                Scheme::BackwardEuler => {
                    "backward Euler controls are constant on each mesh interval (value of node k+1 on [t_k, t_(k+1)))"
                }
                Scheme::Midpoint => {
                    "midpoint controls are constant on each mesh interval (the midpoint value)"
                }
                _ => "trapezoidal controls live at the nodes: linear between them",
            },
            nodes_compared: 0,
            t_reached: f64::NAN,
            stats: None,
            deviation: BTreeMap::new(),
            max_coordinate_deviation: f64::NAN,
            thresholds: ResimulationThresholds::default(),
            worst: None,
            exceeded: Vec::new(),
            wall_s: 0.0,
            path_range: None,
        }
    }

    /// Whether the verdict is `deviates`.
    pub fn deviates(&self) -> bool {
        self.status == "deviates"
    }

    /// The console line of the verdict, e.g. `within thresholds (max 4.557e-2 rad at q,
    /// threshold 0.05)` or `DEVIATES: 4.030 rad at r_elbow_flex > 0.05
    /// (max_coordinate_error); 2 more states beyond their thresholds`.
    pub fn verdict_line(&self) -> String {
        match self.status {
            "within_thresholds" => match &self.worst {
                Some(w) => format!(
                    "within thresholds (max {:.3e} {} at {}, threshold {})",
                    w.max, w.unit, w.state, w.threshold
                ),
                None => "within thresholds".into(),
            },
            "deviates" => {
                let w = &self.exceeded[0];
                let more = match self.exceeded.len() - 1 {
                    0 => String::new(),
                    1 => "; 1 more state beyond its threshold".into(),
                    k => format!("; {k} more states beyond their thresholds"),
                };
                format!(
                    "DEVIATES: {:.3} {} at {} > {} ({}){more}",
                    w.max, w.unit, w.state, w.threshold, w.setting
                )
            }
            "failed" => format!(
                "FAILED: the integration stopped at t = {} s: {}",
                self.t_reached, self.message
            ),
            "error" => format!("ERROR: {}", self.message),
            _ => format!("skipped ({})", self.message),
        }
    }
}

/// Judges every state's largest deviation against its kind's threshold: the worst state by
/// `max / threshold` and those beyond it, furthest first.
fn judge(
    model: &MusculoskeletalModel,
    dev: &BTreeMap<String, Deviation>,
    th: &ResimulationThresholds,
) -> (Option<Judged>, Vec<Judged>) {
    let names = model.state_names();
    let mut all: Vec<Judged> = Vec::new();
    let mut push = |i: usize, unit: &'static str, threshold: f64, setting: &'static str| {
        if let Some(d) = dev.get(&names[i]) {
            all.push(Judged {
                state: names[i].clone(),
                max: d.max,
                unit,
                threshold,
                setting,
            });
        }
    };
    for (k, c) in model.body().coordinates().iter().enumerate() {
        let (u, v) = if c.rotational {
            ("rad", "rad/s")
        } else {
            ("m", "m/s")
        };
        push(
            model.q_index(k),
            u,
            th.max_coordinate_error,
            "max_coordinate_error",
        );
        push(model.qd_index(k), v, th.max_speed_error, "max_speed_error");
    }
    for m in 0..model.n_muscles() {
        push(
            model.activation_index(m),
            "-",
            th.max_activation_error,
            "max_activation_error",
        );
        push(
            model.fiber_index(m),
            "L_o",
            th.max_fiber_length_error,
            "max_fiber_length_error",
        );
    }
    // NaN deviations (a diverged integration) count as beyond every threshold.
    let key = |j: &Judged| {
        if j.ratio().is_nan() {
            f64::INFINITY
        } else {
            j.ratio()
        }
    };
    all.sort_by(|a, b| key(b).total_cmp(&key(a)));
    let worst = all.first().cloned();
    let exceeded = all.into_iter().filter(|j| key(j) > 1.0).collect();
    (worst, exceeded)
}

/// The default settings of the re-simulation check: Radau5 with rtol = atol = 1e-8.
pub fn resimulation_settings() -> IntegratorSettings {
    integrator_settings(
        Method::Radau5,
        Some(RESIMULATION_RTOL),
        Some(RESIMULATION_ATOL),
    )
}

/// Re-simulates one phase of a collocation solution: the trajectory's controls interpolated as
/// the scheme treats them ([`scheme_interpolation`]), integrated from its first node state, and
/// compared with its node states. Never fails: problems are a status in the report.
pub fn resimulation_check(
    p: &Problem,
    tr: &Trajectory,
    scheme: Scheme,
    settings: &IntegratorSettings,
) -> ResimulationReport {
    let mut rep = ResimulationReport::new(&tr.phase, scheme, settings);
    rep.thresholds = p.resimulation;
    let start = Instant::now();
    let outcome = (|| -> Result<_, String> {
        let model = model_of(p)?;
        let signal = solution_controls(tr, scheme, &model, None)?;
        let states = trajectory_states(tr, &model)?;
        let r = resimulate(&model, signal.as_ref(), &tr.time, &states, settings)
            .map_err(|e| format!("the re-simulation cannot start: {e}"))?;
        let dev = deviation(&model, &r.result.states, &states);
        let qmax = (0..model.nq())
            .map(|k| r.max[model.q_index(k)])
            .fold(0.0, f64::max);
        let judged = judge(&model, &dev, &p.resimulation);
        let nq = model.nq();
        let range = r
            .result
            .times
            .iter()
            .zip(&r.result.states)
            .find_map(|(&t, x)| {
                model
                    .body()
                    .path_range_violation(&x[..nq])
                    .map(|v| format!("t = {t} s: {v}"))
            });
        Ok((r, dev, qmax, judged, range))
    })();
    rep.wall_s = start.elapsed().as_secs_f64();
    match outcome {
        Ok((r, dev, qmax, (worst, exceeded), range)) => {
            rep.path_range = range;
            rep.deviation = dev;
            rep.worst = worst;
            rep.exceeded = exceeded;
            rep.max_coordinate_deviation = qmax;
            rep.nodes_compared = r.result.states.len();
            rep.t_reached = r.result.t_final;
            rep.stats = Some(r.result.stats.into());
            if !r.result.status.is_success() {
                rep.status = "failed";
                rep.message = r.result.status.to_string();
            } else if rep.exceeded.is_empty() {
                rep.status = "within_thresholds";
            } else {
                rep.status = "deviates";
                rep.message = format!(
                    "{} of {} states beyond their [resimulation] thresholds",
                    rep.exceeded.len(),
                    rep.deviation.len()
                );
            }
        }
        Err(m) => {
            rep.status = "error";
            rep.message = m;
        }
    }
    rep
}

#[derive(Serialize)]
struct InitialOut {
    state: String,
    value: f64,
    source: InitialSource,
}

#[derive(Serialize)]
struct SimSummary<'a> {
    hilltop_version: &'static str,
    problem: &'a str,
    problem_file: &'a str,
    problem_hash: String,
    model: &'a str,
    status: String,
    success: bool,
    message: String,
    integrator: &'static str,
    rtol: f64,
    atol: f64,
    controls_file: &'a str,
    interpolation: &'static str,
    control_columns: BTreeMap<String, String>,
    ignored_columns: &'a [String],
    t_start: f64,
    t_end: f64,
    t_reached: f64,
    output_times: usize,
    stats: StatsOut,
    wall_s: f64,
    initial_state: Vec<InitialOut>,
    deviation_from_solution: Option<BTreeMap<String, Deviation>>,
    /// `--from-solution`: the solution's status (`converged`, `failed`, `interrupted`).
    #[serde(skip_serializing_if = "Option::is_none")]
    source_status: Option<&'a str>,
    outputs: Vec<String>,
}

/// Whether the integration reached the end time.
pub fn success(run: &SimulateRun) -> bool {
    run.result.status.is_success()
}

/// `SVG` plots of a simulation: coordinates, activations with excitations, muscle forces.
fn sim_plots(p: &Problem, run: &SimulateRun) -> Vec<(String, String)> {
    let m = &run.model;
    let r = &run.result;
    let t = r.times.clone();
    let mut out = Vec::new();
    let panels: Vec<Panel> = (0..m.nq())
        .map(|k| {
            let c = &m.body().coordinates()[k];
            let unit = if c.rotational { "rad" } else { "m" };
            Panel::new(c.name.clone(), "time [s]", format!("{} [{unit}]", c.name))
                .with(Series::new(
                    c.name.clone(),
                    t.clone(),
                    r.state_series(m.q_index(k)),
                ))
                .legend(Legend::None)
        })
        .collect();
    if !panels.is_empty() {
        let cols = panels.len().clamp(1, 3);
        out.push((
            "coordinates.svg".to_string(),
            Figure::new(panels)
                .columns(cols)
                .title(format!("{}: simulated coordinates", p.name))
                .to_svg(),
        ));
    }
    let nm = m.n_muscles();
    if nm > 0 {
        let panels: Vec<Panel> = (0..nm)
            .map(|j| {
                let e: Vec<f64> = r
                    .controls
                    .iter()
                    .map(|u| u[m.excitation_index(j)])
                    .collect();
                Panel::new(m.muscle_name(j).to_string(), "time [s]", "[-]")
                    .y_range(0.0, 1.05)
                    .legend(Legend::TopRight)
                    .with(Series::new(
                        "activation",
                        t.clone(),
                        r.state_series(m.activation_index(j)),
                    ))
                    .with(Series::new("excitation", t.clone(), e).dash(Dash::Dashed))
            })
            .collect();
        let cols = panels.len().clamp(1, 3);
        out.push((
            "activations.svg".to_string(),
            Figure::new(panels)
                .columns(cols)
                .title(format!("{}: simulated activations and excitations", p.name))
                .to_svg(),
        ));
        let mut panel = Panel::new("muscle forces", "time [s]", "force [N]");
        for j in 0..nm {
            let f = r.muscles.iter().map(|o| o[j].muscle_force).collect();
            panel = panel.with(Series::new(m.muscle_name(j).to_string(), t.clone(), f));
        }
        let panels = crate::plot::split_panel(panel, crate::plot::MAX_CURVES);
        let cols = panels.len().min(2);
        out.push((
            "muscle_forces.svg".to_string(),
            Figure::new(panels)
                .columns(cols)
                .title(format!("{}: simulated muscle forces", p.name))
                .to_svg(),
        ));
    }
    out
}

/// An OpenSim storage file of named columns (`time` first), with `hilltop_*` header keys.
fn sto_text(title: &str, header: &[(&str, String)], table: &Table) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "{title}");
    let _ = writeln!(s, "version=1");
    let _ = writeln!(s, "nRows={}", table.rows());
    let _ = writeln!(s, "nColumns={}", table.names.len());
    let _ = writeln!(s, "inDegrees=no");
    for (k, v) in header {
        let _ = writeln!(s, "{k}={v}");
    }
    let _ = writeln!(s, "endheader");
    let _ = writeln!(s, "{}", table.names.join("\t"));
    for r in 0..table.rows() {
        let row: Vec<String> = table.columns.iter().map(|c| num(c[r])).collect();
        let _ = writeln!(s, "{}", row.join("\t"));
    }
    s
}

/// Writes the outputs of a simulation into `dir` as one run (see the module docs and
/// [`crate::output::write_files_and_summary`]: no stale file of an earlier run remains; a
/// failed simulation into a folder holding a successful one goes beside it); returns where.
pub fn write_outputs(p: &Problem, run: &SimulateRun, dir: &Path) -> Result<crate::output::Written> {
    let m = &run.model;
    let r = &run.result;
    let status = if success(run) { "success" } else { "failed" };
    let (rtol, atol) = tolerances(&run.settings);
    let header = [
        ("hilltop_simulation", "1".to_string()),
        ("hilltop_integrator", method_name(&run.settings).to_string()),
        ("hilltop_rtol", num(rtol)),
        ("hilltop_atol", num(atol)),
        (
            "hilltop_interpolation",
            interpolation_name(run.interpolation).to_string(),
        ),
        ("hilltop_status", status.to_string()),
    ];
    let label_state = |name: &str| -> String {
        p.labels
            .state_names
            .iter()
            .position(|s| s == name)
            .map_or_else(|| name.to_string(), |i| p.labels.state_labels[i].clone())
    };
    let label_control = |name: &str| -> String {
        p.labels
            .control_names
            .iter()
            .position(|s| s == name)
            .map_or_else(|| name.to_string(), |i| p.labels.control_labels[i].clone())
    };
    let mut states_csv = Table::new();
    let mut states_sto = Table::new();
    states_csv.push("time", r.times.clone())?;
    states_sto.push("time", r.times.clone())?;
    for (i, n) in m.state_names().iter().enumerate() {
        states_csv.push(n.clone(), r.state_series(i))?;
        states_sto.push(label_state(n), r.state_series(i))?;
    }
    for (j, n) in m.control_names().iter().enumerate() {
        let c: Vec<f64> = r.controls.iter().map(|u| u[j]).collect();
        states_csv.push(n.clone(), c.clone())?;
        states_sto.push(label_control(n), c)?;
    }
    for (i, n) in m.state_names().iter().enumerate() {
        let d: Vec<f64> = r.state_derivatives.iter().map(|x| x[i]).collect();
        states_csv.push(format!("{n}_derivative"), d.clone())?;
        states_sto.push(format!("{}/derivative", label_state(n)), d)?;
    }
    let mut muscles_csv = Table::new();
    let mut muscles_sto = Table::new();
    muscles_csv.push("time", r.times.clone())?;
    muscles_sto.push("time", r.times.clone())?;
    for j in 0..m.n_muscles() {
        let name = m.muscle_name(j);
        for (f, field) in MuscleOutput::FIELDS.iter().enumerate() {
            let v: Vec<f64> = r.muscles.iter().map(|o| o[j].scalars()[f]).collect();
            muscles_csv.push(format!("{name}_{field}"), v.clone())?;
            muscles_sto.push(format!("/forceset/{name}/{field}"), v)?;
        }
        for (k, c) in m.body().coordinates().iter().enumerate() {
            let v: Vec<f64> = r.muscles.iter().map(|o| o[j].moment_arms[k]).collect();
            muscles_csv.push(format!("{name}_moment_arm_{}", c.name), v.clone())?;
            muscles_sto.push(format!("/forceset/{name}/moment_arm/{}", c.name), v)?;
        }
    }
    let mut files: Vec<(String, String)> = vec![
        (
            "states.sto".into(),
            sto_text(&format!("{}_states", p.name), &header, &states_sto),
        ),
        ("states.csv".into(), states_csv.to_csv()),
        (
            "muscles.sto".into(),
            sto_text(&format!("{}_muscles", p.name), &header, &muscles_sto),
        ),
        ("muscles.csv".into(), muscles_csv.to_csv()),
    ];
    files.extend(sim_plots(p, run));
    let mut names: Vec<String> = files.iter().map(|(n, _)| n.clone()).collect();
    names.push("summary.json".into());
    let deviation_from_solution = run.reference.as_ref().and_then(|(t, x)| {
        // compare where the output times are the solution's node times
        (r.times.len() <= t.len() && r.times.iter().zip(t).all(|(a, b)| a == b))
            .then(|| deviation(m, &r.states, x))
    });
    let summary = SimSummary {
        hilltop_version: env!("CARGO_PKG_VERSION"),
        problem: &p.name,
        problem_file: &p.source,
        problem_hash: p.hash_hex(),
        model: &p.model.origin,
        status: status.to_string(),
        success: success(run),
        message: if success(run) {
            String::new()
        } else {
            r.status.to_string()
        },
        integrator: method_name(&run.settings),
        rtol,
        atol,
        controls_file: &run.controls_file,
        interpolation: interpolation_name(run.interpolation),
        control_columns: m
            .control_names()
            .iter()
            .cloned()
            .zip(run.columns.0.iter().cloned())
            .collect(),
        ignored_columns: &run.columns.1,
        t_start: r.times.first().copied().unwrap_or(f64::NAN),
        t_end: run.t_end,
        t_reached: r.t_final,
        output_times: r.times.len(),
        stats: r.stats.into(),
        wall_s: run.wall.as_secs_f64(),
        initial_state: m
            .state_names()
            .iter()
            .zip(&r.initial_state)
            .zip(&run.initial_sources)
            .map(|((n, &v), &s)| InitialOut {
                state: n.clone(),
                value: v,
                source: s,
            })
            .collect(),
        deviation_from_solution,
        source_status: run.source_status.as_deref(),
        outputs: names,
    };
    write_files_and_summary(dir, &files, &[], &summary, false)
}
