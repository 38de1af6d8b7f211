//! Cost of the residual pieces collocation evaluates, on gait2d: f64 values and first-order dual
//! evaluations seeded on each block's inputs (one evaluation gives the block's whole Jacobian).
//! `cargo bench -p hilltop-body --bench body`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hilltop_body::Model;
use num_dual::DualSVec64;

fn model() -> Model {
    let p =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../problems/models/gait2d.toml");
    Model::from_toml_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn seeded<const N: usize>(x: &[f64], offset: usize) -> Vec<DualSVec64<N>> {
    x.iter()
        .enumerate()
        .map(|(i, &v)| DualSVec64::<N>::from_re(v).derivative(offset + i))
        .collect()
}

fn bench(c: &mut Criterion) {
    let m = model();
    let n = m.nq();
    let mut q = m.default_q();
    q[m.coordinate_index("pelvis_ty").unwrap()] -= 0.005;
    for (k, v) in [
        ("hip_flexion_r", 0.3),
        ("knee_angle_r", -0.4),
        ("ankle_angle_r", 0.1),
    ] {
        q[m.coordinate_index(k).unwrap()] = v;
    }
    let qd: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
    let qdd: Vec<f64> = (0..n).map(|i| 0.5 - 0.1 * i as f64).collect();

    let mut ws = m.workspace::<f64>();
    let mut out = vec![0.0; n];
    c.bench_function("gait2d skeleton_residual f64", |b| {
        b.iter(|| {
            m.skeleton_residual(&mut ws, black_box(&q), &qd, &qdd, &[], &mut out);
            black_box(&out);
        })
    });

    let (qs, qds, qdds) = (
        seeded::<27>(&q, 0),
        seeded::<27>(&qd, n),
        seeded::<27>(&qdd, 2 * n),
    );
    let mut wsd = m.workspace::<DualSVec64<27>>();
    let mut outd = vec![DualSVec64::<27>::from_re(0.0); n];
    c.bench_function(
        "gait2d skeleton_residual DualSVec64<27> (full block Jacobian)",
        |b| {
            b.iter(|| {
                m.skeleton_residual(&mut wsd, black_box(&qs), &qds, &qdds, &[], &mut outd);
                black_box(&outd);
            })
        },
    );

    let ham = m.muscle_index("hamstrings_r").unwrap();
    let rf = m.muscle_index("rect_fem_r").unwrap();
    for (name, mi) in [
        ("hamstrings_r (via points)", ham),
        ("rect_fem_r (polynomial)", rf),
    ] {
        c.bench_function(&format!("muscle_generalized_force f64 {name}"), |b| {
            b.iter(|| {
                m.muscle_generalized_force(mi, black_box(&q), 500.0, &mut out);
                black_box(&out);
            })
        });
        // Seed the two dependencies and the force: 3 duals.
        let deps = m.muscle_dependencies(mi).to_vec();
        let mut qx: Vec<DualSVec64<3>> = q.iter().map(|&v| DualSVec64::from_re(v)).collect();
        for (i, &d) in deps.iter().enumerate() {
            qx[d] = DualSVec64::from_re(q[d]).derivative(i);
        }
        let f = DualSVec64::<3>::from_re(500.0).derivative(2);
        let mut o3 = vec![DualSVec64::<3>::from_re(0.0); n];
        c.bench_function(
            &format!("muscle_generalized_force DualSVec64<3> {name}"),
            |b| {
                b.iter(|| {
                    m.muscle_generalized_force(mi, black_box(&qx), f, &mut o3);
                    black_box(&o3);
                })
            },
        );
    }

    let heel = m
        .contacts()
        .iter()
        .position(|c| c.name == "heel_r")
        .unwrap();
    c.bench_function("contact_generalized_force f64 heel_r", |b| {
        b.iter(|| {
            m.contact_generalized_force(heel, black_box(&q), &qd, &mut out);
            black_box(&out);
        })
    });
    let deps = m.contact_dependencies(heel).to_vec();
    let mut qx: Vec<DualSVec64<12>> = q.iter().map(|&v| DualSVec64::from_re(v)).collect();
    let mut qdx: Vec<DualSVec64<12>> = qd.iter().map(|&v| DualSVec64::from_re(v)).collect();
    for (i, &d) in deps.iter().enumerate() {
        qx[d] = DualSVec64::from_re(q[d]).derivative(i);
        qdx[d] = DualSVec64::from_re(qd[d]).derivative(6 + i);
    }
    let mut o12 = vec![DualSVec64::<12>::from_re(0.0); n];
    c.bench_function("contact_generalized_force DualSVec64<12> heel_r", |b| {
        b.iter(|| {
            m.contact_generalized_force(heel, black_box(&qx), &qdx, &mut o12);
            black_box(&o12);
        })
    });

    let tau = vec![0.0; n];
    c.bench_function("gait2d forward_dynamics f64 (CRBA + Cholesky)", |b| {
        b.iter(|| {
            black_box(
                m.forward_dynamics(&mut ws, black_box(&q), &qd, &tau)
                    .unwrap(),
            )
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
