//! Parameter validation, serde and scalar lifting.

use hilltop_muscle::{Muscle, MuscleError, MuscleModel, MuscleParams, Scalar};
use num_dual::{Dual2_64, Dual64, HyperDual64};

fn field_of(err: MuscleError) -> &'static str {
    match err {
        MuscleError::InvalidParameter { field, .. } => field,
        other => panic!("expected InvalidParameter, got {other}"),
    }
}

#[test]
fn defaults_are_valid_and_match_the_chapter() {
    let p = MuscleParams::DEFAULT;
    p.validate().unwrap();
    assert_eq!(MuscleParams::<f64>::default(), p);
    // chapter values: U_o 0.04, K_0 10 N/m, C_o 0.0258, K_2 92.08, W_1 0.6, W_2 0.3, gamma 0.15,
    // C_ecc 1.5, A_H 3.0, B_H -0.1, v_max 12, delta 5.67
    assert_eq!((p.u0, p.k0, p.c0, p.k2), (0.04, 10.0, 0.0258, 92.08));
    assert_eq!((p.w1, p.w2, p.gamma), (0.6, 0.3, 0.15));
    assert_eq!(
        (p.cecc, p.a_h, p.b_h, p.vmax, p.delta),
        (1.5, 3.0, -0.1, 12.0, 5.67)
    );
}

#[test]
fn validate_names_the_bad_field() {
    let base = MuscleParams::DEFAULT;
    let cases: Vec<(MuscleParams, &str)> = vec![
        (MuscleParams { l_opt: 0.0, ..base }, "l_opt"),
        (
            MuscleParams {
                l_opt: -0.1,
                ..base
            },
            "l_opt",
        ),
        (
            MuscleParams {
                f_max: f64::NAN,
                ..base
            },
            "f_max",
        ),
        (
            MuscleParams {
                l_slack: f64::INFINITY,
                ..base
            },
            "l_slack",
        ),
        (
            MuscleParams {
                tau_act: Some(-0.01),
                ..base
            },
            "tau_act",
        ),
        (
            MuscleParams {
                tau_deact: Some(0.0),
                ..base
            },
            "tau_deact",
        ),
        (MuscleParams { ft: 1.2, ..base }, "ft"),
        (MuscleParams { ft: -0.1, ..base }, "ft"),
        (
            MuscleParams {
                pennation_opt: 1.6,
                ..base
            },
            "pennation_opt",
        ),
        (MuscleParams { cecc: 1.0, ..base }, "cecc"),
        (MuscleParams { k0: -1.0, ..base }, "k0"),
        (
            MuscleParams {
                d_sec: -1.0,
                ..base
            },
            "d_sec",
        ),
        (MuscleParams { vmax: 0.0, ..base }, "vmax"),
        (
            MuscleParams {
                hill_a: Some(0.0),
                ..base
            },
            "hill_a",
        ),
        (
            MuscleParams {
                u0: f64::NAN,
                ..base
            },
            "u0",
        ),
        (
            MuscleParams {
                pec_strain: 0.0,
                ..base
            },
            "pec_strain",
        ),
    ];
    for (p, field) in cases {
        let err = p.validate().unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains(field), "{msg}");
        assert_eq!(field_of(err), field);
        // Muscle::new validates too
        assert!(Muscle::new(p, MuscleModel::default()).is_err());
    }
}

