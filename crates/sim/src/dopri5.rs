//! Explicit Runge–Kutta method of Dormand & Prince, order 5 with an embedded order-4 error
//! estimate (Dormand & Prince 1980; Hairer, Nørsett & Wanner, *Solving ODEs I*, Sec. II.4–5):
//! FSAL (the 7th stage is the next step's 1st), PI step-size control, the order-4 continuous
//! extension for dense output, and the automatic initial step of Hairer's DOPRI5.

use crate::common::{Recorder, Segment, Setup, first_nonfinite, h_floor, rms, setup};
use crate::{Dopri5Settings, OdeSystem, Output, RhsError, SimError, Solution, Stats, Status};

// Butcher tableau (Dormand & Prince 1980).
pub(crate) const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
pub(crate) const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Order-5 weights (= last row of A: FSAL).
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) const B: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];
/// b - b̂: difference to the embedded order-4 weights.
pub(crate) const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];
/// Coefficients of the continuous extension (Hairer's CONTD5).
pub(crate) const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// Why a trial step could not be evaluated.
pub(crate) enum EvalFail {
    NonFinite(usize),
    Error(RhsError),
}

impl EvalFail {
    pub fn into_status(self, t: f64) -> Status {
        match self {
            EvalFail::NonFinite(component) => Status::NonFinite { t, component },
            EvalFail::Error(error) => Status::RhsError { t, error },
        }
    }
}

/// Evaluates f and checks the result for NaN/Inf.
pub(crate) fn eval<S: OdeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    f: &mut [f64],
    stats: &mut Stats,
) -> Result<(), EvalFail> {
    stats.rhs_evals += 1;
    sys.rhs(t, y, f).map_err(EvalFail::Error)?;
    match first_nonfinite(f) {
        Some(i) => Err(EvalFail::NonFinite(i)),
        None => Ok(()),
    }
}

/// The Dormand–Prince 5(4) integrator. Cheap per step; use it for non-stiff problems.
#[derive(Debug, Clone, Default)]
pub struct Dopri5 {
    settings: Dopri5Settings,
}

/// Buffers for one call: stages, trial state, error vector, scales, dense-output coefficients.
struct Work {
    k: [Vec<f64>; 7],
    ys: Vec<f64>,
    ynew: Vec<f64>,
    sc: Vec<f64>,
    err: Vec<f64>,
    rcont: [Vec<f64>; 5],
}

impl Work {
    fn new(n: usize) -> Self {
        let v = || vec![0.0; n];
        Self {
            k: [v(), v(), v(), v(), v(), v(), v()],
            ys: v(),
            ynew: v(),
            sc: v(),
            err: v(),
            rcont: [v(), v(), v(), v(), v()],
        }
    }

    /// Stages 2..7 from k1 at (t, y) with step h; leaves the 5th-order result in `ynew` and the
    /// error vector in `err`.
    fn stages<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        seg: &Segment,
        t: f64,
        y: &[f64],
        h: f64,
        stats: &mut Stats,
    ) -> Result<(), EvalFail> {
        for s in 1..7 {
            let (done, rest) = self.k.split_at_mut(s);
            for i in 0..y.len() {
                let mut acc = 0.0;
                for (j, kj) in done.iter().enumerate() {
                    acc += A[s][j] * kj[i];
                }
                self.ys[i] = y[i] + h * acc;
            }
            if s == 6 {
                self.ynew.copy_from_slice(&self.ys);
            }
            eval(sys, seg.time(t + C[s] * h), &self.ys, &mut rest[0], stats)?;
        }
        for i in 0..y.len() {
            let mut acc = 0.0;
            for (e, kj) in E.iter().zip(&self.k) {
                acc += e * kj[i];
            }
            self.err[i] = h * acc;
        }
        Ok(())
    }

    /// Dense-output coefficients of the step (t, y) -> (t + h, ynew) (Hairer's CONTD5).
    fn dense_coefficients(&mut self, y: &[f64], h: f64) {
        let [r1, r2, r3, r4, r5] = &mut self.rcont;
        let k = &self.k;
        for i in 0..y.len() {
            let dy = self.ynew[i] - y[i];
            let bspl = h * k[0][i] - dy;
            r1[i] = y[i];
            r2[i] = dy;
            r3[i] = bspl;
            r4[i] = dy - h * k[6][i] - bspl;
            r5[i] = h
                * (D[0] * k[0][i]
                    + D[2] * k[2][i]
                    + D[3] * k[3][i]
                    + D[4] * k[4][i]
                    + D[5] * k[5][i]
                    + D[6] * k[6][i]);
        }
    }
}

