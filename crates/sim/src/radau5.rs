//! Implicit Runge–Kutta method Radau IIA of order 5 (3 stages), after Hairer & Wanner, *Solving
//! ODEs II*, Sec. IV.8: simplified Newton iterations on the stage increments, decoupled by the
//! eigen-transformation of A⁻¹ into one real and one complex n×n system; the embedded order-3
//! error estimate (Eqs. 8.19–8.20) filtered through (γ/h·I − J)⁻¹; Gustafsson's predictive
//! step-size control; Jacobian and LU reuse; dense output from the collocation polynomial.

use std::sync::OnceLock;

use nalgebra::{Complex, DMatrix, Matrix3, Vector3};

use crate::common::{Recorder, Segment, Setup, h_floor, rms, setup};
use crate::dopri5::{EvalFail, eval};
use crate::linalg::Lu;
use crate::{OdeSystem, Output, Radau5Settings, SimError, Solution, Stats, Status, fd_jacobian};

/// Method constants, derived once from the Butcher matrix.
#[derive(Debug, Clone)]
pub(crate) struct Consts {
    /// Nodes c = ((4 − √6)/10, (4 + √6)/10, 1).
    pub c: [f64; 3],
    /// Radau IIA coefficient matrix.
    #[cfg_attr(not(test), allow(dead_code))]
    pub a: [[f64; 3]; 3],
    /// T with T⁻¹ A⁻¹ T = [[γ, 0, 0], [0, α, −β], [0, β, α]] (real Jordan form).
    pub t: [[f64; 3]; 3],
    /// T⁻¹.
    pub ti: [[f64; 3]; 3],
    /// Real eigenvalue of A⁻¹.
    pub gamma: f64,
    /// Real part of the complex eigenvalue pair of A⁻¹.
    pub alpha: f64,
    /// Entries (2, 3) and (3, 2) of the real Jordan form (λ23 = −λ32).
    pub l23: f64,
    pub l32: f64,
    /// Error-estimate weights (HW II, Eq. 8.20, divided by γ0).
    pub dd: [f64; 3],
}

pub(crate) fn consts() -> &'static Consts {
    static C: OnceLock<Consts> = OnceLock::new();
    C.get_or_init(compute_consts)
}

