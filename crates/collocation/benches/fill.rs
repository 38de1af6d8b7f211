//! Pattern once, fill many: cost of one Jacobian + Lagrangian-Hessian fill of the transcribed
//! test problems, per problem and per evaluation point, next to a plain constraint evaluation.
//! Sizes (variables, rows, nonzeros, blocks) are printed to stderr; throughput is per
//! evaluation point (node or interval), so `thrpt` reads as points per second.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hilltop_collocation::models::{HangingMass, Pendulum};
use hilltop_collocation::{CollocationNlp, Ocp, Scheme, Transcription, random_point};
use hilltop_sqp::Nlp;

fn bench_problem(c: &mut Criterion, ocp: &Ocp, n_int: usize) {
    for scheme in Scheme::ALL {
        let mut nlp = CollocationNlp::new(ocp, Transcription::new(scheme, n_int)).unwrap();
        let s = nlp.sizes();
        let (x, lambda) = random_point(&nlp, 11);
        let mut cv = vec![0.0; s.constraints];
        let mut jv = vec![0.0; s.jacobian_nnz];
        let mut hv = vec![0.0; s.hessian_nnz];
        let points = nlp.layout(0).points().len();
        let id = format!("{}/{}/N={n_int}", ocp.name.replace(' ', "_"), scheme.name());
        eprintln!(
            "{id}: n={} m={} jac_nnz={} hess_nnz={} blocks={} instances={} points={points}",
            s.variables,
            s.constraints,
            s.jacobian_nnz,
            s.hessian_nnz,
            s.hessian_blocks,
            s.instances
        );
        let mut g = c.benchmark_group(id);
        g.throughput(Throughput::Elements(points as u64));
        g.bench_function("constraints", |b| {
            b.iter(|| nlp.constraints(black_box(&x), &mut cv).unwrap())
        });
        g.bench_function("jacobian", |b| {
            b.iter(|| nlp.jacobian_values(black_box(&x), &mut jv).unwrap())
        });
        g.bench_function("hessian", |b| {
            b.iter(|| {
                nlp.hessian_values(black_box(&x), 1.0, &lambda, &mut hv)
                    .unwrap()
            })
        });
        g.bench_function("jac+hess", |b| {
            b.iter(|| {
                nlp.jacobian_values(black_box(&x), &mut jv).unwrap();
                nlp.hessian_values(black_box(&x), 1.0, &lambda, &mut hv)
                    .unwrap();
            })
        });
        g.finish();
    }
}

fn fill(c: &mut Criterion) {
    let hm = HangingMass::default().problem().unwrap();
    let pe = Pendulum::default().problem().unwrap();
    for n in [50, 200] {
        bench_problem(c, &hm, n);
        bench_problem(c, &pe, n);
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = fill
}
criterion_main!(benches);
