//! Forward simulation: model + control signal + initial state + integrator settings + output
//! times -> states, muscle outputs, statistics and a status.

use hilltop_sim::{IntegratorSettings, Interpolated, Output, Stats, Status};
use serde::Serialize;

use crate::error::SimulationError;
use crate::explicit::ForwardSystem;
use crate::{MuscleOutput, MusculoskeletalModel};

/// Where a simulation starts.
#[derive(Clone, Debug, PartialEq)]
pub enum InitialState {
    /// A full state in the model's layout (`[q, qd, a, l]`).
    State(Vec<f64>),
    /// Static equilibrium at coordinates `q` and speeds `qd`: activation equilibrium
    /// `a = e(t0)` (Eq. 11) and fiber equilibrium at `L_m(q)` (Eq. 41 with zero CC velocity),
    /// see [`MusculoskeletalModel::equilibrium_state`].
    Equilibrium {
        /// Coordinates [rad or m].
        q: Vec<f64>,
        /// Speeds [rad/s or m/s].
        qd: Vec<f64>,
    },
}

/// What [`simulate`] returns. On failure (`status` not success) the vectors hold the output
/// times reached.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimulationResult {
    /// How the integration ended (with the time reached and a diagnosis on failure).
    pub status: Status,
    /// Integrator work counters.
    pub stats: Stats,
    /// Output times \[s\].
    pub times: Vec<f64>,
    /// States at `times` (model layout).
    pub states: Vec<Vec<f64>>,
    /// Controls at `times` (right-continuous at jumps of a zero-order hold).
    pub controls: Vec<Vec<f64>>,
    /// `f(x, u)` at `times` (NaN where the right-hand side cannot be evaluated, which can
    /// happen only on interpolated output of a failing run).
    pub state_derivatives: Vec<Vec<f64>>,
    /// Per output time, one [`MuscleOutput`] per muscle.
    pub muscles: Vec<Vec<MuscleOutput>>,
    /// The initial state used (given or computed).
    pub initial_state: Vec<f64>,
    /// Time reached \[s\].
    pub t_final: f64,
    /// State at `t_final`.
    pub y_final: Vec<f64>,
}

impl SimulationResult {
    /// Column `i` of the states over time.
    pub fn state_series(&self, i: usize) -> Vec<f64> {
        self.states.iter().map(|x| x[i]).collect()
    }
}

