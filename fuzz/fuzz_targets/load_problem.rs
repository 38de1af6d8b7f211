//! Fuzz target: the problem-file loader must return `Ok` or a diagnostic for any input, never
//! panic. Run with `cargo +nightly fuzz run load_problem` from `fuzz/` (seed corpus:
//! `fuzz/corpus/load_problem`, the example problems). Relative paths in the input resolve
//! against `problems/`, so mutated files also exercise model and data loading.

#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    hilltop_problem::fuzz_one(data, Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../problems")));
});
