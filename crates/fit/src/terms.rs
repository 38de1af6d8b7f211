//! The fit as an optimal-control problem: one phase per trial with prescribed kinematics,
//! free muscle states obeying the implicit dynamics (Eqs. 40-41), the fitted parameters as
//! static parameters shared by all phases, and the weighted squared torque error as goal.
//!
//! Every term reads the fitted parameters as [`Var::Param`] inputs, so their derivatives (and
//! the Gauss-Newton Hessian) are exact; the joint angle, the measured torque and a prescribed
//! excitation are looked up from the trial's node data at the evaluation time ([`Var::Time`],
//! a constant for fixed durations).

use std::sync::Arc;

use hilltop_collocation::{
    Bounds, Duration, Goal, Model, Ocp, ParameterInfo, Phase, Prior, Scheme, Term, TermSpec, Var,
    VarInfo,
};
use hilltop_muscle::{Muscle, MuscleParams, Scalar, activation};

/// A fittable number: a `MuscleParams` field or a path quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// `F_o` [N].
    FMax,
    /// `L_o` [m].
    LOpt,
    /// `L_u` (tendon slack length) [m].
    LSlack,
    /// `theta_o` [rad].
    Pennation,
    /// SEC strain at `F_o` (Eq. 7) [-].
    U0,
    /// `v_max` [L_o/s].
    Vmax,
    /// Activation time constant [s].
    TauAct,
    /// Deactivation time constant [s].
    TauDeact,
    /// Fast-twitch fraction [-].
    Ft,
    /// PEC slack [L_o].
    PecSlack,
    /// PEC strain at `F_o` [L_o].
    PecStrain,
    /// Gaussian FL width (Eq. 19) [-].
    W2,
    /// Moment-arm scale [-] (multiplies `r(q)` and hence the length excursion).
    MomentArmScale,
    /// Muscle-tendon length at `q = 0` [m].
    LengthAtZero,
}

impl Field {
    /// Every field with its name in fit files.
    pub const ALL: [(Field, &'static str); 14] = [
        (Field::FMax, "f_max"),
        (Field::LOpt, "l_opt"),
        (Field::LSlack, "l_slack"),
        (Field::Pennation, "pennation_opt"),
        (Field::U0, "u0"),
        (Field::Vmax, "vmax"),
        (Field::TauAct, "tau_act"),
        (Field::TauDeact, "tau_deact"),
        (Field::Ft, "ft"),
        (Field::PecSlack, "pec_slack"),
        (Field::PecStrain, "pec_strain"),
        (Field::W2, "w2"),
        (Field::MomentArmScale, "moment_arm_scale"),
        (Field::LengthAtZero, "length_at_zero"),
    ];

    /// Parses a field name.
    pub fn parse(s: &str) -> Option<Field> {
        Field::ALL.iter().find(|(_, n)| *n == s).map(|(f, _)| *f)
    }

    /// The name in fit files.
    pub fn name(self) -> &'static str {
        Field::ALL
            .iter()
            .find(|(f, _)| *f == self)
            .map_or("?", |x| x.1)
    }

    /// The value in a muscle and path.
    pub fn get(self, m: &Muscle, path: &MomentArm) -> f64 {
        let p = &m.params;
        let (t1, t2) = p.time_constants();
        match self {
            Field::FMax => p.f_max,
            Field::LOpt => p.l_opt,
            Field::LSlack => p.l_slack,
            Field::Pennation => p.pennation_opt,
            Field::U0 => p.u0,
            Field::Vmax => p.vmax,
            Field::TauAct => t1,
            Field::TauDeact => t2,
            Field::Ft => p.ft,
            Field::PecSlack => p.pec_slack,
            Field::PecStrain => p.pec_strain,
            Field::W2 => p.w2,
            Field::MomentArmScale => path.scale,
            Field::LengthAtZero => path.length_at_zero,
        }
    }

