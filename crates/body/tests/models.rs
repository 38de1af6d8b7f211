//! The model files in problems/models: sizes, the issue-4 equations of the hanging mass and
//! pendulum, moment arms three ways (AD, Eq. 37, finite differences), path dependencies, the
//! reference kinematics loader and the drawn path points. Lengths, moment arms and mass
//! properties against the OpenSim sources are in crates/osim/tests/source_geometry.rs (the
//! shipped arm26 and gait2d are written by `hilltop import`).

use std::path::Path;

use hilltop_body::sto::StoTable;
use hilltop_body::{GROUND, Model, PathDesc, PathKind};

fn read(rel: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(rel);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display()))
}

fn load(name: &str) -> Model {
    Model::from_toml_str(&read(&format!("problems/models/{name}.toml")))
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, r: [f64; 2]) -> f64 {
        r[0] + (r[1] - r[0]) * self.next()
    }
}

#[test]
fn model_files_load_with_expected_sizes() {
    // (file, DOF, bodies, muscles, contacts)
    for (name, nq, nb, nm, nc) in [
        ("hanging_mass", 1, 1, 1, 0),
        ("pendulum", 1, 1, 2, 0),
        ("arm26", 2, 2, 6, 0),
        ("gait2d", 9, 7, 18, 4),
    ] {
        let m = load(name);
        assert_eq!(m.nq(), nq, "{name} DOF");
        assert_eq!(m.bodies().len(), nb, "{name} bodies");
        assert_eq!(m.muscles().len(), nm, "{name} muscles");
        assert_eq!(m.contacts().len(), nc, "{name} contacts");
    }
}

/// Issue 4, problem 1: m ydd = m g - F_SEC with m = 5 kg, g = 9.81, L_m = y.
#[test]
fn hanging_mass_matches_issue_4_equation() {
    let m = load("hanging_mass");
    let mut ws = m.workspace::<f64>();
    let p = &m.muscles()[0].params;
    assert_eq!(
        (p.f_max, p.l_opt, p.l_slack, p.ft),
        (400.0, 0.10, 0.20, Some(0.5))
    );
    for (y, yd, ydd, f) in [
        (0.3, 0.0, 0.0, 49.05),
        (0.27, -0.4, 3.0, 120.0),
        (0.35, 1.1, -2.0, 10.0),
    ] {
        let mut r = [0.0];
        m.residual(&mut ws, &[y], &[yd], &[ydd], &[], &[f], &mut r);
        let expected = 5.0 * ydd - 5.0 * 9.81 + f;
        assert!((r[0] - expected).abs() < 1e-12, "{} vs {expected}", r[0]);
        let (l, v) = m.muscle_length_velocity(0, &[y], &[yd]);
        assert!((l - y).abs() < 1e-15 && (v - yd).abs() < 1e-15);
    }
    // Static equilibrium at y = 0.30 needs F_SEC = m g.
    let mut r = [0.0];
    m.residual(&mut ws, &[0.3], &[0.0], &[0.0], &[], &[5.0 * 9.81], &mut r);
    assert!(r[0].abs() < 1e-12);
}

/// Issue 4, problem 2: I_joint qdd + m g d sin q = r1 F1 + r2 F2 with I_joint = 0.05 + 4 * 0.25^2.
#[test]
fn pendulum_matches_issue_4_equation() {
    let m = load("pendulum");
    let mut ws = m.workspace::<f64>();
    let i_joint = 0.05 + 4.0 * 0.25 * 0.25;
    for (q, qd, qdd, f1, f2) in [
        (0.0, 0.0, 0.0, 0.0, 0.0),
        (0.7, 2.0, -5.0, 300.0, 50.0),
        (-0.4, -3.0, 9.0, 10.0, 800.0),
    ] {
        let mut r = [0.0];
        m.residual(&mut ws, &[q], &[qd], &[qdd], &[], &[f1, f2], &mut r);
        let expected = i_joint * qdd + 4.0 * 9.81 * 0.25 * f64::sin(q) - 0.04 * f1 + 0.03 * f2;
        assert!((r[0] - expected).abs() < 1e-12, "{} vs {expected}", r[0]);
        let l1 = m.muscle_length(0, &[q]);
        let l2 = m.muscle_length(1, &[q]);
        assert!((l1 - (0.3525 - 0.04 * q)).abs() < 1e-15);
        assert!((l2 - (0.287 + 0.03 * q)).abs() < 1e-15);
    }
}

