//! Scalable sparse problems with known answers, up to 10^5 variables.
#![allow(clippy::needless_range_loop)]

mod common;

use common::scalable::{ChainedRosenbrock, LqControl};
use hilltop_sqp::{HessianStrategy, SqpSettings, SqpSolver, SqpStatus};

/// LQ optimal control vs the Riccati recursion computed here (independent of the solver).
fn lq_case(steps: usize) {
    let lq = LqControl::new(steps);
    let (cost, xs, us) = lq.riccati();
    let n = 3 * steps + 2;
    let mut solver = SqpSolver::new(lq, SqpSettings::default()).unwrap();
    let x0 = vec![0.0; n];
    let sol = solver.solve(&x0, None).unwrap();
    eprintln!("lq steps={steps}: {:?}", sol.stats);
    assert_eq!(
        sol.status,
        SqpStatus::Converged,
        "{}",
        sol.diagnostics.message
    );
    assert!(
        (sol.objective - cost).abs() <= 1e-6 * cost.abs(),
        "cost {} vs Riccati {cost}",
        sol.objective
    );
    let mut err = 0.0f64;
    for (k, x) in xs.iter().enumerate() {
        err = err
            .max((sol.x[2 * k] - x[0]).abs())
            .max((sol.x[2 * k + 1] - x[1]).abs());
    }
    for (k, u) in us.iter().enumerate() {
        err = err.max((sol.x[2 * (steps + 1) + k] - u).abs());
    }
    assert!(err < 1e-5, "max trajectory error {err:.2e} vs Riccati");
    // A QP: one SQP step reaches the solution.
    assert!(
        sol.stats.iterations <= 2,
        "{} iterations",
        sol.stats.iterations
    );
}

#[test]
fn lq_riccati_1e3_variables() {
    lq_case(333);
}

#[test]
fn lq_riccati_1e5_variables() {
    lq_case(33_333);
}

fn rosenbrock_case(n: usize, hessian: HessianStrategy) -> usize {
    let nlp = ChainedRosenbrock { n };
    let x0 = nlp.start();
    let settings = SqpSettings {
        hessian,
        ..SqpSettings::default()
    };
    let mut solver = SqpSolver::new(nlp, settings).unwrap();
    let sol = solver.solve(&x0, None).unwrap();
    eprintln!("rosenbrock n={n}: {:?}", sol.stats);
    assert_eq!(
        sol.status,
        SqpStatus::Converged,
        "{} after {} its",
        sol.diagnostics.message,
        sol.stats.iterations
    );
    // Known solution x* = 1, f* = 0 (Luksan & Vlcek 1999, problem 5.1).
    let err = sol.x.iter().map(|v| (v - 1.0).abs()).fold(0.0, f64::max);
    assert!(err < 1e-5, "max |x - 1| = {err:.2e}");
    assert!(sol.objective.abs() < 1e-8, "f = {}", sol.objective);
    sol.stats.iterations
}

#[test]
fn chained_rosenbrock_blocks_1e3() {
    rosenbrock_case(1000, HessianStrategy::Auto);
}

#[test]
fn chained_rosenbrock_exact_1e3() {
    rosenbrock_case(1000, HessianStrategy::ExactRegularized);
}

#[test]
fn chained_rosenbrock_blocks_1e4() {
    rosenbrock_case(10_000, HessianStrategy::Auto);
}

// 1e5 variables: benches/sqp_scaling.rs (about 100 s in the test profile, too long for CI).
