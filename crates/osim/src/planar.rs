//! From the 3D source to a planar Hilltop model: which coordinates stay, joint types, merged
//! bodies, muscle paths (via points or fitted polynomials), contacts and actuators, and the
//! sizes of every approximation, measured against the source's own 3D kinematics.

use hilltop_body::fit::{FitSettings, fit_polynomial_path};
use hilltop_body::{
    ActuatorDesc, BodyDesc, ContactDesc, CoordinateDesc, GROUND, JointDesc, JointType, Model,
    ModelDescription, MuscleDesc, PathDesc, PathPointDesc, SourceCoordinate, SourceDesc,
};

use crate::error::OsimError;
use crate::kin::{Iso, V3, angle_between, mm, mv, norm, rot, sub, tr};
use crate::read::{PointKind, SMuscle, Source};
use crate::{
    Approximation, Import, ImportReport, ImportSettings, PathReport, Plane, Warning, WarningKind,
};

/// Values below this are exact up to rounding \[m or rad\].
const EXACT: f64 = 1e-9;
/// Stand-in for an absent range.
const NO_RANGE: f64 = 1e19;

impl Source {
    /// All coordinate values with couplers applied (`q` holds every source coordinate).
    pub fn couple(&self, q: &mut [f64]) {
        for _ in 0..3 {
            for (i, c) in self.coords.iter().enumerate() {
                if let Some((ind, f)) = &c.coupled {
                    q[i] = f.eval(q[*ind]);
                }
            }
        }
    }

    /// Joint transform F -> M.
    pub fn joint_motion(&self, j: usize, q: &[f64]) -> Iso {
        let mut r = crate::kin::EYE;
        let mut p = [0.0; 3];
        for a in &self.joints[j].axes {
            let v = a.func.eval(a.coord.map_or(0.0, |c| q[c]));
            if a.rotation {
                r = mm(&r, &rot(a.axis, v));
            } else {
                let n = norm(a.axis);
                if n > 0.0 {
                    for (pk, ak) in p.iter_mut().zip(a.axis) {
                        *pk += v * ak / n;
                    }
                }
            }
        }
        Iso { r, p }
    }

    /// World poses of all bodies (index = body index; the last entry is ground).
    pub fn poses(&self, q: &[f64]) -> Vec<Iso> {
        let nb = self.bodies.len();
        let mut out = vec![Iso::IDENTITY; nb + 1];
        for (j, jd) in self.joints.iter().enumerate() {
            let parent = self.body_index(&jd.parent);
            let child = self.body_index(&jd.child);
            out[child] = out[parent]
                .then(&jd.x_pf)
                .then(&self.joint_motion(j, q))
                .then(&jd.x_cm.inv());
        }
        out
    }

    /// Body index; ground (or an unknown name, which the reader rules out) is the last.
    pub fn body_index(&self, name: &str) -> usize {
        self.bodies
            .iter()
            .position(|b| b.name == name)
            .unwrap_or(self.bodies.len())
    }

    /// 3D straight-line length through the active points (wrapping ignored).
    pub fn path_length(&self, m: &SMuscle, q: &[f64]) -> f64 {
        let poses = self.poses(q);
        self.active_points(m, q, &poses)
            .windows(2)
            .map(|w| norm(sub(w[1], w[0])))
            .sum()
    }

    /// World positions of the active path points at `q` (`poses` = [`Source::poses`]).
    pub fn active_points(&self, m: &SMuscle, q: &[f64], poses: &[Iso]) -> Vec<V3> {
        let mut out = Vec::with_capacity(m.points.len());
        for p in &m.points {
            let loc = match &p.kind {
                PointKind::Fixed => p.location,
                PointKind::Conditional { coord, range } => {
                    if q[*coord] < range[0] || q[*coord] > range[1] {
                        continue;
                    }
                    p.location
                }
                PointKind::Moving(comps) => {
                    let mut loc = p.location;
                    for (k, c) in comps.iter().enumerate() {
                        if let Some((ci, f)) = c {
                            loc[k] = f.eval(q[*ci]);
                        }
                    }
                    loc
                }
            };
            out.push(poses[self.body_index(&p.body)].apply(loc));
        }
        out
    }
}

/// One planar body: a group of source bodies moving rigidly together.
struct Group {
    name: String,
    /// Pose of the group frame at the default pose.
    frame0: Iso,
}

