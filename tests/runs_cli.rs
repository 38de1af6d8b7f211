//! Runs that keep their results (issue 13): one run per output folder (swapped in as a whole,
//! no stale files; a failed re-run never replaces a converged run), default folders that do not
//! collide, exact `--resume`, and `--guess` saying where its values came from.

use std::path::{Path, PathBuf};

mod common;
use common::{hilltop, root};

use hilltop_problem::sto::parse_table;
use hilltop_problem::{build_guess_sources, build_ocp, load};

/// A copy of an example problem with some lines replaced, its model path made absolute.
fn variant(dir: &Path, example: &str, edits: &[(&str, &str)], extra: &str) -> PathBuf {
    let mut text = std::fs::read_to_string(root().join("problems").join(example)).unwrap();
    for (a, b) in edits {
        assert!(text.contains(a), "{a}");
        text = text.replace(a, b);
    }
    text.push_str(extra);
    text = text.replace(
        "file = \"models/",
        &format!("file = \"{}/problems/models/", root().display()),
    );
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(example);
    std::fs::write(&p, text).unwrap();
    p
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A folder holds exactly the files of its last run (the summary's `outputs`); a failed
/// re-run into a folder holding a converged run goes beside it (`.failed-1`, `.failed-2`)
/// with a console line; `--overwrite` replaces it; a folder with foreign files is refused.
#[test]
fn an_output_folder_holds_one_run() {
    let tmp = tempfile::tempdir().unwrap();
    let good = root().join("problems/pendulum.toml");
    let bad = variant(
        tmp.path(),
        "pendulum.toml",
        &[],
        "\n[solver]\nmax_iter = 1\n",
    );
    let d = tmp.path().join("run");
    let ds = d.to_str().unwrap();
    let (code, _, err) = hilltop(&["solve", good.to_str().unwrap(), "-o", ds, "-q"], &root());
    assert_eq!(code, 0, "{err}");
    // a stale file of an earlier (say two-phase) run, and a leftover
    std::fs::write(d.join("solution_swing.sto"), "stale").unwrap();
    let (code, _, err) = hilltop(&["solve", good.to_str().unwrap(), "-o", ds, "-q"], &root());
    assert_eq!(code, 0, "{err}");
    let s = summary(&d);
    let mut outputs: Vec<String> = s["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    outputs.sort();
    assert_eq!(listing(&d), outputs, "exactly the new run's files");
    assert!(outputs.contains(&"resume.bin".to_string()));
    // no temporary or old folders left beside it
    assert_eq!(listing(tmp.path()), ["pendulum.toml", "run"]);

    // a failed re-run keeps the converged run and goes beside it
    for n in 1..=2 {
        let (code, out, _) = hilltop(&["solve", bad.to_str().unwrap(), "-o", ds, "-q"], &root());
        assert_eq!(code, 4);
        let beside = tmp.path().join(format!("run.failed-{n}"));
        assert!(
            out.contains(&format!(
                "  {ds} holds a converged run, kept; this run went to {} (--overwrite replaces it)",
                beside.display()
            )),
            "{out}"
        );
        assert_eq!(summary(&beside)["success"], false);
        assert_eq!(summary(&d)["success"], true);
        let sto = std::fs::read_to_string(d.join("solution.sto")).unwrap();
        assert!(sto.contains("\nhilltop_status=converged\n"));
    }
    // --overwrite replaces it
    let (code, out, _) = hilltop(
        &[
            "solve",
            bad.to_str().unwrap(),
            "-o",
            ds,
            "-q",
            "--overwrite",
        ],
        &root(),
    );
    assert_eq!(code, 4);
    assert!(!out.contains("holds a converged run"), "{out}");
    assert_eq!(summary(&d)["success"], false);
    assert!(!tmp.path().join("run.failed-3").exists());
    // a failed run into a folder holding a failed run replaces it
    let (code, _, _) = hilltop(&["solve", bad.to_str().unwrap(), "-o", ds, "-q"], &root());
    assert_eq!(code, 4);
    assert!(!tmp.path().join("run.failed-3").exists());

    // a folder with files that are not a Hilltop run is refused before solving
    let foreign = tmp.path().join("mine");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "keep me").unwrap();
    let (code, _, err) = hilltop(
        &[
            "solve",
            good.to_str().unwrap(),
            "-o",
            foreign.to_str().unwrap(),
            "-q",
        ],
        &root(),
    );
    assert_eq!(code, 3, "{err}");
    assert_eq!(
        err.lines().next().unwrap(),
        format!(
            "error: --out: {} is not empty and holds no Hilltop run (no summary.json); an \
             output folder is replaced as a whole, so choose a new or empty folder",
            foreign.display()
        )
    );
    assert_eq!(listing(&foreign), ["notes.txt"]);
}

/// Two problem files with the same `name` (and file name) in different folders get different
/// default folders; the same file always the same one.
#[test]
fn default_folders_do_not_collide() {
    let tmp = tempfile::tempdir().unwrap();
    let a = variant(&tmp.path().join("a"), "hanging_mass.toml", &[], "");
    let b = variant(&tmp.path().join("b"), "hanging_mass.toml", &[], "");
    for f in [&a, &b, &a] {
        let (code, _, err) = hilltop(&["solve", f.to_str().unwrap(), "-q"], tmp.path());
        assert_eq!(code, 0, "{err}");
    }
    let dirs = listing(&tmp.path().join("out"));
    assert_eq!(dirs.len(), 2, "{dirs:?}");
    for d in &dirs {
        assert!(
            d.starts_with("hanging_mass-") && d.len() == "hanging_mass-".len() + 8,
            "{d}"
        );
    }
    // the library's rule names the folders the command used
    let da = hilltop_problem::solve::default_out_dir(&load(&a).unwrap());
    let db = hilltop_problem::solve::default_out_dir(&load(&b).unwrap());
    assert_ne!(da, db);
    for d in [da, db] {
        let name = d.file_name().unwrap().to_string_lossy().into_owned();
        assert!(dirs.contains(&name), "{name} in {dirs:?}");
    }
}

/// `--resume DIR` from a converged run converges at iteration 0 or 1 with the same objective
/// (relative 1e-10): every variable and multiplier restored exactly from resume.bin.
#[test]
fn resume_from_a_converged_run_converges_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    for ex in ["pendulum.toml", "hanging_mass.toml"] {
        let f = root().join("problems").join(ex);
        let a = tmp.path().join(format!("{ex}.a"));
        let b = tmp.path().join(format!("{ex}.b"));
        let (code, _, err) = hilltop(
            &[
                "solve",
                f.to_str().unwrap(),
                "-o",
                a.to_str().unwrap(),
                "-q",
            ],
            &root(),
        );
        assert_eq!(code, 0, "{err}");
        let (code, out, err) = hilltop(
            &[
                "solve",
                f.to_str().unwrap(),
                "--resume",
                a.to_str().unwrap(),
                "-o",
                b.to_str().unwrap(),
                "-q",
            ],
            &root(),
        );
        assert_eq!(code, 0, "{ex}: {err}");
        assert!(
            out.contains(&format!(
                "  resumed from {}: stage 1/1, every variable and multiplier as saved (run converged)",
                a.join("resume.bin").display()
            )),
            "{out}"
        );
        let (sa, sb) = (summary(&a), summary(&b));
        let it = sb["iterations"].as_u64().unwrap();
        assert!(it <= 1, "{ex}: {it} iterations after resuming");
        let (fa, fb) = (
            sa["objective"].as_f64().unwrap(),
            sb["objective"].as_f64().unwrap(),
        );
        assert!(
            ((fa - fb) / fa).abs() <= 1e-10,
            "{ex}: objective {fa} vs resumed {fb}"
        );
        println!("{ex}: resumed in {it} iterations, objective {fa:e} vs {fb:e}");
    }
    // a problem whose NLP differs: a clear error naming both (exit 3)
    let a = tmp.path().join("pendulum.toml.a");
    let other = variant(
        tmp.path(),
        "pendulum.toml",
        &[("intervals = 50", "intervals = 60")],
        "",
    );
    let (code, _, err) = hilltop(
        &[
            "solve",
            other.to_str().unwrap(),
            "--resume",
            a.to_str().unwrap(),
            "-q",
        ],
        tmp.path(),
    );
    assert_eq!(code, 3, "{err}");
    let line = err.lines().next().unwrap();
    assert!(
        line.starts_with(&format!(
            "error: {}: saved for a different NLP: stage 1/1 backward_euler N = 50 with 406 \
             variables, 302 constraints",
            a.join("resume.bin").display()
        )) && line.contains("this problem's stage is backward_euler N = 60 with 486 variables")
            && line.ends_with("resume only with the problem file that wrote it"),
        "{line}"
    );
    // same scheme, N and sizes, different structure: muscle2 renamed changes every name of its
    // variables and rows (and so the structure hash), nothing else
    let model = tmp.path().join("renamed_model.toml");
    std::fs::write(
        &model,
        std::fs::read_to_string(root().join("problems/models/pendulum.toml"))
            .unwrap()
            .replace("muscle2", "flexor"),
    )
    .unwrap();
    let renamed = variant(
        &tmp.path().join("renamed"),
        "pendulum.toml",
        &[(
            "file = \"models/pendulum.toml\"",
            &format!("file = \"{}\"", model.display()),
        )],
        "",
    );
    // the saved header: resume.bin's second line (binary numbers follow)
    let saved = std::fs::read(a.join("resume.bin")).unwrap();
    let h: serde_json::Value =
        serde_json::from_slice(saved.split(|&b| b == b'\n').nth(1).unwrap()).unwrap();
    let (jnz, hnz) = (
        h["jacobian_nonzeros"].as_u64().unwrap(),
        h["hessian_nonzeros"].as_u64().unwrap(),
    );
    let saved_hash = h["structure_hash"].as_str().unwrap();
    let rp = load(&renamed).unwrap();
    let nlp = hilltop_collocation::CollocationNlp::new(&build_ocp(&rp), rp.stages[0].transcription)
        .unwrap();
    let sizes = nlp.sizes();
    assert_eq!(
        [
            sizes.variables,
            sizes.constraints,
            sizes.jacobian_nnz,
            sizes.hessian_nnz
        ],
        [406, 302, jnz as usize, hnz as usize],
        "the renamed problem has the saved sizes"
    );
    let new_hash = format!("{:016x}", hilltop_problem::solve::structure_hash(&nlp));
    assert_ne!(new_hash, saved_hash);
    let (code, _, err) = hilltop(
        &[
            "solve",
            renamed.to_str().unwrap(),
            "--resume",
            a.to_str().unwrap(),
            "-q",
        ],
        tmp.path(),
    );
    assert_eq!(code, 3, "{err}");
    assert_eq!(
        err.lines().next().unwrap(),
        format!(
            "error: {}: saved for a different NLP: stage 1/1 backward_euler N = 50 with 406 \
             variables, 302 constraints, {jnz} Jacobian and {hnz} Hessian nonzeros, structure \
             {saved_hash}; this problem's stage is backward_euler N = 50 with 406 variables, 302 \
             constraints, {jnz} Jacobian and {hnz} Hessian nonzeros, structure {new_hash}; \
             resume only with the problem file that wrote it",
            a.join("resume.bin").display()
        )
    );
    // a folder without resume.bin
    let (code, _, err) = hilltop(
        &[
            "solve",
            other.to_str().unwrap(),
            "--resume",
            tmp.path().to_str().unwrap(),
            "-q",
        ],
        tmp.path(),
    );
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("resume.bin: cannot read the resume file: no such file"),
        "{err}"
    );
}