/// Order-4 interpolant at fraction theta of the step, from `dense_coefficients`.
fn dense_eval(rcont: &[Vec<f64>; 5], theta: f64, out: &mut [f64]) {
    let th1 = 1.0 - theta;
    for (i, o) in out.iter_mut().enumerate() {
        *o = rcont[0][i]
            + theta
                * (rcont[1][i] + th1 * (rcont[2][i] + theta * (rcont[3][i] + th1 * rcont[4][i])));
    }
}

impl Dopri5 {
    /// An integrator with validated settings.
    pub fn new(settings: Dopri5Settings) -> Result<Self, SimError> {
        settings.validate()?;
        Ok(Self { settings })
    }

    /// The settings.
    pub fn settings(&self) -> &Dopri5Settings {
        &self.settings
    }

    /// Integrates y' = f(t, y), y(t0) = y0 from t0 to t_end with error control.
    ///
    /// `tstops` are times where f may be discontinuous (entries outside (t0, t_end) are ignored,
    /// order does not matter): steps end exactly on them and restart with a fresh evaluation.
    /// Bad input is an `Err`; numerical trouble is a [`Status`] in the returned solution.
    pub fn solve<S: OdeSystem + ?Sized>(
        &self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        output: Output<'_>,
        tstops: &[f64],
    ) -> Result<Solution, SimError> {
        let s = &self.settings;
        let cfg = setup(s.common(), sys.dim(), t0, y0, t_end, output, tstops)?;
        Ok(self.run(sys, &cfg, t0, y0, output))
    }

    /// Integrates with `n_steps` equal steps and no error control (for convergence studies and
    /// benchmarks); tolerances and step limits are ignored, and no stops are honoured.
    pub fn solve_fixed<S: OdeSystem + ?Sized>(
        &self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        n_steps: usize,
        output: Output<'_>,
    ) -> Result<Solution, SimError> {
        let cfg = setup(
            self.settings.common(),
            sys.dim(),
            t0,
            y0,
            t_end,
            output,
            &[],
        )?;
        if n_steps == 0 {
            return Err(SimError::InvalidInput {
                what: "n_steps",
                reason: "0 (expected at least 1)".into(),
            });
        }
        let n = cfg.n;
        let mut w = Work::new(n);
        let mut stats = Stats::default();
        let mut rec = Recorder::new(output, t0, y0);
        let mut y = y0.to_vec();
        let h = (t_end - t0) / n_steps as f64;
        let seg = Segment::new(&cfg.bounds, 0);
        let mut t = t0;
        if let Err(e) = eval(sys, t, &y, &mut w.k[0], &mut stats) {
            return Ok(rec.finish(e.into_status(t), stats, t, y, h));
        }
        for step in 0..n_steps {
            stats.steps += 1;
            if let Err(e) = w.stages(sys, &seg, t, &y, h, &mut stats) {
                return Ok(rec.finish(e.into_status(t), stats, t, y, h));
            }
            stats.accepted += 1;
            let t_new = if step + 1 == n_steps {
                t_end
            } else {
                t0 + (step + 1) as f64 * h
            };
            if rec.wants(t_new) {
                w.dense_coefficients(&y, h);
            }
            let (t_old, rcont) = (t, &w.rcont);
            rec.step(t_new, &w.ynew, |tt, out| {
                dense_eval(rcont, (tt - t_old) / h, out)
            });
            y.copy_from_slice(&w.ynew);
            w.k.swap(0, 6);
            t = t_new;
        }
        Ok(rec.finish(Status::Success, stats, t, y, h))
    }

