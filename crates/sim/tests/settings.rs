//! Settings: defaults, partial settings files, validation messages.

use hilltop_sim::{
    Dopri5, Dopri5Settings, IntegratorSettings, Radau5, Radau5Settings, SimError, Tolerance,
};

#[test]
fn defaults_validate() {
    Dopri5Settings::default().validate().unwrap();
    Radau5Settings::default().validate().unwrap();
    IntegratorSettings::default().validate().unwrap();
    assert!(matches!(
        IntegratorSettings::default(),
        IntegratorSettings::Radau5(_)
    ));
}

/// A settings file lists only what it changes; tolerances are a number or a list.
#[test]
fn partial_settings_deserialize_with_defaults() {
    let s: IntegratorSettings =
        serde_json::from_str(r#"{"method": "dopri5", "rtol": 1e-9, "atol": [1e-8, 1e-6]}"#)
            .unwrap();
    match s {
        IntegratorSettings::Dopri5(d) => {
            assert_eq!(d.rtol, Tolerance::Scalar(1e-9));
            assert_eq!(d.atol, Tolerance::PerComponent(vec![1e-8, 1e-6]));
            assert_eq!(d.max_steps, Dopri5Settings::default().max_steps);
            assert_eq!(d.safety, 0.9);
        }
        other => panic!("{other:?}"),
    }
    let r: Radau5Settings =
        serde_json::from_str(r#"{"max_newton_iter": 10, "h_max": 0.01}"#).unwrap();
    assert_eq!((r.max_newton_iter, r.h_max), (10, Some(0.01)));
    let round: Radau5Settings = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
    assert_eq!(round, r);
}

#[test]
fn unknown_fields_are_rejected() {
    let err = serde_json::from_str::<Dopri5Settings>(r#"{"rtoll": 1e-6}"#).unwrap_err();
    assert!(err.to_string().contains("rtoll"), "{err}");
}

#[test]
fn invalid_values_name_the_field_and_the_expectation() {
    let cases: Vec<(Dopri5Settings, &str)> = vec![
        (
            Dopri5Settings {
                rtol: 0.0.into(),
                ..Default::default()
            },
            "rtol",
        ),
        (
            Dopri5Settings {
                rtol: Tolerance::PerComponent(vec![]),
                ..Default::default()
            },
            "rtol",
        ),
        (
            Dopri5Settings {
                atol: (-1.0).into(),
                ..Default::default()
            },
            "atol",
        ),
        (
            Dopri5Settings {
                atol: vec![1e-6, f64::NAN].into(),
                ..Default::default()
            },
            "atol",
        ),
        (
            Dopri5Settings {
                max_steps: 0,
                ..Default::default()
            },
            "max_steps",
        ),
        (
            Dopri5Settings {
                h_max: Some(0.0),
                ..Default::default()
            },
            "h_max",
        ),
        (
            Dopri5Settings {
                h_min: -1.0,
                ..Default::default()
            },
            "h_min",
        ),
        (
            Dopri5Settings {
                h_min: 1.0,
                h_max: Some(0.1),
                ..Default::default()
            },
            "h_min",
        ),
        (
            Dopri5Settings {
                h_init: Some(f64::INFINITY),
                ..Default::default()
            },
            "h_init",
        ),
        (
            Dopri5Settings {
                safety: 1.5,
                ..Default::default()
            },
            "safety",
        ),
        (
            Dopri5Settings {
                fac_max: 0.5,
                ..Default::default()
            },
            "fac_max",
        ),
        (
            Dopri5Settings {
                beta: 0.5,
                ..Default::default()
            },
            "beta",
        ),
    ];
    for (s, field) in cases {
        let err = s.validate().unwrap_err();
        assert!(
            matches!(&err, SimError::InvalidSetting { field: f, .. } if *f == field),
            "{err}"
        );
        assert!(err.to_string().contains("expected"), "{err}");
        assert!(Dopri5::new(s).is_err());
    }
    let rcases: Vec<(Radau5Settings, &str)> = vec![
        (
            Radau5Settings {
                max_newton_iter: 0,
                ..Default::default()
            },
            "max_newton_iter",
        ),
        (
            Radau5Settings {
                newton_tol: Some(0.0),
                ..Default::default()
            },
            "newton_tol",
        ),
        (
            Radau5Settings {
                jacobian_reuse: 1.0,
                ..Default::default()
            },
            "jacobian_reuse",
        ),
        (
            Radau5Settings {
                keep_step_high: 0.5,
                ..Default::default()
            },
            "keep_step_high",
        ),
        (
            Radau5Settings {
                fac_min: 0.0,
                ..Default::default()
            },
            "fac_min",
        ),
    ];
    for (s, field) in rcases {
        let err = s.validate().unwrap_err();
        assert!(
            matches!(&err, SimError::InvalidSetting { field: f, .. } if *f == field),
            "{err}"
        );
        assert!(Radau5::new(s).is_err());
    }
}

#[test]
fn set_tolerances_applies_to_either_method() {
    let mut s = IntegratorSettings::Dopri5(Dopri5Settings::default());
    s.set_tolerances(1e-4, vec![1e-5, 1e-6]);
    match &s {
        IntegratorSettings::Dopri5(d) => {
            assert_eq!(d.rtol, Tolerance::Scalar(1e-4));
            assert_eq!(d.atol, Tolerance::PerComponent(vec![1e-5, 1e-6]));
        }
        other => panic!("{other:?}"),
    }
}
