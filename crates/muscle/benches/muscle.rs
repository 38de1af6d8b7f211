//! Cost of the muscle functions a solver calls per collocation node: the contraction residual in
//! f64, its full gradient over the 5 state inputs (5 passes of `Dual64`), its full Hessian
//! (15 passes of `HyperDual64`, upper triangle), and the forward helpers.
//! Run: `cargo bench -p hilltop-muscle --bench muscle`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hilltop_muscle::{ForceVelocityModel, Muscle, MuscleModel, MuscleParams, PecModel, Scalar};
use num_dual::{Dual64, HyperDual64};

fn residual<T: Scalar>(m: &Muscle<T>, s: [T; 5]) -> T {
    m.contraction_residual(s[0], s[1], s[2], s[3], s[4])
}

fn bench(c: &mut Criterion) {
    let params = MuscleParams {
        pennation_opt: 0.3,
        ..MuscleParams::DEFAULT
    };
    let models = [
        ("default", MuscleModel::default()),
        (
            "mclean+pec",
            MuscleModel {
                force_velocity: ForceVelocityModel::McLean,
                pec: PecModel::ParallelToCc,
                ..MuscleModel::default()
            },
        ),
    ];
    for (name, model) in models {
        let m = Muscle::new(params, model).unwrap();
        let x = [0.6, 1.02, -0.8, 0.3, 0.05];
        c.bench_function(&format!("{name}/residual f64"), |b| {
            b.iter(|| residual(&m, black_box(x)))
        });
        let m1 = m.cast::<Dual64>();
        c.bench_function(&format!("{name}/residual gradient (5 x Dual64)"), |b| {
            b.iter(|| {
                let x = black_box(x);
                let mut g = [0.0; 5];
                for (i, gi) in g.iter_mut().enumerate() {
                    let mut s = x.map(Dual64::from);
                    s[i] = s[i].derivative();
                    *gi = residual(&m1, s).eps;
                }
                g
            })
        });
        let m2 = m.cast::<HyperDual64>();
        c.bench_function(
            &format!("{name}/residual hessian (15 x HyperDual64)"),
            |b| {
                b.iter(|| {
                    let x = black_box(x);
                    let mut h = [[0.0; 5]; 5];
                    for i in 0..5 {
                        for j in i..5 {
                            let mut s = x.map(HyperDual64::from);
                            s[i] += HyperDual64::new(0.0, 1.0, 0.0, 0.0);
                            s[j] += HyperDual64::new(0.0, 0.0, 1.0, 0.0);
                            h[i][j] = residual(&m2, s).eps1eps2;
                        }
                    }
                    h
                })
            },
        );
        c.bench_function(&format!("{name}/fiber_velocity"), |b| {
            b.iter(|| m.fiber_velocity(black_box(0.6), black_box(1.0), black_box(0.3), 0.0))
        });
        c.bench_function(&format!("{name}/equilibrium_fiber_length"), |b| {
            b.iter(|| m.equilibrium_fiber_length(black_box(0.6), black_box(0.3)))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
