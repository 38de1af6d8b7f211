//! Piece evaluation allocates nothing once its scratch exists (the collocation fill loop runs
//! it per node and iterate). Counted with a global allocator wrapper, per thread: the test
//! harness's own threads may allocate at any time (seen once in CI: 4 foreign allocations).

mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use num_dual::{Dual2SVec64, DualSVec64};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Allocations are counted only on the thread that runs the checks.
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn check<T: hilltop_model::Scalar + 'static>(
    model: &hilltop_model::MusculoskeletalModel,
    inputs: &[Vec<T>],
    outs: &mut [Vec<T>],
) -> (usize, usize) {
    let mut s = model.scratch::<T>();
    // warm up the per-thread cache
    for (p, (i, o)) in inputs.iter().zip(outs.iter_mut()).enumerate() {
        model.eval_piece_cached(p, i, o);
    }
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for (p, (i, o)) in inputs.iter().zip(outs.iter_mut()).enumerate() {
        model.eval_piece(p, i, o, &mut s);
    }
    let explicit = ALLOCATIONS.load(Ordering::SeqCst) - before;
    let first: Vec<f64> = outs.iter().flatten().map(|v| v.re()).collect();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for (p, (i, o)) in inputs.iter().zip(outs.iter_mut()).enumerate() {
        model.eval_piece_cached(p, i, o);
    }
    let cached = ALLOCATIONS.load(Ordering::SeqCst) - before;
    let second: Vec<f64> = outs.iter().flatten().map(|v| v.re()).collect();
    assert_eq!(
        first, second,
        "cached and explicit scratch give the same values"
    );
    (explicit, cached)
}

#[test]
fn piece_evaluation_does_not_allocate() {
    COUNTED.with(|c| c.set(true));
    let mut rng = support::Rng::new(1);
    for name in support::MODELS {
        let model = support::model(name);
        let (x, u) = support::random_state(&model, &mut rng);
        let xdot = vec![0.1; model.n_states()];
        let inputs: Vec<Vec<f64>> = (0..model.pieces().len())
            .map(|p| {
                let mut v = vec![0.0; model.pieces()[p].inputs.len()];
                model.gather_inputs(p, &x, &xdot, &u, &mut v);
                v
            })
            .collect();
        let mut outs: Vec<Vec<f64>> = model
            .pieces()
            .iter()
            .map(|p| vec![0.0; p.rows.len()])
            .collect();
        assert_eq!(check(&model, &inputs, &mut outs), (0, 0), "{name} f64");
        fn lift<D: hilltop_model::Scalar>(v: &[Vec<f64>]) -> Vec<Vec<D>> {
            v.iter()
                .map(|r| r.iter().map(|&a| D::from(a)).collect())
                .collect()
        }
        let di: Vec<Vec<DualSVec64<28>>> = lift(&inputs);
        let mut dout: Vec<Vec<DualSVec64<28>>> = lift(&outs);
        assert_eq!(check(&model, &di, &mut dout), (0, 0), "{name} DualSVec64");
        let hi: Vec<Vec<Dual2SVec64<8>>> = lift(&inputs);
        let mut hout: Vec<Vec<Dual2SVec64<8>>> = lift(&outs);
        assert_eq!(check(&model, &hi, &mut hout), (0, 0), "{name} Dual2SVec64");
    }
}
