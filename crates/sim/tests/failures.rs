//! How integrations end when they cannot succeed, and how bad input is reported.

mod common;

use common::{Decay, Harmonic};
use hilltop_sim::{
    Dopri5, Dopri5Settings, IntegratorSettings, OdeSystem, Output, Radau5, Radau5Settings,
    RhsError, SimError, Solution, Status, Tolerance,
};

fn both(mut run: impl FnMut(&IntegratorSettings) -> Solution) -> [Solution; 2] {
    [
        run(&IntegratorSettings::Dopri5(Dopri5Settings::default())),
        run(&IntegratorSettings::Radau5(Radau5Settings::default())),
    ]
}

/// y' = -y, but f returns NaN for y < 0 (like sqrt of a negative length). A huge first step
/// overshoots into y < 0; the solver retries with smaller steps and succeeds.
struct NanBelowZero;
impl OdeSystem for NanBelowZero {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
        dy[0] = if y[0] < 0.0 { f64::NAN } else { -y[0] };
        Ok(())
    }
}

#[test]
fn non_finite_values_are_retried_with_smaller_steps() {
    for mut s in [
        IntegratorSettings::Dopri5(Dopri5Settings::default()),
        IntegratorSettings::Radau5(Radau5Settings::default()),
    ] {
        match &mut s {
            IntegratorSettings::Dopri5(d) => d.h_init = Some(50.0),
            IntegratorSettings::Radau5(r) => r.h_init = Some(50.0),
            _ => unreachable!(),
        }
        let sol = s
            .solve(&mut NanBelowZero, 0.0, &[1.0], 100.0, Output::Final, &[])
            .unwrap();
        assert!(sol.status.is_success(), "{}", sol.status);
        assert!(sol.stats.retries >= 1, "{:?}", sol.stats);
        assert!((sol.y_final[0] - (-100.0f64).exp()).abs() < 1e-8);
    }
}

/// f becomes NaN for t > 1 whatever the step: the solver gives up with NonFinite near t = 1.
#[test]
fn persistent_non_finite_values_end_with_status() {
    struct NanAfterOne;
    impl OdeSystem for NanAfterOne {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
            dy[0] = -y[0];
            dy[1] = if t > 1.0 { f64::INFINITY } else { 0.0 };
            Ok(())
        }
    }
    for sol in both(|s| {
        s.solve(&mut NanAfterOne, 0.0, &[1.0, 0.0], 2.0, Output::Steps, &[])
            .unwrap()
    }) {
        match sol.status {
            Status::NonFinite { t, .. } => assert!((t - 1.0).abs() < 1e-3 && t <= 1.0, "t = {t}"),
            ref other => panic!("expected NonFinite, got {other}"),
        }
        assert_eq!(sol.t_final, *sol.t.last().unwrap());
        assert!(
            (sol.y_final[0] - (-sol.t_final).exp()).abs() < 1e-5,
            "state up to the failure is kept"
        );
    }
}

/// The rhs returns an error past t = 0.5 (e.g. no CC velocity balances the tendon force):
/// status RhsError with the system's message, after retries.
#[test]
fn rhs_errors_end_with_status_and_message() {
    struct FailsLate;
    impl OdeSystem for FailsLate {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
            if t > 0.5 {
                return Err(RhsError::new("tendon force above the eccentric limit"));
            }
            dy[0] = -y[0];
            Ok(())
        }
    }
    for sol in both(|s| {
        s.solve(&mut FailsLate, 0.0, &[1.0], 1.0, Output::Final, &[])
            .unwrap()
    }) {
        match &sol.status {
            Status::RhsError { t, error } => {
                assert!(*t <= 0.5 && *t > 0.49, "t = {t}");
                assert!(error.message.contains("eccentric"));
                assert!(sol.stats.retries > 0);
            }
            other => panic!("expected RhsError, got {other}"),
        }
        assert!(sol.status.to_string().contains("eccentric"));
    }
}

/// An error at the initial state cannot be retried: it is reported at t0 at once.
#[test]
fn rhs_error_at_initial_state_is_reported_immediately() {
    struct Never;
    impl OdeSystem for Never {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, _y: &[f64], _dy: &mut [f64]) -> Result<(), RhsError> {
            Err(RhsError::new("undefined"))
        }
    }
    for sol in both(|s| {
        s.solve(&mut Never, 0.0, &[1.0], 1.0, Output::Final, &[])
            .unwrap()
    }) {
        assert!(
            matches!(sol.status, Status::RhsError { t, .. } if t == 0.0),
            "{}",
            sol.status
        );
        assert_eq!(sol.stats.rhs_evals, 1);
    }
}