fn compute_consts() -> Consts {
    let s6 = 6.0_f64.sqrt();
    let c = [(4.0 - s6) / 10.0, (4.0 + s6) / 10.0, 1.0];
    let a = [
        [
            (88.0 - 7.0 * s6) / 360.0,
            (296.0 - 169.0 * s6) / 1800.0,
            (-2.0 + 3.0 * s6) / 225.0,
        ],
        [
            (296.0 + 169.0 * s6) / 1800.0,
            (88.0 + 7.0 * s6) / 360.0,
            (-2.0 - 3.0 * s6) / 225.0,
        ],
        [(16.0 - s6) / 36.0, (16.0 + s6) / 36.0, 1.0 / 9.0],
    ];
    let am = Matrix3::from_fn(|i, j| a[i][j]);
    let ainv = am.try_inverse().expect("Radau IIA matrix is invertible");
    let eig = ainv.complex_eigenvalues();
    let (mut gamma, mut lam) = (0.0, Complex::new(0.0, 0.0));
    for e in eig.iter() {
        if e.im.abs() < 1e-8 {
            gamma = e.re;
        } else if e.im > 0.0 {
            lam = *e;
        }
    }
    // Null vector of a rank-2 3×3 matrix: the largest cross product of two of its rows.
    let null_vector = |m: [[Complex<f64>; 3]; 3]| -> [Complex<f64>; 3] {
        let cross = |u: &[Complex<f64>; 3], v: &[Complex<f64>; 3]| {
            [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ]
        };
        let cands = [
            cross(&m[0], &m[1]),
            cross(&m[0], &m[2]),
            cross(&m[1], &m[2]),
        ];
        let norm = |v: &[Complex<f64>; 3]| v.iter().map(|x| x.norm_sqr()).sum::<f64>();
        let best = cands
            .iter()
            .max_by(|p, q| norm(p).total_cmp(&norm(q)))
            .copied()
            .unwrap_or(cands[0]);
        // Normalize so the largest entry is 1 (fixes the arbitrary complex phase).
        let big = best
            .iter()
            .max_by(|p, q| p.norm().total_cmp(&q.norm()))
            .copied()
            .unwrap_or(Complex::new(1.0, 0.0));
        [best[0] / big, best[1] / big, best[2] / big]
    };
    let shifted = |l: Complex<f64>| {
        let mut m = [[Complex::new(0.0, 0.0); 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = Complex::new(ainv[(i, j)], 0.0)
                    - if i == j { l } else { Complex::new(0.0, 0.0) };
            }
        }
        m
    };
    let v1 = null_vector(shifted(Complex::new(gamma, 0.0)));
    let vc = null_vector(shifted(lam));
    let tm = Matrix3::from_columns(&[
        Vector3::new(v1[0].re, v1[1].re, v1[2].re),
        Vector3::new(vc[0].re, vc[1].re, vc[2].re),
        Vector3::new(vc[0].im, vc[1].im, vc[2].im),
    ]);
    let tim = tm.try_inverse().expect("eigenvector matrix is invertible");
    let lambda = tim * ainv * tm;
    Consts {
        c,
        a,
        t: std::array::from_fn(|i| std::array::from_fn(|j| tm[(i, j)])),
        ti: std::array::from_fn(|i| std::array::from_fn(|j| tim[(i, j)])),
        gamma: lambda[(0, 0)],
        alpha: 0.5 * (lambda[(1, 1)] + lambda[(2, 2)]),
        l23: lambda[(1, 2)],
        l32: lambda[(2, 1)],
        dd: [
            -(13.0 + 7.0 * s6) / 3.0,
            (-13.0 + 7.0 * s6) / 3.0,
            -1.0 / 3.0,
        ],
    }
}

/// The Radau IIA order-5 integrator: L-stable, for stiff problems. Each step costs one real
/// and one complex LU when the step size changes, plus a few rhs evaluations per Newton
/// iteration (three per iteration).
#[derive(Debug, Clone, Default)]
pub struct Radau5 {
    settings: Radau5Settings,
}

/// Buffers for one call.
struct Work {
    n: usize,
    f0: Vec<f64>,
    jac: DMatrix<f64>,
    e1: Lu<f64>,
    e2: Lu<Complex<f64>>,
    z: [Vec<f64>; 3],
    w: [Vec<f64>; 3],
    f: [Vec<f64>; 3],
    ys: Vec<f64>,
    sc: Vec<f64>,
    err: Vec<f64>,
    cbuf: Vec<Complex<f64>>,
    /// Newton-form coefficients of the last accepted step's collocation polynomial.
    cont: [Vec<f64>; 3],
    y_old: Vec<f64>,
    scratch: Vec<f64>,
}

impl Work {
    fn new(n: usize) -> Self {
        let v = || vec![0.0; n];
        Self {
            n,
            f0: v(),
            jac: DMatrix::zeros(n, n),
            e1: Lu::new(n),
            e2: Lu::new(n),
            z: [v(), v(), v()],
            w: [v(), v(), v()],
            f: [v(), v(), v()],
            ys: v(),
            sc: v(),
            err: v(),
            cbuf: vec![Complex::new(0.0, 0.0); n],
            cont: [v(), v(), v()],
            y_old: v(),
            scratch: v(),
        }
    }

