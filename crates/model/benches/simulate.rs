//! Forward-simulation speed: simulated seconds per wall second for arm26 and gait2d with both
//! integrators (default tolerances rtol 1e-6, atol 1e-8; Radau5 with the exact Jacobian).
//!
//! Criterion's throughput is set to the simulated span in milliseconds, so its
//! "elements/s" figure is simulated milliseconds per wall second (divide by 1000 for
//! simulated seconds per wall second).
//!
//! Scenarios (constant excitation of every muscle, start in static fiber and activation
//! equilibrium at the default pose, at rest):
//! - arm26, e = 0.05, 1 s: the arm hangs and the elbow settles slightly extended.
//! - gait2d, e = 0.05, 0.3 s: with so little activation the model buckles (hips flex, knees
//!   hyperextend, the trunk pitches forward; it is on the ground after about 0.7 s, where a
//!   slack vasti tendon ends the run with an RhsError); the first 0.3 s are benchmarked.
//!
//! A separate group measures one right-hand side and one Jacobian evaluation.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hilltop_body::Model;
use hilltop_model::{InitialState, MuscleMapping, MusculoskeletalModel, simulate};
use hilltop_sim::{
    Dopri5Settings, Extrapolation, IntegratorSettings, Interpolated, Interpolation, Radau5Settings,
};

fn load(name: &str) -> MusculoskeletalModel {
    let path = format!(
        "{}/../../problems/models/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(path).unwrap();
    MusculoskeletalModel::new(
        Model::from_toml_str(&text).unwrap(),
        &MuscleMapping::default(),
    )
    .unwrap()
}

fn scenario(model: &MusculoskeletalModel, e: f64) -> (Interpolated, InitialState) {
    let u = Interpolated::new(
        vec![0.0],
        &[vec![e; model.n_controls()]],
        Interpolation::ZeroOrderHold,
        Extrapolation::Clamp,
    )
    .unwrap();
    let start = InitialState::Equilibrium {
        q: model.body().default_q(),
        qd: vec![0.0; model.nq()],
    };
    (u, start)
}

fn bench_simulate(c: &mut Criterion) {
    let mut group = c.benchmark_group("simulate");
    group.sample_size(10);
    for (name, e, span) in [("arm26", 0.05, 1.0), ("gait2d", 0.05, 0.3)] {
        let model = load(name);
        let (u, start) = scenario(&model, e);
        let times = [0.0, span];
        for (method, settings) in [
            (
                "dopri5",
                IntegratorSettings::Dopri5(Dopri5Settings::default()),
            ),
            (
                "radau5",
                IntegratorSettings::Radau5(Radau5Settings::default()),
            ),
        ] {
            let r = simulate(&model, Some(&u), &start, &settings, &times).unwrap();
            eprintln!(
                "{name}/{method}: {} over {span} s; {} steps ({} rejected), {} rhs, {} Jacobians, {} LU",
                r.status,
                r.stats.steps,
                r.stats.rejected,
                r.stats.rhs_evals,
                r.stats.jacobian_evals,
                r.stats.lu_decompositions
            );
            assert!(r.status.is_success());
            group.throughput(Throughput::Elements((span * 1000.0) as u64));
            group.bench_function(format!("{name}/{method}"), |b| {
                b.iter(|| simulate(&model, Some(&u), &start, &settings, black_box(&times)))
            });
        }
    }
    group.finish();
}

fn bench_evaluations(c: &mut Criterion) {
    let mut group = c.benchmark_group("evaluate");
    for name in ["arm26", "gait2d"] {
        let model = load(name);
        let q = model.body().default_q();
        let e = vec![0.05; model.n_muscles()];
        let x = model
            .equilibrium_state(&q, &vec![0.1; model.nq()], &e)
            .unwrap();
        let mut u = e.clone();
        u.extend(vec![0.0; model.n_actuators()]);
        let n = model.n_states();
        let mut s = model.explicit_scratch();
        let mut xdot = vec![0.0; n];
        let mut jac = nalgebra::DMatrix::zeros(n, n);
        group.bench_function(format!("{name}/rhs"), |b| {
            b.iter(|| {
                model
                    .explicit_rhs(black_box(&x), &u, &mut xdot, &mut s)
                    .unwrap()
            })
        });
        group.bench_function(format!("{name}/jacobian"), |b| {
            b.iter(|| {
                model
                    .explicit_jacobian(black_box(&x), &u, &mut jac, &mut s)
                    .unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_simulate, bench_evaluations);
criterion_main!(benches);
