//! The fill loop allocates nothing: every value callback of the transcribed NLP is run under a
//! counting global allocator after construction (patterns and scratch are built once), for the
//! two test models and for arm26 through the musculoskeletal adapter (whose per-thread piece
//! scratch is made on the first evaluation, so one warm-up round runs before counting).
//! Counted per thread, like hilltop-model's no_alloc test: the test harness's own threads may
//! allocate at any time (seen in a workspace run: 4 foreign allocations).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use hilltop_collocation::models::{HangingMass, Pendulum};
use hilltop_collocation::{CollocationNlp, Scheme, Transcription, random_point};
use hilltop_sqp::Nlp;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Allocations are counted only on the thread that runs the checks.
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTED.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// arm26 (problems/models/arm26.toml, default muscle mapping) as collocation dynamics, with a
/// minimum-effort goal.
fn arm26() -> hilltop_collocation::Ocp {
    use std::sync::Arc;
    let path = format!(
        "{}/../../problems/models/arm26.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let body = hilltop_body::Model::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let msk = hilltop_model::MusculoskeletalModel::new(body, &Default::default()).unwrap();
    let m = Arc::new(
        hilltop_collocation::musculoskeletal::musculoskeletal_model("arm26", Arc::new(msk))
            .unwrap(),
    );
    let controls: Vec<String> = m.controls.iter().map(|c| c.name.clone()).collect();
    let mut ph =
        hilltop_collocation::Phase::new("arm26", m, hilltop_collocation::Duration::Fixed(0.5));
    let w: Vec<(&str, f64)> = controls.iter().map(|c| (c.as_str(), 1.0)).collect();
    ph.minimize_effort(&w).unwrap();
    hilltop_collocation::Ocp::single(ph)
}

#[test]
fn value_callbacks_do_not_allocate() {
    COUNTED.with(|c| c.set(true));
    let problems = [
        HangingMass::default().problem().unwrap(),
        Pendulum::default().problem().unwrap(),
        arm26(),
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
            let mut before = 0;
            for round in 0..4 {
                if round == 1 {
                    before = ALLOCS.load(Ordering::SeqCst);
                }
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
