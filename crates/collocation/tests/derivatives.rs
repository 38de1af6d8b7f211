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

/// `min x0^2 x1` s.t. `c0 = x0 x1`, with a deliberately wrong Hessian entry and a Jacobian
/// pattern that misses `dc0/dx1`: the checker must name both.
struct Broken;
impl hilltop_sqp::Nlp for Broken {
    fn num_variables(&self) -> usize {
        2
    }
    fn num_constraints(&self) -> usize {
        1
    }
    fn variable_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l.fill(-1.0);
        u.fill(1.0);
    }
    fn constraint_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l[0] = 0.0;
        u[0] = 0.0;
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, hilltop_sqp::EvalError> {
        Ok(x[0] * x[0] * x[1])
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), hilltop_sqp::EvalError> {
        g[0] = 2.0 * x[0] * x[1];
        g[1] = x[0] * x[0];
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> Result<(), hilltop_sqp::EvalError> {
        c[0] = x[0] * x[1];
        Ok(())
    }
    fn jacobian_pattern(&self) -> hilltop_sqp::CscPattern {
        hilltop_sqp::CscPattern::from_entries(1, 2, &[(0, 0)])
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), hilltop_sqp::EvalError> {
        v[0] = x[1];
        Ok(())
    }
    fn hessian_pattern(&self) -> hilltop_sqp::CscPattern {
        hilltop_sqp::CscPattern::from_entries(2, 2, &[(0, 0), (0, 1)])
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        _lambda: &[f64],
        v: &mut [f64],
    ) -> Result<(), hilltop_sqp::EvalError> {
        v[0] = sigma * 2.0 * x[1];
        v[1] = sigma * 2.0 * x[0] + 0.5; // wrong: lambda term missing, 0.5 extra
        Ok(())
    }
    fn variable_name(&self, i: usize) -> String {
        format!("v{i}")
    }
    fn constraint_name(&self, i: usize) -> String {
        format!("row{i}")
    }
}

#[test]
fn checker_names_wrong_and_missing_entries() {
    let rep = check_derivatives(
        &mut Broken,
        &[0.3, -0.4],
        1.0,
        &[0.7],
        &CheckSettings::default(),
    )
    .unwrap();
    println!("{rep}");
    assert!(!rep.passed);
    assert!(rep.gradient_max < 1e-8);
    // dc0/dx1 = x0 = 0.3 is missing from the pattern.
    let miss = rep
        .worst
        .iter()
        .find(|e| e.kind == hilltop_collocation::DerivativeKind::Jacobian && !e.in_pattern)
        .expect("missing Jacobian entry reported");
    assert_eq!(
        (miss.row_name.as_str(), miss.col_name.as_str()),
        ("row0", "v1")
    );
    assert!((miss.reference - 0.3).abs() < 1e-6);
    // H01 should be 2 x0 + lambda = 1.3, the NLP says 1.1 (column v1 of the differenced
    // Lagrangian gradient; column v0 inherits the missing Jacobian entry).
    let h = rep
        .worst
        .iter()
        .find(|e| {
            e.kind == hilltop_collocation::DerivativeKind::Hessian && e.row == 0 && e.col == 1
        })
        .unwrap();
    assert!(
        (h.reference - 1.3).abs() < 1e-5 && (h.analytic - 1.1).abs() < 1e-12,
        "{h:?}"
    );
}