    fn run<S: OdeSystem + ?Sized>(
        &self,
        sys: &mut S,
        cfg: &Setup,
        t0: f64,
        y0: &[f64],
        output: Output<'_>,
    ) -> Solution {
        let s = &self.settings;
        let n = cfg.n;
        let mut w = Work::new(n);
        let mut stats = Stats::default();
        let mut rec = Recorder::new(output, t0, y0);
        let mut y = y0.to_vec();
        let mut t = t0;
        let h_max = s.h_max.unwrap_or(f64::INFINITY);
        let expo1 = 0.2 - s.beta * 0.75;
        let mut facold: f64 = 1e-4;
        let mut h = s.h_init.unwrap_or(0.0);
        let mut last_rejected = false;
        let mut retries = 0usize;

        macro_rules! finish {
            ($status:expr) => {
                return rec.finish($status, stats, t, y, h)
            };
        }

        for k in 0..cfg.bounds.len().saturating_sub(1) {
            let seg = Segment::new(&cfg.bounds, k);
            if k > 0 {
                stats.restarts += 1;
            }
            if let Err(e) = eval(sys, seg.time(t), &y, &mut w.k[0], &mut stats) {
                finish!(e.into_status(t));
            }
            if h <= 0.0 {
                h = self.initial_step(sys, cfg, &seg, t, &y, &mut w, &mut stats, h_max);
            }
            while t < seg.hi {
                if stats.steps >= s.max_steps {
                    finish!(Status::MaxSteps {
                        t,
                        max_steps: s.max_steps
                    });
                }
                let remaining = seg.hi - t;
                if remaining <= 10.0 * f64::EPSILON * t.abs().max(seg.hi.abs()) {
                    // A rounding sliver: the state at t is the state at the stop.
                    t = seg.hi;
                    break;
                }
                let h_try = h.min(h_max);
                if h_try < h_floor(s.h_min, t) && h_try < remaining {
                    finish!(Status::StepSizeTooSmall { t, h: h_try });
                }
                let last = t + 1.01 * h_try >= seg.hi;
                let h_step = if last { remaining } else { h_try };
                stats.steps += 1;

                if let Err(e) = w.stages(sys, &seg, t, &y, h_step, &mut stats) {
                    stats.rejected += 1;
                    stats.retries += 1;
                    retries += 1;
                    h = 0.25 * h_step;
                    last_rejected = true;
                    if retries > s.max_retries || h < h_floor(s.h_min, t) {
                        finish!(e.into_status(t));
                    }
                    continue;
                }
                for i in 0..n {
                    w.sc[i] = cfg.atol[i] + cfg.rtol[i] * y[i].abs().max(w.ynew[i].abs());
                }
                let err = rms(&w.err, &w.sc);
                if !err.is_finite() {
                    stats.rejected += 1;
                    stats.retries += 1;
                    retries += 1;
                    h = 0.25 * h_step;
                    last_rejected = true;
                    if retries > s.max_retries || h < h_floor(s.h_min, t) {
                        let component = first_nonfinite(&w.err).unwrap_or(0);
                        finish!(Status::NonFinite { t, component });
                    }
                    continue;
                }
                retries = 0;
                let fac11 = err.powf(expo1);
                if err <= 1.0 {
                    // PI controller (Hairer's DOPRI5, with facold the previous accepted error).
                    let fac = (fac11 / facold.powf(s.beta) / s.safety)
                        .clamp(1.0 / s.fac_max, 1.0 / s.fac_min);
                    let mut h_new = h_step / fac;
                    facold = err.max(1e-4);
                    stats.accepted += 1;
                    let t_new = if last { seg.hi } else { t + h_step };
                    if rec.wants(t_new) {
                        w.dense_coefficients(&y, h_step);
                    }
                    let (t_old, rcont) = (t, &w.rcont);
                    rec.step(t_new, &w.ynew, |tt, out| {
                        dense_eval(rcont, (tt - t_old) / h_step, out)
                    });
                    y.copy_from_slice(&w.ynew);
                    w.k.swap(0, 6);
                    if last_rejected {
                        h_new = h_new.min(h_step);
                    }
                    // A step shortened to land on a stop says little about larger steps.
                    if last && h_step < h_try && h_new >= h_step {
                        h_new = h_new.max(h_try);
                    }
                    last_rejected = false;
                    t = t_new;
                    h = h_new;
                } else {
                    stats.rejected += 1;
                    h = h_step / (1.0 / s.fac_min).min(fac11 / s.safety);
                    last_rejected = true;
                }
            }
        }
        rec.finish(Status::Success, stats, t, y, h)
    }