/// Builds the planar model.
pub fn build(
    src: &Source,
    settings: &ImportSettings,
    file: &str,
    sha256: &str,
) -> Result<Import, OsimError> {
    let mut rep = ImportReport {
        warnings: src.warnings.clone(),
        ..Default::default()
    };
    for a in &src.approximations {
        rep.approximations.push(Approximation {
            subject: "function".into(),
            message: a.clone(),
            size: 0.0,
        });
    }
    let nc = src.coords.len();
    // Default pose with locks.
    let mut q0: Vec<f64> = src.coords.iter().map(|c| c.default).collect();
    for (name, v) in &settings.lock {
        let i = src
            .coord_index(name)
            .ok_or_else(|| OsimError::Settings(format!("lock: no coordinate `{name}`")))?;
        q0[i] = *v;
    }
    src.couple(&mut q0);
    for name in settings.ranges.keys() {
        if src.coord_index(name).is_none() {
            return Err(OsimError::Settings(format!(
                "range: no coordinate `{name}`"
            )));
        }
    }
    let kept = choose_kept(src, settings)?;
    for (c, &k) in kept.iter().enumerate() {
        if k && settings.lock.contains_key(&src.coords[c].name) {
            return Err(OsimError::Settings(format!(
                "`{}` is both kept and locked",
                src.coords[c].name
            )));
        }
    }
    let range_of = |c: usize| -> [f64; 2] {
        settings
            .ranges
            .get(&src.coords[c].name)
            .copied()
            .unwrap_or(src.coords[c].range)
    };
    let poses0 = src.poses(&q0);

    // Joints and groups.
    let nb = src.bodies.len();
    let mut group_of = vec![usize::MAX; nb + 1];
    let mut groups: Vec<Group> = vec![Group {
        name: GROUND.into(),
        frame0: Iso::IDENTITY,
    }];
    group_of[nb] = 0;
    let mut joints: Vec<JointDesc> = Vec::new();
    let mut approx = Vec::new();
    let deg = |x: f64| x.to_degrees();
    for (ji, j) in src.joints.iter().enumerate() {
        let parent = src.body_index(&j.parent);
        let child = src.body_index(&j.child);
        let own: Vec<usize> = j.coords.iter().copied().filter(|&c| kept[c]).collect();
        // Axes following a kept coordinate other than through the identity: frozen couplings.
        for (k, a) in j.axes.iter().enumerate() {
            let Some(c) = a.coord else { continue };
            let ind = src.coords[c].coupled.as_ref().map_or(c, |(i, _)| *i);
            let natural = kept[c] && a.func.is_identity();
            if natural || !kept[ind] || a.func.is_constant() {
                continue;
            }
            let r = range_of(ind);
            let mut q = q0.clone();
            let mut worst: f64 = 0.0;
            for s in 0..=40 {
                q[ind] = clamp_range(r, s as f64 / 40.0, q0[ind]);
                src.couple(&mut q);
                worst = worst.max((a.func.eval(q[c]) - a.func.eval(q0[c])).abs());
            }
            let unit = if a.rotation { "rad" } else { "m" };
            approx.push(Approximation {
                subject: format!("joint {}", j.name),
                message: format!(
                    "{} axis {} follows `{}` through a function; frozen at the default pose \
                     (changes by up to {worst:.3e} {unit} over [{:.4}, {:.4}])",
                    if a.rotation {
                        "rotation"
                    } else {
                        "translation"
                    },
                    k + 1,
                    src.coords[ind].name,
                    r[0],
                    r[1]
                ),
                size: worst,
            });
        }
        if own.is_empty() {
            group_of[child] = group_of[parent];
            continue;
        }
        let natural: Vec<usize> = own
            .iter()
            .map(|&c| {
                j.axes
                    .iter()
                    .position(|a| a.coord == Some(c) && a.func.is_identity())
                    .ok_or_else(|| {
                        OsimError::Planar(format!(
                            "coordinate `{}` of joint `{}` drives its axis through a function; a \
                             kept coordinate needs an axis with the identity function",
                            src.coords[c].name, j.name
                        ))
                    })
            })
            .collect::<Result<_, _>>()?;
        let rots: Vec<usize> = natural
            .iter()
            .copied()
            .filter(|&k| j.axes[k].rotation)
            .collect();
        let trans: Vec<usize> = natural
            .iter()
            .copied()
            .filter(|&k| !j.axes[k].rotation)
            .collect();
        let x_f = poses0[parent].then(&j.x_pf);
        // Rotations before index k (at q0), translations other than `skip` (at q0).
        let rot_before = |k: usize| -> Iso {
            let mut r = crate::kin::EYE;
            for a in j.axes[..k].iter().filter(|a| a.rotation) {
                r = mm(
                    &r,
                    &rot(a.axis, a.func.eval(a.coord.map_or(0.0, |c| q0[c]))),
                );
            }
            Iso::rotation(r)
        };
        let trans_except = |skip: &[usize]| -> V3 {
            let mut p = [0.0; 3];
            for (k, a) in j.axes.iter().enumerate() {
                if a.rotation || skip.contains(&k) {
                    continue;
                }
                let v = a.func.eval(a.coord.map_or(0.0, |c| q0[c]));
                let n = norm(a.axis);
                for (pd, ad) in p.iter_mut().zip(a.axis) {
                    *pd += v * ad / n;
                }
            }
            p
        };
        let coord_desc = |k: usize| -> CoordinateDesc {
            let c = j.axes[k].coord.unwrap_or(0);
            let r = range_of(c);
            CoordinateDesc {
                name: src.coords[c].name.clone(),
                opensim_path: Some(format!(
                    "/jointset/{}/{}",
                    src.joints[src.coords[c].joint].name, src.coords[c].name
                )),
                default: q0[c],
                range: (r[0] > -NO_RANGE && r[1] < NO_RANGE).then_some(r),
                speed_range: None,
            }
        };
        let z = [0.0, 0.0, 1.0];
        let (kind, axis2d, j_world, frame0, coords) = match (rots.len(), trans.len()) {
            (1, 0) => {
                let k = rots[0];
                let tilt = angle_between(j.axes[k].axis, z);
                if tilt > EXACT {
                    approx.push(Approximation {
                        subject: format!("joint {}", j.name),
                        message: format!(
                            "rotation axis tilted {:.2} deg from the plane normal; rotation taken about z",
                            deg(tilt)
                        ),
                        size: tilt,
                    });
                }
                let jw = x_f
                    .then(&Iso::trans(trans_except(&[])))
                    .then(&rot_before(k));
                let c = j.axes[k].coord.unwrap_or(0);
                let f0 = jw.then(&Iso::rotation(rot(z, q0[c])));
                (JointType::Revolute, None, jw, f0, vec![coord_desc(k)])
            }
            (0, 1) => {
                let k = trans[0];
                let a = j.axes[k].axis;
                let n = norm(a);
                let out = (a[2] / n).abs().asin();
                if out > EXACT {
                    approx.push(Approximation {
                        subject: format!("joint {}", j.name),
                        message: format!(
                            "slider axis {:.2} deg out of the plane; its in-plane part is used",
                            deg(out)
                        ),
                        size: out,
                    });
                }
                let jw = x_f.then(&Iso::trans(trans_except(&[k])));
                let c = j.axes[k].coord.unwrap_or(0);
                let n2 = (a[0] * a[0] + a[1] * a[1]).sqrt();
                if n2 < 1e-9 {
                    return Err(OsimError::Planar(format!(
                        "joint `{}` slides along z, perpendicular to the plane",
                        j.name
                    )));
                }
                let ax = [a[0] / n2, a[1] / n2];
                // Remaining rotations (at q0) are fixed in the child frame.
                let f0 = jw.then(&Iso::trans([ax[0] * q0[c], ax[1] * q0[c], 0.0]));
                (JointType::Prismatic, Some(ax), jw, f0, vec![coord_desc(k)])
            }
            (1, 2) => {
                let (kr, kx, ky) = (rots[0], trans[0], trans[1]);
                let ex = angle_between(j.axes[kx].axis, [1.0, 0.0, 0.0]);
                let ey = angle_between(j.axes[ky].axis, [0.0, 1.0, 0.0]);
                let ez = angle_between(j.axes[kr].axis, z);
                let pre = rot_before(kr);
                let pre_angle = angle_between(mv(&pre.r, [1.0, 0.0, 0.0]), [1.0, 0.0, 0.0])
                    .max(angle_between(mv(&pre.r, z), z));
                let worst = ex.max(ey).max(ez).max(pre_angle);
                if worst > EXACT {
                    approx.push(Approximation {
                        subject: format!("joint {}", j.name),
                        message: format!(
                            "planar joint axes deviate up to {:.2} deg from x, y translation and z rotation",
                            deg(worst)
                        ),
                        size: worst,
                    });
                }
                let jw = x_f.then(&Iso::trans(trans_except(&[kx, ky])));
                let (cx, cy, cr) = (
                    j.axes[kx].coord.unwrap_or(0),
                    j.axes[ky].coord.unwrap_or(0),
                    j.axes[kr].coord.unwrap_or(0),
                );
                let f0 = jw
                    .then(&Iso::trans([q0[cx], q0[cy], 0.0]))
                    .then(&Iso::rotation(rot(z, q0[cr])));
                (
                    JointType::Planar,
                    None,
                    jw,
                    f0,
                    vec![coord_desc(kx), coord_desc(ky), coord_desc(kr)],
                )
            }
            _ => {
                let names: Vec<&str> = own.iter().map(|&c| src.coords[c].name.as_str()).collect();
                return Err(OsimError::Planar(format!(
                    "joint `{}` keeps coordinates [{}]: a planar joint has one rotation about z, \
                     one translation, or x and y translations with a rotation (keep fewer with --keep)",
                    j.name,
                    names.join(", ")
                )));
            }
        };
        let pg = group_of[parent];
        let rel = groups[pg].frame0.inv().then(&j_world);
        let tilt = rel.tilt();
        if tilt > EXACT {
            approx.push(Approximation {
                subject: format!("joint {}", j.name),
                message: format!(
                    "joint frame tilted {:.2} deg out of the parent's plane; projected",
                    deg(tilt)
                ),
                size: tilt,
            });
        }
        let gname = j.child.clone();
        group_of[child] = groups.len();
        groups.push(Group {
            name: gname.clone(),
            frame0,
        });
        joints.push(JointDesc {
            name: j.name.clone(),
            kind,
            parent: groups[pg].name.clone(),
            child: gname,
            location: [rel.p[0], rel.p[1]],
            z_offset: rel.p[2],
            orientation: rel.planar_angle(),
            axis: axis2d,
            coordinates: coords,
        });
        let _ = ji;
    }
    // Source bodies relative to their group frames.
    let rel: Vec<Iso> = (0..=nb)
        .map(|b| groups[group_of[b]].frame0.inv().then(&poses0[b]))
        .collect();
    // Mass properties per group.
    let mut bodies: Vec<BodyDesc> = Vec::new();
    for (g, grp) in groups.iter().enumerate().skip(1) {
        let members: Vec<usize> = (0..nb).filter(|&b| group_of[b] == g).collect();
        let mut m = 0.0;
        let mut c = [0.0; 2];
        let mut parts = Vec::new();
        for &b in &members {
            let sb = &src.bodies[b];
            let cw = rel[b].apply(sb.com);
            let i = sb.inertia;
            let full = [[i[0], i[3], i[4]], [i[3], i[1], i[5]], [i[4], i[5], i[2]]];
            let ig = mm(&mm(&rel[b].r, &full), &tr(&rel[b].r));
            m += sb.mass;
            c[0] += sb.mass * cw[0];
            c[1] += sb.mass * cw[1];
            parts.push((sb.mass, cw, ig[2][2]));
        }
        if m > 0.0 {
            c = [c[0] / m, c[1] / m];
        }
        let izz: f64 = parts
            .iter()
            .map(|(mi, cw, iz)| iz + mi * ((cw[0] - c[0]).powi(2) + (cw[1] - c[1]).powi(2)))
            .sum();
        if members.len() > 1 {
            let names: Vec<&str> = members
                .iter()
                .map(|&b| src.bodies[b].name.as_str())
                .collect();
            approx.push(Approximation {
                subject: format!("body {}", grp.name),
                message: format!(
                    "merges {} (rigidly joined at the default pose)",
                    names.join(" + ")
                ),
                size: 0.0,
            });
        }
        bodies.push(BodyDesc {
            name: grp.name.clone(),
            mass: m,
            com: c,
            inertia: izz,
        });
    }
    let grounded: Vec<&str> = (0..nb)
        .filter(|&b| group_of[b] == 0 && src.bodies[b].mass > 0.0)
        .map(|b| src.bodies[b].name.as_str())
        .collect();
    if !grounded.is_empty() {
        approx.push(Approximation {
            subject: "ground".into(),
            message: format!(
                "bodies fixed to ground (no kept coordinate between): {} (their mass does not move)",
                grounded.join(", ")
            ),
            size: 0.0,
        });
    }
    let mut desc = ModelDescription {
        name: settings.name.clone().unwrap_or_else(|| src.name.clone()),
        gravity: [src.gravity[0], src.gravity[1]],
        bodies,
        joints,
        ..Default::default()
    };
    if src.gravity[2] != 0.0 {
        approx.push(Approximation {
            subject: "gravity".into(),
            message: format!("out-of-plane component {} m/s² dropped", src.gravity[2]),
            size: src.gravity[2].abs(),
        });
    }
    // Hilltop coordinate index of each kept source coordinate.
    let skeleton = Model::new(desc.clone())?;
    let hq: Vec<Option<usize>> = src
        .coords
        .iter()
        .map(|c| skeleton.coordinate_index(&c.name))
        .collect();
    let to_source = |q: &[f64]| -> Vec<f64> {
        let mut s = q0.clone();
        for (i, h) in hq.iter().enumerate() {
            if let Some(h) = h {
                s[i] = q[*h];
            }
        }
        src.couple(&mut s);
        s
    };
    // Planar world position of a source body point.
    let planar_point = |model: &Model, q: &[f64], b: usize, p: V3| -> V3 {
        let local = rel[b].apply(p);
        let g = group_of[b];
        if g == 0 {
            return local;
        }
        let bi = model.body_index(&groups[g].name).unwrap_or(0);
        let xy = model.point_position(q, bi, [local[0], local[1]]);
        [xy[0], xy[1], model.bodies()[bi].z + local[2]]
    };
    // Kinematics check of every body over random poses in the ranges.
    let ranges: Vec<[f64; 2]> = skeleton
        .coordinates()
        .iter()
        .map(|c| {
            if c.range[0].is_finite() && c.range[1].is_finite() {
                c.range
            } else {
                [c.default - 1.0, c.default + 1.0]
            }
        })
        .collect();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut body_err = vec![0.0_f64; nb];
    for _ in 0..200 {
        let q: Vec<f64> = ranges.iter().map(|r| rng.range(*r)).collect();
        let sq = to_source(&q);
        let poses = src.poses(&sq);
        for (b, err) in body_err.iter_mut().enumerate() {
            for p in [
                [0.0, 0.0, 0.0],
                [0.1, 0.0, 0.0],
                [0.0, 0.1, 0.0],
                src.bodies[b].com,
            ] {
                let e = norm(sub(poses[b].apply(p), planar_point(&skeleton, &q, b, p)));
                *err = err.max(e);
            }
        }
    }
    for (b, e) in body_err.iter().enumerate() {
        if *e > EXACT {
            approx.push(Approximation {
                subject: format!("body {}", src.bodies[b].name),
                message: format!(
                    "planar kinematics differ from the source by up to {:.2} mm (points within \
                     0.1 m of the body origin, 200 random poses in the coordinate ranges)",
                    e * 1e3
                ),
                size: *e,
            });
        }
    }

    // Muscles.
    let mut via_candidates: Vec<(usize, Vec<usize>, Option<String>)> = Vec::new();
    let mut rigid = Vec::new();
    for (mi, m) in src.muscles.iter().enumerate() {
        let deps: Vec<usize> = (0..skeleton.nq())
            .filter(|&h| {
                let base = src.path_length(m, &to_source(&skeleton.default_q()));
                (0..=4).any(|s| {
                    let mut q = skeleton.default_q();
                    q[h] = ranges[h][0] + (ranges[h][1] - ranges[h][0]) * s as f64 / 4.0;
                    (src.path_length(m, &to_source(&q)) - base).abs() > 1e-12
                })
            })
            .collect();
        if deps.is_empty() {
            rep.warnings.push(Warning {
                kind: WarningKind::NotImported,
                at: m.at.clone(),
                message: format!(
                    "muscle `{}` crosses no kept coordinate (constant length): not imported",
                    m.name
                ),
            });
            continue;
        }
        if m.rigid_tendon {
            rigid.push(m.name.clone());
        }
        if !m.wraps.is_empty() {
            let w: Vec<String> = m
                .wraps
                .iter()
                .map(|w| {
                    format!(
                        "{} ({})",
                        w,
                        src.wraps.get(w).map_or("?", |x| x.kind.as_str())
                    )
                })
                .collect();
            // Size estimate for cylinders: the shorter geodesic around the infinite cylinder
            // for every segment the straight path cuts through it, over the coordinates' grid.
            let mut est = Vec::new();
            for wn in &m.wraps {
                let Some(wr) = src.wraps.get(wn) else {
                    continue;
                };
                let (Some(r), true) = (wr.radius, wr.kind == "WrapCylinder") else {
                    continue;
                };
                let dep_ranges: Vec<[f64; 2]> = deps.iter().map(|&h| ranges[h]).collect();
                let mut worst: f64 = 0.0;
                for x in grid(&dep_ranges, grid_size(deps.len()).min(21)) {
                    let mut q = skeleton.default_q();
                    for (k, &h) in deps.iter().enumerate() {
                        q[h] = x[k];
                    }
                    let sq = to_source(&q);
                    let poses = src.poses(&sq);
                    let frame = poses[src.body_index(&wr.body)].then(&wr.frame).inv();
                    let pts = src.active_points(m, &sq, &poses);
                    for seg in pts.windows(2) {
                        let extra = cylinder_extra(frame.apply(seg[0]), frame.apply(seg[1]), r);
                        worst = worst.max(extra);
                    }
                }
                est.push(format!("{wn} up to {:.1} mm", worst * 1e3));
                approx.push(Approximation {
                    subject: format!("muscle {}", m.name),
                    message: format!(
                        "wrap cylinder {wn} not modelled: wrapping would lengthen the path by up \
                         to {:.2} mm (infinite-cylinder geodesic, shorter side, estimate)",
                        worst * 1e3
                    ),
                    size: worst,
                });
            }
            let sizes = if est.is_empty() {
                "the effect is not quantified".to_string()
            } else {
                format!("estimated: {}; other types not quantified", est.join(", "))
            };
            rep.warnings.push(Warning {
                kind: WarningKind::Approximated,
                at: m.at.clone(),
                message: format!(
                    "muscle `{}`: wrap object(s) {} not modelled: straight segments between path \
                     points ({sizes})",
                    m.name,
                    w.join(", ")
                ),
            });
        }
        // Via points are possible if every point is fixed over the model's ranges.
        let mut reason = None;
        for p in &m.points {
            match &p.kind {
                PointKind::Fixed => {}
                PointKind::Moving(_) => {
                    reason = Some(format!("moving path point {}", p.name));
                }
                PointKind::Conditional { coord, range } => {
                    let r = match hq[*coord] {
                        Some(_) => range_of(*coord),
                        None => [q0[*coord], q0[*coord]],
                    };
                    let always = range[0] <= r[0] && r[1] <= range[1];
                    let never = r[1] < range[0] || r[0] > range[1];
                    if !always && !never {
                        reason = Some(format!(
                            "conditional path point {} (active for {} in [{:.4}, {:.4}], range \
                             [{:.4}, {:.4}])",
                            p.name, src.coords[*coord].name, range[0], range[1], r[0], r[1]
                        ));
                    }
                }
            }
        }
        via_candidates.push((mi, deps, reason));
    }
    if !rigid.is_empty() {
        approx.push(Approximation {
            subject: "muscles".into(),
            message: format!(
                "{} muscle(s) have a rigid tendon in the source (ignore_tendon_compliance): \
                 Hilltop's tendon is compliant ({})",
                rigid.len(),
                abbreviate(&rigid)
            ),
            size: 0.0,
        });
    }
    let via_points = |m: &SMuscle| -> Vec<PathPointDesc> {
        let mut pts = Vec::new();
        for p in &m.points {
            if let PointKind::Conditional { coord, range } = &p.kind {
                let v = match hq[*coord] {
                    Some(_) => range_of(*coord)[0],
                    None => q0[*coord],
                };
                if v < range[0] || v > range[1] {
                    continue;
                }
            }
            let b = src.body_index(&p.body);
            let l = rel[b].apply(p.location);
            pts.push(PathPointDesc {
                body: groups[group_of[b]].name.clone(),
                location: [l[0], l[1]],
                z: l[2],
            });
        }
        pts
    };
    // First pass: via points for every candidate without a reason, measured.
    let mut trial = desc.clone();
    for (mi, _, reason) in &via_candidates {
        if reason.is_none() {
            trial.muscles.push(muscle_desc(
                &src.muscles[*mi],
                PathDesc::ViaPoints {
                    points: via_points(&src.muscles[*mi]),
                },
            ));
        }
    }
    let trial_model = Model::new(trial)?;
    let mut muscles = Vec::new();
    for (mi, deps, reason) in via_candidates {
        let m = &src.muscles[mi];
        let dep_names: Vec<String> = deps
            .iter()
            .map(|&h| skeleton.coordinates()[h].name.clone())
            .collect();
        let dep_ranges: Vec<[f64; 2]> = deps.iter().map(|&h| ranges[h]).collect();
        let source_length = |x: &[f64]| {
            let mut q = skeleton.default_q();
            for (k, &h) in deps.iter().enumerate() {
                q[h] = x[k];
            }
            src.path_length(m, &to_source(&q))
        };
        let mut reason = reason;
        if reason.is_none() {
            let k = trial_model.muscle_index(&m.name).unwrap_or(0);
            let (le, ae) = path_error(&trial_model, k, &deps, &dep_ranges, &source_length);
            if le <= settings.via_tolerance {
                rep.paths.push(PathReport {
                    muscle: m.name.clone(),
                    kind: "via_points",
                    coordinates: dep_names.clone(),
                    ranges: dep_ranges.clone(),
                    degree: 0,
                    max_length_error: le,
                    max_moment_arm_error: ae,
                    reason: String::new(),
                });
                if le > EXACT {
                    approx.push(Approximation {
                        subject: format!("muscle {}", m.name),
                        message: format!(
                            "via-point path differs from the source's 3D path by up to {:.3} mm \
                             length, {:.3} mm moment arm",
                            le * 1e3,
                            ae * 1e3
                        ),
                        size: le,
                    });
                }
                muscles.push(muscle_desc(
                    m,
                    PathDesc::ViaPoints {
                        points: via_points(m),
                    },
                ));
                continue;
            }
            reason = Some(format!(
                "via points would differ from the source by {:.3} mm (> via_tolerance {:.3} mm)",
                le * 1e3,
                settings.via_tolerance * 1e3
            ));
        }
        let reason = reason.unwrap_or_default();
        for (n, r) in dep_names.iter().zip(&dep_ranges) {
            if r[1] - r[0] > 20.0 {
                return Err(OsimError::Planar(format!(
                    "muscle `{}` needs a fitted path over `{n}`, whose range [{}, {}] is too wide \
                     to fit: give a range (--range {n}=MIN,MAX)",
                    m.name, r[0], r[1]
                )));
            }
        }
        let (path, mut report) = fit_path(&dep_names, &dep_ranges, settings, &source_length)
            .map_err(|e| OsimError::Planar(format!("muscle `{}`: {e}", m.name)))?;
        // Moment-arm errors with differences kept inside the fit range (the fit's own report
        // differences across the range ends, where conditional points may switch).
        {
            let mut one = desc.clone();
            one.muscles = vec![muscle_desc(m, PathDesc::Polynomial(path.clone()))];
            let model = Model::new(one)?;
            let e = path_errors(&model, 0, &deps, &dep_ranges, &source_length);
            report.1.max_length_error = e[0];
            report.1.max_moment_arm_error = e[1];
            report.1.rms_length_error = e[2];
            report.1.rms_moment_arm_error = e[3];
        }
        approx.push(Approximation {
            subject: format!("muscle {}", m.name),
            message: format!(
                "polynomial path (degree {}) over {} ({}): length error RMS {:.3} / max {:.3} mm, \
                 moment arm RMS {:.3} / max {:.3} mm; valid inside these ranges only (the model's \
                 coordinate ranges)",
                report.0,
                dep_names
                    .iter()
                    .zip(&dep_ranges)
                    .map(|(n, r)| format!("{n} [{:.4}, {:.4}]", r[0], r[1]))
                    .collect::<Vec<_>>()
                    .join(" x "),
                reason,
                report.1.rms_length_error * 1e3,
                report.1.max_length_error * 1e3,
                report.1.rms_moment_arm_error * 1e3,
                report.1.max_moment_arm_error * 1e3,
            ),
            size: report.1.max_length_error,
        });
        rep.paths.push(PathReport {
            muscle: m.name.clone(),
            kind: "polynomial",
            coordinates: dep_names,
            ranges: dep_ranges,
            degree: report.0,
            max_length_error: report.1.max_length_error,
            max_moment_arm_error: report.1.max_moment_arm_error,
            reason,
        });
        let mut path = path;
        // Drawn (not measured) by `hilltop animate`: the source's points as via points would be.
        let display = via_points(m);
        if display.len() >= 2 {
            path.display = display;
        }
        muscles.push(muscle_desc(m, PathDesc::Polynomial(path)));
    }
    desc.muscles = muscles;

    // Contacts and actuators.
    for c in &src.contacts {
        let b = src.body_index(&c.body);
        let l = rel[b].apply(c.location);
        let g = group_of[b];
        if g == 0 {
            rep.warnings.push(Warning {
                kind: WarningKind::NotImported,
                at: c.at.clone(),
                message: format!(
                    "contact sphere `{}` is fixed to ground: not imported",
                    c.name
                ),
            });
            continue;
        }
        desc.contacts.push(ContactDesc {
            name: c.name.clone(),
            body: groups[g].name.clone(),
            location: [l[0], l[1]],
            radius: c.radius,
            law: c.law.clone(),
        });
    }
    for a in &src.actuators {
        if hq[a.coord].is_none() {
            rep.warnings.push(Warning {
                kind: WarningKind::NotImported,
                at: a.at.clone(),
                message: format!(
                    "coordinate actuator `{}` drives `{}`, which is locked: not imported",
                    a.name, src.coords[a.coord].name
                ),
            });
            continue;
        }
        desc.actuators.push(ActuatorDesc {
            name: a.name.clone(),
            coordinate: src.coords[a.coord].name.clone(),
            optimal_force: a.optimal_force,
            control_range: a.control_range,
        });
    }

    // Provenance.
    let path_of = |c: usize| {
        format!(
            "/jointset/{}/{}",
            src.joints[src.coords[c].joint].name, src.coords[c].name
        )
    };
    let mut coords = Vec::new();
    for h in skeleton.coordinates() {
        if let Some(c) = src.coord_index(&h.name) {
            coords.push(SourceCoordinate {
                name: h.name.clone(),
                path: path_of(c),
                value: None,
            });
        }
    }
    let locked = (0..nc)
        .filter(|&c| hq[c].is_none())
        .map(|c| SourceCoordinate {
            name: src.coords[c].name.clone(),
            path: path_of(c),
            value: Some(q0[c]),
        })
        .collect();
    approx.sort_by(|a, b| a.subject.cmp(&b.subject));
    rep.approximations.extend(approx);
    desc.description = format!(
        "Imported from OpenSim model `{}` ({}): {} coordinates kept of {}, {} bodies, {} \
         muscles ({} via-point, {} polynomial paths), {} contacts, {} actuators. See [source] \
         for the approximations.",
        src.name,
        file,
        skeleton.nq(),
        nc,
        desc.bodies.len(),
        desc.muscles.len(),
        rep.paths.iter().filter(|p| p.kind == "via_points").count(),
        rep.paths.iter().filter(|p| p.kind == "polynomial").count(),
        desc.contacts.len(),
        desc.actuators.len()
    );
    desc.source = Some(SourceDesc {
        file: file.to_string(),
        sha256: sha256.to_string(),
        importer: format!("hilltop-osim {}", env!("CARGO_PKG_VERSION")),
        coordinates: coords,
        locked,
        approximations: rep.approximations.iter().map(|a| a.to_string()).collect(),
        warnings: rep.warnings.iter().map(|w| w.to_string()).collect(),
    });
    tidy(&mut desc);
    for (name, v) in &settings.defaults {
        let c = desc
            .joints
            .iter_mut()
            .flat_map(|j| j.coordinates.iter_mut())
            .find(|c| &c.name == name)
            .ok_or_else(|| {
                OsimError::Settings(format!(
                    "default: `{name}` is not a kept coordinate of the model (locked ones take \
                     their value from `lock`)"
                ))
            })?;
        if let Some(r) = c.range
            && !(r[0] <= *v && *v <= r[1])
        {
            return Err(OsimError::Settings(format!(
                "default of `{name}` is {v}, outside its range [{}, {}]",
                r[0], r[1]
            )));
        }
        c.default = *v;
    }
    Model::new(desc.clone())?;
    Ok(Import {
        description: desc,
        report: rep,
        settings: settings.clone(),
    })
}

