//! Property tests: num-dual first derivatives of every differentiable function match central finite
//! differences at random points (the independent reference is the finite-difference quotient).
//! Points are drawn away from branch points, where one-sided formulas differ (see continuity.rs).

use hilltop_muscle::{
    ActivationScaling, ForceLengthModel, ForceVelocityModel, Muscle, MuscleModel, MuscleParams,
    PecModel, SecModel, activation, energetics, force_length, force_velocity, pec, pennation, sec,
};
use num_dual::Dual64;
use proptest::prelude::*;

/// Compare d/dx f at x by dual numbers and by a central difference with a relative step.
fn check(name: &str, f: impl Fn(Dual64) -> Dual64, x: f64) -> Result<(), TestCaseError> {
    let ad = f(Dual64::from_re(x).derivative()).eps;
    let h = 1e-6 * (x.abs() + 1e-2);
    let fp = f(Dual64::from_re(x + h)).re;
    let fm = f(Dual64::from_re(x - h)).re;
    let fd = (fp - fm) / (2.0 * h);
    let scale = 1.0 + ad.abs().max(fd.abs()) + f(Dual64::from_re(x)).re.abs() / (1.0 + x.abs());
    prop_assert!(
        (ad - fd).abs() <= 2e-6 * scale,
        "{name}: d/dx at x = {x}: dual {ad}, finite difference {fd}"
    );
    Ok(())
}

