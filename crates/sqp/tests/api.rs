//! API behaviour: settings, errors, observers, statuses, Hessian strategies, diagnostics.
#![allow(clippy::needless_range_loop)]

mod common;

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use common::scalable::ChainedRosenbrock;
use common::{DenseNlp, INF, kkt_check};
use hilltop_sqp::{
    CscPattern, EvalError, HessianStrategy, IterationInfo, IterationPrinter, Multipliers, Nlp,
    QpLinearSolver, SqpError, SqpSettings, SqpSolution, SqpSolver, SqpStatus,
};
use num_dual::DualNum;

/// HS71 (Hock & Schittkowski 1981), f* = 17.0140173.
fn hs071() -> DenseNlp {
    let funcs = funcs!(
        f: |x| x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2],
        c: |x, c| {
            c[0] = x[0] * x[1] * x[2] * x[3];
            c[1] = x[0].powi(2) + x[1].powi(2) + x[2].powi(2) + x[3].powi(2);
        }
    );
    DenseNlp::new(
        "hs071",
        4,
        2,
        vec![1.0; 4],
        vec![5.0; 4],
        vec![25.0, 40.0],
        vec![INF, 40.0],
        funcs,
    )
}
const HS071_X0: [f64; 4] = [1.0, 5.0, 5.0, 1.0];

#[test]
fn settings_default_serde_and_validate() {
    let s = SqpSettings::default();
    assert!(s.validate().is_ok());
    // serde(default): a partial document fills the rest from Default.
    let t: SqpSettings = toml::from_str("tol = 1e-8\nhessian = \"damped_bfgs\"").unwrap();
    assert_eq!(t.tol, 1e-8);
    assert_eq!(t.hessian, HessianStrategy::DampedBfgs);
    assert_eq!(t.max_iter, s.max_iter);
    let t: SqpSettings = toml::from_str("qp_linear_solver = \"qdldl\"").unwrap();
    assert_eq!(t.qp_linear_solver, QpLinearSolver::Qdldl);
    assert!(toml::from_str::<SqpSettings>("qp_linear_solver = \"mumps\"").is_err());
    let js = serde_json::to_string(&s).unwrap();
    assert_eq!(serde_json::from_str::<SqpSettings>(&js).unwrap(), s);
    assert!(
        toml::from_str::<SqpSettings>("tolerance = 1").is_err(),
        "unknown fields are rejected"
    );
    let bad = SqpSettings {
        tol: -1.0,
        ..SqpSettings::default()
    };
    match bad.validate() {
        Err(SqpError::InvalidSettings { field, .. }) => assert_eq!(field, "tol"),
        other => panic!("{other:?}"),
    }
    let bad = SqpSettings {
        armijo: 0.7,
        ..SqpSettings::default()
    };
    assert!(SqpSolver::new(hs071(), bad).is_err());
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let mut s = SqpSolver::new(hs071(), SqpSettings::default()).unwrap();
    assert!(matches!(
        s.solve(&[1.0, 2.0], None),
        Err(SqpError::InvalidInput { what: "x0", .. })
    ));
    assert!(matches!(
        s.solve(&[1.0, f64::NAN, 1.0, 1.0], None),
        Err(SqpError::InvalidInput { .. })
    ));
    let m = Multipliers {
        lambda: vec![0.0; 3],
        bound_multipliers: vec![],
    };
    assert!(s.solve(&HS071_X0, Some(&m)).is_err());
    // Inconsistent bounds.
    let mut nlp = hs071();
    nlp.xl[0] = 6.0;
    let e = SqpSolver::new(nlp, SqpSettings::default()).err().unwrap();
    assert!(e.to_string().contains("lower <= upper"), "{e}");
    // Strategy needs something the NLP does not have.
    let gn = SqpSettings {
        hessian: HessianStrategy::GaussNewton,
        ..SqpSettings::default()
    };
    assert!(matches!(
        SqpSolver::new(hs071(), gn),
        Err(SqpError::StrategyUnavailable { .. })
    ));
    let bl = SqpSettings {
        hessian: HessianStrategy::BlockConvexified,
        ..SqpSettings::default()
    };
    assert!(matches!(
        SqpSolver::new(hs071(), bl),
        Err(SqpError::StrategyUnavailable { .. })
    ));
}

