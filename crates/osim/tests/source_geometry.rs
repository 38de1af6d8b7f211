//! The shipped arm26 and gait2d model files (written by `hilltop import`) against the OpenSim
//! geometry itself: muscle-tendon lengths and moment arms, mass properties and fitted-path
//! ranges, with the source evaluated in 3D by the importer's reader (`read::parse`,
//! `Source::poses`, `Source::path_length`: the source's frames, joint axes and path points,
//! conditional and moving points as OpenSim defines them). Moment arms of the source are central
//! differences of its length, so they do not share the model's Eq. 37 / Eq. 39 code.

use std::path::{Path, PathBuf};

use hilltop_body::sto::StoTable;
use hilltop_body::{Model, PathDesc, PathKind};
use hilltop_osim::read::{PointKind, SMuscle, Source, parse};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn load(name: &str) -> Model {
    Model::from_toml_str(&read(&format!("problems/models/{name}.toml"))).unwrap()
}

fn source(rel: &str) -> Source {
    parse(&read(rel)).unwrap()
}

/// Source coordinate values (every source coordinate, couplers applied) for a model state:
/// kept coordinates from `q`, locked ones at the value the model file records, others at their
/// source defaults.
fn source_q(model: &Model, q: &[f64], src: &Source) -> Vec<f64> {
    let mut s: Vec<f64> = src.coords.iter().map(|c| c.default).collect();
    for (c, v) in model.coordinates().iter().zip(q) {
        s[src.coord_index(&c.name).unwrap()] = *v;
    }
    for l in &model.description().source.as_ref().unwrap().locked {
        s[src.coord_index(&l.name).unwrap()] = l.value.unwrap();
    }
    src.couple(&mut s);
    s
}

fn muscle<'a>(src: &'a Source, name: &str) -> &'a SMuscle {
    src.muscles.iter().find(|m| m.name == name).unwrap()
}

/// Source moment arm about source coordinate `c` by differences of the source length (step
/// 1e-6; `side` -1 / +1 one-sided, ending / starting at `sq`).
fn source_arm(src: &Source, m: &SMuscle, sq: &[f64], c: usize, side: i32) -> f64 {
    let h = 1e-6;
    let at = |dq: f64| {
        let mut x = sq.to_vec();
        x[c] += dq;
        src.couple(&mut x);
        src.path_length(m, &x)
    };
    match side {
        0 => -(at(h) - at(-h)) / (2.0 * h),
        -1 => -(at(0.0) - at(-h)) / h,
        _ => -(at(h) - at(0.0)) / h,
    }
}

/// Default-pose lengths equal the source's path lengths: 1e-12 m for via-point paths (the same
/// points and frames; arm26's tilted axes do not matter at the zero pose), 0.25 mm for fitted
/// paths (their fit error, at most 0.17 mm, is in the model file). Muscle parameters carry over.
#[test]
fn default_pose_lengths_match_source() {
    for (name, file) in [
        ("arm26", "problems/data/arm26/arm26.osim"),
        ("gait2d", "problems/data/gait2d/2D_gait.osim"),
    ] {
        let model = load(name);
        let src = source(file);
        let q = model.default_q();
        // gait2d's default raises the pelvis (feet on the ground): a translation of the
        // whole model, which lengths do not see.
        let sq = source_q(&model, &q, &src);
        for (i, m) in model.muscles().iter().enumerate() {
            let s = muscle(&src, &m.name);
            let l_src = src.path_length(s, &sq);
            let l = model.muscle_length(i, &q);
            let tol = match m.path_kind() {
                PathKind::ViaPoints => 1e-12,
                _ => 2.5e-4,
            };
            assert!(
                (l - l_src).abs() < tol,
                "{name} {}: model {l} m, source {l_src} m (tolerance {tol})",
                m.name
            );
            assert_eq!(m.params.f_max, s.f_max);
            assert_eq!(m.params.l_opt, s.l_opt);
            assert_eq!(m.params.l_slack, s.l_slack);
        }
    }
}

