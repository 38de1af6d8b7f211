//! Test-side reference geometry of the OpenSim source models, written independently of the
//! crate: a minimal reader for the .osim elements the arm26 and 2D_gait models use (bodies,
//! Pin/Planar/Weld/Custom joints with offset frames, moving path points with SimmSplines) plus the
//! tidy path-point CSVs, and 3D forward kinematics with rotations about the joints' true axes.
//! Used by the tests (source comparisons) and by the `build_models` example (polynomial fits).
#![allow(dead_code)]

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Repository root (two levels above this crate).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn read(rel: &str) -> String {
    let p = repo_root().join(rel);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display()))
}

// ------------------------------------------------------------------------------------------
// Minimal XML helpers (enough for the elements used here).

/// Text from the first `open` (e.g. `<Body name="pelvis">`) to the following `</tag>`.
pub fn block<'a>(text: &'a str, open: &str, tag: &str) -> Option<&'a str> {
    let start = text.find(open)?;
    let close = format!("</{tag}>");
    let end = text[start..].find(&close)? + start;
    Some(&text[start..end])
}

/// Content of the first `<tag>...</tag>` inside `text`.
pub fn tag<'a>(text: &'a str, name: &str) -> Option<&'a str> {
    let open = format!("<{name}>");
    let close = format!("</{name}>");
    let s = text.find(&open)? + open.len();
    let e = text[s..].find(&close)? + s;
    Some(text[s..e].trim())
}

pub fn numbers(s: &str) -> Vec<f64> {
    s.split_whitespace().map(|t| t.parse().unwrap()).collect()
}

// ------------------------------------------------------------------------------------------
// 3D math.

pub type M3 = [[f64; 3]; 3];
pub type V3 = [f64; 3];

