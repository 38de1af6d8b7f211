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
