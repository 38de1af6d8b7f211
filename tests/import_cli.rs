//! `hilltop import` end to end: every shipped model file is what the command in its header
//! writes from its OpenSim source (arm26, gait2d, leg6dof9musc, gait2392_sagittal); problems
//! using leg6dof9musc and gait2392 pass `hilltop check` and converge; bad input exits with code
//! 3 and names the line.

mod common;
use common::{hilltop, root, solve_quiet, summary};

/// Imports `osim` (relative to the repo root) with extra arguments into `dir/name.toml`.
fn import(dir: &std::path::Path, osim: &str, name: &str, extra: &[&str]) -> std::path::PathBuf {
    let out = dir.join(format!("{name}.toml"));
    let o = out.to_str().unwrap().to_string();
    let mut args = vec!["import", osim, "-o", o.as_str()];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = hilltop(&args, &root());
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    eprintln!("{stdout}");
    out
}

/// Solves `file` (relative to the repo root) into `out`: the objective.
fn solve(file: &str, out: &std::path::Path) -> f64 {
    let (_, summary) = solve_quiet(std::path::Path::new(file), out, &root());
    summary["objective"].as_f64().unwrap()
}

#[test]
fn imported_example_models_pass_check() {
    for p in [
        "problems/leg6dof9musc_swing.toml",
        "problems/gait2392_swing.toml",
    ] {
        let (code, stdout, stderr) = hilltop(&["check", p], &root());
        assert_eq!(code, 0, "{p}: {stdout}\n{stderr}");
        assert!(stdout.contains("is valid"), "{stdout}");
    }
}

/// Every shipped model file is what `hilltop import` writes today with the command in its
/// header (so the example problems' optima are those of the imported models, and the header
/// reproduces the file).
#[test]
fn shipped_imported_models_are_current() {
    let dir = tempfile::tempdir().unwrap();
    for (shipped, osim) in [
        ("arm26", "problems/data/arm26/arm26.osim"),
        ("gait2d", "problems/data/gait2d/2D_gait.osim"),
        (
            "leg6dof9musc",
            "problems/data/leg6dof9musc/leg6dof9musc.osim",
        ),
        (
            "gait2392_sagittal",
            "problems/data/gait2392/gait2392_millard2012muscle.osim",
        ),
    ] {
        let file = root().join(format!("problems/models/{shipped}.toml"));
        let text = std::fs::read_to_string(&file).unwrap();
        // `# name: imported by `hilltop import FILE OPTIONS` (sha256 ...).`
        let cmd = text
            .lines()
            .next()
            .and_then(|l| l.split('`').nth(1))
            .unwrap_or_else(|| panic!("{shipped}: no import command in the header"));
        let words: Vec<&str> = cmd.split_whitespace().collect();
        assert_eq!(&words[..2], ["hilltop", "import"], "{cmd}");
        assert!(osim.ends_with(words[2]), "{shipped}: {cmd}");
        let made = import(dir.path(), osim, shipped, &words[3..]);
        assert!(
            std::fs::read_to_string(made).unwrap() == text,
            "problems/models/{shipped}.toml is stale: regenerate it with the command in its header"
        );
    }
}

#[test]
fn leg6dof9musc_swing_converges() {
    let dir = tempfile::tempdir().unwrap();
    let obj = solve("problems/leg6dof9musc_swing.toml", dir.path());
    assert_eq!(summary(dir.path())["status"], "converged");
    assert!(obj > 0.0 && obj < 0.05, "{obj}");
}

/// The 92-muscle sagittal gait2392 swing converges at tol 1e-6 (it ended "acceptable" after 100
/// iterations with block-clipped curvature) to IPOPT's optimum of the same NLP: 3.8887e-2
/// (IPOPT 3.11 + MUMPS, tol 1e-6, from the file's guess; BENCHMARKS.md, 5 digits).
#[test]
fn gait2392_swing_converges_to_the_ipopt_optimum() {
    let dir = tempfile::tempdir().unwrap();
    let obj = solve("problems/gait2392_swing.toml", dir.path());
    assert_eq!(summary(dir.path())["status"], "converged");
    let ipopt = 3.8887e-2;
    assert!(
        (obj - ipopt).abs() <= 2e-5 * ipopt,
        "{obj} vs IPOPT {ipopt}"
    );
}

#[test]
fn bad_osim_exits_3_with_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.osim");
    let text = std::fs::read_to_string(root().join("problems/data/arm26/arm26.osim")).unwrap();
    std::fs::write(
        &bad,
        text.replacen("<mass>1.8645719999999999</mass>", "<mass>x</mass>", 1),
    )
    .unwrap();
    let out = dir.path().join("m.toml");
    let (code, _, stderr) = hilltop(
        &["import", bad.to_str().unwrap(), "-o", out.to_str().unwrap()],
        dir.path(),
    );
    assert_eq!(code, 3, "{stderr}");
    assert!(
        stderr.contains("Body[r_humerus]/mass (line 226"),
        "{stderr}"
    );
    assert!(!out.exists());
    let (code, _, stderr) = hilltop(
        &[
            "import",
            "--strict",
            "problems/data/arm26/arm26.osim",
            "-o",
            out.to_str().unwrap(),
        ],
        &root(),
    );
    assert_eq!(code, 3, "{stderr}");
    assert!(
        stderr.contains("MarkerSet") && stderr.contains("--strict"),
        "{stderr}"
    );
}

/// Malformed option values are command-line errors (exit 2, clap's message naming the option);
/// a well-formed `--default` of a locked coordinate is bad input (exit 3) naming it.
#[test]
fn bad_option_values_exit_2_and_settings_errors_exit_3() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.toml");
    let o = out.to_str().unwrap();
    let osim = "problems/data/gait2d/2D_gait.osim";
    for (args, needle) in [
        (
            vec!["--lock", "lumbar"],
            "'--lock <NAME=VALUE>': expected NAME=VALUE",
        ),
        (
            vec!["--default", "pelvis_ty=high"],
            "`high` is not a finite number",
        ),
        (
            vec!["--range", "knee_angle_r=-1.4"],
            "'--range <NAME=MIN,MAX>': expected NAME=MIN,MAX",
        ),
    ] {
        let mut a = vec!["import", osim, "-o", o];
        a.extend_from_slice(&args);
        let (code, _, stderr) = hilltop(&a, &root());
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
    let (code, _, stderr) = hilltop(
        &[
            "import",
            osim,
            "-o",
            o,
            "--lock",
            "lumbar=0.1",
            "--default",
            "lumbar=0.2",
        ],
        &root(),
    );
    assert_eq!(code, 3, "{stderr}");
    assert!(
        stderr.contains("`lumbar` is not a kept coordinate"),
        "{stderr}"
    );
    assert!(!out.exists());
}
