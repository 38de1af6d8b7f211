//! The shipped `problems/models/arm26.toml` and `problems/models/gait2d.toml` are what the
//! importer writes from their OpenSim sources (the settings below are the ones in each file's
//! header), and the import reports what it approximated with the sizes
//! problems/models/SOURCE.md states. The shipped files against the source geometry itself:
//! `source_geometry.rs`.

use std::path::{Path, PathBuf};

use hilltop_body::sto::StoTable;
use hilltop_body::{Model, PathDesc};
use hilltop_osim::{Import, ImportSettings, import};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// The gait2d settings of the shipped model: lumbar locked at the mean of the reference
/// kinematics, fit ranges that cover the walking motion (also the gait2d problems' bounds; the
/// source's full ranges cost fit accuracy, see the last test), the pelvis raised so the default
/// pose stands on the ground.
pub fn gait2d_settings() -> ImportSettings {
    let mut s = ImportSettings::default();
    s.lock.insert("lumbar".into(), 0.1709);
    for side in ["r", "l"] {
        s.ranges.insert(format!("hip_flexion_{side}"), [-0.6, 1.2]);
        s.ranges.insert(format!("knee_angle_{side}"), [-1.4, 0.15]);
        s.ranges.insert(format!("ankle_angle_{side}"), [-0.65, 0.5]);
    }
    s.defaults.insert("pelvis_ty".into(), 0.946);
    s.name = Some("gait2d".into());
    s
}

/// Imports `rel` (recorded by its file name, as `hilltop import` does); the written text loads
/// back unchanged.
fn imported(rel: &str, s: &ImportSettings) -> (Import, Model) {
    let file = Path::new(rel).file_name().unwrap().to_str().unwrap();
    let imp = import(&read(rel), file, s).unwrap();
    let text = imp.to_toml().unwrap();
    let back = Model::from_toml_str(&text).unwrap();
    assert_eq!(back.description(), &imp.description);
    (imp, back)
}

fn print_report(imp: &Import) {
    for w in &imp.report.warnings {
        eprintln!("warning: {w}");
    }
    for a in &imp.report.approximations {
        eprintln!("approximation: {a}");
    }
}

/// The shipped file is this import's text, byte for byte.
fn assert_shipped(imp: &Import, name: &str) {
    let made = imp.to_toml().unwrap();
    let file = read(&format!("problems/models/{name}.toml"));
    assert!(
        made == file,
        "problems/models/{name}.toml is stale: regenerate it with the command in its header"
    );
}

#[test]
fn arm26_import_is_the_shipped_model() {
    let (imp, model) = imported("problems/data/arm26/arm26.osim", &ImportSettings::default());
    print_report(&imp);
    assert_shipped(&imp, "arm26");
    let names: Vec<&str> = model
        .coordinates()
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(names, ["r_shoulder_elev", "r_elbow_flex"]);
    // The source's tilted axes are reported (3.4 and 3.5 deg) with the resulting path error
    // (at most 2.9 mm, as problems/models/SOURCE.md states).
    let tilt: Vec<f64> = imp
        .report
        .approximations
        .iter()
        .filter(|a| a.message.contains("rotation axis tilted"))
        .map(|a| a.size.to_degrees())
        .collect();
    assert_eq!(tilt.len(), 2);
    assert!(tilt.iter().all(|t| (3.3..3.6).contains(t)), "{tilt:?}");
    let worst = imp
        .report
        .paths
        .iter()
        .map(|p| p.max_length_error)
        .fold(0.0, f64::max);
    assert!(worst < 2.9e-3 && worst > 1e-4, "{worst:e}");
    // Wrapping is reported per muscle (5 of the 6 muscles wrap).
    let wraps = imp
        .report
        .warnings
        .iter()
        .filter(|w| w.message.contains("wrap object"))
        .count();
    assert_eq!(wraps, 5);
    // The elbow cylinder TRI is estimated as problems/models/SOURCE.md states: up to 6.1 mm
    // for the triceps, 6.7 mm for BRA.
    for a in imp
        .report
        .approximations
        .iter()
        .filter(|a| a.message.contains("wrap cylinder TRI "))
    {
        let bound = if a.subject == "muscle BRA" {
            6.7e-3
        } else {
            6.1e-3
        };
        assert!(a.size < bound && a.size > 0.9 * bound, "{a}");
    }
    // Provenance.
    let src = imp.description.source.as_ref().unwrap();
    assert_eq!(src.sha256.len(), 64);
    assert_eq!(
        src.coordinates[0].path,
        "/jointset/r_shoulder/r_shoulder_elev"
    );
}

