//! The general machinery on a small problem that uses every feature the two test models do not:
//! two phases sharing a static parameter, a free duration, periodicity, tracking, path and
//! endpoint constraints, a generic integrand reading state derivatives and time, final time and a
//! parameter prior. Derivatives are checked against central finite differences; the
//! Gauss-Newton matrix is checked against the exact objective Hessian where they must agree.

use std::sync::Arc;

use hilltop_collocation::Var::*;
use hilltop_collocation::{
    Bounds, CheckSettings, CollocationError, CollocationNlp, Constraint, Duration, Goal,
    LinearTerm, Model, Ocp, ParameterInfo, Phase, Prior, Scalar, Scheme, Term, TermSpec, Tracked,
    Transcription, VarInfo, check_derivatives, random_point,
};
use hilltop_sqp::Nlp;

/// `m vdot + c v|v| + k sin x - u = 0` with the mass `m` a static parameter.
#[derive(Clone)]
struct Oscillator;
impl Term for Oscillator {
    fn num_inputs(&self) -> usize {
        4
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _: &[f64], out: &mut [T]) {
        let (vdot, v, xx, m) = (x[0], x[1], x[2], x[3]);
        out[0] = m * vdot + v * (v * v + 0.01).sqrt() * 0.3 + xx.sin() * 2.0;
    }
}

/// `x^2 + 0.1 v^2` (path constraint).
#[derive(Clone)]
struct Energy;
impl Term for Energy {
    fn num_inputs(&self) -> usize {
        2
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _: &[f64], out: &mut [T]) {
        out[0] = x[0] * x[0] + x[1] * x[1] * 0.1;
    }
}

/// `(xdot * t)^2 + exp(0.1 v)` (generic integrand with a state derivative and time).
#[derive(Clone)]
struct Weird;
impl Term for Weird {
    fn num_inputs(&self) -> usize {
        3
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _: &[f64], out: &mut [T]) {
        out[0] = (x[0] * x[1]).powi(2) + (x[2] * 0.1).exp();
    }
}

/// `x_end^2 + T x_start` (endpoint constraint).
#[derive(Clone)]
struct EndMix;
impl Term for EndMix {
    fn num_inputs(&self) -> usize {
        3
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _: &[f64], out: &mut [T]) {
        out[0] = x[0] * x[0] + x[2] * x[1];
    }
}

fn model() -> Arc<Model> {
    Arc::new(Model {
        name: "oscillator".into(),
        states: vec![VarInfo::new("x", -2.0, 2.0), VarInfo::new("v", -5.0, 5.0)],
        controls: vec![VarInfo::new("u", -3.0, 3.0)],
        parameters: vec!["mass".into()],
        residuals: vec!["kinematics".into(), "dynamics".into()],
        terms: vec![
            TermSpec::new(
                "kinematics",
                vec![0],
                vec![StateDot(0), State(1)],
                LinearTerm::new(2, vec![1.0, -1.0], vec![0.0]),
            )
            .linear(),
            TermSpec::new(
                "oscillator",
                vec![1],
                vec![StateDot(1), State(1), State(0), Param(0)],
                Oscillator,
            ),
            TermSpec::new(
                "actuator",
                vec![1],
                vec![Control(0)],
                LinearTerm::new(1, vec![-1.0], vec![0.0]),
            )
            .linear(),
        ],
    })
}