    /// Writes `v` into the parameters (path fields are handled by the caller).
    fn set<T: Scalar>(self, p: &mut MuscleParams<T>, v: T) {
        match self {
            Field::FMax => p.f_max = v,
            Field::LOpt => p.l_opt = v,
            Field::LSlack => p.l_slack = v,
            Field::Pennation => p.pennation_opt = v,
            Field::U0 => p.u0 = v,
            Field::Vmax => p.vmax = v,
            Field::TauAct => p.tau_act = Some(v),
            Field::TauDeact => p.tau_deact = Some(v),
            Field::Ft => p.ft = v,
            Field::PecSlack => p.pec_slack = v,
            Field::PecStrain => p.pec_strain = v,
            Field::W2 => p.w2 = v,
            Field::MomentArmScale | Field::LengthAtZero => {}
        }
    }
}

/// Moment arm `r(q) = scale * (c0 + c1 q + ...)` [m] with `dL_m/dq = -r(q)`, so
/// `L_m(q) = length_at_zero - scale * (c0 q + c1 q^2 / 2 + ...)` (Eq. 39's sign convention).
#[derive(Clone, Debug, PartialEq)]
pub struct MomentArm {
    /// Polynomial coefficients [m, m/rad, ...], `q` in rad.
    pub coeffs: Vec<f64>,
    /// `L_m(0)` [m].
    pub length_at_zero: f64,
    /// Scale [-] (1 unless fitted).
    pub scale: f64,
}

impl MomentArm {
    /// Unscaled `r(q)` [m].
    pub fn arm(&self, q: f64) -> f64 {
        self.coeffs.iter().rev().fold(0.0, |acc, c| acc * q + c)
    }
    /// `integral_0^q r` [m] (unscaled).
    pub fn excursion(&self, q: f64) -> f64 {
        self.coeffs
            .iter()
            .enumerate()
            .rev()
            .fold(0.0, |acc, (k, c)| acc * q + c / (k + 1) as f64)
            * q
    }
    /// `L_m(q)` [m] with this scale and `L_m(0)`.
    pub fn length<T: Scalar>(&self, q: f64, scale: T, l0: T) -> T {
        l0 - scale * self.excursion(q)
    }
}

/// Which muscle a fitted parameter belongs to (`None`: all muscles share it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Binding {
    /// Muscle index, or `None` for a parameter shared by every muscle.
    pub muscle: Option<usize>,
    /// The field.
    pub field: Field,
}

/// The muscles, their moment arms, and which inputs are fitted.
#[derive(Clone, Debug)]
pub struct FitModel {
    /// Muscle names.
    pub names: Vec<String>,
    /// Muscles at the starting (or current) values.
    pub muscles: Vec<Muscle>,
    /// Moment arms.
    pub arms: Vec<MomentArm>,
    /// The fitted parameters, in `Ocp::parameters` order.
    pub bindings: Vec<Binding>,
    /// Scale of each fitted parameter: the decision variables are `theta = p / scale` (O(1),
    /// which keeps the QPs well conditioned whatever the units).
    pub scales: Vec<f64>,
    /// Measured torque = `torque_sign` x model torque.
    pub torque_sign: f64,
}

impl FitModel {
    /// Normalized values `theta = p / scale`.
    pub fn theta(&self, p: &[f64]) -> Vec<f64> {
        p.iter().zip(&self.scales).map(|(v, s)| v / s).collect()
    }

    /// Muscle `m` with the fitted values written in (given normalized, `theta`, one per
    /// binding), plus its moment-arm scale and `L_m(0)`.
    pub fn muscle<T: Scalar>(&self, m: usize, p: &[T]) -> (Muscle<T>, T, T) {
        let base = &self.muscles[m];
        let mut params: MuscleParams<T> = base.params.cast();
        let mut scale = T::from(self.arms[m].scale);
        let mut l0 = T::from(self.arms[m].length_at_zero);
        for ((b, &v), &sc) in self.bindings.iter().zip(p).zip(&self.scales) {
            let v = v * sc;
            if b.muscle.is_none_or(|k| k == m) {
                match b.field {
                    Field::MomentArmScale => scale = v,
                    Field::LengthAtZero => l0 = v,
                    f => f.set(&mut params, v),
                }
            }
        }
        (
            Muscle {
                params,
                model: base.model,
            },
            scale,
            l0,
        )
    }