/// `--guess` says which values came from where: from a saved pendulum solution every value,
/// fiber lengths too (issue 13, finding 4: a table's values are never replaced, even under
/// `fibers = "equilibrium"`); from a partial table one column, the rest from the rules.
/// Reference: the pendulum's 6 states and 2 controls, `[guess]` of problems/pendulum.toml.
#[test]
fn guesses_say_where_their_values_came_from() {
    let tmp = tempfile::tempdir().unwrap();
    let f = root().join("problems/pendulum.toml");
    let a = tmp.path().join("a");
    let (code, _, err) = hilltop(
        &[
            "solve",
            f.to_str().unwrap(),
            "-o",
            a.to_str().unwrap(),
            "-q",
        ],
        &root(),
    );
    assert_eq!(code, 0, "{err}");
    let sto = a.join("solution.sto");
    let p = load(&f).unwrap();
    let ocp = build_ocp(&p);
    let table = parse_table(&std::fs::read_to_string(&sto).unwrap(), false).unwrap();
    let (g, src) = build_guess_sources(&p, &ocp, Some(&table)).unwrap();
    let src = src.unwrap();
    assert!(src.complete && src.from_rules.is_empty(), "{src:?}");
    assert!(src.equilibrium.is_empty(), "{src:?}");
    // every value is the table's, exactly
    let saved = hilltop_problem::sto::read_trajectory(&table, &p.labels).unwrap();
    assert_eq!(g[0], saved);
    assert_eq!(
        hilltop_problem::describe_guess("s.sto", &src),
        "guess: 8 of 8 variables from s.sto (a complete Hilltop solution)"
    );
    let csv = tmp.path().join("q.csv");
    std::fs::write(&csv, "time,q\n0,0\n0.3,0.2\n0.6,1\n").unwrap();
    let (code, out, err) = hilltop(
        &[
            "solve",
            f.to_str().unwrap(),
            "--guess",
            csv.to_str().unwrap(),
            "-o",
            tmp.path().join("c").to_str().unwrap(),
            "-q",
        ],
        &root(),
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains(&format!(
            "  guess: 1 of 8 variables from {} (q); from the problem's [guess]: q_dot, \
             muscle1_a, muscle2_a, muscle1_e, muscle2_e; fiber lengths from the equilibrium \
             rule: muscle1_l, muscle2_l",
            csv.display()
        )),
        "{out}"
    );
}

