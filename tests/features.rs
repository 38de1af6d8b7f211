//! Every goal, constraint and boundary-condition type of the problem format, on the issue-4
//! pendulum: the NLP builds, its derivatives pass hilltop-collocation's finite-difference
//! checker, and each goal's value at a chosen point equals an independent calculation.

use std::path::Path;

use hilltop_collocation::{
    CheckSettings, CollocationNlp, Scheme, Transcription, check_derivatives, random_point,
};
use hilltop_problem::{build_ocp, from_text, load};

fn problems() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

/// The pendulum with every goal type; the data files are written into `dir`.
fn everything(dir: &Path, duration: &str) -> String {
    // reference coordinate and torque, constant in time
    std::fs::write(dir.join("q.csv"), "time,q\n0,0.4\n2,0.4\n").unwrap();
    std::fs::write(dir.join("torque.csv"), "time,torque\n0,3\n2,3\n").unwrap();
    format!(
        r#"name = "everything"
[model]
file = "{models}/pendulum.toml"
[transcription]
intervals = 8
[[phase]]
duration = {duration}
[phase.bounds]
"*_a" = [0.01, 1.0]
"*_l" = [0.3, 1.7]
"*_e" = [0.01, 1.0]
[phase.start]
q = 0.0
[phase.equilibrium]
fibers = ["muscle1"]
activations = true
[[phase.periodic]]
end = ["*_a"]
[[phase.periodic]]
end = ["muscle1_l"]
start = ["muscle2_l"]
sign = 1.0
offset = 0.1
[[goal]]
type = "effort"
weights = {{ muscle2_e = 2.0 }}
[[goal]]
type = "track_states"
file = "{dir}/q.csv"
weight = 3.0
[[goal]]
type = "track_torque"
file = "{dir}/torque.csv"
coordinate = "q"
weight = 0.5
[[goal]]
type = "metabolic_energy"
normalize = "body_mass"
weight = 0.01
[[goal]]
type = "final_time"
weight = 2.0
[[constraint]]
type = "average_speed"
coordinate = "q"
min = 0.5
max = 3.0
"#,
        models = problems().join("models").display(),
        dir = dir.display()
    )
}

#[test]
fn derivatives_of_every_goal_and_constraint_pass_the_checker() {
    let dir = tempfile::tempdir().unwrap();
    for duration in ["0.6", "{ min = 0.4, max = 1.0 }"] {
        let p = from_text(
            &everything(dir.path(), duration),
            "everything.toml",
            dir.path(),
        )
        .unwrap();
        let ocp = build_ocp(&p);
        for scheme in Scheme::ALL {
            let mut nlp = CollocationNlp::new(&ocp, Transcription::new(scheme, 8)).unwrap();
            let (mut x, lambda) = random_point(&nlp, 7);
            // Fiber lengths that keep the tendons 2 % beyond slack: at random lengths the
            // muscle forces reach 1e4 N and the checker's finite differences of the whole
            // objective lose more digits to roundoff than its tolerance allows.
            let lay = nlp.layout(0).clone();
            let q = p.dynamics.state("q").unwrap();
            for (m, mu) in p.model.muscles.iter().enumerate() {
                let li = p.dynamics.state(&format!("muscle{}_l", m + 1)).unwrap();
                for k in 0..=8 {
                    let lm = p.model.body.muscle_length(m, &[x[lay.state(k, q)]]);
                    let l = (lm - 1.02 * mu.params.l_slack) / mu.params.l_opt;
                    x[lay.state(k, li)] = l + 0.002 * ((k * 7 + m) % 5) as f64;
                }
            }
            let rep =
                check_derivatives(&mut nlp, &x, 0.7, &lambda, &CheckSettings::default()).unwrap();
            println!(
                "{duration} {scheme:?}: worst relative error gradient {:.1e}, Jacobian {:.1e}, Hessian {:.1e} ({} entries)",
                rep.gradient_max, rep.jacobian_max, rep.hessian_max, rep.entries_checked
            );
            assert!(
                rep.passed,
                "{duration} {scheme:?}: gradient {:.1e} jacobian {:.1e} hessian {:.1e}; worst {:?}",
                rep.gradient_max,
                rep.jacobian_max,
                rep.hessian_max,
                rep.worst.first()
            );
        }
    }
}

