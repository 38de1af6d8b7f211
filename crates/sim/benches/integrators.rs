//! Integrator throughput (accepted steps per second, criterion's "elem/s") and time per solve:
//! Dopri5 and Radau5 on a non-stiff problem (pendulum), a stiff one (Van der Pol, mu = 1e3)
//! and a 50-state stiff nonlinear system (the size of a musculoskeletal model) with an AD
//! Jacobian. Run: `cargo bench -p hilltop-sim`.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use hilltop_sim::{
    AutoDiff, Dopri5, Dopri5Settings, GenericOdeSystem, Output, Radau5, Radau5Settings, RhsError,
};
use num_dual::DualNum;

#[derive(Clone, Copy)]
struct Pendulum;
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
        dy[1] = -y[0].sin() * 9.81;
        Ok(())
    }
}

#[derive(Clone, Copy)]
struct VanDerPol;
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
        dy[1] = (-(y[0] * y[0]) + 1.0) * y[1] * 1e3 - y[0];
        Ok(())
    }
}

/// Nonlinear reaction-diffusion chain, 50 states: y_i' = D (y_(i-1) - 2 y_i + y_(i+1)) - y_i^3,
/// fixed ends y = 0; D = 2500 makes the fastest mode ~ -1e4 s^-1 (stiff), the slowest ~ -1.
#[derive(Clone, Copy)]
struct Chain;
impl GenericOdeSystem for Chain {
    fn dim(&self) -> usize {
        50
    }
    fn rhs<T: DualNum<Primitive = f64> + Copy>(
        &self,
        _t: f64,
        y: &[T],
        dy: &mut [T],
    ) -> Result<(), RhsError> {
        let n = y.len();
        for i in 0..n {
            let left = if i > 0 { y[i - 1] } else { T::from(0.0) };
            let right = if i + 1 < n { y[i + 1] } else { T::from(0.0) };
            dy[i] = (left - y[i] * 2.0 + right) * 2500.0 - y[i] * y[i] * y[i];
        }
        Ok(())
    }
}

fn tolerances() -> (Dopri5, Radau5) {
    (
        Dopri5::new(Dopri5Settings {
            rtol: 1e-6.into(),
            atol: 1e-8.into(),
            max_steps: 10_000_000,
            ..Default::default()
        })
        .unwrap(),
        Radau5::new(Radau5Settings {
            rtol: 1e-6.into(),
            atol: 1e-8.into(),
            ..Default::default()
        })
        .unwrap(),
    )
}

fn bench_problem<S: GenericOdeSystem + Copy>(
    c: &mut Criterion,
    name: &str,
    sys: S,
    y0: &[f64],
    t_end: f64,
) {
    let (dopri, radau) = tolerances();
    let mut group = c.benchmark_group(name);
    group.sample_size(10);
    for method in ["dopri5", "radau5"] {
        let mut ad = AutoDiff::new(sys);
        let run = |ad: &mut AutoDiff<S>| match method {
            "dopri5" => dopri.solve(ad, 0.0, y0, t_end, Output::Final, &[]).unwrap(),
            _ => radau.solve(ad, 0.0, y0, t_end, Output::Final, &[]).unwrap(),
        };
        let sol = run(&mut ad);
        assert!(sol.status.is_success(), "{name}/{method}: {}", sol.status);
        eprintln!("{name}/{method}: {:?}", sol.stats);
        group.throughput(Throughput::Elements(sol.stats.accepted as u64));
        group.bench_function(BenchmarkId::from_parameter(method), |b| {
            b.iter(|| black_box(run(&mut ad)))
        });
    }
    group.finish();
}

fn integrators(c: &mut Criterion) {
    bench_problem(c, "pendulum_10s", Pendulum, &[2.0, 0.0], 10.0);
    bench_problem(c, "vanderpol_mu1e3_200s", VanDerPol, &[2.0, 0.0], 200.0);
    let y0: Vec<f64> = (0..50)
        .map(|i| ((i as f64 + 1.0) * std::f64::consts::PI / 51.0).sin())
        .collect();
    bench_problem(c, "chain50_1s", Chain, &y0, 1.0);
}

criterion_group!(benches, integrators);
criterion_main!(benches);