/// The iteration-0 row of an iteration table: (objective, inf_pr).
fn first_row(out: &str) -> (f64, f64) {
    let row = out
        .lines()
        .find(|l| l.split_whitespace().next() == Some("0"))
        .unwrap_or_else(|| panic!("no iteration 0 in\n{out}"));
    let v: Vec<f64> = row
        .split_whitespace()
        .skip(1)
        .take(2)
        .map(|x| x.parse().unwrap())
        .collect();
    (v[0], v[1])
}

/// Issue 13, finding 4: the pendulum re-solved with `--guess <its solution.sto>` starts from the
/// solution itself: at iteration 0 its objective and constraint violation are the converged
/// run's (1.79e-8; the equilibrium rule used to replace the table's fibers, a start at 2.29),
/// the SQP estimates the multipliers and stops there with the same objective.
#[test]
fn a_saved_solution_as_guess_restarts_at_the_solution() {
    let tmp = tempfile::tempdir().unwrap();
    let f = root().join("problems/pendulum.toml");
    let a = tmp.path().join("a");
    let (code, _, table_a) = hilltop(
        &["solve", f.to_str().unwrap(), "-o", a.to_str().unwrap()],
        &root(),
    );
    assert_eq!(code, 0, "{table_a}");
    let sto = a.join("solution.sto");
    let (code, out_b, table_b) = hilltop(
        &[
            "solve",
            f.to_str().unwrap(),
            "--guess",
            sto.to_str().unwrap(),
            "-o",
            tmp.path().join("b").to_str().unwrap(),
        ],
        &root(),
    );
    assert_eq!(code, 0, "{table_b}");
    let summary = |d: &str| -> serde_json::Value {
        serde_json::from_str(
            &std::fs::read_to_string(tmp.path().join(d).join("summary.json")).unwrap(),
        )
        .unwrap()
    };
    let (sa, sb) = (summary("a"), summary("b"));
    let violation = sa["max_constraint_violation"].as_f64().unwrap();
    // the iteration table is on stderr
    let (obj0, inf0) = first_row(&table_b);
    assert!(
        inf0 <= 1.5 * violation.max(1e-9) && inf0 < 1e-6,
        "{inf0} vs {violation}\n{table_b}"
    );
    let objective = sa["objective"].as_f64().unwrap();
    assert!(
        (obj0 - objective).abs() <= 1e-7 * objective,
        "{obj0} vs {objective}"
    );
    assert!(first_row(&table_a).1 > 1.0, "{table_a}");
    assert!(
        out_b.contains("converged after 0 SQP iterations"),
        "{out_b}"
    );
    assert_eq!(sb["objective"], sa["objective"]);
    assert!(out_b.contains(&format!(
        "  guess: 8 of 8 variables from {} (a complete Hilltop solution)",
        sto.display()
    )));
}