    /// Hairer's initial step (HNW I, Sec. II.4): h0 from |y0| / |f0|, then one explicit Euler
    /// step to estimate the second derivative, h = (0.01 / max(|f'|, |f|))^(1/5).
    #[allow(clippy::too_many_arguments)]
    fn initial_step<S: OdeSystem + ?Sized>(
        &self,
        sys: &mut S,
        cfg: &Setup,
        seg: &Segment,
        t: f64,
        y: &[f64],
        w: &mut Work,
        stats: &mut Stats,
        h_max: f64,
    ) -> f64 {
        let n = cfg.n;
        for i in 0..n {
            w.sc[i] = cfg.atol[i] + cfg.rtol[i] * y[i].abs();
        }
        let dnf = rms(&w.k[0], &w.sc);
        let dny = rms(y, &w.sc);
        let span = (seg.hi - t).max(f64::MIN_POSITIVE);
        let mut h = if dnf <= 1e-5 || dny <= 1e-5 {
            1e-6
        } else {
            0.01 * dny / dnf
        };
        h = h.min(h_max).min(span);
        for i in 0..n {
            w.ys[i] = y[i] + h * w.k[0][i];
        }
        let (k0, rest) = w.k.split_at_mut(1);
        if eval(sys, seg.time(t + h), &w.ys, &mut rest[0], stats).is_err() {
            return h;
        }
        for i in 0..n {
            w.err[i] = rest[0][i] - k0[0][i];
        }
        let der2 = rms(&w.err, &w.sc) / h;
        let der12 = der2.max(dnf);
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(0.2)
        };
        (100.0 * h).min(h1).min(h_max).min(span)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Σ_i w_i Φ_i for the elementary weights of the rooted trees up to order 5, computed from
    /// the tableau; the order conditions (HNW I, Sec. II.2) say they equal 1/γ(tree).
    fn tree_sums(w: &[f64; 7]) -> Vec<(f64, f64)> {
        let ac = |v: &[f64; 7]| -> [f64; 7] {
            std::array::from_fn(|i| (0..i.min(6)).map(|j| A[i][j] * v[j]).sum())
        };
        let one = [1.0; 7];
        let c = C;
        let c2: [f64; 7] = std::array::from_fn(|i| c[i] * c[i]);
        let c3: [f64; 7] = std::array::from_fn(|i| c2[i] * c[i]);
        let a_c = ac(&c);
        let a_c2 = ac(&c2);
        let a_ac = ac(&a_c);
        let cac: [f64; 7] = std::array::from_fn(|i| c[i] * a_c[i]);
        let dot = |x: &[f64; 7]| (0..7).map(|i| w[i] * x[i]).sum::<f64>();
        let mul = |x: &[f64; 7], y: &[f64; 7]| -> [f64; 7] { std::array::from_fn(|i| x[i] * y[i]) };
        vec![
            (dot(&one), 1.0),
            (dot(&c), 1.0 / 2.0),
            (dot(&c2), 1.0 / 3.0),
            (dot(&a_c), 1.0 / 6.0),
            (dot(&c3), 1.0 / 4.0),
            (dot(&cac), 1.0 / 8.0),
            (dot(&a_c2), 1.0 / 12.0),
            (dot(&a_ac), 1.0 / 24.0),
            // order 5
            (dot(&mul(&c3, &c)), 1.0 / 5.0),
            (dot(&mul(&c2, &a_c)), 1.0 / 10.0),
            (dot(&mul(&c, &a_c2)), 1.0 / 15.0),
            (dot(&mul(&c, &a_ac)), 1.0 / 30.0),
            (dot(&mul(&a_c, &a_c)), 1.0 / 20.0),
            (dot(&ac(&c3)), 1.0 / 20.0),
            (dot(&ac(&cac)), 1.0 / 40.0),
            (dot(&ac(&a_c2)), 1.0 / 60.0),
            (dot(&ac(&a_ac)), 1.0 / 120.0),
        ]
    }

    #[test]
    fn tableau_row_sums_are_nodes() {
        for i in 0..7 {
            let s: f64 = A[i].iter().sum();
            assert!((s - C[i]).abs() < 1e-15, "row {i}");
        }
    }

    /// b satisfies all 17 conditions of order 5; the embedded b̂ = b − e those of order 4 but
    /// not all of order 5 (else the estimate would be useless).
    #[test]
    fn weights_satisfy_order_conditions() {
        for (k, (got, want)) in tree_sums(&B).into_iter().enumerate() {
            assert!((got - want).abs() < 1e-14, "b, tree {k}: {got} vs {want}");
        }
        let bhat: [f64; 7] = std::array::from_fn(|i| B[i] - E[i]);
        let sums = tree_sums(&bhat);
        for (k, (got, want)) in sums[..8].iter().enumerate() {
            assert!((got - want).abs() < 1e-14, "b-hat, tree {k}");
        }
        assert!(sums[8..].iter().any(|(g, w)| (g - w).abs() > 1e-6));
    }

    /// The continuous extension's weights b_i(θ) satisfy the order-4 conditions with θ^q on the
    /// right (Σ b_i(θ) Φ_i = θ^ρ/γ) at several θ; at θ = 1 they are b.
    #[test]
    fn dense_output_weights_satisfy_order_four_conditions() {
        for &theta in &[0.1, 0.37, 0.5, 0.81, 1.0] {
            let bt: [f64; 7] = std::array::from_fn(|i| {
                let d1 = if i == 0 { 1.0 } else { 0.0 };
                let d7 = if i == 6 { 1.0 } else { 0.0 };
                theta
                    * (B[i]
                        + (1.0 - theta)
                            * ((d1 - B[i])
                                + theta * ((2.0 * B[i] - d1 - d7) + (1.0 - theta) * D[i])))
            });
            let orders = [1, 2, 3, 3, 4, 4, 4, 4];
            for (k, (got, want)) in tree_sums(&bt).into_iter().take(8).enumerate() {
                let expect = want * theta.powi(orders[k]);
                assert!(
                    (got - expect).abs() < 1e-13,
                    "theta {theta}, tree {k}: {got} vs {expect}"
                );
            }
            if theta == 1.0 {
                for i in 0..7 {
                    assert!((bt[i] - B[i]).abs() < 1e-15);
                }
            }
        }
    }
}
