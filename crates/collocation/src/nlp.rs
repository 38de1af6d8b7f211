//! The transcribed problem as a sparse NLP ([`hilltop_sqp::Nlp`]).
//!
//! Construction ([`CollocationNlp::new`]) does all symbolic work once: it instantiates every term
//! at every evaluation point ("instances"), gives each instance its derivative directions (the
//! distinct non-constant inputs, each a fixed linear combination of decision variables, plus the
//! duration when it is free), builds the Jacobian pattern and the upper-triangle Hessian pattern,
//! and precomputes for every instance the list `(local entry, position in the value array,
//! coefficient)` that scatters its dense local derivatives into the NLP arrays.
//!
//! Value callbacks then evaluate each instance with static-size duals and scatter; they allocate
//! nothing (all scratch is owned by the NLP and the per-term evaluators).
//!
//! Chain rule: an instance's directions are `a = C z` (constant `C`), the term sees
//! `w = w(a)` (a rate `a_d / T` when the duration is free), so
//! `dF/dz = dF/da C` and `H_z = C^T H_a C`, with `H_a` the Hessian of
//! `sum_r weight_r out_r` (Lagrange multipliers for constraint rows, `sigma` times quadrature and
//! goal weights for goals) from one `Dual2SVec64` evaluation.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use hilltop_sqp::{CscPattern, EvalError, HessianBlock, Nlp};

use crate::builtin::{Defect, EffortTerm, Tracking, interpolate};
use crate::error::{CollocationError, invalid_problem};
use crate::problem::{Duration, Goal, Ocp, Tracked, Var};
use crate::term::{
    Combine, DynTerm, LinearTerm, MAX_DIRECTIONS, Plan, Src, TermEvaluator, TermSpec,
};
use crate::transcription::{PhaseLayout, Scheme, Transcription};

const NONE: usize = usize::MAX;

#[derive(Clone, Copy, Debug, Default)]
struct Span {
    start: u32,
    end: u32,
}

impl Span {
    fn new(start: usize, end: usize) -> Self {
        Span {
            start: start as u32,
            end: end as u32,
        }
    }
    fn r(self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }
    fn len(self) -> usize {
        (self.end - self.start) as usize
    }
}

/// `dst[dst] += coeff * src[src]`.
#[derive(Clone, Copy, Debug)]
struct Scatter {
    src: u32,
    dst: u32,
    coeff: f64,
}

/// Where a term input comes from, before directions are assigned.
#[derive(Clone, Debug)]
enum Resolved {
    Const(f64),
    /// Linear combination of decision variables; `rate`: divided by the free duration.
    Combo(Vec<(usize, f64)>, bool),
    /// The free duration.
    Duration,
}

#[derive(Clone, Copy, Debug)]
struct Objective {
    weight: f64,
    square: bool,
}

struct Pending {
    /// Phase index (`NONE` for problem-level goals).
    phase: usize,
    term: Arc<dyn DynTerm>,
    label: String,
    node: usize,
    inputs: Vec<Resolved>,
    data: Vec<f64>,
    /// Constraint rows per output (`NONE`: output unused); empty for goals.
    rows: Vec<usize>,
    objective: Option<Objective>,
    /// Goal integrand whose weight contains `h = T / N` with a free `T`.
    time_weighted: bool,
    linear: bool,
}

#[derive(Clone, Copy, Debug)]
struct Inst {
    eval: u32,
    label: u32,
    node: u32,
    src: Span,
    dirs: Span,
    data: Span,
    rows: Span,
    objective: Option<Objective>,
    tdir: Option<u32>,
    nonlinear: bool,
    jac: Span,
    hess: Span,
    blk: Span,
    grad: Span,
    nout: u32,
}

#[derive(Default)]
struct Scratch {
    dirs: Vec<f64>,
    out: Vec<f64>,
    jac: Vec<f64>,
    grad: Vec<f64>,
    hess: Vec<f64>,
    w: Vec<f64>,
}

/// What a phase looks like in the decision vector (for trajectories and guesses).
#[derive(Clone, Debug)]
pub(crate) struct PhaseInfo {
    pub name: String,
    pub layout: PhaseLayout,
    pub state_names: Vec<String>,
    pub control_names: Vec<String>,
    pub duration: Duration,
    /// Model parameter index -> problem parameter index.
    pub param_map: Vec<usize>,
}

/// The transcribed problem. Implements [`hilltop_sqp::Nlp`].
pub struct CollocationNlp {
    name: String,
    transcription: Transcription,
    pub(crate) phases: Vec<PhaseInfo>,
    pub(crate) param_offset: usize,
    pub(crate) param_names: Vec<String>,
    pub(crate) param_guess: Vec<f64>,
    n: usize,
    m: usize,
    x_lower: Vec<f64>,
    x_upper: Vec<f64>,
    c_lower: Vec<f64>,
    c_upper: Vec<f64>,
    var_names: Vec<String>,
    row_names: Vec<String>,
    evals: Vec<Box<dyn TermEvaluator>>,
    insts: Vec<Inst>,
    srcs: Vec<Src>,
    dir_ranges: Vec<Span>,
    combos: Vec<(u32, f64)>,
    data: Vec<f64>,
    out_rows: Vec<usize>,
    jac_map: Vec<Scatter>,
    hess_map: Vec<Scatter>,
    blk_map: Vec<Scatter>,
    grad_map: Vec<Scatter>,
    jac_pat: CscPattern,
    hess_pat: CscPattern,
    blocks: Vec<HessianBlock>,
    block_total: usize,
    labels: Vec<String>,
    s: Scratch,
    gauss_newton: bool,
    /// Stop request checked every [`CANCEL_CHECK_EVERY`] term instances of an evaluation.
    cancel: Option<Arc<AtomicBool>>,
}

/// How many term instances (or mesh points during transcription) pass between two looks at the
/// cancel flag: one atomic load per block of this many (the cost of that load was not
/// measured separately; the benchmarks include it).
pub const CANCEL_CHECK_EVERY: usize = 256;

/// The message of the [`EvalError`] an evaluation returns when the cancel flag is set.
pub const CANCELLED_EVALUATION: &str = "cancelled through the cancel flag (during an evaluation)";

fn is_set(flag: Option<&Arc<AtomicBool>>) -> bool {
    flag.is_some_and(|f| f.load(Ordering::Relaxed))
}

impl std::fmt::Debug for CollocationNlp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CollocationNlp")
            .field("name", &self.name)
            .field("transcription", &self.transcription)
            .field("variables", &self.n)
            .field("constraints", &self.m)
            .field("jacobian_nnz", &self.jac_pat.nnz())
            .field("hessian_nnz", &self.hess_pat.nnz())
            .finish()
    }
}