#[test]
fn max_steps_is_reported() {
    let mut s = IntegratorSettings::Dopri5(Dopri5Settings {
        max_steps: 10,
        ..Default::default()
    });
    let sol = s
        .solve(
            &mut Harmonic { omega: 10.0 },
            0.0,
            &[1.0, 0.0],
            100.0,
            Output::Final,
            &[],
        )
        .unwrap();
    assert!(
        matches!(sol.status, Status::MaxSteps { max_steps: 10, .. }),
        "{}",
        sol.status
    );
    assert_eq!(sol.stats.steps, 10);
    s = IntegratorSettings::Radau5(Radau5Settings {
        max_steps: 10,
        ..Default::default()
    });
    let sol = s
        .solve(
            &mut Harmonic { omega: 10.0 },
            0.0,
            &[1.0, 0.0],
            100.0,
            Output::Final,
            &[],
        )
        .unwrap();
    assert!(
        matches!(sol.status, Status::MaxSteps { .. }),
        "{}",
        sol.status
    );
    assert!(sol.t_final > 0.0 && sol.t_final < 100.0);
}

/// y' = y^2, y(0) = 1 blows up at t = 1 (y = 1/(1 - t)): the step size collapses there.
#[test]
fn finite_time_blow_up_ends_with_small_step_size() {
    struct Blowup;
    impl OdeSystem for Blowup {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
            dy[0] = y[0] * y[0];
            Ok(())
        }
    }
    for sol in both(|s| {
        s.solve(&mut Blowup, 0.0, &[1.0], 2.0, Output::Final, &[])
            .unwrap()
    }) {
        match sol.status {
            Status::StepSizeTooSmall { t, .. }
            | Status::NewtonFailure { t, .. }
            | Status::NonFinite { t, .. } => {
                assert!((t - 1.0).abs() < 1e-3, "stopped at {t}")
            }
            ref other => panic!("expected a failure near t = 1, got {other}"),
        }
    }
}

/// A user h_min above what the error control needs near the blow-up is reported.
#[test]
fn h_min_is_enforced() {
    struct Blowup;
    impl OdeSystem for Blowup {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
            dy[0] = y[0] * y[0];
            Ok(())
        }
    }
    let s = Dopri5Settings {
        h_min: 1e-3,
        ..Default::default()
    };
    let sol = Dopri5::new(s)
        .unwrap()
        .solve(&mut Blowup, 0.0, &[1.0], 2.0, Output::Final, &[])
        .unwrap();
    assert!(
        matches!(sol.status, Status::StepSizeTooSmall { h, .. } if h < 1e-3),
        "{}",
        sol.status
    );
}

#[test]
fn h_max_limits_steps() {
    let s = Dopri5Settings {
        h_max: Some(0.01),
        ..Default::default()
    };
    let sol = Dopri5::new(s)
        .unwrap()
        .solve(
            &mut Decay { lambda: 1.0 },
            0.0,
            &[1.0],
            1.0,
            Output::Steps,
            &[],
        )
        .unwrap();
    assert!(sol.t.windows(2).all(|w| w[1] - w[0] <= 0.01 + 1e-15));
    assert!(sol.stats.accepted >= 100);
    let s = Radau5Settings {
        h_max: Some(0.01),
        ..Default::default()
    };
    let sol = Radau5::new(s)
        .unwrap()
        .solve(
            &mut Decay { lambda: 1.0 },
            0.0,
            &[1.0],
            1.0,
            Output::Steps,
            &[],
        )
        .unwrap();
    assert!(sol.t.windows(2).all(|w| w[1] - w[0] <= 0.01 + 1e-15));
}

