//! SQP time per iteration vs problem size on the constrained chained Rosenbrock problem
//! (banded; block-convexified Hessian), n = 10^3, 10^4, 10^5. A harness (not criterion) because a
//! 10^5 solve takes seconds: each size is solved `REPS` times and the median is reported, with
//! the split between NLP callbacks, Clarabel and the rest.
//!
//! `cargo bench -p hilltop-sqp --bench sqp_scaling` (env `SQP_BENCH_REPS`, `SQP_BENCH_MAX_N`).
#![allow(clippy::needless_range_loop)]

#[path = "../tests/common/scalable.rs"]
mod scalable;

use std::time::Duration;

use hilltop_sqp::{SqpSettings, SqpSolver, SqpStatus};
use scalable::ChainedRosenbrock;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    // `cargo test --benches` runs bench targets with `--bench`-less args: keep it quick then.
    let quick = !std::env::args().any(|a| a == "--bench");
    let reps: usize = std::env::var("SQP_BENCH_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(if quick { 1 } else { 5 });
    let max_n: usize = std::env::var("SQP_BENCH_MAX_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(if quick { 1_000 } else { 100_000 });
    println!(
        "{:>8} {:>5} {:>10} {:>12} {:>8} {:>8} {:>8} {:>8}",
        "n", "iters", "total[s]", "per_iter[ms]", "qp_it", "eval%", "qp%", "other%"
    );
    let mut prev: Option<(usize, f64)> = None;
    let mut n = 1_000;
    while n <= max_n {
        let mut totals = Vec::new();
        let mut per_iter = Vec::new();
        let mut last = None;
        for _ in 0..reps {
            let nlp = ChainedRosenbrock { n };
            let x0 = nlp.start();
            let mut solver = SqpSolver::new(nlp, SqpSettings::default()).unwrap();
            let sol = solver.solve(&x0, None).unwrap();
            assert_eq!(sol.status, SqpStatus::Converged);
            let t = sol.stats.total_time.as_secs_f64();
            totals.push(t);
            per_iter.push(t / sol.stats.iterations.max(1) as f64);
            last = Some(sol.stats);
        }
        let st = last.unwrap();
        let tot = st.total_time.max(Duration::from_nanos(1)).as_secs_f64();
        let pi = median(per_iter);
        println!(
            "{:>8} {:>5} {:>10.3} {:>12.2} {:>8} {:>7.1}% {:>7.1}% {:>7.1}%",
            n,
            st.iterations,
            median(totals),
            1e3 * pi,
            st.qp_iterations,
            100.0 * st.eval_time.as_secs_f64() / tot,
            100.0 * st.qp_time.as_secs_f64() / tot,
            100.0 * st.other_time().as_secs_f64() / tot
        );
        if let Some((pn, ppi)) = prev {
            println!(
                "         per-iteration ratio n={n} / n={pn}: {:.2} (size ratio {})",
                pi / ppi,
                n / pn
            );
        }
        prev = Some((n, pi));
        n *= 10;
    }
}
