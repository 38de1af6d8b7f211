//! Non-stiff accuracy against closed-form solutions, and Dopri5's order of convergence.

mod common;

use common::{Decay, Harmonic, linspace, max_error};
use hilltop_sim::{Dopri5, Dopri5Settings, OdeSystem, Output, Radau5, Radau5Settings, RhsError};

fn dopri(rtol: f64, atol: f64) -> Dopri5 {
    Dopri5::new(Dopri5Settings {
        rtol: rtol.into(),
        atol: atol.into(),
        ..Default::default()
    })
    .unwrap()
}

fn radau(rtol: f64, atol: f64) -> Radau5 {
    Radau5::new(Radau5Settings {
        rtol: rtol.into(),
        atol: atol.into(),
        ..Default::default()
    })
    .unwrap()
}

/// y' = -2 y, y(0) = 1: y = exp(-2 t) on [0, 5], dense output at 101 times.
#[test]
fn exponential_decay_matches_closed_form_both_methods() {
    let times = linspace(0.0, 5.0, 101);
    let exact = |t: f64| vec![(-2.0 * t).exp()];
    let mut sys = Decay { lambda: 2.0 };
    let d = dopri(1e-11, 1e-14)
        .solve(&mut sys, 0.0, &[1.0], 5.0, Output::Times(&times), &[])
        .unwrap();
    let r = radau(1e-11, 1e-14)
        .solve(&mut sys, 0.0, &[1.0], 5.0, Output::Times(&times), &[])
        .unwrap();
    for sol in [&d, &r] {
        assert!(sol.status.is_success(), "{}", sol.status);
        assert_eq!(sol.t, times);
        assert_eq!(sol.t_final, 5.0);
    }
    let (ed, er) = (max_error(&d.t, &d.y, exact), max_error(&r.t, &r.y, exact));
    assert!(ed < 1e-10, "dopri5 error {ed:e}");
    assert!(er < 1e-9, "radau5 error {er:e}");
}

/// x'' = -omega^2 x: x = cos(omega t), v = -omega sin(omega t), over 5 periods.
#[test]
fn harmonic_oscillator_matches_closed_form_both_methods() {
    let omega = 2.0 * std::f64::consts::PI;
    let times = linspace(0.0, 5.0, 501);
    let exact = |t: f64| vec![(omega * t).cos(), -omega * (omega * t).sin()];
    let mut sys = Harmonic { omega };
    for (name, sol) in [
        (
            "dopri5",
            dopri(1e-11, 1e-13).solve(&mut sys, 0.0, &[1.0, 0.0], 5.0, Output::Times(&times), &[]),
        ),
        (
            "radau5",
            radau(1e-11, 1e-13).solve(&mut sys, 0.0, &[1.0, 0.0], 5.0, Output::Times(&times), &[]),
        ),
    ] {
        let sol = sol.unwrap();
        assert!(sol.status.is_success(), "{name}: {}", sol.status);
        let e = max_error(&sol.t, &sol.y, exact);
        assert!(e < 1e-8, "{name}: error {e:e}");
    }
}

/// Loosening the tolerance by 1e3 makes the error grow (the control is doing something),
/// and the error stays within a modest multiple of the tolerance.
#[test]
fn error_follows_tolerance() {
    let omega = 1.0;
    let exact = |t: f64| vec![(omega * t).cos(), -omega * (omega * t).sin()];
    let times = linspace(0.0, 10.0, 201);
    let mut sys = Harmonic { omega };
    for tol in [1e-5, 1e-8] {
        for (name, sol) in [
            (
                "dopri5",
                dopri(tol, tol).solve(&mut sys, 0.0, &[1.0, 0.0], 10.0, Output::Times(&times), &[]),
            ),
            (
                "radau5",
                radau(tol, tol).solve(&mut sys, 0.0, &[1.0, 0.0], 10.0, Output::Times(&times), &[]),
            ),
        ] {
            let sol = sol.unwrap();
            let e = max_error(&sol.t, &sol.y, exact);
            assert!(e < 100.0 * tol, "{name} tol {tol:e}: error {e:e}");
        }
    }
    let loose = dopri(1e-4, 1e-4)
        .solve(&mut sys, 0.0, &[1.0, 0.0], 10.0, Output::Times(&times), &[])
        .unwrap();
    let tight = dopri(1e-7, 1e-7)
        .solve(&mut sys, 0.0, &[1.0, 0.0], 10.0, Output::Times(&times), &[])
        .unwrap();
    let (el, et) = (
        max_error(&loose.t, &loose.y, exact),
        max_error(&tight.t, &tight.y, exact),
    );
    assert!(et < el / 10.0, "tight {et:e} vs loose {el:e}");
    assert!(tight.stats.accepted > loose.stats.accepted);
}

