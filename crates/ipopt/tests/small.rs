//! The wrapper on small hand-written NLPs: Hock-Schittkowski problem 71 (HS071: one inequality,
//! one equality, bounds; published optimum f* = 17.0140173 at x* = (1, 4.743, 3.82115, 1.37941),
//! Hock & Schittkowski 1981), IPOPT's second-order derivative checker on it (clean for the right
//! conventions, errors reported for a wrong multiplier sign), evaluation errors, a panicking
//! callback, and input errors. Skips with a printed line where IPOPT is not installed.

use hilltop_ipopt::{DerivativeCheck, IpoptError, IpoptSettings, IpoptStatus, library_or_skip};
use hilltop_sqp::{CscPattern, EvalError, Nlp};

/// HS071. `lambda_sign = -1` is a deliberately wrong Hessian (constraint curvature with the
/// opposite sign), the derivative checker's negative control.
struct Hs071 {
    lambda_sign: f64,
}

impl Nlp for Hs071 {
    fn num_variables(&self) -> usize {
        4
    }
    fn num_constraints(&self) -> usize {
        2
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(1.0);
        upper.fill(5.0);
    }
    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&[25.0, 40.0]);
        upper.copy_from_slice(&[f64::INFINITY, 40.0]);
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        let s = x[0] + x[1] + x[2];
        g[0] = x[3] * (s + x[0]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * s;
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) -> Result<(), EvalError> {
        c[0] = x[0] * x[1] * x[2] * x[3];
        c[1] = x.iter().map(|v| v * v).sum();
        Ok(())
    }
    fn jacobian_pattern(&self) -> CscPattern {
        let e: Vec<(usize, usize)> = (0..4).flat_map(|j| [(0, j), (1, j)]).collect();
        CscPattern::from_entries(2, 4, &e)
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) -> Result<(), EvalError> {
        // Column j: d c0 / d x_j, d c1 / d x_j.
        let p = x[0] * x[1] * x[2] * x[3];
        for j in 0..4 {
            v[2 * j] = p / x[j];
            v[2 * j + 1] = 2.0 * x[j];
        }
        Ok(())
    }
    fn hessian_pattern(&self) -> CscPattern {
        let e: Vec<(usize, usize)> = (0..4).flat_map(|j| (0..=j).map(move |i| (i, j))).collect();
        CscPattern::from_entries(4, 4, &e)
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        let (l0, l1) = (self.lambda_sign * lambda[0], self.lambda_sign * lambda[1]);
        // Order: (0,0) | (0,1) (1,1) | (0,2) (1,2) (2,2) | (0,3) (1,3) (2,3) (3,3).
        v[0] = sigma * 2.0 * x[3] + l1 * 2.0;
        v[1] = sigma * x[3] + l0 * x[2] * x[3];
        v[2] = l1 * 2.0;
        v[3] = sigma * x[3] + l0 * x[1] * x[3];
        v[4] = l0 * x[0] * x[3];
        v[5] = l1 * 2.0;
        v[6] = sigma * (2.0 * x[0] + x[1] + x[2]) + l0 * x[1] * x[2];
        v[7] = sigma * x[0] + l0 * x[0] * x[2];
        v[8] = sigma * x[0] + l0 * x[0] * x[1];
        v[9] = l1 * 2.0;
        Ok(())
    }
}

const X0: [f64; 4] = [1.0, 5.0, 5.0, 1.0];

#[test]
fn hs071_reaches_the_published_optimum() {
    let Some(ipopt) = library_or_skip() else {
        return;
    };
    let s = IpoptSettings {
        tol: 1e-10,
        ..IpoptSettings::default()
    };
    let sol = ipopt
        .solve(&mut Hs071 { lambda_sign: 1.0 }, &X0, &s)
        .unwrap();
    assert_eq!(sol.status, IpoptStatus::SolveSucceeded);
    assert!(
        (sol.objective - 17.0140173).abs() < 1e-6,
        "{}",
        sol.objective
    );
    for (x, e) in sol.x.iter().zip([1.0, 4.743, 3.82115, 1.37941]) {
        assert!((x - e).abs() < 1e-3, "{:?}", sol.x);
    }
    // The inequality and the equality are active; L = f + lambda' g with lambda <= 0 on an
    // active lower bound of an inequality (IPOPT's and Hilltop's sign).
    // IPOPT relaxes bounds by bound_relax_factor = 1e-8 (relative): 25 - 2.5e-7 is inside.
    assert!(
        (sol.constraints[0] - 25.0).abs() < 1e-6,
        "{:?}",
        sol.constraints
    );
    assert!(
        (sol.constraints[1] - 40.0).abs() < 1e-7,
        "{:?}",
        sol.constraints
    );
    assert!(sol.lambda[0] < 0.0, "{:?}", sol.lambda);
    // Stationarity grad f + J' lambda - z_L + z_U = 0 with the returned multipliers.
    let mut nlp = Hs071 { lambda_sign: 1.0 };
    let mut g = [0.0; 4];
    nlp.gradient(&sol.x, &mut g).unwrap();
    let mut jv = [0.0; 8];
    nlp.jacobian_values(&sol.x, &mut jv).unwrap();
    for j in 0..4 {
        let r = g[j] + jv[2 * j] * sol.lambda[0] + jv[2 * j + 1] * sol.lambda[1]
            - sol.bound_lower[j]
            + sol.bound_upper[j];
        assert!(r.abs() < 1e-6, "stationarity residual {r} at x{j}");
    }
    assert!(
        sol.iterations > 3 && sol.iterations < 30,
        "{}",
        sol.iterations
    );
    assert!(sol.eval.hessian.calls >= sol.iterations);
    assert!(sol.wall_time >= sol.eval.total_time());
}