fn problem() -> Ocp {
    let m = model();
    // Phase 1: free duration, periodic x, path and endpoint constraints, generic integrand,
    // final time.
    let mut p1 = Phase::new(
        "free",
        m.clone(),
        Duration::Free {
            bounds: Bounds::new(0.5, 3.0),
            guess: 1.2,
        },
    );
    p1.fix_initial("v", 0.0).unwrap();
    p1.periodic("x", "x", 1.0, 0.0).unwrap();
    p1.minimize_effort(&[("u", 0.5)]).unwrap();
    p1.add_goal(Goal::Integrand {
        spec: TermSpec::new("weird", vec![], vec![StateDot(0), Time, State(1)], Weird),
        weight: 0.3,
        squared: false,
    });
    p1.add_goal(Goal::FinalTime { weight: 0.2 });
    p1.path_constraints.push(Constraint {
        spec: TermSpec::new("energy", vec![], vec![State(0), State(1)], Energy),
        lower: vec![f64::NEG_INFINITY],
        upper: vec![2.0],
    });
    p1.endpoint_constraints.push(Constraint {
        spec: TermSpec::new(
            "end mix",
            vec![],
            vec![FinalState(0), InitialState(0), Duration],
            EndMix,
        ),
        lower: vec![-1.0],
        upper: vec![1.0],
    });
    // Phase 2: fixed duration, tracking, antisymmetry, squared integrand.
    let mut p2 = Phase::new("tracking", m, Duration::Fixed(1.0));
    p2.periodic("v", "v", -1.0, 0.1).unwrap();
    p2.add_goal(Goal::Tracking {
        target: Tracked::State(0),
        times: vec![0.0, 0.5, 1.0],
        values: vec![0.0, 0.8, -0.2],
        weight: 3.0,
    });
    p2.add_goal(Goal::Integrand {
        spec: TermSpec::new("squared", vec![], vec![State(1), Control(0)], Energy),
        weight: 0.7,
        squared: true,
    });
    Ocp {
        name: "features".into(),
        parameters: vec![ParameterInfo {
            name: "mass".into(),
            bounds: Bounds::new(0.5, 2.0),
            guess: 1.0,
        }],
        phases: vec![p1, p2],
        priors: vec![Prior {
            parameter: 0,
            mean: 1.1,
            sd: 0.2,
            weight: 0.5,
        }],
    }
}

#[test]
fn every_feature_differentiates_correctly() {
    let ocp = problem();
    for scheme in Scheme::ALL {
        let mut nlp = CollocationNlp::new(&ocp, Transcription::new(scheme, 5)).unwrap();
        assert!(
            !nlp.has_gauss_newton(),
            "a plain-sum integrand rules Gauss-Newton out"
        );
        for seed in [21, 22] {
            let (x, lambda) = random_point(&nlp, seed);
            let rep =
                check_derivatives(&mut nlp, &x, 1.3, &lambda, &CheckSettings::default()).unwrap();
            println!("{scheme:?} seed {seed}: {rep}");
            assert!(rep.passed, "{scheme:?}: {rep}");
        }
    }
}

#[test]
fn shared_parameter_appears_once_and_couples_both_phases() {
    let ocp = problem();
    let nlp = CollocationNlp::new(&ocp, Transcription::new(Scheme::Midpoint, 4)).unwrap();
    let p = nlp.parameter_offset();
    assert_eq!(p, nlp.num_variables() - 1);
    let jp = nlp.jacobian_pattern();
    let rows: Vec<String> = (jp.colptr[p]..jp.colptr[p + 1])
        .map(|k| nlp.constraint_name(jp.rowval[k]))
        .collect();
    assert!(
        rows.iter().any(|r| r.starts_with("free: dynamics")),
        "{rows:?}"
    );
    assert!(
        rows.iter().any(|r| r.starts_with("tracking: dynamics")),
        "{rows:?}"
    );
    // Free duration variable of phase 1 sits at the end of its block.
    let lay = nlp.layout(0);
    assert_eq!(lay.duration, Some(lay.end - 1));
    assert_eq!(nlp.layout(1).states, lay.end);
}

