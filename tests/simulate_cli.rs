//! `hilltop simulate` on the pendulum (problems/pendulum.toml): constant excitations against the
//! closed form of Eq. 11, Dopri5 vs Radau5, a `--from-solution` round trip, bad inputs.

use std::path::{Path, PathBuf};

mod common;
use common::{hilltop, root, solve_quiet};

use serde_json::Value;

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Columns of a CSV written by hilltop (header row, then numbers).
fn csv_column(path: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = head
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("no column {name} in {head:?}"));
    lines
        .map(|l| l.split(',').nth(i).unwrap().parse().unwrap())
        .collect()
}

/// problems/pendulum.toml with another scheme, its model file by absolute path.
fn pendulum_variant(dir: &Path, scheme: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("problems/pendulum.toml"))
        .unwrap()
        .replace(
            "file = \"models/",
            &format!("file = \"{}/problems/models/", root().display()),
        )
        .replace(
            "scheme = \"backward_euler\"",
            &format!("scheme = \"{scheme}\""),
        );
    let p = dir.join("pendulum.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Constant excitations from the problem's start state (q = 0, q_dot = 0, a = 0.01, fibers at
/// equilibrium): activation follows the closed form of Eq. 11 for constant u,
/// `a(t) = u + (a0 - u) exp(-(c1 u + c2) t)` with `c2 = 1/tau2`, `c1 = 1/tau1 - c2` (Eqs. 12-13)
/// and Umberger's `tau1 = 0.080 - 0.050 FT`, `tau2 = 0.095 - 0.060 FT` (Eqs. 14-15; FT = 0.5 and
/// 0.3 in problems/models/pendulum.toml). Dopri5 and Radau5 agree on the final state.
#[test]
fn constant_excitation_matches_the_closed_form_and_both_integrators_agree() {
    let dir = tempfile::tempdir().unwrap();
    let controls = dir.path().join("u.csv");
    std::fs::write(
        &controls,
        "time,muscle1_e,/forceset/muscle2\n0,0.5,0.2\n0.3,0.5,0.2\n",
    )
    .unwrap();
    let problem = root().join("problems/pendulum.toml");
    let mut finals = Vec::new();
    for method in ["radau5", "dopri5"] {
        let out = dir.path().join(method);
        let (code, stdout, err) = hilltop(
            &[
                "simulate",
                problem.to_str().unwrap(),
                "--controls",
                controls.to_str().unwrap(),
                "--integrator",
                method,
                "--rtol",
                "1e-10",
                "--atol",
                "1e-12",
                "-o",
                out.to_str().unwrap(),
            ],
            dir.path(),
        );
        assert_eq!(code, 0, "{stdout}{err}");
        for f in [
            "states.sto",
            "states.csv",
            "muscles.sto",
            "muscles.csv",
            "coordinates.svg",
            "activations.svg",
            "muscle_forces.svg",
            "summary.json",
        ] {
            assert!(out.join(f).is_file(), "{method}: {f} missing");
        }
        let s = json(&out.join("summary.json"));
        assert_eq!(s["status"], "success");
        assert_eq!(s["integrator"], method);
        assert_eq!(s["rtol"], 1e-10);
        assert_eq!(s["t_end"], 0.3);
        assert_eq!(s["output_times"], 501);
        assert!(s["stats"]["steps"].as_u64().unwrap() > 0);
        assert!(
            s["stats"]["rhs_evaluations"].as_u64().unwrap() > s["stats"]["steps"].as_u64().unwrap()
        );
        assert_eq!(s["control_columns"]["muscle2_e"], "/forceset/muscle2");
        let init = s["initial_state"].as_array().unwrap();
        let src = |n: &str| {
            init.iter()
                .find(|v| v["state"] == n)
                .map(|v| v["source"].as_str().unwrap().to_string())
                .unwrap()
        };
        assert_eq!(src("q"), "start");
        assert_eq!(src("muscle1_a"), "start");
        assert_eq!(src("muscle1_l"), "fiber_equilibrium");

        let t = csv_column(&out.join("states.csv"), "time");
        for (m, u, ft) in [("muscle1", 0.5, 0.5), ("muscle2", 0.2, 0.3)] {
            let (tau1, tau2) = (0.080 - 0.050 * ft, 0.095 - 0.060 * ft);
            let (c2, c1) = (1.0 / tau2, 1.0 / tau1 - 1.0 / tau2);
            let a = csv_column(&out.join("states.csv"), &format!("{m}_a"));
            let e = csv_column(&out.join("muscles.csv"), &format!("{m}_excitation"));
            let mut worst = 0.0f64;
            for ((&t, &a), &e) in t.iter().zip(&a).zip(&e) {
                let exact = u + (0.01 - u) * (-(c1 * u + c2) * t).exp();
                worst = worst.max((a - exact).abs());
                assert_eq!(e, u);
            }
            assert!(worst < 1e-8, "{method} {m}: activation error {worst:e}");
        }
        // the stronger flexor (F_o 0.04 m moment arm, e = 0.5) lifts the pendulum
        let q = csv_column(&out.join("states.csv"), "q");
        assert!(q[q.len() - 1] > 0.05, "{q:?}");
        let f = csv_column(&out.join("muscles.csv"), "muscle1_muscle_force");
        assert!(f.iter().all(|&f| f > 0.0));
        finals.push(
            ["q", "q_dot", "muscle1_l", "muscle2_l"]
                .map(|n| *csv_column(&out.join("states.csv"), n).last().unwrap()),
        );
    }
    for i in 0..4 {
        assert!(
            (finals[0][i] - finals[1][i]).abs() < 1e-6,
            "radau5 {:?} vs dopri5 {:?}",
            finals[0],
            finals[1]
        );
    }
}

/// Solve (midpoint, N = 50), then simulate from the solution: the deviation from the
/// collocation states is small (the transcription error, < 1e-3 rad) and equal to the one
/// `hilltop solve` reports in its summary's `resimulation` object (same integrator and
/// tolerances, same nodes).
#[test]
fn from_solution_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let problem = pendulum_variant(dir.path(), "midpoint");
    let sol = dir.path().join("sol");
    let (_, s) = solve_quiet(&problem, &sol, dir.path());
    let re = &s["resimulation"];
    assert_eq!(re["status"], "within_thresholds", "{re}");
    assert_eq!(re["integrator"], "radau5");
    assert_eq!(re["controls"], "zero_order_hold");
    assert_eq!(re["nodes_compared"], 51);
    let solve_q = re["deviation"]["q"]["max"].as_f64().unwrap();
    assert!(solve_q > 0.0 && solve_q < 1e-3, "{re}");
    assert!(re["deviation"]["muscle1_l"]["rms"].as_f64().unwrap() < 1e-3);

    let simout = dir.path().join("sim");
    let (code, out, err) = hilltop(
        &[
            "simulate",
            problem.to_str().unwrap(),
            "--from-solution",
            sol.to_str().unwrap(),
            "--rtol",
            "1e-8",
            "--atol",
            "1e-8",
            "-o",
            simout.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{out}{err}");
    let s = json(&simout.join("summary.json"));
    assert_eq!(s["status"], "success");
    assert_eq!(s["interpolation"], "zero_order_hold");
    assert_eq!(s["output_times"], 51);
    let dev = &s["deviation_from_solution"];
    let sim_q = dev["q"]["max"].as_f64().unwrap();
    assert!(
        (sim_q - solve_q).abs() < 1e-9,
        "simulate {sim_q:e} vs solve's check {solve_q:e}"
    );
    // first row is the solution's first node exactly
    let q = csv_column(&simout.join("states.csv"), "q");
    let l = csv_column(&simout.join("states.csv"), "muscle2_l");
    let text = std::fs::read_to_string(sol.join("solution.csv")).unwrap();
    let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let first: Vec<f64> = text
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let li = head.iter().position(|h| *h == "muscle2_l").unwrap();
    assert_eq!((q[0], l[0]), (0.0, first[li]));
}

/// Bad inputs: exit code 3 and a message naming the file, the column or row and what was
/// expected; no outputs claimed.
#[test]
fn bad_inputs_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let problem = root().join("problems/pendulum.toml");
    let cases: [(&str, &str, &[&str]); 5] = [
        (
            "missing.csv",
            "time,muscle1_e\n0,0.2\n0.1,0.3\n",
            &[
                "missing.csv",
                "no column for `muscle2_e` (or `/forceset/muscle2`)",
                "columns found: muscle1_e",
            ],
        ),
        (
            "order.csv",
            "time,muscle1_e,muscle2_e\n0,0.2,0.2\n0.2,0.3,0.3\n0.1,0.3,0.3\n",
            &[
                "order.csv:4:1",
                "time 0.1 does not increase (previous 0.2)",
                "strictly increasing",
            ],
        ),
        (
            "nan.csv",
            "time,muscle1_e,muscle2_e\n0,0.2,0.2\n0.1,NaN,0.3\n",
            &[
                "nan.csv:3:1",
                "column `muscle1_e` is NaN; expected finite numbers",
            ],
        ),
        (
            "range.csv",
            "time,muscle1_e,muscle2_e\n0,0.2,0.2\n0.1,0.2,1.5\n",
            &[
                "range.csv",
                "column `muscle2_e` (excitation of muscle `muscle2`) is 1.5 at t = 0.1 s",
                "[0, 1]",
            ],
        ),
        (
            "notime.csv",
            "t,muscle1_e,muscle2_e\n0,0.2,0.2\n",
            &["notime.csv", "no `time` column"],
        ),
    ];
    for (name, text, expect) in cases {
        let f = dir.path().join(name);
        std::fs::write(&f, text).unwrap();
        let out = dir.path().join(format!("out_{name}"));
        let (code, stdout, err) = hilltop(
            &[
                "simulate",
                problem.to_str().unwrap(),
                "--controls",
                f.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ],
            dir.path(),
        );
        assert_eq!(code, 3, "{name}: {stdout}{err}");
        for e in expect {
            assert!(err.contains(e), "{name}: expected `{e}` in {err}");
        }
        assert!(!out.exists(), "{name}: no outputs on bad input");
    }
    // a directory that is no solution
    let (code, _, err) = hilltop(
        &[
            "simulate",
            problem.to_str().unwrap(),
            "--from-solution",
            dir.path().to_str().unwrap(),
        ],
        dir.path(),
    );
    assert_eq!(code, 3, "{err}");
    assert_eq!(
        err.lines().next().unwrap(),
        format!(
            "error: {}: cannot read the solution: no such file; expected a `hilltop solve` \
             output directory",
            dir.path().join("solution.sto").display()
        )
    );
    // neither source: a usage error
    let (code, _, err) = hilltop(&["simulate", problem.to_str().unwrap()], dir.path());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--controls"), "{err}");
    // an end time before the start
    let f = dir.path().join("missing.csv");
    std::fs::write(&f, "time,muscle1_e,muscle2_e\n0,0.2,0.2\n0.1,0.3,0.3\n").unwrap();
    let (code, _, err) = hilltop(
        &[
            "simulate",
            problem.to_str().unwrap(),
            "--controls",
            f.to_str().unwrap(),
            "--t-end=-1",
        ],
        dir.path(),
    );
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("--t-end -1 is not after the start time 0"),
        "{err}"
    );
}