/// Extra length of the shorter geodesic from `a` to `b` around the infinite cylinder of radius
/// `r` about z (points in the cylinder frame) over the straight segment; 0 if the segment does not
/// cut the cylinder or an end lies inside it.
fn cylinder_extra(a: V3, b: V3, r: f64) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    if len2 == 0.0 {
        return 0.0;
    }
    let t = (-(a[0] * dx + a[1] * dy) / len2).clamp(0.0, 1.0);
    let (cx, cy) = (a[0] + t * dx, a[1] + t * dy);
    let da = a[0].hypot(a[1]);
    let db = b[0].hypot(b[1]);
    if cx.hypot(cy) >= r || da <= r || db <= r {
        return 0.0;
    }
    let two_pi = 2.0 * std::f64::consts::PI;
    let (ta, tb) = ((da * da - r * r).sqrt(), (db * db - r * r).sqrt());
    let (pa, pb) = (a[1].atan2(a[0]), b[1].atan2(b[0]));
    let (aa, ab) = ((r / da).acos(), (r / db).acos());
    let dz = b[2] - a[2];
    let mut best = f64::INFINITY;
    for s in [1.0, -1.0] {
        // Tangent points on one side, then the arc between them in that direction.
        let arc = (s * ((pb - s * ab) - (pa + s * aa))).rem_euclid(two_pi);
        let lperp = ta + r * arc + tb;
        best = best.min((lperp * lperp + dz * dz).sqrt());
    }
    (best - norm(sub(b, a))).max(0.0)
}