/// Independent form of Eq. 37 for via-point paths: r_j = -sum_i u_i . (dp_{i+1}/dq_j - dp_i/dq_j)
/// with dp/dq_j = k x (p - o_j) for points distal to revolute joint j, from public body poses.
fn eq37_moment_arm(model: &Model, m: usize, q: &[f64], k: usize) -> f64 {
    let PathDesc::ViaPoints { points } = &model.description().muscles[m].path else {
        unreachable!()
    };
    let joint_name = &model.coordinates()[k].joint_name;
    let jd = model
        .description()
        .joints
        .iter()
        .find(|j| &j.name == joint_name)
        .unwrap();
    let distal = |body: &str| -> bool {
        let mut b = body.to_string();
        while b != GROUND {
            if b == jd.child {
                return true;
            }
            b = model
                .description()
                .joints
                .iter()
                .find(|j| j.child == b)
                .unwrap()
                .parent
                .clone();
        }
        false
    };
    let o = model
        .body_pose(q, model.body_index(&jd.child).unwrap())
        .origin;
    let world = |p: &hilltop_body::PathPointDesc| -> [f64; 3] {
        let (xy, z) = if p.body == GROUND {
            (p.location, p.z)
        } else {
            let b = model.body_index(&p.body).unwrap();
            (
                model.point_position(q, b, p.location),
                model.bodies()[b].z + p.z,
            )
        };
        [xy[0], xy[1], z]
    };
    let dp = |p: &hilltop_body::PathPointDesc, w: [f64; 3]| -> [f64; 2] {
        if distal(&p.body) {
            [-(w[1] - o[1]), w[0] - o[0]]
        } else {
            [0.0, 0.0]
        }
    };
    let mut r = 0.0;
    for seg in points.windows(2) {
        let (a, b) = (world(&seg[0]), world(&seg[1]));
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let (da, db) = (dp(&seg[0], a), dp(&seg[1], b));
        r -= (d[0] * (db[0] - da[0]) + d[1] * (db[1] - da[1])) / n;
    }
    r
}

/// Moment arms three ways at random poses: automatic differentiation of L_m(q), the crate's
/// partial-velocity / Eq. 39 evaluation, the independent Eq. 37 above (via points), and central
/// finite differences. AD and the analytic forms agree to 1e-12 m, FD to 1e-8 m.
#[test]
fn moment_arms_ad_vs_eq37_vs_finite_differences() {
    for name in ["arm26", "gait2d"] {
        let model = load(name);
        let mut rng = Rng(0x5eed ^ name.len() as u64);
        let mut worst = [0.0_f64; 3];
        for _ in 0..40 {
            let q: Vec<f64> = model
                .coordinates()
                .iter()
                .map(|c| {
                    let r = if c.range[0].is_finite() {
                        c.range
                    } else {
                        [-1.0, 1.0]
                    };
                    rng.range(r)
                })
                .collect();
            let mut analytic = vec![0.0; model.nq()];
            for m in 0..model.muscles().len() {
                model.muscle_moment_arms(m, &q, &mut analytic);
                let ad = model.muscle_moment_arms_ad(m, &q);
                let fd =
                    hilltop_body::path::moment_arms_fd(|x| model.muscle_length(m, x), &q, 1e-6);
                for k in 0..model.nq() {
                    worst[0] = worst[0].max((ad[k] - analytic[k]).abs());
                    worst[1] = worst[1].max((fd[k] - analytic[k]).abs());
                    if !model.muscle_dependencies(m).contains(&k) {
                        assert_eq!(analytic[k], 0.0);
                        assert_eq!(ad[k], 0.0);
                    } else if model.muscles()[m].path_kind() == PathKind::ViaPoints
                        && model.coordinates()[k].rotational
                    {
                        let e37 = eq37_moment_arm(&model, m, &q, k);
                        worst[2] = worst[2].max((e37 - analytic[k]).abs());
                    }
                }
            }
        }
        eprintln!(
            "{name}: moment arms, max |AD - analytic| {:e}, |FD - analytic| {:e}, |Eq.37 - analytic| {:e}",
            worst[0], worst[1], worst[2]
        );
        assert!(worst[0] < 1e-12, "{name}: AD vs analytic {:e}", worst[0]);
        assert!(worst[1] < 1e-8, "{name}: FD vs analytic {:e}", worst[1]);
        assert!(
            worst[2] < 1e-12,
            "{name}: Eq. 37 vs analytic {:e}",
            worst[2]
        );
    }
}

#[test]
fn path_dependencies_name_the_crossed_coordinates() {
    let model = load("gait2d");
    let idx = |n: &str| model.coordinate_index(n).unwrap();
    let deps = |m: &str| {
        model
            .muscle_dependencies(model.muscle_index(m).unwrap())
            .to_vec()
    };
    assert_eq!(deps("soleus_r"), vec![idx("ankle_angle_r")]);
    assert_eq!(
        deps("hamstrings_l"),
        vec![idx("hip_flexion_l"), idx("knee_angle_l")]
    );
    assert_eq!(deps("bifemsh_r"), vec![idx("knee_angle_r")]);
    assert_eq!(
        deps("gastroc_r"),
        vec![idx("knee_angle_r"), idx("ankle_angle_r")]
    );
    assert_eq!(
        deps("rect_fem_l"),
        vec![idx("hip_flexion_l"), idx("knee_angle_l")]
    );
    let heel_r = model
        .contacts()
        .iter()
        .position(|c| c.name == "heel_r")
        .unwrap();
    let mut expected: Vec<usize> = [
        "pelvis_tx",
        "pelvis_ty",
        "pelvis_tilt",
        "hip_flexion_r",
        "knee_angle_r",
        "ankle_angle_r",
    ]
    .iter()
    .map(|n| idx(n))
    .collect();
    expected.sort();
    assert_eq!(model.contact_dependencies(heel_r), expected.as_slice());
    // The knee row of the skeleton depends on the base, the same leg, not the other leg.
    let knee = model.skeleton_row_dependencies(idx("knee_angle_r"));
    assert!(knee.contains(&idx("pelvis_tilt")) && knee.contains(&idx("ankle_angle_r")));
    assert!(!knee.contains(&idx("hip_flexion_l")));
}

