//! Finite-difference check (hilltop-collocation's `check_derivatives`) of every derivative of
//! the fit's NLP: the muscle rows and torque error with many fitted parameters as `Var::Param`
//! inputs, a free-excitation trial with effort, and priors.

use std::sync::Arc;

use hilltop_collocation::{CheckSettings, CollocationNlp, check_derivatives};
use hilltop_fit::{self as fit, terms};

#[test]
fn fit_nlp_derivatives_match_finite_differences() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    // a short isokinetic-like trial (moving angle) and an isometric one with free excitation
    let mut s = String::from("time,angle_deg,torque\n");
    for k in 0..=20 {
        let t = k as f64 * 0.01;
        s.push_str(&format!("{t},{},{}\n", -10.0 + 100.0 * t, 100.0 + 50.0 * t));
    }
    std::fs::write(dir.join("move.csv"), &s).unwrap();
    let text = r#"
[[muscle]]
name = "m"
library = "gait10dof18musc/soleus_r"
params = { f_max = 4000.0, tau_act = 0.03, tau_deact = 0.05 }
model = { pec = "parallel_to_cc" }
moment_arm = [0.05, -0.01, 0.002]

[parameters.f_max]
lower = 1000.0
upper = 10000.0
prior = { mean = 4000.0, sd = 500.0 }
[parameters.l_opt]
lower = 0.02
upper = 0.1
[parameters.l_slack]
lower = 0.15
upper = 0.35
[parameters.u0]
lower = 0.01
upper = 0.1
[parameters.vmax]
lower = 3.0
upper = 20.0
[parameters.tau_act]
lower = 0.005
upper = 0.1
[parameters.pennation_opt]
lower = 0.0
upper = 0.8
prior = { mean = 0.4, sd = 0.1 }
[parameters.pec_strain]
lower = 0.2
upper = 1.0
[parameters.moment_arm_scale]
lower = 0.5
upper = 2.0
[parameters.length_at_zero]
lower = 0.2
upper = 0.4

[[trial]]
name = "moving"
file = "move.csv"
kind = "free"
angle_column = "angle_deg"
angle_unit = "deg"
excitation = { type = "maximal", onset = 0.05, rest = 0.05 }

[[trial]]
name = "effort"
file = "move.csv"
kind = "free"
angle_column = "angle_deg"
angle_unit = "deg"
excitation = { type = "free", effort = 0.01 }

[settings]
intervals = 8
"#;
    let p = fit::from_text(text, "fit.toml", "fit", dir).unwrap();
    let start: Vec<f64> = p.params.iter().map(|q| q.start).collect();
    let model = p.model.clone();
    for scheme in hilltop_collocation::Scheme::ALL {
        let ocp = terms::ocp("d", &Arc::clone(&model), &p.params, &p.trials, 0.3, scheme);
        let tr = hilltop_collocation::Transcription::new(scheme, 8);
        let mut nlp = CollocationNlp::new(&ocp, tr).unwrap();
        let guesses: Vec<_> = p
            .trials
            .iter()
            .map(|t| fit::guess(&model, &start, t, scheme))
            .collect();
        let mut x = nlp.initial_guess(&guesses).unwrap();
        // move off the equilibrium guess so every term is away from its special points
        for (i, v) in x.iter_mut().enumerate() {
            *v *= 1.0 + 0.01 * ((i * 7919 % 13) as f64 / 13.0 - 0.5);
        }
        let m = hilltop_sqp::Nlp::num_constraints(&nlp);
        let lambda: Vec<f64> = (0..m).map(|i| ((i * 31 % 17) as f64 - 8.0) / 8.0).collect();
        let rep = check_derivatives(&mut nlp, &x, 0.7, &lambda, &CheckSettings::default()).unwrap();
        eprintln!("{scheme:?}: {rep}");
        assert!(rep.passed, "{scheme:?}: {rep}");
        assert!(rep.entries_checked > 1000, "{}", rep.entries_checked);
    }
}
