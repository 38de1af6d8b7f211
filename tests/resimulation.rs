//! The re-simulation check of `hilltop solve` (issue 7): the optimal controls, interpolated as
//! the transcription treats them, integrated from the optimal initial state with Radau5
//! (rtol = atol = 1e-8), compared node by node with the collocation states.
//!
//! Reference behaviour: the collocation states are a consistent discretization of the same ODE,
//! so the deviation is the transcription's global error: O(h) for backward Euler, O(h^2) for
//! midpoint and trapezoidal. The test asserts that it is small and shrinks as N grows; the
//! figures are printed (`cargo test --test resimulation -- --nocapture`).

mod common;
use common::{hilltop, root};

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
            assert_eq!(
                rep.status, "within_thresholds",
                "{scheme:?} N={n}: {}",
                rep.message
            );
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

/// arm26_reach (issue 13, finding 8): the file's optimum (backward Euler, then midpoint at
/// N = 50) starts at the resting activation 0.05 and re-simulates within the default thresholds;
/// its midpoint stage at N = 25, 50, 100 (each from the backward-Euler N = 50 optimum) shows the
/// largest coordinate deviation shrinking by more than 3x per doubling (second order; measured
/// 0.053, 0.016, 0.0048 rad at the elbow), while the backward-Euler optimum alone deviates
/// beyond the threshold (0.25 rad: open-loop, the arm amplifies its O(h) error).
#[test]
fn arm26_reach_resimulates_within_thresholds() {
    let mut p = load(&root().join("problems/arm26_reach.toml")).unwrap();
    assert_eq!(p.stages.len(), 2);
    assert_eq!(p.stages[1].transcription.scheme, Scheme::Midpoint);
    let mut prev = f64::INFINITY;
    for n in [25, 50, 100] {
        p.stages[1].transcription = Transcription::new(Scheme::Midpoint, n);
        let r = run_stages(&p, None, &RunOptions::default()).unwrap();
        assert!(r.success(&p), "N={n}: {:?}", r.last().status);
        let tr = &r.last().trajectories[0];
        for name in &tr.state_names {
            if name.ends_with("_a") {
                let i = tr.state_names.iter().position(|s| s == name).unwrap();
                assert!((tr.states[0][i] - 0.05).abs() < 1e-9, "{name} at t = 0");
            }
        }
        let rep = resimulation_check(&p, tr, Scheme::Midpoint, &resimulation_settings());
        let e = rep.deviation["r_elbow_flex"].max;
        let s = rep.deviation["r_shoulder_elev"].max;
        println!(
            "arm26 midpoint N={n}: {} elbow max {e:.3e} rad, shoulder max {s:.3e} rad",
            rep.status
        );
        assert_eq!(rep.max_coordinate_deviation, e.max(s));
        assert!(e.max(s) < prev / 3.0, "N={n}: {e:e} after {prev:e}");
        prev = e.max(s);
        if n >= 50 {
            assert_eq!(
                rep.status,
                "within_thresholds",
                "N={n}: {}",
                rep.verdict_line()
            );
        }
        // the backward-Euler stage's optimum deviates
        if n == 50 {
            let be = &r.stages[0];
            let rep = resimulation_check(
                &p,
                &be.trajectories[0],
                Scheme::BackwardEuler,
                &resimulation_settings(),
            );
            println!("arm26 backward Euler N=50: {}", rep.verdict_line());
            assert_eq!(rep.status, "deviates");
        }
    }
    assert!(prev < 0.01, "N=100: {prev:e} rad");
}

/// The kind threshold of a state by its name (hilltop-model's naming: `<coordinate>`,
/// `<coordinate>_dot`, `<muscle>_a`, `<muscle>_l`), written out independently of the library's
/// index-based classification.
fn threshold_by_name(p: &Problem, state: &str) -> f64 {
    let t = &p.resimulation;
    if state.ends_with("_dot") {
        t.max_speed_error
    } else if state.ends_with("_a") {
        t.max_activation_error
    } else if state.ends_with("_l") {
        t.max_fiber_length_error
    } else {
        t.max_coordinate_error
    }
}

