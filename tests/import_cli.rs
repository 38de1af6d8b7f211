//! `hilltop import` end to end: importing the shipped models' OpenSim sources and solving the
//! example problems with them gives the shipped models' optima; the imported leg6dof9musc and
//! gait2392 models pass `hilltop check`; bad input exits with code 3 and names the line.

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

/// `problems/<problem>.toml` rewritten into `dir` to use `model` (data paths made absolute).
fn problem_with(
    dir: &std::path::Path,
    problem: &str,
    shipped: &str,
    model: &std::path::Path,
) -> String {
    let text = std::fs::read_to_string(root().join(format!("problems/{problem}.toml"))).unwrap();
    let data = root().join("problems/data");
    let text = text
        .replace(
            &format!("\"models/{shipped}.toml\""),
            &format!("{:?}", model.to_str().unwrap()),
        )
        .replace("\"data/", &format!("\"{}/", data.to_str().unwrap()));
    let p = dir.join(format!("{problem}_imported.toml"));
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// Solves `file` (relative to the repo root) into `out`: the objective.
fn solve(file: &str, out: &std::path::Path) -> f64 {
    let (_, summary) = solve_quiet(std::path::Path::new(file), out, &root());
    summary["objective"].as_f64().unwrap()
}

#[test]
fn arm26_reach_with_the_imported_model_has_the_shipped_optimum() {
    let dir = tempfile::tempdir().unwrap();
    let model = import(dir.path(), "problems/data/arm26/arm26.osim", "arm26", &[]);
    let p = problem_with(dir.path(), "arm26_reach", "arm26", &model);
    let ours = solve(&p, &dir.path().join("imported"));
    let theirs = solve("problems/arm26_reach.toml", &dir.path().join("shipped"));
    let rel = (ours - theirs).abs() / theirs.abs();
    eprintln!("arm26_reach: imported {ours:.10e}, shipped {theirs:.10e}, relative {rel:.1e}");
    assert!(rel < 1e-6, "{ours} vs {theirs}");
}

/// gait2d_track with the imported 2D_gait.osim (lumbar locked and ranges as the shipped model):
/// the optimum differs from the shipped model's through the fitted paths (both fit the same
/// geometry over the same ranges, the importer at the lowest degree within 0.1 mm, e.g.
/// iliopsoas degree 3 vs the shipped 7; measured: 0.1149439 vs 0.1148306, 9.9e-4 relative;
/// before issue 17, when the shipped iliopsoas kept its conditional point: 0.1148579). About
/// 13 s in the dev profile (two solves).
#[test]
fn gait2d_track_with_the_imported_model() {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec!["--lock".to_string(), "lumbar=0.1709".to_string()];
    for side in ["r", "l"] {
        for (c, r) in [
            ("hip_flexion", "-0.6,1.2"),
            ("knee_angle", "-1.4,0.15"),
            ("ankle_angle", "-0.65,0.5"),
        ] {
            args.push("--range".into());
            args.push(format!("{c}_{side}={r}"));
        }
    }
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let model = import(
        dir.path(),
        "problems/data/gait2d/2D_gait.osim",
        "gait2d",
        &a,
    );
    let p = problem_with(dir.path(), "gait2d_track", "gait2d", &model);
    let ours = solve(&p, &dir.path().join("imported"));
    let theirs = solve("problems/gait2d_track.toml", &dir.path().join("shipped"));
    let rel = (ours - theirs).abs() / theirs.abs();
    eprintln!("gait2d_track: imported {ours:.10e}, shipped {theirs:.10e}, relative {rel:.1e}");
    assert!(rel < 2e-3, "{ours} vs {theirs}");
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

/// The shipped imported model files are what `hilltop import` writes today.
#[test]
fn shipped_imported_models_are_current() {
    let dir = tempfile::tempdir().unwrap();
    let lock = [
        "--lock",
        "pelvis_tx=0",
        "--lock",
        "pelvis_ty=0",
        "--lock",
        "pelvis_tilt=0",
    ];
    let leg = import(
        dir.path(),
        "problems/data/leg6dof9musc/leg6dof9musc.osim",
        "leg6dof9musc",
        &lock,
    );
    let mut args = vec!["--plane", "sagittal", "--name", "gait2392_sagittal"];
    args.extend_from_slice(&lock);
    let g = import(
        dir.path(),
        "problems/data/gait2392/gait2392_millard2012muscle.osim",
        "gait2392",
        &args,
    );
    for (made, shipped) in [(leg, "leg6dof9musc"), (g, "gait2392_sagittal")] {
        let a = std::fs::read_to_string(made).unwrap();
        let b = std::fs::read_to_string(root().join(format!("problems/models/{shipped}.toml")))
            .unwrap();
        assert!(
            a == b,
            "problems/models/{shipped}.toml is stale: regenerate with hilltop import (see its header)"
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
