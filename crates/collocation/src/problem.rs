//! The optimal-control problem: models (implicit dynamics as terms), phases, goals, constraints.
//!
//! A [`Model`] is the implicit residual `F(x, xdot, u, p) = 0` written as a list of [`TermSpec`]s,
//! each adding into some residual rows. A [`Phase`] puts a model on a time horizon with bounds,
//! boundary conditions, goals and constraints; an [`Ocp`] holds one or more phases that share the
//! static parameters (matched by name).

use std::sync::Arc;

use crate::error::{CollocationError, invalid_model, invalid_problem};
use crate::term::TermSpec;

/// What a term input reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Var {
    /// State `i` at the evaluation point (node or midpoint, per scheme).
    State(usize),
    /// Time derivative of state `i` at the evaluation point (finite difference or derivative
    /// variable, per scheme).
    StateDot(usize),
    /// Control `i` at the evaluation point.
    Control(usize),
    /// Static parameter `i` of the model (index into [`Model::parameters`]).
    Param(usize),
    /// State `i` at the start of the phase (endpoint terms only).
    InitialState(usize),
    /// State `i` at the end of the phase (endpoint terms only).
    FinalState(usize),
    /// Phase duration `T` [s] (a variable when the duration is free).
    Duration,
    /// Time `t` [s] of the evaluation point since the phase start (node terms only).
    Time,
}

impl Var {
    fn is_node(&self) -> bool {
        matches!(
            self,
            Var::State(_) | Var::StateDot(_) | Var::Control(_) | Var::Time
        )
    }
    fn is_endpoint(&self) -> bool {
        matches!(self, Var::InitialState(_) | Var::FinalState(_))
    }
}

/// Closed interval `[lower, upper]`; infinite ends allowed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
}

impl Bounds {
    /// No bound.
    pub const FREE: Bounds = Bounds {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
    };
    /// `[lower, upper]`.
    pub fn new(lower: f64, upper: f64) -> Self {
        Bounds { lower, upper }
    }
    /// The single value `v`.
    pub fn fixed(v: f64) -> Self {
        Bounds { lower: v, upper: v }
    }
    /// Intersection (may be empty; [`Bounds::is_valid`] tells).
    pub fn intersect(&self, other: &Bounds) -> Bounds {
        Bounds {
            lower: self.lower.max(other.lower),
            upper: self.upper.min(other.upper),
        }
    }
    /// Non-empty and no NaN.
    pub fn is_valid(&self) -> bool {
        !self.lower.is_nan() && !self.upper.is_nan() && self.lower <= self.upper
    }
    /// `v` clamped into the interval.
    pub fn clamp(&self, v: f64) -> f64 {
        v.max(self.lower).min(self.upper)
    }
}

/// A named variable with bounds (units in the name's documentation of the model).
#[derive(Clone, Debug, PartialEq)]
pub struct VarInfo {
    /// Name (unique among the model's states, or controls).
    pub name: String,
    /// Path bounds (every node).
    pub bounds: Bounds,
}

impl VarInfo {
    /// A variable with bounds `[lower, upper]`.
    pub fn new(name: impl Into<String>, lower: f64, upper: f64) -> Self {
        VarInfo {
            name: name.into(),
            bounds: Bounds::new(lower, upper),
        }
    }
}

/// Implicit dynamics `F(x, xdot, u, p) = 0`, one residual row per state, as a sum of terms.
///
/// Every term adds its outputs into the residual rows `rows` and reads `inputs`
/// ([`Var::State`], [`Var::StateDot`], [`Var::Control`], [`Var::Param`], [`Var::Time`],
/// [`Var::Duration`]). Several terms may add into the same row.
#[derive(Clone, Debug)]
pub struct Model {
    /// Name used in diagnostics.
    pub name: String,
    /// States `x` with default path bounds.
    pub states: Vec<VarInfo>,
    /// Controls `u` with default bounds.
    pub controls: Vec<VarInfo>,
    /// Names of static parameters `p` the terms read (their bounds and guesses live in
    /// [`Ocp::parameters`], matched by name).
    pub parameters: Vec<String>,
    /// Names of the residual rows (as many as states).
    pub residuals: Vec<String>,
    /// The terms.
    pub terms: Vec<TermSpec>,
}

