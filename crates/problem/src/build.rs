//! The optimal-control problem and the initial guess of a checked [`Problem`].

use hilltop_collocation::{
    Constraint, Duration, EffortTerm, Goal, Ocp, Phase, TermSpec, Trajectory, Var,
};

use super::model::{activation_state, fiber_state, speed_state};
use super::schema::GuessKind;
use super::terms::{AverageSpeedTerm, DurationTerm, MetabolicTerm, TorqueTrackTerm, TrackTerm};
use super::{GoalDetail, PhaseSpec, Problem};
use crate::grf::GrfTrackTerm;
use crate::sto::{DataTable, VarRef, degree_factor, read_trajectory};

/// Largest number of controls one effort term reads (the collocation dual size limit).
const EFFORT_CHUNK: usize = hilltop_collocation::term::MAX_DIRECTIONS;

/// Builds the hilltop-collocation problem: one phase per `[[phase]]` on the problem's dynamics,
/// with its bounds, boundary conditions, goals (each collocation goal named after its problem
/// goal, so the objective breakdown is per goal) and constraints.
pub fn build_ocp(p: &Problem) -> Ocp {
    let model = p.dynamics.clone();
    let mut phases = Vec::new();
    for (pi, ph) in p.phases.iter().enumerate() {
        let mut phase = Phase::new(ph.name.clone(), model.clone(), ph.duration);
        phase.state_bounds = ph.state_bounds.clone();
        phase.control_bounds = ph.control_bounds.clone();
        phase.initial_bounds = ph.initial_bounds.clone();
        phase.final_bounds = ph.final_bounds.clone();
        phase.equilibrium = ph.equilibrium.clone();
        phase.periodicity = ph.periodicity.clone();
        phase.link = ph.link.clone().unwrap_or_default();
        let fixed = matches!(ph.duration, Duration::Fixed(_));
        for g in p.goals.iter().filter(|g| g.phases.contains(&pi)) {
            let name = g.name.clone();
            match &g.detail {
                GoalDetail::Effort { controls } => {
                    for chunk in controls.chunks(EFFORT_CHUNK) {
                        let spec = TermSpec::new(
                            name.clone(),
                            Vec::new(),
                            chunk.iter().map(|&(j, _)| Var::Control(j)).collect(),
                            EffortTerm {
                                sqrt_w: chunk.iter().map(|&(_, w)| w.sqrt()).collect(),
                            },
                        )
                        .linear();
                        phase.goals.push(Goal::Integrand {
                            spec,
                            weight: g.weight,
                            squared: true,
                        });
                    }
                }
                GoalDetail::TrackStates { items } => {
                    for it in items {
                        let mut spec = TermSpec::new(
                            name.clone(),
                            Vec::new(),
                            vec![Var::State(it.state), Var::Time],
                            TrackTerm {
                                reference: it.reference.clone(),
                                sqrt_w: it.factor.sqrt(),
                            },
                        );
                        if fixed {
                            spec = spec.linear();
                        }
                        phase.goals.push(Goal::Integrand {
                            spec,
                            weight: g.weight,
                            squared: true,
                        });
                    }
                }
                GoalDetail::TrackTorque {
                    coordinate,
                    muscles,
                    reference,
                } => {
                    let body = &p.model.body;
                    let mut deps: Vec<usize> = muscles
                        .iter()
                        .flat_map(|&m| body.muscle_dependencies(m).iter().copied())
                        .collect();
                    deps.sort_unstable();
                    deps.dedup();
                    let ms: Vec<_> = muscles.iter().map(|&m| (m, p.model.muscles[m])).collect();
                    let damped = ms.iter().any(|(_, m)| m.params.d_sec != 0.0);
                    let coord = |k: usize| body.coordinates()[k].name.clone();
                    let st = |n: &str| p.dynamics.state(n).unwrap_or(usize::MAX);
                    let mnames = p.model.muscle_names();
                    let mut inputs: Vec<Var> =
                        deps.iter().map(|&k| Var::State(st(&coord(k)))).collect();
                    inputs.extend(
                        muscles
                            .iter()
                            .map(|&m| Var::State(st(&fiber_state(&mnames[m])))),
                    );
                    if damped {
                        inputs.extend(
                            deps.iter()
                                .map(|&k| Var::State(st(&speed_state(&coord(k))))),
                        );
                        inputs.extend(
                            muscles
                                .iter()
                                .map(|&m| Var::StateDot(st(&fiber_state(&mnames[m])))),
                        );
                    }
                    inputs.push(Var::Time);
                    let spec = TermSpec::new(
                        name.clone(),
                        Vec::new(),
                        inputs,
                        TorqueTrackTerm {
                            body: body.clone(),
                            muscles: ms,
                            coordinate: *coordinate,
                            deps,
                            damped,
                            reference: reference.clone(),
                        },
                    );
                    phase.goals.push(Goal::Integrand {
                        spec,
                        weight: g.weight,
                        squared: true,
                    });
                }
                GoalDetail::TrackGrf { items } => {
                    let body = &p.model.body;
                    let groups = body.contact_groups();
                    let g_abs = body.gravity()[0].hypot(body.gravity()[1]);
                    let weight_n = body.total_mass() * g_abs;
                    let coord = |k: usize| body.coordinates()[k].name.clone();
                    let st = |n: &str| p.dynamics.state(n).unwrap_or(usize::MAX);
                    for it in items {
                        let group = groups[it.group].clone();
                        let mut inputs: Vec<Var> = group
                            .deps
                            .iter()
                            .map(|&k| Var::State(st(&coord(k))))
                            .collect();
                        inputs.extend(
                            group
                                .deps
                                .iter()
                                .map(|&k| Var::State(st(&speed_state(&coord(k))))),
                        );
                        inputs.push(Var::Time);
                        let spec = TermSpec::new(
                            name.clone(),
                            Vec::new(),
                            inputs,
                            GrfTrackTerm {
                                body: body.clone(),
                                group,
                                component: it.component,
                                reference: it.reference.clone(),
                                scale: it.factor.sqrt() / weight_n,
                            },
                        );
                        phase.goals.push(Goal::Integrand {
                            spec,
                            weight: g.weight,
                            squared: true,
                        });
                    }
                }
                GoalDetail::Metabolic { muscles, scale } => {
                    let mnames = p.model.muscle_names();
                    for &m in muscles {
                        let a = p.dynamics.state(&activation_state(&mnames[m])).unwrap_or(0);
                        let l = p.dynamics.state(&fiber_state(&mnames[m])).unwrap_or(0);
                        let spec = TermSpec::new(
                            name.clone(),
                            Vec::new(),
                            vec![Var::State(a), Var::StateDot(l)],
                            MetabolicTerm {
                                muscle: p.model.muscles[m],
                                scale: *scale,
                            },
                        );
                        phase.goals.push(Goal::Integrand {
                            spec,
                            weight: g.weight,
                            squared: false,
                        });
                    }
                }
                GoalDetail::FinalTime => {
                    let spec =
                        TermSpec::new(name.clone(), Vec::new(), vec![Var::Duration], DurationTerm)
                            .linear();
                    phase.goals.push(Goal::Endpoint {
                        spec,
                        weight: g.weight,
                        squared: false,
                    });
                }
            }
        }
        for c in p.constraints.iter().filter(|c| c.phases.contains(&pi)) {
            phase.endpoint_constraints.push(Constraint {
                spec: TermSpec::new(
                    c.name.clone(),
                    Vec::new(),
                    vec![
                        Var::InitialState(c.state),
                        Var::FinalState(c.state),
                        Var::Duration,
                    ],
                    AverageSpeedTerm,
                ),
                lower: vec![c.min],
                upper: vec![c.max],
            });
        }
        phases.push(phase);
    }
    Ocp {
        name: p.name.clone(),
        parameters: Vec::new(),
        phases,
        priors: Vec::new(),
    }
}

