//! Importing the OpenSim sources of the shipped models reproduces `problems/models/arm26.toml`
//! and `problems/models/gait2d.toml`: same coordinates, muscle parameters, mass properties and
//! contacts; muscle-tendon lengths and moment arms over the coordinate ranges within the stated
//! tolerances; and the importer's own comparison with the source geometry within the issue's
//! numbers. The shipped files were built by `crates/body/examples/build_models.rs` and checked
//! against an independent reader (`crates/body/tests/support/osim.rs`).

use std::path::{Path, PathBuf};

use hilltop_body::sto::StoTable;
use hilltop_body::{Model, PathDesc, PathKind};
use hilltop_osim::{Import, ImportSettings, import};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn shipped(name: &str) -> Model {
    Model::from_toml_str(&read(&format!("problems/models/{name}.toml"))).unwrap()
}

/// The gait2d settings of the shipped model: lumbar locked at the mean of the reference
/// kinematics, and the ranges of the shipped polynomial fits (also the gait2d problems' bounds).
pub fn gait2d_settings() -> ImportSettings {
    let mut s = ImportSettings::default();
    s.lock.insert("lumbar".into(), 0.1709);
    for side in ["r", "l"] {
        s.ranges.insert(format!("hip_flexion_{side}"), [-0.6, 1.2]);
        s.ranges.insert(format!("knee_angle_{side}"), [-1.4, 0.15]);
        s.ranges.insert(format!("ankle_angle_{side}"), [-0.65, 0.5]);
    }
    s
}

