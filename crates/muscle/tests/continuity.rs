//! Property tests: value (and, where the chapter implies it, slope) continuity at every branch point
//! of the piecewise curves. Each side is evaluated at `x0 -+ eps`; a continuous function differs by
//! O(eps), a jump would not. Slopes come from dual numbers on each side.

use hilltop_muscle::{
    ActivationScaling, ForceVelocityModel, Muscle, MuscleModel, MuscleParams, PecModel, SecModel,
    force_length, force_velocity, pec, sec,
};
use num_dual::Dual64;
use proptest::prelude::*;

const EPS: f64 = 1e-9;

/// Value and slope on both sides of `x0`.
fn sides(f: impl Fn(Dual64) -> Dual64, x0: f64) -> ((f64, f64), (f64, f64)) {
    let l = f(Dual64::from_re(x0 - EPS).derivative());
    let r = f(Dual64::from_re(x0 + EPS).derivative());
    ((l.re, l.eps), (r.re, r.eps))
}

fn value_continuous(
    name: &str,
    f: impl Fn(Dual64) -> Dual64,
    x0: f64,
) -> Result<(), TestCaseError> {
    let ((vl, sl), (vr, sr)) = sides(f, x0);
    let bound = 4.0 * EPS * (1.0 + sl.abs().max(sr.abs())) + 1e-12 * (1.0 + vl.abs());
    prop_assert!(
        (vl - vr).abs() <= bound,
        "{name}: value jumps at {x0}: {vl} vs {vr}"
    );
    Ok(())
}

fn slope_continuous(
    name: &str,
    f: impl Fn(Dual64) -> Dual64,
    x0: f64,
    curvature: f64,
) -> Result<(), TestCaseError> {
    value_continuous(name, &f, x0)?;
    let ((_, sl), (_, sr)) = sides(f, x0);
    let bound = 4.0 * EPS * curvature + 1e-9 * (1.0 + sl.abs());
    prop_assert!(
        (sl - sr).abs() <= bound,
        "{name}: slope jumps at {x0}: {sl} vs {sr}"
    );
    Ok(())
}

