//! Eigen-decomposition of the small dense symmetric Hessian blocks that block clipping
//! convexifies (one per collocation node and iteration, k = 4..24): the hand-written cyclic
//! Jacobi of `hilltop_sqp::jacobi_eigen` versus faer's `self_adjoint_evd` (Householder
//! tridiagonalization + implicit QR) with its workspace preallocated, so neither allocates.
//!
//! `cargo bench -p hilltop-sqp --bench block_eigen`

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
use faer::{Mat, Par};

/// A deterministic indefinite symmetric `k x k` matrix (column-major), like a Lagrangian block.
fn block(k: usize) -> Vec<f64> {
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut r = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut a = vec![0.0; k * k];
    for j in 0..k {
        for i in 0..=j {
            let v = r() * if i == j { 10.0 } else { 1.0 };
            a[i + j * k] = v;
            a[j + i * k] = v;
        }
    }
    a
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("block_eigen");
    for k in [4usize, 8, 16, 24] {
        let a0 = block(k);
        let (mut a, mut v) = (vec![0.0; k * k], vec![0.0; k * k]);
        g.bench_with_input(BenchmarkId::new("jacobi", k), &k, |b, &k| {
            b.iter(|| {
                a.copy_from_slice(&a0);
                hilltop_sqp::jacobi_eigen(k, &mut a, &mut v);
                a[0]
            })
        });
        let m = Mat::<f64>::from_fn(k, k, |i, j| a0[i + j * k]);
        let mut s = Mat::<f64>::zeros(k, k);
        let mut u = Mat::<f64>::zeros(k, k);
        let par = Par::Seq;
        let params = Default::default();
        let mut buf = MemBuffer::new(self_adjoint_evd_scratch::<f64>(
            k,
            ComputeEigenvectors::Yes,
            par,
            params,
        ));
        g.bench_with_input(BenchmarkId::new("faer", k), &k, |b, _| {
            b.iter(|| {
                self_adjoint_evd(
                    m.as_ref(),
                    s.as_mut().diagonal_mut(),
                    Some(u.as_mut()),
                    par,
                    MemStack::new(&mut buf),
                    params,
                )
                .unwrap();
                s[(0, 0)]
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
