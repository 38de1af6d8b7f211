//! [`ModelDescription::validate`]: names, references, values and the joint tree.

use std::collections::{HashMap, HashSet};

use crate::desc::{GROUND, JointType, ModelDescription, PathDesc};
use crate::error::{Field, FieldStep, ModelError};
use FieldStep::{Index, Key};

fn finite(what: impl Into<Field>, values: &[f64]) -> Result<(), ModelError> {
    for v in values {
        if !v.is_finite() {
            return Err(ModelError::invalid(what, format!("{v}"), "a finite number"));
        }
    }
    Ok(())
}

fn check(ok: bool, what: impl Into<Field>, found: f64, expected: &str) -> Result<(), ModelError> {
    if ok && found.is_finite() {
        Ok(())
    } else {
        Err(ModelError::invalid(what, format!("{found}"), expected))
    }
}

fn unique<'a>(
    kind: &'static str,
    names: impl IntoIterator<Item = &'a str>,
) -> Result<HashSet<&'a str>, ModelError> {
    let mut set = HashSet::new();
    for n in names {
        if n.is_empty() {
            return Err(ModelError::invalid(
                format!("{kind} name"),
                "an empty string",
                "a non-empty name",
            ));
        }
        if !set.insert(n) {
            return Err(ModelError::Duplicate {
                kind,
                name: n.to_string(),
            });
        }
    }
    Ok(set)
}

/// An OpenSim coordinate path: `/jointset/<joint>/<coordinate>`, names without whitespace
/// (storage-file labels are tab-separated) and without `/`.
fn check_opensim_path(what: Field, path: &str) -> Result<(), ModelError> {
    let segs: Vec<&str> = path.split('/').collect();
    let ok = matches!(segs.as_slice(), ["", "jointset", j, c]
        if [j, c].iter().all(|s| !s.is_empty() && !s.chars().any(char::is_whitespace)));
    if ok {
        Ok(())
    } else {
        Err(ModelError::invalid(
            what,
            format!("`{path}`"),
            "an OpenSim coordinate path `/jointset/<joint>/<coordinate>` (names without \
             spaces)",
        ))
    }
}

/// The field `key` of entry `index` of the file's array `table` (`body[0].mass`), named `what`
/// in messages.
fn entry(what: String, table: &'static str, index: usize, key: &'static str) -> Field {
    Field {
        what,
        at: vec![Key(table), Index(index), Key(key)],
    }
}

fn known_list<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    let v: Vec<&str> = names.into_iter().collect();
    if v.is_empty() {
        "none".to_string()
    } else {
        v.join(", ")
    }
}

/// Path points (`what` names them in messages, e.g. "path point"): known bodies, finite values.
fn check_points(
    points: &[crate::desc::PathPointDesc],
    what: &str,
    body_names: &HashSet<&str>,
    d: &ModelDescription,
    w: &dyn Fn(&str) -> Field,
) -> Result<(), ModelError> {
    for (i, p) in points.iter().enumerate() {
        if p.body != GROUND && !body_names.contains(p.body.as_str()) {
            return Err(ModelError::UnknownName {
                kind: "body",
                name: p.body.clone(),
                context: w(&format!("{what} {i}")).what,
                known: format!(
                    "ground, {}",
                    known_list(d.bodies.iter().map(|b| b.name.as_str()))
                ),
            });
        }
        finite(w(&format!("{what} {i} location")), &p.location)?;
        finite(w(&format!("{what} {i} z")), &[p.z])?;
    }
    Ok(())
}

