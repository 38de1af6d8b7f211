//! leg6dof9musc imports directly (a planar leg with a coupled knee and patella), gait2392 as its
//! sagittal sub-model; the approximations made are printed (see the test output) and bounded.

use std::path::Path;

use hilltop_body::Model;
use hilltop_osim::{Import, ImportSettings, Plane, import};

fn load(rel: &str, s: &ImportSettings) -> (Import, Model) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(rel);
    let text = std::fs::read_to_string(&p).unwrap();
    let imp = import(&text, rel, s).unwrap();
    let model = Model::from_toml_str(&imp.to_toml().unwrap()).unwrap();
    for w in &imp.report.warnings {
        eprintln!("warning: {w}");
    }
    for a in &imp.report.approximations {
        eprintln!("approximation: {a}");
    }
    (imp, model)
}

#[test]
fn leg6dof9musc_imports_directly() {
    let (imp, model) = load(
        "problems/data/leg6dof9musc/leg6dof9musc.osim",
        &ImportSettings::default(),
    );
    let names: Vec<&str> = model
        .coordinates()
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "pelvis_tx",
            "pelvis_ty",
            "pelvis_tilt",
            "hip_flexion_r",
            "knee_angle_r",
            "ankle_angle_r"
        ]
    );
    assert_eq!(model.muscles().len(), 9);
    // The knee's translations follow the knee angle in the source (frozen here, reported with
    // their size); the patella follows it through a coupler constraint and is merged into the
    // tibia.
    let knee: Vec<_> = imp
        .report
        .approximations
        .iter()
        .filter(|a| a.subject == "joint knee_r" && a.message.contains("follows"))
        .collect();
    assert_eq!(knee.len(), 2);
    assert!(knee.iter().all(|a| a.size > 1e-3 && a.size < 0.03));
    assert!(
        imp.report
            .approximations
            .iter()
            .any(|a| a.message.contains("tibia_r + patella_r"))
    );
    // Every path is within 11 mm of the source's 3D path over the full ranges (the worst:
    // psoas, whose conditional point drops at 0.785 rad hip flexion, fitted over [-2.09, 2.09]).
    for p in &imp.report.paths {
        assert!(
            p.max_length_error < 11e-3,
            "{}: {}",
            p.muscle,
            p.max_length_error
        );
    }
}

#[test]
fn gait2392_imports_as_sagittal_sub_model() {
    let s = ImportSettings {
        plane: Some(Plane::Sagittal),
        ..Default::default()
    };
    let (imp, model) = load("problems/data/gait2392/gait2392_millard2012muscle.osim", &s);
    let names: Vec<&str> = model
        .coordinates()
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    eprintln!("kept: {names:?}");
    for c in [
        "pelvis_tilt",
        "pelvis_tx",
        "pelvis_ty",
        "hip_flexion_r",
        "knee_angle_l",
        "ankle_angle_r",
        "lumbar_extension",
    ] {
        assert!(names.contains(&c), "{c}");
    }
    assert_eq!(model.nq(), 10);
    let locked = &imp.description.source.as_ref().unwrap().locked;
    assert!(
        locked
            .iter()
            .any(|c| c.name == "hip_adduction_r" && c.value == Some(0.0))
    );
    // Every muscle crossing a kept coordinate is imported; the others are warned about.
    let dropped = imp
        .report
        .warnings
        .iter()
        .filter(|w| w.message.contains("crosses no kept coordinate"))
        .count();
    assert_eq!(model.muscles().len() + dropped, 92);
    // The ankle axis is tilted 11.7 deg in the source: reported.
    assert!(
        imp.report
            .approximations
            .iter()
            .any(|a| a.subject == "joint ankle_r" && (a.size.to_degrees() - 11.73).abs() < 0.05)
    );
    let worst = imp
        .report
        .paths
        .iter()
        .map(|p| p.max_length_error)
        .fold(0.0, f64::max);
    eprintln!("worst path length error {worst:e} m");
    assert!(worst < 0.02);
}

#[test]
fn keep_list_selects_a_sub_model() {
    let s = ImportSettings {
        keep: Some(vec!["hip_flexion_r".into(), "knee_angle_r".into()]),
        ..Default::default()
    };
    let (imp, model) = load("problems/data/gait2392/gait2392_millard2012muscle.osim", &s);
    assert_eq!(model.nq(), 2);
    // The pelvis is fixed to ground at its default pose.
    assert!(
        imp.report
            .approximations
            .iter()
            .any(|a| a.subject == "ground" && a.message.contains("pelvis"))
    );
}