    /// Writes fitted values (physical units) into the muscles and arms.
    pub fn with_values(&self, p: &[f64]) -> FitModel {
        let p = &self.theta(p)[..];
        let mut out = self.clone();
        for m in 0..self.muscles.len() {
            let (mu, s, l0) = self.muscle(m, p);
            out.muscles[m] = mu;
            out.arms[m].scale = s;
            out.arms[m].length_at_zero = l0;
        }
        out
    }

    /// The starting values of the bindings.
    pub fn values(&self) -> Vec<f64> {
        self.bindings
            .iter()
            .map(|b| {
                let m = b.muscle.unwrap_or(0);
                b.field.get(&self.muscles[m], &self.arms[m])
            })
            .collect()
    }

    /// Measured-convention joint torque [N m] at angle `q` with fiber states `l` (one per
    /// muscle): `torque_sign * sum_m scale r_m(q) F_m` (F_m = SEC force plus a whole-muscle
    /// PEC, Eqs. 6-9, 32); `p` normalized.
    pub fn torque<T: Scalar>(&self, q: f64, l: &[T], p: &[T]) -> T {
        let mut tau = T::zero();
        for (m, &lm_state) in l.iter().enumerate() {
            let (mu, s, l0) = self.muscle(m, p);
            let lm = self.arms[m].length(q, s, l0);
            let f = mu.muscle_force(lm_state, T::zero(), lm, T::zero());
            tau += s * self.arms[m].arm(q) * f;
        }
        tau * self.torque_sign
    }
}

/// Excitation of a trial in phase time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Excitation {
    /// `rest` before `onset` [s, phase time], `level` from it on.
    Prescribed {
        /// Onset [s] since the phase start.
        onset: f64,
        /// Level after onset.
        level: f64,
        /// Level before onset.
        rest: f64,
    },
    /// A free control with effort weight.
    Free {
        /// Weight of `mean(e^2)`.
        effort: f64,
    },
}

impl Excitation {
    /// Prescribed value at `t` (`None` when free).
    pub fn at(&self, t: f64) -> Option<f64> {
        match *self {
            Excitation::Prescribed { onset, level, rest } => {
                Some(if t >= onset - 1e-9 { level } else { rest })
            }
            Excitation::Free { .. } => None,
        }
    }
}

/// One trial on the mesh: node values at `t_k = k h`, `k = 0..N`.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialMesh {
    /// Name.
    pub name: String,
    /// Duration [s].
    pub duration: f64,
    /// Joint angle at the nodes [rad].
    pub angle: Vec<f64>,
    /// Measured torque at the nodes [N m].
    pub torque: Vec<f64>,
    /// Data-clock time of node 0 [s].
    pub t0: f64,
    /// Excitation.
    pub excitation: Excitation,
    /// Weight of the trial.
    pub weight: f64,
    /// Normalization of its torque error [N m].
    pub norm: f64,
}

impl TrialMesh {
    fn h(&self) -> f64 {
        self.duration / (self.angle.len() - 1) as f64
    }
    /// Linear interpolation of node values at phase time `t`.
    pub fn at(&self, v: &[f64], t: f64) -> f64 {
        let n = v.len() - 1;
        let s = (t / self.h()).clamp(0.0, n as f64);
        let k = (s.floor() as usize).min(n - 1);
        let w = s - k as f64;
        v[k] * (1.0 - w) + v[k + 1] * w
    }
    /// Node times (phase clock) [s].
    pub fn times(&self) -> Vec<f64> {
        let h = self.h();
        (0..self.angle.len()).map(|k| k as f64 * h).collect()
    }
    /// Factor on the torque error in the goal: `sqrt(weight / (T norm^2))`, so the goal of the
    /// trial is `weight / (T norm^2) * integral (tau_model - tau_measured)^2 dt`.
    pub fn error_scale(&self) -> f64 {
        (self.weight / (self.duration * self.norm * self.norm)).sqrt()
    }
}

struct Ctx {
    model: Arc<FitModel>,
    trial: TrialMesh,
    scheme: Scheme,
}

/// Eq. 40: `a_dot - (e - a)(c1 e + c2)`; inputs `[a, a_dot, (e), t, p...]`.
struct ActivationRow {
    ctx: Arc<Ctx>,
    m: usize,
    free: bool,
}

