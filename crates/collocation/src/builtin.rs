//! Terms the transcription creates itself (defects, effort, tracking).

use crate::term::{Scalar, Term};

/// Trapezoidal defect of one state: `x_k - x_{k-1} - T f (v_k + v_{k-1})`, `f = 1 / (2N)`.
/// Inputs `[x_k, x_{k-1}, v_k, v_{k-1}, T]`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Defect {
    pub factor: f64,
}

impl Term for Defect {
    fn num_inputs(&self) -> usize {
        5
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        out[0] = x[0] - x[1] - x[4] * (x[2] + x[3]) * self.factor;
    }
}

/// Effort residuals `sqrt(w_j) u_j`, one per control (squared and integrated by the goal):
/// the term behind [`crate::Goal::Effort`], public so callers can build effort integrands of
/// their own (e.g. over a subset of controls or under their own goal name).
#[derive(Clone, Debug)]
pub struct EffortTerm {
    /// Square roots of the per-control weights.
    pub sqrt_w: Vec<f64>,
}

impl Term for EffortTerm {
    fn num_inputs(&self) -> usize {
        self.sqrt_w.len()
    }
    fn num_outputs(&self) -> usize {
        self.sqrt_w.len()
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        for ((o, xi), w) in out.iter_mut().zip(x).zip(&self.sqrt_w) {
            *o = *xi * *w;
        }
    }
}

/// Tracking residual `v - data[0]` (squared by the goal).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Tracking;

impl Term for Tracking {
    fn num_inputs(&self) -> usize {
        1
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], data: &[f64], out: &mut [T]) {
        out[0] = x[0] - data[0];
    }
}

/// Linear interpolation of `(times, values)` at `t`, holding the end values outside.
pub(crate) fn interpolate(times: &[f64], values: &[f64], t: f64) -> f64 {
    let n = times.len();
    if n == 0 {
        return f64::NAN;
    }
    if n == 1 || t <= times[0] {
        return values[0];
    }
    if t >= times[n - 1] {
        return values[n - 1];
    }
    let k = times.partition_point(|&s| s <= t).clamp(1, n - 1);
    let (t0, t1) = (times[k - 1], times[k]);
    let s = (t - t0) / (t1 - t0);
    values[k - 1] + s * (values[k] - values[k - 1])
}

#[cfg(test)]
mod tests {
    use super::interpolate;

    #[test]
    fn interpolation_is_linear_and_holds_ends() {
        let t = [0.0, 1.0, 3.0];
        let v = [1.0, 3.0, -1.0];
        assert_eq!(interpolate(&t, &v, -1.0), 1.0);
        assert_eq!(interpolate(&t, &v, 0.5), 2.0);
        assert_eq!(interpolate(&t, &v, 1.0), 3.0);
        assert_eq!(interpolate(&t, &v, 2.0), 1.0);
        assert_eq!(interpolate(&t, &v, 5.0), -1.0);
    }
}
