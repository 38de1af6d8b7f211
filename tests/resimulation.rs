//! The re-simulation check of `hilltop solve` (issue 7): the optimal controls, interpolated as
//! the transcription treats them, integrated from the optimal initial state with Radau5
//! (rtol = atol = 1e-8), compared node by node with the collocation states.
//!
//! Reference behaviour: the collocation states are a consistent discretization of the same ODE,
//! so the deviation is the transcription's global error: O(h) for backward Euler, O(h^2) for
//! midpoint and trapezoidal. The test asserts that it is small and shrinks as N grows; the
//! figures are printed (`cargo test --test resimulation -- --nocapture`).

mod common;
use common::root;

use hilltop_collocation::{Scheme, Transcription};
use hilltop_problem::simulate::{ResimulationReport, resimulation_check, resimulation_settings};
use hilltop_problem::solve::{RunOptions, run_stages};
use hilltop_problem::{Problem, load};

/// `problems/pendulum.toml` (its guess puts the fibers at static equilibrium; from `l = 1`
/// hilltop-sqp stalls, see hilltop-collocation's `tests/solve.rs`).
fn pendulum() -> Problem {
    let p = load(&root().join("problems/pendulum.toml")).unwrap();
    assert!(p.guess.fiber_equilibrium);
    p
}

fn solve_and_check(p: &mut Problem, scheme: Scheme, n: usize) -> ResimulationReport {
    p.stages[0].transcription = Transcription::new(scheme, n);
    let r = run_stages(p, None, &RunOptions::default()).unwrap();
    assert!(
        r.success(p),
        "{scheme:?} N={n}: {:?} {}",
        r.last().status,
        r.last().diagnostics.message
    );
    let tr = &r.last().trajectories[0];
    resimulation_check(p, tr, scheme, &resimulation_settings())
}

/// Pendulum, every scheme, N = 50, 100, 200: the re-simulation reaches the end, the maximum
/// deviation of q shrinks strictly with N for each scheme, with at least the scheme's order
/// (ratio per doubling below 0.75 for backward Euler, 0.4 for the second-order schemes), and at
/// N = 200 it is below 0.015 rad (backward Euler) and 1e-4 rad (midpoint, trapezoidal).
#[test]
fn pendulum_resimulation_deviation_small_and_shrinking() {
    let mut p = pendulum();
    println!("scheme          N   q rms [rad]   q max [rad]   q_dot max [rad/s]   a max     l max");
    for (scheme, ratio, bound) in [
        (Scheme::BackwardEuler, 0.75, 0.015),
        (Scheme::Midpoint, 0.4, 1e-4),
        (Scheme::Trapezoidal, 0.4, 1e-4),
    ] {
        let mut prev = f64::INFINITY;
        for n in [50, 100, 200] {
            let rep = solve_and_check(&mut p, scheme, n);
            assert_eq!(rep.status, "success", "{scheme:?} N={n}: {}", rep.message);
            assert_eq!(rep.nodes_compared, n + 1);
            assert_eq!(rep.integrator, "radau5");
            let d = |s: &str| rep.deviation[s];
            let amax = d("muscle1_a").max.max(d("muscle2_a").max);
            let lmax = d("muscle1_l").max.max(d("muscle2_l").max);
            println!(
                "{:<14} {n:>4}   {:.4e}    {:.4e}    {:.4e}          {:.3e} {:.3e}",
                scheme.name(),
                d("q").rms,
                d("q").max,
                d("q_dot").max,
                amax,
                lmax
            );
            let q = d("q").max;
            assert_eq!(rep.max_coordinate_deviation, q);
            assert!(d("q").rms <= q && q > 0.0);
            assert!(
                q < ratio * prev,
                "{scheme:?} N={n}: q deviation {q:e}, previous {prev:e}: expected a ratio below {ratio}"
            );
            prev = q;
        }
        assert!(
            prev < bound,
            "{scheme:?} N=200: q deviation {prev:e}, expected below {bound}"
        );
    }
}

/// A state the integrator cannot start from (zero activation: no CC force, no fiber velocity)
/// is an `error` status with the reason, not a panic or an abort.
#[test]
fn resimulation_problems_are_a_status() {
    let mut p = pendulum();
    p.stages[0].transcription = Transcription::new(Scheme::BackwardEuler, 20);
    p.stages[0].settings.max_iter = 2;
    let r = run_stages(&p, None, &RunOptions::default()).unwrap();
    let mut tr = r.last().trajectories[0].clone();
    let ia = tr
        .state_names
        .iter()
        .position(|s| s == "muscle1_a")
        .unwrap();
    tr.states[0][ia] = 0.0;
    let rep = resimulation_check(&p, &tr, Scheme::BackwardEuler, &resimulation_settings());
    assert_eq!(rep.status, "error");
    assert!(
        rep.message.contains("activation of muscle `muscle1`"),
        "{}",
        rep.message
    );
    // a trajectory missing a state names it
    let mut tr = r.last().trajectories[0].clone();
    tr.state_names[0] = "elbow".into();
    let rep = resimulation_check(&p, &tr, Scheme::BackwardEuler, &resimulation_settings());
    assert_eq!(rep.status, "error");
    assert!(rep.message.contains("no state `q`"), "{}", rep.message);
}

/// arm26_reach with midpoint at N = 25, 50, 100: the largest coordinate deviation (the elbow)
/// shrinks by more than 3x per doubling (second order: 0.20, 0.042, 0.010 rad measured) and is
/// below 0.02 rad at N = 100. Backward Euler is first order and open-loop re-simulation of the arm
/// amplifies its error (0.33 rad at N = 200, measured), so the arm is checked with midpoint.
#[test]
fn arm26_midpoint_resimulation_deviation_shrinks() {
    let mut p = load(&root().join("problems/arm26_reach.toml")).unwrap();
    let mut prev = f64::INFINITY;
    for n in [25, 50, 100] {
        p.stages[0].transcription = Transcription::new(Scheme::Midpoint, n);
        let r = run_stages(&p, None, &RunOptions::default()).unwrap();
        assert!(r.success(&p), "N={n}: {:?}", r.last().status);
        let rep = resimulation_check(
            &p,
            &r.last().trajectories[0],
            Scheme::Midpoint,
            &resimulation_settings(),
        );
        assert_eq!(rep.status, "success", "N={n}: {}", rep.message);
        let e = rep.deviation["r_elbow_flex"].max;
        let s = rep.deviation["r_shoulder_elev"].max;
        println!("arm26 midpoint N={n}: elbow max {e:.3e} rad, shoulder max {s:.3e} rad");
        assert_eq!(rep.max_coordinate_deviation, e.max(s));
        assert!(e.max(s) < prev / 3.0, "N={n}: {e:e} after {prev:e}");
        prev = e.max(s);
    }
    assert!(prev < 0.02, "N=100: {prev:e} rad");
}