/// Along the reference walking motion, gait2d lengths and moment arms follow the source:
/// via-point paths to 1e-12 m (pin joints about z: the planar model is exact), polynomial paths
/// within their fit error (0.25 mm length, 6 mm moment arm).
#[test]
fn gait2d_follows_source_geometry_along_reference_motion() {
    let model = load("gait2d");
    let src = source("problems/data/gait2d/2D_gait.osim");
    let table = StoTable::parse(&read("problems/data/gait2d/referenceCoordinates.sto")).unwrap();
    let traj = table.coordinate_trajectory(&model).unwrap();
    let (mut worst_via, mut worst_poly, mut worst_arm) = (0.0_f64, 0.0_f64, 0.0_f64);
    let mut arms = vec![0.0; model.nq()];
    for t in 0..traj.time.len() {
        let q: Vec<f64> = traj.values.iter().map(|v| v.as_ref().unwrap()[t]).collect();
        let sq = source_q(&model, &q, &src);
        for (i, m) in model.muscles().iter().enumerate() {
            let s = muscle(&src, &m.name);
            let l = model.muscle_moment_arms(i, &q, &mut arms);
            let e = (l - src.path_length(s, &sq)).abs();
            match m.path_kind() {
                PathKind::ViaPoints => worst_via = worst_via.max(e),
                _ => worst_poly = worst_poly.max(e),
            }
            for &k in model.muscle_dependencies(i) {
                let name = &model.coordinates()[k].name;
                let r_src = source_arm(&src, s, &sq, src.coord_index(name).unwrap(), 0);
                let e = (arms[k] - r_src).abs();
                if m.path_kind() == PathKind::ViaPoints {
                    assert!(e < 1e-7, "{} about {name}: {} vs {r_src}", m.name, arms[k]);
                }
                worst_arm = worst_arm.max(e);
            }
        }
    }
    eprintln!("via {worst_via:.1e} m, polynomial {worst_poly:.2e} m, moment arm {worst_arm:.2e} m");
    assert!(worst_via < 1e-12, "via-point length error {worst_via:e}");
    assert!(
        worst_poly < 2.5e-4,
        "polynomial length error {worst_poly:e}"
    );
    assert!(worst_arm < 6e-3, "moment arm error {worst_arm:e}");
}

/// Whole-body mass, centre of mass and in-plane rotational inertia of gait2d equal those of the
/// source's 12 bodies (lumbar locked, talus, calcaneus and toes welded) at scattered poses, from the
/// source's frames: this checks the body merging and the joint placement.
#[test]
fn gait2d_mass_properties_match_source() {
    let model = load("gait2d");
    let src = source("problems/data/gait2d/2D_gait.osim");
    let mut ws = model.workspace::<f64>();
    for pose in 0..5 {
        // Scattered poses inside the ranges (capped at +-1), each coordinate its own phase.
        let q: Vec<f64> = (model.coordinates().iter().enumerate())
            .map(|(k, c)| {
                let (lo, hi) = (c.range[0].max(-1.0), c.range[1].min(1.0));
                let u = 0.5 + 0.45 * (1.7 * pose as f64 + 2.3 * k as f64).sin();
                lo + (hi - lo) * u
            })
            .collect();
        let poses = src.poses(&source_q(&model, &q, &src));
        let mut m_src = 0.0;
        let mut c_src = [0.0; 2];
        let mut pts = Vec::new();
        for (b, body) in src.bodies.iter().enumerate() {
            // All rotations are about z: Izz is the in-plane inertia in every frame.
            assert!(poses[b].r[2][2] > 0.999999);
            let c = poses[b].apply(body.com);
            m_src += body.mass;
            c_src[0] += body.mass * c[0];
            c_src[1] += body.mass * c[1];
            pts.push((body.mass, [c[0], c[1]], body.inertia[2]));
        }
        c_src = [c_src[0] / m_src, c_src[1] / m_src];
        let i_src: f64 = pts
            .iter()
            .map(|(m, c, i)| i + m * ((c[0] - c_src[0]).powi(2) + (c[1] - c_src[1]).powi(2)))
            .sum();
        let c = model.center_of_mass(&mut ws, &q);
        let i_model: f64 = model
            .bodies()
            .iter()
            .enumerate()
            .map(|(b, body)| {
                let p = model.point_position(&q, b, body.com);
                body.inertia + body.mass * ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2))
            })
            .sum();
        assert!((model.total_mass() - m_src).abs() < 1e-12);
        assert!((c[0] - c_src[0]).abs() < 1e-12 && (c[1] - c_src[1]).abs() < 1e-12);
        assert!((i_model - i_src).abs() < 1e-12, "{i_model} vs {i_src}");
    }
}

