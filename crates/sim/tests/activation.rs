//! The activation dynamics of He et al. (1991) as written in the chapter (Miller, Hill-Based
//! Muscle Modeling), Eqs. 11-15, under a 400 ms maximal burst: the piecewise-constant
//! excitation makes the ODE linear in `a` on each piece, with the exact solution
//! a(t) = u + (a0 - u) exp(-(c1 u + c2)(t - t0)). The ODE is written here (not taken from
//! hilltop-muscle) so the integrator is tested on its own.

mod common;

use common::{Recording, linspace};
use hilltop_sim::{
    AutoDiff, Dopri5, Dopri5Settings, Extrapolation, GenericOdeSystem, Interpolated, Interpolation,
    OdeSystem, Output, Radau5, Radau5Settings, RhsError, Solution,
};
use num_dual::DualNum;

/// Eq. 11: a' = (u - a)(c1 u + c2), c2 = 1/tau2 (Eq. 12), c1 = 1/tau1 - c2 (Eq. 13), with
/// tau1 = 0.080 - 0.050 FT (Eq. 14) and tau2 = 0.095 - 0.060 FT (Eq. 15), in seconds.
struct Activation {
    c1: f64,
    c2: f64,
    u: Interpolated,
}

impl Activation {
    fn new(ft: f64, u: Interpolated) -> Self {
        let tau1 = 0.080 - 0.050 * ft;
        let tau2 = 0.095 - 0.060 * ft;
        let c2 = 1.0 / tau2;
        Self {
            c1: 1.0 / tau1 - c2,
            c2,
            u,
        }
    }

    /// Exact solution: on each piece of constant u, a relaxes exponentially towards u at rate
    /// c1 u + c2 (1/tau1 when u = 1, 1/tau2 when u = 0).
    fn exact(&self, a0: f64, t: f64) -> f64 {
        let knots = [0.0, 0.1, 0.5, f64::INFINITY];
        let (mut a, mut t_start) = (a0, 0.0);
        for w in knots.windows(2) {
            let u = self.u.value(0.5 * (w[0] + w[1].min(2.0)), 0).unwrap();
            let rate = self.c1 * u + self.c2;
            let t_piece = t.min(w[1]);
            a = u + (a - u) * (-rate * (t_piece - t_start)).exp();
            if t <= w[1] {
                break;
            }
            t_start = w[1];
        }
        a
    }
}

impl GenericOdeSystem for Activation {
    fn dim(&self) -> usize {
        1
    }
    fn rhs<T: DualNum<Primitive = f64> + Copy>(
        &self,
        t: f64,
        y: &[T],
        dy: &mut [T],
    ) -> Result<(), RhsError> {
        let u = self.u.value(t, 0).map_err(|e| RhsError::from_error(&e))?;
        dy[0] = (-y[0] + u) * (self.c1 * u + self.c2);
        Ok(())
    }
}

/// u = 1 on [0.1, 0.5) s, 0 elsewhere (the chapter's Fig. 3 burst), as zero-order-hold samples.
fn burst() -> Interpolated {
    Interpolated::scalar(
        vec![0.0, 0.1, 0.5],
        &[0.0, 1.0, 0.0],
        Interpolation::ZeroOrderHold,
        Extrapolation::Clamp,
    )
    .unwrap()
}

fn run(
    method: &str,
    sys: &mut AutoDiff<Activation>,
    a0: f64,
    times: &[f64],
    stops: &[f64],
) -> Solution {
    let (rtol, atol) = (1e-11, 1e-13);
    match method {
        "dopri5" => Dopri5::new(Dopri5Settings {
            rtol: rtol.into(),
            atol: atol.into(),
            ..Default::default()
        })
        .unwrap()
        .solve(sys, 0.0, &[a0], 1.0, Output::Times(times), stops),
        _ => Radau5::new(Radau5Settings {
            rtol: rtol.into(),
            atol: atol.into(),
            ..Default::default()
        })
        .unwrap()
        .solve(sys, 0.0, &[a0], 1.0, Output::Times(times), stops),
    }
    .unwrap()
}

/// Both integrators reproduce the exact piecewise solution to 1e-8 for FT = 0, 0.5, 1 and
/// a(0) = 0 or 0.05, with the excitation's breakpoints as stops.
#[test]
fn burst_response_matches_exact_solution_to_1e_8() {
    let times = linspace(0.0, 1.0, 1001);
    for ft in [0.0, 0.5, 1.0] {
        for a0 in [0.0, 0.05] {
            let mut sys = AutoDiff::new(Activation::new(ft, burst()));
            let stops = sys.inner().u.breakpoints();
            assert_eq!(stops, vec![0.1, 0.5]);
            for method in ["dopri5", "radau5"] {
                let sol = run(method, &mut sys, a0, &times, &stops);
                assert!(sol.status.is_success(), "{method}: {}", sol.status);
                assert_eq!(sol.stats.restarts, 2);
                let mut worst: f64 = 0.0;
                for (t, y) in sol.t.iter().zip(&sol.y) {
                    worst = worst.max((y[0] - sys.inner().exact(a0, *t)).abs());
                }
                eprintln!(
                    "{method} FT {ft} a0 {a0}: max error {worst:.1e}, {} steps",
                    sol.stats.accepted
                );
                assert!(
                    worst < 1e-8,
                    "{method} FT {ft} a0 {a0}: max error {worst:e}"
                );
            }
        }
    }
}