    /// Collocation polynomial of the accepted step, in Newton form on the nodes (0, c1, c2, 1):
    /// y(t_old + s h) = y_old + s (a1 + (s − c1)(a2 + (s − c2) a3)).
    fn store_polynomial(&mut self, k: &Consts, y: &[f64]) {
        let (c1, c2) = (k.c[0], k.c[1]);
        for i in 0..self.n {
            let (z1, z2, z3) = (self.z[0][i], self.z[1][i], self.z[2][i]);
            let d01 = z1 / c1;
            let d12 = (z2 - z1) / (c2 - c1);
            let d23 = (z3 - z2) / (1.0 - c2);
            let d012 = (d12 - d01) / c2;
            let d123 = (d23 - d12) / (1.0 - c1);
            self.cont[0][i] = d01;
            self.cont[1][i] = d012;
            self.cont[2][i] = d123 - d012;
        }
        self.y_old.copy_from_slice(y);
    }
}

#[inline]
fn poly(cont: &[Vec<f64>; 3], c: &[f64; 3], i: usize, s: f64) -> f64 {
    s * (cont[0][i] + (s - c[0]) * (cont[1][i] + (s - c[1]) * cont[2][i]))
}

/// Why a step attempt failed before its error test.
enum Failure {
    /// Newton diverged or was too slow: retry with h · factor.
    Newton(f64),
    /// A stage evaluation failed.
    Eval(EvalFail),
}

impl Radau5 {
    /// An integrator with validated settings.
    pub fn new(settings: Radau5Settings) -> Result<Self, SimError> {
        settings.validate()?;
        Ok(Self { settings })
    }

    /// The settings.
    pub fn settings(&self) -> &Radau5Settings {
        &self.settings
    }

