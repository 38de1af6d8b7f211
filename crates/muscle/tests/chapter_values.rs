//! The chapter's stated numbers (Miller, Hill-Based Muscle Modeling), one test each. The reference
//! values are quoted from the chapter text next to the equation they belong to.

use hilltop_muscle::{
    ActivationScaling, ForceVelocityModel, Muscle, MuscleModel, MuscleParams, activation,
    force_length, force_velocity, sec,
};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Eq. 20: "derived to fit ... Gordon et al." with its maximum at the optimum: FL(1) = 1.000 within 1e-3.
#[test]
fn hatze_force_length_is_one_at_optimum() {
    let fl = force_length::hatze(1.0);
    assert!(close(fl, 1.0, 1e-3), "Hatze FL(1) = {fl}");
}

/// Eq. 9 text: "C_o = 0.0258 and K_2 = 92.08 give a curve with about 4% extension when F_SEC = F_o".
#[test]
fn exponential_sec_reaches_f_max_near_four_percent() {
    let p = MuscleParams::DEFAULT;
    let strain = sec::exponential_strain_at_f_max(p.c0, p.k2);
    assert!(close(strain, 0.04, 0.002), "strain at F_o = {strain}");
    // and the force there is F_o (the inverse is consistent with Eq. 9 itself)
    let f = sec::force_exponential(p.l_slack * (1.0 + strain), p.l_slack, p.f_max, p.c0, p.k2);
    assert!(close(f, p.f_max, 1e-9 * p.f_max));
    // and at exactly 4 % the force is within a few percent of F_o
    let f4 = sec::force_exponential(p.l_slack * 1.04, p.l_slack, p.f_max, p.c0, p.k2);
    assert!(
        close(f4 / p.f_max, 1.0, 0.05),
        "F(4%)/F_o = {}",
        f4 / p.f_max
    );
}

/// Eq. 7: U_o is "the SEC strain when it is loaded with the maximum isometric force".
#[test]
fn quadratic_sec_is_f_max_at_strain_u0() {
    for (f_max, l_slack, u0) in [
        (1000.0, 0.2, 0.04),
        (3883.0, 0.245, 0.1),
        (500.0, 0.03, 0.03),
    ] {
        let f = sec::force_quadratic(l_slack * (1.0 + u0), l_slack, f_max, u0);
        assert!(close(f, f_max, 1e-12 * f_max), "F = {f}, F_o = {f_max}");
        // Eq. 8 adds exactly K_0 U_o L_u on top
        let k0 = 10.0;
        let fr = sec::force_quadratic_regularized(l_slack * (1.0 + u0), l_slack, f_max, u0, k0);
        assert!(close(fr, f_max + k0 * u0 * l_slack, 1e-12 * f_max));
        // Eq. 6: zero at and below slack
        assert_eq!(sec::force_quadratic(l_slack, l_slack, f_max, u0), 0.0);
        assert_eq!(sec::force_quadratic(0.9 * l_slack, l_slack, f_max, u0), 0.0);
    }
}

/// Eq. 30 text: "FV is not exactly 1.0 at L_CC_dot = 0"; for C_ecc = 1.5, A_H = 3, B_H = -0.1 it is
/// 0.75 (1 + tanh 0.3) = 0.9685.
#[test]
fn hatze_force_velocity_at_zero_is_0_9685() {
    let p = MuscleParams::DEFAULT;
    let fv = force_velocity::hatze(0.0, p.vmax, p.cecc, p.a_h, p.b_h);
    assert!(close(fv, 0.9685, 5e-5), "Hatze FV(0) = {fv}");
    // default muscle model uses Hatze
    let m = Muscle::<f64>::default();
    assert!(close(m.force_velocity(1.0, 0.0), 0.9685, 5e-5));
}

/// Eq. 22: FV = 1 at zero velocity; the eccentric force "asymptotically approaches C_ecc F_o".
#[test]
fn mclean_force_velocity_is_one_at_zero_and_tends_to_cecc() {
    let (cecc, delta) = (1.5, 5.67);
    for ft in [0.0, 0.5, 1.0] {
        let a = force_velocity::hill_a_from_ft(ft);
        let b = 12.0 * a;
        assert_eq!(force_velocity::mclean(0.0, a, b, cecc, delta, 1.0), 1.0);
        // the hyperbolic eccentric branch (delta -> infinity keeps it active) tends to C_ecc
        let far = force_velocity::mclean(1e7, a, b, cecc, 1e12, 1.0);
        assert!(close(far, cecc, 1e-5), "FV(1e7) = {far}");
        // monotone approach from below
        let f1 = force_velocity::mclean(1.0, a, b, cecc, 1e12, 1.0);
        let f10 = force_velocity::mclean(10.0, a, b, cecc, 1e12, 1.0);
        assert!(1.0 < f1 && f1 < f10 && f10 < cecc);
        // Eq. 27: b / a is the maximum shortening velocity: FV(-v_max) = 0
        assert!(close(
            force_velocity::mclean(-12.0, a, b, cecc, delta, 1.0),
            0.0,
            1e-12
        ));
    }
}