fn derivative_check(nlp: &mut Hs071) -> (DerivativeCheck, String) {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("ipopt.log");
    let mut s = IpoptSettings {
        max_iter: 0,
        output_file: Some(log.clone()),
        ..IpoptSettings::default()
    };
    s.extra_str
        .insert("derivative_test".into(), "second-order".into());
    let sol = hilltop_ipopt::solve(nlp, &X0, &s).unwrap();
    assert_eq!(sol.status, IpoptStatus::MaximumIterationsExceeded);
    let text = std::fs::read_to_string(&log).unwrap();
    (DerivativeCheck::parse(&text), text)
}

#[test]
fn hs071_derivatives_pass_ipopts_second_order_checker() {
    if library_or_skip().is_none() {
        return;
    }
    let (d, log) = derivative_check(&mut Hs071 { lambda_sign: 1.0 });
    assert!(d.first_order && d.second_order, "{log}");
    assert!(d.clean && d.errors == 0 && d.flagged.is_empty(), "{log}");
}

#[test]
fn the_checker_catches_a_wrong_multiplier_sign() {
    if library_or_skip().is_none() {
        return;
    }
    let (d, log) = derivative_check(&mut Hs071 { lambda_sign: -1.0 });
    assert!(d.second_order, "{log}");
    assert!(!d.clean && d.errors > 0, "{log}");
    // Only the constraint Hessians are wrong: the objective's and the first derivatives pass.
    assert!(!d.flagged.is_empty(), "{log}");
    assert!(d.flagged.iter().all(|l| l.contains("constr_hess")), "{log}");
}

/// min sqrt(1 + (x - 10)^2): the Newton step from 0 overshoots to about 1010, where the
/// objective "leaves its domain" (x > 20 is an evaluation error), so IPOPT must cut it back.
struct Domain {
    panic_after: Option<usize>,
    calls: usize,
}

impl Nlp for Domain {
    fn num_variables(&self) -> usize {
        1
    }
    fn num_constraints(&self) -> usize {
        0
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower[0] = f64::NEG_INFINITY;
        upper[0] = 1e30;
    }
    fn constraint_bounds(&self, _: &mut [f64], _: &mut [f64]) {}
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.calls += 1;
        if self.panic_after.is_some_and(|k| self.calls > k) {
            panic!("objective exploded on call {}", self.calls);
        }
        if x[0] > 20.0 {
            return Err(EvalError(format!("x = {} outside the domain", x[0])));
        }
        Ok((1.0 + (x[0] - 10.0).powi(2)).sqrt())
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        let d = x[0] - 10.0;
        g[0] = d / (1.0 + d * d).sqrt();
        Ok(())
    }
    fn constraints(&mut self, _: &[f64], _: &mut [f64]) -> Result<(), EvalError> {
        Ok(())
    }
    fn jacobian_pattern(&self) -> CscPattern {
        CscPattern::from_entries(0, 1, &[])
    }
    fn jacobian_values(&mut self, _: &[f64], _: &mut [f64]) -> Result<(), EvalError> {
        Ok(())
    }
    fn hessian_pattern(&self) -> CscPattern {
        CscPattern::from_entries(1, 1, &[(0, 0)])
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        sigma: f64,
        _: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        let d = x[0] - 10.0;
        v[0] = sigma * (1.0 + d * d).powf(-1.5);
        Ok(())
    }
}

#[test]
fn evaluation_errors_make_ipopt_cut_the_step() {
    let Some(ipopt) = library_or_skip() else {
        return;
    };
    let mut nlp = Domain {
        panic_after: None,
        calls: 0,
    };
    let sol = ipopt
        .solve(&mut nlp, &[0.0], &IpoptSettings::default())
        .unwrap();
    assert!(sol.status.is_success(), "{}", sol.status);
    assert!((sol.x[0] - 10.0).abs() < 1e-5, "{:?}", sol.x);
    assert!(sol.eval.objective.failures > 0, "{:?}", sol.eval);
}

#[test]
fn a_panicking_callback_stops_ipopt_with_an_error() {
    let Some(ipopt) = library_or_skip() else {
        return;
    };
    let mut nlp = Domain {
        panic_after: Some(2),
        calls: 0,
    };
    let e = ipopt
        .solve(&mut nlp, &[0.0], &IpoptSettings::default())
        .unwrap_err();
    let IpoptError::CallbackPanic { callback, message } = &e else {
        panic!("{e:?}")
    };
    assert_eq!(*callback, "objective");
    assert!(message.contains("exploded on call 3"), "{message}");
    // Once the panic is recorded no callback reaches the NLP again.
    assert_eq!(nlp.calls, 3);
}

#[test]
fn bad_inputs_are_errors_not_crashes() {
    let Some(ipopt) = library_or_skip() else {
        return;
    };
    let mut nlp = Hs071 { lambda_sign: 1.0 };
    let s = IpoptSettings::default();
    let e = ipopt.solve(&mut nlp, &[1.0; 3], &s).unwrap_err();
    assert!(matches!(e, IpoptError::Problem(_)), "{e:?}");
    let e = ipopt
        .solve(&mut nlp, &[1.0, f64::NAN, 1.0, 1.0], &s)
        .unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");
    let mut bad = s.clone();
    bad.extra_num.insert("no_such_ipopt_option".into(), 1.0);
    let e = ipopt.solve(&mut nlp, &X0, &bad).unwrap_err();
    assert!(
        matches!(&e, IpoptError::OptionRejected { name, .. } if name == "no_such_ipopt_option"),
        "{e:?}"
    );
    let bad = IpoptSettings {
        tol: -1.0,
        ..s.clone()
    };
    let e = ipopt.solve(&mut nlp, &X0, &bad).unwrap_err();
    assert!(matches!(e, IpoptError::Settings(_)), "{e:?}");
}