fn find<'a>(mut names: impl Iterator<Item = &'a str>, name: &str) -> Option<usize> {
    names.position(|n| n == name)
}

fn unknown(kind: &'static str, name: &str, owner: &str, list: Vec<&str>) -> CollocationError {
    CollocationError::UnknownName {
        kind,
        name: name.to_string(),
        owner: owner.to_string(),
        available: list.join(", "),
    }
}

impl Model {
    /// Index of state `name`.
    pub fn state(&self, name: &str) -> Result<usize, CollocationError> {
        find(self.states.iter().map(|v| v.name.as_str()), name).ok_or_else(|| {
            unknown(
                "state",
                name,
                &self.name,
                self.states.iter().map(|v| v.name.as_str()).collect(),
            )
        })
    }
    /// Index of control `name`.
    pub fn control(&self, name: &str) -> Result<usize, CollocationError> {
        find(self.controls.iter().map(|v| v.name.as_str()), name).ok_or_else(|| {
            unknown(
                "control",
                name,
                &self.name,
                self.controls.iter().map(|v| v.name.as_str()).collect(),
            )
        })
    }
    /// Index of parameter `name`.
    pub fn parameter(&self, name: &str) -> Result<usize, CollocationError> {
        find(self.parameters.iter().map(|v| v.as_str()), name).ok_or_else(|| {
            unknown(
                "parameter",
                name,
                &self.name,
                self.parameters.iter().map(|v| v.as_str()).collect(),
            )
        })
    }
    /// Index of residual row `name`.
    pub fn residual(&self, name: &str) -> Result<usize, CollocationError> {
        find(self.residuals.iter().map(|v| v.as_str()), name).ok_or_else(|| {
            unknown(
                "residual",
                name,
                &self.name,
                self.residuals.iter().map(|v| v.as_str()).collect(),
            )
        })
    }

    /// Checks names, bounds, term bindings and that every residual row is covered.
    pub fn validate(&self) -> Result<(), CollocationError> {
        let err = |r: String| invalid_model(&self.name, r);
        if self.residuals.len() != self.states.len() {
            return Err(err(format!(
                "{} residual rows for {} states; the implicit dynamics need one row per state",
                self.residuals.len(),
                self.states.len()
            )));
        }
        for (kind, list) in [("state", &self.states), ("control", &self.controls)] {
            for (i, v) in list.iter().enumerate() {
                if !v.bounds.is_valid() {
                    return Err(err(format!(
                        "{kind} '{}' has empty or NaN bounds [{}, {}]",
                        v.name, v.bounds.lower, v.bounds.upper
                    )));
                }
                if list[..i].iter().any(|w| w.name == v.name) {
                    return Err(err(format!("duplicate {kind} name '{}'", v.name)));
                }
            }
        }
        let mut covered = vec![false; self.residuals.len()];
        for t in &self.terms {
            check_spec(t, self, false, err)?;
            if t.rows.len() != t.num_outputs() {
                return Err(err(format!(
                    "term '{}' has {} outputs but names {} rows",
                    t.name,
                    t.num_outputs(),
                    t.rows.len()
                )));
            }
            for &r in &t.rows {
                if r >= self.residuals.len() {
                    return Err(err(format!(
                        "term '{}' adds into row {r}, but the model has {} residual rows",
                        t.name,
                        self.residuals.len()
                    )));
                }
                covered[r] = true;
            }
        }
        if let Some(r) = covered.iter().position(|c| !c) {
            return Err(err(format!(
                "residual row '{}' has no term adding into it",
                self.residuals[r]
            )));
        }
        Ok(())
    }
}

