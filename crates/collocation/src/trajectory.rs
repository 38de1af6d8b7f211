//! Trajectories: solutions read back from the decision vector, and initial guesses written into it.

use serde::{Deserialize, Serialize};

use crate::builtin::interpolate;
use crate::error::CollocationError;
use crate::nlp::CollocationNlp;
use crate::problem::Phase;
use crate::transcription::Scheme;

/// One phase's trajectory.
///
/// States live on the nodes (`time`); controls and state derivatives live on the scheme's
/// evaluation points (`point_time`: `t_1..t_N` for backward Euler, the interval midpoints for
/// midpoint, `t_0..t_N` for trapezoidal; see [`crate::transcription`]). Rows are time samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Phase name.
    pub phase: String,
    /// Duration [s].
    pub duration: f64,
    /// Node times [s].
    pub time: Vec<f64>,
    /// State names (columns of `states` and `state_derivatives`).
    pub state_names: Vec<String>,
    /// States, `states[k][i]` at `time[k]`.
    pub states: Vec<Vec<f64>>,
    /// Evaluation-point times [s].
    pub point_time: Vec<f64>,
    /// Control names.
    pub control_names: Vec<String>,
    /// Controls, `controls[c][j]` at `point_time[c]`.
    pub controls: Vec<Vec<f64>>,
    /// State derivatives as the scheme sees them, at `point_time`.
    pub state_derivatives: Vec<Vec<f64>>,
    /// Static parameters `(name, value)` the phase's model reads.
    pub parameters: Vec<(String, f64)>,
}

fn column(rows: &[Vec<f64>], i: usize) -> Vec<f64> {
    rows.iter().map(|r| r[i]).collect()
}

impl Trajectory {
    /// A guess on `nodes` nodes with states linear from `initial` to `final_` (so every state
    /// derivative is the constant `(final - initial) / T`) and constant `controls`.
    ///
    /// This is the stated guess when speeds are given the average speed at both ends.
    pub fn linear_guess(
        phase: &Phase,
        nodes: usize,
        initial: &[f64],
        final_: &[f64],
        controls: &[f64],
    ) -> Result<Trajectory, CollocationError> {
        let m = &phase.model;
        let (nx, nu) = (m.states.len(), m.controls.len());
        if initial.len() != nx || final_.len() != nx || controls.len() != nu || nodes < 2 {
            return Err(CollocationError::InvalidGuess(format!(
                "linear guess for '{}' needs {nx} initial and final states, {nu} controls and \
                 >= 2 nodes; got {}, {}, {}, {nodes}",
                phase.name,
                initial.len(),
                final_.len(),
                controls.len()
            )));
        }
        let t = phase.duration.nominal();
        let time: Vec<f64> = (0..nodes)
            .map(|k| t * k as f64 / (nodes - 1) as f64)
            .collect();
        let states = time
            .iter()
            .map(|&tk| {
                let s = tk / t;
                (0..nx)
                    .map(|i| initial[i] + s * (final_[i] - initial[i]))
                    .collect()
            })
            .collect();
        let rate: Vec<f64> = (0..nx).map(|i| (final_[i] - initial[i]) / t).collect();
        Ok(Trajectory {
            phase: phase.name.clone(),
            duration: t,
            state_names: m.states.iter().map(|v| v.name.clone()).collect(),
            states,
            point_time: time.clone(),
            control_names: m.controls.iter().map(|v| v.name.clone()).collect(),
            controls: vec![controls.to_vec(); nodes],
            state_derivatives: vec![rate; nodes],
            time,
            parameters: Vec::new(),
        })
    }

    /// Sets state `i` at every node `k` to `value(k, &states[k])` and refreshes its derivative
    /// at every evaluation point by the finite difference over the bracketing nodes (first and
    /// last interval at the ends). For guesses whose values follow from other states, such as
    /// fiber lengths at static equilibrium. Stops at the first error.
    pub fn set_state_with<E>(
        &mut self,
        i: usize,
        mut value: impl FnMut(usize, &[f64]) -> Result<f64, E>,
    ) -> Result<(), E> {
        for k in 0..self.states.len() {
            let v = value(k, &self.states[k])?;
            self.states[k][i] = v;
        }
        let n = self.time.len();
        if n < 2 {
            return Ok(());
        }
        for (t, d) in self
            .point_time
            .iter()
            .zip(self.state_derivatives.iter_mut())
        {
            let k = self.time.partition_point(|&s| s < *t).clamp(1, n - 1);
            d[i] = (self.states[k][i] - self.states[k - 1][i]) / (self.time[k] - self.time[k - 1]);
        }
        Ok(())
    }

    /// State `name` at the nodes.
    pub fn state(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.state_names.iter().position(|n| n == name)?;
        Some(column(&self.states, i))
    }

    /// Control `name` at the evaluation points.
    pub fn control(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.control_names.iter().position(|n| n == name)?;
        Some(column(&self.controls, i))
    }

    /// State `name` linearly interpolated at `t` (ends held).
    pub fn state_at(&self, name: &str, t: f64) -> Option<f64> {
        Some(interpolate(&self.time, &self.state(name)?, t))
    }

    /// Control `name` linearly interpolated at `t` (ends held).
    pub fn control_at(&self, name: &str, t: f64) -> Option<f64> {
        Some(interpolate(&self.point_time, &self.control(name)?, t))
    }