#[test]
fn bad_input_is_an_error_naming_the_problem() {
    let d = Dopri5::default();
    let mut sys = Decay { lambda: 1.0 };
    let err = d
        .solve(&mut sys, 0.0, &[1.0, 2.0], 1.0, Output::Final, &[])
        .unwrap_err();
    assert_eq!(
        err,
        SimError::DimensionMismatch {
            what: "y0",
            expected: 1,
            found: 2
        }
    );
    let err = d
        .solve(&mut sys, 0.0, &[f64::NAN], 1.0, Output::Final, &[])
        .unwrap_err();
    assert!(
        err.to_string().contains("y0") && err.to_string().contains("finite"),
        "{err}"
    );
    let err = d
        .solve(&mut sys, 1.0, &[1.0], 0.0, Output::Final, &[])
        .unwrap_err();
    assert!(err.to_string().contains("t0 <= t_end"), "{err}");
    let err = d
        .solve(&mut sys, 0.0, &[1.0], 1.0, Output::Times(&[0.5, 0.2]), &[])
        .unwrap_err();
    assert!(
        err.to_string().contains("output times") && err.to_string().contains("entry 1"),
        "{err}"
    );
    let err = d
        .solve(&mut sys, 0.0, &[1.0], 1.0, Output::Times(&[1.5]), &[])
        .unwrap_err();
    assert!(err.to_string().contains("within [0, 1]"), "{err}");
    let err = d
        .solve(&mut sys, 0.0, &[1.0], 1.0, Output::Final, &[f64::NAN])
        .unwrap_err();
    assert!(err.to_string().contains("tstops"), "{err}");
    let per = Dopri5::new(Dopri5Settings {
        atol: Tolerance::PerComponent(vec![1e-8, 1e-8]),
        ..Default::default()
    })
    .unwrap();
    let err = per
        .solve(&mut sys, 0.0, &[1.0], 1.0, Output::Final, &[])
        .unwrap_err();
    assert_eq!(
        err,
        SimError::DimensionMismatch {
            what: "atol",
            expected: 1,
            found: 2
        }
    );
    let err = d
        .solve_fixed(&mut sys, 0.0, &[1.0], 1.0, 0, Output::Final)
        .unwrap_err();
    assert!(err.to_string().contains("n_steps"), "{err}");
}

#[test]
fn zero_length_span_returns_initial_state() {
    let sol = Radau5::default()
        .solve(
            &mut Decay { lambda: 1.0 },
            2.0,
            &[3.0],
            2.0,
            Output::Times(&[2.0]),
            &[],
        )
        .unwrap();
    assert!(sol.status.is_success());
    assert_eq!(
        (sol.t.clone(), sol.y.clone(), sol.y_final.clone()),
        (vec![2.0], vec![vec![3.0]], vec![3.0])
    );
}

/// Stops outside (t0, t_end), duplicates and unsorted stops are accepted; output exactly at a
/// stop is the state there.
#[test]
fn stops_may_be_unsorted_duplicated_or_outside() {
    let stops = [0.7, -1.0, 0.3, 0.7, 5.0, 1.0];
    let mut sys = Decay { lambda: 1.0 };
    for sol in both(|s| {
        s.solve(
            &mut sys,
            0.0,
            &[1.0],
            1.0,
            Output::Times(&[0.3, 0.7, 1.0]),
            &stops,
        )
        .unwrap()
    }) {
        assert!(sol.status.is_success());
        assert_eq!(sol.stats.restarts, 2);
        for (t, y) in sol.t.iter().zip(&sol.y) {
            assert!((y[0] - (-t).exp()).abs() < 1e-6);
        }
    }
}

/// A continuation call from the final state with h_init = h_next gives the same answer as one
/// call through (stop/restart across calls).
#[test]
fn continuation_from_final_state() {
    let mut sys = Harmonic { omega: 1.0 };
    let d = Dopri5::new(Dopri5Settings {
        rtol: 1e-10.into(),
        atol: 1e-10.into(),
        ..Default::default()
    })
    .unwrap();
    let first = d
        .solve(&mut sys, 0.0, &[1.0, 0.0], 2.0, Output::Final, &[])
        .unwrap();
    let d2 = Dopri5::new(Dopri5Settings {
        rtol: 1e-10.into(),
        atol: 1e-10.into(),
        h_init: Some(first.h_next),
        ..Default::default()
    })
    .unwrap();
    let second = d2
        .solve(&mut sys, 2.0, &first.y_final, 4.0, Output::Final, &[])
        .unwrap();
    assert!((second.y_final[0] - 4f64.cos()).abs() < 1e-8);
    assert!((second.y_final[1] + 4f64.sin()).abs() < 1e-8);
}