#[test]
fn toml_round_trip_and_partial_files() {
    let p = MuscleParams {
        f_max: 3883.0,
        l_opt: 0.055,
        tau_act: Some(0.02),
        ..MuscleParams::DEFAULT
    };
    let text = toml::to_string(&p).unwrap();
    let back: MuscleParams = toml::from_str(&text).unwrap();
    assert_eq!(back, p);
    // missing fields take defaults
    let partial: MuscleParams = toml::from_str("f_max = 500.0\nl_opt = 0.07\n").unwrap();
    assert_eq!(
        partial,
        MuscleParams {
            f_max: 500.0,
            l_opt: 0.07,
            ..MuscleParams::DEFAULT
        }
    );
    // unknown fields are rejected with the key named
    let err = toml::from_str::<MuscleParams>("f_max = 500.0\nlopt = 0.07\n").unwrap_err();
    assert!(err.to_string().contains("lopt"), "{err}");
    // the model section uses snake_case names
    let m: Muscle = toml::from_str(
        "[params]\nf_max = 900.0\n[model]\nforce_velocity = \"mclean\"\nactivation_scaling = \"mclean\"\nsec = \"exponential\"\npec = \"parallel_to_cc\"\n",
    )
    .unwrap();
    m.validate().unwrap();
    assert_eq!(m.params.f_max, 900.0);
    assert_eq!(
        m.model.force_velocity,
        hilltop_muscle::ForceVelocityModel::McLean
    );
}

fn residual<T: Scalar>(m: &Muscle<T>, l: T) -> T {
    m.contraction_residual(T::from(0.7), l, T::from(-1.0), T::from(0.31), T::from(0.0))
}

/// Second-order duals (for collocation Hessians) agree with a finite difference of first-order duals.
#[test]
fn second_derivatives_through_the_residual() {
    let m = Muscle::new(
        MuscleParams {
            pennation_opt: 0.3,
            d_sec: 5.0,
            ..MuscleParams::DEFAULT
        },
        MuscleModel {
            pec: hilltop_muscle::PecModel::ParallelToCc,
            ..MuscleModel::default()
        },
    )
    .unwrap();
    let l = 1.05;
    let d2 = residual(&m.cast::<Dual2_64>(), Dual2_64::from_re(l).derivative()).v2;
    let h = 1e-6;
    let md = m.cast::<Dual64>();
    let g = |x: f64| residual(&md, Dual64::from_re(x).derivative()).eps;
    let fd = (g(l + h) - g(l - h)) / (2.0 * h);
    assert!(
        (d2 - fd).abs() < 1e-5 * (1.0 + fd.abs()),
        "Dual2 {d2} vs FD {fd}"
    );
    // mixed partial d2 r / (dl d l_opt) with hyper-dual numbers vs FD
    let mut mh = m.cast::<HyperDual64>();
    mh.params.l_opt = HyperDual64::from_re(m.params.l_opt).derivative2();
    let mixed = residual(&mh, HyperDual64::from_re(l).derivative1()).eps1eps2;
    let gl = |lo: f64| {
        let mut md = m.cast::<Dual64>();
        md.params.l_opt = Dual64::from_re(lo);
        residual(&md, Dual64::from_re(l).derivative()).eps
    };
    let lo = m.params.l_opt;
    let fd = (gl(lo + 1e-8) - gl(lo - 1e-8)) / 2e-8;
    assert!(
        (mixed - fd).abs() < 1e-4 * (1.0 + fd.abs()),
        "HyperDual {mixed} vs FD {fd}"
    );
}

/// A fitter starting the SEC damping at 0 still gets its derivative: d(residual)/d(D_SEC) equals
/// the SEC velocity over F_o (Eq. 10 divided by F_o).
#[test]
fn damping_derivative_at_zero_damping() {
    let m = Muscle::new(
        MuscleParams {
            d_sec: 0.0,
            ..MuscleParams::DEFAULT
        },
        MuscleModel::default(),
    )
    .unwrap();
    let (l, l_dot, lm, lm_dot) = (1.0, -0.5, 0.31, 0.2);
    let mut md = m.cast::<Dual64>();
    md.params.d_sec = Dual64::from_re(0.0).derivative();
    let d = Dual64::from_re;
    let r = md.contraction_residual(d(0.5), d(l), d(l_dot), d(lm), d(lm_dot));
    let expected = m.sec_velocity(l, l_dot, lm_dot) / m.params.f_max;
    assert!((r.eps - expected).abs() < 1e-15, "{} vs {expected}", r.eps);
    assert!(expected != 0.0);
}
