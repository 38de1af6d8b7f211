//! Test systems shared by the integration tests.
#![allow(dead_code)]

use hilltop_sim::{GenericOdeSystem, OdeSystem, RhsError};
use nalgebra::DMatrix;
use num_dual::DualNum;

/// y' = -lambda y; y = y0 exp(-lambda t).
pub struct Decay {
    pub lambda: f64,
}
impl OdeSystem for Decay {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
        dy[0] = -self.lambda * y[0];
        Ok(())
    }
    fn has_jacobian(&self) -> bool {
        true
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), RhsError> {
        jac[(0, 0)] = -self.lambda;
        Ok(())
    }
}

/// x'' = -omega^2 x as (x, v); x = cos(omega t), v = -omega sin(omega t) from (1, 0).
pub struct Harmonic {
    pub omega: f64,
}
impl OdeSystem for Harmonic {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
        dy[0] = y[1];
        dy[1] = -self.omega * self.omega * y[0];
        Ok(())
    }
}

/// Van der Pol, unscaled: y1' = y2, y2' = mu (1 - y1^2) y2 - y1 (stiff for large mu:
/// eigenvalue ~ -mu (y1^2 - 1) on the slow branches, period ~ (3 - 2 ln 2) mu).
#[derive(Clone, Copy)]
pub struct VanDerPol {
    pub mu: f64,
}
impl GenericOdeSystem for VanDerPol {
    fn dim(&self) -> usize {
        2
    }
    fn rhs<T: DualNum<Primitive = f64> + Copy>(
        &self,
        _t: f64,
        y: &[T],
        dy: &mut [T],
    ) -> Result<(), RhsError> {
        dy[0] = y[1];
        dy[1] = (-(y[0] * y[0]) + 1.0) * y[1] * self.mu - y[0];
        Ok(())
    }
}
impl VanDerPol {
    pub fn jacobian(&self, y: &[f64]) -> [[f64; 2]; 2] {
        [
            [0.0, 1.0],
            [
                -2.0 * self.mu * y[0] * y[1] - 1.0,
                self.mu * (1.0 - y[0] * y[0]),
            ],
        ]
    }
}

/// Robertson's chemical kinetics (Robertson 1966; HW II, Sec. IV.1).
pub struct Robertson;
impl GenericOdeSystem for Robertson {
    fn dim(&self) -> usize {
        3
    }
    fn rhs<T: DualNum<Primitive = f64> + Copy>(
        &self,
        _t: f64,
        y: &[T],
        dy: &mut [T],
    ) -> Result<(), RhsError> {
        let r1 = y[0] * 0.04;
        let r2 = y[1] * y[2] * 1e4;
        let r3 = y[1] * y[1] * 3e7;
        dy[0] = r2 - r1;
        dy[1] = r1 - r2 - r3;
        dy[2] = r3;
        Ok(())
    }
}

/// Simple pendulum theta'' = -(g/L) sin(theta), state (theta, omega).
#[derive(Clone, Copy)]
pub struct Pendulum {
    pub g: f64,
    pub length: f64,
}
impl GenericOdeSystem for Pendulum {
    fn dim(&self) -> usize {
        2
    }
    fn rhs<T: DualNum<Primitive = f64> + Copy>(
        &self,
        _t: f64,
        y: &[T],
        dy: &mut [T],
    ) -> Result<(), RhsError> {
        dy[0] = y[1];
        dy[1] = -y[0].sin() * (self.g / self.length);
        Ok(())
    }
}
impl Pendulum {
    /// Energy per unit mass: L^2 omega^2 / 2 - g L cos(theta).
    pub fn energy(&self, y: &[f64]) -> f64 {
        0.5 * self.length * self.length * y[1] * y[1] - self.g * self.length * y[0].cos()
    }
    /// Exact period from rest at amplitude theta0: T = 4 sqrt(L/g) K(sin(theta0/2)), with the
    /// complete elliptic integral K(k) = pi / (2 AGM(1, sqrt(1 - k^2))).
    pub fn period(&self, theta0: f64) -> f64 {
        let k = (0.5 * theta0).sin();
        let (mut a, mut b) = (1.0_f64, (1.0 - k * k).sqrt());
        for _ in 0..30 {
            let (an, bn) = (0.5 * (a + b), (a * b).sqrt());
            a = an;
            b = bn;
        }
        4.0 * (self.length / self.g).sqrt() * std::f64::consts::PI / (2.0 * a)
    }
}

/// Counts rhs calls and records their times (for checks on where f is evaluated).
pub struct Recording<S> {
    pub inner: S,
    pub times: Vec<f64>,
}
impl<S: OdeSystem> OdeSystem for Recording<S> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
        self.times.push(t);
        self.inner.rhs(t, y, dy)
    }
    fn has_jacobian(&self) -> bool {
        self.inner.has_jacobian()
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), RhsError> {
        self.inner.jacobian(t, y, jac)
    }
}

/// Max over outputs of |y_i(t) - exact_i(t)| / (1 + |exact_i(t)|) (a mixed abs/rel error).
pub fn max_error(t: &[f64], y: &[Vec<f64>], exact: impl Fn(f64) -> Vec<f64>) -> f64 {
    let mut e: f64 = 0.0;
    for (tk, yk) in t.iter().zip(y) {
        let ex = exact(*tk);
        for (a, b) in yk.iter().zip(&ex) {
            e = e.max((a - b).abs() / (1.0 + b.abs()));
        }
    }
    e
}

pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| a + (b - a) * k as f64 / (n - 1) as f64)
        .collect()
}