/// y' = -2 t y^2, y(0) = 1: y = 1 / (1 + t^2). Nonlinear and non-autonomous, so all
/// order conditions matter (a linear test only probes the stability polynomial).
struct Rational;
impl OdeSystem for Rational {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
        dy[0] = -2.0 * t * y[0] * y[0];
        Ok(())
    }
}

/// y' = y cos t, y(0) = 1: y = exp(sin t). Non-autonomous, non-polynomial.
struct ExpSin;
impl OdeSystem for ExpSin {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
        dy[0] = y[0] * t.cos();
        Ok(())
    }
}

/// At fixed step h the global error of Dopri5 is O(h^5): halving h divides it by ~32.
/// (Observed 4.77, 4.90, 4.95 for n = 40..320 on [0, 5]: the asymptotic regime.)
#[test]
fn dopri5_fixed_step_converges_with_order_five() {
    let exact = |t: f64| vec![t.sin().exp()];
    let solver = Dopri5::default();
    let errors: Vec<f64> = [40, 80, 160, 320]
        .iter()
        .map(|&n| {
            let sol = solver
                .solve_fixed(&mut ExpSin, 0.0, &[1.0], 5.0, n, Output::Final)
                .unwrap();
            assert_eq!(sol.stats.accepted, n);
            assert_eq!(
                sol.stats.rhs_evals,
                1 + 6 * n,
                "FSAL: six new evaluations per step"
            );
            max_error(&[sol.t_final], std::slice::from_ref(&sol.y_final), exact)
        })
        .collect();
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    for &p in &orders {
        assert!(
            (4.6..5.4).contains(&p),
            "observed orders {orders:?} from errors {errors:?}"
        );
    }
    assert!((orders[2] - 5.0).abs() < 0.15, "finest pair: {orders:?}");
}

/// The dense output is a 4th-order interpolant (local error O(h^5)): at mid-steps its error
/// shrinks by ~2^5 per halving of h, and at step ends it is the step result itself.
#[test]
fn dopri5_dense_output_converges() {
    let exact = |t: f64| vec![1.0 / (1.0 + t * t)];
    let solver = Dopri5::default();
    let mut errs = Vec::new();
    for n in [20usize, 40, 80, 160] {
        let mids: Vec<f64> = (0..n).map(|j| 2.0 * (j as f64 + 0.5) / n as f64).collect();
        let sol = solver
            .solve_fixed(&mut Rational, 0.0, &[1.0], 2.0, n, Output::Times(&mids))
            .unwrap();
        errs.push(max_error(&sol.t, &sol.y, exact));
    }
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (4.3..5.6).contains(&order),
            "dense output order {order:.2} from {errs:?}"
        );
    }
    let steps = solver
        .solve_fixed(&mut Rational, 0.0, &[1.0], 2.0, 10, Output::Steps)
        .unwrap();
    let at = solver
        .solve_fixed(&mut Rational, 0.0, &[1.0], 2.0, 10, Output::Times(&steps.t))
        .unwrap();
    assert_eq!(steps.y, at.y);
}

/// Radau5's dense output (collocation polynomial) is accurate to roughly the tolerance at
/// arbitrary points, not only at step ends.
#[test]
fn radau5_dense_output_is_accurate_between_steps() {
    let omega = 1.0;
    let exact = |t: f64| vec![(omega * t).cos(), -omega * (omega * t).sin()];
    let times = linspace(0.0, 10.0, 1001);
    let mut sys = Harmonic { omega };
    let sol = radau(1e-9, 1e-9)
        .solve(&mut sys, 0.0, &[1.0, 0.0], 10.0, Output::Times(&times), &[])
        .unwrap();
    assert!(
        sol.stats.accepted < 500,
        "far fewer steps than outputs: {}",
        sol.stats.accepted
    );
    let e = max_error(&sol.t, &sol.y, exact);
    assert!(e < 1e-7, "error {e:e}");
}
