//! `hilltop fit` on synthetic dynamometry generated from known parameters
//! (problems/data/fit_synthetic, `hilltop fit --synthesize`): recovery of F_o, L_o, L_u, and
//! the identifiability warnings when F_o and the moment-arm scale are both free.

use std::path::Path;

use hilltop_fit::{self as fit, synth};

fn problem(extra: &str) -> fit::FitProblem {
    from_text(std::fs::read_to_string("problems/fit_synthetic.toml").unwrap() + extra)
}

fn from_text(text: String) -> fit::FitProblem {
    fit::from_text(
        &text,
        "fit_synthetic.toml",
        "fit_synthetic",
        Path::new("problems"),
    )
    .unwrap()
}

/// Reference: the generating values of crates/fit/src/synth.rs (F_o = 4000 N, L_o = 0.055 m,
/// L_u = 0.24 m), data with 1% noise; the fit starts 28%, 9% and 4% away (library soleus).
#[test]
fn recovers_known_parameters_within_two_percent_and_inside_the_intervals() {
    let p = problem("");
    let r = fit::fit(&p).unwrap();
    assert!(r.success, "status {}", r.status);
    let truth = [
        ("f_max", synth::TRUE_F_MAX),
        ("l_opt", synth::TRUE_L_OPT),
        ("l_slack", synth::TRUE_L_SLACK),
    ];
    for (name, t) in truth {
        let q = r.params.iter().find(|q| q.name == name).unwrap();
        let rel = (q.value - t).abs() / t;
        assert!(
            rel < 0.02,
            "{name} = {} vs true {t} ({:.2}%)",
            q.value,
            100.0 * rel
        );
        let (lo, hi) = q.interval.expect("an interval");
        assert!(lo <= t && t <= hi, "{name}: true {t} outside [{lo}, {hi}]");
        assert!(
            (q.start - t).abs() / t > 0.03,
            "{name} started at the truth"
        );
    }
    // the residuals are at the noise level (1% of each trial's peak): the model is right
    for t in &r.trials {
        let pct = t.rms / t.peak;
        assert!(pct < 0.015, "{}: RMS {:.2}% of peak", t.name, 100.0 * pct);
    }
    // no bound, singularity or convergence warnings (L_o and L_u are correlated, about -0.97:
    // both move the fiber length at a given angle, which the report says)
    assert!(
        r.warnings.iter().all(|w| w.kind == "high_correlation"),
        "unexpected warnings: {:?}",
        r.warnings
    );
}

/// With F_o and the moment-arm scale free (torque ~ r F_o), the two trade off: the report
/// must flag them. Reference: the structure of the model (torque = s r(q) F_SEC with F_SEC
/// proportional to F_o at fixed normalized states).
#[test]
fn flags_f_max_and_moment_arm_scale_as_poorly_identifiable() {
    let p = problem("\n[parameters.moment_arm_scale]\nlower = 0.5\nupper = 2.0\n");
    let r = fit::fit(&p).unwrap();
    assert!(r.success, "status {}", r.status);
    let w = r
        .warnings
        .iter()
        .find(|w| {
            w.kind == "high_correlation"
                && w.parameters.contains(&"f_max".to_string())
                && w.parameters.contains(&"moment_arm_scale".to_string())
        })
        .unwrap_or_else(|| panic!("no f_max / moment_arm_scale warning in {:?}", r.warnings));
    assert!(w.value < -0.95, "correlation {}", w.value);
    assert!(
        w.message
            .contains("`f_max` and `moment_arm_scale` are correlated")
    );
    // the weakest direction of the reduced Hessian mixes the two
    let (l, v) = &r.eigen[0];
    let i = r.eigen_names.iter().position(|n| n == "f_max").unwrap();
    let j = r
        .eigen_names
        .iter()
        .position(|n| n == "moment_arm_scale")
        .unwrap();
    assert!(v[i].abs() > 0.2 && v[j].abs() > 0.2, "direction {v:?}");
    assert!(*l < 1e-4, "smallest relative eigenvalue {l}");
    // and it is in summary.json
    let js = hilltop_fit::report::summary_json(&p, &r);
    let ws = js["warnings"].as_array().unwrap();
    assert!(
        ws.iter()
            .any(|w| w["kind"] == "high_correlation" && w["parameters"][1] == "moment_arm_scale")
    );
}

/// The committed data are what the generator writes (fixed seed).
#[test]
fn generator_reproduces_the_committed_files() {
    let dir = tempfile::tempdir().unwrap();
    let files = synth::write(dir.path()).unwrap();
    assert_eq!(files.len(), 9);
    for f in files {
        let name = f.file_name().unwrap();
        let committed = std::fs::read(Path::new("problems/data/fit_synthetic").join(name))
            .unwrap_or_else(|_| panic!("{} is not committed", name.to_string_lossy()));
        assert_eq!(
            std::fs::read(&f).unwrap(),
            committed,
            "{}",
            name.to_string_lossy()
        );
    }
}

/// The fit text with explicit starting values `(F_o, L_o, L_u)`.
fn with_starts(f: f64, lo: f64, lu: f64) -> fit::FitProblem {
    let text = std::fs::read_to_string("problems/fit_synthetic.toml")
        .unwrap()
        .replace(
            "[parameters.f_max]\n",
            &format!("[parameters.f_max]\nstart = {f}\n"),
        )
        .replace(
            "[parameters.l_opt]\n",
            &format!("[parameters.l_opt]\nstart = {lo}\n"),
        )
        .replace(
            "[parameters.l_slack]\n",
            &format!("[parameters.l_slack]\nstart = {lu}\n"),
        );
    from_text(text)
}

/// Issue 15: the fit reaches the same parameters (1e-4 relative) from starts 30 % below the
/// library soleus in all three parameters, and 30 % above in F_o and L_o (L_u + 30 % = 0.325 m
/// is outside its bounds [0.15, 0.30]; it stays at the library 0.25 m). Reference: the fit
/// from the library start (itself checked against the generating values above).
#[test]
fn same_parameters_from_starts_thirty_percent_off() {
    let base = fit::fit(&problem("")).unwrap();
    assert!(base.success, "library start: {}", base.status);
    let (f, lo, lu) = (5137.0, 0.05, 0.25);
    for (what, p) in [
        ("-30 %", with_starts(0.7 * f, 0.7 * lo, 0.7 * lu)),
        ("+30 % (F_o, L_o)", with_starts(1.3 * f, 1.3 * lo, lu)),
    ] {
        let r = fit::fit(&p).unwrap();
        assert!(
            r.success,
            "{what}: {} after {} iterations",
            r.status, r.iterations
        );
        for (a, b) in r.params.iter().zip(&base.params) {
            let rel = (a.value - b.value).abs() / b.value.abs();
            assert!(
                rel < 1e-4,
                "{what}: {} = {} vs {} from the library start",
                a.name,
                a.value,
                b.value
            );
        }
    }
}