/// Checks a term's inputs against the model; `endpoint` selects the endpoint context.
pub(crate) fn check_spec(
    t: &TermSpec,
    model: &Model,
    endpoint: bool,
    err: impl Fn(String) -> CollocationError,
) -> Result<(), CollocationError> {
    if t.inputs.len() != t.num_inputs() {
        return Err(err(format!(
            "term '{}' expects {} inputs but is bound to {}",
            t.name,
            t.num_inputs(),
            t.inputs.len()
        )));
    }
    for v in &t.inputs {
        let ok = match *v {
            Var::State(i) | Var::StateDot(i) | Var::InitialState(i) | Var::FinalState(i) => {
                i < model.states.len()
            }
            Var::Control(i) => i < model.controls.len(),
            Var::Param(i) => i < model.parameters.len(),
            Var::Duration | Var::Time => true,
        };
        if !ok {
            return Err(err(format!(
                "term '{}' reads {v:?}, which does not exist in model '{}'",
                t.name, model.name
            )));
        }
        if endpoint && v.is_node() {
            return Err(err(format!(
                "endpoint term '{}' reads {v:?}; endpoint terms read InitialState, \
                 FinalState, Param and Duration",
                t.name
            )));
        }
        if !endpoint && v.is_endpoint() {
            return Err(err(format!(
                "node term '{}' reads {v:?}; use State/StateDot/Control/Param/Time/Duration",
                t.name
            )));
        }
    }
    Ok(())
}

/// Phase duration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Duration {
    /// Fixed duration [s].
    Fixed(f64),
    /// A decision variable with bounds and initial guess [s].
    Free {
        /// Bounds (lower > 0).
        bounds: Bounds,
        /// Initial guess.
        guess: f64,
    },
}

impl Duration {
    /// The fixed value or the guess.
    pub fn nominal(&self) -> f64 {
        match *self {
            Duration::Fixed(t) => t,
            Duration::Free { guess, .. } => guess,
        }
    }
}

/// `x_end[final_state] = sign * x_start[initial_state] + offset` (periodicity, symmetry maps).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Periodic {
    /// State index at the end.
    pub final_state: usize,
    /// State index at the start.
    pub initial_state: usize,
    /// +1 (periodic) or -1 (antisymmetric), or any factor.
    pub sign: f64,
    /// Offset (e.g. a stride length for a forward translation).
    pub offset: f64,
}

/// `x_start[state]` of a phase `= x_end[previous_state]` of the phase before it: continuity
/// between consecutive phases, or a state mapping (e.g. a left/right swap between gait
/// half-cycles).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Link {
    /// State index at this phase's first node.
    pub state: usize,
    /// State index at the previous phase's last node.
    pub previous_state: usize,
}

/// A constraint `lower <= term(inputs) <= upper`, one row per output.
#[derive(Clone, Debug)]
pub struct Constraint {
    /// The term (node context for path constraints, endpoint context for endpoint ones).
    pub spec: TermSpec,
    /// Lower bound per output.
    pub lower: Vec<f64>,
    /// Upper bound per output.
    pub upper: Vec<f64>,
}

/// What a tracking goal follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tracked {
    /// State `i`.
    State(usize),
    /// Control `i`.
    Control(usize),
}

/// A goal: an integral over the phase (quadrature per scheme, see the crate docs) or an
/// endpoint term.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub enum Goal {
    /// `integral of sum_i w_i u_i^2 dt` over `(control index, w_i)` (a sum of squares).
    Effort {
        /// `(control index, weight)` pairs.
        weights: Vec<(usize, f64)>,
    },
    /// `weight * integral of (v(t) - r(t))^2 dt`, `r` linearly interpolated from `(times, values)`
    /// to the evaluation points (fixed duration only; times must cover `[0, T]`).
    Tracking {
        /// The tracked variable.
        target: Tracked,
        /// Sample times [s], increasing.
        times: Vec<f64>,
        /// Samples.
        values: Vec<f64>,
        /// Weight.
        weight: f64,
    },
    /// `weight * integral of sum_r g(out_r) dt` with `g(y) = y^2` if `squared`, else `y`.
    Integrand {
        /// Node-context term.
        spec: TermSpec,
        /// Weight.
        weight: f64,
        /// Sum of squares (offers Gauss-Newton) or plain sum.
        squared: bool,
    },
    /// `weight * sum_r g(out_r)` of an endpoint-context term.
    Endpoint {
        /// Endpoint-context term.
        spec: TermSpec,
        /// Weight.
        weight: f64,
        /// Sum of squares or plain sum.
        squared: bool,
    },
    /// `weight * T`.
    FinalTime {
        /// Weight.
        weight: f64,
    },
}