/// Sizes of a transcribed problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NlpSizes {
    /// Variables.
    pub variables: usize,
    /// Constraint rows.
    pub constraints: usize,
    /// Stored Jacobian entries.
    pub jacobian_nnz: usize,
    /// Stored upper-triangle Hessian entries.
    pub hessian_nnz: usize,
    /// Term instances (term x evaluation point).
    pub instances: usize,
    /// Dense Hessian blocks handed to the SQP.
    pub hessian_blocks: usize,
}

/// Where evaluation point `c` of a phase reads its inputs.
#[derive(Clone, Copy, Debug)]
enum At {
    Point(usize),
    Equilibrium,
    Endpoint,
}

struct PhaseCtx<'a> {
    lay: &'a PhaseLayout,
    fixed_t: Option<f64>,
    pmap: &'a [usize],
    param_offset: usize,
}

impl PhaseCtx<'_> {
    fn resolve(&self, v: Var, at: At) -> Resolved {
        let lay = self.lay;
        let n = lay.intervals as f64;
        let one = |z: usize| Resolved::Combo(vec![(z, 1.0)], false);
        let first = lay.points().start;
        match (v, at) {
            (Var::Param(j), _) => one(self.param_offset + self.pmap[j]),
            (Var::Duration, _) => match self.fixed_t {
                Some(t) => Resolved::Const(t),
                None => Resolved::Duration,
            },
            (Var::InitialState(i), _) => one(lay.state(0, i)),
            (Var::FinalState(i), _) => one(lay.state(lay.intervals, i)),
            (Var::State(i), At::Equilibrium) => one(lay.state(0, i)),
            (Var::StateDot(_), At::Equilibrium) => Resolved::Const(0.0),
            (Var::Control(j), At::Equilibrium) => one(lay.control(first, j)),
            (Var::Time, At::Equilibrium) => Resolved::Const(0.0),
            (Var::State(i), At::Point(c)) => match lay.scheme {
                Scheme::Midpoint => Resolved::Combo(
                    vec![(lay.state(c, i), 0.5), (lay.state(c - 1, i), 0.5)],
                    false,
                ),
                _ => one(lay.state(c, i)),
            },
            (Var::StateDot(i), At::Point(c)) => match lay.scheme {
                Scheme::Trapezoidal => one(lay.derivative(c, i).expect("trapezoidal layout")),
                _ => match self.fixed_t {
                    Some(t) => {
                        let g = n / t;
                        Resolved::Combo(
                            vec![(lay.state(c, i), g), (lay.state(c - 1, i), -g)],
                            false,
                        )
                    }
                    None => {
                        Resolved::Combo(vec![(lay.state(c, i), n), (lay.state(c - 1, i), -n)], true)
                    }
                },
            },
            (Var::Control(j), At::Point(c)) => one(lay.control(c, j)),
            (Var::Time, At::Point(c)) => {
                let frac = lay.point_fraction(c);
                match self.fixed_t {
                    Some(t) => Resolved::Const(frac * t),
                    None => Resolved::Combo(vec![(lay.duration.expect("free"), frac)], false),
                }
            }
            // Validation keeps node variables out of endpoint terms.
            (_, At::Endpoint) => Resolved::Const(f64::NAN),
        }
    }
}

struct Builder {
    pend: Vec<Pending>,
    c_lower: Vec<f64>,
    c_upper: Vec<f64>,
    row_names: Vec<String>,
}

impl Builder {
    fn add_row(&mut self, name: String, lower: f64, upper: f64) -> usize {
        self.c_lower.push(lower);
        self.c_upper.push(upper);
        self.row_names.push(name);
        self.row_names.len() - 1
    }
}

impl CollocationNlp {
    /// Transcribes `ocp` (validated first) with `transcription`.
    pub fn new(ocp: &Ocp, transcription: Transcription) -> Result<Self, CollocationError> {
        Self::new_cancellable(ocp, transcription, None)
    }