/// Tolerances and the output interval must be finite and > 0: refused on the command line
/// (exit 2, naming the flag), not accepted and failing later (issue 13, finding 7).
#[test]
fn non_positive_tolerances_are_refused_on_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let problem = root().join("problems/pendulum.toml");
    for (flag, value) in [("--atol", "0"), ("--rtol", "-1e-6"), ("--dt", "inf")] {
        let arg = format!("{flag}={value}");
        let (code, _, err) = hilltop(&["simulate", problem.to_str().unwrap(), &arg], dir.path());
        assert_eq!(code, 2, "{arg}: {err}");
        assert!(
            err.contains(flag) && err.contains("not a finite number > 0"),
            "{arg}: {err}"
        );
    }
}

/// Issue 13, item 9: `simulate --from-solution` warns when the solution it reads is not
/// converged (its `hilltop_status` header, here `failed` after one SQP iteration) and records
/// the status in summary.json; from a converged solution there is no warning.
#[test]
fn from_unconverged_solution_warns() {
    let dir = tempfile::tempdir().unwrap();
    let problem = pendulum_variant(dir.path(), "backward_euler");
    let text = std::fs::read_to_string(&problem).unwrap();
    let failed = dir.path().join("failed.toml");
    std::fs::write(&failed, format!("{text}\n[solver]\nmax_iter = 1\n")).unwrap();
    for (file, status) in [(&failed, "failed"), (&problem, "converged")] {
        let sol = dir.path().join(format!("sol_{status}"));
        let (code, out, err) = hilltop(
            &[
                "solve",
                file.to_str().unwrap(),
                "-q",
                "-o",
                sol.to_str().unwrap(),
            ],
            dir.path(),
        );
        assert_eq!(code, if status == "failed" { 4 } else { 0 }, "{out}{err}");
        let sim = dir.path().join(format!("sim_{status}"));
        let (code, out, err) = hilltop(
            &[
                "simulate",
                problem.to_str().unwrap(),
                "--from-solution",
                sol.to_str().unwrap(),
                "-o",
                sim.to_str().unwrap(),
            ],
            dir.path(),
        );
        // the iterate after one SQP iteration is not even consistent: its simulation stops at
        // t = 0 (exit 4, outputs written), which is why the warning matters
        assert_eq!(code, if status == "failed" { 4 } else { 0 }, "{out}{err}");
        let s = json(&sim.join("summary.json"));
        assert_eq!(s["source_status"], status);
        let warning = format!(
            "WARNING: the source solution {} is marked `failed`, not `converged`: its controls are the solver's last iterate, not an optimum\n",
            sol.join("solution.sto").display()
        );
        if status == "failed" {
            assert!(err.starts_with(&warning), "{err}");
        } else {
            assert!(!err.contains("WARNING"), "{err}");
        }
    }
}