/// One phase (trial) of the problem.
#[derive(Clone, Debug)]
pub struct Phase {
    /// Name used in diagnostics and in variable names.
    pub name: String,
    /// The dynamics.
    pub model: Arc<Model>,
    /// Fixed or free duration.
    pub duration: Duration,
    /// Path bounds per state (default: the model's).
    pub state_bounds: Vec<Bounds>,
    /// Bounds per control (default: the model's).
    pub control_bounds: Vec<Bounds>,
    /// Bounds on the derivative variables of the trapezoidal scheme (default free).
    pub derivative_bounds: Vec<Bounds>,
    /// Extra bounds at the first node (intersected with the path bounds).
    pub initial_bounds: Vec<Bounds>,
    /// Extra bounds at the last node.
    pub final_bounds: Vec<Bounds>,
    /// Residual rows imposed at the first node with all state derivatives zero.
    pub equilibrium: Vec<usize>,
    /// Periodicity and symmetry rows.
    pub periodicity: Vec<Periodic>,
    /// Rows tying this phase's start to the previous phase's end (empty: unlinked; must be
    /// empty for the first phase).
    pub link: Vec<Link>,
    /// Goals (summed).
    pub goals: Vec<Goal>,
    /// Path constraints, at every evaluation point.
    pub path_constraints: Vec<Constraint>,
    /// Endpoint constraints.
    pub endpoint_constraints: Vec<Constraint>,
}

impl Phase {
    /// A phase with the model's bounds and nothing else.
    pub fn new(name: impl Into<String>, model: Arc<Model>, duration: Duration) -> Self {
        let nx = model.states.len();
        Phase {
            name: name.into(),
            state_bounds: model.states.iter().map(|v| v.bounds).collect(),
            control_bounds: model.controls.iter().map(|v| v.bounds).collect(),
            derivative_bounds: vec![Bounds::FREE; nx],
            initial_bounds: vec![Bounds::FREE; nx],
            final_bounds: vec![Bounds::FREE; nx],
            equilibrium: Vec::new(),
            periodicity: Vec::new(),
            link: Vec::new(),
            goals: Vec::new(),
            path_constraints: Vec::new(),
            endpoint_constraints: Vec::new(),
            model,
            duration,
        }
    }