/// Rounding noise of the frame algebra (|x| < 1e-14 m or rad) written as 0.
fn tidy(d: &mut ModelDescription) {
    let z = |x: &mut f64| {
        if x.abs() < 1e-14 {
            *x = 0.0;
        }
    };
    for b in &mut d.bodies {
        b.com.iter_mut().for_each(z);
    }
    for j in &mut d.joints {
        j.location.iter_mut().for_each(z);
        z(&mut j.z_offset);
        z(&mut j.orientation);
        if let Some(a) = &mut j.axis {
            a.iter_mut().for_each(z);
        }
    }
    for m in &mut d.muscles {
        if let PathDesc::ViaPoints { points } = &mut m.path {
            for p in points {
                p.location.iter_mut().for_each(z);
                z(&mut p.z);
            }
        }
    }
    for c in &mut d.contacts {
        c.location.iter_mut().for_each(z);
    }
}

fn abbreviate(names: &[String]) -> String {
    if names.len() <= 6 {
        names.join(", ")
    } else {
        format!("{}, ... ({} more)", names[..5].join(", "), names.len() - 5)
    }
}

/// `range` at fraction `s`, or `fallback` +- 1 for an absent range.
fn clamp_range(r: [f64; 2], s: f64, fallback: f64) -> f64 {
    if r[0] > -NO_RANGE && r[1] < NO_RANGE {
        r[0] + (r[1] - r[0]) * s
    } else {
        fallback - 1.0 + 2.0 * s
    }
}

