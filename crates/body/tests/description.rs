//! Model description parsing and validation (clear errors), passive moments and actuators,
//! polynomial path fitting, and the .sto reader.

use hilltop_body::fit::{FitSettings, fit_polynomial_path};
use hilltop_body::sto::StoTable;
use hilltop_body::{
    FieldStep, FitError, LoadError, Model, ModelDescription, ModelError, ParseError, PathDesc,
    StoError,
};

const BASE: &str = r#"
name = "two_link"
[[body]]
name = "a"
mass = 1.0
com = [0.0, -0.2]
inertia = 0.01
[[body]]
name = "b"
mass = 1.0
com = [0.0, -0.2]
inertia = 0.01
[[joint]]
name = "j1"
type = "revolute"
parent = "ground"
child = "a"
[[joint.coordinate]]
name = "q1"
range = [-1.0, 2.0]
[[joint]]
name = "j2"
type = "revolute"
parent = "a"
child = "b"
location = [0.0, -0.4]
[[joint.coordinate]]
name = "q2"
"#;

fn err(text: &str) -> String {
    match Model::from_toml_str(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// Invalid values carry their key path in the file (for locating them by line): nested
/// coordinates, muscle fields, everything about a path at `path`, and none for the mass matrix.
#[test]
fn invalid_values_carry_their_key_path() {
    use FieldStep::{Index, Key};
    let at = |text: &str| -> Vec<FieldStep> {
        let d: ModelDescription = toml::from_str(text).unwrap();
        match Model::new(d) {
            Err(ModelError::Invalid { at, .. }) => at,
            other => panic!("expected an invalid value, got {other:?}"),
        }
    };
    assert_eq!(
        at(&BASE.replace("name = \"b\"\nmass = 1.0", "name = \"b\"\nmass = -1.0")),
        [Key("body"), Index(1), Key("mass")]
    );
    assert_eq!(
        at(&BASE.replace("name = \"q2\"", "name = \"q2\"\nrange = [1.0, 0.0]")),
        [
            Key("joint"),
            Index(1),
            Key("coordinate"),
            Index(0),
            Key("range")
        ]
    );
    let poly = format!(
        "{BASE}[[muscle]]\nname = \"m\"\nf_max = 100.0\nl_opt = 0.1\nl_slack = 0.2\n\
         [muscle.path]\ntype = \"polynomial\"\ncoordinates = [\"q1\"]\n\
         terms = [{{ coefficient = 0.3, exponents = [0, 1] }}]\n"
    );
    assert_eq!(at(&poly), [Key("muscle"), Index(0), Key("path")]);
    let massless = BASE
        .replace("mass = 1.0", "mass = 0.0")
        .replace("inertia = 0.01", "inertia = 0.0");
    assert_eq!(at(&massless), []);
}

#[test]
fn toml_errors_carry_line_and_column() {
    let text = "name = \"x\"\n[[body]]\nname = \"a\"\nmass = oops\n";
    match ModelDescription::from_toml_str(text) {
        Err(ParseError::Toml { line, column, .. }) => {
            assert_eq!(line, 4);
            assert!(column >= 1);
        }
        other => panic!("{other:?}"),
    }
    // Unknown fields are rejected with their line.
    let text = format!("{BASE}\n[[muscle]]\nname = \"m\"\nfmax = 3.0\n");
    let e = err(&text);
    assert!(e.contains("line") && e.contains("fmax"), "{e}");
}

#[test]
fn validation_names_what_is_wrong_and_what_is_expected() {
    let cases: Vec<(String, &str)> = vec![
        (
            BASE.replace(
                "mass = 1.0\ncom = [0.0, -0.2]\ninertia = 0.01\n[[body]]\nname = \"b\"",
                "mass = -1.0\ncom = [0.0, -0.2]\ninertia = 0.01\n[[body]]\nname = \"b\"",
            ),
            "body `a`: mass [kg]: found -1, expected >= 0",
        ),
        (
            // The outer body without mass or inertia: q2 moves nothing (issue 13, finding 7).
            BASE.replace(
                "name = \"b\"\nmass = 1.0\ncom = [0.0, -0.2]\ninertia = 0.01",
                "name = \"b\"\nmass = 0.0\ncom = [0.0, -0.2]\ninertia = 0.0",
            ),
            "mass matrix at the default pose: found singular: coordinate(s) `q2` move no mass or inertia, expected positive definite",
        ),
        (
            BASE.replace("parent = \"a\"", "parent = \"c\""),
            "unknown body `c`",
        ),
        (
            BASE.replace("child = \"b\"", "child = \"a\""),
            "child of more than one joint",
        ),
        (
            BASE.replace("name = \"q2\"", "name = \"q1\""),
            "duplicate coordinate name `q1`",
        ),
        (
            BASE.replace("range = [-1.0, 2.0]", "range = [-1.0, 2.0]\ndefault = 3.0"),
            "inside its range",
        ),
        (
            BASE.replace(
                "type = \"revolute\"\nparent = \"ground\"",
                "type = \"planar\"\nparent = \"ground\"",
            ),
            "3 for a Planar joint",
        ),
        (
            BASE.replace(
                "type = \"revolute\"\nparent = \"ground\"",
                "type = \"prismatic\"\nparent = \"ground\"",
            ),
            "axis = [x, y]",
        ),
        (
            format!("{BASE}\n[[passive]]\ncoordinate = \"q3\"\n"),
            "unknown coordinate `q3`",
        ),
        (
            format!(
                "{BASE}\n[[actuator]]\nname = \"t\"\ncoordinate = \"q1\"\noptimal_force = 0.0\n"
            ),
            "optimal_force: found 0, expected > 0",
        ),
        (
            format!(
                "{BASE}\n[[muscle]]\nname = \"m\"\nf_max = 100.0\nl_opt = 0.1\nl_slack = 0.2\n[muscle.path]\ntype = \"polynomial\"\ncoordinates = [\"q1\"]\nterms = [{{ coefficient = 1.0, exponents = [1, 0] }}]\n"
            ),
            "one per coordinate (1)",
        ),
        (
            format!(
                "{BASE}\n[[muscle]]\nname = \"m\"\nf_max = 100.0\nl_opt = 0.1\nl_slack = 0.2\n[muscle.path]\ntype = \"via_points\"\npoints = [{{ body = \"ground\", location = [0.0, 0.0] }}]\n"
            ),
            "at least 2 points",
        ),
        (
            format!(
                "{BASE}\n[[muscle]]\nname = \"m\"\nf_max = 100.0\nl_opt = 0.1\nl_slack = 0.2\n[muscle.path]\ntype = \"polynomial\"\ncoordinates = [\"q1\"]\nterms = [{{ coefficient = 1.0, exponents = [1] }}]\n[muscle.path.fit]\nranges = [[0.5, -0.5]]\nrms_length_error = 0.0\nmax_length_error = 0.0\nrms_moment_arm_error = 0.0\nmax_moment_arm_error = 0.0\n"
            ),
            "muscle `m`: polynomial path fit range of `q1`: found [0.5, -0.5], expected finite min < max",
        ),
        (
            format!(
                "{BASE}\n[[muscle]]\nname = \"m\"\nf_max = 100.0\nl_opt = 0.1\nl_slack = 0.2\n[muscle.path]\ntype = \"polynomial\"\ncoordinates = [\"q1\"]\nterms = [{{ coefficient = 1.0, exponents = [1] }}]\n[muscle.path.fit]\nranges = []\nrms_length_error = 0.0\nmax_length_error = 0.0\nrms_moment_arm_error = 0.0\nmax_moment_arm_error = 0.0\n"
            ),
            "polynomial path fit ranges: found 0 ranges, expected one per coordinate (1)",
        ),
        (
            // Display points (drawn only) on an unknown body, and a single display point.
            format!(
                "{BASE}\n[[muscle]]\nname = \"m\"\nf_max = 100.0\nl_opt = 0.1\nl_slack = 0.2\n[muscle.path]\ntype = \"polynomial\"\ncoordinates = [\"q1\"]\nterms = [{{ coefficient = 1.0, exponents = [1] }}]\ndisplay = [{{ body = \"a\", location = [0.0, 0.0] }}, {{ body = \"c\", location = [0.0, -0.1] }}]\n"
            ),
            "muscle `m`: display point 1: unknown body `c` (known: ground, a, b)",
        ),
        (
            format!(
                "{BASE}\n[[muscle]]\nname = \"m\"\nf_max = 100.0\nl_opt = 0.1\nl_slack = 0.2\n[muscle.path]\ntype = \"polynomial\"\ncoordinates = [\"q1\"]\nterms = [{{ coefficient = 1.0, exponents = [1] }}]\ndisplay = [{{ body = \"a\", location = [0.0, 0.0] }}]\n"
            ),
            "muscle `m`: polynomial path display: found 1 point, expected none, or at least 2 points",
        ),
        (
            format!(
                "{BASE}\n[[contact]]\nname = \"c\"\nbody = \"b\"\nlocation = [0.0, 0.0]\nlaw = {{ smoothing = 0.0 }}\n"
            ),
            "contact `c`: contact parameter `smoothing`: found 0, expected > 0",
        ),
    ];
    for (text, expected) in cases {
        let e = err(&text);
        assert!(e.contains(expected), "expected `{expected}` in `{e}`");
    }
    // Joints listed child-first are rejected with a hint.
    let swapped = r#"
name = "x"
[[body]]
name = "a"
mass = 1.0
com = [0.0, 0.0]
inertia = 0.1
[[body]]
name = "b"
mass = 1.0
com = [0.0, 0.0]
inertia = 0.1
[[joint]]
name = "j2"
type = "revolute"
parent = "a"
child = "b"
[[joint.coordinate]]
name = "q2"
[[joint]]
name = "j1"
type = "revolute"
parent = "ground"
child = "a"
[[joint.coordinate]]
name = "q1"
"#;
    match Model::from_toml_str(swapped) {
        Err(LoadError::Model(ModelError::Tree(m))) => assert!(m.contains("parent-first")),
        other => panic!("{other:?}"),
    }
}

/// Passive moment tau = k_lo exp(-(q - q_lo)/w) - k_up exp((q - q_up)/w) - k (q - q_r) - c qd,
/// evaluated by hand; actuators enter the residual as -optimal_force * u.
#[test]
fn passive_moments_and_actuators() {
    let text = format!(
        "{BASE}
[[passive]]
coordinate = \"q2\"
lower = {{ position = -0.5, stiffness = 10.0, width = 0.1 }}
upper = {{ position = 2.0, stiffness = 20.0, width = 0.05 }}
stiffness = 1.5
rest = 0.3
damping = 0.7
[[actuator]]
name = \"t1\"
coordinate = \"q1\"
optimal_force = 50.0
"
    );
    let m = Model::from_toml_str(&text).unwrap();
    let expected = |q: f64, qd: f64| -> f64 {
        10.0 * (-(q + 0.5) / 0.1).exp()
            - 20.0 * ((q - 2.0) / 0.05).exp()
            - 1.5 * (q - 0.3)
            - 0.7 * qd
    };
    let mut out = [0.0; 2];
    for (q, qd) in [(-0.5, 0.0), (0.0, 1.0), (2.0, -2.0), (-0.7, 0.3)] {
        m.passive_moments(&[0.1, q], &[0.0, qd], &mut out);
        assert_eq!(out[0], 0.0);
        assert!(
            (out[1] - expected(q, qd)).abs() < 1e-12,
            "{q}: {} vs {}",
            out[1],
            expected(q, qd)
        );
    }
    // At the lower limit the limit term equals its stiffness.
    m.passive_moments(&[0.0, -0.5], &[0.0, 0.0], &mut out);
    assert!((out[1] - (10.0 - 1.5 * (-0.8))).abs() < 1e-9);
    // Residual: RNEA - passive - actuators.
    let mut ws = m.workspace::<f64>();
    let (q, qd, qdd) = ([0.2, 0.4], [0.5, -0.3], [1.0, 2.0]);
    let mut rnea = [0.0; 2];
    m.inverse_dynamics(&mut ws, &q, &qd, &qdd, &mut rnea);
    let mut r = [0.0; 2];
    m.skeleton_residual(&mut ws, &q, &qd, &qdd, &[0.3], &mut r);
    assert!((r[0] - (rnea[0] - 50.0 * 0.3)).abs() < 1e-12);
    assert!((r[1] - (rnea[1] - expected(0.4, -0.3))).abs() < 1e-12);
}

/// The fitter recovers a polynomial exactly and reports (near) zero error.
#[test]
fn fit_recovers_a_known_polynomial() {
    let truth = |x: &[f64]| 0.3 + 0.02 * x[0] - 0.01 * x[0] * x[1] + 0.005 * x[1].powi(3);
    let names = vec!["a".to_string(), "b".to_string()];
    let fit = fit_polynomial_path(
        &names,
        &[[-1.0, 1.0], [-0.5, 1.5]],
        &FitSettings::default(),
        truth,
    )
    .unwrap();
    for t in &fit.path.terms {
        let e = &t.exponents;
        let expected = match (e[0], e[1]) {
            (0, 0) => 0.3,
            (1, 0) => 0.02,
            (1, 1) => -0.01,
            (0, 3) => 0.005,
            _ => 0.0,
        };
        assert!(
            (t.coefficient - expected).abs() < 1e-10,
            "{e:?}: {}",
            t.coefficient
        );
    }
    assert!(fit.report.max_length_error < 1e-12);
    assert!(fit.report.max_moment_arm_error < 1e-7, "FD noise only");
    // 15 monomials of total degree <= 4 in 2 variables.
    assert_eq!(fit.path.terms.len(), 15);
}

/// Fitting a via-point path (the arm26 brachialis over the elbow range) gives a model path whose
/// length and moment arm match the geometry within the reported error.
#[test]
fn fit_of_a_via_point_path_reports_its_error() {
    let p =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../problems/models/arm26.toml");
    let arm = Model::from_toml_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    let m = arm.muscle_index("BRA").unwrap();
    let elbow = arm.coordinate_index("r_elbow_flex").unwrap();
    let range = arm.coordinates()[elbow].range;
    let geometry = |x: &[f64]| {
        let mut q = arm.default_q();
        q[elbow] = x[0];
        arm.muscle_length(m, &q)
    };
    let settings = FitSettings {
        degree: 5,
        samples: 25,
        fd_step: 1e-6,
    };
    let fit =
        fit_polynomial_path(&["r_elbow_flex".to_string()], &[range], &settings, geometry).unwrap();
    assert!(fit.report.max_length_error < 1e-4, "{:?}", fit.report);
    // Put the fitted path into the model and compare at off-grid points.
    let mut d = arm.description().clone();
    d.muscles[m].path = PathDesc::Polynomial(fit.path.clone());
    let fitted = Model::new(d).unwrap();
    let mut arms = vec![0.0; 2];
    let (mut worst_l, mut worst_r) = (0.0_f64, 0.0_f64);
    for i in 0..37 {
        let mut q = arm.default_q();
        q[elbow] = range[0] + (range[1] - range[0]) * (i as f64 + 0.37) / 37.0;
        let l = fitted.muscle_moment_arms(m, &q, &mut arms);
        worst_l = worst_l.max((l - arm.muscle_length(m, &q)).abs());
        let ad = arm.muscle_moment_arms_ad(m, &q);
        worst_r = worst_r.max((arms[elbow] - ad[elbow]).abs());
    }
    eprintln!(
        "off-grid {worst_l:e} {worst_r:e} vs report {:?}",
        fit.report
    );
    // The report comes from a finite grid: off-grid errors stay within 20 % of it.
    assert!(worst_l <= 1.2 * fit.report.max_length_error);
    assert!(worst_r <= 1.2 * fit.report.max_moment_arm_error);
    // Bad settings are explained.
    let bad = FitSettings {
        degree: 6,
        samples: 4,
        fd_step: 1e-6,
    };
    match fit_polynomial_path(&["x".to_string()], &[[0.0, 1.0]], &bad, geometry) {
        Err(FitError::Invalid(msg)) => assert!(msg.contains("at least degree + 1")),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        fit_polynomial_path(&["x".to_string()], &[[1.0, 0.0]], &settings, geometry),
        Err(FitError::Invalid(_))
    ));
}

#[test]
fn sto_reader_converts_degrees_and_reports_bad_lines() {
    let model = Model::from_toml_str(
        r#"
name = "cart"
[[body]]
name = "c"
mass = 1.0
com = [0.0, 0.0]
inertia = 0.1
[[body]]
name = "p"
mass = 1.0
com = [0.0, 0.5]
inertia = 0.1
[[joint]]
name = "rail"
type = "prismatic"
parent = "ground"
child = "c"
axis = [1.0, 0.0]
[[joint.coordinate]]
name = "x"
[[joint]]
name = "pivot"
type = "revolute"
parent = "c"
child = "p"
[[joint.coordinate]]
name = "theta"
"#,
    )
    .unwrap();
    let text = "motion\nversion=1\nnRows=2\nnColumns=4\ninDegrees=yes\nendheader\ntime\tx\t/jointset/pivot/theta/value\t/jointset/pivot/theta/speed\n0\t0.5\t90\t0\n0.1\t0.6\t180\t0\n";
    let t = StoTable::parse(text).unwrap();
    assert_eq!(t.header_value("name"), Some("motion"));
    let traj = t.coordinate_trajectory(&model).unwrap();
    assert_eq!(traj.values[0].as_ref().unwrap(), &vec![0.5, 0.6]);
    let th = traj.values[1].as_ref().unwrap();
    assert!((th[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    assert!((th[1] - std::f64::consts::PI).abs() < 1e-15);
    assert_eq!(traj.unused, vec!["/jointset/pivot/theta/speed".to_string()]);

    let bad_row = "endheader\ntime\tx\n0\t1\n0.1\n";
    match StoTable::parse(bad_row) {
        Err(StoError::Parse { line, message }) => {
            assert_eq!(line, 4);
            assert!(message.contains("1 values, expected 2"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        StoTable::parse("time\tx\n0\t1\n"),
        Err(StoError::Parse { .. })
    ));
    let e = StoTable::parse("nRows=3\nendheader\ntime\n0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("nRows=3 but the file has 1"), "{e}");
    let e = StoTable::parse("endheader\ntime\tx\n0\tabc\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 3") && e.contains("`abc` is not a number"),
        "{e}"
    );
    let e = StoTable::parse("endheader\ntime\n0\n0\n")
        .unwrap()
        .coordinate_trajectory(&model);
    assert!(e.is_err(), "non-increasing time is rejected");
}

/// `opensim_path`: the OpenSim path of a coordinate (storage-file labels), default
/// `/jointset/<joint>/<coordinate>`; checked for its form and uniqueness (also against the
/// default path of another coordinate); a storage column `<opensim_path>/value` maps onto it.
#[test]
fn opensim_paths_default_validate_and_map_columns() {
    let m = Model::from_toml_str(BASE).unwrap();
    assert_eq!(m.coordinates()[0].opensim_path, "/jointset/j1/q1");
    let named = BASE.replacen(
        "name = \"q1\"\n",
        "name = \"q1\"\nopensim_path = \"/jointset/shoulder/elevation\"\n",
        1,
    );
    let m = Model::from_toml_str(&named).unwrap();
    assert_eq!(
        m.coordinates()[0].opensim_path,
        "/jointset/shoulder/elevation"
    );
    assert_eq!(m.coordinates()[1].opensim_path, "/jointset/j2/q2");
    // written back only where given
    let toml = m.description().to_toml_readable().unwrap();
    assert_eq!(toml.matches("opensim_path").count(), 1, "{toml}");
    let text = "m\nversion=1\nnRows=1\nnColumns=2\ninDegrees=no\nendheader\ntime\t/jointset/shoulder/elevation/value\n0\t0.5\n";
    let traj = StoTable::parse(text)
        .unwrap()
        .coordinate_trajectory(&m)
        .unwrap();
    assert_eq!(traj.values[0], Some(vec![0.5]));

    for (path, found) in [
        ("/jointset/j1", "`/jointset/j1`"),
        ("jointset/j1/q1", "`jointset/j1/q1`"),
        ("/forceset/j1/q1", "`/forceset/j1/q1`"),
        ("/jointset/j 1/q1", "`/jointset/j 1/q1`"),
    ] {
        let bad = BASE.replacen(
            "name = \"q1\"\n",
            &format!("name = \"q1\"\nopensim_path = \"{path}\"\n"),
            1,
        );
        assert_eq!(
            err(&bad),
            format!(
                "coordinate `q1`: opensim_path: found {found}, expected an OpenSim coordinate \
                 path `/jointset/<joint>/<coordinate>` (names without spaces)"
            )
        );
    }
    let taken = BASE.replacen(
        "name = \"q1\"\n",
        "name = \"q1\"\nopensim_path = \"/jointset/j2/q2\"\n",
        1,
    );
    assert_eq!(
        err(&taken),
        "coordinate `q2`: opensim_path: found `/jointset/j2/q2`, expected a path no other \
         coordinate has (coordinate `q1` has it)"
    );
}