    /// As [`Self::new`], but looks at `cancel` every [`CANCEL_CHECK_EVERY`] mesh points and
    /// term instances and returns [`CollocationError::Cancelled`] once it is set (transcribing
    /// 10^5 intervals takes seconds). The flag is kept: every later evaluation (objective,
    /// gradient, constraints, Jacobian, Hessian) checks it too and returns an [`EvalError`]
    /// with [`CANCELLED_EVALUATION`] once it is set.
    pub fn new_cancellable(
        ocp: &Ocp,
        transcription: Transcription,
        cancel: Option<Arc<AtomicBool>>,
    ) -> Result<Self, CollocationError> {
        ocp.validate()?;
        let n_int = transcription.intervals;
        if n_int == 0 {
            return Err(invalid_problem(
                &ocp.name,
                "the mesh needs at least 1 interval",
            ));
        }
        let scheme = transcription.scheme;

        // ---- layout and variable bounds
        let mut phases = Vec::new();
        let mut offset = 0;
        for ph in &ocp.phases {
            let m = &ph.model;
            let free = matches!(ph.duration, Duration::Free { .. });
            let lay = PhaseLayout::new(
                scheme,
                n_int,
                m.states.len(),
                m.controls.len(),
                offset,
                free,
            );
            offset = lay.end;
            let param_map = m
                .parameters
                .iter()
                .map(|p| ocp.parameter(p))
                .collect::<Result<Vec<_>, _>>()?;
            phases.push(PhaseInfo {
                name: ph.name.clone(),
                layout: lay,
                state_names: m.states.iter().map(|v| v.name.clone()).collect(),
                control_names: m.controls.iter().map(|v| v.name.clone()).collect(),
                duration: ph.duration,
                param_map,
            });
        }
        let param_offset = offset;
        let n = offset + ocp.parameters.len();
        let mut x_lower = vec![f64::NEG_INFINITY; n];
        let mut x_upper = vec![f64::INFINITY; n];
        let mut var_names = vec![String::new(); n];
        for (ph, info) in ocp.phases.iter().zip(&phases) {
            let lay = &info.layout;
            let m = &ph.model;
            for k in 0..lay.num_nodes() {
                for i in 0..lay.nx {
                    let mut b = ph.state_bounds[i];
                    if k == 0 {
                        b = b.intersect(&ph.initial_bounds[i]);
                    }
                    if k == n_int {
                        b = b.intersect(&ph.final_bounds[i]);
                    }
                    if !b.is_valid() {
                        return Err(invalid_problem(
                            &ph.name,
                            format!(
                                "state '{}' has empty bounds at node {k} (initial and final \
                                 bounds conflict with a one-interval mesh?)",
                                m.states[i].name
                            ),
                        ));
                    }
                    let z = lay.state(k, i);
                    x_lower[z] = b.lower;
                    x_upper[z] = b.upper;
                    var_names[z] = format!("{}: {} @ node {k}", ph.name, m.states[i].name);
                }
                if let Some(_d) = lay.derivatives {
                    for i in 0..lay.nx {
                        let z = lay.derivative(k, i).expect("trapezoidal");
                        x_lower[z] = ph.derivative_bounds[i].lower;
                        x_upper[z] = ph.derivative_bounds[i].upper;
                        var_names[z] = format!("{}: d{}/dt @ node {k}", ph.name, m.states[i].name);
                    }
                }
            }
            for c in lay.points() {
                for j in 0..lay.nu {
                    let z = lay.control(c, j);
                    x_lower[z] = ph.control_bounds[j].lower;
                    x_upper[z] = ph.control_bounds[j].upper;
                    var_names[z] = format!("{}: {} @ point {c}", ph.name, m.controls[j].name);
                }
            }
            if let (Some(z), Duration::Free { bounds, .. }) = (lay.duration, ph.duration) {
                x_lower[z] = bounds.lower;
                x_upper[z] = bounds.upper;
                var_names[z] = format!("{}: duration", ph.name);
            }
        }
        for (j, p) in ocp.parameters.iter().enumerate() {
            x_lower[param_offset + j] = p.bounds.lower;
            x_upper[param_offset + j] = p.bounds.upper;
            var_names[param_offset + j] = format!("parameter {}", p.name);
        }

        // ---- instances and rows
        let mut b = Builder {
            pend: Vec::new(),
            c_lower: Vec::new(),
            c_upper: Vec::new(),
            row_names: Vec::new(),
        };
        for (pi, (ph, info)) in ocp.phases.iter().zip(&phases).enumerate() {
            let lay = &info.layout;
            let m = &*ph.model;
            let fixed_t = match ph.duration {
                Duration::Fixed(t) => Some(t),
                Duration::Free { .. } => None,
            };
            let ctx = PhaseCtx {
                lay,
                fixed_t,
                pmap: &info.param_map,
                param_offset,
            };
            let h_nominal = ph.duration.nominal() / n_int as f64;
            let resolve_all = |spec: &TermSpec, at: At| -> Vec<Resolved> {
                spec.inputs.iter().map(|&v| ctx.resolve(v, at)).collect()
            };
            // Goal weight at a point: quadrature weight times h (h folded in when T is fixed).
            let quad = |c: usize| -> (f64, bool) {
                match fixed_t {
                    Some(_) => (lay.quadrature(c) * h_nominal, false),
                    None => (lay.quadrature(c) / n_int as f64, true),
                }
            };
            for c in lay.points() {
                if c.is_multiple_of(CANCEL_CHECK_EVERY) && is_set(cancel.as_ref()) {
                    return Err(CollocationError::Cancelled);
                }
                // Trapezoidal defects of interval c (between nodes c-1 and c).
                if scheme == Scheme::Trapezoidal && c >= 1 {
                    for i in 0..lay.nx {
                        let row = b.add_row(
                            format!("{}: defect {} @ interval {c}", ph.name, m.states[i].name),
                            0.0,
                            0.0,
                        );
                        let t_in = match fixed_t {
                            Some(t) => Resolved::Const(t),
                            None => Resolved::Duration,
                        };
                        let one = |z: usize| Resolved::Combo(vec![(z, 1.0)], false);
                        b.pend.push(Pending {
                            phase: pi,
                            term: Arc::new(Defect {
                                factor: 0.5 / n_int as f64,
                            }),
                            label: format!("defect {}", m.states[i].name),
                            node: c,
                            inputs: vec![
                                one(lay.state(c, i)),
                                one(lay.state(c - 1, i)),
                                one(lay.derivative(c, i).expect("trap")),
                                one(lay.derivative(c - 1, i).expect("trap")),
                                t_in,
                            ],
                            data: Vec::new(),
                            rows: vec![row],
                            objective: None,
                            time_weighted: false,
                            linear: fixed_t.is_some(),
                        });
                    }
                }
                // Dynamics rows.
                let first_row = b.c_lower.len();
                for (r, name) in m.residuals.iter().enumerate() {
                    let label = match scheme {
                        Scheme::Midpoint => format!("{}: {name} @ interval {c}", ph.name),
                        _ => format!("{}: {name} @ node {c}", ph.name),
                    };
                    let row = b.add_row(label, 0.0, 0.0);
                    debug_assert_eq!(row, first_row + r);
                }
                for spec in &m.terms {
                    b.pend.push(Pending {
                        phase: pi,
                        term: spec.term.clone(),
                        label: spec.name.clone(),
                        node: c,
                        inputs: resolve_all(spec, At::Point(c)),
                        data: Vec::new(),
                        rows: spec.rows.iter().map(|&r| first_row + r).collect(),
                        objective: None,
                        time_weighted: false,
                        linear: spec.linear,
                    });
                }
                // Path constraints.
                for pc in &ph.path_constraints {
                    let rows = (0..pc.spec.num_outputs())
                        .map(|r| {
                            b.add_row(
                                format!("{}: {}[{r}] @ point {c}", ph.name, pc.spec.name),
                                pc.lower[r],
                                pc.upper[r],
                            )
                        })
                        .collect();
                    b.pend.push(Pending {
                        phase: pi,
                        term: pc.spec.term.clone(),
                        label: pc.spec.name.clone(),
                        node: c,
                        inputs: resolve_all(&pc.spec, At::Point(c)),
                        data: Vec::new(),
                        rows,
                        objective: None,
                        time_weighted: false,
                        linear: pc.spec.linear,
                    });
                }
                // Integral goals.
                let (qw, tw) = quad(c);
                for g in &ph.goals {
                    match g {
                        Goal::Effort { weights } => {
                            b.pend.push(Pending {
                                phase: pi,
                                term: Arc::new(EffortTerm {
                                    sqrt_w: weights.iter().map(|w| w.1.sqrt()).collect(),
                                }),
                                label: "effort".into(),
                                node: c,
                                inputs: weights
                                    .iter()
                                    .map(|w| ctx.resolve(Var::Control(w.0), At::Point(c)))
                                    .collect(),
                                data: Vec::new(),
                                rows: Vec::new(),
                                objective: Some(Objective {
                                    weight: qw,
                                    square: true,
                                }),
                                time_weighted: tw,
                                linear: true,
                            });
                        }
                        Goal::Tracking {
                            target,
                            times,
                            values,
                            weight,
                        } => {
                            let t = lay.point_fraction(c) * ph.duration.nominal();
                            let (v, name) = match *target {
                                Tracked::State(i) => (Var::State(i), &m.states[i].name),
                                Tracked::Control(j) => (Var::Control(j), &m.controls[j].name),
                            };
                            b.pend.push(Pending {
                                phase: pi,
                                term: Arc::new(Tracking),
                                label: format!("tracking {name}"),
                                node: c,
                                inputs: vec![ctx.resolve(v, At::Point(c))],
                                data: vec![interpolate(times, values, t)],
                                rows: Vec::new(),
                                objective: Some(Objective {
                                    weight: qw * weight,
                                    square: true,
                                }),
                                time_weighted: tw,
                                linear: true,
                            });
                        }
                        Goal::Integrand {
                            spec,
                            weight,
                            squared,
                        } => {
                            b.pend.push(Pending {
                                phase: pi,
                                term: spec.term.clone(),
                                label: spec.name.clone(),
                                node: c,
                                inputs: resolve_all(spec, At::Point(c)),
                                data: Vec::new(),
                                rows: Vec::new(),
                                objective: Some(Objective {
                                    weight: qw * weight,
                                    square: *squared,
                                }),
                                time_weighted: tw,
                                linear: spec.linear,
                            });
                        }
                        _ => {}
                    }
                }
            }
            // Equilibrium rows at the first node (state derivatives zero).
            if !ph.equilibrium.is_empty() {
                let mut row_of = vec![NONE; m.residuals.len()];
                for &r in &ph.equilibrium {
                    row_of[r] = b.add_row(
                        format!("{}: equilibrium {} @ node 0", ph.name, m.residuals[r]),
                        0.0,
                        0.0,
                    );
                }
                for spec in &m.terms {
                    if spec.rows.iter().all(|&r| row_of[r] == NONE) {
                        continue;
                    }
                    b.pend.push(Pending {
                        phase: pi,
                        term: spec.term.clone(),
                        label: format!("{} (equilibrium)", spec.name),
                        node: 0,
                        inputs: resolve_all(spec, At::Equilibrium),
                        data: Vec::new(),
                        rows: spec.rows.iter().map(|&r| row_of[r]).collect(),
                        objective: None,
                        time_weighted: false,
                        linear: spec.linear,
                    });
                }
            }
            // Periodicity / symmetry.
            for p in &ph.periodicity {
                let row = b.add_row(
                    format!(
                        "{}: periodicity {} <- {}",
                        ph.name, m.states[p.final_state].name, m.states[p.initial_state].name
                    ),
                    0.0,
                    0.0,
                );
                b.pend.push(Pending {
                    phase: pi,
                    term: Arc::new(LinearTerm::new(2, vec![1.0, -p.sign], vec![-p.offset])),
                    label: "periodicity".into(),
                    node: n_int,
                    inputs: vec![
                        Resolved::Combo(vec![(lay.state(n_int, p.final_state), 1.0)], false),
                        Resolved::Combo(vec![(lay.state(0, p.initial_state), 1.0)], false),
                    ],
                    data: Vec::new(),
                    rows: vec![row],
                    objective: None,
                    time_weighted: false,
                    linear: true,
                });
            }
            // Endpoint constraints.
            for ec in &ph.endpoint_constraints {
                let rows = (0..ec.spec.num_outputs())
                    .map(|r| {
                        b.add_row(
                            format!("{}: {}[{r}]", ph.name, ec.spec.name),
                            ec.lower[r],
                            ec.upper[r],
                        )
                    })
                    .collect();
                b.pend.push(Pending {
                    phase: pi,
                    term: ec.spec.term.clone(),
                    label: ec.spec.name.clone(),
                    node: n_int,
                    inputs: resolve_all(&ec.spec, At::Endpoint),
                    data: Vec::new(),
                    rows,
                    objective: None,
                    time_weighted: false,
                    linear: ec.spec.linear,
                });
            }
            // Endpoint goals.
            for g in &ph.goals {
                match g {
                    Goal::Endpoint {
                        spec,
                        weight,
                        squared,
                    } => b.pend.push(Pending {
                        phase: pi,
                        term: spec.term.clone(),
                        label: spec.name.clone(),
                        node: n_int,
                        inputs: resolve_all(spec, At::Endpoint),
                        data: Vec::new(),
                        rows: Vec::new(),
                        objective: Some(Objective {
                            weight: *weight,
                            square: *squared,
                        }),
                        time_weighted: false,
                        linear: spec.linear,
                    }),
                    Goal::FinalTime { weight } => b.pend.push(Pending {
                        phase: pi,
                        term: Arc::new(LinearTerm::new(1, vec![1.0], vec![0.0])),
                        label: "final time".into(),
                        node: n_int,
                        inputs: vec![ctx.resolve(Var::Duration, At::Endpoint)],
                        data: Vec::new(),
                        rows: Vec::new(),
                        objective: Some(Objective {
                            weight: *weight,
                            square: false,
                        }),
                        time_weighted: false,
                        linear: true,
                    }),
                    _ => {}
                }
            }
        }
        // Links between consecutive phases: x_start of phase k = x_end of phase k - 1.
        for (pi, ph) in ocp.phases.iter().enumerate().skip(1) {
            let (lay, prev) = (&phases[pi].layout, &phases[pi - 1].layout);
            let prev_phase = &ocp.phases[pi - 1];
            for l in &ph.link {
                let row = b.add_row(
                    format!(
                        "{}: link {} <- {}: {}",
                        ph.name,
                        ph.model.states[l.state].name,
                        prev_phase.name,
                        prev_phase.model.states[l.previous_state].name
                    ),
                    0.0,
                    0.0,
                );
                b.pend.push(Pending {
                    phase: NONE,
                    term: Arc::new(LinearTerm::new(2, vec![1.0, -1.0], vec![0.0])),
                    label: "phase link".into(),
                    node: 0,
                    inputs: vec![
                        Resolved::Combo(vec![(lay.state(0, l.state), 1.0)], false),
                        Resolved::Combo(
                            vec![(prev.state(prev.intervals, l.previous_state), 1.0)],
                            false,
                        ),
                    ],
                    data: Vec::new(),
                    rows: vec![row],
                    objective: None,
                    time_weighted: false,
                    linear: true,
                });
            }
        }
        for pr in &ocp.priors {
            b.pend.push(Pending {
                phase: NONE,
                term: Arc::new(LinearTerm::new(
                    1,
                    vec![1.0 / pr.sd],
                    vec![-pr.mean / pr.sd],
                )),
                label: format!("prior {}", ocp.parameters[pr.parameter].name),
                node: 0,
                inputs: vec![Resolved::Combo(
                    vec![(param_offset + pr.parameter, 1.0)],
                    false,
                )],
                data: Vec::new(),
                rows: Vec::new(),
                objective: Some(Objective {
                    weight: pr.weight,
                    square: true,
                }),
                time_weighted: false,
                linear: true,
            });
        }
        let duration_var: Vec<Option<usize>> = phases.iter().map(|p| p.layout.duration).collect();
        Self::finish(
            ocp,
            transcription,
            phases,
            param_offset,
            n,
            (x_lower, x_upper),
            var_names,
            b,
            &duration_var,
            cancel,
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn finish(
        ocp: &Ocp,
        transcription: Transcription,
        phases: Vec<PhaseInfo>,
        param_offset: usize,
        n: usize,
        (x_lower, x_upper): (Vec<f64>, Vec<f64>),
        var_names: Vec<String>,
        b: Builder,
        duration_var: &[Option<usize>],
        cancel: Option<Arc<AtomicBool>>,
    ) -> Result<Self, CollocationError> {
        let stop = |k: usize| k.is_multiple_of(CANCEL_CHECK_EVERY) && is_set(cancel.as_ref());
        let m = b.c_lower.len();
        let mut srcs = Vec::new();
        let mut dir_ranges = Vec::new();
        let mut combos: Vec<(u32, f64)> = Vec::new();
        let mut data = Vec::new();
        let mut out_rows = Vec::new();
        let mut labels: Vec<String> = Vec::new();
        let mut label_ids: HashMap<String, u32> = HashMap::new();
        let mut term_ids: HashMap<*const (), usize> = HashMap::new();
        let mut terms: Vec<(Arc<dyn DynTerm>, usize)> = Vec::new();
        let mut insts = Vec::with_capacity(b.pend.len());
        let mut inst_vars: Vec<Vec<usize>> = Vec::with_capacity(b.pend.len());

        for (k, p) in b.pend.iter().enumerate() {
            if stop(k) {
                return Err(CollocationError::Cancelled);
            }
            // Duration variable of the phase this instance belongs to.
            let tvar = duration_var.get(p.phase).copied().flatten();
            let d0 = dir_ranges.len();
            let mut local: Vec<Vec<(usize, f64)>> = Vec::new();
            let mut tdir: Option<usize> = None;
            let mut get_tdir = |local: &mut Vec<Vec<(usize, f64)>>| -> usize {
                if let Some(t) = tdir {
                    return t;
                }
                local.push(vec![(tvar.expect("a free duration has a variable"), 1.0)]);
                tdir = Some(local.len() - 1);
                local.len() - 1
            };
            let s0 = srcs.len();
            for r in &p.inputs {
                let s = match r {
                    Resolved::Const(v) => Src::Const(*v),
                    Resolved::Combo(c, rate) => {
                        let d = match local.iter().position(|l| l == c) {
                            Some(d) => d,
                            None => {
                                local.push(c.clone());
                                local.len() - 1
                            }
                        };
                        if *rate {
                            let t = get_tdir(&mut local);
                            Src::DirOverT {
                                d: d as u32,
                                t: t as u32,
                                factor: 1.0,
                            }
                        } else {
                            Src::Dir(d as u32)
                        }
                    }
                    Resolved::Duration => Src::Dir(get_tdir(&mut local) as u32),
                };
                srcs.push(s);
            }
            if p.time_weighted {
                get_tdir(&mut local);
            }
            let nd = local.len();
            if nd > MAX_DIRECTIONS {
                return Err(CollocationError::TooManyDirections {
                    term: p.label.clone(),
                    directions: nd,
                    max: MAX_DIRECTIONS,
                });
            }
            for l in &local {
                let c0 = combos.len();
                combos.extend(l.iter().map(|&(z, c)| (z as u32, c)));
                dir_ranges.push(Span::new(c0, combos.len()));
            }
            let mut vars: Vec<usize> = local.iter().flatten().map(|&(z, _)| z).collect();
            vars.sort_unstable();
            vars.dedup();
            let key = Arc::as_ptr(&p.term) as *const ();
            let eval = *term_ids.entry(key).or_insert_with(|| {
                terms.push((p.term.clone(), 0));
                terms.len() - 1
            });
            terms[eval].1 = terms[eval].1.max(nd);
            let label = *label_ids.entry(p.label.clone()).or_insert_with(|| {
                labels.push(p.label.clone());
                (labels.len() - 1) as u32
            });
            let dt0 = data.len();
            data.extend_from_slice(&p.data);
            let r0 = out_rows.len();
            out_rows.extend_from_slice(&p.rows);
            // The reduced scalar is nonlinear in the directions unless an affine term enters
            // linearly (no squares, no division by or multiplication with a free duration).
            let has_rate = srcs[s0..].iter().any(|s| matches!(s, Src::DirOverT { .. }));
            let nonlinear = !p.linear
                || p.objective.is_some_and(|o| o.square)
                || has_rate
                || (p.time_weighted && tdir.is_some());
            insts.push(Inst {
                eval: eval as u32,
                label,
                node: p.node as u32,
                src: Span::new(s0, srcs.len()),
                dirs: Span::new(d0, dir_ranges.len()),
                data: Span::new(dt0, data.len()),
                rows: Span::new(r0, out_rows.len()),
                objective: p.objective,
                tdir: if p.time_weighted {
                    tdir.map(|t| t as u32)
                } else {
                    None
                },
                nonlinear: nonlinear && nd > 0,
                jac: Span::default(),
                hess: Span::default(),
                blk: Span::default(),
                grad: Span::default(),
                nout: p.term.num_outputs() as u32,
            });
            inst_vars.push(vars);
        }

        // ---- evaluators, one per distinct term, sized for its largest instance
        let mut evals = Vec::with_capacity(terms.len());
        for (t, nd) in &terms {
            let ev = t.clone().evaluator((*nd).max(1)).ok_or_else(|| {
                CollocationError::TooManyDirections {
                    term: "a term".into(),
                    directions: *nd,
                    max: MAX_DIRECTIONS,
                }
            })?;
            evals.push(ev);
        }

        // ---- patterns
        let mut jac_entries = Vec::new();
        let mut hess_entries = Vec::new();
        for (k, (inst, vars)) in insts.iter().zip(&inst_vars).enumerate() {
            if stop(k) {
                return Err(CollocationError::Cancelled);
            }
            if inst.objective.is_none() {
                for &row in &out_rows[inst.rows.r()] {
                    if row == NONE {
                        continue;
                    }
                    for &z in vars {
                        jac_entries.push((row, z));
                    }
                }
            }
            if inst.nonlinear {
                for (a, &p) in vars.iter().enumerate() {
                    for &q in &vars[a..] {
                        hess_entries.push((p, q));
                    }
                }
            }
        }
        let jac_pat = CscPattern::from_entries(m, n, &jac_entries);
        if stop(0) {
            return Err(CollocationError::Cancelled);
        }
        let hess_pat = CscPattern::from_entries(n, n, &hess_entries);
        if stop(0) {
            return Err(CollocationError::Cancelled);
        }
        drop(jac_entries);
        drop(hess_entries);

        // ---- scatter maps
        let mut jac_map = Vec::new();
        let mut hess_map = Vec::new();
        let mut blk_map = Vec::new();
        let mut grad_map = Vec::new();
        let mut blocks = Vec::new();
        let mut block_total = 0usize;
        let mut max_nd = 1;
        let mut max_out = 1;
        for (k, (inst, vars)) in insts.iter_mut().zip(&inst_vars).enumerate() {
            if stop(k) {
                return Err(CollocationError::Cancelled);
            }
            let nd = inst.dirs.len();
            max_nd = max_nd.max(nd);
            max_out = max_out.max(inst.nout as usize);
            let dirs = &dir_ranges[inst.dirs.r()];
            let j0 = jac_map.len();
            if inst.objective.is_none() {
                for (r, &row) in out_rows[inst.rows.r()].iter().enumerate() {
                    if row == NONE {
                        continue;
                    }
                    for (d, dr) in dirs.iter().enumerate() {
                        for &(z, c) in &combos[dr.r()] {
                            let pos = jac_pat.find(row, z as usize).expect("jacobian pattern");
                            jac_map.push(Scatter {
                                src: (r * nd + d) as u32,
                                dst: pos as u32,
                                coeff: c,
                            });
                        }
                    }
                }
            } else {
                let g0 = grad_map.len();
                for (d, dr) in dirs.iter().enumerate() {
                    for &(z, c) in &combos[dr.r()] {
                        grad_map.push(Scatter {
                            src: d as u32,
                            dst: z,
                            coeff: c,
                        });
                    }
                }
                inst.grad = Span::new(g0, grad_map.len());
            }
            inst.jac = Span::new(j0, jac_map.len());
            if inst.nonlinear {
                let k = vars.len();
                let boff = block_total;
                let mut hm: Vec<Scatter> = Vec::new();
                let mut bm: Vec<Scatter> = Vec::new();
                for (d1, r1) in dirs.iter().enumerate() {
                    for (d2, r2) in dirs.iter().enumerate() {
                        let src = (d1.min(d2) * nd + d1.max(d2)) as u32;
                        for &(p, c1) in &combos[r1.r()] {
                            for &(q, c2) in &combos[r2.r()] {
                                let (p, q) = (p as usize, q as usize);
                                let lp = vars.binary_search(&p).expect("block var");
                                let lq = vars.binary_search(&q).expect("block var");
                                bm.push(Scatter {
                                    src,
                                    dst: (boff + lq * k + lp) as u32,
                                    coeff: c1 * c2,
                                });
                                if p <= q {
                                    let pos = hess_pat.find(p, q).expect("hessian pattern");
                                    hm.push(Scatter {
                                        src,
                                        dst: pos as u32,
                                        coeff: c1 * c2,
                                    });
                                }
                            }
                        }
                    }
                }
                let h0 = hess_map.len();
                hess_map.extend(merge(hm));
                inst.hess = Span::new(h0, hess_map.len());
                let b0 = blk_map.len();
                blk_map.extend(merge(bm));
                inst.blk = Span::new(b0, blk_map.len());
                blocks.push(HessianBlock { vars: vars.clone() });
                block_total += k * k;
            }
        }
        let gauss_newton = insts
            .iter()
            .filter(|i| i.objective.is_some())
            .all(|i| i.objective.is_some_and(|o| o.square) || !i.nonlinear);
        let s = Scratch {
            dirs: vec![0.0; max_nd],
            out: vec![0.0; max_out],
            jac: vec![0.0; max_out * max_nd],
            grad: vec![0.0; max_nd],
            hess: vec![0.0; max_nd * max_nd],
            w: vec![0.0; max_out],
        };
        Ok(CollocationNlp {
            name: ocp.name.clone(),
            transcription,
            param_names: ocp.parameters.iter().map(|p| p.name.clone()).collect(),
            param_guess: ocp.parameters.iter().map(|p| p.guess).collect(),
            phases,
            param_offset,
            n,
            m,
            x_lower,
            x_upper,
            c_lower: b.c_lower,
            c_upper: b.c_upper,
            var_names,
            row_names: b.row_names,
            evals,
            insts,
            srcs,
            dir_ranges,
            combos,
            data,
            out_rows,
            jac_map,
            hess_map,
            blk_map,
            grad_map,
            jac_pat,
            hess_pat,
            blocks,
            block_total,
            labels,
            s,
            gauss_newton,
            cancel,
        })
    }

    /// Sets (or replaces) the flag the evaluations check (see [`Self::new_cancellable`]).
    pub fn set_cancel_flag(&mut self, flag: Arc<AtomicBool>) {
        self.cancel = Some(flag);
    }

    /// `Err` with [`CANCELLED_EVALUATION`] when instance `k` starts a check block and the flag
    /// is set.
    #[inline]
    fn check_cancel(&self, k: usize) -> Result<(), EvalError> {
        if k.is_multiple_of(CANCEL_CHECK_EVERY) && is_set(self.cancel.as_ref()) {
            Err(EvalError(CANCELLED_EVALUATION.into()))
        } else {
            Ok(())
        }
    }

    /// Problem name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The transcription used.
    pub fn transcription(&self) -> Transcription {
        self.transcription
    }

    /// Sizes (variables, rows, nonzeros, instances, blocks).
    pub fn sizes(&self) -> NlpSizes {
        NlpSizes {
            variables: self.n,
            constraints: self.m,
            jacobian_nnz: self.jac_pat.nnz(),
            hessian_nnz: self.hess_pat.nnz(),
            instances: self.insts.len(),
            hessian_blocks: self.blocks.len(),
        }
    }

    /// Layout of phase `i` in the decision vector.
    pub fn layout(&self, phase: usize) -> &PhaseLayout {
        &self.phases[phase].layout
    }

    /// Index of the first static parameter (they are stored last, in [`Ocp::parameters`] order).
    pub fn parameter_offset(&self) -> usize {
        self.param_offset
    }

    /// Lower and upper variable bounds.
    pub fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.x_lower, &self.x_upper)
    }