#[test]
fn reference_kinematics_and_grf_load() {
    let model = load("gait2d");
    let table = StoTable::parse(&read("problems/data/gait2d/referenceCoordinates.sto")).unwrap();
    assert!(!table.in_degrees());
    let traj = table.coordinate_trajectory(&model).unwrap();
    assert_eq!(traj.time.len(), 50);
    assert!(traj.missing.is_empty(), "missing {:?}", traj.missing);
    assert_eq!(
        traj.unused,
        vec!["/jointset/lumbar/lumbar/value".to_string()]
    );
    // First row of the file: pelvis_tilt -0.263901172, pelvis_ty 0.88365423, knee_r -0.184426289.
    let k = |n: &str| model.coordinate_index(n).unwrap();
    assert_eq!(
        traj.values[k("pelvis_tilt")].as_ref().unwrap()[0],
        -0.263901172
    );
    assert_eq!(traj.values[k("pelvis_ty")].as_ref().unwrap()[0], 0.88365423);
    assert_eq!(
        traj.values[k("knee_angle_r")].as_ref().unwrap()[0],
        -0.184426289
    );
    // Interpolation halfway between the first two rows.
    let t = 0.5 * (traj.time[0] + traj.time[1]);
    let v = traj.value(k("pelvis_tx"), t).unwrap();
    assert!((v - 0.5 * (0.0 + 0.01477811)).abs() < 1e-15);

    let grf = StoTable::parse(&read("problems/data/gait2d/referenceGRF.sto")).unwrap();
    assert_eq!(grf.rows.len(), 50);
    let fy = grf.column("ground_force_l_vy").unwrap();
    assert_eq!(fy[0], 518.9919061);
    assert!(grf.column("ground_force_x_vy").is_err());
}

/// `muscle_path_points` (drawn by `hilltop animate`) against two independent routes: each point
/// is the model file's point mapped by `point_position` (the body's ground pose), and the 3D
/// polyline through them has the path length `muscle_length` computes in the reference frame.
/// Polynomial paths give their display points (mapped alike; their polyline is not the length),
/// paths without geometry `None`.
#[test]
fn muscle_path_points_lie_on_the_bodies_and_give_the_length() {
    let mut rng = Rng(0x5eed_a11e);
    for name in ["arm26", "gait2d", "pendulum"] {
        let model = load(name);
        let ranges: Vec<[f64; 2]> = model
            .coordinates()
            .iter()
            .map(|c| {
                if c.range[0].is_finite() && c.range[1].is_finite() {
                    c.range
                } else {
                    [-1.0, 1.0]
                }
            })
            .collect();
        for _ in 0..20 {
            let q: Vec<f64> = ranges.iter().map(|r| rng.range(*r)).collect();
            for (m, desc) in model.description().muscles.iter().enumerate() {
                let pts = model.muscle_path_points(m, &q);
                let (points, measured) = match &desc.path {
                    PathDesc::ViaPoints { points } => (points, true),
                    PathDesc::Polynomial(p) if !p.display.is_empty() => (&p.display, false),
                    _ => {
                        assert!(pts.is_none(), "{name}/{}: no geometry", desc.name);
                        continue;
                    }
                };
                let pts = pts.expect("via and display points have geometry");
                assert_eq!(pts.len(), points.len());
                for (p, d) in pts.iter().zip(points) {
                    let xy = if d.body == GROUND {
                        d.location
                    } else {
                        model.point_position(&q, model.body_index(&d.body).unwrap(), d.location)
                    };
                    assert!(
                        (p[0] - xy[0]).abs() < 1e-12 && (p[1] - xy[1]).abs() < 1e-12,
                        "{name}/{}: {p:?} vs {xy:?}",
                        desc.name
                    );
                }
                if !measured {
                    // Display points are drawn only: their polyline is not the path length.
                    continue;
                }
                let length: f64 = pts
                    .windows(2)
                    .map(|w| {
                        ((w[1][0] - w[0][0]).powi(2)
                            + (w[1][1] - w[0][1]).powi(2)
                            + (w[1][2] - w[0][2]).powi(2))
                        .sqrt()
                    })
                    .sum();
                let expected = model.muscle_length(m, &q);
                assert!(
                    (length - expected).abs() < 1e-12,
                    "{name}/{}: polyline {length} vs muscle_length {expected}",
                    desc.name
                );
            }
        }
    }
}