/// Which source coordinates become model coordinates.
fn choose_kept(src: &Source, settings: &ImportSettings) -> Result<Vec<bool>, OsimError> {
    let nc = src.coords.len();
    let tol = settings.plane_tolerance_deg.to_radians();
    // Is coordinate c's own (identity) axis in the plane?
    let in_plane = |c: usize| -> bool {
        let j = &src.joints[src.coords[c].joint];
        j.axes.iter().any(|a| {
            a.coord == Some(c)
                && a.func.is_identity()
                && if a.rotation {
                    angle_between(a.axis, [0.0, 0.0, 1.0]) <= tol
                } else {
                    (a.axis[2] / norm(a.axis)).abs().asin() <= tol
                }
        })
    };
    let mut kept = vec![false; nc];
    match (&settings.keep, settings.plane) {
        (Some(list), _) => {
            for n in list {
                let c = src
                    .coord_index(n)
                    .ok_or_else(|| OsimError::Settings(format!("keep: no coordinate `{n}`")))?;
                if src.coords[c].coupled.is_some() {
                    return Err(OsimError::Settings(format!(
                        "keep: `{n}` is coupled to another coordinate by a constraint"
                    )));
                }
                kept[c] = true;
            }
        }
        (None, Some(Plane::Sagittal)) => {
            for (c, k) in kept.iter_mut().enumerate() {
                *k = !src.coords[c].locked
                    && !settings.lock.contains_key(&src.coords[c].name)
                    && src.coords[c].coupled.is_none()
                    && in_plane(c);
            }
        }
        (None, None) => {
            let mut out = Vec::new();
            for (c, k) in kept.iter_mut().enumerate() {
                *k = !src.coords[c].locked
                    && !settings.lock.contains_key(&src.coords[c].name)
                    && src.coords[c].coupled.is_none();
                if *k && !in_plane(c) {
                    out.push(src.coords[c].name.clone());
                }
            }
            if !out.is_empty() {
                return Err(OsimError::Planar(format!(
                    "a 3D model: coordinates {} move out of the x-y plane; name the coordinates \
                     to keep (--keep a,b,...) or use --plane sagittal",
                    abbreviate(&out)
                )));
            }
        }
    }
    if !kept.iter().any(|&k| k) {
        return Err(OsimError::Planar("no coordinate is kept".into()));
    }
    Ok(kept)
}

