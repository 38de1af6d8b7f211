//! The musculoskeletal adapter (hilltop-model pieces as collocation terms) on the model files of
//! problems/models: every Jacobian and Hessian entry of the transcribed NLP against central
//! finite differences of the NLP's own values (issue 5, derivative checker on the arm26 and
//! gait2d blocks), and the adapter's rows against hilltop-model's directly assembled residual.

use std::sync::Arc;

use hilltop_body::Model as Body;
use hilltop_collocation::musculoskeletal::musculoskeletal_model;
use hilltop_collocation::{
    CheckSettings, CollocationNlp, Duration, Ocp, Phase, Scheme, Transcription, check_derivatives,
    random_point,
};
use hilltop_model::{MuscleMapping, MusculoskeletalModel};

fn model(name: &str) -> Arc<MusculoskeletalModel> {
    let path = format!(
        "{}/../../problems/models/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap();
    let body = Body::from_toml_str(&text).unwrap();
    Arc::new(MusculoskeletalModel::new(body, &MuscleMapping::default()).unwrap())
}

/// A minimum-effort phase of `name` with a free duration (so the duration's derivatives are
/// checked too).
fn ocp(name: &str, msk: Arc<MusculoskeletalModel>) -> Ocp {
    let m = Arc::new(musculoskeletal_model(name, msk).unwrap());
    let controls: Vec<String> = m.controls.iter().map(|c| c.name.clone()).collect();
    let mut ph = Phase::new(
        name,
        m,
        Duration::Free {
            bounds: hilltop_collocation::Bounds::new(0.2, 2.0),
            guess: 0.5,
        },
    );
    let w: Vec<(&str, f64)> = controls.iter().map(|c| (c.as_str(), 1.0)).collect();
    ph.minimize_effort(&w).unwrap();
    Ocp::single(ph)
}

fn check(name: &str, schemes: &[Scheme], n: usize, seeds: &[u64], settings: &CheckSettings) {
    let msk = model(name);
    let ocp = ocp(name, msk.clone());
    for &scheme in schemes {
        let mut nlp = CollocationNlp::new(&ocp, Transcription::new(scheme, n)).unwrap();
        for &seed in seeds {
            let (mut x, lambda) = random_point(&nlp, seed);
            if name == "gait2d" {
                x = near_default_pose(&nlp, &x, seed, &msk);
            }
            let rep = check_derivatives(&mut nlp, &x, 0.7, &lambda, settings).unwrap();
            println!("{name} {scheme:?} seed {seed}: {rep}");
            assert!(rep.passed, "{name} {scheme:?} seed {seed}: {rep}");
            // nothing outside the computed patterns
            assert!(
                rep.worst.iter().all(|e| e.in_pattern || e.error < 1e-9),
                "{rep}"
            );
        }
    }
}

/// `x` with every coordinate moved to the model's default pose (feet on the ground) plus up to
/// +-0.1 rad (+-5 mm for the pelvis translations) and speeds within +-0.5: at arbitrary poses
/// within the coordinate ranges the feet sink deep into the ground, contact forces reach 1e8 N
/// and the finite differences drown in roundoff (eps |F| / h).
fn near_default_pose(
    nlp: &CollocationNlp,
    x: &[f64],
    seed: u64,
    msk: &MusculoskeletalModel,
) -> Vec<f64> {
    let body = msk.body();
    let q0 = body.default_q();
    let mut trajs = nlp.trajectories(x);
    let mut r = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut unit = move || {
        r ^= r << 13;
        r ^= r >> 7;
        r ^= r << 17;
        (r >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let t = &mut trajs[0];
    for (k, c) in body.coordinates().iter().enumerate() {
        let qi = t.state_names.iter().position(|n| *n == c.name).unwrap();
        let vi = t
            .state_names
            .iter()
            .position(|n| *n == format!("{}_dot", c.name))
            .unwrap();
        let amp = if c.name.starts_with("pelvis_t") {
            0.005
        } else {
            0.1
        };
        for node in t.states.iter_mut() {
            node[qi] = q0[k] + amp * unit();
            node[vi] = 0.5 * unit();
        }
        for v in t.state_derivatives.iter_mut() {
            v[qi] = 0.5 * unit();
            v[vi] = 2.0 * unit();
        }
    }
    nlp.initial_guess(&trajs).unwrap()
}

/// For the OpenSim-based models, ten times the default thresholds: their stiff tendons
/// (`k1 = F_o / (U_0 L_u)^2` up to 3e7 N/m^2) make the C1 kink of Eq. 8 at slack visible to
/// central differences whenever a random tendon length falls within a step of `L_u` (error up to
/// `k1 h / 2` in dF/dL); at the checked points the largest errors were 6.6e-7 (arm26 Jacobian) to
/// 4.3e-6 (gait2d Hessian), printed by the test.
fn loose() -> CheckSettings {
    CheckSettings {
        tolerance: 1e-5,
        hessian_tolerance: 1e-4,
        ..CheckSettings::default()
    }
}

#[test]
fn small_models_derivatives_match_finite_differences() {
    let d = CheckSettings::default();
    check("hanging_mass", &Scheme::ALL, 4, &[1, 2], &d);
    check("pendulum", &Scheme::ALL, 4, &[3, 4], &d);
}

#[test]
fn arm26_derivatives_match_finite_differences() {
    check("arm26", &Scheme::ALL, 3, &[5, 6], &loose());
}

#[test]
fn gait2d_derivatives_match_finite_differences() {
    let schemes = [Scheme::BackwardEuler, Scheme::Trapezoidal];
    check("gait2d", &schemes, 2, &[7], &loose());
}

#[test]
fn adapter_rows_are_the_model_residual() {
    // The dynamics rows of a backward-Euler NLP at N = 1 are F(X_1, (X_1 - X_0)/h, U_1) with
    // the residual assembled by hilltop-model directly from hilltop-body and hilltop-muscle
    // (`implicit_residual`, not from the pieces).
    for name in ["arm26", "gait2d"] {
        let msk = model(name);
        let m = Arc::new(musculoskeletal_model(name, msk.clone()).unwrap());
        let ph = Phase::new(name, m, Duration::Fixed(0.5));
        let ocp = Ocp::single(ph);
        let mut nlp =
            CollocationNlp::new(&ocp, Transcription::new(Scheme::BackwardEuler, 1)).unwrap();
        let (x, _) = random_point(&nlp, 11);
        let (nx, nu) = (msk.n_states(), msk.n_controls());
        let mut c = vec![0.0; hilltop_sqp::Nlp::num_constraints(&nlp)];
        hilltop_sqp::Nlp::constraints(&mut nlp, &x, &mut c).unwrap();
        let (x0, x1, u) = (&x[..nx], &x[nx..2 * nx], &x[2 * nx..2 * nx + nu]);
        let xdot: Vec<f64> = x0.iter().zip(x1).map(|(a, b)| (b - a) / 0.5).collect();
        let mut f = vec![0.0; nx];
        msk.implicit_residual(x1, &xdot, u, &mut f).unwrap();
        for (i, (ci, fi)) in c[..nx].iter().zip(&f).enumerate() {
            assert!(
                (ci - fi).abs() <= 1e-9 * (1.0 + fi.abs()),
                "{name} row {} : {ci} vs {fi}",
                msk.residual_names()[i]
            );
        }
    }
}
