//! `hilltop fit` end to end: the output files, the parameter files usable elsewhere, and a
//! structurally unidentifiable pair flagged as a near-singular direction.

use std::path::Path;

use hilltop_fit as fit;
use hilltop_muscle::MuscleParams;

#[test]
fn cli_writes_every_output_and_usable_parameter_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let st = assert_cmd::Command::cargo_bin("hilltop")
        .unwrap()
        .args(["fit", "problems/fit_synthetic.toml", "-q", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    for f in [
        "summary.json",
        "parameters.csv",
        "correlation.csv",
        "torque.csv",
        "torque.svg",
        "report.txt",
        "lumped.params.toml",
        "muscles.toml",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(js["success"], true);
    let f_max = js["parameters"][0]["value"].as_f64().unwrap();
    assert_eq!(js["parameters"][0]["name"], "f_max");
    // reference: the generating value of the synthetic data (4000 N)
    assert!((f_max - 4000.0).abs() < 80.0, "{f_max}");
    assert_eq!(js["trials"].as_array().unwrap().len(), 8);
    // the muscle-parameter file is hilltop-muscle's MuscleParams format
    let p: MuscleParams =
        toml::from_str(&std::fs::read_to_string(out.join("lumped.params.toml")).unwrap()).unwrap();
    assert_eq!(p.f_max, f_max);
    assert_eq!(p.pennation_opt, 0.43633231); // not fitted: the library value
    // muscles.toml is a [model.muscles.<name>] table for problem files
    let t: toml::Table =
        toml::from_str(&std::fs::read_to_string(out.join("muscles.toml")).unwrap()).unwrap();
    assert_eq!(
        t["model"]["muscles"]["lumped"]["f_max"].as_float(),
        Some(f_max)
    );
    let svg = std::fs::read_to_string(out.join("torque.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("isokinetic_240"));
}

/// Two identical muscles whose F_o are both fitted: only their sum reaches the torque, so the
/// reduced Hessian is singular along (+1, -1) (reference: that algebraic identity). Both start at
/// the same value: the objective is flat along F1 + F2 = const, so from unequal starts the fit
/// may end anywhere on that line, also on a bound (seen: F1 at its 500 N bound from 2600/2500),
/// where one parameter is determined by the bound and nothing is singular.
#[test]
fn identical_muscles_give_a_near_singular_warning_with_its_direction() {
    let base = std::fs::read_to_string("problems/fit_synthetic.toml").unwrap();
    let i = base.find("[parameters.f_max]").unwrap();
    let j = base.find("[[trial]]").unwrap();
    let text = format!(
        "{}[[muscle]]\nname = \"twin\"\nlibrary = \"gait10dof18musc/soleus_r\"\n\
         moment_arm = [0.05]\nlength_at_zero = 0.29\n\n\
         [parameters.\"lumped.f_max\"]\nlower = 500.0\nupper = 10000.0\nstart = 2550.0\n\
         [parameters.\"twin.f_max\"]\nlower = 500.0\nupper = 10000.0\nstart = 2550.0\n\n{}",
        &base[..i],
        // the isometric trials on a coarser mesh are enough (and fast)
        base[j..base.find("[[trial]]\nname = \"isokinetic_60\"").unwrap()].to_string()
            + "[settings]\nintervals = 20\n"
    );
    let p = fit::from_text(&text, "twins.toml", "twins", Path::new("problems")).unwrap();
    let r = fit::fit(&p).unwrap();
    let w = r
        .warnings
        .iter()
        .find(|w| w.kind == "near_singular")
        .unwrap_or_else(|| panic!("no near_singular warning: {:?}", r.warnings));
    assert!(w.message.starts_with("not identifiable"), "{}", w.message);
    assert_eq!(w.parameters, ["lumped.f_max", "twin.f_max"]);
    let d = w.direction.as_ref().unwrap();
    // (dF1/F1, dF2/F2) along F1 dF1/F1 + F2 dF2/F2 = 0
    let (f1, f2) = (r.params[0].value, r.params[1].value);
    assert!(
        (f1 * d[0] + f2 * d[1]).abs() < 1e-3 * (f1 * d[0]).abs(),
        "{d:?}"
    );
    assert!(r.params.iter().all(|q| q.se.is_none()), "{:?}", r.params);
    assert!(r.covariance_note.is_some());
}

/// R^2 recomputed from a trial's measured and model torques (the definition,
/// `1 - SS_res / SS_tot`), independent of the library's.
fn r2_of(t: &fit::TrialResult) -> f64 {
    let mean = t.measured.iter().sum::<f64>() / t.measured.len() as f64;
    let res: f64 = t
        .measured
        .iter()
        .zip(&t.model)
        .map(|(m, y)| (m - y).powi(2))
        .sum();
    let tot: f64 = t.measured.iter().map(|m| (m - mean).powi(2)).sum();
    1.0 - res / tot
}

/// Issue 13, item 9: with F_o held at a tenth of the generating 4000 N the model cannot
/// reproduce the synthetic torques: every trial whose recomputed R^2 is below 0.5 gets a
/// `poor_fit` warning naming it (and no other trial does), printed in the report.
#[test]
fn poor_per_trial_r2_is_flagged_by_name() {
    let mut p = fit::load(Path::new("problems/fit_synthetic.toml")).unwrap();
    let j = p.params.iter().position(|d| d.name == "f_max").unwrap();
    p.params[j].start = 400.0;
    p.params[j].bounds = hilltop_collocation::Bounds::fixed(400.0);
    let r = fit::fit(&p).unwrap();
    let poor: Vec<&str> = r
        .trials
        .iter()
        .chain(&r.predictions)
        .filter(|t| r2_of(t) < 0.5)
        .map(|t| t.name.as_str())
        .collect();
    assert!(!poor.is_empty());
    let flagged: Vec<&str> = r
        .warnings
        .iter()
        .filter(|w| w.kind == "poor_fit")
        .map(|w| {
            let name = w.message.split('`').nth(1).unwrap();
            assert!(
                (w.value
                    - r2_of(
                        r.trials
                            .iter()
                            .chain(&r.predictions)
                            .find(|t| t.name == name)
                            .unwrap()
                    ))
                .abs()
                    < 1e-9
            );
            name
        })
        .collect();
    assert_eq!(flagged, poor);
    let text = fit::report::text(&p, &r);
    assert!(
        text.contains(&format!(
            "warning [poor_fit]: fitted trial `{}`: R^2 = ",
            poor[0]
        )),
        "{text}"
    );
    // the good fit has none
    let good = fit::fit(&fit::load(Path::new("problems/fit_synthetic.toml")).unwrap()).unwrap();
    assert!(good.trials.iter().all(|t| r2_of(t) >= 0.5));
    assert!(!good.warnings.iter().any(|w| w.kind == "poor_fit"));
}

/// Issue 13, item 9: an iterate that never converged (max_iter = 1) gets `not_converged` and no
/// `on_bound` hint, even for a parameter that sits on its bound.
#[test]
fn unconverged_fit_has_no_on_bound_hint() {
    let mut p = fit::load(Path::new("problems/fit_synthetic.toml")).unwrap();
    p.settings.max_iter = 1;
    let j = p.params.iter().position(|d| d.name == "f_max").unwrap();
    // F_o capped at half the generating 4000 N: the data push it onto the cap at once
    p.params[j].bounds.upper = 2000.0;
    p.params[j].start = 2000.0;
    let r = fit::fit(&p).unwrap();
    assert!(!r.success);
    // the iterate has a parameter on its bound (the case the hint used to fire on)
    assert!(r.params.iter().any(|q| q.on_bound), "{:?}", r.params);
    assert!(r.warnings.iter().any(|w| w.kind == "not_converged"));
    assert!(
        !r.warnings.iter().any(|w| w.kind == "on_bound"),
        "{:?}",
        r.warnings
    );
}

/// Issue 13, item 9: the note of a singular trial KKT block blames a free excitation only when
/// some trial has one. (No small fit reaches that branch: a free excitation without effort
/// penalty still gives a nonsingular block and a near-singular reduced Hessian instead, so the
/// note is checked on the trials of fit_synthetic.toml, all prescribed, and with one made free.)
#[test]
fn free_excitation_hint_only_with_a_free_excitation() {
    use hilltop_fit::terms::Excitation;
    let e = "the KKT block of trial 1 is singular";
    let mut p = fit::load(Path::new("problems/fit_synthetic.toml")).unwrap();
    assert!(
        p.trials
            .iter()
            .all(|t| matches!(t.excitation, Excitation::Prescribed { .. }))
    );
    assert_eq!(fit::singular_kkt_note(e, &p.trials), e);
    p.trials[3].excitation = Excitation::Free { effort: 0.0 };
    assert_eq!(
        fit::singular_kkt_note(e, &p.trials),
        format!("{e} (free excitation without effort penalty?)")
    );
}

/// Issue 13, item 9: `fit --synthesize` into a path that is a file (or below one) is bad input,
/// exit 3 naming the argument, as in the other commands.
#[test]
fn synthesize_into_a_file_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("plain");
    std::fs::write(&f, "x").unwrap();
    for target in [f.clone(), f.join("sub")] {
        let st = assert_cmd::Command::cargo_bin("hilltop")
            .unwrap()
            .args(["fit", "--synthesize"])
            .arg(&target)
            .output()
            .unwrap();
        assert_eq!(st.status.code(), Some(3));
        assert_eq!(
            String::from_utf8_lossy(&st.stderr),
            format!(
                "error: --synthesize: `{}` is not a directory; expected a directory (created if missing) for the synthetic trials\n",
                f.display()
            )
        );
    }
}