pub fn mat_vec(m: &M3, v: V3) -> V3 {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

pub fn mat_mul(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

pub fn eye() -> M3 {
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
}

/// Rotation by angle `t` about unit axis `a` (Rodrigues).
pub fn axis_angle(a: V3, t: f64) -> M3 {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let (x, y, z) = (a[0] / n, a[1] / n, a[2] / n);
    let (s, c) = t.sin_cos();
    let v = 1.0 - c;
    [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]
}

/// OpenSim body-fixed X-Y-Z rotation (as used by `xyz_body_rotation`).
pub fn body_xyz(r: V3) -> M3 {
    let rx = axis_angle([1.0, 0.0, 0.0], r[0]);
    let ry = axis_angle([0.0, 1.0, 0.0], r[1]);
    let rz = axis_angle([0.0, 0.0, 1.0], r[2]);
    mat_mul(&mat_mul(&rx, &ry), &rz)
}

pub fn dist(a: V3, b: V3) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

// ------------------------------------------------------------------------------------------
// Bodies and joints.

#[derive(Clone, Debug)]
pub struct OsimBody {
    pub mass: f64,
    pub com: V3,
    /// Ixx, Iyy, Izz about the centre of mass.
    pub inertia: V3,
}

#[derive(Clone, Debug)]
pub enum Motion {
    Weld,
    /// Rotation about an axis (unit, in the parent offset frame) by one coordinate.
    Axis(V3, String),
    /// Translation x, y then rotation about z (OpenSim PlanarJoint): tilt, tx, ty.
    Planar(String, String, String),
}

#[derive(Clone, Debug)]
pub struct OsimJoint {
    pub name: String,
    pub parent: String,
    pub child: String,
    /// Parent offset frame translation in the parent body.
    pub parent_offset: V3,
    /// Child offset frame translation in the child body.
    pub child_offset: V3,
    pub motion: Motion,
    /// Coordinate name -> (default, range).
    pub coordinates: Vec<(String, f64, [f64; 2])>,
}

pub struct OsimModel {
    pub bodies: HashMap<String, OsimBody>,
    pub joints: Vec<OsimJoint>,
    pub gravity: V3,
    pub text: String,
}

fn strip_body(path: &str) -> String {
    path.trim().trim_start_matches("/bodyset/").to_string()
}

impl OsimModel {
    pub fn parse(text: &str) -> Self {
        let mut bodies = HashMap::new();
        let mut rest = text;
        while let Some(i) = rest.find("<Body name=\"") {
            let s = &rest[i + 12..];
            let name = &s[..s.find('"').unwrap()];
            let b = block(rest, &format!("<Body name=\"{name}\">"), "Body").unwrap();
            bodies.insert(
                name.to_string(),
                OsimBody {
                    mass: numbers(tag(b, "mass").unwrap())[0],
                    com: numbers(tag(b, "mass_center").unwrap()).try_into().unwrap(),
                    inertia: numbers(tag(b, "inertia").unwrap())[..3].try_into().unwrap(),
                },
            );
            rest = &rest[i + 12..];
        }
        // OpenSim's default gravity when the file gives none.
        let gravity =
            tag(text, "gravity").map_or([0.0, -9.80665, 0.0], |g| numbers(g).try_into().unwrap());
        let jointset = block(text, "<JointSet", "JointSet").unwrap();
        let mut joints = Vec::new();
        for kind in ["PinJoint", "PlanarJoint", "WeldJoint", "CustomJoint"] {
            let mut rest = jointset;
            let open = format!("<{kind} name=\"");
            while let Some(i) = rest.find(&open) {
                let s = &rest[i + open.len()..];
                let name = s[..s.find('"').unwrap()].to_string();
                let b = block(rest, &format!("<{kind} name=\"{name}\">"), kind).unwrap();
                joints.push(parse_joint(kind, &name, b));
                rest = &rest[i + open.len()..];
            }
        }
        // Order joints parent-first.
        let mut ordered: Vec<OsimJoint> = Vec::new();
        while ordered.len() < joints.len() {
            for j in &joints {
                if ordered.iter().any(|o| o.name == j.name) {
                    continue;
                }
                if j.parent == "ground" || ordered.iter().any(|o| o.child == j.parent) {
                    ordered.push(j.clone());
                }
            }
        }
        OsimModel {
            bodies,
            joints: ordered,
            gravity,
            text: text.to_string(),
        }
    }

    pub fn joint(&self, name: &str) -> &OsimJoint {
        self.joints.iter().find(|j| j.name == name).unwrap()
    }

    pub fn joint_of_child(&self, body: &str) -> Option<&OsimJoint> {
        self.joints.iter().find(|j| j.child == body)
    }

    /// All coordinate defaults.
    pub fn default_coordinates(&self) -> HashMap<String, f64> {
        self.joints
            .iter()
            .flat_map(|j| j.coordinates.iter().map(|(n, d, _)| (n.clone(), *d)))
            .collect()
    }

    /// World rotation and origin of a body frame (ground = identity).
    pub fn transform(&self, body: &str, q: &HashMap<String, f64>) -> (M3, V3) {
        if body == "ground" {
            return (eye(), [0.0; 3]);
        }
        let j = self
            .joint_of_child(body)
            .unwrap_or_else(|| panic!("no joint for {body}"));
        let (rp, op) = self.transform(&j.parent, q);
        // Parent offset frame (orientation zero in these models).
        let po = mat_vec(&rp, j.parent_offset);
        let o_j = [op[0] + po[0], op[1] + po[1], op[2] + po[2]];
        let (rm, tm) = match &j.motion {
            Motion::Weld => (eye(), [0.0; 3]),
            Motion::Axis(a, c) => (axis_angle(*a, q[c]), [0.0; 3]),
            Motion::Planar(tilt, tx, ty) => {
                (axis_angle([0.0, 0.0, 1.0], q[tilt]), [q[tx], q[ty], 0.0])
            }
        };
        let r_child_frame = mat_mul(&rp, &rm);
        let t = mat_vec(&rp, tm);
        let o_cf = [o_j[0] + t[0], o_j[1] + t[1], o_j[2] + t[2]];
        // Body origin = child frame origin - R * child_offset.
        let co = mat_vec(&r_child_frame, j.child_offset);
        (
            r_child_frame,
            [o_cf[0] - co[0], o_cf[1] - co[1], o_cf[2] - co[2]],
        )
    }

    pub fn point(&self, body: &str, p: V3, q: &HashMap<String, f64>) -> V3 {
        let (r, o) = self.transform(body, q);
        let v = mat_vec(&r, p);
        [o[0] + v[0], o[1] + v[1], o[2] + v[2]]
    }
}

fn parse_joint(kind: &str, name: &str, b: &str) -> OsimJoint {
    let parent_frame = tag(b, "socket_parent_frame").unwrap();
    let child_frame = tag(b, "socket_child_frame").unwrap();
    let frame = |fname: &str| -> (String, V3) {
        let f = block(
            b,
            &format!("<PhysicalOffsetFrame name=\"{fname}\">"),
            "PhysicalOffsetFrame",
        )
        .unwrap_or_else(|| panic!("joint {name}: no frame {fname}"));
        let orient = numbers(tag(f, "orientation").unwrap());
        assert!(
            orient.iter().all(|&x| x == 0.0),
            "joint {name}: nonzero frame orientation"
        );
        (
            strip_body(tag(f, "socket_parent").unwrap()),
            numbers(tag(f, "translation").unwrap()).try_into().unwrap(),
        )
    };
    let (parent, parent_offset) = frame(parent_frame);
    let (child, child_offset) = frame(child_frame);
    let parent = if parent == "/ground" {
        "ground".to_string()
    } else {
        parent
    };
    let mut coordinates = Vec::new();
    let mut rest = b;
    while let Some(i) = rest.find("<Coordinate name=\"") {
        let s = &rest[i + 18..];
        let cname = s[..s.find('"').unwrap()].to_string();
        let cb = block(
            rest,
            &format!("<Coordinate name=\"{cname}\">"),
            "Coordinate",
        )
        .unwrap();
        let default = tag(cb, "default_value").map_or(0.0, |t| numbers(t)[0]);
        let r = numbers(tag(cb, "range").unwrap());
        coordinates.push((cname, default, [r[0], r[1]]));
        rest = &rest[i + 18..];
    }
    let motion = match kind {
        "WeldJoint" => Motion::Weld,
        "PinJoint" => Motion::Axis([0.0, 0.0, 1.0], coordinates[0].0.clone()),
        "PlanarJoint" => Motion::Planar(
            coordinates[0].0.clone(),
            coordinates[1].0.clone(),
            coordinates[2].0.clone(),
        ),
        "CustomJoint" => {
            let r1 = block(b, "<TransformAxis name=\"rotation1\">", "TransformAxis").unwrap();
            assert_eq!(tag(r1, "coordinates").unwrap(), coordinates[0].0);
            for other in [
                "rotation2",
                "rotation3",
                "translation1",
                "translation2",
                "translation3",
            ] {
                let t = block(
                    b,
                    &format!("<TransformAxis name=\"{other}\">"),
                    "TransformAxis",
                )
                .unwrap();
                assert!(
                    tag(t, "coordinates").unwrap_or("").is_empty(),
                    "{name}: {other} is driven"
                );
            }
            Motion::Axis(
                numbers(tag(r1, "axis").unwrap()).try_into().unwrap(),
                coordinates[0].0.clone(),
            )
        }
        _ => unreachable!(),
    };
    OsimJoint {
        name: name.to_string(),
        parent,
        child,
        parent_offset,
        child_offset,
        motion,
        coordinates,
    }
}

// ------------------------------------------------------------------------------------------
// SimmSpline (the Forsythe-Malcolm-Moler cubic spline, end conditions from cubics through the
// four end points), as used by OpenSim's SimmSpline.

#[derive(Clone, Debug)]
pub struct Spline {
    x: Vec<f64>,
    y: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
}

impl Spline {
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Self {
        let n = x.len();
        assert!(n >= 2 && y.len() == n);
        let (mut b, mut c, mut d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        if n < 3 {
            let t = (y[1] - y[0]) / (x[1] - x[0]);
            b = vec![t; n];
            return Spline { x, y, b, c, d };
        }
        let nm1 = n - 1;
        d[0] = x[1] - x[0];
        c[1] = (y[1] - y[0]) / d[0];
        for i in 1..nm1 {
            d[i] = x[i + 1] - x[i];
            b[i] = 2.0 * (d[i - 1] + d[i]);
            c[i + 1] = (y[i + 1] - y[i]) / d[i];
            c[i] = c[i + 1] - c[i];
        }
        b[0] = -d[0];
        b[nm1] = -d[n - 2];
        c[0] = 0.0;
        c[nm1] = 0.0;
        if n > 3 {
            c[0] = c[2] / (x[3] - x[1]) - c[1] / (x[2] - x[0]);
            c[nm1] = c[n - 2] / (x[nm1] - x[n - 3]) - c[n - 3] / (x[n - 2] - x[n - 4]);
            c[0] = c[0] * d[0] * d[0] / (x[3] - x[0]);
            c[nm1] = -c[nm1] * d[n - 2] * d[n - 2] / (x[nm1] - x[n - 4]);
        }
        for i in 1..n {
            let t = d[i - 1] / b[i - 1];
            b[i] -= t * d[i - 1];
            c[i] -= t * c[i - 1];
        }
        c[nm1] /= b[nm1];
        for i in (0..nm1).rev() {
            c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
        }
        b[nm1] = (y[nm1] - y[n - 2]) / d[n - 2] + d[n - 2] * (c[n - 2] + 2.0 * c[nm1]);
        for i in 0..nm1 {
            b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i]);
            d[i] = (c[i + 1] - c[i]) / d[i];
            c[i] *= 3.0;
        }
        c[nm1] *= 3.0;
        d[nm1] = d[n - 2];
        Spline { x, y, b, c, d }
    }

    pub fn eval(&self, t: f64) -> f64 {
        let n = self.x.len();
        let i = if t <= self.x[0] {
            0
        } else if t >= self.x[n - 1] {
            n - 1
        } else {
            self.x.partition_point(|&xi| xi <= t) - 1
        };
        let dx = t - self.x[i];
        self.y[i] + dx * (self.b[i] + dx * (self.c[i] + dx * self.d[i]))
    }
}

// ------------------------------------------------------------------------------------------
// Muscle paths of the source models.

#[derive(Clone, Debug)]
pub enum PointKind {
    Fixed,
    /// Active when the coordinate is within the range.
    Conditional(String, [f64; 2]),
    /// Location (x, y, z) = scale * spline(coordinate).
    Moving {
        coordinate: String,
        splines: Box<[Spline; 3]>,
        scale: f64,
    },
}

#[derive(Clone, Debug)]
pub struct OsimPoint {
    pub name: String,
    pub body: String,
    pub location: V3,
    pub kind: PointKind,
}

#[derive(Clone, Debug)]
pub struct OsimMuscle {
    pub name: String,
    pub params: HashMap<String, String>,
    pub points: Vec<OsimPoint>,
}

impl OsimMuscle {
    pub fn param(&self, key: &str) -> f64 {
        self.params[key].parse().unwrap()
    }

    /// Straight-line path length through the active points (wrapping ignored).
    pub fn length(&self, model: &OsimModel, q: &HashMap<String, f64>) -> f64 {
        let mut prev: Option<V3> = None;
        let mut l = 0.0;
        for p in &self.points {
            let loc = match &p.kind {
                PointKind::Fixed => p.location,
                PointKind::Conditional(c, r) => {
                    let v = q[c];
                    if v < r[0] || v > r[1] {
                        continue;
                    }
                    p.location
                }
                PointKind::Moving {
                    coordinate,
                    splines,
                    scale,
                } => {
                    let v = q[coordinate];
                    [
                        scale * splines[0].eval(v),
                        scale * splines[1].eval(v),
                        scale * splines[2].eval(v),
                    ]
                }
            };
            let w = model.point(&p.body, loc, q);
            if let Some(a) = prev {
                l += dist(a, w);
            }
            prev = Some(w);
        }
        l
    }

    pub fn has_moving_or_conditional(&self) -> bool {
        self.points
            .iter()
            .any(|p| !matches!(p.kind, PointKind::Fixed))
    }
}

fn csv_rows(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

/// Muscles from the tidy CSVs, with moving-point splines read from the .osim text.
pub fn muscles(muscles_csv: &str, points_csv: &str, osim_text: &str) -> Vec<OsimMuscle> {
    let (mh, mrows) = csv_rows(muscles_csv);
    let (ph, prows) = csv_rows(points_csv);
    let col = |h: &[String], name: &str| h.iter().position(|x| x == name).unwrap();
    let mut out = Vec::new();
    for r in &mrows {
        let name = r[0].clone();
        let params: HashMap<String, String> = mh.iter().cloned().zip(r.iter().cloned()).collect();
        let mut points: Vec<(usize, OsimPoint)> = Vec::new();
        for p in prows.iter().filter(|p| p[0] == name) {
            let idx: usize = p[col(&ph, "point_index")].parse().unwrap();
            let pname = p[col(&ph, "point_name")].clone();
            let class = p[col(&ph, "point_class")].as_str();
            let body = strip_body(&p[col(&ph, "parent_frame")]);
            let num = |k: &str| p[col(&ph, k)].parse::<f64>().unwrap_or(0.0);
            let location = [num("x_m"), num("y_m"), num("z_m")];
            let kind = match class {
                "PathPoint" => PointKind::Fixed,
                "ConditionalPathPoint" => {
                    let c = p[col(&ph, "coordinate")]
                        .rsplit('/')
                        .next()
                        .unwrap()
                        .to_string();
                    let r = numbers(&p[col(&ph, "active_range_rad")]);
                    PointKind::Conditional(c, [r[0], r[1]])
                }
                "MovingPathPoint" => moving_point(osim_text, &pname),
                other => panic!("unknown point class {other}"),
            };
            points.push((
                idx,
                OsimPoint {
                    name: pname,
                    body,
                    location,
                    kind,
                },
            ));
        }
        points.sort_by_key(|p| p.0);
        out.push(OsimMuscle {
            name,
            params,
            points: points.into_iter().map(|p| p.1).collect(),
        });
    }
    out
}

fn moving_point(osim: &str, name: &str) -> PointKind {
    let b = block(
        osim,
        &format!("<MovingPathPoint name=\"{name}\">"),
        "MovingPathPoint",
    )
    .unwrap();
    let mut coordinate = String::new();
    let mut scale = 1.0;
    let splines: Vec<Spline> = ["x", "y", "z"]
        .iter()
        .map(|a| {
            let lb = block(b, &format!("<{a}_location>"), &format!("{a}_location")).unwrap();
            let sp = block(lb, "<SimmSpline>", "SimmSpline").unwrap();
            scale = tag(lb, "scale").map_or(1.0, |s| numbers(s)[0]);
            let c = tag(b, &format!("socket_{a}_coordinate")).unwrap();
            coordinate = c.rsplit('/').next().unwrap().to_string();
            Spline::new(
                numbers(tag(sp, "x").unwrap()),
                numbers(tag(sp, "y").unwrap()),
            )
        })
        .collect();
    PointKind::Moving {
        coordinate,
        splines: Box::new(splines.try_into().unwrap()),
        scale,
    }
}

/// Cylinder wrap object (for the arm26 error estimate).
#[derive(Clone, Debug)]
pub struct Cylinder {
    pub body: String,
    pub rotation: M3,
    pub translation: V3,
    pub radius: f64,
}

pub fn wrap_cylinder(osim: &str, name: &str, body: &str) -> Cylinder {
    let b = block(
        osim,
        &format!("<WrapCylinder name=\"{name}\">"),
        "WrapCylinder",
    )
    .unwrap();
    Cylinder {
        body: body.to_string(),
        rotation: body_xyz(
            numbers(tag(b, "xyz_body_rotation").unwrap())
                .try_into()
                .unwrap(),
        ),
        translation: numbers(tag(b, "translation").unwrap()).try_into().unwrap(),
        radius: numbers(tag(b, "radius").unwrap())[0],
    }
}

#[derive(Clone, Debug)]
pub struct Ellipsoid {
    pub body: String,
    pub rotation: M3,
    pub translation: V3,
    pub dimensions: V3,
}

pub fn wrap_ellipsoid(osim: &str, name: &str, body: &str) -> Ellipsoid {
    let b = block(
        osim,
        &format!("<WrapEllipsoid name=\"{name}\">"),
        "WrapEllipsoid",
    )
    .unwrap();
    Ellipsoid {
        body: body.to_string(),
        rotation: body_xyz(
            numbers(tag(b, "xyz_body_rotation").unwrap())
                .try_into()
                .unwrap(),
        ),
        translation: numbers(tag(b, "translation").unwrap()).try_into().unwrap(),
        dimensions: numbers(tag(b, "dimensions").unwrap()).try_into().unwrap(),
    }
}

/// Expresses world point `w` in a wrap object's local frame.
fn to_local(
    model: &OsimModel,
    body: &str,
    rot: &M3,
    trans: V3,
    w: V3,
    q: &HashMap<String, f64>,
) -> V3 {
    let (r, o) = model.transform(body, q);
    let d = [w[0] - o[0], w[1] - o[1], w[2] - o[2]];
    // body coordinates
    let pb = [
        r[0][0] * d[0] + r[1][0] * d[1] + r[2][0] * d[2],
        r[0][1] * d[0] + r[1][1] * d[1] + r[2][1] * d[2],
        r[0][2] * d[0] + r[1][2] * d[1] + r[2][2] * d[2],
    ];
    let e = [pb[0] - trans[0], pb[1] - trans[1], pb[2] - trans[2]];
    [
        rot[0][0] * e[0] + rot[1][0] * e[1] + rot[2][0] * e[2],
        rot[0][1] * e[0] + rot[1][1] * e[1] + rot[2][1] * e[2],
        rot[0][2] * e[0] + rot[1][2] * e[1] + rot[2][2] * e[2],
    ]
}

/// Length of the shortest path from world points a to b around an infinite cylinder (the
/// geodesic unrolls to a straight line: sqrt(L_perp^2 + dz^2)), or the straight distance when
/// the straight segment misses the cylinder. Either side is allowed (quadrant "all"); the shorter
/// wrap is taken.
pub fn cylinder_wrapped_length(
    model: &OsimModel,
    c: &Cylinder,
    a: V3,
    b: V3,
    q: &HashMap<String, f64>,
) -> f64 {
    let pa = to_local(model, &c.body, &c.rotation, c.translation, a, q);
    let pb = to_local(model, &c.body, &c.rotation, c.translation, b, q);
    let r = c.radius;
    let (ax, ay, bx, by) = (pa[0], pa[1], pb[0], pb[1]);
    // Does the 2D segment cross the circle?
    let (dx, dy) = (bx - ax, by - ay);
    let len2 = dx * dx + dy * dy;
    let t = (-(ax * dx + ay * dy) / len2).clamp(0.0, 1.0);
    let (cx, cy) = (ax + t * dx, ay + t * dy);
    if (cx * cx + cy * cy).sqrt() >= r
        || (ax * ax + ay * ay).sqrt() <= r
        || (bx * bx + by * by).sqrt() <= r
    {
        return dist(a, b);
    }
    let da = (ax * ax + ay * ay).sqrt();
    let db = (bx * bx + by * by).sqrt();
    let ta = (da * da - r * r).sqrt();
    let tb = (db * db - r * r).sqrt();
    let phi_a = ay.atan2(ax);
    let phi_b = by.atan2(bx);
    let alpha_a = (r / da).acos();
    let alpha_b = (r / db).acos();
    let mut best = f64::INFINITY;
    for s in [1.0, -1.0] {
        // Tangent point angles on the chosen side, then the arc between them.
        let ua = phi_a + s * alpha_a;
        let ub = phi_b - s * alpha_b;
        let mut arc = s * (ub - ua);
        while arc < 0.0 {
            arc += 2.0 * std::f64::consts::PI;
        }
        while arc > 2.0 * std::f64::consts::PI {
            arc -= 2.0 * std::f64::consts::PI;
        }
        let lperp = ta + r * arc + tb;
        let l = (lperp * lperp + (pb[2] - pa[2]).powi(2)).sqrt();
        best = best.min(l);
    }
    best
}

/// True if the straight segment a-b passes inside the ellipsoid.
pub fn segment_hits_ellipsoid(
    model: &OsimModel,
    e: &Ellipsoid,
    a: V3,
    b: V3,
    q: &HashMap<String, f64>,
) -> bool {
    let pa = to_local(model, &e.body, &e.rotation, e.translation, a, q);
    let pb = to_local(model, &e.body, &e.rotation, e.translation, b, q);
    (0..=200).any(|i| {
        let t = i as f64 / 200.0;
        let p: Vec<f64> = (0..3).map(|k| pa[k] + t * (pb[k] - pa[k])).collect();
        (0..3)
            .map(|k| (p[k] / e.dimensions[k]).powi(2))
            .sum::<f64>()
            < 1.0
    })
}
