//! `hilltop check` and `hilltop solve` on the example problems: outputs, exit codes, failure
//! and Ctrl-C handling, equality with hilltop-collocation's built-in problems.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

mod common;
use common::{hilltop, root};

use hilltop_collocation::models::{HangingMass, Pendulum};
use hilltop_collocation::{Scheme, Transcription};
use hilltop_problem::solve::{RunOptions, run_stages};
use hilltop_problem::sto::{parse_table, read_trajectory};
use hilltop_problem::{build_guess, build_ocp, load};

/// A copy of an example problem next to the real `models/` folder, with some lines replaced.
fn variant(dir: &Path, example: &str, edits: &[(&str, &str)], extra: &str) -> PathBuf {
    let mut text = std::fs::read_to_string(root().join("problems").join(example)).unwrap();
    for (a, b) in edits {
        assert!(text.contains(a), "{a}");
        text = text.replace(a, b);
    }
    text.push_str(extra);
    // resolve `models/...` against the repository's problems folder
    text = text.replace(
        "file = \"models/",
        &format!("file = \"{}/problems/models/", root().display()),
    );
    let p = dir.join(example);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn check_runs_on_every_example() {
    for ex in ["hanging_mass.toml", "pendulum.toml"] {
        let (code, out, err) = hilltop(&["check", &format!("problems/{ex}")], &root());
        assert_eq!(code, 0, "{err}");
        assert!(out.contains("is valid"), "{out}");
        // sizes of the issue-4 problems at N = 50, backward Euler: (N + 1) nx + N nu variables,
        // N nx dynamics rows plus the equilibrium rows
        let (nx, nu, eq) = if ex.starts_with("hanging") {
            (4, 1, 2)
        } else {
            (6, 2, 2)
        };
        let line = out.lines().find(|l| l.starts_with("stage 1/1")).unwrap();
        assert!(
            line.contains(&format!(
                "{} variables, {} constraints",
                51 * nx + 50 * nu,
                50 * nx + eq
            )),
            "{line}"
        );
    }
}

/// `check` lists every state and control name (issue 13, item 9: it stopped at 12), e.g. all 54
/// states of gait2d (9 coordinates, 9 speeds, 18 activations, 18 fiber lengths).
#[test]
fn check_lists_every_variable_name() {
    let (code, out, err) = hilltop(&["check", "problems/gait2d_track.toml"], &root());
    assert_eq!(code, 0, "{err}");
    let line = out.lines().find(|l| l.starts_with("variables")).unwrap();
    assert!(line.starts_with("variables   54 states ("), "{line}");
    for name in [
        "pelvis_tx",
        "ankle_angle_l_dot",
        "tib_ant_l_a",
        "tib_ant_l_l",
        "tib_ant_l_e",
    ] {
        assert!(line.contains(name), "{name} missing: {line}");
    }
    assert!(!line.contains("in all"), "{line}");
}

/// Loads `file` with `[model] dynamics = "builtin"` (hilltop-collocation's hand-written model).
fn load_builtin(file: &str) -> hilltop_problem::Problem {
    let dir = tempfile::tempdir().unwrap();
    let name = Path::new(file)
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    let path = variant(
        dir.path(),
        &name,
        &[("[model]\n", "[model]\ndynamics = \"builtin\"\n")],
        "",
    );
    load(&path).unwrap()
}

#[test]
fn problem_files_are_exactly_the_builtin_problems() {
    // With `dynamics = "builtin"` the problem file is hilltop-collocation's built-in problem:
    // same transcription, guess and settings give the same SQP iterates, so the objective after
    // a few iterations is bitwise equal to the built-in problem solved directly.
    let settings = hilltop_sqp::SqpSettings {
        max_iter: 4,
        ..Default::default()
    };
    for (file, builtin) in [
        ("problems/hanging_mass.toml", {
            let hm = HangingMass::default();
            let ocp = hm.problem().unwrap();
            let g = hm.guess_equilibrium(&ocp, 101).unwrap();
            (ocp, g)
        }),
        ("problems/pendulum.toml", {
            let pe = Pendulum::default();
            let ocp = pe.problem().unwrap();
            let g = pe.guess_equilibrium(&ocp, 101).unwrap();
            (ocp, g)
        }),
    ] {
        let mut p = load_builtin(file);
        for scheme in Scheme::ALL {
            let tr = Transcription::new(scheme, 12);
            p.stages[0].transcription = tr;
            p.stages[0].settings = settings.clone();
            let ours = run_stages(&p, None, &RunOptions::default()).unwrap();
            let theirs = hilltop_collocation::solve(
                &builtin.0,
                tr,
                std::slice::from_ref(&builtin.1),
                settings.clone(),
            )
            .unwrap();
            let o = ours.last();
            assert_eq!(
                o.stats.iterations, theirs.stats.iterations,
                "{file} {scheme:?}"
            );
            assert_eq!(
                o.objective.to_bits(),
                theirs.objective.to_bits(),
                "{file} {scheme:?}"
            );
            assert_eq!(o.trajectories[0].states, theirs.trajectories[0].states);
            // the objective breakdown is the single effort goal
            assert_eq!(o.breakdown.len(), 1);
            assert_eq!(o.breakdown[0].0, "effort");
            assert!((o.breakdown[0].1 - o.objective).abs() <= 1e-15 * o.objective.abs());
        }
    }
}

#[test]
fn hilltop_body_and_builtin_dynamics_give_the_same_optimum() {
    // Issue 5: the hanging mass and the pendulum solved both ways, through hilltop-model's
    // pieces (hilltop-body RNEA and paths, the default) and through hilltop-collocation's
    // hand-written equations of motion. Two independent implementations of the same
    // equations: the converged optima agree to the solver tolerance.
    for file in ["problems/hanging_mass.toml", "problems/pendulum.toml"] {
        let mut a = load(&root().join(file)).unwrap();
        let mut b = load_builtin(file);
        assert!(a.backend.starts_with("hilltop-model"), "{}", a.backend);
        assert!(b.backend.contains("built-in"), "{}", b.backend);
        for scheme in Scheme::ALL {
            let tr = Transcription::new(scheme, 20);
            a.stages[0].transcription = tr;
            b.stages[0].transcription = tr;
            let ra = run_stages(&a, None, &RunOptions::default()).unwrap();
            let rb = run_stages(&b, None, &RunOptions::default()).unwrap();
            let (sa, sb) = (ra.last(), rb.last());
            assert_eq!(sa.status, sb.status, "{file} {scheme:?}");
            let rel = (sa.objective - sb.objective).abs() / sb.objective.abs();
            assert!(
                rel < 1e-7,
                "{file} {scheme:?}: {} vs {} (rel {rel:.1e})",
                sa.objective,
                sb.objective
            );
            // same states by name (the two models order them differently)
            let (ta, tb) = (&sa.trajectories[0], &sb.trajectories[0]);
            for name in &tb.state_names {
                let (xa, xb) = (ta.state(name).unwrap(), tb.state(name).unwrap());
                let err = xa
                    .iter()
                    .zip(&xb)
                    .map(|(u, v)| (u - v).abs())
                    .fold(0.0, f64::max);
                assert!(err < 1e-4, "{file} {scheme:?} {name}: max diff {err:.1e}");
            }
        }
    }
}

#[test]
fn failed_solve_writes_its_last_iterate_marked_failed() {
    let dir = tempfile::tempdir().unwrap();
    let f = variant(
        dir.path(),
        "pendulum.toml",
        &[("intervals = 50", "intervals = 10")],
        "\n[solver]\nmax_iter = 3\n",
    );
    let out = dir.path().join("out");
    let (code, stdout, stderr) = hilltop(
        &[
            "solve",
            f.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ],
        dir.path(),
    );
    assert_eq!(code, 4, "{stdout}\n{stderr}");
    assert!(
        stderr.contains("the solver did not converge (iteration_limit"),
        "{stderr}"
    );
    assert!(
        !stderr.contains(" iter "),
        "--quiet prints no iteration table: {stderr}"
    );
    for f in [
        "solution.sto",
        "solution.csv",
        "summary.json",
        "coordinates.svg",
        "activations.svg",
        "muscle_forces.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // no temporary files left
    assert!(
        std::fs::read_dir(&out).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .ends_with(".tmp"))
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "iteration_limit");
    assert_eq!(summary["success"], false);
    assert_eq!(summary["exit_code"], 4);
    assert_eq!(summary["iterations"], 3);
    assert_eq!(summary["settings"]["max_iter"], 3);
    assert_eq!(summary["goals"][0]["name"], "effort");
    let obj = summary["objective"].as_f64().unwrap();
    assert_eq!(summary["goals"][0]["value"].as_f64().unwrap(), obj);
    assert_eq!(summary["problem_hash"].as_str().unwrap().len(), 16);
    for k in ["evaluation_s", "qp_s", "other_s", "total_s"] {
        assert!(summary["timings"][k].as_f64().unwrap() >= 0.0, "{k}");
    }
    assert!(summary["max_constraint_violation"].as_f64().unwrap() >= 0.0);
    // the .sto file is marked failed and reads back into the CSV's numbers
    let sto = std::fs::read_to_string(out.join("solution.sto")).unwrap();
    assert!(sto.contains("\nhilltop_status=failed\n"));
    let p = load(&f).unwrap();
    let tr = read_trajectory(&parse_table(&sto, false).unwrap(), &p.labels).unwrap();
    assert_eq!(tr.time.len(), 11);
    let csv = parse_table(
        &std::fs::read_to_string(out.join("solution.csv")).unwrap(),
        true,
    )
    .unwrap();
    assert_eq!(csv.column("q").unwrap(), tr.state("q").unwrap().as_slice());
    assert_eq!(
        csv.column("muscle2_e").unwrap()[1..],
        tr.control("muscle2_e").unwrap()[..]
    );
    // the SVG plots are SVG documents
    let svg = std::fs::read_to_string(out.join("activations.svg")).unwrap();
    assert!(svg.starts_with("<svg") || svg.starts_with("<?xml"));
    assert!(svg.contains("muscle1") && svg.contains("excitation"));
}

/// SIGINT (Ctrl-C), SIGTERM (`kill`, `timeout`, Slurm, `docker stop`) and SIGHUP (closed
/// terminal) each stop the run at the end of the iteration and write the iterate (exit 5).
#[cfg(unix)]
#[test]
fn stop_signals_stop_at_the_end_of_an_iteration_and_write_the_iterate() {
    for sig in ["INT", "TERM", "HUP"] {
        stop_with_signal(sig);
    }
}

/// A second stop signal terminates at once (the default action restored by the first).
#[cfg(unix)]
#[test]
fn a_second_signal_terminates_at_once() {
    stop_with_signal("TERM TERM");
}

/// Starts a slow solve, waits for its first iteration, sends the signals `sigs` (space
/// separated) and checks the outcome: one signal, exit 5 with the iterate written; two, killed
/// by the second.
#[cfg(unix)]
fn stop_with_signal(sigs: &str) {
    let dir = tempfile::tempdir().unwrap();
    // a fine mesh so that iterations take a while
    let f = variant(
        dir.path(),
        "pendulum.toml",
        &[
            ("intervals = 50", "intervals = 1500"),
            ("scheme = \"backward_euler\"", "scheme = \"trapezoidal\""),
        ],
        "",
    );
    let out = dir.path().join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_hilltop"))
        .args(["solve", f.to_str().unwrap(), "-o", out.to_str().unwrap()])
        .stderr(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let mut lines = BufReader::new(stderr).lines();
    // wait for the first iteration line after the header
    let mut seen = Vec::new();
    for l in lines.by_ref() {
        let l = l.unwrap();
        let first = l.split_whitespace().next().unwrap_or("").to_string();
        seen.push(l);
        if first == "1" {
            break;
        }
    }
    let sigs: Vec<&str> = sigs.split_whitespace().collect();
    let mut rest: Vec<String> = Vec::new();
    for (k, sig) in sigs.iter().enumerate() {
        if k > 0 {
            // The second only after the first is acknowledged (two pending signals of a kind
            // would merge into one).
            for l in lines.by_ref() {
                let l = l.unwrap();
                let ack = l.contains("stopping at the next safe point");
                rest.push(l);
                if ack {
                    break;
                }
            }
        }
        let status = Command::new("kill")
            .args([&format!("-{sig}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
    }
    rest.extend(lines.map(|l| l.unwrap()));
    assert!(
        rest.iter()
            .any(|l| l.contains("stopping at the next safe point")),
        "the first signal is acknowledged: {rest:?}"
    );
    let exit = child.wait().unwrap();
    let sig = sigs[0];
    if sigs.len() > 1 {
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(exit.signal(), Some(15), "{rest:?}");
        assert!(!out.join("summary.json").exists(), "nothing written");
        return;
    }
    let code = exit.code();
    assert_eq!(code, Some(5), "SIG{sig}: {seen:?}\n{rest:?}");
    assert!(rest.iter().any(|l| l.contains("interrupted")), "{rest:?}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted");
    assert_eq!(summary["interrupted"], true);
    assert_eq!(summary["exit_code"], 5);
    let sto = std::fs::read_to_string(out.join("solution.sto")).unwrap();
    assert!(sto.contains("\nhilltop_status=interrupted\n"));
    let n = summary["iterations"].as_u64().unwrap();
    assert!(
        n >= 1,
        "stopped at an iteration end, after the one that was running"
    );
}

#[test]
fn bad_command_lines_and_missing_files_have_distinct_codes() {
    let (code, _, err) = hilltop(&["solve"], &root());
    assert_eq!(code, 2, "{err}");
    let (code, _, err) = hilltop(&["check", "no/such/file.toml"], &root());
    assert_eq!(code, 3);
    assert_eq!(
        err.lines().next().unwrap(),
        "error: no/such/file.toml: cannot read the problem file: no such file"
    );
    let (code, _, err) = hilltop(
        &[
            "solve",
            "problems/pendulum.toml",
            "--guess",
            "nope.sto",
            "-q",
        ],
        &root(),
    );
    assert_eq!(code, 3);
    assert_eq!(
        err.lines().next().unwrap(),
        "error: nope.sto: cannot read the guess file: no such file"
    );
}

#[test]
fn guesses_from_files_fill_missing_variables() {
    // a CSV guess with only the coordinate: the other variables come from [guess]
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("q.csv");
    std::fs::write(&csv, "time,q\n0,0\n0.3,0.2\n0.6,1\n").unwrap();
    let p = load(&root().join("problems/pendulum.toml")).unwrap();
    let ocp = build_ocp(&p);
    let table = parse_table(&std::fs::read_to_string(&csv).unwrap(), true).unwrap();
    let g = &build_guess(&p, &ocp, Some(&table)).unwrap()[0];
    assert_eq!(g.time, [0.0, 0.3, 0.6]);
    assert_eq!(g.state("q").unwrap(), [0.0, 0.2, 1.0]);
    assert_eq!(g.state("muscle1_a").unwrap(), [0.1; 3]);
    assert_eq!(g.control("muscle2_e").unwrap(), [0.1; 3]);
    // the average-speed rule of [guess] for the missing speed
    let v = 1.0 / 0.6;
    assert!(
        g.state("q_dot")
            .unwrap()
            .iter()
            .all(|x| (x - v).abs() < 1e-15)
    );
}

#[test]
fn check_accepts_every_example_problem() {
    // Every problem file in problems/ (the fit files have their own command) loads and
    // transcribes; `hilltop check` exits 0 and reports its size.
    let mut n = 0;
    for e in std::fs::read_dir(root().join("problems")).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if !name.ends_with(".toml") || name.starts_with("fit_") {
            continue;
        }
        let (code, out, err) = hilltop(&["check", &format!("problems/{name}")], &root());
        assert_eq!(code, 0, "{name}: {err}");
        assert!(
            out.contains("is valid") && out.contains("variables"),
            "{name}: {out}"
        );
        n += 1;
    }
    assert!(n >= 5, "{n} example problems");
}

#[test]
fn fiber_equilibrium_applies_to_file_guesses() {
    // `fibers = "equilibrium"` with a file guess: the fiber columns are replaced by the static
    // equilibrium, whose contraction residual (Eq. 41 with zero velocities) is zero.
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("q.csv");
    std::fs::write(&csv, "time,q\n0,0\n0.3,0.2\n0.6,1\n").unwrap();
    let p = load(&root().join("problems/pendulum.toml")).unwrap();
    assert!(p.guess.fiber_equilibrium);
    let ocp = build_ocp(&p);
    let table = parse_table(&std::fs::read_to_string(&csv).unwrap(), true).unwrap();
    let g = &build_guess(&p, &ocp, Some(&table)).unwrap()[0];
    let l = g.state("muscle1_l").unwrap();
    let q = g.state("q").unwrap();
    let a = g.state("muscle1_a").unwrap();
    for k in 0..l.len() {
        let lm = p.model.body.muscle_length(0, &[q[k]]);
        let r = p.model.muscles[0].contraction_residual(a[k], l[k], 0.0, lm, 0.0);
        assert!(r.abs() < 1e-9, "node {k}: residual {r}, l = {}", l[k]);
        assert!(
            (l[k] - 1.0).abs() > 1e-6,
            "node {k}: fiber still at the [guess] value"
        );
    }
}

/// A stop signal during setup (issue 13, finding 2): transcribing pendulum at N = 100 000
/// takes several seconds; SIGINT/SIGTERM after 1 s ends the run within about a second with
/// exit 5 and the documented message (no iterate exists yet, nothing is written).
#[cfg(unix)]
#[test]
fn stop_signals_during_setup_end_the_run_within_a_second() {
    use std::time::{Duration, Instant};
    let dir = tempfile::tempdir().unwrap();
    let f = variant(
        dir.path(),
        "pendulum.toml",
        &[("intervals = 50", "intervals = 100000")],
        "",
    );
    for sig in ["INT", "TERM"] {
        let out = dir.path().join(format!("out_{sig}"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_hilltop"))
            // The ~4.6 GiB estimate must not be refused on a small machine: the setup is the
            // point here, and the run is stopped long before it allocates that much.
            .args(["solve", f.to_str().unwrap(), "-o", out.to_str().unwrap()])
            .args(["--memory-limit", "1000"])
            .stderr(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(1000));
        let sent = Instant::now();
        let status = Command::new("kill")
            .args([&format!("-{sig}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        let exit = child.wait().unwrap();
        let took = sent.elapsed();
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert_eq!(exit.code(), Some(5), "SIG{sig}: {err}");
        assert!(
            took < Duration::from_secs(3),
            "SIG{sig}: exited {took:?} after the signal"
        );
        assert!(
            err.contains(
                "error: interrupted during setup (transcribing stage 1/1), before the first \
                 iterate existed; nothing was written"
            ),
            "SIG{sig}: {err}"
        );
        assert!(!out.exists(), "nothing written");
    }
}

/// The memory check (issue 13): pendulum at N = 100 000 is estimated at 4.6 GiB (module docs
/// of hilltop_problem::memory: 16 MiB + 950 B per nonzero, 5 200 018 nonzeros); a 2 GiB limit
/// refuses it in `check` and `solve` (exit 3, the estimate and the limit in the message) before
/// the transcription; 8 GiB lets `check` pass. gait2d_track at N = 100 000 (about 102 GiB)
/// is refused under the default limit (75% of physical memory).
#[test]
fn problems_that_would_not_fit_in_memory_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let f = variant(
        dir.path(),
        "pendulum.toml",
        &[("intervals = 50", "intervals = 100000")],
        "",
    );
    let fs = f.to_str().unwrap();
    let expected = format!(
        "error: {fs}: stage 1/1 (backward_euler N = 100000: 800006 variables, 2200006 Jacobian \
         and 3000012 Hessian nonzeros) needs an estimated 4.6 GiB of memory, more than the \
         limit of 2.0 GiB (--memory-limit); use fewer intervals or raise the limit with \
         --memory-limit GIB"
    );
    let out = dir.path().join("out");
    for args in [
        vec!["check", fs, "--memory-limit", "2"],
        vec![
            "solve",
            fs,
            "--memory-limit",
            "2",
            "-o",
            out.to_str().unwrap(),
        ],
    ] {
        let t0 = std::time::Instant::now();
        let (code, _, err) = hilltop(&args, &root());
        assert_eq!(code, 3, "{args:?}: {err}");
        assert_eq!(err.lines().next().unwrap(), expected, "{args:?}");
        // refused before the transcription (which alone takes seconds at this size)
        assert!(t0.elapsed().as_secs_f64() < 1.0, "{:?}", t0.elapsed());
    }
    assert!(!out.exists());
    let (code, stdout, err) = hilltop(&["check", fs, "--memory-limit", "8"], &root());
    assert_eq!(code, 0, "{err}");
    assert!(
        stdout.contains(
            "memory      estimated peak 4.616 GiB for a solve (limit: --memory-limit 8 GiB)"
        ),
        "{stdout}"
    );
    // the default limit
    let total_gib = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            let l = t.lines().find(|l| l.starts_with("MemTotal:"))?.to_string();
            l.split_whitespace().nth(1)?.parse::<f64>().ok()
        })
        .map_or(0.0, |kb| kb / (1024.0 * 1024.0));
    if total_gib > 128.0 {
        println!("skipped the default-limit case: {total_gib:.0} GiB of memory");
        return;
    }
    let data = format!("file = \"{}/problems/data/", root().display());
    let g = variant(
        dir.path(),
        "gait2d_track.toml",
        &[
            ("intervals = 25", "intervals = 100000"),
            ("file = \"data/", &data),
            (
                "grf_reference = \"data/",
                &data.replace("file = ", "grf_reference = "),
            ),
        ],
        "",
    );
    let (code, _, err) = hilltop(&["check", g.to_str().unwrap()], &root());
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("GiB physical memory); use fewer intervals or raise the limit"),
        "{err}"
    );
}