/// The value of a fixed (or the midpoint of a finite) boundary range.
fn boundary_value(b: hilltop_collocation::Bounds) -> Option<f64> {
    if b.lower == b.upper {
        Some(b.lower)
    } else if b.lower.is_finite() && b.upper.is_finite() {
        Some(0.5 * (b.lower + b.upper))
    } else {
        None
    }
}

/// Default of state or control `idx` (states first) when nothing else gives one: 1 for fiber
/// lengths (optimal length), else 0; clamped into the path bounds.
fn fallback(p: &Problem, ph: &PhaseSpec, idx: usize) -> f64 {
    let ns = p.dynamics.states.len();
    let (b, name) = if idx < ns {
        (ph.state_bounds[idx], &p.dynamics.states[idx].name)
    } else {
        (
            ph.control_bounds[idx - ns],
            &p.dynamics.controls[idx - ns].name,
        )
    };
    let is_fiber = p
        .model
        .muscle_names()
        .iter()
        .any(|m| fiber_state(m) == *name);
    b.clamp(if is_fiber { 1.0 } else { 0.0 })
}

/// The start and end values of every state and the controls of the problem's own guess
/// (`constant` or `linear`) for one phase.
fn formula_guess(p: &Problem, pi: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let g = &p.guess;
    let ph = &p.phases[pi];
    let ns = p.dynamics.states.len();
    let nc = p.dynamics.controls.len();
    let mut x0 = vec![0.0; ns];
    let mut x1 = vec![0.0; ns];
    for i in 0..ns {
        let s = g.start[i]
            .or(g.values[i])
            .or_else(|| boundary_value(ph.initial_bounds[i]))
            .unwrap_or_else(|| fallback(p, ph, i));
        let e = if g.kind == GuessKind::Constant {
            s
        } else {
            g.end[i]
                .or(g.values[i])
                .or_else(|| boundary_value(ph.final_bounds[i]))
                .unwrap_or(s)
        };
        x0[i] = ph.state_bounds[i].clamp(s);
        x1[i] = ph.state_bounds[i].clamp(e);
    }
    if g.average_speeds {
        let t = ph.duration.nominal();
        for c in p.model.coordinate_names() {
            let (Ok(q), Ok(v)) = (p.dynamics.state(&c), p.dynamics.state(&speed_state(&c))) else {
                continue;
            };
            if g.values[v].is_some() || g.start[v].is_some() || g.end[v].is_some() {
                continue;
            }
            let avg = (x1[q] - x0[q]) / t;
            x0[v] = avg;
            x1[v] = avg;
        }
    }
    let u = (0..nc)
        .map(|j| {
            let v = g.values[ns + j].unwrap_or_else(|| fallback(p, ph, ns + j));
            ph.control_bounds[j].clamp(v)
        })
        .collect();
    (x0, x1, u)
}