fn imported(rel: &str, s: &ImportSettings) -> (Import, Model) {
    let imp = import(&read(rel), rel, s).unwrap();
    // The written file loads back unchanged.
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

/// Poses: a grid over the given ranges of the named coordinates (others at model defaults).
fn poses(model: &Model, names: &[&str], ranges: &[[f64; 2]], n: usize) -> Vec<Vec<f64>> {
    let mut out = vec![model.default_q()];
    for (name, r) in names.iter().zip(ranges) {
        let k = model.coordinate_index(name).unwrap();
        let mut next = Vec::new();
        for q in &out {
            for i in 0..n {
                let mut q = q.clone();
                q[k] = r[0] + (r[1] - r[0]) * i as f64 / (n - 1) as f64;
                next.push(q);
            }
        }
        out = next;
    }
    out
}

/// Max |length| and |moment arm| differences of muscle `name` between two models at poses
/// given in model `a`'s coordinates (mapped to `b` by name).
fn compare(a: &Model, b: &Model, name: &str, qs: &[Vec<f64>]) -> (f64, f64) {
    let ma = a.muscle_index(name).unwrap();
    let mb = b.muscle_index(name).unwrap();
    let map: Vec<usize> = b
        .coordinates()
        .iter()
        .map(|c| a.coordinate_index(&c.name).unwrap())
        .collect();
    let (mut le, mut ae) = (0.0_f64, 0.0_f64);
    let mut ra = vec![0.0; a.nq()];
    let mut rb = vec![0.0; b.nq()];
    for q in qs {
        let qb: Vec<f64> = map.iter().map(|&k| q[k]).collect();
        let la = a.muscle_moment_arms(ma, q, &mut ra);
        let lb = b.muscle_moment_arms(mb, &qb, &mut rb);
        le = le.max((la - lb).abs());
        for (kb, &ka) in map.iter().enumerate() {
            ae = ae.max((ra[ka] - rb[kb]).abs());
        }
    }
    (le, ae)
}

fn same_parameters(a: &Model, b: &Model) {
    assert_eq!(a.muscles().len(), b.muscles().len());
    for m in a.description().muscles.iter() {
        let n = b
            .description()
            .muscles
            .iter()
            .find(|x| x.name == m.name)
            .unwrap_or_else(|| panic!("{} missing", m.name));
        assert_eq!(
            (m.f_max, m.l_opt, m.l_slack, m.vmax, m.tau_act, m.tau_deact),
            (n.f_max, n.l_opt, n.l_slack, n.vmax, n.tau_act, n.tau_deact),
            "{}",
            m.name
        );
        assert!(
            (m.pennation_opt - n.pennation_opt).abs() < 1e-8,
            "{}",
            m.name
        );
        assert_eq!(
            m.tendon_strain.map(|s| (s * 1e6).round()),
            n.tendon_strain.map(|s| (s * 1e6).round())
        );
    }
}

#[test]
fn arm26_import_reproduces_the_shipped_model() {
    let (imp, model) = imported("problems/data/arm26/arm26.osim", &ImportSettings::default());
    print_report(&imp);
    let ship = shipped("arm26");
    // Same coordinates (names, order, defaults, ranges).
    let names: Vec<&str> = model
        .coordinates()
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(names, ["r_shoulder_elev", "r_elbow_flex"]);
    for (a, b) in model.coordinates().iter().zip(ship.coordinates()) {
        assert_eq!(a.name, b.name);
        assert!((a.range[0] - b.range[0]).abs() < 1e-8 && (a.range[1] - b.range[1]).abs() < 1e-8);
        assert_eq!(a.default, b.default);
    }
    same_parameters(&model, &ship);
    // Bodies: same mass properties (the source's base is welded to ground, 0.8 m up: only
    // the potential-energy datum moves).
    for (a, b) in model.bodies().iter().zip(ship.bodies()) {
        assert_eq!((a.name.as_str(), a.mass), (b.name.as_str(), b.mass));
        let d = (a.com[0] - b.com[0]).abs() + (a.com[1] - b.com[1]).abs();
        assert!(
            d < 1e-12 && (a.inertia - b.inertia).abs() < 1e-12,
            "{}",
            a.name
        );
    }
    // Lengths and moment arms over a 21 x 21 grid of the full ranges: via-point paths
    // through the same points, equal to rounding.
    let r: Vec<[f64; 2]> = model.coordinates().iter().map(|c| c.range).collect();
    let qs = poses(&model, &names, &r, 21);
    for m in model.muscles() {
        assert_eq!(m.path_kind(), PathKind::ViaPoints, "{}", m.name);
        let (le, ae) = compare(&model, &ship, &m.name, &qs);
        assert!(le < 1e-12 && ae < 1e-12, "{}: {le:e} m, {ae:e} m", m.name);
    }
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
    // The elbow cylinder TRI is estimated as problems/models/SOURCE.md states from the
    // independent reader: up to 6.1 mm for the triceps, 6.7 mm for BRA.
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
fn gait2d_import_reproduces_the_shipped_model() {
    let s = gait2d_settings();
    let (imp, model) = imported("problems/data/gait2d/2D_gait.osim", &s);
    print_report(&imp);
    let ship = shipped("gait2d");
    assert_eq!(model.nq(), 9);
    assert_eq!(model.bodies().len(), 7);
    assert_eq!(model.contacts().len(), 4);
    // Same coordinate names (the shipped order: base, then right and left legs).
    let mut a: Vec<&str> = model
        .coordinates()
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    let mut b: Vec<&str> = ship.coordinates().iter().map(|c| c.name.as_str()).collect();
    a.sort();
    b.sort();
    assert_eq!(a, b);
    same_parameters(&model, &ship);
    // Mass properties: total mass, and each shipped body has an imported twin (trunk = pelvis
    // + torso with lumbar at 0.1709 rad, foot = talus + calcaneus + toes).
    assert!((model.total_mass() - ship.total_mass()).abs() < 1e-12);
    for (mine, theirs) in [
        ("pelvis", "trunk"),
        ("talus_r", "foot_r"),
        ("talus_l", "foot_l"),
        ("femur_r", "femur_r"),
        ("tibia_l", "tibia_l"),
    ] {
        let x = &model.bodies()[model.body_index(mine).unwrap()];
        let y = &ship.bodies()[ship.body_index(theirs).unwrap()];
        assert!((x.mass - y.mass).abs() < 1e-12, "{mine}");
        assert!(
            (x.com[0] - y.com[0]).abs() < 1e-12 && (x.com[1] - y.com[1]).abs() < 1e-12,
            "{mine}"
        );
        assert!((x.inertia - y.inertia).abs() < 1e-12, "{mine}");
    }
    // Contacts: same spheres, places and laws.
    for c in ship.description().contacts.iter() {
        let d = imp
            .description
            .contacts
            .iter()
            .find(|d| d.name == c.name)
            .unwrap();
        assert!(
            (d.location[0] - c.location[0]).abs() < 1e-12
                && (d.location[1] - c.location[1]).abs() < 1e-12
        );
        assert_eq!(d.radius, c.radius);
        assert!((d.law.stiffness / c.law.stiffness - 1.0).abs() < 1e-12);
        assert_eq!(
            (d.law.dissipation, d.law.friction),
            (c.law.dissipation, c.law.friction)
        );
    }
    // Poses: the reference walking motion plus a grid of each leg's three joint angles over the
    // fit ranges.
    let table = StoTable::parse(&read("problems/data/gait2d/referenceCoordinates.sto")).unwrap();
    let traj = table.coordinate_trajectory(&model).unwrap();
    let mut qs: Vec<Vec<f64>> = (0..traj.time.len())
        .map(|t| traj.values.iter().map(|v| v.as_ref().unwrap()[t]).collect())
        .collect();
    for side in ["r", "l"] {
        let names = [
            format!("hip_flexion_{side}"),
            format!("knee_angle_{side}"),
            format!("ankle_angle_{side}"),
        ];
        let n: Vec<&str> = names.iter().map(String::as_str).collect();
        qs.extend(poses(
            &model,
            &n,
            &[[-0.6, 1.2], [-1.4, 0.15], [-0.65, 0.5]],
            9,
        ));
    }
    let mut table_out = Vec::new();
    for m in model.muscles() {
        let base = m.name.rsplit_once('_').unwrap().0;
        let (le, ae) = compare(&model, &ship, &m.name, &qs);
        table_out.push(format!(
            "{:14} {:?} {:.2e} m {:.2e} m",
            m.name,
            m.path_kind(),
            le,
            ae
        ));
        match base {
            // Via points in both: the same points and frames.
            "hamstrings" | "bifemsh" | "glut_max" | "soleus" | "tib_ant" => {
                assert_eq!(m.path_kind(), PathKind::ViaPoints);
                assert!(le < 1e-12 && ae < 1e-10, "{}: {le:e} {ae:e}", m.name);
            }
            // Both fitted to the same geometry over the same ranges: within the two fit errors
            // (iliopsoas: the source's conditional point dropped above 0.785 rad in both).
            "rect_fem" | "vasti" | "gastroc" | "iliopsoas" => {
                assert_eq!(m.path_kind(), PathKind::Polynomial);
                assert!(le < 0.35e-3 && ae < 6e-3, "{}: {le:e} {ae:e}", m.name);
            }
            other => panic!("unexpected muscle {other}"),
        }
    }
    eprintln!(
        "imported vs shipped gait2d (max length, moment-arm difference):\n{}",
        table_out.join("\n")
    );
    // Iliopsoas above the conditional point's switch at 0.785 rad, finely: within the sum of
    // the two fits' length errors (0.097 mm degree 3 imported, 0.028 mm degree 7 shipped).
    for side in ["r", "l"] {
        let n = format!("hip_flexion_{side}");
        let above = poses(&model, &[&n], &[[0.785, 1.2]], 40);
        let (le, ae) = compare(&model, &ship, &format!("iliopsoas_{side}"), &above);
        assert!(
            le < 0.13e-3 && ae < 2e-3,
            "iliopsoas_{side} above 0.785: {le:e} {ae:e}"
        );
    }
    // The importer's own comparison with the source geometry: 12 via-point muscles exact, the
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