    /// Fixes state `name` at the start.
    pub fn fix_initial(&mut self, name: &str, value: f64) -> Result<&mut Self, CollocationError> {
        let i = self.model.state(name)?;
        self.initial_bounds[i] = Bounds::fixed(value);
        Ok(self)
    }
    /// Fixes state `name` at the end.
    pub fn fix_final(&mut self, name: &str, value: f64) -> Result<&mut Self, CollocationError> {
        let i = self.model.state(name)?;
        self.final_bounds[i] = Bounds::fixed(value);
        Ok(self)
    }
    /// Range for state `name` at the start.
    pub fn initial_range(
        &mut self,
        name: &str,
        lower: f64,
        upper: f64,
    ) -> Result<&mut Self, CollocationError> {
        let i = self.model.state(name)?;
        self.initial_bounds[i] = Bounds::new(lower, upper);
        Ok(self)
    }
    /// Range for state `name` at the end.
    pub fn final_range(
        &mut self,
        name: &str,
        lower: f64,
        upper: f64,
    ) -> Result<&mut Self, CollocationError> {
        let i = self.model.state(name)?;
        self.final_bounds[i] = Bounds::new(lower, upper);
        Ok(self)
    }
    /// Path bounds of state `name`.
    pub fn state_range(
        &mut self,
        name: &str,
        lower: f64,
        upper: f64,
    ) -> Result<&mut Self, CollocationError> {
        let i = self.model.state(name)?;
        self.state_bounds[i] = Bounds::new(lower, upper);
        Ok(self)
    }
    /// Bounds of control `name`.
    pub fn control_range(
        &mut self,
        name: &str,
        lower: f64,
        upper: f64,
    ) -> Result<&mut Self, CollocationError> {
        let i = self.model.control(name)?;
        self.control_bounds[i] = Bounds::new(lower, upper);
        Ok(self)
    }
    /// Imposes the named residual rows at the first node with all state derivatives zero.
    pub fn equilibrium_at_start(&mut self, rows: &[&str]) -> Result<&mut Self, CollocationError> {
        for r in rows {
            let i = self.model.residual(r)?;
            if !self.equilibrium.contains(&i) {
                self.equilibrium.push(i);
            }
        }
        Ok(self)
    }
    /// Adds `x_end[final_state] = sign * x_start[initial_state] + offset`.
    pub fn periodic(
        &mut self,
        final_state: &str,
        initial_state: &str,
        sign: f64,
        offset: f64,
    ) -> Result<&mut Self, CollocationError> {
        let f = self.model.state(final_state)?;
        let i = self.model.state(initial_state)?;
        self.periodicity.push(Periodic {
            final_state: f,
            initial_state: i,
            sign,
            offset,
        });
        Ok(self)
    }
    /// Adds `integral of sum w_i u_i^2 dt` over the named controls.
    pub fn minimize_effort(
        &mut self,
        weights: &[(&str, f64)],
    ) -> Result<&mut Self, CollocationError> {
        let mut w = Vec::with_capacity(weights.len());
        for (name, wi) in weights {
            w.push((self.model.control(name)?, *wi));
        }
        self.goals.push(Goal::Effort { weights: w });
        Ok(self)
    }
    /// Adds a goal.
    pub fn add_goal(&mut self, goal: Goal) -> &mut Self {
        self.goals.push(goal);
        self
    }