#[test]
fn gait2d_import_is_the_shipped_model() {
    let s = gait2d_settings();
    let (imp, model) = imported("problems/data/gait2d/2D_gait.osim", &s);
    print_report(&imp);
    assert_shipped(&imp, "gait2d");
    assert_eq!(model.nq(), 9);
    assert_eq!(model.bodies().len(), 7);
    assert_eq!(model.contacts().len(), 4);
    // The lumbar lock is the mean of the reference kinematics, to 1e-4 rad.
    let table = StoTable::parse(&read("problems/data/gait2d/referenceCoordinates.sto")).unwrap();
    let lumbar = table.column("/jointset/lumbar/lumbar/value").unwrap();
    let mean = lumbar.iter().sum::<f64>() / lumbar.len() as f64;
    assert!((mean - s.lock["lumbar"]).abs() <= 0.5e-4, "{mean}");
    // The importer's own comparison with the source geometry: 10 via-point muscles exact, the
    // polynomial ones within 0.22 mm length and 4 mm moment arm inside their fit ranges.
    let mut via = 0;
    for p in &imp.report.paths {
        eprintln!(
            "{:14} {:10} degree {} max length error {:.3} mm, moment arm {:.3} mm over {:?}",
            p.muscle,
            p.kind,
            p.degree,
            p.max_length_error * 1e3,
            p.max_moment_arm_error * 1e3,
            p.ranges
        );
        if p.kind == "via_points" {
            via += 1;
            assert!(p.max_length_error < 1e-12, "{}", p.muscle);
        } else {
            assert!(p.max_length_error < 0.22e-3, "{}", p.muscle);
            assert!(p.max_moment_arm_error < 4e-3, "{}", p.muscle);
        }
    }
    assert_eq!(via, 10);
    // Fitted paths are valid where the model says: every coordinate range lies inside the fit
    // ranges of the paths that read it.
    for m in &imp.description.muscles {
        if let PathDesc::Polynomial(p) = &m.path {
            let fit = p.fit.as_ref().unwrap();
            for (c, r) in p.coordinates.iter().zip(&fit.ranges) {
                let k = model.coordinate_index(c).unwrap();
                let cr = model.coordinates()[k].range;
                assert!(
                    cr[0] >= r[0] && cr[1] <= r[1],
                    "{}: {c} {cr:?} outside fit {r:?}",
                    m.name
                );
            }
        }
    }
}

/// Without range overrides the whole source ranges are fitted (and become the model's ranges):
/// the conditional points inside them cost accuracy, which the report states.
#[test]
fn gait2d_default_import_fits_over_the_full_ranges() {
    let mut s = ImportSettings::default();
    s.lock.insert("lumbar".into(), 0.0);
    let (imp, model) = imported("problems/data/gait2d/2D_gait.osim", &s);
    let k = model.coordinate_index("knee_angle_r").unwrap();
    assert!((model.coordinates()[k].range[0] + 2.0944).abs() < 1e-4);
    let vasti = imp
        .report
        .paths
        .iter()
        .find(|p| p.muscle == "vasti_r")
        .unwrap();
    eprintln!("vasti_r over the full knee range: {vasti:?}");
    assert!(vasti.max_length_error > 1e-3 && vasti.max_length_error < 3e-3);
    assert!(
        imp.report
            .approximations
            .iter()
            .any(|a| a.subject == "muscle vasti_r")
    );
}

/// `defaults` moves only the written default of a kept coordinate; a locked or unknown name, or a
/// value outside the range, is a settings error that names it.
#[test]
fn defaults_set_kept_coordinates_only() {
    let text = read("problems/data/gait2d/2D_gait.osim");
    let shipped = import(&text, "2D_gait.osim", &gait2d_settings()).unwrap();
    let mut s = gait2d_settings();
    s.defaults.insert("pelvis_ty".into(), 0.5);
    let moved = import(&text, "2D_gait.osim", &s).unwrap();
    let ty = |i: &Import| {
        i.description.joints[0]
            .coordinates
            .iter()
            .find(|c| c.name == "pelvis_ty")
            .unwrap()
            .default
    };
    assert_eq!((ty(&shipped), ty(&moved)), (0.946, 0.5));
    // Everything else is unchanged (fits and merging use the source's pose).
    assert_eq!(shipped.description.muscles, moved.description.muscles);
    assert_eq!(shipped.description.bodies, moved.description.bodies);
    for (name, value, needle) in [
        ("lumbar", 0.1, "`lumbar` is not a kept coordinate"),
        ("nope", 0.1, "`nope` is not a kept coordinate"),
        ("knee_angle_r", 1.0, "outside its range [-1.4, 0.15]"),
    ] {
        let mut s = gait2d_settings();
        s.defaults.insert(name.into(), value);
        let e = import(&text, "2D_gait.osim", &s).unwrap_err().to_string();
        assert!(e.contains(needle), "{name}: {e}");
    }
}