fn d(x: f64) -> Dual64 {
    Dual64::from_re(x)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn sec_curves(strain in -0.05f64..0.1, l_slack in 0.02f64..0.5, f_max in 100.0f64..8000.0,
                  u0 in 0.02f64..0.1, k0 in 0.0f64..20.0, c0 in 0.01f64..0.05, k2 in 50.0f64..120.0) {
        prop_assume!(strain.abs() > 1e-3); // slack is a branch point of Eqs. 6 and 8
        let l = l_slack * (1.0 + strain);
        check("quadratic/l_sec", |x| sec::force_quadratic(x, d(l_slack), d(f_max), d(u0)), l)?;
        check("quadratic/l_slack", |x| sec::force_quadratic(d(l), x, d(f_max), d(u0)), l_slack)?;
        check("quadratic/u0", |x| sec::force_quadratic(d(l), d(l_slack), d(f_max), x), u0)?;
        check("regularized/l_sec", |x| sec::force_quadratic_regularized(x, d(l_slack), d(f_max), d(u0), d(k0)), l)?;
        check("regularized/k0", |x| sec::force_quadratic_regularized(d(l), d(l_slack), d(f_max), d(u0), x), k0)?;
        check("exponential/l_sec", |x| sec::force_exponential(x, d(l_slack), d(f_max), d(c0), d(k2)), l)?;
        check("exponential/l_slack", |x| sec::force_exponential(d(l), x, d(f_max), d(c0), d(k2)), l_slack)?;
        check("exponential/k2", |x| sec::force_exponential(d(l), d(l_slack), d(f_max), d(c0), x), k2)?;
        check("exponential strain/c0", |x| sec::exponential_strain_at_f_max(x, d(k2)), c0)?;
    }

    #[test]
    fn activation_dynamics(a in 0.0f64..1.0, u in 0.0f64..1.0, ft in 0.0f64..1.0, dt in 0.0f64..0.1) {
        let (t1, t2) = activation::time_constants_from_ft(ft);
        check("derivative/a", |x| activation::derivative(x, d(u), d(t1), d(t2)), a)?;
        check("derivative/u", |x| activation::derivative(d(a), x, d(t1), d(t2)), u)?;
        check("derivative/tau1", |x| activation::derivative(d(a), d(u), x, d(t2)), t1)?;
        check("derivative/tau2", |x| activation::derivative(d(a), d(u), d(t1), x), t2)?;
        check("derivative/ft", |x| {
            let (t1, t2) = activation::time_constants_from_ft(x);
            activation::derivative(d(a), d(u), t1, t2)
        }, ft)?;
        check("step/a0", |x| activation::step_exact(x, d(u), d(t1), d(t2), d(dt)), a)?;
        check("step/u", |x| activation::step_exact(d(a), x, d(t1), d(t2), d(dt)), u)?;
        check("step/dt", |x| activation::step_exact(d(a), d(u), d(t1), d(t2), x), dt)?;
    }

    #[test]
    fn force_length_curves(l in 0.3f64..1.8, w1 in 0.3f64..0.8, w2 in 0.1f64..0.6, a in 0.0f64..1.0,
                           gamma in 0.0f64..0.3) {
        check("gaussian/l", |x| force_length::gaussian(x, d(w2)), l)?;
        check("gaussian/w2", |x| force_length::gaussian(d(l), x), w2)?;
        check("hatze/l", force_length::hatze, l)?;
        check("optimal length/a", |x| force_length::optimal_length_factor(x, d(gamma)), a)?;
        check("optimal length/gamma", |x| force_length::optimal_length_factor(d(a), x), gamma)?;
        // parabolic: away from its zero crossings 1 +- w1
        prop_assume!(((l - 1.0).abs() - w1).abs() > 1e-3);
        check("parabolic/l", |x| force_length::parabolic(x, d(w1)), l)?;
        check("parabolic/w1", |x| force_length::parabolic(d(l), x), w1)?;
    }

    #[test]
    fn force_velocity_curves(v in -14.0f64..30.0, ft in 0.0f64..1.0, vmax in 6.0f64..14.0,
                             cecc in 1.2f64..1.9, delta in 2.0f64..8.0, lambda in 0.3f64..1.5,
                             a_h in 1.5f64..4.0, b_h in -0.2f64..0.0, act in 0.01f64..1.0) {
        let ha = force_velocity::hill_a_from_ft(ft);
        let hb = vmax * ha;
        let (nu1, _, _) = force_velocity::mclean_constants(ha, hb, cecc, delta);
        // branch points 0 and delta nu1
        prop_assume!(v.abs() > 1e-3 && (v - delta * nu1).abs() > 1e-3);
        check("mclean/v", |x| force_velocity::mclean(x, d(ha), d(hb), d(cecc), d(delta), d(lambda)), v)?;
        check("mclean/a", |x| force_velocity::mclean(d(v), x, d(hb), d(cecc), d(delta), d(lambda)), ha)?;
        check("mclean/b", |x| force_velocity::mclean(d(v), d(ha), x, d(cecc), d(delta), d(lambda)), hb)?;
        check("mclean/cecc", |x| force_velocity::mclean(d(v), d(ha), d(hb), x, d(delta), d(lambda)), cecc)?;
        check("mclean/lambda", |x| force_velocity::mclean(d(v), d(ha), d(hb), d(cecc), d(delta), x), lambda)?;
        check("mclean/ft", |x| {
            let a = force_velocity::hill_a_from_ft(x);
            force_velocity::mclean(d(v), a, a * vmax, d(cecc), d(delta), d(lambda))
        }, ft)?;
        check("hatze/v", |x| force_velocity::hatze(x, d(vmax), d(cecc), d(a_h), d(b_h)), v)?;
        check("hatze/vmax", |x| force_velocity::hatze(d(v), x, d(cecc), d(a_h), d(b_h)), vmax)?;
        check("hatze/a_h", |x| force_velocity::hatze(d(v), d(vmax), d(cecc), x, d(b_h)), a_h)?;
        check("hatze/b_h", |x| force_velocity::hatze(d(v), d(vmax), d(cecc), d(a_h), x), b_h)?;
        check("scaling eq28/a", force_velocity::scaling_mclean, act)?;
        check("scaling eq29/a", force_velocity::scaling_umberger, act)?;
    }

    #[test]
    fn pennation_and_pec(l in 0.5f64..1.8, l_opt in 0.03f64..0.2, theta in 0.0f64..0.6,
                         lm_extra in -0.02f64..0.05, l_slack in 0.05f64..0.4, pec_slack in 0.9f64..1.2,
                         pec_strain in 0.3f64..0.8) {
        prop_assume!(l > theta.sin() + 0.05);
        let lcc = l * l_opt;
        check("cos/l_cc", |x| pennation::cos_angle(x, d(l_opt), d(theta)), lcc)?;
        check("cos/theta", |x| pennation::cos_angle(d(lcc), d(l_opt), x), theta)?;
        check("cos/l_opt", |x| pennation::cos_angle(d(lcc), x, d(theta)), l_opt)?;
        check("angle/l_cc", |x| pennation::angle(x, d(l_opt), d(theta)), lcc)?;
        check("projected/l_cc", |x| pennation::projected_length(x, d(l_opt), d(theta)), lcc)?;
        check("from projection/x", |x| pennation::cc_length_from_projection(x, d(l_opt), d(theta)), lcc)?;
        prop_assume!((l - pec_slack).abs() > 1e-3);
        check("pec cc/l", |x| pec::force_cc(x, d(1000.0), d(pec_slack), d(pec_strain)), l)?;
        check("pec cc/strain", |x| pec::force_cc(d(l), d(1000.0), d(pec_slack), x), pec_strain)?;
        let lm0 = pec::muscle_slack_length(l_slack, l_opt, theta, pec_slack);
        prop_assume!(lm_extra.abs() > 1e-3);
        let lm = lm0 + lm_extra;
        check("pec muscle/lm", |x| pec::force_muscle(x, d(1000.0), d(l_opt), d(l_slack), d(theta), d(pec_slack), d(pec_strain)), lm)?;
        check("pec muscle/theta", |x| pec::force_muscle(d(lm), d(1000.0), d(l_opt), d(l_slack), x, d(pec_slack), d(pec_strain)), theta)?;
    }

    #[test]
    fn metabolic_rate(a in 0.0f64..1.0, v in -12.0f64..11.0, vmax in 6.0f64..14.0) {
        check("minetti/v", |x| energetics::minetti_alexander(d(a), x, d(1000.0), d(0.1), d(vmax)), v)?;
        check("minetti/a", |x| energetics::minetti_alexander(x, d(v), d(1000.0), d(0.1), d(vmax)), a)?;
        check("minetti/vmax", |x| energetics::minetti_alexander(d(a), d(v), d(1000.0), d(0.1), x), vmax)?;
        check("first law/l_cc_dot", |x| energetics::first_law(d(10.0), d(500.0), x), v * 0.1)?;
    }
}