    /// Checks the phase (the model, bounds, goals, constraints).
    pub fn validate(&self) -> Result<(), CollocationError> {
        self.model.validate()?;
        let m = &*self.model;
        let err = |r: String| invalid_problem(&self.name, r);
        let (nx, nu) = (m.states.len(), m.controls.len());
        match self.duration {
            Duration::Fixed(t) => {
                if !(t.is_finite() && t > 0.0) {
                    return Err(err(format!("duration {t} s; expected a finite number > 0")));
                }
            }
            Duration::Free { bounds, guess } => {
                if !(bounds.is_valid() && bounds.lower > 0.0 && bounds.upper.is_finite()) {
                    return Err(err(format!(
                        "free duration bounds [{}, {}]; expected 0 < lower <= upper < inf",
                        bounds.lower, bounds.upper
                    )));
                }
                if !(guess.is_finite() && guess > 0.0) {
                    return Err(err(format!("duration guess {guess}; expected > 0")));
                }
            }
        }
        let lists: [(&str, &Vec<Bounds>, usize); 5] = [
            ("state_bounds", &self.state_bounds, nx),
            ("control_bounds", &self.control_bounds, nu),
            ("derivative_bounds", &self.derivative_bounds, nx),
            ("initial_bounds", &self.initial_bounds, nx),
            ("final_bounds", &self.final_bounds, nx),
        ];
        for (what, list, n) in lists {
            if list.len() != n {
                return Err(err(format!(
                    "{what} has {} entries, expected {n}",
                    list.len()
                )));
            }
            if let Some(i) = list.iter().position(|b| !b.is_valid()) {
                return Err(err(format!(
                    "{what}[{i}] = [{}, {}] is empty or NaN",
                    list[i].lower, list[i].upper
                )));
            }
        }
        for i in 0..nx {
            for (what, b) in [
                ("initial", &self.initial_bounds[i]),
                ("final", &self.final_bounds[i]),
            ] {
                if !b.intersect(&self.state_bounds[i]).is_valid() {
                    return Err(err(format!(
                        "{what} bounds [{}, {}] of state '{}' lie outside its path bounds [{}, {}]",
                        b.lower,
                        b.upper,
                        m.states[i].name,
                        self.state_bounds[i].lower,
                        self.state_bounds[i].upper
                    )));
                }
            }
        }
        if let Some(&r) = self.equilibrium.iter().find(|&&r| r >= nx) {
            return Err(err(format!("equilibrium row {r} does not exist")));
        }
        for p in &self.periodicity {
            if p.final_state >= nx
                || p.initial_state >= nx
                || !p.sign.is_finite()
                || !p.offset.is_finite()
            {
                return Err(err(format!("invalid periodicity map {p:?}")));
            }
        }
        for g in &self.goals {
            match g {
                Goal::Effort { weights } => {
                    for &(c, w) in weights {
                        if c >= nu || !(w.is_finite() && w >= 0.0) {
                            return Err(err(format!(
                                "effort weight ({c}, {w}): expected a control index < {nu} and a \
                                 weight >= 0"
                            )));
                        }
                    }
                }
                Goal::Tracking {
                    target,
                    times,
                    values,
                    weight,
                } => {
                    let ok = match *target {
                        Tracked::State(i) => i < nx,
                        Tracked::Control(i) => i < nu,
                    };
                    if !ok {
                        return Err(err(format!("tracking target {target:?} does not exist")));
                    }
                    if times.len() != values.len() || times.len() < 2 {
                        return Err(err(format!(
                            "tracking data has {} times and {} values; expected equal lengths >= 2",
                            times.len(),
                            values.len()
                        )));
                    }
                    if times
                        .windows(2)
                        .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
                        || values.iter().any(|v| !v.is_finite())
                    {
                        return Err(err(
                            "tracking times must increase strictly and values be finite".into(),
                        ));
                    }
                    if !(weight.is_finite() && *weight >= 0.0) {
                        return Err(err(format!("tracking weight {weight}; expected >= 0")));
                    }
                    match self.duration {
                        Duration::Fixed(t) => {
                            if times[0] > 1e-12 || times[times.len() - 1] < t - 1e-12 {
                                return Err(err(format!(
                                    "tracking data covers [{}, {}] s, the phase needs [0, {t}] s",
                                    times[0],
                                    times[times.len() - 1]
                                )));
                            }
                        }
                        Duration::Free { .. } => {
                            return Err(err("tracking goals need a fixed duration".into()));
                        }
                    }
                }
                Goal::Integrand { spec, weight, .. } => {
                    check_spec(spec, m, false, err)?;
                    if !weight.is_finite() {
                        return Err(err(format!("goal '{}' weight {weight}", spec.name)));
                    }
                }
                Goal::Endpoint { spec, weight, .. } => {
                    check_spec(spec, m, true, err)?;
                    if !weight.is_finite() {
                        return Err(err(format!("goal '{}' weight {weight}", spec.name)));
                    }
                }
                Goal::FinalTime { weight } => {
                    if !weight.is_finite() {
                        return Err(err(format!("final-time weight {weight}")));
                    }
                }
            }
        }
        for (endpoint, list) in [
            (false, &self.path_constraints),
            (true, &self.endpoint_constraints),
        ] {
            for c in list {
                check_spec(&c.spec, m, endpoint, err)?;
                let n = c.spec.num_outputs();
                if c.lower.len() != n || c.upper.len() != n {
                    return Err(err(format!(
                        "constraint '{}' has {n} outputs but {} lower and {} upper bounds",
                        c.spec.name,
                        c.lower.len(),
                        c.upper.len()
                    )));
                }
                if c.lower
                    .iter()
                    .zip(&c.upper)
                    .any(|(l, u)| l.is_nan() || u.is_nan() || l > u)
                {
                    return Err(err(format!(
                        "constraint '{}' has empty bounds",
                        c.spec.name
                    )));
                }
            }
        }
        Ok(())
    }
}

