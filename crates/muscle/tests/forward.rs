//! Forward-simulation helpers: the returned states satisfy the residual they invert (Eq. 41 = 0),
//! round trips through the closed-form FV inverses, and clear errors where no solution exists.

use hilltop_muscle::{
    ForceLengthModel, ForceVelocityModel, Muscle, MuscleError, MuscleModel, MuscleParams, PecModel,
    SecModel, force_velocity,
};

fn models() -> Vec<MuscleModel> {
    let mut out = Vec::new();
    for sec in [
        SecModel::Quadratic,
        SecModel::QuadraticRegularized,
        SecModel::Exponential,
    ] {
        for fv in [ForceVelocityModel::Hatze, ForceVelocityModel::McLean] {
            for pec in [
                PecModel::None,
                PecModel::ParallelToCc,
                PecModel::ParallelToMuscle,
            ] {
                out.push(MuscleModel {
                    sec,
                    force_velocity: fv,
                    pec,
                    ..MuscleModel::default()
                });
            }
        }
    }
    out
}

fn pennate() -> MuscleParams {
    // soleus-like: short fibers, long tendon, 25 degrees pennation
    MuscleParams {
        f_max: 3000.0,
        l_opt: 0.05,
        l_slack: 0.25,
        pennation_opt: 0.44,
        ..MuscleParams::DEFAULT
    }
}

#[test]
fn equilibrium_fiber_length_zeroes_the_residual() {
    for model in models() {
        let m = Muscle::new(pennate(), model).unwrap();
        for a in [0.05, 0.3, 1.0] {
            for lm in [0.29, 0.30, 0.31] {
                let l = m.equilibrium_fiber_length(a, lm).unwrap();
                let r = m.contraction_residual(a, l, 0.0, lm, 0.0);
                assert!(
                    r.abs() < 1e-9,
                    "{model:?} a={a} lm={lm}: l={l}, residual {r}"
                );
                assert!(l > 0.3 && l < 2.5, "implausible l = {l}");
            }
        }
    }
}

#[test]
fn fiber_velocity_zeroes_the_residual() {
    for model in models() {
        let m = Muscle::new(pennate(), model).unwrap();
        let lm = 0.30;
        let a = 0.6;
        let l_eq = m.equilibrium_fiber_length(a, lm).unwrap();
        // fiber shorter than equilibrium -> tendon stretched more -> CC must lengthen, and v.v.
        for (dl, sign) in [(-0.004, 1.0), (0.004, -1.0)] {
            let l = l_eq + dl;
            let v = m.fiber_velocity(a, l, lm, 0.0).unwrap();
            assert!(v * sign > 0.0, "{model:?}: l = {l}, v = {v}");
            let r = m.contraction_residual(a, l, v, lm, 0.0);
            assert!(r.abs() < 1e-9, "{model:?}: residual {r} at v = {v}");
        }
        // at equilibrium the velocity is ~0 for McLean (FV(0) = 1); Hatze's FV(0) != 1 gives a
        // small nonzero value, still satisfying the residual
        let v = m.fiber_velocity(a, l_eq, lm, 0.0).unwrap();
        if model.force_velocity == ForceVelocityModel::McLean {
            assert!(v.abs() < 1e-8, "v at equilibrium {v}");
        }
    }
}

#[test]
fn damped_fiber_velocity_zeroes_the_residual() {
    let params = MuscleParams {
        d_sec: 200.0,
        ..pennate()
    };
    for model in models() {
        let m = Muscle::new(params, model).unwrap();
        for lm_dot in [-0.1, 0.0, 0.2] {
            let v = m.fiber_velocity(0.5, 0.9, 0.30, lm_dot).unwrap();
            let r = m.contraction_residual(0.5, 0.9, v, 0.30, lm_dot);
            assert!(r.abs() < 1e-9, "{model:?}: residual {r}");
        }
    }
}

