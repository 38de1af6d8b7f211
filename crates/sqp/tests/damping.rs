//! Step damping (`SqpSettings::step_damping`) on a problem where the convexified model is flat.
//!
//! `min sum_i f(x_i)`, `f(x) = -cos(x) + x^4 / 1000`, on `[-1000, 1000]`, started where every
//! `f''(x) = cos(x) + 0.012 x^2 < 0`: block convexification clips those 1x1 Hessian blocks to
//! the eigenvalue floor, the undamped QP step runs to the variable bounds, and the line search
//! has to backtrack eight times (alpha = 2^-8, seen with `DAMPING_TRACE=1`). Checked
//! independently: at the answer every `x_i` solves `f'(x) = sin(x) + 0.004 x^3 = 0` with
//! `f''(x) > 0`.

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

fn solve(step_damping: bool) -> (SqpStatus, f64, Vec<f64>, usize) {
    let n = 8;
    let settings = SqpSettings {
        step_damping,
        max_iter: 200,
        ..SqpSettings::default()
    };
    let mut solver = SqpSolver::new(Cosines { n }, settings).expect("valid problem");
    if std::env::var("DAMPING_TRACE").is_ok() {
        solver.set_observer(hilltop_sqp::IterationPrinter::stderr());
    }
    // Starts in [2.2, 3.6], where f'' < 0.
    let x0: Vec<f64> = (0..n).map(|i| 2.2 + 0.2 * i as f64).collect();
    let sol = solver.solve(&x0, None).expect("valid input");
    (
        sol.status,
        sol.objective,
        sol.x.clone(),
        sol.stats.objective_evals,
    )
}

#[test]
fn damping_reaches_a_minimizer_with_fewer_evaluations() {
    let (status, _f, x, evals_damped) = solve(true);
    assert_eq!(status, SqpStatus::Converged);
    for v in &x {
        let fp = v.sin() + 0.004 * v.powi(3);
        let fpp = v.cos() + 0.012 * v * v;
        assert!(fp.abs() < 1e-6 && fpp > 0.0, "x = {x:?}");
    }
    let (_, _, _, evals_plain) = solve(false);
    assert!(
        evals_damped < evals_plain,
        "damped {evals_damped} vs undamped {evals_plain} objective evaluations"
    );
}
