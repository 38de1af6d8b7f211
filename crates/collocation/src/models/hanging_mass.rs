//! Hanging mass: a mass hangs from a vertical muscle; `y` = muscle length = depth of the mass
//! below the origin [m]: `m ydd = m g - F_SEC`.

use std::sync::Arc;

use hilltop_muscle::Muscle;
use serde::{Deserialize, Serialize};

use super::muscle_terms::{
    ActivationTerm, ContractionTerm, LinearPath, MuscleForceTerm, contraction_inputs, force_inputs,
};
use super::{G, default_muscle};
use crate::Var::*;
use crate::error::{CollocationError, invalid_problem};
use crate::problem::{Duration, Model, Ocp, Phase, VarInfo};
use crate::term::{LinearTerm, TermSpec};
use crate::trajectory::Trajectory;

/// The hanging-mass problem; `Default` is issue 4's problem 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct HangingMass {
    /// Mass [kg] (5).
    pub mass: f64,
    /// Muscle `F_o` [N] (400).
    pub f_max: f64,
    /// Muscle `L_o` [m] (0.10).
    pub l_opt: f64,
    /// Muscle `L_u` [m] (0.20).
    pub l_slack: f64,
    /// Fast-twitch fraction (0.5).
    pub ft: f64,
    /// Start depth [m] (0.30).
    pub y_start: f64,
    /// End depth [m] (0.27).
    pub y_end: f64,
    /// Duration [s] (0.5).
    pub duration: f64,
    /// Gravitational acceleration [m/s^2] (9.81).
    pub gravity: f64,
}

impl Default for HangingMass {
    fn default() -> Self {
        HangingMass {
            mass: 5.0,
            f_max: 400.0,
            l_opt: 0.10,
            l_slack: 0.20,
            ft: 0.5,
            y_start: 0.30,
            y_end: 0.27,
            duration: 0.5,
            gravity: G,
        }
    }
}

impl HangingMass {
    /// The muscle.
    pub fn muscle(&self) -> Result<Muscle, CollocationError> {
        default_muscle(self.f_max, self.l_opt, self.l_slack, self.ft)
    }

    /// States `[y, ydot, a, l]`, control `[e]`, residuals
    /// `[kinematics (m/s), mass (N), activation (1/s), contraction (-)]`.
    pub fn model(&self) -> Result<Model, CollocationError> {
        if !(self.mass > 0.0 && self.mass.is_finite()) {
            return Err(invalid_problem(
                "hanging mass",
                format!("mass {} kg; expected > 0", self.mass),
            ));
        }
        let muscle = self.muscle()?;
        let path = LinearPath {
            l0: 0.0,
            dl_dq: 1.0,
        };
        let (y, yd, a, l) = (0, 1, 2, 3);
        Ok(Model {
            name: "hanging mass".into(),
            states: vec![
                VarInfo::new("y", 0.2, 0.4),
                VarInfo::new("ydot", -2.0, 2.0),
                VarInfo::new("a", 0.01, 1.0),
                VarInfo::new("l", 0.3, 1.7),
            ],
            controls: vec![VarInfo::new("e", 0.01, 1.0)],
            parameters: Vec::new(),
            residuals: vec![
                "kinematics".into(),
                "mass".into(),
                "activation".into(),
                "contraction".into(),
            ],
            terms: vec![
                // dy/dt - ydot = 0
                TermSpec::new(
                    "kinematics",
                    vec![0],
                    vec![StateDot(y), State(yd)],
                    LinearTerm::new(2, vec![1.0, -1.0], vec![0.0]),
                )
                .linear(),
                // m ydd - m g (+ F_SEC from the muscle term) = 0
                TermSpec::new(
                    "inertia and gravity",
                    vec![1],
                    vec![StateDot(yd)],
                    LinearTerm::new(1, vec![self.mass], vec![-self.mass * self.gravity]),
                )
                .linear(),
                TermSpec::new(
                    "muscle force",
                    vec![1],
                    force_inputs(&muscle, l, y, yd),
                    MuscleForceTerm { muscle, path },
                ),
                TermSpec::new(
                    "activation",
                    vec![2],
                    vec![State(a), StateDot(a), Control(0)],
                    ActivationTerm { muscle },
                ),
                TermSpec::new(
                    "contraction",
                    vec![3],
                    contraction_inputs(&muscle, a, l, y, yd),
                    ContractionTerm { muscle, path },
                ),
            ],
        })
    }

    /// Lift from `y_start` to `y_end` in `duration`, at rest at both ends, starting in static
    /// equilibrium (mass and contraction rows at zero derivatives), minimizing `integral e^2`.
    pub fn problem(&self) -> Result<Ocp, CollocationError> {
        let model = Arc::new(self.model()?);
        let mut ph = Phase::new("hanging mass", model, Duration::Fixed(self.duration));
        ph.fix_initial("y", self.y_start)?
            .fix_initial("ydot", 0.0)?
            .fix_final("y", self.y_end)?
            .fix_final("ydot", 0.0)?
            .equilibrium_at_start(&["mass", "contraction"])?
            .minimize_effort(&[("e", 1.0)])?;
        Ok(Ocp::single(ph))
    }

    /// The stated guess: `y` linear, `ydot` the average speed, `a = 0.1`, `l = 1`, `e = 0.1`.
    pub fn guess(&self, ocp: &Ocp) -> Result<Trajectory, CollocationError> {
        let v = (self.y_end - self.y_start) / self.duration;
        Trajectory::linear_guess(
            &ocp.phases[0],
            2,
            &[self.y_start, v, 0.1, 1.0],
            &[self.y_end, v, 0.1, 1.0],
            &[0.1],
        )
    }

    /// The stated guess on `nodes` nodes with the fiber length at static equilibrium for the
    /// guessed activation and depth (a consistent start for the fiber-equilibrium rows).
    pub fn guess_equilibrium(
        &self,
        ocp: &Ocp,
        nodes: usize,
    ) -> Result<Trajectory, CollocationError> {
        let v = (self.y_end - self.y_start) / self.duration;
        let mut g = Trajectory::linear_guess(
            &ocp.phases[0],
            nodes,
            &[self.y_start, v, 0.1, 1.0],
            &[self.y_end, v, 0.1, 1.0],
            &[0.1],
        )?;
        let path = LinearPath {
            l0: 0.0,
            dl_dq: 1.0,
        };
        super::equilibrate_fibers(&mut g, &[(self.muscle()?, path, 2, 3, 0)])?;
        Ok(g)
    }
}
