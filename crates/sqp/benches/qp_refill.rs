//! One banded QP of the kind SQP produces (tridiagonal P, three-entry equality rows, box
//! bounds on every variable): refilling an existing Clarabel solver with
//! `update_P/A/q/b` versus building a new one, each followed by a solve.
//!
//! `cargo bench -p hilltop-sqp --bench qp_refill`
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SupportedConeT, ZeroConeT,
};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

struct Qp {
    p: CscMatrix<f64>,
    q: Vec<f64>,
    a: CscMatrix<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
}

/// Data at "iteration" `it` (values change, pattern does not).
fn qp(n: usize, it: usize) -> Qp {
    let s = 1.0 + 0.1 * it as f64;
    let mut pc = vec![0usize; n + 1];
    let (mut pr, mut pv) = (Vec::new(), Vec::new());
    for j in 0..n {
        if j > 0 {
            pr.push(j - 1);
            pv.push(-0.5 * s);
        }
        pr.push(j);
        pv.push(2.0 * s + 0.01 * (j % 7) as f64);
        pc[j + 1] = pr.len();
    }
    let m = n / 2;
    // rows: m equalities (x_{2k} + s x_{2k+1} - x_{2k+2}), then upper and lower bounds.
    let mut trip: Vec<(usize, usize, f64)> = Vec::new();
    for k in 0..m {
        trip.push((k, 2 * k, 1.0));
        trip.push((k, 2 * k + 1, s));
        if 2 * k + 2 < n {
            trip.push((k, 2 * k + 2, -1.0));
        }
    }
    for j in 0..n {
        trip.push((m + 2 * j, j, 1.0));
        trip.push((m + 2 * j + 1, j, -1.0));
    }
    trip.sort_by_key(|t| (t.1, t.0));
    let mut ac = vec![0usize; n + 1];
    let (mut ar, mut av) = (Vec::new(), Vec::new());
    for &(r, c, v) in &trip {
        ac[c + 1] += 1;
        ar.push(r);
        av.push(v);
    }
    for j in 0..n {
        ac[j + 1] += ac[j];
    }
    let rows = m + 2 * n;
    let mut b = vec![0.0; rows];
    for (k, bk) in b.iter_mut().enumerate().take(m) {
        *bk = 0.01 * ((k % 5) as f64 - 2.0) * s;
    }
    for v in b.iter_mut().skip(m) {
        *v = 1.0;
    }
    Qp {
        p: CscMatrix::new(n, n, pc, pr, pv),
        q: (0..n).map(|j| ((j % 11) as f64 - 5.0) * 0.1 * s).collect(),
        a: CscMatrix::new(rows, n, ac, ar, av),
        b,
        cones: vec![ZeroConeT(m), NonnegativeConeT(2 * n)],
    }
}

fn settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        presolve_enable: false,
        input_sparse_dropzeros: false,
        ..DefaultSettings::default()
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("qp_refill_vs_rebuild");
    g.sample_size(20);
    for &n in &[2_000usize, 20_000] {
        let data: Vec<Qp> = (0..4).map(|it| qp(n, it)).collect();
        let d0 = &data[0];
        let mut solver =
            DefaultSolver::new(&d0.p, &d0.q, &d0.a, &d0.b, &d0.cones, settings()).unwrap();
        let mut it = 0usize;
        g.bench_with_input(BenchmarkId::new("refill", n), &n, |bch, _| {
            bch.iter(|| {
                let d = &data[it % data.len()];
                it += 1;
                solver.update_P(&d.p.nzval).unwrap();
                solver.update_A(&d.a.nzval).unwrap();
                solver.update_q(&d.q).unwrap();
                solver.update_b(&d.b).unwrap();
                solver.solve();
                assert!(matches!(
                    solver.solution.status,
                    clarabel::solver::SolverStatus::Solved
                ));
            })
        });
        let mut it = 0usize;
        g.bench_with_input(BenchmarkId::new("rebuild", n), &n, |bch, _| {
            bch.iter(|| {
                let d = &data[it % data.len()];
                it += 1;
                let mut s =
                    DefaultSolver::new(&d.p, &d.q, &d.a, &d.b, &d.cones, settings()).unwrap();
                s.solve();
                assert!(matches!(
                    s.solution.status,
                    clarabel::solver::SolverStatus::Solved
                ));
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