fn muscle_desc(m: &SMuscle, path: PathDesc) -> MuscleDesc {
    MuscleDesc {
        name: m.name.clone(),
        f_max: m.f_max,
        l_opt: m.l_opt,
        l_slack: m.l_slack,
        pennation_opt: m.pennation,
        vmax: Some(m.vmax),
        ft: None,
        tau_act: m.tau.map(|t| t.0),
        tau_deact: m.tau.map(|t| t.1),
        tendon_strain: m.tendon_strain,
        path,
    }
}

/// Grid over `ranges` with `n` points per coordinate (n^d points).
fn grid(ranges: &[[f64; 2]], n: usize) -> Vec<Vec<f64>> {
    let mut pts = vec![vec![]];
    for r in ranges {
        let mut next = Vec::new();
        for p in &pts {
            for i in 0..n {
                let mut q = p.clone();
                q.push(r[0] + (r[1] - r[0]) * i as f64 / (n - 1) as f64);
                next.push(q);
            }
        }
        pts = next;
    }
    pts
}

fn grid_size(d: usize) -> usize {
    match d {
        1 => 61,
        2 => 21,
        3 => 9,
        _ => 5,
    }
}

/// Largest length and moment-arm errors of model muscle `k` against `length` on a grid.
fn path_error(
    model: &Model,
    k: usize,
    deps: &[usize],
    ranges: &[[f64; 2]],
    length: &dyn Fn(&[f64]) -> f64,
) -> (f64, f64) {
    let e = path_errors(model, k, deps, ranges, length);
    (e[0], e[1])
}