    /// Root-mean-square difference of state `name` against `other`, sampled at this
    /// trajectory's nodes (for regression tests against reference solutions).
    pub fn rms_state_difference(&self, other: &Trajectory, name: &str) -> Option<f64> {
        let a = self.state(name)?;
        let o = other.state(name)?;
        let s: f64 = self
            .time
            .iter()
            .zip(&a)
            .map(|(&t, v)| (v - interpolate(&other.time, &o, t)).powi(2))
            .sum();
        Some((s / a.len() as f64).sqrt())
    }
}

impl CollocationNlp {
    /// Reads the phases' trajectories out of a decision vector `z`.
    pub fn trajectories(&self, z: &[f64]) -> Vec<Trajectory> {
        self.phases
            .iter()
            .map(|ph| {
                let lay = &ph.layout;
                let n = lay.intervals;
                let t = match lay.duration {
                    Some(d) => z[d],
                    None => ph.duration.nominal(),
                };
                let h = t / n as f64;
                let time = (0..=n).map(|k| k as f64 * h).collect();
                let states: Vec<Vec<f64>> = (0..=n)
                    .map(|k| (0..lay.nx).map(|i| z[lay.state(k, i)]).collect())
                    .collect();
                let points: Vec<usize> = lay.points().collect();
                let point_time = points.iter().map(|&c| lay.point_fraction(c) * t).collect();
                let controls = points
                    .iter()
                    .map(|&c| (0..lay.nu).map(|j| z[lay.control(c, j)]).collect())
                    .collect();
                let state_derivatives = points
                    .iter()
                    .map(|&c| {
                        (0..lay.nx)
                            .map(|i| match lay.scheme {
                                Scheme::Trapezoidal => z[lay.derivative(c, i).expect("trap")],
                                _ => (states[c][i] - states[c - 1][i]) / h,
                            })
                            .collect()
                    })
                    .collect();
                Trajectory {
                    phase: ph.name.clone(),
                    duration: t,
                    time,
                    state_names: ph.state_names.clone(),
                    states,
                    point_time,
                    control_names: ph.control_names.clone(),
                    controls,
                    state_derivatives,
                    parameters: ph
                        .param_map
                        .iter()
                        .map(|&g| (self.param_names[g].clone(), z[self.param_offset + g]))
                        .collect(),
                }
            })
            .collect()
    }

    /// Builds a decision vector from one trajectory per phase (any mesh; interpolated in
    /// normalized time `t / T`, ends held). Parameters come from the trajectories where given,
    /// else from [`crate::ParameterInfo::guess`]. A free duration takes the trajectory's.
    ///
    /// States are matched by name; a trajectory without derivatives (empty
    /// `state_derivatives`) gets finite differences of its states for the trapezoidal scheme.
    pub fn initial_guess(&self, trajectories: &[Trajectory]) -> Result<Vec<f64>, CollocationError> {
        if trajectories.len() != self.phases.len() {
            return Err(CollocationError::InvalidGuess(format!(
                "{} trajectories for {} phases",
                trajectories.len(),
                self.phases.len()
            )));
        }
        let mut z = vec![0.0; self.param_offset + self.param_names.len()];
        z[self.param_offset..].copy_from_slice(&self.param_guess);
        for (ph, tr) in self.phases.iter().zip(trajectories) {
            let lay = &ph.layout;
            if let Some(d) = lay.duration {
                z[d] = tr.duration;
            }
            if tr.duration.is_nan()
                || tr.duration <= 0.0
                || tr.time.len() < 2
                || tr.states.len() != tr.time.len()
            {
                return Err(CollocationError::InvalidGuess(format!(
                    "trajectory '{}' needs a positive duration and >= 2 state samples",
                    tr.phase
                )));
            }
            let s_old: Vec<f64> = tr.time.iter().map(|t| t / tr.duration).collect();
            let p_old: Vec<f64> = tr.point_time.iter().map(|t| t / tr.duration).collect();
            let find = |names: &[String], name: &str, what: &str| {
                names.iter().position(|n| n == name).ok_or_else(|| {
                    CollocationError::InvalidGuess(format!(
                        "trajectory '{}' has no {what} '{name}' (it has: {})",
                        tr.phase,
                        names.join(", ")
                    ))
                })
            };
            for (i, name) in ph.state_names.iter().enumerate() {
                let io = find(&tr.state_names, name, "state")?;
                let col = column(&tr.states, io);
                for k in 0..lay.num_nodes() {
                    z[lay.state(k, i)] = interpolate(&s_old, &col, k as f64 / lay.intervals as f64);
                }
                if lay.derivatives.is_some() {
                    let (grid, dcol) = if tr.state_derivatives.len() == tr.point_time.len()
                        && !tr.state_derivatives.is_empty()
                    {
                        (p_old.clone(), column(&tr.state_derivatives, io))
                    } else {
                        let d: Vec<f64> = (0..col.len())
                            .map(|k| {
                                let (a, b) = (k.saturating_sub(1), (k + 1).min(col.len() - 1));
                                (col[b] - col[a]) / (tr.time[b] - tr.time[a])
                            })
                            .collect();
                        (s_old.clone(), d)
                    };
                    for k in 0..lay.num_nodes() {
                        z[lay.derivative(k, i).expect("trap")] =
                            interpolate(&grid, &dcol, k as f64 / lay.intervals as f64);
                    }
                }
            }
            for (j, name) in ph.control_names.iter().enumerate() {
                let jo = find(&tr.control_names, name, "control")?;
                let col = column(&tr.controls, jo);
                for c in lay.points() {
                    z[lay.control(c, j)] = interpolate(&p_old, &col, lay.point_fraction(c));
                }
            }
            for (name, v) in &tr.parameters {
                if let Some(g) = self.param_names.iter().position(|n| n == name) {
                    z[self.param_offset + g] = *v;
                }
            }
        }
        Ok(z)
    }
}