/// Turns a data table (a previous solution or any .sto/.csv with some of the model's
/// variables) into a guess trajectory for phase `pi`: the exact trajectory when the table is a
/// complete Hilltop solution of this model, else the table's columns on its own time grid
/// (time shifted to start at 0; rotational columns converted when in degrees) with every
/// missing variable taken from the problem's own guess.
pub fn guess_from_table(p: &Problem, pi: usize, t: &DataTable) -> Trajectory {
    guess_from_table_sources(p, pi, t).0
}

/// Which variables of a guess came from a table.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GuessSources {
    /// The table is a complete Hilltop solution of this model: used as saved.
    pub complete: bool,
    /// State and control names whose values came from the table.
    pub from_table: Vec<String>,
    /// State and control names filled by the problem's `[guess]` rules.
    pub from_rules: Vec<String>,
    /// Fiber lengths the table lacks, set by the fiber-equilibrium rule (not in `from_rules`
    /// then).
    pub equilibrium: Vec<String>,
}

/// [`guess_from_table`] and which variables came from the table.
pub fn guess_from_table_sources(
    p: &Problem,
    pi: usize,
    t: &DataTable,
) -> (Trajectory, GuessSources) {
    if let Some(mut tr) = read_trajectory(t, &p.labels) {
        tr.phase = p.phases[pi].name.clone();
        let from_table = tr
            .state_names
            .iter()
            .chain(&tr.control_names)
            .cloned()
            .collect();
        let src = GuessSources {
            complete: true,
            from_table,
            from_rules: Vec::new(),
            equilibrium: Vec::new(),
        };
        return (tr, src);
    }
    let ns = p.dynamics.states.len();
    let nc = p.dynamics.controls.len();
    let (x0, x1, u) = formula_guess(p, pi);
    let t0 = t.time[0];
    let time: Vec<f64> = t.time.iter().map(|x| x - t0).collect();
    let duration = time.last().copied().unwrap_or(0.0);
    let mut scol: Vec<Option<Vec<f64>>> = vec![None; ns];
    let mut ccol: Vec<Option<&[f64]>> = vec![None; nc];
    for (c, l) in t.labels.iter().enumerate() {
        match p.labels.lookup(l) {
            Some(VarRef::State(i)) => {
                let f = degree_factor(&p.labels, i, t.in_degrees);
                scol[i] = Some(t.columns[c].iter().map(|v| v * f).collect());
            }
            Some(VarRef::Control(j)) => ccol[j] = Some(&t.columns[c]),
            None => {}
        }
    }
    let nrow = time.len();
    let states = (0..nrow)
        .map(|k| {
            let s = if duration > 0.0 {
                time[k] / duration
            } else {
                0.0
            };
            (0..ns)
                .map(|i| match &scol[i] {
                    Some(c) => c[k],
                    None => x0[i] + s * (x1[i] - x0[i]),
                })
                .collect()
        })
        .collect();
    let controls = (0..nrow)
        .map(|k| (0..nc).map(|j| ccol[j].map_or(u[j], |c| c[k])).collect())
        .collect();
    let mut src = GuessSources::default();
    let names = p.labels.state_names.iter().chain(&p.labels.control_names);
    let given = scol
        .iter()
        .map(Option::is_some)
        .chain(ccol.iter().map(Option::is_some));
    for (n, g) in names.zip(given) {
        if g {
            src.from_table.push(n.clone());
        } else {
            src.from_rules.push(n.clone());
        }
    }
    let tr = Trajectory {
        phase: p.phases[pi].name.clone(),
        duration,
        time: time.clone(),
        state_names: p.labels.state_names.clone(),
        states,
        point_time: time,
        control_names: p.labels.control_names.clone(),
        controls,
        state_derivatives: Vec::new(),
        parameters: Vec::new(),
    };
    (tr, src)
}