#[test]
fn goal_values_match_independent_calculations() {
    let dir = tempfile::tempdir().unwrap();
    let p = from_text(
        &everything(dir.path(), "0.6"),
        "everything.toml",
        dir.path(),
    )
    .unwrap();
    assert_eq!(
        p.goals.iter().map(|g| g.name.as_str()).collect::<Vec<_>>(),
        [
            "effort",
            "track_states",
            "track_torque",
            "metabolic_energy",
            "final_time"
        ]
    );
    let ocp = build_ocp(&p);
    let mut nlp = CollocationNlp::new(&ocp, Transcription::new(Scheme::BackwardEuler, 8)).unwrap();
    // a constant state: q = 0.3, q_dot = 0, a = (0.2, 0.3), l = (0.9, 1.1); e = (0.2, 0.3)
    let lay = nlp.layout(0).clone();
    let mut x = vec![0.0; lay.end];
    let xs = [0.3, 0.0, 0.2, 0.9, 0.3, 0.8];
    let names = [
        "q",
        "q_dot",
        "muscle1_a",
        "muscle1_l",
        "muscle2_a",
        "muscle2_l",
    ];
    let idx: Vec<usize> = names.iter().map(|n| p.dynamics.state(n).unwrap()).collect();
    for k in 0..=8 {
        for (v, &i) in xs.iter().zip(&idx) {
            x[lay.state(k, i)] = *v;
        }
    }
    let (e1, e2) = (
        p.dynamics.control("muscle1_e").unwrap(),
        p.dynamics.control("muscle2_e").unwrap(),
    );
    for c in lay.points() {
        x[lay.control(c, e1)] = 0.2;
        x[lay.control(c, e2)] = 0.3;
    }
    let b = nlp.objective_breakdown(&x).unwrap();
    let get = |n: &str| b.iter().find(|(l, _)| l == n).map_or(0.0, |(_, v)| *v);
    let t = 0.6;
    // effort: T (0.2^2 + 2 * 0.3^2)
    assert!((get("effort") - t * (0.04 + 2.0 * 0.09)).abs() < 1e-14);
    // tracking: 3 T (0.3 - 0.4)^2
    assert!((get("track_states") - 3.0 * t * 0.01).abs() < 1e-14);
    // final time: 2 T
    assert_eq!(get("final_time"), 2.0 * t);
    // torque: 0.5 T (sum_i r_i F_i - 3)^2 with hilltop-muscle forces at L_m = L0 - r q
    let file = load(&problems().join("pendulum.toml")).unwrap();
    let m = &file.model.muscles;
    let f1 = m[0].muscle_force(0.9, 0.0, 0.3525 - 0.04 * 0.3, 0.0);
    let f2 = m[1].muscle_force(0.8, 0.0, 0.287 + 0.03 * 0.3, 0.0);
    let tau = 0.04 * f1 - 0.03 * f2;
    assert!(f1 > 0.0 && f2 > 0.0);
    let want = 0.5 * t * (tau - 3.0).powi(2);
    assert!(
        (get("track_torque") - want).abs() < 1e-12 * want.max(1.0),
        "{} vs {want}",
        get("track_torque")
    );
    // metabolic, isometric: 0.01 T sum a F_o L_o v_max 0.054 / mass (Eq. 33 at zero speed)
    let rate = 0.2 * 1500.0 * 0.08 * 12.0 * 0.054 + 0.3 * 1000.0 * 0.10 * 12.0 * 0.054;
    let want = 0.01 * t * rate / 4.0;
    assert!(
        (get("metabolic_energy") - want).abs() < 1e-12,
        "{} vs {want}",
        get("metabolic_energy")
    );
}

#[test]
fn inline_model_equals_the_model_file() {
    let model = std::fs::read_to_string(problems().join("models/hanging_mass.toml")).unwrap();
    // the model file's keys, moved under [model.inline]
    let mut inline = String::from("[model.inline]\n");
    for l in model.lines() {
        let l = l.trim_end();
        if l.starts_with('#') || l.is_empty() {
            continue;
        }
        if let Some(t) = l.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
            inline.push_str(&format!("[[model.inline.{t}]]\n"));
        } else if let Some(t) = l.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
            inline.push_str(&format!("[model.inline.{t}]\n"));
        } else {
            inline.push_str(l);
            inline.push('\n');
        }
    }
    let file = std::fs::read_to_string(problems().join("hanging_mass.toml")).unwrap();
    let body = file.replace(
        "[model]\nfile = \"models/hanging_mass.toml\"\n",
        "[model]\n",
    );
    let text = body.replace(
        "[model.muscle_model]",
        &format!("{inline}[model.muscle_model]"),
    );
    let a = load(&problems().join("hanging_mass.toml")).unwrap();
    let b = from_text(&text, "inline.toml", &problems()).unwrap();
    assert_eq!(b.model.origin, "inline");
    assert_eq!(a.model.description, b.model.description);
    assert_eq!(a.model.muscles, b.model.muscles);
    let (oa, ob) = (build_ocp(&a), build_ocp(&b));
    let tr = Transcription::new(Scheme::Midpoint, 10);
    let (na, nb) = (
        CollocationNlp::new(&oa, tr).unwrap(),
        CollocationNlp::new(&ob, tr).unwrap(),
    );
    assert_eq!(na.sizes(), nb.sizes());
}

#[test]
fn muscle_overrides_library_and_formalism_reach_the_muscles() {
    let base = std::fs::read_to_string(problems().join("pendulum.toml")).unwrap();
    let text = format!(
        "{base}\n[model.muscles.muscle1]\nf_max = 1234.0\ntau_act = 0.02\nmodel = {{ force_length = \"hatze\" }}\n\
         [model.muscles.muscle2]\nlibrary = \"gait10dof18musc/soleus_r\"\n"
    );
    // The musculoskeletal adapter solves any muscles; the hand-written built-in pendulum
    // (`dynamics = "builtin"`) refuses them with a message that names the muscle.
    let p = from_text(&text, "o.toml", &problems()).unwrap();
    assert_eq!(p.model.muscles[0].params.f_max, 1234.0);
    let builtin = text.replace("[model]\n", "[model]\ndynamics = \"builtin\"\n");
    let err = from_text(&builtin, "o.toml", &problems()).unwrap_err();
    assert!(err.message.contains("built-in test"), "{err}");
    assert!(err.message.contains("muscle `muscle1`"), "{err}");
    let model = hilltop_problem::resolve::resolve_model_only(&text, &problems()).unwrap();
    let m = &model.muscles;
    assert_eq!(m[0].params.f_max, 1234.0);
    assert_eq!(m[0].params.tau_act, Some(0.02));
    assert_eq!(m[0].params.l_opt, 0.08); // from the model file
    assert_eq!(
        m[0].model.force_length,
        hilltop_muscle::ForceLengthModel::Hatze
    );
    assert!(!m[0].model.pennation); // from [model.muscle_model]
    assert_eq!(
        m[1].model.force_length,
        hilltop_muscle::ForceLengthModel::Gaussian
    );
    assert_eq!(
        m[1].params,
        hilltop_muscle::library::get("gait10dof18musc/soleus_r").unwrap()
    );
}
