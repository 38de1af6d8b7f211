//! A problem whose convexified model is flat where it starts.
//!
//! `min sum_i f(x_i)`, `f(x) = -cos(x) + x^4 / 1000`, on `[-1000, 1000]`, started where every
//! `f''(x) = cos(x) + 0.012 x^2 < 0`: the block-clipped Hessian (used far from a solution) has
//! only the eigenvalue floor there, so the QP step runs to the variable bounds and the line
//! search must bring it back; near the answer the exact Hessian takes over. Checked
//! independently: at the answer every `x_i` solves `f'(x) = sin(x) + 0.004 x^3 = 0` with
//! `f''(x) > 0` (a strict local minimizer), and the last steps converge quadratically.

use hilltop_sqp::{CscPattern, EvalError, HessianBlock, Nlp, SqpSettings, SqpSolver, SqpStatus};

struct Cosines {
    n: usize,
}

impl Nlp for Cosines {
    fn num_variables(&self) -> usize {
        self.n
    }
    fn num_constraints(&self) -> usize {
        0
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(-1000.0);
        upper.fill(1000.0);
    }
    fn constraint_bounds(&self, _lower: &mut [f64], _upper: &mut [f64]) {}
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(x.iter().map(|v| -v.cos() + v.powi(4) * 1e-3).sum())
    }
    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        for (g, v) in grad.iter_mut().zip(x) {
            *g = v.sin() + v.powi(3) * 4e-3;
        }
        Ok(())
    }
    fn constraints(&mut self, _x: &[f64], _c: &mut [f64]) -> Result<(), EvalError> {
        Ok(())
    }
    fn jacobian_pattern(&self) -> CscPattern {
        CscPattern::from_entries(0, self.n, &[])
    }
    fn jacobian_values(&mut self, _x: &[f64], _values: &mut [f64]) -> Result<(), EvalError> {
        Ok(())
    }
    fn hessian_pattern(&self) -> CscPattern {
        let d: Vec<(usize, usize)> = (0..self.n).map(|i| (i, i)).collect();
        CscPattern::from_entries(self.n, self.n, &d)
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        _lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        for (h, v) in values.iter_mut().zip(x) {
            *h = sigma * (v.cos() + v * v * 0.012);
        }
        Ok(())
    }
    fn hessian_blocks(&self) -> Option<Vec<HessianBlock>> {
        Some(
            (0..self.n)
                .map(|i| HessianBlock { vars: vec![i] })
                .collect(),
        )
    }
    fn hessian_block_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        self.hessian_values(x, sigma, lambda, values)
    }
}

#[test]
fn reaches_a_strict_minimizer_quadratically() {
    let n = 8;
    let settings = SqpSettings {
        max_iter: 200,
        ..SqpSettings::default()
    };
    let mut solver = SqpSolver::new(Cosines { n }, settings).expect("valid problem");
    let kkt = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let log = kkt.clone();
    solver.set_observer(move |i: &hilltop_sqp::IterationInfo| {
        log.lock().unwrap().push(i.kkt_error);
        std::ops::ControlFlow::Continue(())
    });
    // Starts in [2.2, 3.6], where f'' < 0.
    let x0: Vec<f64> = (0..n).map(|i| 2.2 + 0.2 * i as f64).collect();
    let sol = solver.solve(&x0, None).expect("valid input");
    assert_eq!(
        sol.status,
        SqpStatus::Converged,
        "{}",
        sol.diagnostics.message
    );
    for v in &sol.x {
        let fp = v.sin() + 0.004 * v.powi(3);
        let fpp = v.cos() + 0.012 * v * v;
        assert!(fp.abs() < 1e-6 && fpp > 0.0, "x = {:?}", sol.x);
    }
    // The last KKT errors above 1e-10 fall by far more than a linear factor each iteration.
    let k: Vec<f64> = kkt
        .lock()
        .unwrap()
        .iter()
        .copied()
        .filter(|&e| e > 1e-12)
        .collect();
    let r = k[k.len() - 1] / k[k.len() - 2];
    assert!(r < 0.1, "last KKT ratio {r:.3e} (errors {k:?})");
}
