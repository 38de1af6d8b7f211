//! Goal and constraint terms of problem files (hilltop-collocation [`Term`]s, generic over the
//! scalar so the transcription differentiates them exactly).

use std::sync::Arc;

use hilltop_collocation::{Scalar, Term};
use hilltop_muscle::Muscle;

/// A reference signal sampled at increasing times, linearly interpolated, ends held.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// Times [s] from the phase start, strictly increasing.
    pub times: Arc<[f64]>,
    /// Values.
    pub values: Arc<[f64]>,
}

impl Reference {
    /// The reference at `t` (a scalar, so a free duration is differentiated through `t`).
    pub fn at<T: Scalar>(&self, t: T) -> T {
        let (ts, vs) = (&self.times, &self.values);
        let n = ts.len();
        let tr = t.re();
        if n == 1 || tr <= ts[0] {
            return T::from(vs[0]);
        }
        if tr >= ts[n - 1] {
            return T::from(vs[n - 1]);
        }
        let k = ts.partition_point(|&s| s <= tr).clamp(1, n - 1);
        let slope = (vs[k] - vs[k - 1]) / (ts[k] - ts[k - 1]);
        (t - ts[k - 1]) * slope + vs[k - 1]
    }
}

/// `sqrt(w) (x - r(t))`: inputs `[x, t]` (squared and integrated by the goal): state tracking.
#[derive(Clone, Debug)]
pub struct TrackTerm {
    /// The reference.
    pub reference: Reference,
    /// Square root of the weight factor.
    pub sqrt_w: f64,
}

impl Term for TrackTerm {
    fn num_inputs(&self) -> usize {
        2
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        out[0] = (x[0] - self.reference.at(x[1])) * self.sqrt_w;
    }
}

/// Largest number of coordinates a [`TorqueTrackTerm`] supports (stack scratch size).
pub const MAX_TORQUE_COORDINATES: usize = 16;

/// Muscle-generated generalized force at coordinate `k` minus a reference:
/// `sum_m (r_m(q) F_m)_k - tau_ref(t)` [N m or N], with `F_m` the muscle's force on the
/// skeleton (hilltop-muscle `muscle_force`, Eqs. 1-2, 8) and `r_m` its moment arms from the
/// body model's path (Eq. 39).
///
/// Inputs: the coordinates `deps` (values), each muscle's `l`, then (only when some muscle has
/// an SEC damper, Eq. 10) the speeds of `deps` and each muscle's `l_dot`; last the time `t`.
#[derive(Clone, Debug)]
pub struct TorqueTrackTerm {
    /// The skeleton (paths).
    pub body: Arc<hilltop_body::Model>,
    /// `(body muscle index, muscle)` of every muscle crossing the coordinate.
    pub muscles: Vec<(usize, Muscle)>,
    /// Coordinate index.
    pub coordinate: usize,
    /// The coordinates the muscles' paths read.
    pub deps: Vec<usize>,
    /// Whether rates are inputs.
    pub damped: bool,
    /// The measured torque.
    pub reference: Reference,
}

impl Term for TorqueTrackTerm {
    fn num_inputs(&self) -> usize {
        let per = self.deps.len() + self.muscles.len();
        if self.damped { 2 * per + 1 } else { per + 1 }
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        let nq = self.body.nq();
        let (nd, nm) = (self.deps.len(), self.muscles.len());
        let mut q = [T::zero(); MAX_TORQUE_COORDINATES];
        let mut qd = [T::zero(); MAX_TORQUE_COORDINATES];
        let mut gforce = [T::zero(); MAX_TORQUE_COORDINATES];
        for (j, &k) in self.deps.iter().enumerate() {
            q[k] = x[j];
            if self.damped {
                qd[k] = x[nd + nm + j];
            }
        }
        let mut tau = T::zero();
        for (i, (mi, mu)) in self.muscles.iter().enumerate() {
            let m: Muscle<T> = mu.cast();
            let l = x[nd + i];
            let (lm, lm_dot, l_dot) = if self.damped {
                let (lm, v) = self.body.muscle_length_velocity(*mi, &q[..nq], &qd[..nq]);
                (lm, v, x[2 * nd + nm + i])
            } else {
                (self.body.muscle_length(*mi, &q[..nq]), T::zero(), T::zero())
            };
            let f = m.muscle_force(l, l_dot, lm, lm_dot);
            for g in gforce[..nq].iter_mut() {
                *g = T::zero();
            }
            self.body
                .muscle_generalized_force(*mi, &q[..nq], f, &mut gforce[..nq]);
            tau += gforce[self.coordinate];
        }
        out[0] = tau - self.reference.at(x[x.len() - 1]);
    }
}

/// Minetti-Alexander metabolic rate of one muscle divided by `scale` (Eqs. 33-34): inputs
/// `[a, l_dot]`, output [W or W/kg] (integrated, not squared, by the goal).
#[derive(Clone, Debug)]
pub struct MetabolicTerm {
    /// The muscle.
    pub muscle: Muscle,
    /// 1 or the model mass [kg].
    pub scale: f64,
}

impl Term for MetabolicTerm {
    fn num_inputs(&self) -> usize {
        2
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        let m: Muscle<T> = self.muscle.cast();
        out[0] = m.metabolic_rate(x[0], T::zero(), x[1]) / self.scale;
    }
}

/// `(x(T) - x(0)) / T`: inputs `[x(0), x(T), T]`, output [unit/s]: average speed.
#[derive(Clone, Copy, Debug)]
pub struct AverageSpeedTerm;

impl Term for AverageSpeedTerm {
    fn num_inputs(&self) -> usize {
        3
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        out[0] = (x[1] - x[0]) / x[2];
    }
}

/// `T`: input `[T]` (the final-time goal).
#[derive(Clone, Copy, Debug)]
pub struct DurationTerm;

impl Term for DurationTerm {
    fn num_inputs(&self) -> usize {
        1
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        out[0] = x[0];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hilltop_muscle::num_dual::Dual64;

    #[test]
    fn reference_interpolates_and_differentiates_in_time() {
        let r = Reference {
            times: vec![0.0, 1.0, 3.0].into(),
            values: vec![1.0, 3.0, -1.0].into(),
        };
        assert_eq!(r.at(0.5), 2.0);
        assert_eq!(r.at(-1.0), 1.0);
        assert_eq!(r.at(5.0), -1.0);
        // slope in the second segment is -2
        let d = r.at(Dual64::from(2.0).derivative());
        assert_eq!((d.re, d.eps), (1.0, -2.0));
    }

    #[test]
    fn average_speed_and_metabolic_terms() {
        let mut out = [0.0_f64];
        AverageSpeedTerm.eval(&[1.0, 3.6, 2.0], &[], &mut out);
        assert_eq!(out[0], 1.3);
        // isometric Minetti-Alexander rate: a F_o L_o v_max 0.054 (Eq. 33 at s = 0)
        let m = hilltop_collocation::models::default_muscle(1000.0, 0.1, 0.2, 0.5).unwrap();
        MetabolicTerm {
            muscle: m,
            scale: 2.0,
        }
        .eval(&[0.5, 0.0], &[], &mut out);
        assert!((out[0] - 0.5 * 1000.0 * 0.1 * 12.0 * 0.054 / 2.0).abs() < 1e-12);
    }
}
