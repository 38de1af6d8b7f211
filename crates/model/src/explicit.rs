//! Explicit form `xdot = f(x, u)` for forward simulation (f64), after the chapter's
//! Implementation section (steps 1-8), and its exact Jacobian for stiff integrators.
//!
//! Per right-hand-side evaluation, for every muscle (steps 2-6):
//! 2. activation derivative from Eq. 11 (`a_dot = (e - a)(c_1 e + c_2)`);
//! 3. `L_SEC = L_m(q) - L_CC cos(theta)` from kinematic equilibrium (Eq. 3, pennation by Eq. 5);
//! 4. `F_SEC` from the SEC force-extension curve (Eqs. 6-10);
//! 5. `F_CC = F_SEC / cos(theta) - F_PEC` from kinetic equilibrium (Eq. 4, PEC by Eq. 31);
//! 6. the CC velocity `l_dot` that makes `F_o a FL FV(l_dot)` equal that force, by inverting FV
//!    ([`hilltop_muscle::Muscle::fiber_velocity`]; closed form without SEC damping).
//!
//! then the skeleton accelerations `qdd = M(q)^-1 (tau - b(q, qd))` (composite-rigid-body mass
//! matrix, RNEA bias, Cholesky) with `tau` = passive moments + actuators + `sum r_m F_m`
//! (`F_m` = SEC force plus whole-muscle PEC, Eq. 32) + contact forces. Step 7 (integration) is
//! hilltop-sim's.
//!
//! When no CC velocity balances the tendon (the SEC force exceeds `C_ecc F_o a FL` for the
//! Hatze FV, or the CC produces no force) the evaluation returns an [`RhsError`] naming the
//! muscle and its state, so the integrator retries with a smaller step or stops with a
//! diagnosis.
//!
//! # Jacobian
//! Exact, by forward-mode duals and the implicit-function theorem: with `v0` the f64 CC
//! velocity and `qdd0` the f64 accelerations, the derivatives of `l_dot` are those of
//! `v0 - R(a, l, v0, L_m, L_m') / R_v` (R the contraction residual, `R_v = dR/dl_dot`), and those
//! of `qdd` are `-M^-1` times the derivatives of the residual `RNEA(q, qd, qdd0) - tau`.
//! Coordinate columns take one `Dual64` evaluation each of RNEA, passive moments and the muscles
//! and contacts that depend on the coordinate (actuator controls are constant); activation and
//! fiber columns only touch their muscle (its force acts through the f64 moment arms).

use hilltop_body::Workspace;
use hilltop_muscle::Muscle;
use hilltop_sim::{Interpolated, OdeSystem, RhsError};
use nalgebra::{DMatrix, DVector};
use num_dual::Dual64;

use crate::MusculoskeletalModel;

/// Scratch for [`MusculoskeletalModel::explicit_rhs`] and
/// [`MusculoskeletalModel::explicit_jacobian`], made once with
/// [`MusculoskeletalModel::explicit_scratch`].
#[derive(Clone, Debug)]
pub struct ExplicitScratch {
    ws: Workspace<f64>,
    wsd: Workspace<Dual64>,
    forces: Vec<f64>,
    v0: Vec<f64>,
    lm: Vec<(f64, f64)>,
    tau: Vec<f64>,
    bias: Vec<f64>,
    rhs: DVector<f64>,
    f0: Vec<f64>,
    arms: Vec<f64>,
    muscles_d: Vec<Muscle<Dual64>>,
    qdd_: Vec<Dual64>,
    yd: Vec<Dual64>,
    muscles_of: Vec<Vec<usize>>,
    contacts_of: Vec<Vec<usize>>,
    tau_d: Vec<Dual64>,
    rnea_d: Vec<Dual64>,
    rv: Vec<f64>,
}

fn muscle_error(model: &MusculoskeletalModel, m: usize, what: impl std::fmt::Display) -> RhsError {
    RhsError::new(format!("muscle `{}`: {what}", model.muscle_name(m)))
}