/// Max length, max moment-arm, RMS length, RMS moment-arm error on a grid.
fn path_errors(
    model: &Model,
    k: usize,
    deps: &[usize],
    ranges: &[[f64; 2]],
    length: &dyn Fn(&[f64]) -> f64,
) -> [f64; 4] {
    let mut le: f64 = 0.0;
    let mut ae: f64 = 0.0;
    let (mut sl, mut sa, mut nl, mut na) = (0.0, 0.0, 0usize, 0usize);
    let mut arms = vec![0.0; model.nq()];
    let h = 1e-6;
    for x in grid(ranges, grid_size(deps.len())) {
        let mut q = model.default_q();
        for (i, &d) in deps.iter().enumerate() {
            q[d] = x[i];
        }
        let l = model.muscle_moment_arms(k, &q, &mut arms);
        let dl = (l - length(&x)).abs();
        le = le.max(dl);
        sl += dl * dl;
        nl += 1;
        for (i, &d) in deps.iter().enumerate() {
            // Central differences kept inside the range (a conditional point may switch just
            // outside it).
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[i] = (x[i] + h).min(ranges[i][1]);
            xm[i] = (x[i] - h).max(ranges[i][0]);
            let r = -(length(&xp) - length(&xm)) / (xp[i] - xm[i]);
            ae = ae.max((arms[d] - r).abs());
            sa += (arms[d] - r).powi(2);
            na += 1;
        }
    }
    [
        le,
        ae,
        (sl / nl.max(1) as f64).sqrt(),
        (sa / na.max(1) as f64).sqrt(),
    ]
}

