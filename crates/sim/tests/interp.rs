//! Sampled signals: values, conventions at samples, extrapolation, breakpoints, bad data.

use hilltop_sim::{Extrapolation, Interpolated, Interpolation, SimError};

fn two_channel(method: Interpolation, extra: Extrapolation) -> Interpolated {
    Interpolated::new(
        vec![0.0, 1.0, 3.0],
        &[vec![0.0, 10.0], vec![2.0, 10.0], vec![0.0, 4.0]],
        method,
        extra,
    )
    .unwrap()
}

#[test]
fn linear_interpolates_between_samples_and_clamps_outside() {
    let s = two_channel(Interpolation::Linear, Extrapolation::Clamp);
    let mut out = [0.0; 2];
    for (t, want) in [
        (0.0, [0.0, 10.0]),
        (0.25, [0.5, 10.0]),
        (1.0, [2.0, 10.0]),
        (2.0, [1.0, 7.0]),
        (3.0, [0.0, 4.0]),
        (-5.0, [0.0, 10.0]),
        (9.0, [0.0, 4.0]),
    ] {
        s.eval(t, &mut out).unwrap();
        assert!(
            (out[0] - want[0]).abs() < 1e-15 && (out[1] - want[1]).abs() < 1e-15,
            "t {t}: {out:?}"
        );
        assert_eq!(s.value(t, 0).unwrap(), out[0]);
        assert_eq!(s.value(t, 1).unwrap(), out[1]);
    }
}

#[test]
fn zero_order_hold_is_right_continuous() {
    let s = two_channel(Interpolation::ZeroOrderHold, Extrapolation::Clamp);
    assert_eq!(s.value(0.999_999, 0).unwrap(), 0.0);
    assert_eq!(
        s.value(1.0, 0).unwrap(),
        2.0,
        "the new value holds from its sample time on"
    );
    assert_eq!(s.value(2.9, 1).unwrap(), 10.0);
    assert_eq!(s.value(3.0, 1).unwrap(), 4.0);
    assert_eq!(s.value(-1.0, 0).unwrap(), 0.0);
    assert_eq!(s.value(10.0, 1).unwrap(), 4.0);
}

#[test]
fn error_extrapolation_rejects_times_outside_the_range() {
    let s = two_channel(Interpolation::Linear, Extrapolation::Error);
    assert_eq!(
        s.value(-0.1, 0),
        Err(SimError::OutOfRange {
            t: -0.1,
            start: 0.0,
            end: 3.0
        })
    );
    assert!(s.value(3.0 + 1e-9, 0).is_err());
    assert!(s.value(f64::NAN, 0).is_err());
    assert!(s.value(0.0, 0).is_ok() && s.value(3.0, 0).is_ok());
    let mut out = [0.0; 2];
    assert!(
        s.eval(4.0, &mut out)
            .unwrap_err()
            .to_string()
            .contains("outside")
    );
}

/// Breakpoints are where the signal is not smooth: jumps for zero-order hold, slope changes
/// for linear interpolation (including the ends, where clamping flattens the signal).
#[test]
fn breakpoints_are_the_non_smooth_times() {
    let zoh = Interpolated::scalar(
        vec![0.0, 0.1, 0.2, 0.5, 0.6],
        &[0.0, 1.0, 1.0, 0.0, 0.0],
        Interpolation::ZeroOrderHold,
        Extrapolation::Clamp,
    )
    .unwrap();
    assert_eq!(zoh.breakpoints(), vec![0.1, 0.5]);
    let lin = Interpolated::scalar(
        vec![0.0, 1.0, 2.0, 3.0, 4.0],
        &[0.0, 1.0, 2.0, 2.0, 2.0],
        Interpolation::Linear,
        Extrapolation::Clamp,
    )
    .unwrap();
    // Slope 0 | 1, 1 | 0: kinks at 0 and 2; 1 is smooth; 3 and 4 are flat on both sides.
    assert_eq!(lin.breakpoints(), vec![0.0, 2.0]);
    assert_eq!(
        two_channel(Interpolation::Linear, Extrapolation::Clamp).breakpoints(),
        vec![0.0, 1.0, 3.0]
    );
}

#[test]
fn malformed_samples_are_rejected_with_a_reason() {
    let m = Interpolation::Linear;
    let e = Extrapolation::Clamp;
    let msg = |r: Result<Interpolated, SimError>| r.unwrap_err().to_string();
    assert!(msg(Interpolated::scalar(vec![], &[], m, e)).contains("no samples"));
    assert!(msg(Interpolated::scalar(vec![0.0, 1.0], &[1.0], m, e)).contains("one row per time"));
    assert!(
        msg(Interpolated::scalar(vec![0.0, 0.0], &[1.0, 2.0], m, e))
            .contains("strictly increasing")
    );
    assert!(msg(Interpolated::scalar(vec![0.0, f64::NAN], &[1.0, 2.0], m, e)).contains("finite"));
    assert!(
        msg(Interpolated::scalar(
            vec![0.0, 1.0],
            &[1.0, f64::INFINITY],
            m,
            e
        ))
        .contains("finite")
    );
    assert!(
        msg(Interpolated::new(
            vec![0.0, 1.0],
            &[vec![1.0], vec![1.0, 2.0]],
            m,
            e
        ))
        .contains("row 1")
    );
    assert!(msg(Interpolated::new(vec![0.0], &[vec![]], m, e)).contains("no channels"));
    let s = two_channel(m, e);
    assert!(s.value(0.0, 2).unwrap_err().to_string().contains("channel"));
    assert!(s.eval(0.0, &mut [0.0; 3]).is_err());
}

#[test]
fn single_sample_signal_is_constant() {
    let s = Interpolated::scalar(
        vec![1.0],
        &[0.3],
        Interpolation::Linear,
        Extrapolation::Clamp,
    )
    .unwrap();
    assert_eq!(s.value(-4.0, 0).unwrap(), 0.3);
    assert_eq!(s.value(7.0, 0).unwrap(), 0.3);
    assert!(s.breakpoints().is_empty());
}
