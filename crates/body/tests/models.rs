//! The model files in problems/models against their sources: sizes, the issue-4 equations of the
//! hanging mass and pendulum, muscle lengths and moment arms against the OpenSim geometry
//! (computed independently in `support/osim.rs` with the source's 3D frames and joint axes),
//! mass properties, and the reference kinematics loader.

mod support;

use std::collections::HashMap;

use hilltop_body::sto::StoTable;
use hilltop_body::{GROUND, Model, PathDesc, PathKind};
use support::osim::{self, OsimModel, OsimMuscle, read};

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

struct Source {
    osim: OsimModel,
    muscles: Vec<OsimMuscle>,
}

fn source(dir: &str, osim_file: &str, prefix: &str) -> Source {
    let text = read(&format!("problems/data/{dir}/{osim_file}"));
    let osim = OsimModel::parse(&text);
    let muscles = osim::muscles(
        &read(&format!("problems/data/{dir}/{prefix}_muscles.csv")),
        &read(&format!("problems/data/{dir}/{prefix}_pathpoints.csv")),
        &text,
    );
    Source { osim, muscles }
}

/// Source coordinate values for a model state (locked source coordinates at their lock value).
fn source_q(
    model: &Model,
    q: &[f64],
    locked: &[(&str, f64)],
    src: &OsimModel,
) -> HashMap<String, f64> {
    let mut map = src.default_coordinates();
    for (c, v) in model.coordinates().iter().zip(q) {
        map.insert(c.name.clone(), *v);
    }
    for (n, v) in locked {
        map.insert(n.to_string(), *v);
    }
    map
}

fn gait_lumbar(model: &Model) -> f64 {
    // "lumbar locked at X rad" in the description.
    let d = &model.description().description;
    let i = d.find("locked at ").unwrap() + 10;
    d[i..].split_whitespace().next().unwrap().parse().unwrap()
}

/// Default-pose muscle lengths equal the source's straight-line path lengths through its path
/// points. Tolerance: 1e-12 m for via-point paths (same points and frames, exact up to rounding;
/// at the default pose the arm26 axis tilt has no effect), 0.25 mm for the fitted polynomial
/// paths (their fit error, max 0.17 mm over the fit grid, is stored in the model file).
#[test]
fn default_pose_lengths_match_source() {
    for (name, dir, file, prefix) in [
        ("arm26", "arm26", "arm26.osim", "arm26"),
        ("gait2d", "gait2d", "2D_gait.osim", "2D_gait"),
    ] {
        let model = load(name);
        let src = source(dir, file, prefix);
        let locked = if name == "gait2d" {
            vec![("lumbar", gait_lumbar(&model))]
        } else {
            vec![]
        };
        let q = model.default_q();
        let sq = source_q(&model, &q, &locked, &src.osim);
        for (i, m) in model.muscles().iter().enumerate() {
            let s = src.muscles.iter().find(|s| s.name == m.name).unwrap();
            let l_src = s.length(&src.osim, &sq);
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
            // Parameters carried over unchanged.
            assert_eq!(m.params.f_max, s.param("max_isometric_force_N"));
            assert_eq!(m.params.l_opt, s.param("optimal_fiber_length_m"));
            assert_eq!(m.params.l_slack, s.param("tendon_slack_length_m"));
        }
    }
}