#[test]
fn warm_start_with_multipliers_and_nlp_access() {
    let mut s = SqpSolver::new(hs071(), SqpSettings::default()).unwrap();
    let cold = s.solve(&HS071_X0, None).unwrap();
    assert_eq!(cold.status, SqpStatus::Converged);
    // Restart at the solution with its multipliers: converged at once.
    let m = Multipliers {
        lambda: cold.lambda.clone(),
        bound_multipliers: cold.bound_multipliers.clone(),
    };
    let warm = s.solve(&cold.x, Some(&m)).unwrap();
    assert_eq!(warm.status, SqpStatus::Converged);
    assert!(warm.stats.iterations <= 1, "{}", warm.stats.iterations);
    assert!((warm.objective - 17.014_017_3).abs() < 1e-6);
    assert_eq!(s.nlp().name, "hs071");
    let nlp = s.into_nlp();
    assert_eq!(nlp.n, 4);
}

/// A solution given back as the start without multipliers is certified at iteration 0: the
/// equality multiplier by least squares over the free variable, the active bound's multiplier
/// from the residual. min (x0 - 2)^2 + (x1 - 2)^2 s.t. x0 + x1 = 1, x0 <= 0.2: x* = (0.2, 0.8),
/// f* = 4.68, lambda = 2.4, bound multiplier 1.2 (x0 at its upper bound). A feasible start that
/// is not optimal keeps the old start (iterations as from zero multipliers).
#[test]
fn a_solution_as_start_is_certified_at_iteration_0() {
    // min (x0 - 2)^2 + (x1 - 2)^2 with the row c = x0 + x1 in [cl, 1] and bounds (xl, xu).
    let nlp = |name, xl: f64, xu: Vec<f64>, cl: f64| {
        let funcs = funcs!(
            f: |x| (x[0] - 2.0).powi(2) + (x[1] - 2.0).powi(2),
            c: |x, c| {
                c[0] = x[0] + x[1];
            }
        );
        DenseNlp::new(name, 2, 1, vec![xl, xl], xu, vec![cl], vec![1.0], funcs)
    };
    let mut s = SqpSolver::new(
        nlp("bound_active", -10.0, vec![0.2, 10.0], 1.0),
        SqpSettings::default(),
    )
    .unwrap();
    let cold = s.solve(&[0.0, 0.0], None).unwrap();
    assert_eq!(cold.status, SqpStatus::Converged);
    assert!((cold.objective - 4.68).abs() < 1e-5, "{}", cold.objective);
    let again = s.solve(&cold.x, None).unwrap();
    assert_eq!(again.status, SqpStatus::Converged);
    assert_eq!(again.stats.iterations, 0);
    assert!((again.lambda[0] - 2.4).abs() < 1e-4, "{:?}", again.lambda);
    assert!(
        (again.bound_multipliers[0] - 1.2).abs() < 1e-4,
        "{:?}",
        again.bound_multipliers
    );
    // an active inequality row instead of the equality: x0 + x1 <= 1, no bounds; x* = (0.5,
    // 0.5), lambda = 3 (> 0 at the upper bound of the row)
    let mut t = SqpSolver::new(
        nlp("row_active", -INF, vec![INF, INF], -INF),
        SqpSettings::default(),
    )
    .unwrap();
    let cold_t = t.solve(&[0.0, 0.0], None).unwrap();
    assert_eq!(cold_t.status, SqpStatus::Converged);
    let again_t = t.solve(&cold_t.x, None).unwrap();
    assert_eq!(again_t.status, SqpStatus::Converged);
    assert_eq!(again_t.stats.iterations, 0);
    assert!(
        (again_t.lambda[0] - 3.0).abs() < 1e-4,
        "{:?}",
        again_t.lambda
    );
    // feasible, not optimal: solved as before
    let other = s.solve(&[-0.5, 1.5], None).unwrap();
    assert_eq!(other.status, SqpStatus::Converged);
    assert!(other.stats.iterations >= 1);
    assert!((other.objective - 4.68).abs() < 1e-5);
}

