//! Pendulum with two muscles: a segment hangs from a revolute joint, `q = 0` hanging down:
//! `I_joint qdd + m g d sin q = r1 F_SEC1 + r2 F_SEC2`, `L_mi = L0_i - r_i q`.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::muscle_terms::{
    ActivationTerm, ContractionTerm, LinearPath, MuscleForceTerm, contraction_inputs, force_inputs,
};
use super::{G, default_muscle};
use crate::Var::*;
use crate::error::{CollocationError, invalid_problem};
use crate::problem::{Duration, Model, Ocp, Phase, VarInfo};
use crate::term::{LinearTerm, Scalar, Term, TermSpec};
use crate::trajectory::Trajectory;

/// One muscle of the pendulum.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PendulumMuscle {
    /// Moment arm `r` [m] (positive: flexes towards positive q).
    pub moment_arm: f64,
    /// Muscle-tendon length at `q = 0` [m].
    pub length_at_zero: f64,
    /// `F_o` [N].
    pub f_max: f64,
    /// `L_o` [m].
    pub l_opt: f64,
    /// `L_u` [m].
    pub l_slack: f64,
    /// Fast-twitch fraction.
    pub ft: f64,
}

/// The pendulum problem; `Default` is issue 4's problem 2.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Pendulum {
    /// Segment mass [kg] (4).
    pub mass: f64,
    /// Joint to centre of mass [m] (0.25).
    pub com: f64,
    /// Moment of inertia about the centre of mass [kg m^2] (0.05).
    pub inertia_com: f64,
    /// The muscles.
    pub muscles: Vec<PendulumMuscle>,
    /// Start angle [rad] (0).
    pub q_start: f64,
    /// End angle [rad] (1.0).
    pub q_end: f64,
    /// Duration [s] (0.6).
    pub duration: f64,
    /// Gravitational acceleration [m/s^2] (9.81).
    pub gravity: f64,
    /// Activation at the start (0.01).
    pub a_start: f64,
}

impl Default for Pendulum {
    fn default() -> Self {
        Pendulum {
            mass: 4.0,
            com: 0.25,
            inertia_com: 0.05,
            muscles: vec![
                PendulumMuscle {
                    moment_arm: 0.04,
                    length_at_zero: 0.3525,
                    f_max: 1500.0,
                    l_opt: 0.08,
                    l_slack: 0.25,
                    ft: 0.5,
                },
                PendulumMuscle {
                    moment_arm: -0.03,
                    length_at_zero: 0.287,
                    f_max: 1000.0,
                    l_opt: 0.10,
                    l_slack: 0.20,
                    ft: 0.3,
                },
            ],
            q_start: 0.0,
            q_end: 1.0,
            duration: 0.6,
            gravity: G,
            a_start: 0.01,
        }
    }
}

/// `I_joint qdd + m g d sin q`, inputs `[qdd, q]` [N m].
#[derive(Clone, Copy, Debug)]
struct Swing {
    inertia_joint: f64,
    mgd: f64,
}

impl Term for Swing {
    fn num_inputs(&self) -> usize {
        2
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        out[0] = x[0] * self.inertia_joint + x[1].sin() * self.mgd;
    }
}