/// Along the whole reference walking trajectory, gait2d lengths and moment arms follow the
/// source geometry: via-point paths to 1e-12 m (the planar model is exact for the source's
/// pin joints about z), polynomial paths within their fit error (0.25 mm, 6 mm moment arm).
#[test]
fn gait2d_follows_source_geometry_along_reference_motion() {
    let model = load("gait2d");
    let src = source("gait2d", "2D_gait.osim", "2D_gait");
    let lumbar = gait_lumbar(&model);
    let table = StoTable::parse(&read("problems/data/gait2d/referenceCoordinates.sto")).unwrap();
    let traj = table.coordinate_trajectory(&model).unwrap();
    let (mut worst_via, mut worst_poly, mut worst_arm) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (t_i, _) in traj.time.iter().enumerate() {
        let q: Vec<f64> = traj
            .values
            .iter()
            .map(|v| v.as_ref().unwrap()[t_i])
            .collect();
        let sq = source_q(&model, &q, &[("lumbar", lumbar)], &src.osim);
        let mut arms = vec![0.0; model.nq()];
        for (i, m) in model.muscles().iter().enumerate() {
            let s = src.muscles.iter().find(|s| s.name == m.name).unwrap();
            let l = model.muscle_moment_arms(i, &q, &mut arms);
            let e = (l - s.length(&src.osim, &sq)).abs();
            match m.path_kind() {
                PathKind::ViaPoints => worst_via = worst_via.max(e),
                _ => worst_poly = worst_poly.max(e),
            }
            // Moment arms against central differences of the source length.
            for &k in model.muscle_dependencies(i) {
                let name = &model.coordinates()[k].name;
                let h = 1e-6;
                let mut sp = sq.clone();
                sp.insert(name.clone(), sq[name] + h);
                let mut sm = sq.clone();
                sm.insert(name.clone(), sq[name] - h);
                let r_src = -(s.length(&src.osim, &sp) - s.length(&src.osim, &sm)) / (2.0 * h);
                let e = (arms[k] - r_src).abs();
                if m.path_kind() == PathKind::ViaPoints {
                    assert!(e < 1e-7, "{} about {name}: {} vs {r_src}", m.name, arms[k]);
                }
                worst_arm = worst_arm.max(e);
            }
        }
    }
    assert!(worst_via < 1e-12, "via-point length error {worst_via:e}");
    assert!(
        worst_poly < 2.5e-4,
        "polynomial length error {worst_poly:e}"
    );
    assert!(worst_arm < 6e-3, "moment arm error {worst_arm:e}");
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

/// Whole-body mass, centre of mass and in-plane rotational inertia of gait2d equal those of the
/// source's 12 bodies (lumbar locked, talus/calcaneus/toes welded), computed from the .osim
/// frames: this checks the body merging and joint placement.
#[test]
fn gait2d_mass_properties_match_source() {
    let model = load("gait2d");
    let src = source("gait2d", "2D_gait.osim", "2D_gait");
    let lumbar = gait_lumbar(&model);
    let mut rng = Rng(99);
    let mut ws = model.workspace::<f64>();
    for _ in 0..5 {
        let q: Vec<f64> = model
            .coordinates()
            .iter()
            .map(|c| rng.range([c.range[0].max(-1.0), c.range[1].min(1.0)]))
            .collect();
        let sq = source_q(&model, &q, &[("lumbar", lumbar)], &src.osim);
        let mut m_src = 0.0;
        let mut c_src = [0.0; 2];
        let mut pts = Vec::new();
        for (name, b) in &src.osim.bodies {
            let (r, _) = src.osim.transform(name, &sq);
            let c = src.osim.point(name, b.com, &sq);
            // In-plane inertia: rotate the principal inertia (diagonal in body axes) - all
            // rotations are about z here, so Izz is unchanged.
            assert!(r[2][2] > 0.999999);
            m_src += b.mass;
            c_src[0] += b.mass * c[0];
            c_src[1] += b.mass * c[1];
            pts.push((b.mass, [c[0], c[1]], b.inertia[2]));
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

/// arm26 simplifications, measured against the source over a 21 x 21 grid of the full joint
/// ranges: (1) rotations about z instead of the tilted source axes (3.4 deg shoulder, 3.6 deg
/// elbow) change lengths by at most 2.9 mm (zero at the default pose); (2) ignoring the elbow
/// wrap cylinder `TRI` (estimated with an infinite-cylinder geodesic, shorter side) shortens the
/// triceps by up to 6.1 mm in deep flexion (no wrap below 1.2 rad of flexion) and BRA by up to
/// 6.7 mm near full extension (none beyond 0.9 rad). The shoulder wrap ellipsoids are not
/// quantified here (see problems/models/SOURCE.md).
#[test]
fn arm26_simplification_errors_are_as_documented() {
    let model = load("arm26");
    let text = read("problems/data/arm26/arm26.osim");
    let src = source("arm26", "arm26.osim", "arm26");
    let cyl = osim::wrap_cylinder(&text, "TRI", "r_humerus");
    let mut worst_tilt: f64 = 0.0;
    let mut worst_wrap: HashMap<String, f64> = HashMap::new();
    let ranges: Vec<[f64; 2]> = model.coordinates().iter().map(|c| c.range).collect();
    for i in 0..=20 {
        for j in 0..=20 {
            let q = [
                ranges[0][0] + (ranges[0][1] - ranges[0][0]) * i as f64 / 20.0,
                ranges[1][0] + (ranges[1][1] - ranges[1][0]) * j as f64 / 20.0,
            ];
            let sq = source_q(&model, &q, &[], &src.osim);
            for (m, mm) in model.muscles().iter().enumerate() {
                let s = src.muscles.iter().find(|s| s.name == mm.name).unwrap();
                let l_src = s.length(&src.osim, &sq);
                worst_tilt = worst_tilt.max((model.muscle_length(m, &q) - l_src).abs());
                if s.params["wrap_objects"].split(';').any(|w| w == "TRI") {
                    // Wrap the segment that crosses the elbow (last humerus point to ulna).
                    let n = s.points.len();
                    let a = src
                        .osim
                        .point(&s.points[n - 2].body, s.points[n - 2].location, &sq);
                    let b = src
                        .osim
                        .point(&s.points[n - 1].body, s.points[n - 1].location, &sq);
                    let extra = osim::cylinder_wrapped_length(&src.osim, &cyl, a, b, &sq)
                        - osim::dist(a, b);
                    let active_expected = if mm.name == "BRA" {
                        q[1] < 0.9
                    } else {
                        q[1] > 1.2
                    };
                    if !active_expected {
                        assert!(extra < 1e-12, "{} wraps at elbow {}", mm.name, q[1]);
                    }
                    let w = worst_wrap.entry(mm.name.clone()).or_insert(0.0);
                    *w = w.max(extra);
                }
            }
        }
    }
    eprintln!("arm26: axis-tilt length error {worst_tilt:.2e} m; TRI wrap: {worst_wrap:?}");
    assert!(worst_tilt < 2.9e-3, "axis tilt error {worst_tilt:e}");
    assert!(
        worst_tilt > 1e-4,
        "the tilt should be visible away from the default pose"
    );
    assert_eq!(worst_wrap.len(), 4);
    for (m, w) in &worst_wrap {
        let bound = if m == "BRA" { 6.7e-3 } else { 6.1e-3 };
        assert!(
            *w < bound && *w > 0.5 * bound,
            "{m}: wrap would add {w:e} m"
        );
    }
}

/// Source moment arm about `coord` by central differences of the source length (step 1e-6 rad;
/// `side` -1 / +1 takes a one-sided difference ending / starting at q).
fn source_arm(
    src: &Source,
    s: &OsimMuscle,
    sq: &HashMap<String, f64>,
    coord: &str,
    side: i32,
) -> f64 {
    let h = 1e-6;
    let at = |dq: f64| {
        let mut x = sq.clone();
        x.insert(coord.to_string(), sq[coord] + dq);
        s.length(&src.osim, &x)
    };
    match side {
        0 => -(at(h) - at(-h)) / (2.0 * h),
        -1 => -(at(0.0) - at(-h)) / h,
        _ => -(at(h) - at(0.0)) / h,
    }
}

/// gait2d iliopsoas: the source's conditional point (active for hip flexion in
/// [-1.5708, 0.785398]) is dropped above 0.785 rad; the shipped path is a degree-7 polynomial
/// fitted to that geometry over the fit range [-0.6, 1.2] rad. Against the source on 361 hip
/// angles over the range (one-sided differences at the switch): length within 0.04 mm; moment
/// arm within 1.3 mm (the source's moment arm jumps by 0.83 mm at the switch, which no smooth
/// path follows) and within 0.7 mm farther than 0.1 rad from it; at 1.2 rad 42.1 mm as the
/// source to 0.5 mm (the old via-point path that kept the point: 1.8 mm). The fit range is the
/// path's valid range (`valid_ranges`).
#[test]
fn gait2d_iliopsoas_follows_the_source_over_the_hip_range() {
    let model = load("gait2d");
    let src = source("gait2d", "2D_gait.osim", "2D_gait");
    let lumbar = gait_lumbar(&model);
    for side in ["r", "l"] {
        let name = format!("iliopsoas_{side}");
        let coord = format!("hip_flexion_{side}");
        let m = model.muscle_index(&name).unwrap();
        let s = src.muscles.iter().find(|s| s.name == name).unwrap();
        let k = model.coordinate_index(&coord).unwrap();
        let switch = s
            .points
            .iter()
            .find_map(|p| match &p.kind {
                osim::PointKind::Conditional(_, r) => Some(r[1]),
                _ => None,
            })
            .unwrap();
        // The source states the switch as 0.785398 rad (about pi / 4).
        assert!(
            (switch - std::f64::consts::FRAC_PI_4).abs() < 1e-6,
            "{switch}"
        );
        assert_eq!(model.muscles()[m].path_kind(), PathKind::Polynomial);
        let valid = model.muscles()[m].valid_ranges();
        assert_eq!(valid.len(), 1);
        assert_eq!((valid[0].coordinate, valid[0].range), (k, [-0.6, 1.2]));
        let (mut le, mut ae, mut ae_far) = (0.0_f64, 0.0_f64, 0.0_f64);
        let mut arms = vec![0.0; model.nq()];
        for i in 0..=360 {
            let mut q = model.default_q();
            q[k] = -0.6 + 1.8 * i as f64 / 360.0;
            let sq = source_q(&model, &q, &[("lumbar", lumbar)], &src.osim);
            let l = model.muscle_moment_arms(m, &q, &mut arms);
            le = le.max((l - s.length(&src.osim, &sq)).abs());
            let d = q[k] - switch;
            // One-sided differences next to the switch (not across it).
            let side = if d.abs() < 1e-5 { d.signum() as i32 } else { 0 };
            let e = (arms[k] - source_arm(&src, s, &sq, &coord, side)).abs();
            ae = ae.max(e);
            if d.abs() > 0.1 {
                ae_far = ae_far.max(e);
            }
        }
        // The jump of the source's moment arm at the switch.
        let mut q = model.default_q();
        q[k] = switch;
        let sq = source_q(&model, &q, &[("lumbar", lumbar)], &src.osim);
        let mut above = sq.clone();
        above.insert(coord.clone(), switch + 2e-6);
        let jump = source_arm(&src, s, &above, &coord, 1) - source_arm(&src, s, &sq, &coord, -1);
        // At 1.2 rad.
        q[k] = 1.2;
        let sq = source_q(&model, &q, &[("lumbar", lumbar)], &src.osim);
        model.muscle_moment_arms(m, &q, &mut arms);
        let r_src = source_arm(&src, s, &sq, &coord, 0);
        eprintln!(
            "{name}: length {:.4} mm, moment arm {:.3} mm ({:.3} mm away from the switch; \
             source jump {:.3} mm); at 1.2 rad {:.2} mm vs source {:.2} mm",
            le * 1e3,
            ae * 1e3,
            ae_far * 1e3,
            jump * 1e3,
            arms[k] * 1e3,
            r_src * 1e3
        );
        assert!(le < 0.04e-3, "{name}: length error {le:e}");
        assert!(ae < 1.3e-3, "{name}: moment-arm error {ae:e}");
        assert!(ae_far < 0.7e-3, "{name}: moment-arm error {ae_far:e}");
        assert!((jump - 0.83e-3).abs() < 0.1e-3, "{name}: jump {jump:e}");
        assert!((r_src - 0.0421).abs() < 0.5e-3, "{r_src}");
        assert!(
            (arms[k] - r_src).abs() < 0.5e-3,
            "{name}: {} vs {r_src}",
            arms[k]
        );
    }
}

/// gait2d's fitted paths carry their fit ranges as valid ranges, and extrapolate badly outside
/// them (why problems keep coordinates inside): vasti's length is off by about 0.1 m at the
/// -2.094 rad knee limit of the model file. `path_range_violation` names the first muscle whose
/// range a pose leaves.
#[test]
fn gait2d_fitted_paths_carry_their_valid_ranges() {
    let model = load("gait2d");
    let src = source("gait2d", "2D_gait.osim", "2D_gait");
    let lumbar = gait_lumbar(&model);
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
    let s = src.muscles.iter().find(|s| s.name == "vasti_r").unwrap();
    let sq = source_q(&model, &q, &[("lumbar", lumbar)], &src.osim);
    let e = (model.muscle_length(m, &q) - s.length(&src.osim, &sq)).abs();
    eprintln!("vasti_r at knee -2.094 rad: length error {:.1} mm", e * 1e3);
    assert!(e > 0.09 && e < 0.11, "{e:e}");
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