#[test]
fn gauss_newton_equals_exact_hessian_for_linear_residuals() {
    // Effort and tracking are squares of affine residuals: GN = exact objective Hessian.
    let mut ph = Phase::new("ls", model(), Duration::Fixed(0.8));
    ph.minimize_effort(&[("u", 2.0)]).unwrap();
    ph.add_goal(Goal::Tracking {
        target: Tracked::State(1),
        times: vec![0.0, 0.8],
        values: vec![0.0, 1.0],
        weight: 1.5,
    });
    let mut ocp = Ocp::single(ph);
    ocp.parameters.push(ParameterInfo {
        name: "mass".into(),
        bounds: Bounds::new(0.5, 2.0),
        guess: 1.0,
    });
    for scheme in Scheme::ALL {
        let mut nlp = CollocationNlp::new(&ocp, Transcription::new(scheme, 6)).unwrap();
        assert!(nlp.has_gauss_newton());
        let (x, _) = random_point(&nlp, 3);
        let zero = vec![0.0; nlp.num_constraints()];
        let nnz = nlp.hessian_pattern().nnz();
        let (mut h, mut g) = (vec![0.0; nnz], vec![0.0; nnz]);
        nlp.hessian_values(&x, 0.9, &zero, &mut h).unwrap();
        nlp.gauss_newton_values(&x, 0.9, &mut g).unwrap();
        let diff = h
            .iter()
            .zip(&g)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-12, "{scheme:?}: |H - GN| = {diff:e}");
        assert!(h.iter().any(|v| *v != 0.0));
    }
}

#[test]
fn objective_quadrature_matches_each_scheme() {
    // Effort of a constant control u = 0.5 over T = 0.8: integral = w u^2 T for every scheme;
    // the trapezoidal rule weighs the end points by h/2 (checked through a linear control).
    let mut ph = Phase::new("q", model(), Duration::Fixed(0.8));
    ph.minimize_effort(&[("u", 2.0)]).unwrap();
    let mut ocp = Ocp::single(ph);
    ocp.parameters.push(ParameterInfo {
        name: "mass".into(),
        bounds: Bounds::FREE,
        guess: 1.0,
    });
    for scheme in Scheme::ALL {
        let mut nlp = CollocationNlp::new(&ocp, Transcription::new(scheme, 8)).unwrap();
        let lay = nlp.layout(0).clone();
        let mut x = vec![0.0; nlp.num_variables()];
        for c in lay.points() {
            x[lay.control(c, 0)] = 0.5;
        }
        let f = nlp.objective(&x).unwrap();
        assert!((f - 2.0 * 0.25 * 0.8).abs() < 1e-14, "{scheme:?}: {f}");
        // u(t) = t: exact integral of 2 t^2 over [0, 0.8] is 2 * 0.8^3 / 3; the schemes give
        // sum h 2 t_c^2 at their points (right end, midpoint, trapezoid).
        for c in lay.points() {
            x[lay.control(c, 0)] = lay.point_fraction(c) * 0.8;
        }
        let h = 0.1;
        let want: f64 = match scheme {
            Scheme::BackwardEuler => (1..=8).map(|k| h * 2.0 * (k as f64 * h).powi(2)).sum(),
            Scheme::Midpoint => (1..=8)
                .map(|k| h * 2.0 * ((k as f64 - 0.5) * h).powi(2))
                .sum(),
            _ => (0..=8)
                .map(|k| {
                    let w = if k == 0 || k == 8 { 0.5 * h } else { h };
                    w * 2.0 * (k as f64 * h).powi(2)
                })
                .sum(),
        };
        let f = nlp.objective(&x).unwrap();
        assert!((f - want).abs() < 1e-14, "{scheme:?}: {f} vs {want}");
    }
}