impl MusculoskeletalModel {
    /// Scratch buffers for the explicit form.
    pub fn explicit_scratch(&self) -> ExplicitScratch {
        let (nq, nm) = (self.nq(), self.n_muscles());
        let z = Dual64::from_re(0.0);
        ExplicitScratch {
            ws: self.body().workspace(),
            wsd: self.body().workspace(),
            forces: vec![0.0; nm],
            v0: vec![0.0; nm],
            lm: vec![(0.0, 0.0); nm],
            tau: vec![0.0; nq],
            bias: vec![0.0; nq],
            rhs: DVector::zeros(nq),
            f0: vec![0.0; self.n_states()],
            arms: vec![0.0; nq],
            muscles_d: self.muscles().iter().map(|m| m.cast()).collect(),
            qdd_: vec![z; nq],
            yd: vec![z; self.n_states()],
            muscles_of: (0..nq)
                .map(|k| {
                    (0..nm)
                        .filter(|&m| self.body().muscle_dependencies(m).contains(&k))
                        .collect()
                })
                .collect(),
            contacts_of: (0..nq)
                .map(|k| {
                    (0..self.body().contacts().len())
                        .filter(|&c| self.body().contact_dependencies(c).contains(&k))
                        .collect()
                })
                .collect(),
            tau_d: vec![z; nq],
            rnea_d: vec![z; nq],
            rv: vec![0.0; nm],
        }
    }

    /// `xdot = f(x, u)` (module docs: the chapter's steps 2-6 and forward dynamics). `x` and
    /// `xdot` have the state layout, `u` the control layout. Errors (as [`RhsError`], naming the
    /// muscle) when a fiber velocity does not exist or the mass matrix is not positive definite.
    pub fn explicit_rhs(
        &self,
        x: &[f64],
        u: &[f64],
        xdot: &mut [f64],
        s: &mut ExplicitScratch,
    ) -> Result<(), RhsError> {
        let (nq, nm) = (self.nq(), self.n_muscles());
        let n = self.n_states();
        if x.len() != n || xdot.len() != n || u.len() != self.n_controls() {
            return Err(RhsError::new(format!(
                "explicit_rhs: x, xdot, u have lengths {}, {}, {}; expected {n}, {n}, {}",
                x.len(),
                xdot.len(),
                u.len(),
                self.n_controls()
            )));
        }
        let body = self.body();
        let (q, qd) = (&x[..nq], &x[nq..2 * nq]);
        xdot[..nq].copy_from_slice(qd);
        for (m, muscle) in self.muscles().iter().enumerate() {
            let (ia, il) = (self.activation_index(m), self.fiber_index(m));
            let (a, l, e) = (x[ia], x[il], u[self.excitation_index(m)]);
            // Step 2: activation dynamics (Eq. 11).
            xdot[ia] = muscle.activation_derivative(a, e);
            let (lm, lm_dot) = body.muscle_length_velocity(m, q, qd);
            // Step 3: kinematic equilibrium, L_SEC = L_m - L_CC cos(theta) (Eqs. 3, 5).
            let l_sec = muscle.sec_length(l, lm);
            // Step 4: SEC force-extension (Eqs. 6-9; an Eq. 10 damper depends on the CC
            // velocity and is resolved together with step 6).
            let f_sec = muscle.sec_force(l_sec, 0.0);
            // Step 5: kinetic equilibrium, F_CC = F_SEC / cos(theta) - F_PEC (Eqs. 4, 31).
            let f_cc = f_sec / muscle.cos_pennation(l) - muscle.pec_force_cc(l);
            // Step 6: the CC velocity with F_o a FL FV(l_dot) = F_CC, by inverting FV.
            let v = muscle.fiber_velocity(a, l, lm, lm_dot).map_err(|err| {
                muscle_error(
                    self,
                    m,
                    format_args!(
                        "{err} (a = {a:.6}, l = {l:.6}, L_m = {lm:.6} m, L_SEC = {l_sec:.6} m, \
                         F_SEC = {f_sec:.6} N, F_CC = {f_cc:.6} N, F_o a FL = {:.6} N)",
                        muscle.params.f_max * a * muscle.force_length(a, l)
                    ),
                )
            })?;
            xdot[il] = v;
            s.v0[m] = v;
            s.lm[m] = (lm, lm_dot);
            // Force on the skeleton: SEC plus whole-muscle PEC (Eqs. 2, 32).
            s.forces[m] = muscle.muscle_force(l, v, lm, lm_dot);
        }
        // Skeleton: M qdd = tau - b.
        body.applied_forces(q, qd, &u[nm..], &s.forces, &mut s.tau);
        // Bias b(q, qd) = RNEA(q, qd, 0), with the solve buffer as the zero acceleration.
        s.rhs.fill(0.0);
        body.inverse_dynamics(&mut s.ws, q, qd, s.rhs.as_slice(), &mut s.bias);
        let mass = body.mass_matrix(&mut s.ws, q);
        let chol = mass.cholesky().ok_or_else(|| {
            RhsError::new("mass matrix is not positive definite at this state (massless chain or non-finite q)")
        })?;
        for k in 0..nq {
            s.rhs[k] = s.tau[k] - s.bias[k];
        }
        chol.solve_mut(&mut s.rhs);
        xdot[nq..2 * nq].copy_from_slice(s.rhs.as_slice());
        Ok(())
    }