#[test]
fn observer_sees_iterations_and_can_stop() {
    let mut s = SqpSolver::new(hs071(), SqpSettings::default()).unwrap();
    let seen = Arc::new(std::sync::Mutex::new(Vec::<IterationInfo>::new()));
    let log = seen.clone();
    s.set_observer(move |i: &IterationInfo| {
        log.lock().unwrap().push(*i);
        if i.iteration == 2 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    let sol = s.solve(&HS071_X0, None).unwrap();
    assert_eq!(sol.status, SqpStatus::UserStop);
    let seen = seen.lock().unwrap();
    assert_eq!(
        seen.iter().map(|i| i.iteration).collect::<Vec<_>>(),
        vec![0, 1, 2]
    );
    assert!(seen[1].qp_iterations > 0 && seen[1].step_length > 0.0);

    // The printer writes a header and one line per iteration.
    let mut s = SqpSolver::new(hs071(), SqpSettings::default()).unwrap();
    let buf = Arc::new(std::sync::Mutex::new(Vec::<u8>::new()));
    struct Shared(Arc<std::sync::Mutex<Vec<u8>>>);
    impl std::io::Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    s.set_observer(IterationPrinter::new(Shared(buf.clone())));
    let sol = s.solve(&HS071_X0, None).unwrap();
    let text = String::from_utf8(buf.lock().unwrap().clone()).unwrap();
    assert!(text.starts_with(" iter"), "{text}");
    assert_eq!(text.lines().count(), sol.stats.iterations + 2, "{text}");
}

#[test]
fn cancel_flag_stops() {
    let mut s = SqpSolver::new(hs071(), SqpSettings::default()).unwrap();
    let flag = Arc::new(AtomicBool::new(true));
    s.set_cancel_flag(flag.clone());
    let sol = s.solve(&HS071_X0, None).unwrap();
    assert_eq!(sol.status, SqpStatus::UserStop);
    flag.store(false, Ordering::Relaxed);
    assert_eq!(
        s.solve(&HS071_X0, None).unwrap().status,
        SqpStatus::Converged
    );
}

#[test]
fn iteration_limit_with_diagnostics() {
    let settings = SqpSettings {
        max_iter: 1,
        ..SqpSettings::default()
    };
    let mut s = SqpSolver::new(hs071(), settings).unwrap();
    let sol = s.solve(&HS071_X0, None).unwrap();
    assert_eq!(sol.status, SqpStatus::IterationLimit);
    assert!(sol.diagnostics.message.contains("iteration limit"));
    assert!(sol.diagnostics.last_qp_status.is_some());
    for v in &sol.diagnostics.most_violated {
        assert!(v.name.starts_with("hs071 c"), "{}", v.name);
        assert!(v.violation > 0.0);
    }
}

#[test]
fn damped_bfgs_solves_hs071() {
    let settings = SqpSettings {
        hessian: HessianStrategy::DampedBfgs,
        ..SqpSettings::default()
    };
    let mut s = SqpSolver::new(hs071(), settings).unwrap();
    assert_eq!(s.hessian_strategy(), "damped_bfgs");
    let sol = s.solve(&HS071_X0, None).unwrap();
    assert_eq!(
        sol.status,
        SqpStatus::Converged,
        "{}",
        sol.diagnostics.message
    );
    assert!((sol.objective - 17.014_017_3).abs() < 1e-6);
    let mut nlp = s.into_nlp();
    let (pr, du, co, _) = kkt_check(&mut nlp, &sol);
    assert!(pr < 1e-6 && du < 1e-6 && co < 1e-6);
}

/// Exponential fit y_k = a exp(b t_k) to data generated with a = 2, b = -0.5 (zero residual, so
/// the least-squares minimum is exactly (2, -0.5)), with a bound b <= 0.
fn fit() -> DenseNlp {
    fn res<T: DualNum<Primitive = f64> + Copy>(x: &[T], r: &mut [T]) {
        for (k, rk) in r.iter_mut().enumerate() {
            let t = 0.25 * k as f64;
            *rk = (x[1] * t).exp() * x[0] - 2.0 * (-0.5 * t).exp();
        }
    }
    let funcs = funcs!(
        f: |x| {
            let mut r = vec![x[0] * 0.0; 12];
            res(x, &mut r);
            r.iter().map(|v| v.powi(2)).sum()
        },
        c: |x, c| {}
    );
    let mut nlp = DenseNlp::new(
        "fit",
        2,
        0,
        vec![-INF, -INF],
        vec![INF, 0.0],
        vec![],
        vec![],
        funcs,
    );
    nlp.least_squares = Some(res::<num_dual::Dual64>);
    nlp.n_residuals = 12;
    nlp
}

#[test]
fn gauss_newton_fits_exactly() {
    let settings = SqpSettings {
        hessian: HessianStrategy::GaussNewton,
        ..SqpSettings::default()
    };
    let mut s = SqpSolver::new(fit(), settings).unwrap();
    let sol = s.solve(&[1.0, -0.1], None).unwrap();
    assert_eq!(
        sol.status,
        SqpStatus::Converged,
        "{}",
        sol.diagnostics.message
    );
    assert!(
        (sol.x[0] - 2.0).abs() < 1e-6 && (sol.x[1] + 0.5).abs() < 1e-6,
        "{:?}",
        sol.x
    );
}

#[test]
fn block_and_exact_strategies_agree_on_rosenbrock() {
    for h in [
        HessianStrategy::Auto,
        HessianStrategy::BlockConvexified,
        HessianStrategy::ExactRegularized,
    ] {
        let nlp = ChainedRosenbrock { n: 200 };
        let x0 = nlp.start();
        let mut s = SqpSolver::new(
            nlp,
            SqpSettings {
                hessian: h,
                ..SqpSettings::default()
            },
        )
        .unwrap();
        let expect = match h {
            HessianStrategy::ExactRegularized => "exact_regularized",
            HessianStrategy::BlockConvexified => "block_convexified",
            _ => "exact_augmented",
        };
        assert_eq!(s.hessian_strategy(), expect);
        let sol = s.solve(&x0, None).unwrap();
        assert_eq!(sol.status, SqpStatus::Converged, "{h:?}");
        assert!(sol.x.iter().all(|v| (v - 1.0).abs() < 1e-6), "{h:?}");
    }
}

/// Both KKT factorizations reach the known minimizers (HS71: Hock & Schittkowski 1981,
/// x* = (1, 4.74299963, 3.82114998, 1.37940829); chained Rosenbrock: x* = 1) and agree closely.
#[test]
fn qp_linear_solvers_agree() {
    let run = |ls: QpLinearSolver, chained: bool| {
        let settings = SqpSettings {
            qp_linear_solver: ls,
            ..SqpSettings::default()
        };
        let sol = if chained {
            let nlp = ChainedRosenbrock { n: 200 };
            let x0 = nlp.start();
            SqpSolver::new(nlp, settings).unwrap().solve(&x0, None)
        } else {
            SqpSolver::new(hs071(), settings)
                .unwrap()
                .solve(&HS071_X0, None)
        };
        let sol = sol.unwrap();
        assert_eq!(sol.status, SqpStatus::Converged, "{ls:?}");
        sol.x
    };
    for chained in [false, true] {
        let q = run(QpLinearSolver::Qdldl, chained);
        let f = run(QpLinearSolver::Faer, chained);
        let expect: Vec<f64> = if chained {
            vec![1.0; q.len()]
        } else {
            vec![1.0, 4.74299963, 3.82114998, 1.37940829]
        };
        for (i, e) in expect.iter().enumerate() {
            assert!((q[i] - e).abs() < 1e-6, "qdldl x[{i}] = {}", q[i]);
            assert!((f[i] - e).abs() < 1e-6, "faer x[{i}] = {}", f[i]);
            assert!((q[i] - f[i]).abs() < 1e-8, "x[{i}]: {} vs {}", q[i], f[i]);
        }
    }
}

/// An inconsistent first QP is answered by the interior step: min (x - 1)^2 s.t. x^2 = 1/4,
/// 0 <= x <= 1, from x0 = 0.05 (the linearization asks for x = 0.05 + 2.475 > 1). The barrier
/// Newton step stops short of the bound (fraction to the boundary), the next QP is consistent,
/// and the solver converges to the closed-form solution x = 1/2 (lambda = -(x - 1)/x = 1 with
/// grad f + lambda grad c = 0: -1 + 1 * 1 = 0).
#[test]
fn inconsistent_first_qp_takes_an_interior_step() {
    let funcs = funcs!(f: |x| (x[0] - 1.0).powi(2), c: |x, c| { c[0] = x[0].powi(2); });
    let nlp = DenseNlp::new(
        "interior",
        1,
        1,
        vec![0.0],
        vec![1.0],
        vec![0.25],
        vec![0.25],
        funcs,
    );
    let mut s = SqpSolver::new(nlp, SqpSettings::default()).unwrap();
    let sol = s.solve(&[0.05], None).unwrap();
    assert_eq!(
        sol.status,
        SqpStatus::Converged,
        "{}",
        sol.diagnostics.message
    );
    assert!(sol.stats.infeasible_qps >= 1, "{:?}", sol.stats);
    assert!(sol.stats.interior_steps >= 1, "{:?}", sol.stats);
    assert_eq!(sol.stats.restorations, 0);
    // tol 1e-6 on the violation x^2 - 1/4 = (x - 1/2)(x + 1/2): |x - 1/2| <= 1e-6.
    assert!((sol.x[0] - 0.5).abs() < 1e-6, "x = {}", sol.x[0]);
    assert!(
        (sol.lambda[0] - 1.0).abs() < 1e-6,
        "lambda = {}",
        sol.lambda[0]
    );
}

#[test]
fn infeasible_problem_is_locally_infeasible() {
    // x0 + x1 >= 2 and x0^2 + x1 <= 1 with x0 in [0, 1]: incompatible (x0 + x1 >= 2 forces
    // x1 >= 1, then x0^2 + x1 <= 1 forces x0 = 0, x1 <= 1, so x0 + x1 <= 1). The elastic QP
    // is used and the least violation is reached.
    let funcs =
        funcs!(f: |x| x[0] * x[1], c: |x, c| { c[0] = x[0] + x[1]; c[1] = x[0].powi(2) + x[1]; });
    let nlp = DenseNlp::new(
        "infeasible",
        2,
        2,
        vec![0.0, -INF],
        vec![1.0, INF],
        vec![2.0, -INF],
        vec![INF, 1.0],
        funcs,
    );
    let mut s = SqpSolver::new(nlp, SqpSettings::default()).unwrap();
    let sol = s.solve(&[0.5, 0.5], None).unwrap();
    assert_eq!(
        sol.status,
        SqpStatus::LocallyInfeasible,
        "{}",
        sol.diagnostics.message
    );
    assert!(sol.stats.restorations > 0);
    assert!(!sol.diagnostics.most_violated.is_empty());
    assert!(
        sol.diagnostics.most_violated[0]
            .name
            .starts_with("infeasible c")
    );
    // Least l1 violation: min (2 - x0 - x1)_+ + (x0^2 + x1 - 1)_+ = 1 - x0 + x0^2 >= 3/4 at x0 = 1/2.
    let v: f64 = sol
        .diagnostics
        .most_violated
        .iter()
        .map(|v| v.violation)
        .sum();
    assert!((v - 0.75).abs() < 1e-4, "total violation {v}");
}

/// An objective that fails (EvalError) for x0 > 0.86: min (x0 - 3)^2 s.t. x0 + x0^3/4 <= 1 has
/// its solution at x0 ~ 0.835; the convex constraint's linearization overshoots it, so a trial
/// point lands in the failing region and must be backtracked.
struct Fragile;
impl hilltop_sqp::Nlp for Fragile {
    fn num_variables(&self) -> usize {
        1
    }
    fn num_constraints(&self) -> usize {
        1
    }
    fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l[0] = -10.0;
        u[0] = 10.0;
    }
    fn constraint_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l[0] = -INF;
        u[0] = 1.0;
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, hilltop_sqp::EvalError> {
        if x[0] > 0.86 {
            return Err(hilltop_sqp::EvalError("outside the model's domain".into()));
        }
        Ok((x[0] - 3.0).powi(2))
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), hilltop_sqp::EvalError> {
        g[0] = 2.0 * (x[0] - 3.0);
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> Result<(), hilltop_sqp::EvalError> {
        // Nonlinear in x so that the linearization overshoots: c = x + x^3/4 (c <= 1 at x ~ 0.835).
        c[0] = x[0] + 0.25 * x[0].powi(3);
        Ok(())
    }
    fn jacobian_pattern(&self) -> hilltop_sqp::CscPattern {
        hilltop_sqp::CscPattern::from_entries(1, 1, &[(0, 0)])
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), hilltop_sqp::EvalError> {
        v[0] = 1.0 + 0.75 * x[0].powi(2);
        Ok(())
    }
    fn hessian_pattern(&self) -> hilltop_sqp::CscPattern {
        hilltop_sqp::CscPattern::from_entries(1, 1, &[(0, 0)])
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        s: f64,
        l: &[f64],
        v: &mut [f64],
    ) -> Result<(), hilltop_sqp::EvalError> {
        v[0] = 2.0 * s + l[0] * 1.5 * x[0];
        Ok(())
    }
}

#[test]
fn eval_error_at_trial_point_backtracks() {
    let mut s = SqpSolver::new(Fragile, SqpSettings::default()).unwrap();
    // From x = 0.5 the first linearization allows a step to x ~ 0.896 > 0.86: EvalError.
    let sol = s.solve(&[0.5], None).unwrap();
    assert_eq!(
        sol.status,
        SqpStatus::Converged,
        "{}",
        sol.diagnostics.message
    );
    // Solution of x + x^3/4 = 1 (bisection here, independent of the solver).
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if mid + 0.25 * mid.powi(3) > 1.0 {
            hi = mid
        } else {
            lo = mid
        }
    }
    assert!((sol.x[0] - lo).abs() < 1e-7, "{} vs {lo}", sol.x[0]);
    assert!(
        sol.stats.objective_evals > sol.stats.gradient_evals,
        "some trial points failed"
    );
    // Starting inside the failing region is a NumericalError with a message.
    let sol = s.solve(&[2.0], None).unwrap();
    assert_eq!(sol.status, SqpStatus::NumericalError);
    assert!(
        sol.diagnostics.message.contains("starting point"),
        "{}",
        sol.diagnostics.message
    );
}

#[test]
fn unconstrained_without_bounds() {
    // Rosenbrock from (-1.2, 1): no QP rows at all (Clarabel gets an empty A); x* = (1, 1).
    let funcs =
        funcs!(f: |x| (x[1] - x[0].powi(2)).powi(2) * 100.0 + (-x[0] + 1.0).powi(2), c: |x, c| {});
    let nlp = DenseNlp::new(
        "rosenbrock",
        2,
        0,
        vec![-INF; 2],
        vec![INF; 2],
        vec![],
        vec![],
        funcs,
    );
    let mut s = SqpSolver::new(nlp, SqpSettings::default()).unwrap();
    let sol = s.solve(&[-1.2, 1.0], None).unwrap();
    assert_eq!(
        sol.status,
        SqpStatus::Converged,
        "{}",
        sol.diagnostics.message
    );
    assert!(
        (sol.x[0] - 1.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6,
        "{:?}",
        sol.x
    );
}

/// When [`SetsFlag`] sets the cancel flag.
#[derive(Clone, Copy, PartialEq)]
enum Trigger {
    /// At the first Hessian evaluation, i.e. after the iteration's checkpoint and just before
    /// its QP.
    Hessian,
    /// Inside the second Jacobian evaluation (at the first accepted point): it fills half its
    /// values, sets the flag and fails, as an NLP that checks the flag inside an evaluation does.
    SecondJacobian,
}

/// Delegates to an NLP and sets a cancel flag at `trigger`.
struct SetsFlag<N> {
    inner: N,
    flag: Arc<AtomicBool>,
    trigger: Trigger,
    jacobians: usize,
}

impl<N> SetsFlag<N> {
    fn new(inner: N, flag: &Arc<AtomicBool>, trigger: Trigger) -> Self {
        SetsFlag {
            inner,
            flag: flag.clone(),
            trigger,
            jacobians: 0,
        }
    }
}

impl<N: Nlp> Nlp for SetsFlag<N> {
    fn num_variables(&self) -> usize {
        self.inner.num_variables()
    }
    fn num_constraints(&self) -> usize {
        self.inner.num_constraints()
    }
    fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        self.inner.variable_bounds(l, u)
    }
    fn constraint_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        self.inner.constraint_bounds(l, u)
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.inner.objective(x)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.inner.gradient(x, g)
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> Result<(), EvalError> {
        self.inner.constraints(x, c)
    }
    fn jacobian_pattern(&self) -> CscPattern {
        self.inner.jacobian_pattern()
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), EvalError> {
        self.jacobians += 1;
        if self.trigger == Trigger::SecondJacobian && self.jacobians == 2 {
            let half = v.len() / 2;
            v[..half].fill(1e3);
            self.flag.store(true, Ordering::Relaxed);
            return Err(EvalError("cancelled".into()));
        }
        self.inner.jacobian_values(x, v)
    }
    fn hessian_pattern(&self) -> CscPattern {
        self.inner.hessian_pattern()
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        if self.trigger == Trigger::Hessian {
            self.flag.store(true, Ordering::Relaxed);
        }
        self.inner.hessian_values(x, sigma, lambda, v)
    }
}

/// HS071 from its start with the solver's cancel flag set by the NLP at `trigger`.
fn solve_cancelled_at(trigger: Trigger) -> SqpSolution {
    let flag = Arc::new(AtomicBool::new(false));
    let nlp = SetsFlag::new(hs071(), &flag, trigger);
    let mut s = SqpSolver::new(nlp, SqpSettings::default()).unwrap();
    s.set_cancel_flag(flag);
    s.solve(&HS071_X0, None).unwrap()
}

#[test]
fn cancel_flag_stops_inside_a_qp_solve() {
    // Set between the iteration's checkpoint and its QP: only Clarabel's per-iteration
    // callback can see it before the QP ends (without it the solve would stop one iteration
    // later, at the next checkpoint, with the checkpoint's message).
    let sol = solve_cancelled_at(Trigger::Hessian);
    assert_eq!(sol.status, SqpStatus::UserStop);
    assert!(
        sol.diagnostics.message.contains("during a QP solve"),
        "{}",
        sol.diagnostics.message
    );
    assert!(sol.stats.qp_iterations <= 1, "{}", sol.stats.qp_iterations);
    // The returned point is the start (projected), not a partial QP step.
    for (a, b) in sol.x.iter().zip(HS071_X0.iter()) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
}

/// A cancel inside a derivative evaluation stops the run (UserStop) without a KKT error computed
/// from the half-filled Jacobian: it is reported as NaN (unknown), not as a number.
#[test]
fn cancel_inside_a_jacobian_evaluation_reports_no_kkt_error() {
    let sol = solve_cancelled_at(Trigger::SecondJacobian);
    assert_eq!(sol.status, SqpStatus::UserStop);
    assert_eq!(sol.stats.iterations, 1, "{:?}", sol.stats);
    assert!(sol.kkt.overall.is_nan(), "{:?}", sol.kkt);
    assert!(sol.objective.is_finite());
}