#[test]
fn fv_inverses_round_trip() {
    let (cecc, delta, vmax) = (1.45, 5.67, 12.0);
    let a = force_velocity::hill_a_from_ft(0.5);
    let b = vmax * a;
    for lambda in [1.0, 0.6] {
        for v in [-11.0, -3.0, -0.5, 0.0, 0.1, 0.5, 2.0, 5.0, 50.0] {
            let f = force_velocity::mclean(v, a, b, cecc, delta, lambda);
            let back = force_velocity::mclean_inverse(f, a, b, cecc, delta, lambda).unwrap();
            assert!(
                (back - v).abs() < 1e-9 * (1.0 + v.abs()),
                "McLean v={v}: {back}"
            );
        }
    }
    for v in [-11.0, -3.0, 0.0, 2.0, 5.0] {
        let f = force_velocity::hatze(v, vmax, cecc, 2.64, -0.137);
        let back = force_velocity::hatze_inverse(f, vmax, cecc, 2.64, -0.137).unwrap();
        assert!((back - v).abs() < 1e-8, "Hatze v={v}: {back}");
    }
    assert!(force_velocity::hatze_inverse(1.45, vmax, cecc, 2.64, -0.137).is_none());
    assert!(force_velocity::hatze_inverse(0.0, vmax, cecc, 2.64, -0.137).is_none());
}

#[test]
fn hatze_cannot_hold_more_than_cecc() {
    // Tendon stretched to 8 % strain (about 4 F_o with U_o = 0.04) while the CC at a = 0.2 can hold
    // at most C_ecc F_o a FL: no velocity.
    let p = MuscleParams {
        pennation_opt: 0.0,
        ..MuscleParams::DEFAULT
    };
    let m = Muscle::new(p, MuscleModel::default()).unwrap();
    let lm = p.l_slack * 1.08 + p.l_opt;
    match m.fiber_velocity(0.2, 1.0, lm, 0.0) {
        Err(MuscleError::NoEquilibriumVelocity {
            required_fv,
            fv_max,
            ..
        }) => {
            assert!(
                required_fv > fv_max && fv_max == p.cecc,
                "{required_fv} {fv_max}"
            );
        }
        other => panic!("expected NoEquilibriumVelocity, got {other:?}"),
    }
    // zero activation: no CC force at all
    let err = m.fiber_velocity(0.0, 1.0, lm, 0.0).unwrap_err();
    assert!(
        matches!(err, MuscleError::NoEquilibriumVelocity { .. }),
        "{err}"
    );
    // bad state
    let err = m.fiber_velocity(1.5, 1.0, lm, 0.0).unwrap_err();
    assert!(err.to_string().contains("`a`"), "{err}");
}

#[test]
fn equilibrium_reports_a_too_short_muscle() {
    let m = Muscle::new(MuscleParams::DEFAULT, MuscleModel::default()).unwrap();
    // shorter than the tendon slack length: the tendon can never pull
    let err = m.equilibrium_fiber_length(0.5, 0.15).unwrap_err();
    assert!(matches!(err, MuscleError::NoEquilibriumLength(_)), "{err}");
    assert!(err.to_string().contains("too short"), "{err}");
}

#[test]
fn passive_muscle_rests_with_slack_tendon() {
    // a = 0, Eq. 8 SEC, no PEC: the only equilibrium has the tendon exactly at slack
    let m = Muscle::new(MuscleParams::DEFAULT, MuscleModel::default()).unwrap();
    let lm = 0.32;
    let l = m.equilibrium_fiber_length(0.0, lm).unwrap();
    let expect = (lm - MuscleParams::DEFAULT.l_slack) / MuscleParams::DEFAULT.l_opt;
    assert!((l - expect).abs() < 1e-9, "l = {l}, expected {expect}");
    // with the CC-parallel PEC and a long muscle, the PEC stretches the tendon
    let model = MuscleModel {
        pec: PecModel::ParallelToCc,
        force_length: ForceLengthModel::Gaussian,
        ..MuscleModel::default()
    };
    let m = Muscle::new(MuscleParams::DEFAULT, model).unwrap();
    let l = m.equilibrium_fiber_length(0.0, 0.34).unwrap();
    assert!(m.tendon_force(l, 0.0, 0.34, 0.0) > 0.0 && l > 1.0);
}