/// gait2d's default pose stands on the ground: the lowest contact sphere touches y = 0 to 1 mm
/// (`--default pelvis_ty=0.946`, the source's zero pose raised to the next millimetre).
#[test]
fn gait2d_default_pose_touches_the_ground() {
    let model = load("gait2d");
    let q = model.default_q();
    let lowest = model
        .contacts()
        .iter()
        .map(|c| model.point_position(&q, c.body, c.location)[1] - c.radius)
        .fold(f64::INFINITY, f64::min);
    assert!((0.0..1e-3).contains(&lowest), "lowest sphere at {lowest} m");
}

/// gait2d iliopsoas: the source's conditional point (active for hip flexion in
/// [-1.5708, 0.785398]) is dropped above 0.785 rad; the shipped path is a polynomial fitted to
/// that geometry over the fit range [-0.6, 1.2] rad, which is its valid range. Against the
/// source on 361 hip angles (one-sided differences next to the switch): length within the fit
/// error the model file states (+10 % for the finer grid), moment arm within the stated error
/// plus the source's 0.83 mm jump at the switch (which no smooth path follows; measured 1.62 mm
/// against 1.44 mm on the fit grid); at 1.2 rad the source's moment arm is 42.1 mm and the path
/// gives it to 1 mm (a via-point path that kept the point: 1.8 mm).
#[test]
fn gait2d_iliopsoas_follows_the_source_over_the_hip_range() {
    let model = load("gait2d");
    let src = source("problems/data/gait2d/2D_gait.osim");
    for side in ["r", "l"] {
        let name = format!("iliopsoas_{side}");
        let coord = format!("hip_flexion_{side}");
        let m = model.muscle_index(&name).unwrap();
        let s = muscle(&src, &name);
        let k = model.coordinate_index(&coord).unwrap();
        let c = src.coord_index(&coord).unwrap();
        let switch = s
            .points
            .iter()
            .find_map(|p| match &p.kind {
                PointKind::Conditional { range, .. } => Some(range[1]),
                _ => None,
            })
            .unwrap();
        assert!(
            (switch - std::f64::consts::FRAC_PI_4).abs() < 1e-6,
            "{switch}"
        );
        let PathDesc::Polynomial(p) = &model.description().muscles[m].path else {
            panic!("{name} is not a fitted path");
        };
        let fit = p.fit.as_ref().unwrap();
        let valid = model.muscles()[m].valid_ranges();
        assert_eq!(valid.len(), 1);
        assert_eq!((valid[0].coordinate, valid[0].range), (k, [-0.6, 1.2]));
        let (mut le, mut ae) = (0.0_f64, 0.0_f64);
        let mut arms = vec![0.0; model.nq()];
        for i in 0..=360 {
            let mut q = model.default_q();
            q[k] = -0.6 + 1.8 * i as f64 / 360.0;
            let sq = source_q(&model, &q, &src);
            let l = model.muscle_moment_arms(m, &q, &mut arms);
            le = le.max((l - src.path_length(s, &sq)).abs());
            let d = q[k] - switch;
            let one_sided = if d.abs() < 1e-5 { d.signum() as i32 } else { 0 };
            ae = ae.max((arms[k] - source_arm(&src, s, &sq, c, one_sided)).abs());
        }
        let mut q = model.default_q();
        q[k] = switch;
        let sq = source_q(&model, &q, &src);
        let mut above = sq.clone();
        above[c] = switch + 2e-6;
        let jump = source_arm(&src, s, &above, c, 1) - source_arm(&src, s, &sq, c, -1);
        q[k] = 1.2;
        let sq = source_q(&model, &q, &src);
        model.muscle_moment_arms(m, &q, &mut arms);
        let r_src = source_arm(&src, s, &sq, c, 0);
        eprintln!(
            "{name}: length {:.4} mm (file: {:.4}), moment arm {:.3} mm (file: {:.3}); source \
             jump {:.3} mm; at 1.2 rad {:.2} mm vs source {:.2} mm",
            le * 1e3,
            fit.max_length_error * 1e3,
            ae * 1e3,
            fit.max_moment_arm_error * 1e3,
            jump * 1e3,
            arms[k] * 1e3,
            r_src * 1e3
        );
        assert!(le < 1.1 * fit.max_length_error, "{name}: length {le:e}");
        // Moment arm: the file's error (on the fit grid) plus the jump the grid steps over.
        assert!(ae < fit.max_moment_arm_error + jump, "{name}: arm {ae:e}");
        assert!((jump - 0.83e-3).abs() < 0.1e-3, "{name}: jump {jump:e}");
        assert!((r_src - 0.0421).abs() < 0.5e-3, "{r_src}");
        assert!(
            (arms[k] - r_src).abs() < 1e-3,
            "{name}: {} vs {r_src}",
            arms[k]
        );
    }
}