fn d(x: f64) -> Dual64 {
    Dual64::from_re(x)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// McLean FV (Eq. 22 corrected): value and slope continuous at v = 0 (lambda = 1) and at
    /// delta nu1; with lambda != 1 (Eqs. 28-29 scale b in shortening only) the value stays continuous.
    #[test]
    fn mclean_branch_points(ft in 0.0f64..1.0, vmax in 6.0f64..14.0, cecc in 1.1f64..2.0,
                            delta in 1.0f64..10.0, lambda in 0.05f64..3.0) {
        let a = force_velocity::hill_a_from_ft(ft);
        let b = vmax * a;
        let (nu1, _, _) = force_velocity::mclean_constants(a, b, cecc, delta);
        let fv = |lam: f64| move |v: Dual64| force_velocity::mclean(v, d(a), d(b), d(cecc), d(delta), d(lam));
        let curv = 10.0 * (a + 1.0) / (b * b) * (1.0 + 1.0 / (nu1 * nu1));
        slope_continuous("mclean at 0", fv(1.0), 0.0, curv)?;
        slope_continuous("mclean at delta nu1", fv(1.0), delta * nu1, curv)?;
        slope_continuous("mclean at delta nu1 (scaled)", fv(lambda), delta * nu1, curv)?;
        value_continuous("mclean at 0 (scaled)", fv(lambda), 0.0)?;
        // value at delta nu1 from Eqs. 23-25: (C_ecc delta + 1) / (delta + 1)
        let at = force_velocity::mclean(delta * nu1, a, b, cecc, delta, 1.0);
        prop_assert!((at - (cecc * delta + 1.0) / (delta + 1.0)).abs() < 1e-12);
    }

    /// SEC at slack: Eq. 6 value and slope (0) continuous; Eq. 8 value and slope (K_0) continuous.
    #[test]
    fn sec_at_slack(l_slack in 0.02f64..0.5, f_max in 100.0f64..8000.0, u0 in 0.02f64..0.1, k0 in 0.0f64..20.0) {
        let k1 = sec::stiffness_k1(f_max, u0, l_slack);
        slope_continuous("quadratic", |x| sec::force_quadratic(x, d(l_slack), d(f_max), d(u0)), l_slack, 2.0 * k1)?;
        slope_continuous("regularized", |x| sec::force_quadratic_regularized(x, d(l_slack), d(f_max), d(u0), d(k0)), l_slack, 2.0 * k1)?;
        let ((_, s), _) = sides(|x| sec::force_quadratic_regularized(x, d(l_slack), d(f_max), d(u0), d(k0)), l_slack);
        prop_assert!((s - k0).abs() < 1e-6 * (1.0 + k0), "slope at slack {s}, K_0 {k0}");
    }

    /// Parabolic FL (Eq. 18) is value-continuous where the parabola meets zero (slope jumps there,
    /// as the chapter's "max" implies).
    #[test]
    fn parabolic_zero_crossings(w1 in 0.2f64..0.9) {
        let f = |x: Dual64| force_length::parabolic(x, d(w1));
        value_continuous("parabolic at 1 - w1", f, 1.0 - w1)?;
        value_continuous("parabolic at 1 + w1", f, 1.0 + w1)?;
    }

    /// PEC at slack (both placements): value and slope continuous (quadratic onset).
    #[test]
    fn pec_at_slack(pec_slack in 0.8f64..1.3, pec_strain in 0.2f64..0.9, l_opt in 0.03f64..0.2,
                    l_slack in 0.05f64..0.4, theta in 0.0f64..0.5) {
        let f_max = 1000.0;
        let curv = 2.0 * f_max / (pec_strain * pec_strain);
        slope_continuous("pec cc", |l| pec::force_cc(l, d(f_max), d(pec_slack), d(pec_strain)), pec_slack, curv)?;
        let lm0 = pec::muscle_slack_length(l_slack, l_opt, theta, pec_slack);
        let curv = curv / (l_opt * l_opt);
        slope_continuous("pec muscle", |lm| pec::force_muscle(lm, d(f_max), d(l_opt), d(l_slack), d(theta), d(pec_slack), d(pec_strain)), lm0, curv)?;
    }

    /// The whole contraction residual: continuous in l_dot at 0 for every McLean muscle, and
    /// slope-continuous there without activation scaling; continuous in lm at the SEC slack length.
    #[test]
    fn residual_branch_points(a in 0.05f64..1.0, l in 0.7f64..1.3, theta in 0.0f64..0.4, scaling in 0usize..3,
                              sec_idx in 0usize..3, pec_idx in 0usize..3) {
        let params = MuscleParams { pennation_opt: theta, ..MuscleParams::DEFAULT };
        let activation_scaling = [ActivationScaling::None, ActivationScaling::McLean, ActivationScaling::Umberger][scaling];
        let model = MuscleModel {
            force_velocity: ForceVelocityModel::McLean,
            activation_scaling,
            sec: [SecModel::Quadratic, SecModel::QuadraticRegularized, SecModel::Exponential][sec_idx],
            pec: [PecModel::None, PecModel::ParallelToCc, PecModel::ParallelToMuscle][pec_idx],
            ..MuscleModel::default()
        };
        let m = Muscle::new(params, model).unwrap().cast::<Dual64>();
        let lm_slack = params.l_slack - m.sec_length(d(l), d(0.0)).re;
        let lm = lm_slack + 0.005;
        let f = |v: Dual64| m.contraction_residual(d(a), d(l), v, d(lm), d(0.0));
        if activation_scaling == ActivationScaling::None {
            slope_continuous("residual at l_dot = 0", f, 0.0, 10.0)?;
        } else {
            value_continuous("residual at l_dot = 0", f, 0.0)?;
        }
        let g = |x: Dual64| m.contraction_residual(d(a), d(l), d(0.0), x, d(0.0));
        slope_continuous("residual at SEC slack", g, lm_slack, 1e6)?;
    }
}

/// The activation floor inside Eqs. 28-29 keeps lambda value-continuous.
#[test]
fn scaling_floor() {
    let a0 = force_velocity::SCALING_ACTIVATION_FLOOR;
    let ((vl, _), (vr, sr)) = sides(force_velocity::scaling_mclean, a0);
    assert!(
        (vl - vr).abs() <= 4.0 * EPS * sr.abs() + 1e-12,
        "eq28 floor {vl} {vr}"
    );
    let ((vl, _), (vr, sr)) = sides(force_velocity::scaling_umberger, a0);
    assert!(
        (vl - vr).abs() <= 4.0 * EPS * sr.abs() + 1e-12,
        "eq29 floor {vl} {vr}"
    );
}