    /// Integrates y' = f(t, y), y(t0) = y0 from t0 to t_end with error control.
    ///
    /// Uses the system's Jacobian if it has one ([`OdeSystem::has_jacobian`]; e.g. through
    /// [`crate::AutoDiff`]), forward differences otherwise. `tstops` as in
    /// [`crate::Dopri5::solve`]: steps end exactly on them, and the Jacobian is recomputed after
    /// each. Bad input is an `Err`; numerical trouble is a [`Status`] in the returned solution.
    pub fn solve<S: OdeSystem + ?Sized>(
        &self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        output: Output<'_>,
        tstops: &[f64],
    ) -> Result<Solution, SimError> {
        let mut cfg = setup(
            self.settings.common(),
            sys.dim(),
            t0,
            y0,
            t_end,
            output,
            tstops,
        )?;
        // Hairer's tolerance transformation for the order-3 embedded estimate.
        for (r, a) in cfg.rtol.iter_mut().zip(cfg.atol.iter_mut()) {
            let r_new = 0.1 * r.powf(2.0 / 3.0);
            *a *= r_new / *r;
            *r = r_new;
        }
        Ok(self.run(sys, &cfg, t0, y0, output))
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
        let k = consts();
        let n = cfg.n;
        let nit = s.max_newton_iter;
        let rtol_min = cfg.rtol.iter().copied().fold(f64::INFINITY, f64::min);
        let fnewt = s
            .newton_tol
            .unwrap_or_else(|| (10.0 * f64::EPSILON / rtol_min).max(0.03_f64.min(rtol_min.sqrt())));
        let h_max = s.h_max.unwrap_or(f64::INFINITY);
        let cfac = s.safety * (1 + 2 * nit) as f64;
        let (facr, facl) = (1.0 / s.fac_max, 1.0 / s.fac_min);

        let mut w = Work::new(n);
        let mut stats = Stats::default();
        let mut rec = Recorder::new(output, t0, y0);
        let mut y = y0.to_vec();
        let mut t = t0;
        let mut h = s.h_init.unwrap_or(1e-6);
        let mut h_lu = f64::NAN;
        let mut faccon: f64 = 1.0;
        let (mut hacc, mut erracc) = (0.0, 1.0);
        let mut retries = 0usize;
        let mut singular = 0usize;
        let mut newton_fails = 0usize;
        let mut h_old = 0.0;

        macro_rules! finish {
            ($status:expr) => {
                return rec.finish($status, stats, t, y, h)
            };
        }

        for seg_k in 0..cfg.bounds.len().saturating_sub(1) {
            let seg = Segment::new(&cfg.bounds, seg_k);
            if seg_k > 0 {
                stats.restarts += 1;
            }
            if let Err(e) = eval(sys, seg.time(t), &y, &mut w.f0, &mut stats) {
                finish!(e.into_status(t));
            }
            for i in 0..n {
                w.sc[i] = cfg.atol[i] + cfg.rtol[i] * y[i].abs();
            }
            let mut first = true;
            let mut last_rejected = false;
            let mut need_jac = true;
            let mut jac_current = false;
            let mut has_cont = false;
            h = h.min((seg.hi - t).max(f64::MIN_POSITIVE));

            while t < seg.hi {
                if stats.steps >= s.max_steps {
                    finish!(Status::MaxSteps {
                        t,
                        max_steps: s.max_steps
                    });
                }
                let remaining = seg.hi - t;
                if remaining <= 10.0 * f64::EPSILON * t.abs().max(seg.hi.abs()) {
                    t = seg.hi;
                    break;
                }
                let h_try = h.min(h_max);
                if h_try < h_floor(s.h_min, t) && h_try < remaining {
                    finish!(Status::StepSizeTooSmall { t, h: h_try });
                }
                let last = t + 1.01 * h_try >= seg.hi;
                let h_step = if last { remaining } else { h_try };

                if need_jac {
                    stats.jacobian_evals += 1;
                    let te = seg.time(t);
                    let res = if sys.has_jacobian() {
                        sys.jacobian(te, &y, &mut w.jac)
                    } else {
                        stats.rhs_evals += n;
                        fd_jacobian(sys, te, &y, &w.f0, &mut w.jac, &mut w.ys, &mut w.scratch)
                    };
                    if let Err(error) = res {
                        finish!(Status::RhsError { t, error });
                    }
                    if let Some(idx) = w.jac.iter().position(|v| !v.is_finite()) {
                        finish!(Status::NonFinite {
                            t,
                            component: idx % n
                        });
                    }
                    need_jac = false;
                    jac_current = true;
                    h_lu = f64::NAN;
                }
                if h_step != h_lu {
                    let fac1 = k.gamma / h_step;
                    let shift = Complex::new(k.alpha, k.l32) / h_step;
                    for i in 0..n {
                        for j in 0..n {
                            let jij = w.jac[(i, j)];
                            let d = if i == j { 1.0 } else { 0.0 };
                            w.e1.set(i, j, fac1 * d - jij);
                            w.e2.set(i, j, shift * d - Complex::new(jij, 0.0));
                        }
                    }
                    stats.lu_decompositions += 1;
                    if w.e1.factor().is_err() || w.e2.factor().is_err() {
                        singular += 1;
                        h = 0.5 * h_step;
                        h_lu = f64::NAN;
                        if singular > 5 || h < h_floor(s.h_min, t) {
                            finish!(Status::SingularMatrix { t, h: h_step });
                        }
                        continue;
                    }
                    h_lu = h_step;
                }
                stats.steps += 1;

                // Starting values: the previous collocation polynomial, extrapolated.
                if has_cont {
                    for l in 0..3 {
                        let sl = 1.0 + k.c[l] * h_step / h_old;
                        for i in 0..n {
                            w.z[l][i] = poly(&w.cont, &k.c, i, sl) - poly(&w.cont, &k.c, i, 1.0);
                        }
                    }
                } else {
                    for l in 0..3 {
                        w.z[l].fill(0.0);
                    }
                }
                for i in 0..n {
                    for m in 0..3 {
                        w.w[m][i] = k.ti[m][0] * w.z[0][i]
                            + k.ti[m][1] * w.z[1][i]
                            + k.ti[m][2] * w.z[2][i];
                    }
                }

                // Simplified Newton iteration.
                faccon = faccon.max(f64::EPSILON).powf(0.8);
                let mut theta = s.jacobian_reuse;
                let mut newt = 0usize;
                let mut dynold = 0.0;
                let mut thqold = 0.0;
                let outcome: Result<(), Failure> = loop {
                    if newt >= nit {
                        break Err(Failure::Newton(0.5));
                    }
                    let mut fail = None;
                    for l in 0..3 {
                        for i in 0..n {
                            w.ys[i] = y[i] + w.z[l][i];
                        }
                        if let Err(e) = eval(
                            sys,
                            seg.time(t + k.c[l] * h_step),
                            &w.ys,
                            &mut w.f[l],
                            &mut stats,
                        ) {
                            fail = Some(e);
                            break;
                        }
                    }
                    if let Some(e) = fail {
                        break Err(Failure::Eval(e));
                    }
                    newt += 1;
                    stats.newton_iterations += 1;
                    let (g, hi) = (k.gamma / h_step, 1.0 / h_step);
                    let mut sum = 0.0;
                    for i in 0..n {
                        let (f1, f2, f3) = (w.f[0][i], w.f[1][i], w.f[2][i]);
                        let g1 = k.ti[0][0] * f1 + k.ti[0][1] * f2 + k.ti[0][2] * f3;
                        let g2 = k.ti[1][0] * f1 + k.ti[1][1] * f2 + k.ti[1][2] * f3;
                        let g3 = k.ti[2][0] * f1 + k.ti[2][1] * f2 + k.ti[2][2] * f3;
                        let (w1, w2, w3) = (w.w[0][i], w.w[1][i], w.w[2][i]);
                        w.err[i] = g1 - g * w1;
                        w.cbuf[i] = Complex::new(
                            g2 - hi * (k.alpha * w2 + k.l23 * w3),
                            g3 - hi * (k.l32 * w2 + k.alpha * w3),
                        );
                    }
                    w.e1.solve(&mut w.err);
                    w.e2.solve(&mut w.cbuf);
                    for i in 0..n {
                        let (d1, d2, d3) = (w.err[i], w.cbuf[i].re, w.cbuf[i].im);
                        let sc2 = w.sc[i] * w.sc[i];
                        sum += (d1 * d1 + d2 * d2 + d3 * d3) / sc2;
                    }
                    let dyno = (sum / (3 * n) as f64).sqrt();
                    if !dyno.is_finite() {
                        break Err(Failure::Newton(0.5));
                    }
                    if newt > 1 && newt < nit {
                        let thq = dyno / dynold;
                        theta = if newt == 2 {
                            thq
                        } else {
                            (thq * thqold).sqrt()
                        };
                        thqold = thq;
                        if theta < 0.99 {
                            faccon = theta / (1.0 - theta);
                            let dyth = faccon * dyno * theta.powi((nit - 1 - newt) as i32) / fnewt;
                            if dyth >= 1.0 {
                                let qnewt = dyth.clamp(1e-4, 20.0);
                                break Err(Failure::Newton(
                                    0.8 * qnewt.powf(-1.0 / (4.0 + (nit - 1 - newt) as f64)),
                                ));
                            }
                        } else {
                            break Err(Failure::Newton(0.5));
                        }
                    }
                    dynold = dyno.max(f64::EPSILON);
                    for i in 0..n {
                        w.w[0][i] += w.err[i];
                        w.w[1][i] += w.cbuf[i].re;
                        w.w[2][i] += w.cbuf[i].im;
                        for l in 0..3 {
                            w.z[l][i] = k.t[l][0] * w.w[0][i]
                                + k.t[l][1] * w.w[1][i]
                                + k.t[l][2] * w.w[2][i];
                        }
                    }
                    if faccon * dyno <= fnewt {
                        break Ok(());
                    }
                };

                if let Err(failure) = outcome {
                    stats.rejected += 1;
                    last_rejected = true;
                    let factor = match failure {
                        Failure::Newton(f) => {
                            newton_fails += 1;
                            f
                        }
                        Failure::Eval(e) => {
                            stats.retries += 1;
                            retries += 1;
                            if retries > s.max_retries || 0.25 * h_step < h_floor(s.h_min, t) {
                                finish!(e.into_status(t));
                            }
                            0.25
                        }
                    };
                    h = factor * h_step;
                    if h < h_floor(s.h_min, t) || newton_fails > 50 {
                        finish!(Status::NewtonFailure { t, h: h_step });
                    }
                    if !jac_current {
                        need_jac = true;
                    }
                    continue;
                }
                retries = 0;
                newton_fails = 0;

                // Error estimate (HW II, Eqs. 8.19-8.20): (γ/h I − J)⁻¹ (f0 + Σ dd_l z_l / h).
                let est = |w: &mut Work, f_start: &[f64]| {
                    for i in 0..n {
                        w.err[i] = f_start[i]
                            + (k.dd[0] * w.z[0][i] + k.dd[1] * w.z[1][i] + k.dd[2] * w.z[2][i])
                                / h_step;
                    }
                    w.e1.solve(&mut w.err);
                    rms(&w.err, &w.sc).max(1e-10)
                };
                let f0 = std::mem::take(&mut w.f0);
                let mut err = est(&mut w, &f0);
                w.f0 = f0;
                if err >= 1.0 && (first || last_rejected) {
                    // Improved estimate for stiff components (one more rhs evaluation).
                    for i in 0..n {
                        w.ys[i] = y[i] + w.err[i];
                    }
                    let mut fnew = std::mem::take(&mut w.scratch);
                    if eval(sys, seg.time(t), &w.ys, &mut fnew, &mut stats).is_ok() {
                        err = est(&mut w, &fnew);
                    }
                    w.scratch = fnew;
                }
                if !err.is_finite() {
                    err = 1e10;
                }
                let fac = s.safety.min(cfac / (newt + 2 * nit) as f64);
                let mut quot = (err.powf(0.25) / fac).clamp(facr, facl);
                let mut h_new = h_step / quot;

                if err < 1.0 {
                    stats.accepted += 1;
                    if s.predictive && !first {
                        let facgus = ((hacc / h_step) * (err * err / erracc).powf(0.25) / s.safety)
                            .clamp(facr, facl);
                        quot = quot.max(facgus);
                        h_new = h_step / quot;
                    }
                    hacc = h_step;
                    erracc = err.max(1e-2);
                    first = false;
                    w.store_polynomial(k, &y);
                    h_old = h_step;
                    let t_new = if last { seg.hi } else { t + h_step };
                    for i in 0..n {
                        y[i] += w.z[2][i];
                    }
                    {
                        let (t_old, cont, y_old) = (t, &w.cont, &w.y_old);
                        rec.step(t_new, &y, |tt, out| {
                            let sv = (tt - t_old) / h_step;
                            for (i, o) in out.iter_mut().enumerate() {
                                *o = y_old[i] + poly(cont, &k.c, i, sv);
                            }
                        });
                    }
                    t = t_new;
                    has_cont = true;
                    if t < seg.hi
                        && let Err(e) = eval(sys, t, &y, &mut w.f0, &mut stats)
                    {
                        finish!(e.into_status(t));
                    }
                    for i in 0..n {
                        w.sc[i] = cfg.atol[i] + cfg.rtol[i] * y[i].abs();
                    }
                    h_new = h_new.min(h_max);
                    if last_rejected {
                        h_new = h_new.min(h_step);
                    }
                    if last && h_step < h_try && h_new >= h_step {
                        h_new = h_new.max(h_try);
                    }
                    last_rejected = false;
                    jac_current = false;
                    if theta <= s.jacobian_reuse {
                        let qt = h_new / h_step;
                        if qt >= s.keep_step_low && qt <= s.keep_step_high {
                            h_new = h_step;
                        }
                    } else {
                        need_jac = true;
                    }
                    h = h_new;
                } else {
                    stats.rejected += 1;
                    last_rejected = true;
                    h = if first { 0.1 * h_step } else { h_new };
                    if !jac_current {
                        need_jac = true;
                    }
                }
            }
        }
        rec.finish(Status::Success, stats, t, y, h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Radau IIA satisfies the simplifying conditions C(3): Σ_j a_ij c_j^(q−1) = c_i^q / q, and
    /// its last row equals b (stiff accuracy); b satisfies B(5): Σ b_i c_i^(q−1) = 1/q.
    #[test]
    fn tableau_satisfies_order_conditions() {
        let k = consts();
        for i in 0..3 {
            for q in 1..=3 {
                let lhs: f64 = (0..3).map(|j| k.a[i][j] * k.c[j].powi(q - 1)).sum();
                assert!(
                    (lhs - k.c[i].powi(q) / q as f64).abs() < 1e-15,
                    "C(3) row {i} q {q}"
                );
            }
        }
        for q in 1..=5 {
            let lhs: f64 = (0..3).map(|j| k.a[2][j] * k.c[j].powi(q - 1)).sum();
            assert!((lhs - 1.0 / q as f64).abs() < 1e-15, "B(5) q {q}");
        }
    }

    /// T⁻¹ A⁻¹ T is the real Jordan form and T T⁻¹ = I; the eigenvalues agree with the closed
    /// forms of Hairer & Wanner (γ = 1/u1 with u1 = (6 + 81^(1/3) − 9^(1/3))/30, and
    /// α ± iβ = 1/(α̃ ∓ iβ̃) with α̃ = (12 − 81^(1/3) + 9^(1/3))/60, β̃ = √3 (81^(1/3) + 9^(1/3))/60).
    #[test]
    fn transformation_diagonalizes_inverse_matrix() {
        let k = consts();
        let a = Matrix3::from_fn(|i, j| k.a[i][j]);
        let ainv = a.try_inverse().unwrap();
        let t = Matrix3::from_fn(|i, j| k.t[i][j]);
        let ti = Matrix3::from_fn(|i, j| k.ti[i][j]);
        let l = ti * ainv * t;
        for (i, j) in [(0, 1), (0, 2), (1, 0), (2, 0)] {
            assert!(l[(i, j)].abs() < 1e-12);
        }
        assert!((l[(1, 1)] - l[(2, 2)]).abs() < 1e-12);
        assert!((l[(1, 2)] + l[(2, 1)]).abs() < 1e-12);
        assert!((t * ti - Matrix3::identity()).norm() < 1e-13);
        let (c81, c9) = (81f64.cbrt(), 9f64.cbrt());
        let u1 = (6.0 + c81 - c9) / 30.0;
        let at = (12.0 - c81 + c9) / 60.0;
        let bt = (c81 + c9) * 3f64.sqrt() / 60.0;
        let cno = at * at + bt * bt;
        assert!((k.gamma - 1.0 / u1).abs() < 1e-12);
        assert!((k.alpha - at / cno).abs() < 1e-12);
        assert!((k.l32.abs() - bt / cno).abs() < 1e-12);
    }

    /// The error estimate vanishes on solutions of degree <= 3 (embedded order 3):
    /// 1 + Σ dd_l c_l = 0, Σ dd_l c_l^2 = 0, Σ dd_l c_l^3 = 0.
    #[test]
    fn error_estimate_weights_are_exact_for_cubics() {
        let k = consts();
        let m = |p: i32| -> f64 { (0..3).map(|l| k.dd[l] * k.c[l].powi(p)).sum() };
        assert!((1.0 + m(1)).abs() < 1e-14);
        assert!(m(2).abs() < 1e-14);
        assert!(m(3).abs() < 1e-14);
    }
}
