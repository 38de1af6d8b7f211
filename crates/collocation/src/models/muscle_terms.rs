//! Muscle terms for models whose muscle-tendon length is affine in one coordinate,
//! `L_m = l0 + dl_dq q` (the two test models; general paths come with hilltop-body).
//!
//! Scaling: the contraction residual is divided by `F_o` (dimensionless, hilltop-muscle's
//! `contraction_residual`, Eq. 41 / F_o), the fiber state is `l = L_CC / L_o` (normalized),
//! the activation residual (Eq. 40) is in 1/s, the mechanical rows in the model's units (N or N m).

use hilltop_muscle::{Muscle, activation};

use crate::term::{Scalar, Term};

/// `L_m = l0 + dl_dq q` [m], with `q` a model coordinate (m or rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearPath {
    /// Length at `q = 0` [m].
    pub l0: f64,
    /// `dL_m / dq` [m per unit of q]; the moment arm is `-dl_dq`.
    pub dl_dq: f64,
}

impl LinearPath {
    fn length<T: Scalar>(&self, q: T) -> T {
        q * self.dl_dq + self.l0
    }
}

/// Activation dynamics, Eq. 40: `a_dot - (e - a)(c1 e + c2)` [1/s].
/// Inputs `[a, a_dot, e]`, one output.
#[derive(Clone, Debug)]
pub struct ActivationTerm {
    /// The muscle (time constants from FT, Eqs. 14-15, unless overridden).
    pub muscle: Muscle,
}

impl Term for ActivationTerm {
    fn num_inputs(&self) -> usize {
        3
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        // Time constants are numbers (Eqs. 14-15), so only (a, a_dot, e) are lifted to T.
        let (t1, t2) = self.muscle.params.time_constants();
        let (a, a_dot, e) = (x[0], x[1], x[2]);
        out[0] = a_dot - activation::derivative(a, e, T::from(t1), T::from(t2));
    }
}

/// Contraction dynamics, Eq. 41 divided by `F_o` (dimensionless): inputs `[a, l, l_dot, q]`, plus
/// `q_dot` when the SEC is damped (Eq. 10); one output.
#[derive(Clone, Debug)]
pub struct ContractionTerm {
    /// The muscle.
    pub muscle: Muscle,
    /// Its path.
    pub path: LinearPath,
}

impl Term for ContractionTerm {
    fn num_inputs(&self) -> usize {
        if damped(&self.muscle) { 5 } else { 4 }
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        let m: Muscle<T> = self.muscle.cast();
        let lm = self.path.length(x[3]);
        let lm_dot = if x.len() > 4 {
            x[4] * self.path.dl_dq
        } else {
            T::zero()
        };
        out[0] = m.contraction_residual(x[0], x[1], x[2], lm, lm_dot);
    }
}

/// The muscle's contribution to a mechanical row `M qdd + ... = Q`, written on the left side:
/// `-Q = dl_dq F` with `F` the force on the skeleton (F_SEC; Eqs. 1-2, 8).
/// Inputs `[l, q]`, or `[l, l_dot, q, q_dot]` when the SEC is damped; one output [N or N m].
#[derive(Clone, Debug)]
pub struct MuscleForceTerm {
    /// The muscle.
    pub muscle: Muscle,
    /// Its path.
    pub path: LinearPath,
}

impl Term for MuscleForceTerm {
    fn num_inputs(&self) -> usize {
        if damped(&self.muscle) { 4 } else { 2 }
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        let m: Muscle<T> = self.muscle.cast();
        let f = if x.len() > 2 {
            let lm = self.path.length(x[2]);
            m.muscle_force(x[0], x[1], lm, x[3] * self.path.dl_dq)
        } else {
            m.muscle_force(x[0], T::zero(), self.path.length(x[1]), T::zero())
        };
        out[0] = f * self.path.dl_dq;
    }
}

/// Whether the SEC has a damper (then rates enter the SEC force, Eq. 10).
pub fn damped(m: &Muscle) -> bool {
    m.params.d_sec != 0.0
}

/// The inputs a [`ContractionTerm`] reads, given the model's state indices.
pub fn contraction_inputs(
    m: &Muscle,
    a: usize,
    l: usize,
    q: usize,
    qdot: usize,
) -> Vec<crate::Var> {
    use crate::Var::*;
    let mut v = vec![State(a), State(l), StateDot(l), State(q)];
    if damped(m) {
        v.push(State(qdot));
    }
    v
}

/// The inputs a [`MuscleForceTerm`] reads.
pub fn force_inputs(m: &Muscle, l: usize, q: usize, qdot: usize) -> Vec<crate::Var> {
    use crate::Var::*;
    if damped(m) {
        vec![State(l), StateDot(l), State(q), State(qdot)]
    } else {
        vec![State(l), State(q)]
    }
}