impl Pendulum {
    /// States `[q, qdot, a1, l1, a2, l2, ...]`, controls `[e1, e2, ...]`, residuals
    /// `[kinematics (rad/s), joint (N m), activation i (1/s), contraction i (-) ...]`.
    pub fn model(&self) -> Result<Model, CollocationError> {
        if !(self.mass > 0.0 && self.inertia_com >= 0.0 && self.com.is_finite()) {
            return Err(invalid_problem(
                "pendulum",
                "expected mass > 0, inertia >= 0, finite com",
            ));
        }
        let (q, qd) = (0, 1);
        let mut states = vec![
            VarInfo::new("q", -0.5, 1.5),
            VarInfo::new("qdot", -20.0, 20.0),
        ];
        let mut controls = Vec::new();
        let mut residuals = vec!["kinematics".to_string(), "joint".to_string()];
        let mut terms = vec![
            TermSpec::new(
                "kinematics",
                vec![0],
                vec![StateDot(q), State(qd)],
                LinearTerm::new(2, vec![1.0, -1.0], vec![0.0]),
            )
            .linear(),
            TermSpec::new(
                "swing",
                vec![1],
                vec![StateDot(qd), State(q)],
                Swing {
                    inertia_joint: self.inertia_com + self.mass * self.com * self.com,
                    mgd: self.mass * self.gravity * self.com,
                },
            ),
        ];
        for (i, pm) in self.muscles.iter().enumerate() {
            let k = i + 1;
            let muscle = default_muscle(pm.f_max, pm.l_opt, pm.l_slack, pm.ft)?;
            let path = LinearPath {
                l0: pm.length_at_zero,
                dl_dq: -pm.moment_arm,
            };
            let (a, l) = (states.len(), states.len() + 1);
            states.push(VarInfo::new(format!("a{k}"), 0.01, 1.0));
            states.push(VarInfo::new(format!("l{k}"), 0.3, 1.7));
            controls.push(VarInfo::new(format!("e{k}"), 0.01, 1.0));
            let (ra, rc) = (residuals.len(), residuals.len() + 1);
            residuals.push(format!("activation {k}"));
            residuals.push(format!("contraction {k}"));
            terms.push(TermSpec::new(
                format!("muscle {k} moment"),
                vec![1],
                force_inputs(&muscle, l, q, qd),
                MuscleForceTerm { muscle, path },
            ));
            terms.push(TermSpec::new(
                format!("activation {k}"),
                vec![ra],
                vec![State(a), StateDot(a), Control(i)],
                ActivationTerm { muscle },
            ));
            terms.push(TermSpec::new(
                format!("contraction {k}"),
                vec![rc],
                contraction_inputs(&muscle, a, l, q, qd),
                ContractionTerm { muscle, path },
            ));
        }
        Ok(Model {
            name: "pendulum".into(),
            states,
            controls,
            parameters: Vec::new(),
            residuals,
            terms,
        })
    }

    /// Swing from `q_start` to `q_end` in `duration`, at rest at both ends, activations
    /// `a_start` at the start, fiber equilibrium at the start, minimizing `integral sum e_i^2`.
    pub fn problem(&self) -> Result<Ocp, CollocationError> {
        let model = Arc::new(self.model()?);
        let mut ph = Phase::new("pendulum", model, Duration::Fixed(self.duration));
        ph.fix_initial("q", self.q_start)?
            .fix_initial("qdot", 0.0)?
            .fix_final("q", self.q_end)?
            .fix_final("qdot", 0.0)?;
        let mut rows = Vec::new();
        let mut effort = Vec::new();
        let names: Vec<(String, String, String)> = (1..=self.muscles.len())
            .map(|k| (format!("a{k}"), format!("contraction {k}"), format!("e{k}")))
            .collect();
        for (a, c, e) in &names {
            ph.fix_initial(a, self.a_start)?;
            rows.push(c.as_str());
            effort.push((e.as_str(), 1.0));
        }
        ph.equilibrium_at_start(&rows)?.minimize_effort(&effort)?;
        Ok(Ocp::single(ph))
    }

    /// The stated guess: `q` linear, `qdot` the average speed, `a = 0.1`, `l = 1`, `e = 0.1`.
    pub fn guess(&self, ocp: &Ocp) -> Result<Trajectory, CollocationError> {
        let v = (self.q_end - self.q_start) / self.duration;
        let nm = self.muscles.len();
        let mut x0 = vec![self.q_start, v];
        let mut x1 = vec![self.q_end, v];
        for _ in 0..nm {
            x0.extend([0.1, 1.0]);
            x1.extend([0.1, 1.0]);
        }
        Trajectory::linear_guess(&ocp.phases[0], 2, &x0, &x1, &vec![0.1; nm])
    }

    /// The stated guess on `nodes` nodes with every fiber length at static equilibrium for the
    /// guessed activation and angle (a consistent start for the fiber-equilibrium rows).
    pub fn guess_equilibrium(
        &self,
        ocp: &Ocp,
        nodes: usize,
    ) -> Result<Trajectory, CollocationError> {
        let v = (self.q_end - self.q_start) / self.duration;
        let nm = self.muscles.len();
        let mut x0 = vec![self.q_start, v];
        let mut x1 = vec![self.q_end, v];
        for _ in 0..nm {
            x0.extend([0.1, 1.0]);
            x1.extend([0.1, 1.0]);
        }
        let mut g = Trajectory::linear_guess(&ocp.phases[0], nodes, &x0, &x1, &vec![0.1; nm])?;
        let mut list = Vec::new();
        for (i, pm) in self.muscles.iter().enumerate() {
            let muscle = default_muscle(pm.f_max, pm.l_opt, pm.l_slack, pm.ft)?;
            let path = LinearPath {
                l0: pm.length_at_zero,
                dl_dq: -pm.moment_arm,
            };
            list.push((muscle, path, 2 + 2 * i, 3 + 2 * i, 0));
        }
        super::equilibrate_fibers(&mut g, &list)?;
        Ok(g)
    }
}
