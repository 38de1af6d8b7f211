//! Stiff problems: Van der Pol with mu = 1000, Robertson's kinetics to t = 1e5 (and 1e11), and
//! a linear system with eigenvalues -1, -1000 and -1e4 whose solution is known exactly.

#![allow(clippy::needless_range_loop)]

mod common;

use common::{Robertson, VanDerPol};
use hilltop_sim::{
    AutoDiff, Dopri5, Dopri5Settings, OdeSystem, Output, Radau5, Radau5Settings, RhsError,
};
use nalgebra::DMatrix;

fn dopri(rtol: f64, atol: f64) -> Dopri5 {
    Dopri5::new(Dopri5Settings {
        rtol: rtol.into(),
        atol: atol.into(),
        max_steps: 5_000_000,
        ..Default::default()
    })
    .unwrap()
}

fn radau(rtol: f64, atol: impl Into<hilltop_sim::Tolerance>) -> Radau5 {
    Radau5::new(Radau5Settings {
        rtol: rtol.into(),
        atol: atol.into(),
        ..Default::default()
    })
    .unwrap()
}

/// Van der Pol, mu = 1e3, y(0) = (2, 0), t in [0, 1000] (slow drift, the first fast jump near
/// t = 807, then the slow branch on the other side). Both methods agree at times on the slow
/// branches; the stiff method needs far fewer steps.
#[test]
fn van_der_pol_mu_1000_explicit_and_stiff_agree_stiff_is_cheaper() {
    let vdp = VanDerPol { mu: 1000.0 };
    let times = [100.0, 400.0, 700.0, 900.0, 1000.0];
    let mut sys = AutoDiff::new(vdp);
    let d = dopri(1e-9, 1e-9)
        .solve(
            &mut sys,
            0.0,
            &[2.0, 0.0],
            1000.0,
            Output::Times(&times),
            &[],
        )
        .unwrap();
    let r = radau(1e-9, 1e-9)
        .solve(
            &mut sys,
            0.0,
            &[2.0, 0.0],
            1000.0,
            Output::Times(&times),
            &[],
        )
        .unwrap();
    assert!(d.status.is_success(), "{}", d.status);
    assert!(r.status.is_success(), "{}", r.status);
    for (k, t) in times.iter().enumerate() {
        let (yd, yr) = (&d.y[k], &r.y[k]);
        assert!(
            (yd[0] - yr[0]).abs() < 1e-6 * (1.0 + yd[0].abs()),
            "t {t}: y1 {} vs {}",
            yd[0],
            yr[0]
        );
        assert!(
            (yd[1] - yr[1]).abs() < 1e-6 * (1.0 + yd[1].abs()),
            "t {t}: y2 {} vs {}",
            yd[1],
            yr[1]
        );
    }
    // The jump happened: the state is on the negative slow branch at t = 900.
    assert!(r.y[3][0] < -1.0);
    let ratio = d.stats.accepted as f64 / r.stats.accepted as f64;
    eprintln!("vdp: dopri {:?}\nradau {:?}", d.stats, r.stats);
    assert!(
        ratio > 100.0,
        "dopri5 {} steps vs radau5 {} steps",
        d.stats.accepted,
        r.stats.accepted
    );
    assert!(r.stats.rhs_evals * 20 < d.stats.rhs_evals);
}