impl Term for ActivationRow {
    fn num_inputs(&self) -> usize {
        3 + usize::from(self.free) + self.ctx.model.bindings.len()
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        let k = 2 + usize::from(self.free);
        let t = x[k].re();
        let (mu, _, _) = self.ctx.model.muscle(self.m, &x[k + 1..]);
        let (t1, t2) = mu.params.time_constants();
        let f = |e: T| activation::derivative(x[0], e, t1, t2);
        out[0] = x[1]
            - match self.ctx.trial.excitation {
                _ if self.free => f(x[2]),
                Excitation::Prescribed { onset, level, rest }
                    if onset > 1e-9 && (t - onset).abs() < 1e-9 =>
                {
                    match self.ctx.scheme {
                        // the node of the jump is shared by the intervals before and after it:
                        // the mean of both sides keeps the trapezoidal step from moving by h/2
                        Scheme::Trapezoidal => (f(T::from(rest)) + f(T::from(level))) * 0.5,
                        // backward Euler's interval ending at the jump lies before it
                        Scheme::BackwardEuler => f(T::from(rest)),
                        _ => f(T::from(level)),
                    }
                }
                e => f(T::from(e.at(t).unwrap_or(0.0))),
            };
    }
}

/// Eq. 41 / F_o at the prescribed muscle length; inputs `[a, l, l_dot, t, p...]`.
struct ContractionRow {
    ctx: Arc<Ctx>,
    m: usize,
}

impl Term for ContractionRow {
    fn num_inputs(&self) -> usize {
        4 + self.ctx.model.bindings.len()
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        let q = self.ctx.trial.at(&self.ctx.trial.angle, x[3].re());
        let (mu, s, l0) = self.ctx.model.muscle(self.m, &x[4..]);
        let lm = self.ctx.model.arms[self.m].length(q, s, l0);
        out[0] = mu.contraction_residual(x[0], x[1], x[2], lm, T::zero());
    }
}

/// Scaled torque error `sqrt(w / (T s^2)) (tau_model - tau_measured)`; inputs
/// `[l_1..l_M, t, p...]`.
struct TorqueError {
    ctx: Arc<Ctx>,
}

impl Term for TorqueError {
    fn num_inputs(&self) -> usize {
        let m = &self.ctx.model;
        m.muscles.len() + 1 + m.bindings.len()
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        let nm = self.ctx.model.muscles.len();
        let tr = &self.ctx.trial;
        let t = x[nm].re();
        let q = tr.at(&tr.angle, t);
        let tau = self.ctx.model.torque(q, &x[..nm], &x[nm + 1..]);
        out[0] = (tau - tr.at(&tr.torque, t)) * tr.error_scale();
    }
}

/// A fitted parameter's bounds, start and prior.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDef {
    /// Name (`f_max` or `<muscle>.f_max`).
    pub name: String,
    /// Bounds.
    pub bounds: Bounds,
    /// Start.
    pub start: f64,
    /// Prior `(mean, sd)`.
    pub prior: Option<(f64, f64)>,
}

/// State names of muscle `m`.
pub fn state_names(name: &str) -> [String; 2] {
    [format!("{name}_a"), format!("{name}_l")]
}

