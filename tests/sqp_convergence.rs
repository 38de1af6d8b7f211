//! Issue 15: local convergence of the SQP is superlinear (exact curvature in the convex QP),
//! and the plain linear guess a user writes first (fiber lengths 1.0, no fiber-equilibrium
//! guess) reaches the same optimum as the file's equilibrium guess.

mod common;
use common::root;

use hilltop_collocation::{Scheme, Transcription};
use hilltop_problem::solve::{RunOptions, run_stages};
use hilltop_problem::{Problem, Stage, load};
use hilltop_sqp::SqpStatus;

fn problem(name: &str) -> Problem {
    load(&root().join(format!("problems/{name}.toml"))).unwrap()
}

/// The last KKT-error ratios `e_{k+1} / e_k` of a converged solve from the file fall well below
/// the 0.5 of a linearly converging method (reference: the definition of superlinear
/// convergence, ratios -> 0): over the last three iterations the geometric mean ratio is below
/// 0.1, and so is the final ratio. (One ratio of the three may be ~1: seen on arm26_reach, where
/// the multipliers lag one iteration behind an active-set change, 2.06e-6 -> 2.08e-6 -> 2.2e-8.)
#[test]
fn pendulum_and_arm26_converge_superlinearly() {
    for name in ["pendulum", "arm26_reach"] {
        let r = run_stages(&problem(name), None, &RunOptions::default()).unwrap();
        let s = r.last();
        assert_eq!(s.status, SqpStatus::Converged, "{name}");
        let e = &s.kkt_history;
        assert!(e.len() >= 4, "{name}: {e:?}");
        let k = e.len() - 1;
        let mean = (e[k] / e[k - 3]).powf(1.0 / 3.0);
        let last = e[k] / e[k - 1];
        println!(
            "{name}: last KKT errors {:?}, mean ratio {mean:.2e}, last ratio {last:.2e}",
            &e[k - 3..]
        );
        assert!(
            mean < 0.1,
            "{name}: mean ratio {mean} over {:?}",
            &e[k - 3..]
        );
        assert!(last < 0.1, "{name}: last ratio {last}");
    }
}

/// `name` at N = 50 in every scheme from the plain linear guess (`fibers = "equilibrium"`
/// removed: fiber lengths 1.0): converged, objective within 1e-6 relative of the solve from the
/// file's guess (reference: that solve, itself cross-checked with IPOPT in
/// tests/ipopt_crosscheck.rs; the pendulum's backward Euler / midpoint optima 0.0073576158 /
/// 0.0066436031 are IPOPT's at tol 1e-11).
fn plain_guess_reaches_the_same_optimum(name: &str) {
    let text = std::fs::read_to_string(root().join(format!("problems/{name}.toml"))).unwrap();
    let plain_text = text.replace("fibers = \"equilibrium\"", "");
    assert_ne!(plain_text, text, "the file sets the equilibrium guess");
    for scheme in [Scheme::BackwardEuler, Scheme::Midpoint, Scheme::Trapezoidal] {
        let mut runs = Vec::new();
        for t in [&text, &plain_text] {
            let mut p =
                hilltop_problem::from_text(t, &format!("{name}.toml"), &root().join("problems"))
                    .unwrap();
            let settings = p.stages[0].settings.clone();
            p.stages = vec![Stage {
                transcription: Transcription::new(scheme, 50),
                settings,
            }];
            let r = run_stages(&p, None, &RunOptions::default()).unwrap();
            let s = r.last();
            assert_eq!(
                s.status,
                SqpStatus::Converged,
                "{name} {scheme:?}: {}",
                s.diagnostics.message
            );
            runs.push((s.objective, s.stats.iterations));
        }
        let rel = (runs[1].0 - runs[0].0).abs() / runs[0].0;
        println!(
            "{name} {scheme:?}: file guess {} its, plain guess {} its, objective rel diff {rel:.1e}",
            runs[0].1, runs[1].1
        );
        assert!(
            rel < 1e-6,
            "{name} {scheme:?}: {} vs {}",
            runs[1].0,
            runs[0].0
        );
        if name == "pendulum" {
            let published = match scheme {
                Scheme::BackwardEuler => Some(0.007_357_615_8),
                Scheme::Midpoint => Some(0.006_643_603_1),
                _ => None,
            };
            if let Some(f) = published {
                let rel = (runs[1].0 - f).abs() / f;
                assert!(rel < 1e-6, "{scheme:?}: {} vs IPOPT's {f}", runs[1].0);
            }
        }
    }
}

#[test]
fn hanging_mass_from_the_plain_guess_reaches_the_same_optimum() {
    plain_guess_reaches_the_same_optimum("hanging_mass");
}

/// Issue 15: from fiber lengths 1.0 the pendulum's first QPs are inconsistent (muscle 1's
/// tendon is stretched 9 %, muscle 2's slack); the interior step keeps the fibers off their
/// bounds (before it: 0 of 9 cases converged, stuck at a slack-tendon stationary point of the
/// violation with muscle 2 at its 1.7 L_o bound).
#[test]
fn pendulum_from_the_plain_guess_reaches_the_same_optimum() {
    plain_guess_reaches_the_same_optimum("pendulum");
}