/// A static parameter shared by all phases whose model names it.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterInfo {
    /// Name (matched against [`Model::parameters`]).
    pub name: String,
    /// Bounds.
    pub bounds: Bounds,
    /// Initial guess.
    pub guess: f64,
}

/// `weight * ((p - mean) / sd)^2` on a static parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Prior {
    /// Index into [`Ocp::parameters`].
    pub parameter: usize,
    /// Prior mean.
    pub mean: f64,
    /// Prior standard deviation (> 0).
    pub sd: f64,
    /// Weight.
    pub weight: f64,
}

/// The whole optimal-control problem.
#[derive(Clone, Debug)]
pub struct Ocp {
    /// Name used in diagnostics.
    pub name: String,
    /// Static parameters, shared by name across phases.
    pub parameters: Vec<ParameterInfo>,
    /// Phases (trials).
    pub phases: Vec<Phase>,
    /// Parameter priors (goals on parameters).
    pub priors: Vec<Prior>,
}

impl Ocp {
    /// A problem with one phase and no parameters.
    pub fn single(phase: Phase) -> Self {
        Ocp {
            name: phase.name.clone(),
            parameters: Vec::new(),
            phases: vec![phase],
            priors: Vec::new(),
        }
    }

    /// Index of parameter `name`.
    pub fn parameter(&self, name: &str) -> Result<usize, CollocationError> {
        self.parameters
            .iter()
            .position(|p| p.name == name)
            .ok_or_else(|| {
                unknown(
                    "parameter",
                    name,
                    &self.name,
                    self.parameters.iter().map(|p| p.name.as_str()).collect(),
                )
            })
    }

    /// Checks every phase, the parameters and priors, and resolves model parameters by name.
    pub fn validate(&self) -> Result<(), CollocationError> {
        let err = |r: String| invalid_problem(&self.name, r);
        if self.phases.is_empty() {
            return Err(err("no phases".into()));
        }
        for (i, p) in self.parameters.iter().enumerate() {
            if !p.bounds.is_valid() || !p.guess.is_finite() {
                return Err(err(format!(
                    "parameter '{}' has bounds [{}, {}] and guess {}; expected non-empty bounds \
                     and a finite guess",
                    p.name, p.bounds.lower, p.bounds.upper, p.guess
                )));
            }
            if self.parameters[..i].iter().any(|q| q.name == p.name) {
                return Err(err(format!("duplicate parameter '{}'", p.name)));
            }
        }
        for (k, ph) in self.phases.iter().enumerate() {
            ph.validate()?;
            if !ph.link.is_empty() {
                let Some(prev) = k.checked_sub(1).map(|j| &self.phases[j]) else {
                    return Err(err(format!(
                        "phase '{}' is the first phase; it has no previous phase to link to",
                        ph.name
                    )));
                };
                let (nx, np) = (ph.model.states.len(), prev.model.states.len());
                if let Some(l) = ph
                    .link
                    .iter()
                    .find(|l| l.state >= nx || l.previous_state >= np)
                {
                    return Err(err(format!(
                        "phase '{}': invalid link {l:?} (states: {nx}, previous phase: {np})",
                        ph.name
                    )));
                }
            }
            for name in &ph.model.parameters {
                self.parameter(name)?;
            }
        }
        for pr in &self.priors {
            if pr.parameter >= self.parameters.len()
                || pr.sd.is_nan()
                || pr.sd <= 0.0
                || !pr.sd.is_finite()
                || !pr.mean.is_finite()
                || !pr.weight.is_finite()
                || pr.weight < 0.0
            {
                return Err(err(format!(
                    "prior {pr:?}: expected an existing parameter, finite mean, sd > 0, weight >= 0"
                )));
            }
        }
        Ok(())
    }
}