/// Nodes of a guess with equilibrium fibers.
pub const EQUILIBRIUM_GUESS_NODES: usize = 101;

/// Puts every fiber length of `g` at static equilibrium (hilltop-muscle's
/// `equilibrium_fiber_length`: Eq. 41 with zero velocities, shortest root) for the node's
/// activation and muscle length, with backward-difference derivatives on the node grid; only
/// the fiber states in `only` when given. Returns the fiber states it set.
fn equilibrate_fibers(
    p: &Problem,
    g: &mut Trajectory,
    only: Option<&[String]>,
) -> Result<Vec<String>, String> {
    let mut set = Vec::new();
    let col = |g: &Trajectory, n: &str| g.state_names.iter().position(|s| s == n);
    let qcols: Vec<Option<usize>> = p
        .model
        .coordinate_names()
        .iter()
        .map(|c| col(g, c))
        .collect();
    let time = g.time.clone();
    let mut q = vec![0.0; qcols.len()];
    for (m, name) in p.model.muscle_names().iter().enumerate() {
        let (Some(a), Some(l)) = (col(g, &activation_state(name)), col(g, &fiber_state(name)))
        else {
            continue;
        };
        if only.is_some_and(|o| !o.contains(&fiber_state(name))) {
            continue;
        }
        set.push(fiber_state(name));
        g.set_state_with(l, |k, s| {
            for (qj, c) in q.iter_mut().zip(&qcols) {
                *qj = c.map_or(0.0, |i| s[i]);
            }
            let lm = p.model.body.muscle_length(m, &q);
            let act = s[a].clamp(0.0, 1.0);
            p.model.muscles[m]
                .equilibrium_fiber_length(act, lm)
                .map_err(|e| {
                    format!(
                        "fiber equilibrium of `{name}` at t = {} s (a = {act}, L_m = {lm} m): {e}",
                        time[k]
                    )
                })
        })?;
    }
    Ok(set)
}