fn any_model() -> impl Strategy<Value = MuscleModel> {
    (
        0usize..3,
        0usize..3,
        0usize..2,
        0usize..3,
        0usize..3,
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(|(s, fl, fv, sc, pc, eq21, pen)| {
            let force_velocity = [ForceVelocityModel::Hatze, ForceVelocityModel::McLean][fv];
            let activation_scaling = if force_velocity == ForceVelocityModel::McLean {
                [
                    ActivationScaling::None,
                    ActivationScaling::McLean,
                    ActivationScaling::Umberger,
                ][sc]
            } else {
                ActivationScaling::None
            };
            MuscleModel {
                sec: [
                    SecModel::Quadratic,
                    SecModel::QuadraticRegularized,
                    SecModel::Exponential,
                ][s],
                force_length: [
                    ForceLengthModel::Parabolic,
                    ForceLengthModel::Gaussian,
                    ForceLengthModel::Hatze,
                ][fl],
                force_velocity,
                activation_scaling,
                pec: [
                    PecModel::None,
                    PecModel::ParallelToCc,
                    PecModel::ParallelToMuscle,
                ][pc],
                optimal_length_depends_on_activation: eq21,
                pennation: pen,
            }
        })
}

/// Names of the parameters a fitter may free, with setters on a dual-number parameter set.
type Setter = fn(&mut MuscleParams<Dual64>, Dual64);
const PARAMS: [(&str, Setter); 12] = [
    ("f_max", |p, x| p.f_max = x),
    ("l_opt", |p, x| p.l_opt = x),
    ("l_slack", |p, x| p.l_slack = x),
    ("pennation_opt", |p, x| p.pennation_opt = x),
    ("u0", |p, x| p.u0 = x),
    ("vmax", |p, x| p.vmax = x),
    ("ft", |p, x| p.ft = x),
    ("cecc", |p, x| p.cecc = x),
    ("w2", |p, x| p.w2 = x),
    ("k2", |p, x| p.k2 = x),
    ("d_sec", |p, x| p.d_sec = x),
    ("pec_strain", |p, x| p.pec_strain = x),
];

fn param_value(p: &MuscleParams, name: &str) -> f64 {
    match name {
        "f_max" => p.f_max,
        "l_opt" => p.l_opt,
        "l_slack" => p.l_slack,
        "pennation_opt" => p.pennation_opt,
        "u0" => p.u0,
        "vmax" => p.vmax,
        "ft" => p.ft,
        "cecc" => p.cecc,
        "w2" => p.w2,
        "k2" => p.k2,
        "d_sec" => p.d_sec,
        "pec_strain" => p.pec_strain,
        _ => unreachable!(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// The collocation residuals (Eqs. 40-41) and the skeleton force, in every state argument and in
    /// the parameters issue 8 fits, for random formalism combinations.
    #[test]
    fn muscle_residuals(model in any_model(), a in 0.02f64..1.0, u in 0.0f64..1.0, a_dot in -20.0f64..20.0,
                        l in 0.6f64..1.5, l_dot in -8.0f64..8.0, strain in 0.005f64..0.06,
                        lm_dot in -0.5f64..0.5, theta in 0.01f64..0.5, d_sec in 0.01f64..50.0) {
        let params = MuscleParams { f_max: 2000.0, l_opt: 0.08, l_slack: 0.25, pennation_opt: theta,
                                    d_sec, tau_act: Some(0.015), ..MuscleParams::DEFAULT };
        let m = Muscle::new(params, model).unwrap();
        // muscle length puts the SEC at the given strain (away from its slack branch point)
        let lm = params.l_slack * (1.0 + strain) + -m.sec_length(l, 0.0);
        // stay off the branch points of the piecewise curves
        let (ha, hb) = params.hill_constants();
        let (nu1, _, _) = force_velocity::mclean_constants(ha, hb, params.cecc, params.delta);
        prop_assume!(l_dot.abs() > 1e-3 && (l_dot - params.delta * nu1).abs() > 1e-3);
        let x_fl = l / m.optimal_length_factor(a);
        prop_assume!(((x_fl - 1.0).abs() - params.w1).abs() > 1e-3);
        prop_assume!((l - params.pec_slack).abs() > 1e-3);
        let lm0 = pec::muscle_slack_length(params.l_slack, params.l_opt, if model.pennation { theta } else { 0.0 }, params.pec_slack);
        prop_assume!((lm - lm0).abs() > 1e-4);
        let md = m.cast::<Dual64>();
        let r = |md: &Muscle<Dual64>, s: [Dual64; 5]| md.contraction_residual(s[0], s[1], s[2], s[3], s[4]);
        let state = [a, l, l_dot, lm, lm_dot];
        for i in 0..5 {
            check(&format!("contraction residual/state {i} ({model:?})"), |x| {
                let mut s = state.map(d);
                s[i] = x;
                r(&md, s)
            }, state[i])?;
            check(&format!("muscle force/state {i} ({model:?})"), |x| {
                let mut s = state.map(d);
                s[i] = x;
                md.muscle_force(s[1], s[2], s[3], s[4])
            }, state[i])?;
        }
        check("activation residual/a", |x| md.activation_residual(x, d(a_dot), d(u)), a)?;
        check("activation residual/u", |x| md.activation_residual(d(a), d(a_dot), x), u)?;
        check("metabolic/l_dot", |x| md.metabolic_rate(d(a), d(l), x), l_dot)?;
        for (name, set) in PARAMS {
            check(&format!("contraction residual/{name} ({model:?})"), |x| {
                let mut md = m.cast::<Dual64>();
                set(&mut md.params, x);
                r(&md, state.map(d))
            }, param_value(&params, name))?;
        }
        check("activation residual/tau_act", |x| {
            let mut md = m.cast::<Dual64>();
            md.params.tau_act = Some(x);
            md.activation_residual(d(a), d(a_dot), d(u))
        }, 0.015)?;
    }
}
