//! The ODE interface: y' = f(t, y), with an optional Jacobian df/dy.
//!
//! Implement [`OdeSystem`] directly (plain `f64`, optionally an analytic Jacobian), or implement
//! [`GenericOdeSystem`] once, generic over the scalar, and wrap it in [`AutoDiff`] to get an exact
//! forward-mode Jacobian from num-dual.

use nalgebra::DMatrix;
use num_dual::{Dual64, DualNum};

use crate::RhsError;

/// A first-order system y' = f(t, y) of fixed dimension.
///
/// Methods take `&mut self` so an implementation can keep scratch buffers (mass matrices, muscle
/// states) and evaluate without allocating.
///
/// **Discontinuities.** Pass the times where f jumps (e.g. the breakpoints of piecewise-constant
/// excitations) as `tstops`. Between consecutive stops `a < b` the solvers evaluate f only at
/// times in `[a⁺, b⁻]`, the nearest floats inside the interval, so f may use either one-sided
/// convention at a stop (`t >= a` or `t > a`) and still see a single smooth branch per segment.
pub trait OdeSystem {
    /// Number of states n.
    fn dim(&self) -> usize;

    /// Writes f(t, y) into `dydt` (both of length n). Non-finite values are allowed and make the
    /// solver retry with a smaller step; an `Err` says f is undefined at this state.
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError>;

    /// Whether [`OdeSystem::jacobian`] is implemented. If false, implicit solvers use forward
    /// finite differences ([`fd_jacobian`]).
    fn has_jacobian(&self) -> bool {
        false
    }

    /// Writes J = df/dy at (t, y) into the n×n matrix `jac` (`jac[(i, j)] = df_i/dy_j`).
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), RhsError> {
        let _ = (t, y, jac);
        Err(RhsError::new("this system provides no analytic Jacobian"))
    }
}

impl<S: OdeSystem + ?Sized> OdeSystem for &mut S {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        (**self).rhs(t, y, dydt)
    }
    fn has_jacobian(&self) -> bool {
        (**self).has_jacobian()
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), RhsError> {
        (**self).jacobian(t, y, jac)
    }
}

/// A system whose right-hand side is generic over the scalar, so it can be differentiated with
/// dual numbers. Wrap it in [`AutoDiff`] to use it with the solvers.
pub trait GenericOdeSystem {
    /// Number of states n.
    fn dim(&self) -> usize;

    /// Writes f(t, y) into `dydt`; must be the same function for every scalar type `T`.
    fn rhs<T: DualNum<Primitive = f64> + Copy>(
        &self,
        t: f64,
        y: &[T],
        dydt: &mut [T],
    ) -> Result<(), RhsError>;
}

/// Adapter from a [`GenericOdeSystem`] to an [`OdeSystem`] whose Jacobian is computed exactly by
/// forward-mode AD: one `Dual64` evaluation per column (n evaluations of f for n states, each a
/// few times the cost of an `f64` one). Buffers are allocated once, in [`AutoDiff::new`].
#[derive(Debug, Clone)]
pub struct AutoDiff<S> {
    system: S,
    y_dual: Vec<Dual64>,
    f_dual: Vec<Dual64>,
}

impl<S: GenericOdeSystem> AutoDiff<S> {
    /// Wraps `system`.
    pub fn new(system: S) -> Self {
        let n = system.dim();
        Self {
            system,
            y_dual: vec![Dual64::from_re(0.0); n],
            f_dual: vec![Dual64::from_re(0.0); n],
        }
    }

    /// The wrapped system.
    pub fn inner(&self) -> &S {
        &self.system
    }

    /// Mutable access to the wrapped system (e.g. to change its inputs between runs).
    pub fn inner_mut(&mut self) -> &mut S {
        &mut self.system
    }

    /// Unwraps the system.
    pub fn into_inner(self) -> S {
        self.system
    }
}

impl<S: GenericOdeSystem> OdeSystem for AutoDiff<S> {
    fn dim(&self) -> usize {
        self.system.dim()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), RhsError> {
        self.system.rhs::<f64>(t, y, dydt)
    }

    fn has_jacobian(&self) -> bool {
        true
    }

    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), RhsError> {
        let n = y.len();
        // The dimension can only change if the wrapped system was mutated through inner_mut.
        self.y_dual.resize(n, Dual64::from_re(0.0));
        self.f_dual.resize(n, Dual64::from_re(0.0));
        for (yd, &yi) in self.y_dual.iter_mut().zip(y) {
            *yd = Dual64::from_re(yi);
        }
        for j in 0..n {
            self.y_dual[j].eps = 1.0;
            self.system.rhs(t, &self.y_dual, &mut self.f_dual)?;
            self.y_dual[j].eps = 0.0;
            for (i, fd) in self.f_dual.iter().enumerate() {
                jac[(i, j)] = fd.eps;
            }
        }
        Ok(())
    }
}

/// Forward-difference Jacobian of `system` at (t, y), given `f0 = f(t, y)`.
///
/// Column j uses the increment `sqrt(eps · max(1e-5, |y_j|))` (Hairer & Wanner's choice in
/// RADAU5). `scratch_y` and `scratch_f` must have length n; they are overwritten. Costs n
/// evaluations of f.
pub fn fd_jacobian<S: OdeSystem + ?Sized>(
    system: &mut S,
    t: f64,
    y: &[f64],
    f0: &[f64],
    jac: &mut DMatrix<f64>,
    scratch_y: &mut [f64],
    scratch_f: &mut [f64],
) -> Result<(), RhsError> {
    scratch_y.copy_from_slice(y);
    for j in 0..y.len() {
        let delta = (f64::EPSILON * y[j].abs().max(1e-5)).sqrt();
        scratch_y[j] = y[j] + delta;
        // The actual increment after rounding, for an exact quotient.
        let delta = scratch_y[j] - y[j];
        system.rhs(t, scratch_y, scratch_f)?;
        scratch_y[j] = y[j];
        for i in 0..y.len() {
            jac[(i, j)] = (scratch_f[i] - f0[i]) / delta;
        }
    }
    Ok(())
}
