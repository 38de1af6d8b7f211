//! Per-muscle output quantities for writers (lengths, forces, activation, moment arms, energy).

use hilltop_muscle::{PecModel, pennation};
use hilltop_sim::RhsError;
use serde::Serialize;

use crate::MusculoskeletalModel;

/// One muscle's state and forces at one instant. SI units.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MuscleOutput {
    /// Excitation `e` [-].
    pub excitation: f64,
    /// Activation `a` [-].
    pub activation: f64,
    /// Muscle-tendon (origin-to-insertion) length `L_m` \[m\] (Eqs. 36/38).
    pub muscle_length: f64,
    /// `dL_m/dt` [m/s] (lengthening positive).
    pub muscle_velocity: f64,
    /// CC length `L_CC` \[m\].
    pub fiber_length: f64,
    /// Normalized CC length `l = L_CC / L_o` [-].
    pub normalized_fiber_length: f64,
    /// CC velocity `dl/dt` [L_o/s] (shortening negative).
    pub normalized_fiber_velocity: f64,
    /// Pennation angle `theta` \[rad\] (Eq. 5; 0 when pennation is off).
    pub pennation_angle: f64,
    /// SEC length `L_SEC = L_m - L_CC cos(theta)` \[m\] (Eq. 3).
    pub tendon_length: f64,
    /// SEC force `F_SEC` \[N\] (Eqs. 6-10).
    pub tendon_force: f64,
    /// CC force from kinetic equilibrium, `F_SEC / cos(theta) - F_PEC,cc` \[N\] (Eqs. 4, 31).
    pub cc_force: f64,
    /// Passive force of the PEC \[N\] (CC-parallel, Eq. 31, or whole-muscle, Eq. 32; 0 without).
    pub pec_force: f64,
    /// Force on the skeleton `F_m` \[N\] (SEC plus whole-muscle PEC, Eq. 32).
    pub muscle_force: f64,
    /// Minetti-Alexander metabolic rate \[W\] (Eqs. 33-34).
    pub metabolic_rate: f64,
    /// Moment arms `r_j = -dL_m/dq_j` about every coordinate (Eq. 39) [m or -].
    pub moment_arms: Vec<f64>,
}

impl MuscleOutput {
    /// Names of the scalar fields, in the order of [`MuscleOutput::scalars`] (CSV columns).
    pub const FIELDS: [&'static str; 14] = [
        "excitation",
        "activation",
        "muscle_length",
        "muscle_velocity",
        "fiber_length",
        "normalized_fiber_length",
        "normalized_fiber_velocity",
        "pennation_angle",
        "tendon_length",
        "tendon_force",
        "cc_force",
        "pec_force",
        "muscle_force",
        "metabolic_rate",
    ];

    /// The scalar fields in the order of [`MuscleOutput::FIELDS`].
    pub fn scalars(&self) -> [f64; 14] {
        [
            self.excitation,
            self.activation,
            self.muscle_length,
            self.muscle_velocity,
            self.fiber_length,
            self.normalized_fiber_length,
            self.normalized_fiber_velocity,
            self.pennation_angle,
            self.tendon_length,
            self.tendon_force,
            self.cc_force,
            self.pec_force,
            self.muscle_force,
            self.metabolic_rate,
        ]
    }
}

impl MusculoskeletalModel {
    /// Muscle `m`'s outputs at state `x` and controls `u`, with CC velocity `l_dot` [L_o/s]
    /// (e.g. from a collocation solution's state derivatives). Panics on wrong lengths.
    pub fn muscle_output(&self, m: usize, x: &[f64], u: &[f64], l_dot: f64) -> MuscleOutput {
        let nq = self.nq();
        assert_eq!(x.len(), self.n_states(), "x has the state layout");
        let muscle = &self.muscles()[m];
        let p = &muscle.params;
        let (q, qd) = (&x[..nq], &x[nq..2 * nq]);
        let (a, l) = (x[self.activation_index(m)], x[self.fiber_index(m)]);
        let (lm, lm_dot) = self.body().muscle_length_velocity(m, q, qd);
        let mut moment_arms = vec![0.0; nq];
        self.body().muscle_moment_arms(m, q, &mut moment_arms);
        let cos = muscle.cos_pennation(l);
        let tendon_force = muscle.tendon_force(l, l_dot, lm, lm_dot);
        let pec_force = match muscle.model.pec {
            PecModel::ParallelToMuscle => muscle.pec_force_muscle(lm),
            _ => muscle.pec_force_cc(l),
        };
        MuscleOutput {
            excitation: u[self.excitation_index(m)],
            activation: a,
            muscle_length: lm,
            muscle_velocity: lm_dot,
            fiber_length: l * p.l_opt,
            normalized_fiber_length: l,
            normalized_fiber_velocity: l_dot,
            pennation_angle: if muscle.model.pennation {
                pennation::angle(l * p.l_opt, p.l_opt, p.pennation_opt)
            } else {
                0.0
            },
            tendon_length: muscle.sec_length(l, lm),
            tendon_force,
            cc_force: tendon_force / cos - muscle.pec_force_cc(l),
            pec_force,
            muscle_force: muscle.muscle_force(l, l_dot, lm, lm_dot),
            metabolic_rate: muscle.metabolic_rate(a, l, l_dot),
            moment_arms,
        }
    }

    /// Every muscle's outputs, CC velocities taken from `xdot` (state layout).
    pub fn muscle_outputs(&self, x: &[f64], xdot: &[f64], u: &[f64]) -> Vec<MuscleOutput> {
        (0..self.n_muscles())
            .map(|m| self.muscle_output(m, x, u, xdot[self.fiber_index(m)]))
            .collect()
    }

    /// Every muscle's outputs, CC velocities from the explicit form (FV inversion, step 6).
    pub fn explicit_muscle_outputs(
        &self,
        x: &[f64],
        u: &[f64],
    ) -> Result<Vec<MuscleOutput>, RhsError> {
        let mut xdot = vec![0.0; self.n_states()];
        let mut s = self.explicit_scratch();
        self.explicit_rhs(x, u, &mut xdot, &mut s)?;
        Ok(self.muscle_outputs(x, &xdot, u))
    }
}