    /// Exact Jacobian `df/dx` of [`MusculoskeletalModel::explicit_rhs`] at `(x, u)` into the
    /// n x n matrix `jac` (module docs for the method).
    pub fn explicit_jacobian(
        &self,
        x: &[f64],
        u: &[f64],
        jac: &mut DMatrix<f64>,
        s: &mut ExplicitScratch,
    ) -> Result<(), RhsError> {
        let (nq, nm) = (self.nq(), self.n_muscles());
        let n = self.n_states();
        let mut f0 = std::mem::take(&mut s.f0);
        let r = self.explicit_rhs(x, u, &mut f0, s);
        for (qdd, &v) in s.qdd_.iter_mut().zip(&f0[nq..2 * nq]) {
            *qdd = Dual64::from_re(v);
        }
        s.f0 = f0;
        r?;
        if jac.nrows() != n || jac.ncols() != n {
            return Err(RhsError::new(format!("jacobian matrix must be {n} x {n}")));
        }
        jac.fill(0.0);
        let body = self.body();
        let q = &x[..nq];
        let chol = body
            .mass_matrix(&mut s.ws, q)
            .cholesky()
            .ok_or_else(|| RhsError::new("mass matrix is not positive definite at this state"))?;
        let d = |v: f64| Dual64::from_re(v);
        // dR/dl_dot per muscle.
        for m in 0..nm {
            let (a, l) = (x[self.activation_index(m)], x[self.fiber_index(m)]);
            let (lm, lmd) = s.lm[m];
            let r = s.muscles_d[m].contraction_residual(
                d(a),
                d(l),
                d(s.v0[m]).derivative(),
                d(lm),
                d(lmd),
            );
            if !(r.eps != 0.0 && r.eps.is_finite()) {
                return Err(muscle_error(
                    self,
                    m,
                    format_args!(
                        "contraction residual is flat in the fiber velocity (dR/dl_dot = {})",
                        r.eps
                    ),
                ));
            }
            s.rv[m] = r.eps;
        }
        // Columns of q and qd: one dual evaluation each, touching only the muscles and
        // contacts whose dependencies contain the coordinate (and muscles only through qd when
        // their SEC is damped: otherwise neither L_m' nor the force depends on qd).
        for j in 0..2 * nq {
            let (k, is_q) = (j % nq, j < nq);
            for (yd, &v) in s.yd.iter_mut().zip(x) {
                *yd = d(v);
            }
            s.yd[j].eps = 1.0;
            let (qd_, rest) = s.yd.split_at(nq);
            let qdot_ = &rest[..nq];
            body.passive_moments(qd_, qdot_, &mut s.tau_d);
            for k2 in 0..nq {
                s.rhs[k2] = s.tau_d[k2].eps;
            }
            for &m in &s.muscles_of[k] {
                let muscle = &s.muscles_d[m];
                if !is_q && muscle.params.d_sec.re == 0.0 {
                    continue;
                }
                let (a, l) = (s.yd[self.activation_index(m)], s.yd[self.fiber_index(m)]);
                let (lm, lmd) = body.muscle_length_velocity(m, qd_, qdot_);
                let r = muscle.contraction_residual(a, l, d(s.v0[m]), lm, lmd);
                let v = Dual64::new(s.v0[m], -r.eps / s.rv[m]);
                jac[(self.fiber_index(m), j)] = v.eps;
                let f = muscle.muscle_force(l, v, lm, lmd);
                body.muscle_generalized_force(m, qd_, f, &mut s.tau_d);
                for &k2 in body.muscle_dependencies(m) {
                    s.rhs[k2] += s.tau_d[k2].eps;
                }
            }
            for &c in &s.contacts_of[k] {
                body.contact_generalized_force(c, qd_, qdot_, &mut s.tau_d);
                for &k2 in body.contact_dependencies(c) {
                    s.rhs[k2] += s.tau_d[k2].eps;
                }
            }
            body.inverse_dynamics(&mut s.wsd, qd_, qdot_, &s.qdd_, &mut s.rnea_d);
            for k2 in 0..nq {
                s.rhs[k2] -= s.rnea_d[k2].eps;
            }
            chol.solve_mut(&mut s.rhs);
            for k2 in 0..nq {
                jac[(nq + k2, j)] = s.rhs[k2];
            }
            if !is_q {
                jac[(k, j)] = 1.0;
            }
        }
        // Columns of a_m and l_m: only muscle m changes; its force acts through r_m(q).
        for m in 0..nm {
            let (ia, il) = (self.activation_index(m), self.fiber_index(m));
            let (a, l, e) = (x[ia], x[il], u[self.excitation_index(m)]);
            let (lm, lmd) = s.lm[m];
            let muscle = &s.muscles_d[m];
            body.muscle_moment_arms(m, q, &mut s.arms);
            for (col, seed_a) in [(ia, true), (il, false)] {
                let (ad, ld) = if seed_a {
                    (d(a).derivative(), d(l))
                } else {
                    (d(a), d(l).derivative())
                };
                if seed_a {
                    jac[(ia, ia)] = muscle.activation_derivative(ad, d(e)).eps;
                }
                let r = muscle.contraction_residual(ad, ld, d(s.v0[m]), d(lm), d(lmd));
                let v = Dual64::new(s.v0[m], -r.eps / s.rv[m]);
                jac[(il, col)] = v.eps;
                let f = muscle.muscle_force(ld, v, d(lm), d(lmd));
                if f.eps != 0.0 {
                    for k in 0..nq {
                        s.rhs[k] = s.arms[k] * f.eps;
                    }
                    chol.solve_mut(&mut s.rhs);
                    for k in 0..nq {
                        jac[(nq + k, col)] = s.rhs[k];
                    }
                }
            }
        }
        Ok(())
    }
}