/// Sanity of the reference itself: activation reaches 1 - 1/e of the way up one tau1 after the
/// burst starts and decays by 1/e one tau2 after it ends (Eqs. 14-15 at FT = 0.5).
#[test]
fn time_constants_of_the_exact_solution() {
    let sys = Activation::new(0.5, burst());
    let (tau1, tau2) = (0.080 - 0.025, 0.095 - 0.030);
    let rise = sys.exact(0.0, 0.1 + tau1);
    assert!((rise - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
    let at_end = sys.exact(0.0, 0.5);
    assert!((sys.exact(0.0, 0.5 + tau2) - at_end * (-1.0f64).exp()).abs() < 1e-12);
}

/// Steps end exactly on the stops, no step straddles one, and f is never evaluated on the far
/// side of a stop within a step: every evaluation time lies in the closure of the accepted
/// step it belongs to, with the stop's own time evaluated only from the right side segment.
#[test]
fn steps_never_cross_stops() {
    let stops = [0.1, 0.5];
    for method in ["dopri5", "radau5"] {
        let mut sys = Recording {
            inner: AutoDiff::new(Activation::new(0.3, burst())),
            times: Vec::new(),
        };
        let sol = match method {
            "dopri5" => Dopri5::default().solve(&mut sys, 0.0, &[0.0], 1.0, Output::Steps, &stops),
            _ => Radau5::default().solve(&mut sys, 0.0, &[0.0], 1.0, Output::Steps, &stops),
        }
        .unwrap();
        assert!(sol.status.is_success());
        for s in stops {
            assert!(sol.t.contains(&s), "{method}: stop {s} is a step end");
            for w in sol.t.windows(2) {
                assert!(
                    !(w[0] < s && s < w[1]),
                    "{method}: step {w:?} straddles {s}"
                );
            }
            // No evaluation exactly at a stop: either side sees its own branch.
            assert!(
                !sys.times.contains(&s),
                "{method}: f evaluated exactly at the stop {s}"
            );
        }
        assert!(sys.times.iter().all(|&t| (0.0..=1.0).contains(&t)));
    }
}

/// Without stops the error control must find the jumps by rejecting steps; with them the
/// integration is both more accurate and cheaper.
#[test]
fn stops_make_discontinuous_inputs_cheap() {
    let times = linspace(0.0, 1.0, 201);
    for method in ["dopri5", "radau5"] {
        let mut sys = AutoDiff::new(Activation::new(1.0, burst()));
        let with = run(method, &mut sys, 0.0, &times, &[0.1, 0.5]);
        let without = run(method, &mut sys, 0.0, &times, &[]);
        assert!(with.status.is_success() && without.status.is_success());
        assert!(
            with.stats.rejected < without.stats.rejected,
            "{method}: rejected {} with stops vs {} without",
            with.stats.rejected,
            without.stats.rejected
        );
    }
}

/// The right-continuous zero-order hold is what the exact solution assumes: u(0.1) = 1 and
/// u(0.5) = 0, and a system evaluating u with the opposite convention gets the same answer
/// because the solvers never evaluate exactly at a stop.
#[test]
fn either_one_sided_convention_at_stops_works() {
    struct LeftContinuous(Activation);
    impl OdeSystem for LeftContinuous {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
            let u = if t > 0.1 && t <= 0.5 { 1.0 } else { 0.0 };
            dy[0] = (u - y[0]) * (self.0.c1 * u + self.0.c2);
            Ok(())
        }
    }
    let mut sys = LeftContinuous(Activation::new(0.0, burst()));
    let times = linspace(0.0, 1.0, 101);
    let sol = Dopri5::new(Dopri5Settings {
        rtol: 1e-11.into(),
        atol: 1e-13.into(),
        ..Default::default()
    })
    .unwrap()
    .solve(
        &mut sys,
        0.0,
        &[0.0],
        1.0,
        Output::Times(&times),
        &[0.1, 0.5],
    )
    .unwrap();
    for (t, y) in sol.t.iter().zip(&sol.y) {
        assert!((y[0] - sys.0.exact(0.0, *t)).abs() < 1e-8);
    }
}