/// Integrates the model under `controls` (one channel per control: excitations in [0, 1],
/// then actuator controls; linear or zero-order hold; `None`: every control zero, e.g. for a
/// model without muscles and actuators) from `initial` over the span of `times`
/// (at least two, non-decreasing, `times[0]` is t0), reporting at `times`. The signal's
/// breakpoints are passed to the integrator as stops.
///
/// `Err` only for bad input (settings, times, channel count, excitation range, dimensions, an
/// initial state with zero activation, no fiber equilibrium). A numerical failure is a
/// [`SimulationResult::status`] with a diagnosis (e.g. a muscle whose tendon force no fiber
/// velocity can balance), never a panic.
pub fn simulate(
    model: &MusculoskeletalModel,
    controls: Option<&Interpolated>,
    initial: &InitialState,
    settings: &IntegratorSettings,
    times: &[f64],
) -> Result<SimulationResult, SimulationError> {
    settings.validate()?;
    if times.len() < 2 {
        return Err(SimulationError::Times(format!(
            "{} output times given, expected at least two (start and end)",
            times.len()
        )));
    }
    if let Some(i) = times.iter().position(|t| !t.is_finite()) {
        return Err(SimulationError::Times(format!(
            "time {i} is {}, expected finite",
            times[i]
        )));
    }
    if let Some(i) = times.windows(2).position(|w| w[1] < w[0]) {
        return Err(SimulationError::Times(format!(
            "not non-decreasing at index {}: {} then {}",
            i + 1,
            times[i],
            times[i + 1]
        )));
    }
    let (t0, t_end) = (times[0], times[times.len() - 1]);
    if t_end <= t0 {
        return Err(SimulationError::Times(format!(
            "end time {t_end} is not after the start time {t0}"
        )));
    }
    let mut sys = ForwardSystem::new(model, controls)?;
    let eval = |t: f64, u: &mut [f64]| -> Result<(), SimulationError> {
        match controls {
            Some(c) => Ok(c.eval(t, u)?),
            None => Ok(()),
        }
    };
    if let Some(c) = controls {
        for &t in c.times() {
            for m in 0..model.n_muscles() {
                let e = c.value(t, model.excitation_index(m))?;
                if !(0.0..=1.0).contains(&e) {
                    return Err(SimulationError::Excitation {
                        muscle: model.muscle_name(m).to_string(),
                        t,
                        value: e,
                    });
                }
            }
        }
    }
    let mut u = vec![0.0; model.n_controls()];
    eval(t0, &mut u)?;
    let x0 = match initial {
        InitialState::State(x) => x.clone(),
        InitialState::Equilibrium { q, qd } => {
            model.equilibrium_state(q, qd, &u[..model.n_muscles()])?
        }
    };
    model.check_state(&x0)?;
    let tstops: Vec<f64> = controls
        .map(|c| c.breakpoints())
        .unwrap_or_default()
        .into_iter()
        .filter(|&t| t > t0 && t < t_end)
        .collect();
    let sol = settings.solve(&mut sys, t0, &x0, t_end, Output::Times(times), &tstops)?;

    let n = model.n_states();
    let mut scratch = model.explicit_scratch();
    let mut controls_out = Vec::with_capacity(sol.t.len());
    let mut derivs = Vec::with_capacity(sol.t.len());
    let mut muscles = Vec::with_capacity(sol.t.len());
    for (&t, x) in sol.t.iter().zip(&sol.y) {
        let mut u = vec![0.0; model.n_controls()];
        eval(t, &mut u)?;
        let mut xdot = vec![0.0; n];
        if model.explicit_rhs(x, &u, &mut xdot, &mut scratch).is_err() {
            xdot.fill(f64::NAN);
        }
        muscles.push(model.muscle_outputs(x, &xdot, &u));
        controls_out.push(u);
        derivs.push(xdot);
    }
    Ok(SimulationResult {
        status: sol.status,
        stats: sol.stats,
        times: sol.t,
        states: sol.y,
        controls: controls_out,
        state_derivatives: derivs,
        muscles,
        initial_state: x0,
        t_final: sol.t_final,
        y_final: sol.y_final,
    })
}

/// Deviation of a simulation from a reference trajectory, per state: what `hilltop solve`'s
/// re-simulation check reports for a collocation solution.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Resimulation {
    /// The simulation from the reference's first state under the reference's controls.
    pub result: SimulationResult,
    /// Per state (model layout), RMS of `simulated - reference` over the times reached.
    pub rms: Vec<f64>,
    /// Per state, the largest `|simulated - reference|` over the times reached.
    pub max: Vec<f64>,
}

/// Integrates `controls` from the reference's first state and compares with the reference
/// states at its times (model layout, one row per time). If the simulation fails, the
/// deviations cover the times it reached; its status says why.
pub fn resimulate(
    model: &MusculoskeletalModel,
    controls: Option<&Interpolated>,
    times: &[f64],
    reference: &[Vec<f64>],
    settings: &IntegratorSettings,
) -> Result<Resimulation, SimulationError> {
    if reference.len() != times.len() {
        return Err(SimulationError::Times(format!(
            "{} reference states for {} times (expected one per time)",
            reference.len(),
            times.len()
        )));
    }
    let n = model.n_states();
    if let Some(k) = reference.iter().position(|x| x.len() != n) {
        return Err(crate::ModelError::Dimension {
            what: "reference state",
            found: reference[k].len(),
            expected: n,
        }
        .into());
    }
    let result = simulate(
        model,
        controls,
        &InitialState::State(reference[0].clone()),
        settings,
        times,
    )?;
    let mut rms = vec![0.0; n];
    let mut max = vec![0.0f64; n];
    for (x, r) in result.states.iter().zip(reference) {
        for i in 0..n {
            let d = (x[i] - r[i]).abs();
            rms[i] += d * d;
            max[i] = max[i].max(d);
        }
    }
    let count = result.states.len().max(1) as f64;
    rms.iter_mut().for_each(|v| *v = (*v / count).sqrt());
    Ok(Resimulation { result, rms, max })
}