/// A model driven by a control signal: the [`OdeSystem`] `xdot = f(x, u(t))` for hilltop-sim,
/// with the exact Jacobian of [`MusculoskeletalModel::explicit_jacobian`].
///
/// The signal has one channel per control (excitations, then actuator controls); `None` holds
/// every control at zero (e.g. a model without muscles and actuators, for which no signal can
/// be made). Pass the signal's [`Interpolated::breakpoints`] as `tstops` so no step straddles
/// a jump or kink.
#[derive(Debug)]
pub struct ForwardSystem<'a> {
    model: &'a MusculoskeletalModel,
    controls: Option<&'a Interpolated>,
    u: Vec<f64>,
    scratch: ExplicitScratch,
}

impl<'a> ForwardSystem<'a> {
    /// The system; errors if the signal's channel count is not `n_controls`.
    pub fn new(
        model: &'a MusculoskeletalModel,
        controls: Option<&'a Interpolated>,
    ) -> Result<Self, crate::SimulationError> {
        if let Some(c) = controls
            && c.channels() != model.n_controls()
        {
            return Err(crate::SimulationError::ControlChannels {
                found: c.channels(),
                expected: model.n_controls(),
            });
        }
        Ok(ForwardSystem {
            model,
            controls,
            u: vec![0.0; model.n_controls()],
            scratch: model.explicit_scratch(),
        })
    }

    /// The model.
    pub fn model(&self) -> &MusculoskeletalModel {
        self.model
    }

    fn controls_at(&mut self, t: f64) -> Result<(), RhsError> {
        match self.controls {
            Some(c) => c
                .eval(t, &mut self.u)
                .map_err(|e| RhsError::new(format!("controls: {e}"))),
            None => Ok(()),
        }
    }
}

impl OdeSystem for ForwardSystem<'_> {
    fn dim(&self) -> usize {
        self.model.n_states()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.controls_at(t)?;
        self.model.explicit_rhs(y, &self.u, dydt, &mut self.scratch)
    }

    fn has_jacobian(&self) -> bool {
        true
    }

    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), RhsError> {
        self.controls_at(t)?;
        self.model
            .explicit_jacobian(y, &self.u, jac, &mut self.scratch)
    }
}