pub(crate) fn validate(d: &ModelDescription) -> Result<(), ModelError> {
    finite(
        Field {
            what: "gravity".into(),
            at: vec![Key("gravity")],
        },
        &d.gravity,
    )?;

    // Bodies.
    let body_names = unique("body", d.bodies.iter().map(|b| b.name.as_str()))?;
    if body_names.contains(GROUND) {
        return Err(ModelError::invalid(
            "body name",
            "`ground`",
            "a name other than `ground` (reserved for the fixed frame)",
        ));
    }
    for (bi, b) in d.bodies.iter().enumerate() {
        let w = |key, f: &str| entry(format!("body `{}`: {f}", b.name), "body", bi, key);
        check(b.mass >= 0.0, w("mass", "mass [kg]"), b.mass, ">= 0")?;
        check(
            b.inertia >= 0.0,
            w("inertia", "inertia [kg m^2]"),
            b.inertia,
            ">= 0",
        )?;
        finite(w("com", "com"), &b.com)?;
    }

    // Joints and the tree.
    unique("joint", d.joints.iter().map(|j| j.name.as_str()))?;
    let mut coord_names: Vec<&str> = Vec::new();
    let mut opensim_paths: HashMap<String, &str> = HashMap::new();
    let mut placed: HashSet<&str> = HashSet::new();
    for (ji, j) in d.joints.iter().enumerate() {
        let t = |f: &str| format!("joint `{}`: {f}", j.name);
        let w = |key, f: &str| entry(t(f), "joint", ji, key);
        if !body_names.contains(j.child.as_str()) {
            return Err(ModelError::UnknownName {
                kind: "body",
                name: j.child.clone(),
                context: t("child"),
                known: known_list(d.bodies.iter().map(|b| b.name.as_str())),
            });
        }
        if j.parent != GROUND && !body_names.contains(j.parent.as_str()) {
            return Err(ModelError::UnknownName {
                kind: "body",
                name: j.parent.clone(),
                context: t("parent"),
                known: format!(
                    "ground, {}",
                    known_list(d.bodies.iter().map(|b| b.name.as_str()))
                ),
            });
        }
        if j.parent != GROUND && !placed.contains(j.parent.as_str()) {
            return Err(ModelError::Tree(format!(
                "joint `{}` has parent `{}`, which is not yet connected: list joints parent-first \
                 (the parent must be ground or the child of an earlier joint)",
                j.name, j.parent
            )));
        }
        if !placed.insert(j.child.as_str()) {
            return Err(ModelError::Tree(format!(
                "body `{}` is the child of more than one joint (second: `{}`); each body has exactly one parent joint",
                j.child, j.name
            )));
        }
        finite(w("location", "location"), &j.location)?;
        finite(w("z_offset", "z_offset"), &[j.z_offset])?;
        finite(w("orientation", "orientation"), &[j.orientation])?;
        let n_expected = match j.kind {
            JointType::Revolute | JointType::Prismatic => 1,
            JointType::Planar => 3,
        };
        if j.coordinates.len() != n_expected {
            return Err(ModelError::invalid(
                w("coordinate", "number of coordinates"),
                format!("{}", j.coordinates.len()),
                format!(
                    "{n_expected} for a {:?} joint{}",
                    j.kind,
                    if n_expected == 3 {
                        " (x, y, rotation)"
                    } else {
                        ""
                    }
                ),
            ));
        }
        match (j.kind, j.axis) {
            (JointType::Prismatic, None) => {
                return Err(ModelError::invalid(
                    w("axis", "axis"),
                    "nothing",
                    "an `axis = [x, y]` for a prismatic joint",
                ));
            }
            (JointType::Prismatic, Some(a)) => {
                finite(w("axis", "axis"), &a)?;
                let n = (a[0] * a[0] + a[1] * a[1]).sqrt();
                check(n > 1e-12, w("axis", "axis length"), n, "> 0")?;
            }
            (_, Some(_)) => {
                return Err(ModelError::invalid(
                    w("axis", "axis"),
                    "an axis",
                    "no axis (only prismatic joints have one)",
                ));
            }
            (_, None) => {}
        }
        for (ci, c) in j.coordinates.iter().enumerate() {
            let wc = |key, f: &str| Field {
                what: format!("coordinate `{}`: {f}", c.name),
                at: vec![
                    Key("joint"),
                    Index(ji),
                    Key("coordinate"),
                    Index(ci),
                    Key(key),
                ],
            };
            finite(wc("default", "default"), &[c.default])?;
            if let Some([lo, hi]) = c.range {
                if lo.is_nan() || hi.is_nan() || lo > hi {
                    return Err(ModelError::invalid(
                        wc("range", "range"),
                        format!("[{lo}, {hi}]"),
                        "[min, max] with min <= max",
                    ));
                }
                if c.default < lo || c.default > hi {
                    return Err(ModelError::invalid(
                        wc("default", "default"),
                        format!("{}", c.default),
                        format!("a value inside its range [{lo}, {hi}]"),
                    ));
                }
            }
            if let Some([lo, hi]) = c.speed_range
                && (lo.is_nan() || hi.is_nan() || lo > hi)
            {
                return Err(ModelError::invalid(
                    wc("speed_range", "speed_range"),
                    format!("[{lo}, {hi}]"),
                    "[min, max] with min <= max",
                ));
            }
            // Storage-file labels come from these paths: one per coordinate (an absent path
            // is `/jointset/<joint>/<name>`).
            if let Some(path) = &c.opensim_path {
                check_opensim_path(wc("opensim_path", "opensim_path"), path)?;
            }
            let path = c
                .opensim_path
                .clone()
                .unwrap_or_else(|| format!("/jointset/{}/{}", j.name, c.name));
            if let Some(other) = opensim_paths.insert(path.clone(), c.name.as_str()) {
                return Err(ModelError::invalid(
                    wc("opensim_path", "opensim_path"),
                    format!("`{path}`"),
                    format!("a path no other coordinate has (coordinate `{other}` has it)"),
                ));
            }
            coord_names.push(c.name.as_str());
        }
    }
    for b in &d.bodies {
        if !placed.contains(b.name.as_str()) {
            return Err(ModelError::Tree(format!(
                "body `{}` is not the child of any joint; connect it to ground or another body",
                b.name
            )));
        }
    }
    let coords = unique("coordinate", coord_names.iter().copied())?;
    let unknown_coord = |name: &str, context: String| ModelError::UnknownName {
        kind: "coordinate",
        name: name.to_string(),
        context,
        known: known_list(coord_names.iter().copied()),
    };

    // Muscles.
    unique("muscle", d.muscles.iter().map(|m| m.name.as_str()))?;
    for (mi, m) in d.muscles.iter().enumerate() {
        let t = |f: &str| format!("muscle `{}`: {f}", m.name);
        let w = |key, f: &str| entry(t(f), "muscle", mi, key);
        // Everything about the path is located at its `path` table.
        let wp = |f: &str| w("path", f);
        check(m.f_max > 0.0, w("f_max", "f_max [N]"), m.f_max, "> 0")?;
        check(m.l_opt > 0.0, w("l_opt", "l_opt [m]"), m.l_opt, "> 0")?;
        check(
            m.l_slack > 0.0,
            w("l_slack", "l_slack [m]"),
            m.l_slack,
            "> 0",
        )?;
        check(
            (0.0..std::f64::consts::FRAC_PI_2).contains(&m.pennation_opt),
            w("pennation_opt", "pennation_opt [rad]"),
            m.pennation_opt,
            "in [0, pi/2)",
        )?;
        if let Some(v) = m.vmax {
            check(v > 0.0, w("vmax", "vmax [L_o/s]"), v, "> 0")?;
        }
        if let Some(v) = m.ft {
            check((0.0..=1.0).contains(&v), w("ft", "ft"), v, "in [0, 1]")?;
        }
        for (key, name, v) in [
            ("tau_act", "tau_act [s]", m.tau_act),
            ("tau_deact", "tau_deact [s]", m.tau_deact),
        ] {
            if let Some(v) = v {
                check(v > 0.0, w(key, name), v, "> 0")?;
            }
        }
        if let Some(v) = m.tendon_strain {
            check(v > 0.0, w("tendon_strain", "tendon_strain"), v, "> 0")?;
        }
        match &m.path {
            PathDesc::MomentArms {
                length_at_zero,
                arms,
            } => {
                finite(wp("path length_at_zero"), &[*length_at_zero])?;
                if arms.is_empty() {
                    return Err(ModelError::invalid(
                        wp("path arms"),
                        "an empty list",
                        "at least one moment arm",
                    ));
                }
                let mut seen = HashSet::new();
                for a in arms {
                    if !coords.contains(a.coordinate.as_str()) {
                        return Err(unknown_coord(&a.coordinate, t("path arm")));
                    }
                    if !seen.insert(a.coordinate.as_str()) {
                        return Err(ModelError::Duplicate {
                            kind: "moment-arm coordinate",
                            name: a.coordinate.clone(),
                        });
                    }
                    finite(wp("path arm r"), &[a.r])?;
                }
            }
            PathDesc::Polynomial(p) => {
                if p.coordinates.is_empty() || p.terms.is_empty() {
                    return Err(ModelError::invalid(
                        wp("polynomial path"),
                        format!(
                            "{} coordinates and {} terms",
                            p.coordinates.len(),
                            p.terms.len()
                        ),
                        "at least one coordinate and one term",
                    ));
                }
                let mut seen = HashSet::new();
                for c in &p.coordinates {
                    if !coords.contains(c.as_str()) {
                        return Err(unknown_coord(c, t("polynomial path")));
                    }
                    if !seen.insert(c.as_str()) {
                        return Err(ModelError::Duplicate {
                            kind: "polynomial coordinate",
                            name: c.clone(),
                        });
                    }
                }
                for (i, t) in p.terms.iter().enumerate() {
                    finite(
                        wp(&format!("polynomial term {i} coefficient")),
                        &[t.coefficient],
                    )?;
                    if t.exponents.len() != p.coordinates.len() {
                        return Err(ModelError::invalid(
                            wp(&format!("polynomial term {i} exponents")),
                            format!("{} exponents", t.exponents.len()),
                            format!("one per coordinate ({})", p.coordinates.len()),
                        ));
                    }
                    if t.exponents.iter().any(|&e| e > 16) {
                        return Err(ModelError::invalid(
                            wp(&format!("polynomial term {i} exponents")),
                            format!("{:?}", t.exponents),
                            "exponents <= 16",
                        ));
                    }
                }
                if p.display.len() == 1 {
                    return Err(ModelError::invalid(
                        wp("polynomial path display"),
                        "1 point",
                        "none, or at least 2 points (origin and insertion)",
                    ));
                }
                check_points(&p.display, "display point", &body_names, d, &wp)?;
                if let Some(fit) = &p.fit {
                    if fit.ranges.len() != p.coordinates.len() {
                        return Err(ModelError::invalid(
                            wp("polynomial path fit ranges"),
                            format!("{} ranges", fit.ranges.len()),
                            format!("one per coordinate ({})", p.coordinates.len()),
                        ));
                    }
                    for (c, r) in p.coordinates.iter().zip(&fit.ranges) {
                        if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
                            return Err(ModelError::invalid(
                                wp(&format!("polynomial path fit range of `{c}`")),
                                format!("[{}, {}]", r[0], r[1]),
                                "finite min < max",
                            ));
                        }
                    }
                }
            }
            PathDesc::ViaPoints { points } => {
                if points.len() < 2 {
                    return Err(ModelError::invalid(
                        wp("via-point path"),
                        format!("{} points", points.len()),
                        "at least 2 points (origin and insertion)",
                    ));
                }
                check_points(points, "path point", &body_names, d, &wp)?;
            }
        }
    }

    // Passive moments.
    let mut passive_seen: HashMap<&str, ()> = HashMap::new();
    for (pi, p) in d.passive.iter().enumerate() {
        let t = |f: &str| format!("passive moment on `{}`: {f}", p.coordinate);
        let w = |key, f: &str| entry(t(f), "passive", pi, key);
        if !coords.contains(p.coordinate.as_str()) {
            return Err(unknown_coord(&p.coordinate, t("coordinate")));
        }
        if passive_seen.insert(p.coordinate.as_str(), ()).is_some() {
            return Err(ModelError::Duplicate {
                kind: "passive-moment coordinate",
                name: p.coordinate.clone(),
            });
        }
        for (side, lim) in [("lower", &p.lower), ("upper", &p.upper)] {
            if let Some(l) = lim {
                finite(w(side, &format!("{side} position")), &[l.position])?;
                check(
                    l.stiffness > 0.0,
                    w(side, &format!("{side} stiffness")),
                    l.stiffness,
                    "> 0",
                )?;
                check(
                    l.width > 0.0,
                    w(side, &format!("{side} width")),
                    l.width,
                    "> 0",
                )?;
            }
        }
        if let (Some(lo), Some(up)) = (&p.lower, &p.upper)
            && lo.position >= up.position
        {
            return Err(ModelError::invalid(
                w("lower", "limits"),
                format!("lower {} >= upper {}", lo.position, up.position),
                "lower position < upper position",
            ));
        }
        check(
            p.stiffness >= 0.0,
            w("stiffness", "stiffness"),
            p.stiffness,
            ">= 0",
        )?;
        finite(w("rest", "rest"), &[p.rest])?;
        check(p.damping >= 0.0, w("damping", "damping"), p.damping, ">= 0")?;
    }

    // Actuators.
    unique("actuator", d.actuators.iter().map(|a| a.name.as_str()))?;
    for (ai, a) in d.actuators.iter().enumerate() {
        let t = |f: &str| format!("actuator `{}`: {f}", a.name);
        let w = |key, f: &str| entry(t(f), "actuator", ai, key);
        if !coords.contains(a.coordinate.as_str()) {
            return Err(unknown_coord(&a.coordinate, t("coordinate")));
        }
        check(
            a.optimal_force > 0.0,
            w("optimal_force", "optimal_force"),
            a.optimal_force,
            "> 0",
        )?;
        let [lo, hi] = a.control_range;
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Err(ModelError::invalid(
                w("control_range", "control_range"),
                format!("[{lo}, {hi}]"),
                "[min, max] with min <= max",
            ));
        }
    }

    // Contacts.
    unique("contact", d.contacts.iter().map(|c| c.name.as_str()))?;
    for (ci, c) in d.contacts.iter().enumerate() {
        let t = |f: &str| format!("contact `{}`: {f}", c.name);
        let w = |key, f: &str| entry(t(f), "contact", ci, key);
        if !body_names.contains(c.body.as_str()) {
            return Err(ModelError::UnknownName {
                kind: "body",
                name: c.body.clone(),
                context: t("body"),
                known: known_list(d.bodies.iter().map(|b| b.name.as_str())),
            });
        }
        finite(w("location", "location"), &c.location)?;
        check(c.radius >= 0.0, w("radius", "radius"), c.radius, ">= 0")?;
        c.law.validate().map_err(|e| match e {
            ModelError::Invalid {
                what,
                found,
                expected,
                ..
            } => ModelError::invalid(w("law", &what), found, expected),
            other => other,
        })?;
    }
    Ok(())
}