/// The relaxation-oscillation period of Van der Pol for large mu is
/// T = (3 - 2 ln 2) mu + 3 a mu^(-1/3) + O(ln mu / mu), a = 2.338107 the first zero of Ai(-x)
/// (Dorodnitsyn 1947; e.g. Strogatz, Nonlinear Dynamics and Chaos, Sec. 7.5 for the leading
/// term). For mu = 1000: T = 1614.41 to about 0.01. Measured by the stiff method between
/// successive downward zero crossings of y1 (dense output, bisection on the crossing step).
#[test]
fn van_der_pol_period_matches_asymptotic_formula() {
    let mu: f64 = 1000.0;
    let mut sys = AutoDiff::new(VanDerPol { mu });
    let sol = radau(1e-9, 1e-9)
        .solve(&mut sys, 0.0, &[2.0, 0.0], 4000.0, Output::Steps, &[])
        .unwrap();
    assert!(sol.status.is_success());
    assert!(sol.stats.accepted < 5000, "{} steps", sol.stats.accepted);
    // Downward crossings of y1 = 0, located by linear interpolation between steps (the steps
    // through the jump are tiny: < 1e-3 s, far below the 0.05 tolerance).
    let mut crossings = Vec::new();
    for k in 1..sol.t.len() {
        let (a, b) = (sol.y[k - 1][0], sol.y[k][0]);
        if a > 0.0 && b <= 0.0 {
            assert!(sol.t[k] - sol.t[k - 1] < 1e-2);
            crossings.push(sol.t[k - 1] + (sol.t[k] - sol.t[k - 1]) * a / (a - b));
        }
    }
    assert!(crossings.len() >= 2, "crossings {crossings:?}");
    let period = crossings[1] - crossings[0];
    let expected = (3.0 - 2.0 * 2f64.ln()) * mu
        + 3.0 * 2.338107 * mu.powf(-1.0 / 3.0)
        + (2.0 / 3.0) * mu.ln() / mu;
    eprintln!("van der pol period {period:.4} vs asymptotic {expected:.4}");
    assert!(
        (period - expected).abs() < 0.05,
        "period {period} vs asymptotic {expected}"
    );
}