/// Eqs. 14-15: tau_1 = 0.080 - 0.050 FT, tau_2 = 0.095 - 0.060 FT.
#[test]
fn activation_time_constants_at_ft_bounds() {
    let (t1, t2) = activation::time_constants_from_ft(0.0);
    assert!(close(t1, 0.080, 1e-15) && close(t2, 0.095, 1e-15));
    let (t1, t2) = activation::time_constants_from_ft(1.0);
    assert!(close(t1, 0.030, 1e-15) && close(t2, 0.035, 1e-15));
    // overrides win over FT
    let p = MuscleParams {
        ft: 1.0,
        tau_act: Some(0.01),
        tau_deact: Some(0.04),
        ..MuscleParams::DEFAULT
    };
    assert_eq!(p.time_constants(), (0.01, 0.04));
}

/// Eqs. 11-13: with u = 1 from rest, activation follows 1 - exp(-t / tau_1); with u = 0 it decays as
/// exp(-t / tau_2). So tau_1 and tau_2 are the rise and fall time constants.
#[test]
fn activation_rises_with_tau1_and_falls_with_tau2() {
    let (t1, t2) = (0.03, 0.05);
    // rate at a = 0, u = 1 is 1/tau_1; at a = 1, u = 0 it is -1/tau_2
    assert!(close(
        activation::derivative(0.0, 1.0, t1, t2),
        1.0 / t1,
        1e-12
    ));
    assert!(close(
        activation::derivative(1.0, 0.0, t1, t2),
        -1.0 / t2,
        1e-12
    ));
    let a = activation::step_exact(0.0, 1.0, t1, t2, t1);
    assert!(close(a, 1.0 - (-1.0f64).exp(), 1e-12));
    let a = activation::step_exact(1.0, 0.0, t1, t2, t2);
    assert!(close(a, (-1.0f64).exp(), 1e-12));
}

/// Eq. 21: L_o = L_alpha (gamma (1 - a) + 1), gamma = 0.15: 1.15 L_alpha at a = 0, L_alpha at a = 1.
#[test]
fn activation_dependent_optimal_length_bounds() {
    assert!(close(
        force_length::optimal_length_factor(0.0, 0.15),
        1.15,
        1e-15
    ));
    assert_eq!(force_length::optimal_length_factor(1.0, 0.15), 1.0);
    // in a muscle: at a = 0 the FL peak moves to l = 1.15
    let m = Muscle {
        params: MuscleParams::DEFAULT,
        model: MuscleModel {
            optimal_length_depends_on_activation: true,
            ..MuscleModel::default()
        },
    };
    assert!(close(m.force_length(0.0, 1.15), 1.0, 1e-15));
    assert!(close(m.force_length(1.0, 1.0), 1.0, 1e-15));
    assert!(m.force_length(0.0, 1.0) < 1.0);
}

/// Eqs. 28-29 both give lambda = 1 at full activation; Eq. 28 rises with activation, Eq. 29 (as
/// printed) falls.
#[test]
fn activation_scaling_factors() {
    assert!(close(force_velocity::scaling_mclean(1.0), 1.0, 1e-15));
    assert!(close(force_velocity::scaling_umberger(1.0), 1.0, 1e-15));
    assert!(force_velocity::scaling_mclean(0.2) < force_velocity::scaling_mclean(0.6));
    assert!(force_velocity::scaling_umberger(0.2) > force_velocity::scaling_umberger(0.6));
    // the model rejects scaling with the Hatze FV
    let model = MuscleModel {
        activation_scaling: ActivationScaling::McLean,
        ..MuscleModel::default()
    };
    assert!(model.validate().is_err());
    let model = MuscleModel {
        force_velocity: ForceVelocityModel::McLean,
        ..model
    };
    assert!(model.validate().is_ok());
}

/// Eqs. 33-34 with the published 0.506 (Minetti and Alexander 1997): isometric rate
/// 0.054 a F_o L_o v_max; shortening (negative CC velocity) raises it as the rational function says.
#[test]
fn minetti_alexander_rate() {
    use hilltop_muscle::energetics;
    let p = MuscleParams::DEFAULT;
    let m = Muscle::<f64>::default();
    let scale = p.f_max * p.l_opt * p.vmax; // [W] per unit activation
    assert!(close(
        m.metabolic_rate(0.5, 1.0, 0.0),
        0.5 * scale * 0.054,
        1e-12
    ));
    // shortening at 0.1 v_max (l_dot = -1.2 L_o/s): s = 0.1
    let phi = (0.054 + 0.506 * 0.1 + 2.46 * 0.01) / (1.0 - 0.113 + 0.128 - 1.64e-3);
    assert!(close(
        m.metabolic_rate(1.0, 1.0, -0.1 * p.vmax),
        scale * phi,
        1e-12
    ));
    assert!(close(energetics::minetti_alexander_phi(0.1), phi, 1e-15));
    // lengthening at the same speed costs less than shortening
    assert!(m.metabolic_rate(1.0, 1.0, 0.1 * p.vmax) < m.metabolic_rate(1.0, 1.0, -0.1 * p.vmax));
    // Eq. 35: shortening (l_dot < 0) adds positive work rate -F l_dot
    assert_eq!(energetics::first_law(10.0, 500.0, -0.2), 110.0);
}