/// The phase of one trial.
pub fn phase(
    model: &Arc<FitModel>,
    params: &[ParamDef],
    trial: &TrialMesh,
    scheme: Scheme,
) -> Phase {
    let nm = model.muscles.len();
    let free = matches!(trial.excitation, Excitation::Free { .. });
    let ctx = Arc::new(Ctx {
        model: model.clone(),
        trial: trial.clone(),
        scheme,
    });
    let pvars: Vec<Var> = (0..params.len()).map(Var::Param).collect();
    let mut states = Vec::new();
    let mut residuals = Vec::new();
    let mut controls = Vec::new();
    let mut terms = Vec::new();
    for (m, name) in model.names.iter().enumerate() {
        let [a, l] = state_names(name);
        // fibers at 90 degrees are excluded: l above sin(theta_o) at the pennation's upper bound
        let theta_max = params
            .iter()
            .zip(&model.bindings)
            .filter(|(_, b)| b.field == Field::Pennation && b.muscle.is_none_or(|k| k == m))
            .map(|(p, _)| p.bounds.upper)
            .fold(model.muscles[m].params.pennation_opt, f64::max);
        let lmin = if model.muscles[m].model.pennation {
            theta_max.min(1.5).sin() + 0.05
        } else {
            0.05
        };
        states.push(VarInfo::new(a, 1e-3, 1.0));
        states.push(VarInfo::new(l, lmin.max(0.2), 2.5));
        residuals.push(format!("activation/{name}"));
        residuals.push(format!("contraction/{name}"));
        let (ia, il) = (2 * m, 2 * m + 1);
        let mut act_in = vec![Var::State(ia), Var::StateDot(ia)];
        if free {
            controls.push(VarInfo::new(format!("{name}_e"), 1e-3, 1.0));
            act_in.push(Var::Control(m));
        }
        act_in.push(Var::Time);
        act_in.extend(&pvars);
        terms.push(TermSpec::new(
            format!("activation {name}"),
            vec![ia],
            act_in,
            ActivationRow {
                ctx: ctx.clone(),
                m,
                free,
            },
        ));
        let mut con_in = vec![Var::State(ia), Var::State(il), Var::StateDot(il), Var::Time];
        con_in.extend(&pvars);
        terms.push(TermSpec::new(
            format!("contraction {name}"),
            vec![il],
            con_in,
            ContractionRow {
                ctx: ctx.clone(),
                m,
            },
        ));
    }
    let mdl = Arc::new(Model {
        name: trial.name.clone(),
        states,
        controls,
        parameters: params.iter().map(|p| p.name.clone()).collect(),
        residuals,
        terms,
    });
    let mut ph = Phase::new(trial.name.clone(), mdl, Duration::Fixed(trial.duration));
    ph.equilibrium = (0..2 * nm).collect();
    let mut tin: Vec<Var> = (0..nm).map(|m| Var::State(2 * m + 1)).collect();
    tin.push(Var::Time);
    tin.extend(&pvars);
    ph.goals.push(Goal::Integrand {
        spec: TermSpec::new(
            format!("torque error {}", trial.name),
            Vec::new(),
            tin,
            TorqueError { ctx },
        ),
        weight: 1.0,
        squared: true,
    });
    if let Excitation::Free { effort } = trial.excitation
        && effort > 0.0
    {
        let w = effort / trial.duration;
        ph.goals.push(Goal::Effort {
            weights: (0..nm).map(|m| (m, w)).collect(),
        });
    }
    ph
}

/// The whole problem: one phase per trial, the fitted parameters shared; priors weighted by
/// `prior_weight` (the estimated noise variance of the scaled residuals, so that the objective
/// is proportional to the negative log posterior).
pub fn ocp(
    name: &str,
    model: &Arc<FitModel>,
    params: &[ParamDef],
    trials: &[TrialMesh],
    prior_weight: f64,
    scheme: Scheme,
) -> Ocp {
    // the decision variables are theta = p / scale
    let params: &[ParamDef] = &params
        .iter()
        .zip(&model.scales)
        .map(|(d, &s)| ParamDef {
            name: d.name.clone(),
            bounds: Bounds::new(d.bounds.lower / s, d.bounds.upper / s),
            start: d.start / s,
            prior: d.prior.map(|(m, sd)| (m / s, sd / s)),
        })
        .collect::<Vec<_>>();
    Ocp {
        name: name.to_string(),
        parameters: params
            .iter()
            .map(|p| ParameterInfo {
                name: p.name.clone(),
                bounds: p.bounds,
                guess: p.start,
            })
            .collect(),
        phases: trials
            .iter()
            .map(|t| phase(model, params, t, scheme))
            .collect(),
        priors: if prior_weight > 0.0 {
            params
                .iter()
                .enumerate()
                .filter_map(|(i, p)| {
                    p.prior.map(|(mean, sd)| Prior {
                        parameter: i,
                        mean,
                        sd,
                        weight: prior_weight,
                    })
                })
                .collect()
        } else {
            Vec::new()
        },
    }
}
