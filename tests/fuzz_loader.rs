//! The problem-file loader under random input: random byte strings and random mutations of the
//! example problems (deleted ranges, inserted TOML fragments, duplicated or swapped lines,
//! numbers replaced by edge values). Every input must load or give a diagnostic; a panic fails
//! the test. This is the same function the cargo-fuzz target `fuzz/fuzz_targets/load_problem.rs`
//! drives (`hilltop_problem::fuzz_one`), so it runs on stable in `cargo test`.
//!
//! A long run: `HILLTOP_FUZZ_SECONDS=600 nice -n 19 cargo test -j 1 --test fuzz_loader
//! long_fuzz_run -- --nocapture` mutates every example problem in `problems/` for that many
//! seconds (fresh random seeds per batch of 200 cases) and prints the cases run; any panic
//! fails with the shrunk input. Without the variable that test returns at once.

use std::path::{Path, PathBuf};

use proptest::prelude::*;

fn problems() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

fn examples() -> Vec<String> {
    ["hanging_mass.toml", "pendulum.toml"]
        .iter()
        .map(|f| std::fs::read_to_string(problems().join(f)).unwrap())
        .collect()
}

const FRAGMENTS: &[&str] = &[
    "[[phase]]\n",
    "[model]\n",
    "[phase.bounds]\n",
    "[[goal]]\n",
    "[solver]\n",
    "[[stage]]\n",
    "[guess]\n",
    "[model.muscles.muscle1]\n",
    "[phase.equilibrium]\n",
    "[[phase.periodic]]\n",
    "=",
    "\"",
    "[",
    "]",
    "{",
    "}",
    ",",
    "\n",
    "#",
    ".",
    "*",
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e308",
    "-0.0",
    "99999999999999999999",
    "true",
    "\"*_a\"",
    "\"*\"",
    "type = \"track_states\"\n",
    "type = \"track_torque\"\ncoordinate = \"q\"\n",
    "type = \"metabolic_energy\"\n",
    "type = \"final_time\"\n",
    "file = \"models/arm26.toml\"\n",
    "file = \"data/gait2d/referenceCoordinates.sto\"\n",
    "intervals = 100001\n",
    "intervals = 3\n",
    "scheme = \"trapezoidal\"\n",
    "scheme = \"midpoint\"\n",
    "duration = { min = 0.1, max = 2 }\n",
    "end = [\"q\", \"q_dot\"]\nstart = [\"q_dot\", \"q\"]\n",
    "library = \"soleus\"\n",
    "model = { pec = \"parallel_to_cc\" }\n",
    "l_opt = 0\n",
    "fibers = [\"muscle1\"]\n",
    "coordinates = true\n",
    "q = [1, 0]\n",
    "\"*_e\" = 0.5\n",
    "type = \"file\"\nfile = \"models/pendulum.toml\"\n",
    "max_iter = 0\n",
    "[resimulation]\n",
    "max_coordinate_error = 0\n",
    "max_speed_error = nan\n",
    "max_fiber_length_error = -1\n",
    "max_activation_error = 1e-300\n",
    "\u{00e9}",
    "\0",
];

#[derive(Clone, Debug)]
enum Op {
    Delete(usize, usize),
    Insert(usize, usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    Truncate(usize),
    ReplaceNumber(usize, usize),
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        (any::<usize>(), 1usize..40).prop_map(|(a, n)| Op::Delete(a, n)),
        (any::<usize>(), 0..FRAGMENTS.len()).prop_map(|(a, f)| Op::Insert(a, f)),
        any::<usize>().prop_map(Op::DuplicateLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Op::SwapLines(a, b)),
        any::<usize>().prop_map(Op::Truncate),
        (any::<usize>(), 0usize..8).prop_map(|(a, v)| Op::ReplaceNumber(a, v)),
    ]
}