/// Fits a polynomial path, lowest degree meeting the tolerance first.
fn fit_path(
    names: &[String],
    ranges: &[[f64; 2]],
    settings: &ImportSettings,
    length: &dyn Fn(&[f64]) -> f64,
) -> Result<
    (
        hilltop_body::PolynomialPathDesc,
        (u32, hilltop_body::fit::FitReport),
    ),
    OsimError,
> {
    let (max_deg, samples) = match names.len() {
        1 => (9, 41),
        2 => (6, 21),
        3 => (4, 11),
        _ => (3, 7),
    };
    let mut best: Option<(
        hilltop_body::PolynomialPathDesc,
        (u32, hilltop_body::fit::FitReport),
    )> = None;
    for degree in 2..=max_deg {
        let fit = fit_polynomial_path(
            names,
            ranges,
            &FitSettings {
                degree,
                samples,
                fd_step: 1e-6,
            },
            length,
        )
        .map_err(|e| OsimError::Planar(e.to_string()))?;
        let ok = fit.report.max_length_error <= settings.fit_tolerance;
        let better = best
            .as_ref()
            .is_none_or(|b| fit.report.max_length_error < b.1.1.max_length_error);
        if better {
            best = Some((fit.path, (degree, fit.report)));
        }
        if ok {
            break;
        }
    }
    best.ok_or_else(|| OsimError::Planar("no polynomial fitted".into()))
}

/// xorshift64* (deterministic sampling).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, r: [f64; 2]) -> f64 {
        r[0] + (r[1] - r[0]) * self.next()
    }
}
