//! Regression tests of the example problems: each solved from its file must reproduce the
//! committed reference solution in tests/reference/ (objective and per-state RMS difference;
//! provenance in tests/reference/SOURCE.md), and a warm start from a previous solution (`--guess`)
//! must converge in fewer SQP iterations than the cold start.

mod common;
use common::root;

use hilltop_problem::solve::{RunOptions, run_stages};
use hilltop_problem::sto::{DataTable, parse_table, read_trajectory, write_trajectory};
use hilltop_problem::{Problem, load};
use hilltop_sqp::SqpStatus;

/// The reference objective recorded in `tests/reference/<name>.json` (a copy of the reference
/// run's summary.json).
fn reference_objective(name: &str) -> f64 {
    let text =
        std::fs::read_to_string(root().join(format!("tests/reference/{name}.json"))).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["objective"]
        .as_f64()
        .expect("summary.json has an objective")
}

/// `problems/<name>.toml`, with every stage's iteration limit set to `max_iter` if given.
fn problem(name: &str, max_iter: Option<usize>) -> Problem {
    let mut p = load(&root().join(format!("problems/{name}.toml"))).unwrap();
    if let Some(it) = max_iter {
        for st in &mut p.stages {
            st.settings.max_iter = it;
        }
    }
    p
}

/// Solves `problems/<name>.toml` (from `guess` if given, else from the file's own guess) and
/// compares with the reference: objective to `obj_tol` relative, every state's RMS difference
/// over the nodes below `rms_tol` (states are O(1): radians, rad/s, activations, normalized
/// fiber lengths).
fn regression_from(
    name: &str,
    guess: Option<&DataTable>,
    max_iter: Option<usize>,
    obj_tol: f64,
    rms_tol: f64,
) {
    let p = problem(name, max_iter);
    let r = run_stages(&p, guess, &RunOptions::default()).unwrap();
    let s = r.last();
    assert!(
        matches!(s.status, SqpStatus::Converged | SqpStatus::Acceptable),
        "{name}: {:?}",
        s.status
    );
    let reference = reference_objective(name);
    let rel = (s.objective - reference).abs() / reference.abs();
    assert!(
        rel < obj_tol,
        "{name}: objective {} vs reference {reference} (rel {rel:.1e})",
        s.objective
    );
    let refr =
        read_trajectory(&reference_table(name), &p.labels).expect("a complete reference solution");
    let ours = &s.trajectories[0];
    assert_eq!(ours.time.len(), refr.time.len(), "{name}: mesh");
    for (i, state) in ours.state_names.iter().enumerate() {
        let j = refr.state_names.iter().position(|n| n == state).unwrap();
        let sq: f64 = ours
            .states
            .iter()
            .zip(&refr.states)
            .map(|(a, b)| (a[i] - b[j]).powi(2))
            .sum();
        let rms = (sq / ours.states.len() as f64).sqrt();
        assert!(rms < rms_tol, "{name} {state}: RMS difference {rms:.2e}");
    }
}

/// `tests/reference/<name>.sto` as a table.
fn reference_table(name: &str) -> DataTable {
    let text = std::fs::read_to_string(root().join(format!("tests/reference/{name}.sto"))).unwrap();
    parse_table(&text, false).unwrap()
}

fn regression(name: &str, obj_tol: f64, rms_tol: f64) {
    regression_from(name, None, None, obj_tol, rms_tol);
}

#[test]
fn hanging_mass_matches_its_reference() {
    regression("hanging_mass", 1e-6, 1e-5);
}

#[test]
fn pendulum_matches_its_reference() {
    regression("pendulum", 1e-6, 1e-5);
}

#[test]
fn arm26_reach_matches_its_reference() {
    regression("arm26_reach", 1e-6, 1e-4);
}

#[test]
fn gait2d_track_matches_its_reference() {
    regression("gait2d_track", 1e-6, 1e-4);
}

/// gait2d_predict from its file (26 SQP iterations, 17 s in the dev profile, converged). Speeds
/// reach 15 rad/s, so states are compared to 1e-3 RMS.
#[test]
fn gait2d_predict_matches_its_reference() {
    regression("gait2d_predict", 1e-6, 1e-3);
}

#[test]
fn warm_start_from_a_previous_solution_converges_faster() {
    for name in ["pendulum", "arm26_reach"] {
        let p = load(&root().join(format!("problems/{name}.toml"))).unwrap();
        let cold = run_stages(&p, None, &RunOptions::default()).unwrap();
        let c = cold.last();
        // the solution as `hilltop solve` writes it, read back as `--guess` does
        let sto = write_trajectory(
            &p.name,
            &c.trajectories[0],
            &p.labels,
            c.transcription.scheme,
            "converged",
        );
        let guess = parse_table(&sto, false).unwrap();
        let warm = run_stages(&p, Some(&guess), &RunOptions::default()).unwrap();
        let w = warm.last();
        assert!(
            matches!(w.status, SqpStatus::Converged | SqpStatus::Acceptable),
            "{name}: {:?}",
            w.status
        );
        // all stages (arm26_reach runs backward Euler, then midpoint)
        let total = |r: &hilltop_problem::solve::RunResult| -> usize {
            r.stages.iter().map(|s| s.stats.iterations).sum()
        };
        let (ci, wi) = (total(&cold), total(&warm));
        println!("{name}: cold {ci} iterations, warm {wi} iterations");
        assert!(ci > wi, "{name}: warm {wi} vs cold {ci} iterations");
        let rel = (w.objective - c.objective).abs() / c.objective;
        assert!(
            rel < 1e-5,
            "{name}: warm objective {} vs {}",
            w.objective,
            c.objective
        );
    }
}