/// The stage reached is restored: a two-stage hanging_mass (N = 20, then N = 50) resumed from
/// its converged run runs only stage 2/2 (its resume.bin is stage 2's), converges at
/// iteration <= 1 with the same objective, and counts as a complete, successful run.
#[test]
fn resume_restores_the_stage_reached() {
    let tmp = tempfile::tempdir().unwrap();
    let f = variant(
        tmp.path(),
        "hanging_mass.toml",
        &[],
        "\n[[stage]]\nintervals = 20\n\n[[stage]]\nintervals = 50\n",
    );
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    let (code, _, err) = hilltop(
        &[
            "solve",
            f.to_str().unwrap(),
            "-o",
            a.to_str().unwrap(),
            "-q",
        ],
        &root(),
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary(&a)["stages"].as_array().unwrap().len(), 2);
    let (code, out, err) = hilltop(
        &[
            "solve",
            f.to_str().unwrap(),
            "--resume",
            a.to_str().unwrap(),
            "-o",
            b.to_str().unwrap(),
            "-q",
        ],
        &root(),
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("stage 2/2, every variable and multiplier as saved"),
        "{out}"
    );
    assert!(
        out.contains("  stage 2/2: backward_euler N = 50: converged in"),
        "{out}"
    );
    let sb = summary(&b);
    let stages = sb["stages"].as_array().unwrap();
    assert_eq!(stages.len(), 1);
    assert_eq!(stages[0]["intervals"], 50);
    assert_eq!(sb["success"], true);
    assert!(sb["iterations"].as_u64().unwrap() <= 1);
    let (fa, fb) = (
        summary(&a)["objective"].as_f64().unwrap(),
        sb["objective"].as_f64().unwrap(),
    );
    assert!(((fa - fb) / fa).abs() <= 1e-10, "{fa} vs {fb}");
}
