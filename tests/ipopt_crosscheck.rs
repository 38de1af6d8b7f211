//! Cross-check of Hilltop's optimum against an independent solver: IPOPT 3.11 (COIN-OR's
//! interior-point NLP solver, with MUMPS; Wächter & Biegler 2006), which shares no code with
//! hilltop-sqp. Both solve the identical NLP (the same `CollocationNlp`: functions, exact
//! derivatives, bounds, start point) of `problems/hanging_mass.toml` and
//! `problems/pendulum.toml`, each at N = 50 in the three schemes; Hilltop's SQP with the file's
//! settings as `hilltop solve` runs it (`run_stages`), IPOPT at tol 1e-10 (at 1e-6 IPOPT keeps
//! bound-active variables ~mu inside their bounds and its objective is biased upward, e.g.
//! 0.0073670 vs 0.0073576 on the pendulum). Both must find the same optimum: objectives within
//! 1e-6 relative, every state within 1e-4 at every node (states are O(1): m, rad, rad/s,
//! activations, normalized fiber lengths).
//!
//! Also IPOPT's second-order derivative checker on the same NLPs (the checker of the wrapper's
//! sign and triangle conventions on a collocation problem).
//!
//! Skipped with a printed line where IPOPT is not installed; `.ci/run` installs it and sets
//! `HILLTOP_REQUIRE_IPOPT=1`, where a missing IPOPT fails.

mod common;
use common::root;

use hilltop_collocation::{CollocationNlp, Scheme, Transcription};
use hilltop_ipopt::{DerivativeCheck, Ipopt, IpoptSettings, IpoptStatus, library_or_skip};
use hilltop_problem::solve::{RunOptions, run_stages, status_name};
use hilltop_problem::{Problem, Stage, build_guess, build_ocp, load};

/// `problems/<name>.toml` with its one stage replaced by `scheme` on `intervals` intervals (file
/// settings).
fn problem(name: &str, scheme: Scheme, intervals: usize) -> Problem {
    let mut p = load(&root().join(format!("problems/{name}.toml"))).unwrap();
    assert_eq!(p.stages.len(), 1, "{name}: one stage expected");
    let settings = p.stages[0].settings.clone();
    p.stages = vec![Stage {
        transcription: Transcription::new(scheme, intervals),
        settings,
    }];
    p
}

/// The NLP and start point `run_stages` builds for the (single) stage of `p`.
fn nlp_and_start(p: &Problem) -> (CollocationNlp, Vec<f64>) {
    let ocp = build_ocp(p);
    let start = build_guess(p, &ocp, None).unwrap();
    let nlp = CollocationNlp::new(&ocp, p.stages[0].transcription).unwrap();
    let x0 = nlp.initial_guess(&start).unwrap();
    (nlp, x0)
}

