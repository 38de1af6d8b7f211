//! The derivative checker on both test problems, every scheme, at random points
//! (reference: central finite differences of the NLP's own values and gradients).

use hilltop_collocation::models::{HangingMass, Pendulum};
use hilltop_collocation::{
    CheckSettings, CollocationNlp, Ocp, Scheme, Transcription, check_derivatives, random_point,
};

fn check(ocp: &Ocp, scheme: Scheme, seeds: &[u64]) -> f64 {
    let mut nlp = CollocationNlp::new(ocp, Transcription::new(scheme, 6)).unwrap();
    let mut worst: f64 = 0.0;
    for &seed in seeds {
        let (x, lambda) = random_point(&nlp, seed);
        let rep = check_derivatives(&mut nlp, &x, 0.7, &lambda, &CheckSettings::default()).unwrap();
        println!("{} {scheme:?} seed {seed}: {rep}", ocp.name);
        assert!(rep.passed, "{rep}");
        assert!(
            rep.worst.iter().all(|e| e.in_pattern || e.error < 1e-9),
            "{rep}"
        );
        worst = worst.max(rep.max_error());
    }
    worst
}

#[test]
fn hanging_mass_derivatives_match_finite_differences() {
    let ocp = HangingMass::default().problem().unwrap();
    for scheme in Scheme::ALL {
        let w = check(&ocp, scheme, &[1, 2, 3]);
        assert!(w < 1e-5, "{scheme:?}: worst error {w:e}");
    }
}

#[test]
fn pendulum_derivatives_match_finite_differences() {
    let ocp = Pendulum::default().problem().unwrap();
    for scheme in Scheme::ALL {
        let w = check(&ocp, scheme, &[4, 5, 6]);
        assert!(w < 1e-5, "{scheme:?}: worst error {w:e}");
    }
}