/// Robertson's problem: published reference values at t = 40 (Hairer & Wanner, Solving ODEs II;
/// also the IVP test set of Mazzia et al.) and t = 1e11 (IVP test set, problem ROBER); at
/// t = 1e5, three independent solvers (scipy 1.17 solve_ivp LSODA, Radau and BDF at
/// rtol = 1e-12, atol = (1e-20, 1e-24, 1e-20), exact Jacobian) agree on
/// (1.786592114e-2, 7.27475147e-8, 9.8213400611e-1) to the digits given.
#[test]
fn robertson_matches_reference_values() {
    let mut sys = AutoDiff::new(Robertson);
    let atol = vec![1e-14, 1e-18, 1e-14];
    let sol = radau(1e-10, atol.clone())
        .solve(
            &mut sys,
            0.0,
            &[1.0, 0.0, 0.0],
            1e5,
            Output::Times(&[40.0, 1e5]),
            &[],
        )
        .unwrap();
    assert!(sol.status.is_success(), "{}", sol.status);
    let ref40 = [
        0.715_827_068_719_318_8,
        0.918_553_476_455_733_8e-5,
        0.284_163_745_745_860_3,
    ];
    let ref1e5 = [1.786592114e-2, 7.27475147e-8, 9.8213400611e-1];
    for (got, want, t) in [(&sol.y[0], &ref40, 40.0), (&sol.y[1], &ref1e5, 1e5)] {
        for i in 0..3 {
            let rel = (got[i] - want[i]).abs() / want[i];
            eprintln!("robertson t {t:e} y{}: rel error {rel:.1e}", i + 1);
            assert!(
                rel < 1e-7,
                "t {t}: y{} = {:e} vs {:e} (rel {rel:e})",
                i + 1,
                got[i],
                want[i]
            );
        }
        // Mass conservation y1 + y2 + y3 = 1 (a linear invariant Runge-Kutta methods keep).
        assert!((got.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
    eprintln!("robertson to 1e5: {:?}", sol.stats);
    assert!(
        sol.stats.accepted < 1000,
        "radau5 took {} steps to 1e5",
        sol.stats.accepted
    );

    let long = radau(1e-10, atol)
        .solve(&mut sys, 0.0, &[1.0, 0.0, 0.0], 1e11, Output::Final, &[])
        .unwrap();
    assert!(long.status.is_success(), "{}", long.status);
    let ref1e11 = [
        0.208_334_014_970_125_5e-7,
        0.833_336_077_033_471_3e-13,
        0.999_999_979_166_505,
    ];
    for i in 0..3 {
        let rel = (long.y_final[i] - ref1e11[i]).abs() / ref1e11[i];
        assert!(
            rel < 1e-6,
            "t 1e11: y{} = {:e} vs {:e}",
            i + 1,
            long.y_final[i],
            ref1e11[i]
        );
    }
}

/// Finite-difference Jacobians (no analytic one) give the same Robertson answer.
#[test]
fn robertson_with_finite_difference_jacobian() {
    struct Fd(Robertson);
    impl OdeSystem for Fd {
        fn dim(&self) -> usize {
            3
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
            hilltop_sim::GenericOdeSystem::rhs(&self.0, t, y, dy)
        }
    }
    let sol = radau(1e-8, vec![1e-12, 1e-16, 1e-12])
        .solve(
            &mut Fd(Robertson),
            0.0,
            &[1.0, 0.0, 0.0],
            40.0,
            Output::Final,
            &[],
        )
        .unwrap();
    assert!(sol.status.is_success());
    let ref40 = [
        0.715_827_068_719_318_8,
        0.918_553_476_455_733_8e-5,
        0.284_163_745_745_860_3,
    ];
    for i in 0..3 {
        assert!((sol.y_final[i] - ref40[i]).abs() / ref40[i] < 1e-5);
    }
    // Each finite-difference Jacobian costs n = 3 rhs evaluations.
    assert!(sol.stats.jacobian_evals > 0 && sol.stats.rhs_evals >= 3 * sol.stats.jacobian_evals);
}

/// y' = A y with A = [[998, 1998, 0], [-999, -1999, 0], [0, 0, -1e4]], y(0) = (1, 0, 1):
/// y1 = 2 e^-t - e^-1000t, y2 = -e^-t + e^-1000t, y3 = e^-1e4 t (eigenvalues -1, -1000, -1e4).
struct StiffLinear;
impl OdeSystem for StiffLinear {
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
        dy[0] = 998.0 * y[0] + 1998.0 * y[1];
        dy[1] = -999.0 * y[0] - 1999.0 * y[1];
        dy[2] = -1e4 * y[2];
        Ok(())
    }
    fn has_jacobian(&self) -> bool {
        true
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), RhsError> {
        jac.fill(0.0);
        jac[(0, 0)] = 998.0;
        jac[(0, 1)] = 1998.0;
        jac[(1, 0)] = -999.0;
        jac[(1, 1)] = -1999.0;
        jac[(2, 2)] = -1e4;
        Ok(())
    }
}

#[test]
fn stiff_linear_system_matches_exponential_solution() {
    let exact = |t: f64| {
        let (e1, e2, e3) = ((-t).exp(), (-1000.0 * t).exp(), (-1e4 * t).exp());
        [2.0 * e1 - e2, -e1 + e2, e3]
    };
    let times: Vec<f64> = (0..=100)
        .map(|k| 1e-4 * 1.1f64.powi(k).min(1e5))
        .chain([10.0])
        .collect();
    let mut times = times;
    times.retain(|&t| t <= 10.0);
    times.sort_by(f64::total_cmp);
    let r = radau(1e-10, 1e-13)
        .solve(
            &mut StiffLinear,
            0.0,
            &[1.0, 0.0, 1.0],
            10.0,
            Output::Times(&times),
            &[],
        )
        .unwrap();
    let d = dopri(1e-9, 1e-12)
        .solve(
            &mut StiffLinear,
            0.0,
            &[1.0, 0.0, 1.0],
            10.0,
            Output::Times(&times),
            &[],
        )
        .unwrap();
    for (name, sol) in [("radau5", &r), ("dopri5", &d)] {
        assert!(sol.status.is_success(), "{name}: {}", sol.status);
        for (t, y) in sol.t.iter().zip(&sol.y) {
            let ex = exact(*t);
            for i in 0..3 {
                assert!(
                    (y[i] - ex[i]).abs() < 1e-8,
                    "{name} t {t}: y{i} {} vs {}",
                    y[i],
                    ex[i]
                );
            }
        }
    }
    eprintln!("stiff linear: radau {:?}\ndopri {:?}", r.stats, d.stats);
    assert!(
        r.stats.accepted < 1000,
        "radau5: {} steps",
        r.stats.accepted
    );
    assert!(
        d.stats.accepted > 50 * r.stats.accepted,
        "dopri5 {} vs radau5 {}",
        d.stats.accepted,
        r.stats.accepted
    );
    // Linear problem with a constant Jacobian: it is evaluated once and reused throughout.
    assert!(
        r.stats.jacobian_evals <= 3,
        "{} Jacobians",
        r.stats.jacobian_evals
    );
}
