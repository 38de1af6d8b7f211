//! The fill loop allocates nothing: every value callback of the transcribed NLP is run under a
//! counting global allocator after construction (patterns and scratch are built once).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use hilltop_collocation::models::{HangingMass, Pendulum};
use hilltop_collocation::{CollocationNlp, Scheme, Transcription, random_point};
use hilltop_sqp::Nlp;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn value_callbacks_do_not_allocate() {
    let problems = [
        HangingMass::default().problem().unwrap(),
        Pendulum::default().problem().unwrap(),
    ];
    for ocp in &problems {
        for scheme in Scheme::ALL {
            let mut nlp = CollocationNlp::new(ocp, Transcription::new(scheme, 20)).unwrap();
            let (x, lambda) = random_point(&nlp, 7);
            let (n, m) = (nlp.num_variables(), nlp.num_constraints());
            let mut c = vec![0.0; m];
            let mut g = vec![0.0; n];
            let mut jv = vec![0.0; nlp.jacobian_pattern().nnz()];
            let mut hv = vec![0.0; nlp.hessian_pattern().nnz()];
            let blocks = nlp.hessian_blocks().unwrap();
            let mut bv = vec![0.0; blocks.iter().map(|b| b.vars.len().pow(2)).sum()];
            let before = ALLOCS.load(Ordering::SeqCst);
            for _ in 0..3 {
                let f = nlp.objective(&x).unwrap();
                assert!(f.is_finite());
                nlp.gradient(&x, &mut g).unwrap();
                nlp.constraints(&x, &mut c).unwrap();
                nlp.jacobian_values(&x, &mut jv).unwrap();
                nlp.hessian_values(&x, 1.0, &lambda, &mut hv).unwrap();
                nlp.hessian_block_values(&x, 1.0, &lambda, &mut bv).unwrap();
                nlp.gauss_newton_values(&x, 1.0, &mut hv).unwrap();
            }
            let after = ALLOCS.load(Ordering::SeqCst);
            assert_eq!(
                after - before,
                0,
                "{} {scheme:?}: {} allocations in the fill loop",
                ocp.name,
                after - before
            );
            // The counter works: an allocation outside the loop is seen.
            let v = vec![1u8; 3];
            assert!(ALLOCS.load(Ordering::SeqCst) > after);
            drop(v);
        }
    }
}
