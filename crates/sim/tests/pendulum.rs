//! A passive single pendulum: energy conserved to the integrator tolerance, the exact period
//! (complete elliptic integral) reproduced, and explicit vs stiff integrators agreeing.

mod common;

use common::{Pendulum, linspace};
use hilltop_sim::{AutoDiff, Dopri5, Dopri5Settings, Output, Radau5, Radau5Settings, Solution};

const THETA0: f64 = 2.0; // rad: large swing, far from the linear regime

fn pendulum() -> Pendulum {
    Pendulum {
        g: 9.81,
        length: 0.8,
    }
}

fn solve(method: &str, tol: f64, t_end: f64, output: Output<'_>) -> Solution {
    let mut sys = AutoDiff::new(pendulum());
    let y0 = [THETA0, 0.0];
    match method {
        "dopri5" => Dopri5::new(Dopri5Settings {
            rtol: tol.into(),
            atol: tol.into(),
            ..Default::default()
        })
        .unwrap()
        .solve(&mut sys, 0.0, &y0, t_end, output, &[]),
        _ => Radau5::new(Radau5Settings {
            rtol: tol.into(),
            atol: tol.into(),
            ..Default::default()
        })
        .unwrap()
        .solve(&mut sys, 0.0, &y0, t_end, output, &[]),
    }
    .unwrap()
}

/// Relative energy drift max |E(t) - E(0)| / (g L) over 10 s (about 5 periods).
fn drift(sol: &Solution) -> f64 {
    let p = pendulum();
    let e0 = p.energy(&[THETA0, 0.0]);
    sol.y
        .iter()
        .map(|y| (p.energy(y) - e0).abs())
        .fold(0.0, f64::max)
        / (p.g * p.length)
}

/// The energy drift at the accepted steps stays within a small multiple of the tolerance, and
/// shrinks when the tolerance does (it is integration error, not a modelling error). Observed
/// (relative to g L): Radau5 7.9e-6 at tol 1e-6 and 4.1e-9 at 1e-9.
#[test]
fn energy_is_conserved_to_the_tolerance() {
    for method in ["dopri5", "radau5"] {
        let mut drifts = Vec::new();
        for tol in [1e-6, 1e-9] {
            let sol = solve(method, tol, 10.0, Output::Steps);
            assert!(sol.status.is_success());
            let d = drift(&sol);
            assert!(d < 20.0 * tol, "{method} tol {tol:e}: energy drift {d:e}");
            drifts.push(d);
        }
        assert!(drifts[1] < drifts[0] / 100.0, "{method}: drifts {drifts:?}");
    }
}

/// Between steps the energy of the dense output is also conserved, to within a larger
/// multiple of the tolerance for Radau5 (its collocation-polynomial interpolant is O(h^4);
/// observed 6.3e-8 at tol 1e-9) than for Dopri5's order-4 continuous extension.
#[test]
fn energy_of_dense_output() {
    let times = linspace(0.0, 10.0, 2001);
    for (method, factor) in [("dopri5", 50.0), ("radau5", 200.0)] {
        let tol = 1e-9;
        let sol = solve(method, tol, 10.0, Output::Times(&times));
        let d = drift(&sol);
        assert!(
            d < factor * tol,
            "{method}: dense-output energy drift {d:e}"
        );
    }
}

/// From rest at theta0 the pendulum returns to theta0 after the exact period
/// T = 4 sqrt(L/g) K(sin(theta0/2)) and passes theta = 0 at T/4 with the speed from energy
/// conservation, omega = sqrt(2 g (1 - cos theta0) / L).
#[test]
fn exact_period_and_bottom_speed_are_reproduced() {
    let p = pendulum();
    let period = p.period(THETA0);
    let times = [0.25 * period, period, 3.0 * period];
    let omega_bottom = (2.0 * p.g * (1.0 - THETA0.cos()) / p.length).sqrt();
    for method in ["dopri5", "radau5"] {
        let sol = solve(method, 1e-11, 3.0 * period, Output::Times(&times));
        assert!(
            sol.y[0][0].abs() < 1e-7,
            "{method}: theta(T/4) = {:e}",
            sol.y[0][0]
        );
        assert!(
            (sol.y[0][1] + omega_bottom).abs() < 1e-7,
            "{method}: omega(T/4) = {}",
            sol.y[0][1]
        );
        for k in [1, 2] {
            assert!(
                (sol.y[k][0] - THETA0).abs() < 1e-7,
                "{method}: theta({}) = {}",
                times[k],
                sol.y[k][0]
            );
            assert!(
                sol.y[k][1].abs() < 1e-6,
                "{method}: omega = {}",
                sol.y[k][1]
            );
        }
    }
}

/// Explicit and stiff integrators give the same trajectory (to the tolerance) at 201 times.
#[test]
fn explicit_and_stiff_integrators_agree() {
    let times = linspace(0.0, 10.0, 201);
    let d = solve("dopri5", 1e-10, 10.0, Output::Times(&times));
    let r = solve("radau5", 1e-10, 10.0, Output::Times(&times));
    let mut worst: f64 = 0.0;
    for (yd, yr) in d.y.iter().zip(&r.y) {
        for i in 0..2 {
            worst = worst.max((yd[i] - yr[i]).abs());
        }
    }
    assert!(worst < 1e-7, "max difference {worst:e}");
}
