//! Fitted muscle paths are valid only inside their fit ranges (`[muscle.path.fit] ranges`):
//! problem bounds wider than a range are tightened to it with a warning (`check`, `solve`,
//! `simulate` print it), bounds that miss it are an input error naming the muscle, coordinate,
//! range and bounds (or the muscles whose ranges do not overlap), and a forward simulation that
//! leaves it warns. The model: the hanging mass of issue 4 whose path `L_m = y` carries a fit
//! range y in [0.25, 0.35] m.

use std::path::Path;

mod common;
use common::{hilltop, root, solve_quiet};

/// problems/hanging_mass.toml on a model whose path is valid for y in [0.25, 0.35] m, with the
/// `y` bounds line replaced by `bounds` (empty: the model's coordinate range [0.2, 0.4]).
fn problem(dir: &Path, bounds: &str) -> std::path::PathBuf {
    problem_in(dir, "[0.25, 0.35]", bounds, 50)
}

/// [`problem`] with the path's valid range `range` and `intervals` mesh intervals.
fn problem_in(dir: &Path, range: &str, bounds: &str, intervals: usize) -> std::path::PathBuf {
    let model = std::fs::read_to_string(root().join("problems/models/hanging_mass.toml")).unwrap()
        + &format!(
            "\n[muscle.path.fit]\nranges = [{range}]\nrms_length_error = 0.0\n\
             max_length_error = 0.0\nrms_moment_arm_error = 0.0\nmax_moment_arm_error = 0.0\n"
        );
    std::fs::write(dir.join("model.toml"), model).unwrap();
    let text = std::fs::read_to_string(root().join("problems/hanging_mass.toml"))
        .unwrap()
        .replace(
            "file = \"models/hanging_mass.toml\"",
            "file = \"model.toml\"",
        )
        .replace("y = [0.2, 0.4]                  # m", bounds)
        .replace("intervals = 50", &format!("intervals = {intervals}"));
    let p = dir.join(format!("p{intervals}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

const WARNING: &str = "warning: phase `hanging_mass`: bounds [0.2, 0.4] of `y` tightened to \
                       [0.25, 0.35], where the fitted path of `muscle` is valid (`[muscle.path.fit] \
                       ranges`; fitted paths extrapolate badly outside)\n";

#[test]
fn wider_bounds_are_tightened_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    for (bounds, warning) in [
        ("y = [0.2, 0.4]", WARNING.to_string()),
        (
            "",
            WARNING.replace("[0.2, 0.4]", "[0.2, 0.4] (the model's coordinate range)"),
        ),
        (
            "\"coordinate:*\" = [0.2, 0.4]",
            WARNING.replace("[0.2, 0.4]", "[0.2, 0.4] (from `coordinate:*`)"),
        ),
    ] {
        let p = problem(dir.path(), bounds);
        let loaded = hilltop_problem::load(&p).unwrap();
        let y = &loaded.phases[0].state_bounds[0];
        assert_eq!((y.lower, y.upper), (0.25, 0.35), "{bounds}");
        assert_eq!(loaded.warnings.len(), 1, "{:?}", loaded.warnings);
        let (code, out, err) = hilltop(&["check", p.to_str().unwrap()], dir.path());
        assert_eq!(code, 0, "{out}{err}");
        assert_eq!(err, warning, "{bounds}");
    }
    // The solve records the warning in summary.json (`warnings`).
    let p = problem(dir.path(), "y = [0.2, 0.4]");
    let (_, summary) = solve_quiet(&p, &dir.path().join("out"), dir.path());
    let expected = WARNING
        .trim_start_matches("warning: ")
        .trim_end_matches('\n');
    assert_eq!(summary["warnings"], serde_json::json!([expected]));
    // Inside the range: nothing to say.
    let p = problem(dir.path(), "y = [0.26, 0.34]");
    let loaded = hilltop_problem::load(&p).unwrap();
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    let y = &loaded.phases[0].state_bounds[0];
    assert_eq!((y.lower, y.upper), (0.26, 0.34));
}

#[test]
fn bounds_outside_the_range_are_an_input_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem(dir.path(), "y = [0.36, 0.4]");
    let e = hilltop_problem::load(&p).unwrap_err();
    assert_eq!(e.field, "phase[0].bounds.y");
    assert_eq!(e.line, 27);
    assert_eq!(
        e.message,
        "bounds [0.36, 0.4] of `y` lie outside [0.25, 0.35], where muscle `muscle`'s fitted path \
         is valid (its `[muscle.path.fit] ranges`): bound the coordinate inside that range"
    );
    let (code, _, err) = hilltop(&["check", p.to_str().unwrap()], dir.path());
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("p50.toml:27:"), "{err}");
    // Two paths valid in ranges that do not overlap: no bound keeps both valid.
    let p = problem(dir.path(), "y = [0.2, 0.4]");
    let model = std::fs::read_to_string(dir.path().join("model.toml")).unwrap();
    let second = model[model.find("[[muscle]]").unwrap()..]
        .replace("name = \"muscle\"", "name = \"other\"")
        .replace("[[0.25, 0.35]]", "[[0.36, 0.4]]");
    std::fs::write(dir.path().join("model.toml"), format!("{model}\n{second}")).unwrap();
    let e = hilltop_problem::load(&p).unwrap_err();
    assert_eq!(
        (e.field.as_str(), e.message.as_str()),
        (
            "phase[0].bounds.y",
            "the fitted paths of `muscle`, `other` are valid for `y` in ranges that do not \
             overlap: no bound of the coordinate keeps them all valid"
        )
    );
    // A start value outside the tightened bounds is refused as outside the bounds.
    let p = problem(dir.path(), "y = [0.2, 0.4]");
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("y = 0.30\n", "y = 0.22\n");
    std::fs::write(&p, text).unwrap();
    let e = hilltop_problem::load(&p).unwrap_err();
    assert_eq!(
        e.message,
        "start value 0.22 of `y` lies outside its bounds [0.25, 0.35]"
    );
}