fn apply(text: &str, ops: &[Op]) -> Vec<u8> {
    let mut s: Vec<u8> = text.as_bytes().to_vec();
    for o in ops {
        let n = s.len().max(1);
        match *o {
            Op::Delete(a, k) => {
                let a = a % n;
                let b = (a + k).min(s.len());
                if a < b {
                    s.drain(a..b);
                }
            }
            Op::Insert(a, f) => {
                let a = a % (s.len() + 1);
                let frag = FRAGMENTS[f].as_bytes();
                s.splice(a..a, frag.iter().copied());
            }
            Op::DuplicateLine(a)
            | Op::SwapLines(a, _)
            | Op::Truncate(a)
            | Op::ReplaceNumber(a, _)
                if s.is_empty() =>
            {
                let _ = a;
            }
            Op::DuplicateLine(a) => {
                let t = String::from_utf8_lossy(&s).into_owned();
                let mut lines: Vec<&str> = t.lines().collect();
                if !lines.is_empty() {
                    let i = a % lines.len();
                    lines.insert(i, lines[i]);
                }
                s = (lines.join("\n") + "\n").into_bytes();
            }
            Op::SwapLines(a, b) => {
                let t = String::from_utf8_lossy(&s).into_owned();
                let mut lines: Vec<&str> = t.lines().collect();
                if !lines.is_empty() {
                    let (i, j) = (a % lines.len(), b % lines.len());
                    lines.swap(i, j);
                }
                s = (lines.join("\n") + "\n").into_bytes();
            }
            Op::Truncate(a) => s.truncate(a % n),
            Op::ReplaceNumber(a, v) => {
                let values = ["nan", "-1", "0", "1e308", "-1e-308", "inf", "1.5", "7"];
                let t = String::from_utf8_lossy(&s).into_owned();
                let starts: Vec<usize> = t
                    .char_indices()
                    .filter(|(i, c)| {
                        c.is_ascii_digit()
                            && (*i == 0 || !t.as_bytes()[i - 1].is_ascii_alphanumeric())
                    })
                    .map(|(i, _)| i)
                    .collect();
                if !starts.is_empty() {
                    let i = starts[a % starts.len()];
                    let end = t[i..]
                        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e'))
                        .map_or(t.len(), |e| i + e);
                    let mut u = t.clone();
                    u.replace_range(i..end, values[v]);
                    s = u.into_bytes();
                }
            }
        }
    }
    s
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(data in proptest::collection::vec(any::<u8>(), 0..400)) {
        hilltop_problem::fuzz_one(&data, &problems());
    }

    #[test]
    fn mutated_examples_never_panic(which in 0usize..2, ops in proptest::collection::vec(op(), 1..6)) {
        let text = &examples()[which];
        let data = apply(text, &ops);
        hilltop_problem::fuzz_one(&data, &problems());
    }
}

#[test]
fn unmutated_examples_load() {
    for t in examples() {
        assert!(hilltop_problem::fuzz_one(t.as_bytes(), &problems()));
    }
}

/// The long fuzz run of the module doc: every example problem, mutated, for
/// `HILLTOP_FUZZ_SECONDS` seconds (unset: returns at once).
#[test]
fn long_fuzz_run() {
    use proptest::test_runner::{Config, TestRunner};
    let Some(secs) = std::env::var("HILLTOP_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
    else {
        return;
    };
    let mut seeds: Vec<String> = std::fs::read_dir(problems())
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter_map(|p| std::fs::read_to_string(p).ok())
        .filter(|t| hilltop_problem::fuzz_one(t.as_bytes(), &problems()))
        .collect();
    seeds.sort();
    let n_seeds = seeds.len();
    assert!(n_seeds >= 2, "expected the example problems in problems/");
    let start = std::time::Instant::now();
    let (mut cases, mut loaded, mut batches) = (0u64, 0u64, 0u64);
    let loaded_count = std::cell::Cell::new(0u64);
    while start.elapsed().as_secs_f64() < secs {
        let mut runner = TestRunner::new(Config {
            cases: 200,
            failure_persistence: None,
            ..Config::default()
        });
        let strategy = (
            0..n_seeds,
            proptest::collection::vec(op(), 1..8),
            proptest::collection::vec(any::<u8>(), 0..200),
            0u8..8,
        );
        // One case in eight is random bytes, the rest mutated examples.
        let result = runner.run(&strategy, |(which, ops, bytes, kind)| {
            let data = if kind == 0 {
                bytes
            } else {
                apply(&seeds[which], &ops)
            };
            if hilltop_problem::fuzz_one(&data, &problems()) {
                loaded_count.set(loaded_count.get() + 1);
            }
            Ok(())
        });
        if let Err(e) = result {
            panic!("the loader panicked after {cases} cases: {e}");
        }
        cases += 200;
        batches += 1;
        loaded = loaded_count.get();
    }
    println!(
        "long_fuzz_run: {cases} cases in {batches} batches over {:.0} s ({n_seeds} seed problems), {loaded} loaded, 0 panics",
        start.elapsed().as_secs_f64()
    );
}