    /// Lower and upper constraint (row) bounds.
    pub fn row_bounds(&self) -> (&[f64], &[f64]) {
        (&self.c_lower, &self.c_upper)
    }

    /// The objective split by term label: `(label, value)` summed over nodes.
    pub fn objective_breakdown(&mut self, x: &[f64]) -> Result<Vec<(String, f64)>, EvalError> {
        let mut acc: Vec<f64> = vec![0.0; self.labels.len()];
        for k in 0..self.insts.len() {
            let inst = self.insts[k];
            if inst.objective.is_some() {
                acc[inst.label as usize] += self.objective_instance(k, x)?;
            }
        }
        Ok(self
            .labels
            .iter()
            .zip(acc)
            .filter(|(_, v)| *v != 0.0)
            .map(|(l, v)| (l.clone(), v))
            .collect())
    }

    /// Name of instance `k` (term label and node).
    fn inst_name(&self, inst: &Inst) -> String {
        format!(
            "'{}' at node/point {}",
            self.labels[inst.label as usize], inst.node
        )
    }

    fn fill_dirs(&mut self, inst: &Inst, x: &[f64]) {
        for (d, dr) in self.dir_ranges[inst.dirs.r()].iter().enumerate() {
            let mut a = 0.0;
            for &(z, c) in &self.combos[dr.r()] {
                a += c * x[z as usize];
            }
            self.s.dirs[d] = a;
        }
    }