#[test]
fn bad_input_gives_clear_errors() {
    let m = model();
    // Unknown names list what exists.
    let mut ph = Phase::new("p", m.clone(), Duration::Fixed(1.0));
    let e = ph.fix_initial("z", 0.0).unwrap_err();
    assert!(matches!(e, CollocationError::UnknownName { .. }));
    assert!(
        e.to_string().contains("'z'") && e.to_string().contains("x, v"),
        "{e}"
    );
    // A shared parameter missing from the problem.
    let ocp = Ocp::single(Phase::new("p", m.clone(), Duration::Fixed(1.0)));
    let e = CollocationNlp::new(&ocp, Transcription::new(Scheme::Midpoint, 4)).unwrap_err();
    assert!(e.to_string().contains("mass"), "{e}");
    // Wrong input count of a term.
    let mut bad = (*m).clone();
    bad.terms[1].inputs.pop();
    let e = bad.validate().unwrap_err();
    assert!(
        e.to_string().contains("expects 4 inputs but is bound to 3"),
        "{e}"
    );
    // A row nobody adds into.
    let mut bad = (*m).clone();
    bad.terms.remove(0);
    let e = bad.validate().unwrap_err();
    assert!(e.to_string().contains("'kinematics' has no term"), "{e}");
    // Tracking with a free duration, and data not covering the phase.
    let mut ph = Phase::new(
        "p",
        m.clone(),
        Duration::Free {
            bounds: Bounds::new(0.5, 2.0),
            guess: 1.0,
        },
    );
    ph.add_goal(Goal::Tracking {
        target: Tracked::State(0),
        times: vec![0.0, 1.0],
        values: vec![0.0, 1.0],
        weight: 1.0,
    });
    assert!(
        ph.validate()
            .unwrap_err()
            .to_string()
            .contains("fixed duration")
    );
    let mut ph = Phase::new("p", m.clone(), Duration::Fixed(2.0));
    ph.add_goal(Goal::Tracking {
        target: Tracked::State(0),
        times: vec![0.0, 1.0],
        values: vec![0.0, 1.0],
        weight: 1.0,
    });
    assert!(
        ph.validate()
            .unwrap_err()
            .to_string()
            .contains("covers [0, 1] s")
    );
    // Endpoint terms may not read node variables.
    let mut ph = Phase::new("p", m.clone(), Duration::Fixed(1.0));
    ph.endpoint_constraints.push(Constraint {
        spec: TermSpec::new("e", vec![], vec![State(0), State(1)], Energy),
        lower: vec![0.0],
        upper: vec![1.0],
    });
    assert!(
        ph.validate()
            .unwrap_err()
            .to_string()
            .contains("endpoint term 'e' reads State(0)")
    );
    // Empty bounds at the start.
    let mut ph = Phase::new("p", m.clone(), Duration::Fixed(1.0));
    ph.fix_initial("x", 3.0).unwrap();
    assert!(
        ph.validate()
            .unwrap_err()
            .to_string()
            .contains("outside its path bounds")
    );
    // Zero intervals.
    let mut ocp = Ocp::single(Phase::new("p", m, Duration::Fixed(1.0)));
    ocp.parameters.push(ParameterInfo {
        name: "mass".into(),
        bounds: Bounds::FREE,
        guess: 1.0,
    });
    let e = CollocationNlp::new(&ocp, Transcription::new(Scheme::Midpoint, 0)).unwrap_err();
    assert!(e.to_string().contains("at least 1 interval"), "{e}");
}

#[test]
fn too_many_directions_is_an_error_not_a_panic() {
    #[derive(Clone)]
    struct Wide;
    impl Term for Wide {
        fn num_inputs(&self) -> usize {
            40
        }
        fn num_outputs(&self) -> usize {
            1
        }
        fn eval<T: Scalar>(&self, x: &[T], _: &[f64], out: &mut [T]) {
            out[0] = x.iter().fold(T::zero(), |s, v| s + *v * *v);
        }
    }
    let nx = 20;
    let model = Model {
        name: "wide".into(),
        states: (0..nx)
            .map(|i| VarInfo::new(format!("x{i}"), -1.0, 1.0))
            .collect(),
        controls: vec![],
        parameters: vec![],
        residuals: (0..nx).map(|i| format!("r{i}")).collect(),
        terms: vec![TermSpec::new(
            "wide",
            vec![0],
            (0..nx).flat_map(|i| [State(i), StateDot(i)]).collect(),
            Wide,
        )]
        .into_iter()
        .chain((1..nx).map(|i| {
            TermSpec::new(
                format!("k{i}"),
                vec![i],
                vec![StateDot(i)],
                LinearTerm::new(1, vec![1.0], vec![0.0]),
            )
        }))
        .collect(),
    };
    let ocp = Ocp::single(Phase::new("p", Arc::new(model), Duration::Fixed(1.0)));
    let e = CollocationNlp::new(&ocp, Transcription::new(Scheme::BackwardEuler, 3)).unwrap_err();
    assert!(
        matches!(
            e,
            CollocationError::TooManyDirections { directions: 40, .. }
        ),
        "{e}"
    );
}