/// gait2d's fitted paths carry their fit ranges as valid ranges and extrapolate badly outside
/// them (why problems keep coordinates inside): vasti's length is off by about 0.1 m at the
/// source's -2.094 rad knee limit. `path_range_violation` names the first muscle whose range a
/// pose leaves.
#[test]
fn gait2d_fitted_paths_carry_their_valid_ranges() {
    let model = load("gait2d");
    let src = source("problems/data/gait2d/2D_gait.osim");
    let mut fitted = 0;
    for (mm, desc) in model.muscles().iter().zip(&model.description().muscles) {
        let PathDesc::Polynomial(p) = &desc.path else {
            assert!(mm.valid_ranges().is_empty(), "{}", mm.name);
            continue;
        };
        fitted += 1;
        let fit = p.fit.as_ref().expect("fitted paths record their fit");
        assert!(
            fit.max_length_error < 2.5e-4 && fit.max_moment_arm_error < 6e-3,
            "{}",
            mm.name
        );
        let ranges: Vec<(String, [f64; 2])> = mm
            .valid_ranges()
            .iter()
            .map(|r| (model.coordinates()[r.coordinate].name.clone(), r.range))
            .collect();
        let expected: Vec<(String, [f64; 2])> = p
            .coordinates
            .iter()
            .cloned()
            .zip(fit.ranges.iter().copied())
            .collect();
        assert_eq!(ranges, expected, "{}", mm.name);
    }
    assert_eq!(fitted, 8);
    let mut q = model.default_q();
    assert_eq!(model.path_range_violation(&q), None);
    let knee = model.coordinate_index("knee_angle_r").unwrap();
    q[knee] = -2.094;
    let v = model
        .path_range_violation(&q)
        .expect("outside the knee fit range");
    assert_eq!(
        (v.muscle.as_str(), v.coordinate.as_str(), v.range, v.value),
        ("rect_fem_r", "knee_angle_r", [-1.4, 0.15], -2.094)
    );
    assert!(v.to_string().contains("rect_fem_r"), "{v}");
    let m = model.muscle_index("vasti_r").unwrap();
    let sq = source_q(&model, &q, &src);
    let e = (model.muscle_length(m, &q) - src.path_length(muscle(&src, "vasti_r"), &sq)).abs();
    eprintln!("vasti_r at knee -2.094 rad: length error {:.1} mm", e * 1e3);
    assert!(e > 0.09 && e < 0.11, "{e:e}");
}