/// One guess trajectory per phase: from `file` (overriding the problem's guess) or the
/// problem's `[guess]`. Errors only when fiber equilibrium cannot be found.
pub fn build_guess(
    p: &Problem,
    ocp: &Ocp,
    file: Option<&DataTable>,
) -> Result<Vec<Trajectory>, String> {
    build_guess_sources(p, ocp, file).map(|(g, _)| g)
}

/// [`build_guess`] and, when a table was used, which variables came from it (the first
/// phase's). A table's values are never replaced (issue 13, finding 4): the fiber-equilibrium
/// rule (`fibers = "equilibrium"`, or `"auto"` for fibers without a `[guess]` value) fills only
/// the fiber lengths the table lacks, so a saved `solution.sto` restarts from the solution
/// itself (the SQP estimates its multipliers and stops at iteration 0).
pub fn build_guess_sources(
    p: &Problem,
    ocp: &Ocp,
    file: Option<&DataTable>,
) -> Result<(Vec<Trajectory>, Option<GuessSources>), String> {
    let file = file.or(p.guess.file.as_ref().map(|f| &f.table));
    let mut sources = None;
    let guesses = (0..p.phases.len())
        .map(|pi| match file {
            Some(t) if t.time.len() >= 2 => {
                let (mut g, mut src) = guess_from_table_sources(p, pi, t);
                // Fibers the table lacks: every one (`equilibrium`), or those without a value
                // (`auto`, the default rule).
                let missing: Vec<String> = if p.guess.fiber_equilibrium {
                    src.from_rules.clone()
                } else {
                    p.guess
                        .default_fibers
                        .iter()
                        .filter(|n| src.from_rules.contains(n))
                        .cloned()
                        .collect()
                };
                if !missing.is_empty() {
                    src.equilibrium = equilibrate_fibers(p, &mut g, Some(&missing))?;
                }
                src.from_table.retain(|n| !src.equilibrium.contains(n));
                src.from_rules.retain(|n| !src.equilibrium.contains(n));
                sources.get_or_insert(src);
                Ok(g)
            }
            _ => {
                let (x0, x1, u) = formula_guess(p, pi);
                let some = p.guess.fiber_equilibrium || !p.guess.default_fibers.is_empty();
                let nodes = if some { EQUILIBRIUM_GUESS_NODES } else { 2 };
                let mut g = Trajectory::linear_guess(&ocp.phases[pi], nodes, &x0, &x1, &u)
                    .map_err(|e| e.to_string())?;
                if p.guess.fiber_equilibrium {
                    equilibrate_fibers(p, &mut g, None)?;
                } else if some {
                    equilibrate_fibers(p, &mut g, Some(&p.guess.default_fibers))?;
                }
                Ok(g)
            }
        })
        .collect::<Result<Vec<_>, String>>()?;
    Ok((guesses, sources))
}

/// The console line on where a guess table's values went, e.g. `guess: 1 of 8 variables from
/// q.csv (q); from the problem's [guess]: q_dot, ...; fiber lengths from the equilibrium rule:
/// muscle1_l, muscle2_l`.
pub fn describe_guess(file: &str, src: &GuessSources) -> String {
    let total = src.from_table.len() + src.from_rules.len() + src.equilibrium.len();
    let mut s = format!(
        "guess: {} of {total} variables from {file} ({})",
        src.from_table.len(),
        if src.complete {
            "a complete Hilltop solution".to_string()
        } else {
            src.from_table.join(", ")
        }
    );
    if !src.from_rules.is_empty() {
        s.push_str("; from the problem's [guess]: ");
        s.push_str(&src.from_rules.join(", "));
    }
    if !src.equilibrium.is_empty() {
        s.push_str("; fiber lengths from the equilibrium rule: ");
        s.push_str(&src.equilibrium.join(", "));
    }
    s
}