/// The verdict (issue 13, finding 8): pendulum, backward Euler N = 50 (q off by 0.0456 rad at
/// most, docs/simulate.md): within the default thresholds; with `max_coordinate_error = 0.01`
/// or `max_activation_error = 1e-4` it deviates, and the states listed as beyond their
/// thresholds are exactly those whose maximum, recomputed from the deviation table and the
/// thresholds by name, exceeds it, furthest first.
#[test]
fn verdict_judges_each_state_kind_against_its_threshold() {
    let mut p = pendulum();
    let rep = solve_and_check(&mut p, Scheme::BackwardEuler, 50);
    assert_eq!(rep.status, "within_thresholds", "{}", rep.message);
    assert_eq!(rep.thresholds.max_coordinate_error, 0.05);
    for (name, d) in &rep.deviation {
        assert!(d.max <= threshold_by_name(&p, name), "{name}: {}", d.max);
    }
    let w = rep.worst.clone().unwrap();
    assert_eq!((w.state.as_str(), w.unit), ("q", "rad"));
    assert!((w.max - 0.0456).abs() < 5e-4, "{}", w.max);
    assert!(
        rep.verdict_line().starts_with("within thresholds (max 4.5"),
        "{}",
        rep.verdict_line()
    );
    assert!(rep.exceeded.is_empty());

    let r = run_stages(&p, None, &RunOptions::default()).unwrap();
    let tr = &r.last().trajectories[0];
    for (field, value) in [("coordinate", 0.01), ("activation", 1e-4)] {
        let mut q = p.clone();
        match field {
            "coordinate" => q.resimulation.max_coordinate_error = value,
            _ => q.resimulation.max_activation_error = value,
        }
        let rep = resimulation_check(&q, tr, Scheme::BackwardEuler, &resimulation_settings());
        assert_eq!(rep.status, "deviates", "{field}");
        let mut expected: Vec<(&String, f64)> = rep
            .deviation
            .iter()
            .filter(|(n, d)| d.max > threshold_by_name(&q, n))
            .map(|(n, d)| (n, d.max / threshold_by_name(&q, n)))
            .collect();
        expected.sort_by(|a, b| b.1.total_cmp(&a.1));
        let got: Vec<&String> = rep.exceeded.iter().map(|j| &j.state).collect();
        let want: Vec<&String> = expected.iter().map(|e| e.0).collect();
        assert_eq!(got, want, "{field}");
        assert!(!got.is_empty());
        if field == "coordinate" {
            assert_eq!(got, ["q"]);
            assert!(
                rep.verdict_line()
                    .starts_with("DEVIATES: 0.046 rad at q > 0.01 (max_coordinate_error)"),
                "{}",
                rep.verdict_line()
            );
        } else {
            assert!(got.iter().all(|s| s.ends_with("_a")), "{got:?}");
        }
    }
}

/// The CLI side of the verdict: a deviation is exit 0 with a `WARNING` on stderr, the verdict
/// line on the console and `deviates` in summary.json; within the thresholds there is no
/// warning. Set in the problem file: `[resimulation] max_coordinate_error`.
#[test]
fn solve_prints_the_verdict_and_warns_on_a_deviation() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("problems/pendulum.toml"))
        .unwrap()
        .replace(
            "models/pendulum.toml",
            &root()
                .join("problems/models/pendulum.toml")
                .display()
                .to_string(),
        );
    for (extra, deviates) in [
        ("", false),
        ("\n[resimulation]\nmax_coordinate_error = 0.01\n", true),
    ] {
        std::fs::write(dir.path().join("p.toml"), format!("{text}{extra}")).unwrap();
        let (code, out, err) = hilltop(&["solve", "p.toml", "-o", "out", "-q"], dir.path());
        assert_eq!(code, 0, "{out}{err}");
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("out/summary.json")).unwrap(),
        )
        .unwrap();
        let re = &summary["resimulation"];
        if deviates {
            assert!(
                out.contains(
                    "  re-simulation: DEVIATES: 0.046 rad at q > 0.01 (max_coordinate_error)\n"
                ),
                "{out}"
            );
            assert!(
                err.starts_with("WARNING: the re-simulation of the optimal controls deviates"),
                "{err}"
            );
            assert_eq!(re["status"], "deviates");
            assert_eq!(re["exceeded"][0]["state"], "q");
            assert_eq!(re["thresholds"]["max_coordinate_error"], 0.01);
        } else {
            assert!(
                out.contains(
                    "  re-simulation: within thresholds (max 4.557e-2 rad at q, threshold 0.05)\n"
                ),
                "{out}"
            );
            assert!(!err.contains("WARNING"), "{err}");
            assert_eq!(re["status"], "within_thresholds");
            assert_eq!(re["exceeded"].as_array().unwrap().len(), 0);
        }
    }
}