    fn objective_instance(&mut self, k: usize, x: &[f64]) -> Result<f64, EvalError> {
        let inst = self.insts[k];
        let obj = inst.objective.expect("objective instance");
        self.fill_dirs(&inst, x);
        let nd = inst.dirs.len();
        let nout = inst.nout as usize;
        let plan = Plan {
            src: &self.srcs[inst.src.r()],
            dirs: &self.s.dirs[..nd],
            data: &self.data[inst.data.r()],
        };
        self.evals[inst.eval as usize].values(plan, &mut self.s.out[..nout]);
        let mut v = 0.0;
        for &o in &self.s.out[..nout] {
            v += if obj.square { o * o } else { o };
        }
        v *= obj.weight;
        if let Some(t) = inst.tdir {
            v *= self.s.dirs[t as usize];
        }
        if !v.is_finite() {
            return Err(EvalError(format!(
                "goal {} is not finite ({v})",
                self.inst_name(&inst)
            )));
        }
        Ok(v)
    }

    fn check_finite(&self, inst: &Inst, vals: &[f64], what: &str) -> Result<(), EvalError> {
        if vals.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(EvalError(format!(
                "{what} of {} is not finite (inputs {:?})",
                self.inst_name(inst),
                &self.s.dirs[..inst.dirs.len()]
            )))
        }
    }

    /// Hessian of instance `k` in its local directions into `self.s.hess`, weighted by
    /// `lambda` (constraints) or `sigma` (goals). Returns false if the weights are all zero.
    fn local_hessian(
        &mut self,
        k: usize,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
    ) -> Result<bool, EvalError> {
        let inst = self.insts[k];
        let nout = inst.nout as usize;
        let nd = inst.dirs.len();
        let mut any = false;
        match inst.objective {
            Some(o) => {
                let w = sigma * o.weight;
                self.s.w[..nout].iter_mut().for_each(|v| *v = w);
                any = w != 0.0;
            }
            None => {
                for (r, &row) in self.out_rows[inst.rows.r()].iter().enumerate() {
                    let w = if row == NONE { 0.0 } else { lambda[row] };
                    self.s.w[r] = w;
                    any |= w != 0.0;
                }
            }
        }
        if !any {
            return Ok(false);
        }
        self.fill_dirs(&inst, x);
        let plan = Plan {
            src: &self.srcs[inst.src.r()],
            dirs: &self.s.dirs[..nd],
            data: &self.data[inst.data.r()],
        };
        let comb = Combine {
            weights: &self.s.w[..nout],
            square: inst.objective.is_some_and(|o| o.square),
            duration_dir: inst.tdir,
        };
        self.evals[inst.eval as usize].hessian(
            plan,
            comb,
            &mut self.s.grad[..nd],
            &mut self.s.hess[..nd * nd],
        );
        self.check_finite(&inst, &self.s.hess[..nd * nd], "Hessian")?;
        Ok(true)
    }

    /// Gauss-Newton matrix `2 J~^T J~` of a least-squares goal instance into `self.s.hess`.
    fn local_gauss_newton(&mut self, k: usize, x: &[f64], sigma: f64) -> Result<bool, EvalError> {
        let inst = self.insts[k];
        let Some(obj) = inst.objective else {
            return Ok(false);
        };
        if !obj.square || sigma * obj.weight == 0.0 {
            return Ok(false);
        }
        let nout = inst.nout as usize;
        let nd = inst.dirs.len();
        self.fill_dirs(&inst, x);
        let plan = Plan {
            src: &self.srcs[inst.src.r()],
            dirs: &self.s.dirs[..nd],
            data: &self.data[inst.data.r()],
        };
        self.evals[inst.eval as usize].jacobian(
            plan,
            &mut self.s.out[..nout],
            &mut self.s.jac[..nout * nd],
        );
        self.check_finite(&inst, &self.s.jac[..nout * nd], "Jacobian")?;
        // Residuals r~ = sqrt(sigma w tau) r, tau = T (time-weighted) or 1.
        let sw = (sigma * obj.weight).sqrt();
        if let Some(t) = inst.tdir {
            let t = t as usize;
            let tv = self.s.dirs[t];
            let st = tv.sqrt();
            for r in 0..nout {
                let rho = self.s.out[r];
                for d in 0..nd {
                    self.s.jac[r * nd + d] *= sw * st;
                }
                self.s.jac[r * nd + t] += sw * rho / (2.0 * st);
            }
        } else {
            self.s.jac[..nout * nd].iter_mut().for_each(|v| *v *= sw);
        }
        for i in 0..nd {
            for j in 0..nd {
                let mut s = 0.0;
                for r in 0..nout {
                    s += self.s.jac[r * nd + i] * self.s.jac[r * nd + j];
                }
                self.s.hess[i * nd + j] = 2.0 * s;
            }
        }
        Ok(true)
    }

    /// Name of a Hessian entry `(row, col)` with the term instances contributing to it.
    pub fn hessian_entry_sources(&self, row: usize, col: usize) -> Vec<String> {
        let Some(pos) = self.hess_pat.find(row.min(col), row.max(col)) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for inst in &self.insts {
            if inst.nonlinear
                && self.hess_map[inst.hess.r()]
                    .iter()
                    .any(|e| e.dst as usize == pos)
            {
                out.push(self.inst_name(inst));
            }
        }
        out
    }
}