fn crosscheck(ipopt: &Ipopt, name: &str, scheme: Scheme) {
    let case = format!("{name} {} N = 50", scheme.name());
    let p = problem(name, scheme, 50);

    let r = run_stages(&p, None, &RunOptions::default()).unwrap();
    let h = r.last();
    let h_states = &h.trajectories[0].states;
    let h_log = format!(
        "Hilltop SQP: {} after {} iterations, objective {:.10e}, KKT {:?}",
        status_name(&h.status),
        h.stats.iterations,
        h.objective,
        h.kkt
    );

    let (mut nlp, x0) = nlp_and_start(&p);
    let s = IpoptSettings {
        tol: 1e-10,
        ..IpoptSettings::default()
    };
    let sol = ipopt.solve(&mut nlp, &x0, &s).unwrap();
    let i_log = format!(
        "IPOPT: {} after {} iterations, objective {:.10e}, last iterate {:?}",
        sol.status, sol.iterations, sol.objective, sol.last_iteration
    );
    let i_traj = nlp.trajectories(&sol.x);
    let i_states = &i_traj[0].states;
    eprintln!("{case}\n  {h_log}\n  {i_log}");

    assert!(h.status.is_success(), "{case}: {h_log}");
    assert_eq!(sol.status, IpoptStatus::SolveSucceeded, "{case}: {i_log}");

    let rel = (h.objective - sol.objective).abs() / sol.objective.abs();
    assert!(
        rel <= 1e-6,
        "{case}: objectives differ by {rel:.3e} relative\n  {h_log}\n  {i_log}"
    );

    assert_eq!(h_states.len(), i_states.len(), "{case}: node counts");
    let names = &i_traj[0].state_names;
    assert_eq!(&h.trajectories[0].state_names, names, "{case}: state names");
    let mut worst = (0.0_f64, 0, 0);
    for (k, (a, b)) in h_states.iter().zip(i_states).enumerate() {
        for (i, (u, v)) in a.iter().zip(b).enumerate() {
            let d = (u - v).abs();
            if d > worst.0 || d.is_nan() {
                worst = (d, k, i);
            }
        }
    }
    let (d, k, i) = worst;
    eprintln!(
        "  objective difference {rel:.2e} relative; largest state difference {d:.2e} ({} at node {k})",
        names[i]
    );
    assert!(
        d <= 1e-4,
        "{case}: state {} differs by {d:.3e} at node {k} (Hilltop {}, IPOPT {})\n  {h_log}\n  {i_log}",
        names[i],
        h_states[k][i],
        i_states[k][i]
    );
}

macro_rules! crosscheck_tests {
    ($($test:ident: $name:literal, $scheme:expr;)*) => {$(
        #[test]
        fn $test() {
            let Some(ipopt) = library_or_skip() else {
                return;
            };
            crosscheck(ipopt, $name, $scheme);
        }
    )*};
}

crosscheck_tests! {
    hanging_mass_backward_euler_same_optimum: "hanging_mass", Scheme::BackwardEuler;
    hanging_mass_midpoint_same_optimum: "hanging_mass", Scheme::Midpoint;
    hanging_mass_trapezoidal_same_optimum: "hanging_mass", Scheme::Trapezoidal;
    pendulum_backward_euler_same_optimum: "pendulum", Scheme::BackwardEuler;
    pendulum_midpoint_same_optimum: "pendulum", Scheme::Midpoint;
    pendulum_trapezoidal_same_optimum: "pendulum", Scheme::Trapezoidal;
}

/// IPOPT's checker (first and second order: objective, constraint Jacobian, objective and
/// every constraint Hessian by finite differences) at a random point inside the bounds near the
/// start point (its default `point_perturbation_radius`), in every scheme. On N = 10: the
/// second-order check costs about one Hessian evaluation per (variable, constraint) pair
/// (minutes at N = 50), and the conventions do not depend on the mesh.
#[test]
fn collocation_derivatives_pass_ipopts_second_order_checker() {
    let Some(ipopt) = library_or_skip() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    for name in ["hanging_mass", "pendulum"] {
        for scheme in Scheme::ALL {
            let p = problem(name, scheme, 10);
            let (mut nlp, x0) = nlp_and_start(&p);
            let log = dir.path().join(format!("{name}_{}.log", scheme.name()));
            let mut s = IpoptSettings {
                max_iter: 0,
                output_file: Some(log.clone()),
                ..IpoptSettings::default()
            };
            s.extra_str
                .insert("derivative_test".into(), "second-order".into());
            let sol = ipopt.solve(&mut nlp, &x0, &s).unwrap();
            assert_eq!(sol.status, IpoptStatus::MaximumIterationsExceeded);
            let text = std::fs::read_to_string(&log).unwrap();
            let d = DerivativeCheck::parse(&text);
            let head: String = text.lines().take(60).collect::<Vec<_>>().join("\n");
            assert!(
                d.first_order && d.second_order,
                "{name} {}: checker did not run\n{head}",
                scheme.name()
            );
            assert!(
                d.clean && d.errors == 0 && d.flagged.is_empty(),
                "{name} {}: {} errors, e.g.\n{}",
                scheme.name(),
                d.errors,
                d.flagged
                    .iter()
                    .take(20)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join("\n")
            );
        }
    }
}