/// Full excitation from the equilibrium at y = 0.30 m lifts the mass above y = 0.25 m within
/// 0.5 s: the simulation warns once, at the first output time outside.
#[test]
fn a_simulation_leaving_the_range_warns() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem(dir.path(), "y = [0.25, 0.35]");
    let u = dir.path().join("u.csv");
    std::fs::write(&u, "time,muscle_e\n0,1.0\n0.5,1.0\n").unwrap();
    let simulate = |out: &str| {
        hilltop(
            &[
                "simulate",
                p.to_str().unwrap(),
                "--controls",
                u.to_str().unwrap(),
                "-o",
                dir.path().join(out).to_str().unwrap(),
            ],
            dir.path(),
        )
    };
    let (code, stdout, err) = simulate("sim");
    assert_eq!(code, 0, "{stdout}{err}");
    assert!(
        err.starts_with("WARNING: at t = ")
            && err.contains(" s the simulation leaves a fitted path's valid range: `y` = 0.24")
            && err.contains(
                " lies outside [0.25, 0.35], where muscle `muscle`'s fitted path is valid; \
                 muscle lengths and moment arms there are extrapolated\n"
            ),
        "{err}"
    );
    // Excitation 0.2 stays inside: no warning.
    std::fs::write(&u, "time,muscle_e\n0,0.2\n0.3,0.2\n").unwrap();
    let (code, stdout, err) = simulate("sim2");
    assert_eq!(code, 0, "{stdout}{err}");
    assert!(!err.contains("WARNING"), "{err}");
}

/// The solve's re-simulation check looks at the ranges too. With the path valid for
/// y in [0.268, 0.35] m (the task ends at 0.27 m), the collocation solution stays inside (its
/// bounds), but the open-loop re-simulation of the backward-Euler controls at N = 5
/// undershoots: solve warns and summary.json's `resimulation.path_range` says when and where.
/// At N = 50 it stays inside: no warning, no `path_range`.
#[test]
fn a_resimulation_leaving_the_range_warns() {
    let dir = tempfile::tempdir().unwrap();
    for (n, leaves) in [(5, true), (50, false)] {
        let p = problem_in(dir.path(), "[0.268, 0.35]", "y = [0.268, 0.35]", n);
        let (err, summary) = solve_quiet(&p, &dir.path().join(format!("o{n}")), dir.path());
        let at = &summary["resimulation"]["path_range"];
        if leaves {
            let at = at
                .as_str()
                .unwrap_or_else(|| panic!("no path_range: {summary}"));
            assert!(
                at.starts_with("t = ") && at.contains("`y` = 0.26") && at.contains("[0.268, 0.35]"),
                "{at}"
            );
            assert!(
                err.contains(
                    "WARNING: the re-simulation leaves a fitted path's valid range at t = "
                ),
                "{err}"
            );
        } else {
            assert!(at.is_null(), "{at}");
            assert!(!err.contains("valid range"), "{err}");
        }
    }
}