/// Sums entries with equal `(dst, src)`.
fn merge(mut v: Vec<Scatter>) -> Vec<Scatter> {
    v.sort_unstable_by_key(|e| (e.dst, e.src));
    let mut out: Vec<Scatter> = Vec::with_capacity(v.len());
    for e in v {
        match out.last_mut() {
            Some(l) if l.dst == e.dst && l.src == e.src => l.coeff += e.coeff,
            _ => out.push(e),
        }
    }
    out
}

impl Nlp for CollocationNlp {
    fn num_variables(&self) -> usize {
        self.n
    }
    fn num_constraints(&self) -> usize {
        self.m
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&self.x_lower);
        upper.copy_from_slice(&self.x_upper);
    }
    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&self.c_lower);
        upper.copy_from_slice(&self.c_upper);
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let mut f = 0.0;
        for k in 0..self.insts.len() {
            self.check_cancel(k)?;
            if self.insts[k].objective.is_some() {
                f += self.objective_instance(k, x)?;
            }
        }
        Ok(f)
    }

    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        grad.iter_mut().for_each(|g| *g = 0.0);
        for k in 0..self.insts.len() {
            self.check_cancel(k)?;
            let inst = self.insts[k];
            let Some(obj) = inst.objective else {
                continue;
            };
            let nd = inst.dirs.len();
            if nd == 0 {
                continue;
            }
            let nout = inst.nout as usize;
            self.fill_dirs(&inst, x);
            self.s.w[..nout].iter_mut().for_each(|v| *v = obj.weight);
            let plan = Plan {
                src: &self.srcs[inst.src.r()],
                dirs: &self.s.dirs[..nd],
                data: &self.data[inst.data.r()],
            };
            let comb = Combine {
                weights: &self.s.w[..nout],
                square: obj.square,
                duration_dir: inst.tdir,
            };
            self.evals[inst.eval as usize].gradient(plan, comb, &mut self.s.grad[..nd]);
            self.check_finite(&inst, &self.s.grad[..nd], "gradient")?;
            for e in &self.grad_map[inst.grad.r()] {
                grad[e.dst as usize] += e.coeff * self.s.grad[e.src as usize];
            }
        }
        Ok(())
    }

    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> Result<(), EvalError> {
        c.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..self.insts.len() {
            self.check_cancel(k)?;
            let inst = self.insts[k];
            if inst.objective.is_some() {
                continue;
            }
            let nd = inst.dirs.len();
            let nout = inst.nout as usize;
            self.fill_dirs(&inst, x);
            let plan = Plan {
                src: &self.srcs[inst.src.r()],
                dirs: &self.s.dirs[..nd],
                data: &self.data[inst.data.r()],
            };
            self.evals[inst.eval as usize].values(plan, &mut self.s.out[..nout]);
            self.check_finite(&inst, &self.s.out[..nout], "value")?;
            for (r, &row) in self.out_rows[inst.rows.r()].iter().enumerate() {
                if row != NONE {
                    c[row] += self.s.out[r];
                }
            }
        }
        Ok(())
    }

    fn jacobian_pattern(&self) -> CscPattern {
        self.jac_pat.clone()
    }

    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError> {
        values.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..self.insts.len() {
            self.check_cancel(k)?;
            let inst = self.insts[k];
            if inst.objective.is_some() || inst.jac.len() == 0 {
                continue;
            }
            let nd = inst.dirs.len();
            let nout = inst.nout as usize;
            self.fill_dirs(&inst, x);
            let plan = Plan {
                src: &self.srcs[inst.src.r()],
                dirs: &self.s.dirs[..nd],
                data: &self.data[inst.data.r()],
            };
            self.evals[inst.eval as usize].jacobian(
                plan,
                &mut self.s.out[..nout],
                &mut self.s.jac[..nout * nd],
            );
            self.check_finite(&inst, &self.s.jac[..nout * nd], "Jacobian")?;
            for e in &self.jac_map[inst.jac.r()] {
                values[e.dst as usize] += e.coeff * self.s.jac[e.src as usize];
            }
        }
        Ok(())
    }

    fn hessian_pattern(&self) -> CscPattern {
        self.hess_pat.clone()
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        values.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..self.insts.len() {
            self.check_cancel(k)?;
            if !self.insts[k].nonlinear {
                continue;
            }
            if self.local_hessian(k, x, sigma, lambda)? {
                let inst = self.insts[k];
                for e in &self.hess_map[inst.hess.r()] {
                    values[e.dst as usize] += e.coeff * self.s.hess[e.src as usize];
                }
            }
        }
        Ok(())
    }

    fn hessian_blocks(&self) -> Option<Vec<HessianBlock>> {
        Some(self.blocks.clone())
    }

    fn hessian_block_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        debug_assert_eq!(values.len(), self.block_total);
        values.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..self.insts.len() {
            self.check_cancel(k)?;
            if !self.insts[k].nonlinear {
                continue;
            }
            if self.local_hessian(k, x, sigma, lambda)? {
                let inst = self.insts[k];
                for e in &self.blk_map[inst.blk.r()] {
                    values[e.dst as usize] += e.coeff * self.s.hess[e.src as usize];
                }
            }
        }
        Ok(())
    }

    fn has_gauss_newton(&self) -> bool {
        self.gauss_newton
    }

    fn gauss_newton_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        if !self.gauss_newton {
            return Err(EvalError(
                "Gauss-Newton is available only when every goal is a sum of squares".into(),
            ));
        }
        values.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..self.insts.len() {
            self.check_cancel(k)?;
            if !self.insts[k].nonlinear {
                continue;
            }
            if self.local_gauss_newton(k, x, sigma)? {
                let inst = self.insts[k];
                for e in &self.hess_map[inst.hess.r()] {
                    values[e.dst as usize] += e.coeff * self.s.hess[e.src as usize];
                }
            }
        }
        Ok(())
    }

    fn variable_name(&self, index: usize) -> String {
        self.var_names
            .get(index)
            .cloned()
            .unwrap_or_else(|| format!("x[{index}]"))
    }

    fn constraint_name(&self, index: usize) -> String {
        self.row_names
            .get(index)
            .cloned()
            .unwrap_or_else(|| format!("c[{index}]"))
    }
}
