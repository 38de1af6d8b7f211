//! Reads an OpenSim 4.x `.osim` document into [`Source`]: the 3D model as written (bodies,
//! joints with their spatial transforms, coordinates, couplings, muscles with their path points,
//! contact spheres, coordinate actuators), with every element the importer does not use listed
//! as a warning.

use std::collections::HashMap;

use hilltop_body::ContactParams;
use roxmltree::{Document, Node};

use crate::error::{Location, OsimError};
use crate::function::{self, Function};
use crate::kin::{Iso, V3, body_xyz};
use crate::xml::{self, child, elements, last_segment, location, name, set_objects, text};
use crate::{Warning, WarningKind};

/// A body: mass properties in its own frame.
#[derive(Clone, Debug)]
pub struct SBody {
    /// Name.
    pub name: String,
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass \[m\].
    pub com: V3,
    /// Inertia about the centre of mass: Ixx, Iyy, Izz, Ixy, Ixz, Iyz [kg m²].
    pub inertia: [f64; 6],
}

/// One transform axis of a joint (rotations in order, then translations).
#[derive(Clone, Debug)]
pub struct Axis {
    /// Rotation (else translation).
    pub rotation: bool,
    /// Axis direction (in the frame rotated by the preceding rotations for rotations; in the
    /// parent frame F for translations).
    pub axis: V3,
    /// Driving coordinate (index into [`Source::coords`]), if any.
    pub coord: Option<usize>,
    /// Angle or displacement as a function of the coordinate.
    pub func: Function,
}

/// A joint.
#[derive(Clone, Debug)]
pub struct SJoint {
    /// Name.
    pub name: String,
    /// OpenSim type (`PinJoint`, `CustomJoint`, ...).
    pub kind: String,
    /// Parent body or `ground`.
    pub parent: String,
    /// Child body.
    pub child: String,
    /// Parent offset frame F in the parent body.
    pub x_pf: Iso,
    /// Child offset frame M in the child body.
    pub x_cm: Iso,
    /// The spatial transform F -> M.
    pub axes: Vec<Axis>,
    /// The joint's own coordinates.
    pub coords: Vec<usize>,
    /// Where it is written.
    pub at: Location,
}

/// A coordinate.
#[derive(Clone, Debug)]
pub struct SCoord {
    /// Name.
    pub name: String,
    /// Owning joint (index into [`Source::joints`]).
    pub joint: usize,
    /// Default value.
    pub default: f64,
    /// Range.
    pub range: [f64; 2],
    /// Locked in the source.
    pub locked: bool,
    /// Clamped to its range in the source.
    pub clamped: bool,
    /// Rotational (else translational).
    pub rotational: bool,
    /// Coupled to another coordinate by a `CoordinateCouplerConstraint`: (independent, f).
    pub coupled: Option<(usize, Function)>,
}

/// How a path point moves.
#[derive(Clone, Debug)]
pub enum PointKind {
    /// Fixed on its body.
    Fixed,
    /// Present only while `coord` is inside `range` (`ConditionalPathPoint`).
    Conditional {
        /// Coordinate index.
        coord: usize,
        /// Active range.
        range: [f64; 2],
    },
    /// Location components as functions of coordinates (`MovingPathPoint`); `None` keeps the
    /// written location component.
    Moving(Box<[Option<(usize, Function)>; 3]>),
}

/// A path point.
#[derive(Clone, Debug)]
pub struct SPoint {
    /// Point name.
    pub name: String,
    /// Body (or `ground`).
    pub body: String,
    /// Location in the body frame \[m\].
    pub location: V3,
    /// Kind.
    pub kind: PointKind,
}

/// A muscle.
#[derive(Clone, Debug)]
pub struct SMuscle {
    /// Name.
    pub name: String,
    /// OpenSim class.
    pub class: String,
    /// F_o \[N\].
    pub f_max: f64,
    /// L_o \[m\].
    pub l_opt: f64,
    /// Tendon slack length \[m\].
    pub l_slack: f64,
    /// Pennation at L_o \[rad\].
    pub pennation: f64,
    /// vmax [L_o/s].
    pub vmax: f64,
    /// Activation / deactivation time constants \[s\], where the class has them.
    pub tau: Option<(f64, f64)>,
    /// Tendon strain at F_o, where the class has it.
    pub tendon_strain: Option<f64>,
    /// Rigid tendon in the source.
    pub rigid_tendon: bool,
    /// Path points, origin first.
    pub points: Vec<SPoint>,
    /// Wrap objects on the path (names).
    pub wraps: Vec<String>,
    /// Where it is written.
    pub at: Location,
}

/// A contact sphere with its force law.
#[derive(Clone, Debug)]
pub struct SContact {
    /// Sphere name.
    pub name: String,
    /// Body.
    pub body: String,
    /// Centre in the body frame \[m\].
    pub location: V3,
    /// Radius \[m\].
    pub radius: f64,
    /// Force law.
    pub law: ContactParams,
    /// The force element.
    pub at: Location,
}

/// A wrap object (geometry kept to estimate the effect of not modelling it).
#[derive(Clone, Debug)]
pub struct SWrap {
    /// OpenSim type (`WrapCylinder`, `WrapEllipsoid`, ...).
    pub kind: String,
    /// Body it is fixed on.
    pub body: String,
    /// Its frame in the body (translation, X-Y-Z body-fixed rotation).
    pub frame: Iso,
    /// Radius \[m\] (cylinders and spheres).
    pub radius: Option<f64>,
}

/// A coordinate actuator.
#[derive(Clone, Debug)]
pub struct SActuator {
    /// Name.
    pub name: String,
    /// Coordinate index.
    pub coord: usize,
    /// Gain.
    pub optimal_force: f64,
    /// Control range.
    pub control_range: [f64; 2],
    /// Where it is written.
    pub at: Location,
}

/// The source model as written.
#[derive(Clone, Debug)]
pub struct Source {
    /// Model name.
    pub name: String,
    /// Gravity [m/s²].
    pub gravity: V3,
    /// Bodies.
    pub bodies: Vec<SBody>,
    /// Joints, parent first.
    pub joints: Vec<SJoint>,
    /// Coordinates.
    pub coords: Vec<SCoord>,
    /// Muscles.
    pub muscles: Vec<SMuscle>,
    /// Contacts.
    pub contacts: Vec<SContact>,
    /// Actuators.
    pub actuators: Vec<SActuator>,
    /// Wrap objects by name.
    pub wraps: HashMap<String, SWrap>,
    /// What was not imported, and inexact readings.
    pub warnings: Vec<Warning>,
    /// Inexact readings (e.g. GCVSpline as a cubic spline).
    pub approximations: Vec<String>,
}

impl Source {
    /// Coordinate index by name.
    pub fn coord_index(&self, name: &str) -> Option<usize> {
        self.coords.iter().position(|c| c.name == name)
    }
}

/// Activation/deactivation time-constant defaults and the tendon-strain default of a class.
type ClassDefaults = (Option<(f64, f64)>, Option<f64>);

/// Muscle classes with their activation/deactivation defaults and where the tendon strain is.
fn muscle_class(tag: &str) -> Option<ClassDefaults> {
    Some(match tag {
        "Thelen2003Muscle" | "Thelen2003Muscle_Deprecated" => (Some((0.015, 0.05)), Some(0.04)),
        "Millard2012EquilibriumMuscle" | "Millard2012AccelerationMuscle" => {
            (Some((0.01, 0.04)), Some(0.049))
        }
        "DeGrooteFregly2016Muscle" => (Some((0.015, 0.06)), Some(0.049)),
        "RigidTendonMuscle"
        | "Schutte1993Muscle_Deprecated"
        | "Delp1990Muscle_Deprecated"
        | "McKibbenActuator" => (None, None),
        _ => return None,
    })
}

/// Parses the document text.
pub fn parse(text: &str) -> Result<Source, OsimError> {
    let doc = Document::parse(text).map_err(|e| {
        let p = e.pos();
        OsimError::NotXml {
            // roxmltree appends "at line:column"; the error states them itself.
            message: e
                .to_string()
                .rsplit_once(" at ")
                .map_or(e.to_string(), |m| m.0.to_string()),
            line: p.row,
            column: p.col,
        }
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "OpenSimDocument" {
        return Err(OsimError::NotAModel(format!(
            "the root element is <{}>, expected <OpenSimDocument> (line {})",
            root.tag_name().name(),
            doc.text_pos_at(root.range().start).row
        )));
    }
    if let Some(v) = root.attribute("Version") {
        match v.trim().parse::<u32>() {
            Ok(v) if v >= 40000 => {}
            _ => {
                return Err(OsimError::NotAModel(format!(
                    "document Version {v} is older than OpenSim 4.0 (40000): open and save it in \
                     OpenSim 4 first (line {})",
                    doc.text_pos_at(root.range().start).row
                )));
            }
        }
    }
    let model = child(root, "Model").ok_or_else(|| {
        OsimError::NotAModel(format!(
            "<OpenSimDocument> has no <Model> (line {})",
            doc.text_pos_at(root.range().start).row
        ))
    })?;
    let mut r = Reader {
        doc: &doc,
        src: Source {
            name: name(model).to_string(),
            gravity: xml::fixed(&doc, model, "gravity", Some([0.0, -9.80665, 0.0]))?,
            bodies: Vec::new(),
            joints: Vec::new(),
            coords: Vec::new(),
            muscles: Vec::new(),
            contacts: Vec::new(),
            actuators: Vec::new(),
            wraps: HashMap::new(),
            warnings: Vec::new(),
            approximations: Vec::new(),
        },
    };
    r.bodies(model)?;
    r.joints(model)?;
    r.constraints(model)?;
    r.forces(model)?;
    for set in ["MarkerSet", "ControllerSet", "ProbeSet", "ComponentSet"] {
        let objs = set_objects(model, set);
        if !objs.is_empty() {
            let names: Vec<String> = objs.iter().map(|o| name(*o).to_string()).collect();
            r.warn(
                WarningKind::NotImported,
                objs[0],
                format!(
                    "{set}: {} element(s) not imported ({})",
                    objs.len(),
                    abbreviate(&names)
                ),
            );
        }
    }
    Ok(r.src)
}

fn abbreviate(names: &[String]) -> String {
    if names.len() <= 6 {
        names.join(", ")
    } else {
        format!("{}, ... ({} more)", names[..5].join(", "), names.len() - 5)
    }
}

struct Reader<'a, 'i> {
    doc: &'a Document<'i>,
    src: Source,
}

impl<'a, 'i> Reader<'a, 'i> {
    fn warn(&mut self, kind: WarningKind, node: Node, message: String) {
        let at = location(self.doc, node);
        self.src.warnings.push(Warning { kind, at, message });
    }

    fn missing_ref(&self, node: Node, reference: &str, kind: &str) -> OsimError {
        OsimError::MissingReference {
            at: location(self.doc, node),
            reference: reference.to_string(),
            kind: kind.to_string(),
        }
    }

    fn body_ref(&self, node: Node, path: &str) -> Result<String, OsimError> {
        let seg = last_segment(path);
        if seg == "ground" || self.src.bodies.iter().any(|b| b.name == seg) {
            Ok(seg.to_string())
        } else {
            Err(self.missing_ref(node, path, "body"))
        }
    }

    fn coord_ref(&self, node: Node, path: &str) -> Result<usize, OsimError> {
        self.src
            .coord_index(last_segment(path))
            .ok_or_else(|| self.missing_ref(node, path, "coordinate"))
    }

    fn bodies(&mut self, model: Node) -> Result<(), OsimError> {
        let doc = self.doc;
        let bodies = set_objects(model, "BodySet");
        if bodies.is_empty() {
            return Err(OsimError::Missing {
                at: location(doc, model),
                what: "bodies (<BodySet><objects><Body ...>)".into(),
            });
        }
        for b in bodies {
            if b.tag_name().name() != "Body" {
                return Err(OsimError::Unsupported {
                    at: location(doc, b),
                    message: format!("<{}> in the BodySet, expected <Body>", b.tag_name().name()),
                });
            }
            let n = name(b);
            if n.is_empty() || n == "ground" || self.src.bodies.iter().any(|x| x.name == n) {
                return Err(OsimError::BadValue {
                    at: location(doc, b),
                    found: n.to_string(),
                    expected: "a unique body name other than `ground`".into(),
                });
            }
            let inertia = match xml::numbers_opt(doc, b, "inertia")? {
                None => [0.0; 6],
                Some(v) if v.len() == 6 => [v[0], v[1], v[2], v[3], v[4], v[5]],
                Some(v) if v.len() == 3 => [v[0], v[1], v[2], 0.0, 0.0, 0.0],
                Some(_) => {
                    return Err(OsimError::BadValue {
                        at: location(doc, child(b, "inertia").unwrap_or(b)),
                        found: text(b, "inertia").unwrap_or("").into(),
                        expected: "3 or 6 numbers (Ixx Iyy Izz [Ixy Ixz Iyz])".into(),
                    });
                }
            };
            let mass = xml::number(doc, b, "mass", Some(0.0))?;
            if mass < 0.0 {
                return Err(OsimError::BadValue {
                    at: location(doc, child(b, "mass").unwrap_or(b)),
                    found: mass.to_string(),
                    expected: "a mass >= 0".into(),
                });
            }
            self.src.bodies.push(SBody {
                name: n.to_string(),
                mass,
                com: xml::fixed(doc, b, "mass_center", Some([0.0; 3]))?,
                inertia,
            });
            for w in set_objects(b, "WrapObjectSet") {
                let wrap = SWrap {
                    kind: w.tag_name().name().to_string(),
                    body: n.to_string(),
                    frame: Iso {
                        r: body_xyz(xml::fixed(doc, w, "xyz_body_rotation", Some([0.0; 3]))?),
                        p: xml::fixed(doc, w, "translation", Some([0.0; 3]))?,
                    },
                    radius: xml::numbers_opt(doc, w, "radius")?.and_then(|v| v.first().copied()),
                };
                self.src.wraps.insert(name(w).to_string(), wrap);
            }
        }
        Ok(())
    }

    /// Resolves a joint's frame socket: (body, transform body -> frame).
    fn frame(&self, joint: Node, socket: &str, depth: usize) -> Result<(String, Iso), OsimError> {
        let doc = self.doc;
        let sock = text(joint, socket).ok_or_else(|| OsimError::Missing {
            at: location(doc, joint),
            what: format!("<{socket}>"),
        })?;
        self.resolve_frame(joint, sock, depth)
    }

    fn resolve_frame(
        &self,
        joint: Node,
        path: &str,
        depth: usize,
    ) -> Result<(String, Iso), OsimError> {
        let doc = self.doc;
        let seg = last_segment(path);
        let frames: Vec<Node> = child(joint, "frames")
            .map(|f| elements(f).collect())
            .unwrap_or_default();
        let body_path = path.contains("bodyset") || seg == "ground";
        match frames.iter().find(|f| name(**f) == seg) {
            Some(f) if !body_path => {
                if depth > 8 {
                    return Err(OsimError::Unsupported {
                        at: location(doc, *f),
                        message: "offset frames nested deeper than 8 levels (a cycle?)".into(),
                    });
                }
                let parent = text(*f, "socket_parent").ok_or_else(|| OsimError::Missing {
                    at: location(doc, *f),
                    what: "<socket_parent>".into(),
                })?;
                let x = Iso {
                    r: body_xyz(xml::fixed(doc, *f, "orientation", Some([0.0; 3]))?),
                    p: xml::fixed(doc, *f, "translation", Some([0.0; 3]))?,
                };
                let (body, up) = self.resolve_frame_in(joint, *f, parent, depth + 1)?;
                Ok((body, up.then(&x)))
            }
            _ => {
                let node = child(joint, "socket_parent_frame").unwrap_or(joint);
                Ok((self.body_ref(node, path)?, Iso::IDENTITY))
            }
        }
    }

    /// Resolves `path` written in `node` (errors point at `node`'s socket).
    fn resolve_frame_in(
        &self,
        joint: Node,
        node: Node,
        path: &str,
        depth: usize,
    ) -> Result<(String, Iso), OsimError> {
        let seg = last_segment(path);
        let is_frame = !(path.contains("bodyset") || seg == "ground")
            && child(joint, "frames").is_some_and(|f| elements(f).any(|x| name(x) == seg));
        if is_frame {
            self.resolve_frame(joint, path, depth)
        } else {
            let at = child(node, "socket_parent").unwrap_or(node);
            Ok((self.body_ref(at, path)?, Iso::IDENTITY))
        }
    }

    fn joints(&mut self, model: Node) -> Result<(), OsimError> {
        let doc = self.doc;
        let mut raw: Vec<SJoint> = Vec::new();
        for j in set_objects(model, "JointSet") {
            let kind = j.tag_name().name().to_string();
            let jname = name(j).to_string();
            let at = location(doc, j);
            let (parent, x_pf) = self.frame(j, "socket_parent_frame", 0)?;
            let (child_body, x_cm) = self.frame(j, "socket_child_frame", 0)?;
            if child_body == "ground" {
                return Err(OsimError::Unsupported {
                    at,
                    message: "ground as a joint's child (a reversed joint) is not supported".into(),
                });
            }
            let mut coords = Vec::new();
            let ji = raw.len();
            let cnodes: Vec<Node> = child(j, "coordinates")
                .map(|c| elements(c).collect())
                .unwrap_or_default();
            for c in &cnodes {
                let cname = name(*c).to_string();
                if cname.is_empty() || self.src.coord_index(&cname).is_some() {
                    return Err(OsimError::BadValue {
                        at: location(doc, *c),
                        found: cname,
                        expected: "a unique coordinate name".into(),
                    });
                }
                let range = xml::fixed(doc, *c, "range", Some([-1e20, 1e20]))?;
                if range[0] > range[1] {
                    return Err(OsimError::BadValue {
                        at: location(doc, child(*c, "range").unwrap_or(*c)),
                        found: format!("{} {}", range[0], range[1]),
                        expected: "a range min <= max".into(),
                    });
                }
                let motion = text(*c, "motion_type").unwrap_or("");
                coords.push(self.src.coords.len());
                self.src.coords.push(SCoord {
                    name: cname,
                    joint: ji,
                    default: xml::number(doc, *c, "default_value", Some(0.0))?,
                    range,
                    locked: xml::boolean(doc, *c, "locked", false)?,
                    clamped: xml::boolean(doc, *c, "clamped", false)?,
                    rotational: motion != "translational",
                    coupled: None,
                });
                if child(*c, "prescribed_function").is_some_and(|p| elements(p).next().is_some())
                    && xml::boolean(doc, *c, "prescribed", false)?
                {
                    self.warn(
                        WarningKind::NotImported,
                        *c,
                        "prescribed motion of the coordinate not imported (free coordinate)".into(),
                    );
                }
            }
            let ax = |rot: bool, a: V3, c: usize| Axis {
                rotation: rot,
                axis: a,
                coord: Some(coords[c]),
                func: Function::identity(),
            };
            let need = |n: usize| -> Result<(), OsimError> {
                if coords.len() == n {
                    Ok(())
                } else {
                    Err(OsimError::BadValue {
                        at: location(doc, j),
                        found: format!("{} coordinate(s)", coords.len()),
                        expected: format!("{n} coordinate(s) for a {kind}"),
                    })
                }
            };
            let (x, y, z) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
            let axes = match kind.as_str() {
                "WeldJoint" => {
                    need(0)?;
                    vec![]
                }
                "PinJoint" => {
                    need(1)?;
                    vec![ax(true, z, 0)]
                }
                "SliderJoint" => {
                    need(1)?;
                    self.src.coords[coords[0]].rotational = false;
                    vec![ax(false, x, 0)]
                }
                "PlanarJoint" => {
                    need(3)?;
                    self.src.coords[coords[1]].rotational = false;
                    self.src.coords[coords[2]].rotational = false;
                    vec![ax(true, z, 0), ax(false, x, 1), ax(false, y, 2)]
                }
                "UniversalJoint" => {
                    need(2)?;
                    vec![ax(true, x, 0), ax(true, y, 1)]
                }
                "GimbalJoint" => {
                    need(3)?;
                    vec![ax(true, x, 0), ax(true, y, 1), ax(true, z, 2)]
                }
                "FreeJoint" => {
                    need(6)?;
                    for &c in &coords[3..6] {
                        self.src.coords[c].rotational = false;
                    }
                    vec![
                        ax(true, x, 0),
                        ax(true, y, 1),
                        ax(true, z, 2),
                        ax(false, x, 3),
                        ax(false, y, 4),
                        ax(false, z, 5),
                    ]
                }
                "CustomJoint" => self.spatial_transform(j, &coords)?,
                other => {
                    return Err(OsimError::Unsupported {
                        at,
                        message: format!(
                            "joint type {other} is not supported (PinJoint, SliderJoint, \
                             PlanarJoint, WeldJoint, UniversalJoint, GimbalJoint, FreeJoint, \
                             CustomJoint are)"
                        ),
                    });
                }
            };
            raw.push(SJoint {
                name: jname,
                kind,
                parent,
                child: child_body,
                x_pf,
                x_cm,
                axes,
                coords,
                at,
            });
        }
        // Parent-first order; every body must hang from ground by exactly one joint.
        let mut order: Vec<usize> = Vec::new();
        let mut placed: Vec<String> = vec!["ground".into()];
        for (i, j) in raw.iter().enumerate() {
            if raw[..i].iter().any(|o| o.child == j.child) {
                return Err(OsimError::Unsupported {
                    at: j.at.clone(),
                    message: format!(
                        "body `{}` is the child of two joints (closed loops are not supported)",
                        j.child
                    ),
                });
            }
        }
        while order.len() < raw.len() {
            let before = order.len();
            for (i, j) in raw.iter().enumerate() {
                if !order.contains(&i) && placed.contains(&j.parent) {
                    order.push(i);
                    placed.push(j.child.clone());
                }
            }
            if order.len() == before {
                let j = raw
                    .iter()
                    .enumerate()
                    .find(|(i, _)| !order.contains(i))
                    .map(|(_, j)| j)
                    .ok_or_else(|| OsimError::Planar("joint ordering".into()))?;
                return Err(OsimError::Unsupported {
                    at: j.at.clone(),
                    message: format!(
                        "parent `{}` of joint `{}` is not connected to ground (a loop?)",
                        j.parent, j.name
                    ),
                });
            }
        }
        for b in &self.src.bodies {
            if !placed.contains(&b.name) {
                return Err(OsimError::Planar(format!(
                    "body `{}` has no joint connecting it to ground",
                    b.name
                )));
            }
        }
        // Renumber coordinates' joints to the new order.
        let pos: Vec<usize> = (0..raw.len())
            .map(|i| order.iter().position(|&o| o == i).unwrap_or(i))
            .collect();
        for c in &mut self.src.coords {
            c.joint = pos[c.joint];
        }
        let mut slots: Vec<Option<SJoint>> = raw.into_iter().map(Some).collect();
        self.src.joints = order.iter().filter_map(|&i| slots[i].take()).collect();
        Ok(())
    }

    fn spatial_transform(&mut self, j: Node, coords: &[usize]) -> Result<Vec<Axis>, OsimError> {
        let doc = self.doc;
        let st = child(j, "SpatialTransform").ok_or_else(|| OsimError::Missing {
            at: location(doc, j),
            what: "<SpatialTransform> of the CustomJoint".into(),
        })?;
        let mut axes = Vec::new();
        for (k, an) in [
            "rotation1",
            "rotation2",
            "rotation3",
            "translation1",
            "translation2",
            "translation3",
        ]
        .iter()
        .enumerate()
        {
            let Some(t) = elements(st).find(|t| name(*t) == *an) else {
                continue;
            };
            let axis = xml::fixed(doc, t, "axis", None)?;
            let cn: Vec<&str> = text(t, "coordinates")
                .unwrap_or("")
                .split_whitespace()
                .collect();
            if cn.len() > 1 {
                return Err(OsimError::Unsupported {
                    at: location(doc, t),
                    message: format!(
                        "transform axis driven by {} coordinates ({}): only one-coordinate \
                         couplings are supported",
                        cn.len(),
                        cn.join(" ")
                    ),
                });
            }
            let coord = match cn.first() {
                Some(c) => {
                    let i = self.coord_ref(child(t, "coordinates").unwrap_or(t), c)?;
                    if !coords.contains(&i) {
                        return Err(self.missing_ref(t, c, "coordinate of this joint"));
                    }
                    if k >= 3 {
                        self.src.coords[i].rotational = false;
                    }
                    Some(i)
                }
                None => None,
            };
            let func = function::parse_in(doc, t, &mut self.src.approximations)?.unwrap_or(
                if coord.is_some() {
                    Function::identity()
                } else {
                    Function::Constant(0.0)
                },
            );
            axes.push(Axis {
                rotation: k < 3,
                axis,
                coord,
                func,
            });
        }
        Ok(axes)
    }

    fn constraints(&mut self, model: Node) -> Result<(), OsimError> {
        let doc = self.doc;
        for c in set_objects(model, "ConstraintSet") {
            let tag = c.tag_name().name();
            let enforced = xml::boolean(doc, c, "isEnforced", true)?;
            if tag == "CoordinateCouplerConstraint" && enforced {
                let ind = text(c, "independent_coordinate_names").unwrap_or("");
                let dep = text(c, "dependent_coordinate_name").unwrap_or("");
                let names: Vec<&str> = ind.split_whitespace().collect();
                if names.len() != 1 {
                    return Err(OsimError::Unsupported {
                        at: location(doc, c),
                        message: format!(
                            "coupler with {} independent coordinates: only one is supported",
                            names.len()
                        ),
                    });
                }
                let i = self.coord_ref(c, names[0])?;
                let d = self.coord_ref(c, dep)?;
                let holder =
                    child(c, "coupled_coordinates_function").ok_or_else(|| OsimError::Missing {
                        at: location(doc, c),
                        what: "<coupled_coordinates_function>".into(),
                    })?;
                let mut f = function::parse_in(doc, holder, &mut self.src.approximations)?
                    .ok_or_else(|| OsimError::Missing {
                        at: location(doc, holder),
                        what: "a function".into(),
                    })?;
                let s = xml::number(doc, c, "scale_factor", Some(1.0))?;
                if s != 1.0 {
                    f = Function::Scaled(Box::new(f), s);
                }
                self.src.coords[d].coupled = Some((i, f));
            } else {
                let msg = if enforced {
                    format!("constraint {tag} is not supported: not enforced in the planar model")
                } else {
                    format!("constraint {tag} is disabled in the source: not imported")
                };
                self.warn(WarningKind::Unsupported, c, msg);
            }
        }
        Ok(())
    }

    fn forces(&mut self, model: Node) -> Result<(), OsimError> {
        let doc = self.doc;
        // Contact geometry: spheres and half spaces.
        let mut spheres: HashMap<String, (String, V3, f64)> = HashMap::new();
        let mut half_spaces: HashMap<String, (String, Iso)> = HashMap::new();
        for g in set_objects(model, "ContactGeometrySet") {
            let gname = name(g).to_string();
            let frame = text(g, "socket_frame").unwrap_or("");
            let body = self.body_ref(child(g, "socket_frame").unwrap_or(g), frame)?;
            let loc = xml::fixed(doc, g, "location", Some([0.0; 3]))?;
            match g.tag_name().name() {
                "ContactSphere" => {
                    let r = xml::number(doc, g, "radius", None)?;
                    spheres.insert(gname, (body, loc, r));
                }
                "ContactHalfSpace" => {
                    let o = xml::fixed(doc, g, "orientation", Some([0.0; 3]))?;
                    half_spaces.insert(
                        gname,
                        (
                            body,
                            Iso {
                                r: body_xyz(o),
                                p: loc,
                            },
                        ),
                    );
                }
                other => self.warn(
                    WarningKind::Unsupported,
                    g,
                    format!("contact geometry {other} is not supported: not imported"),
                ),
            }
        }
        let mut used_spheres: Vec<String> = Vec::new();
        // Forces live in the ForceSet and (OpenSim 4 API-built models) in <components>.
        let mut forces = set_objects(model, "ForceSet");
        if let Some(c) = child(model, "components") {
            forces.extend(elements(c));
        }
        for f in forces {
            let tag = f.tag_name().name().to_string();
            let fname = name(f).to_string();
            if !xml::boolean(doc, f, "appliesForce", true)?
                || !xml::boolean(doc, f, "isDisabled", false).map(|d| !d)?
            {
                self.warn(
                    WarningKind::NotImported,
                    f,
                    format!("{tag} `{fname}` is disabled in the source: not imported"),
                );
                continue;
            }
            if let Some((tau, strain)) = muscle_class(&tag) {
                self.muscle(f, &tag, tau, strain)?;
                continue;
            }
            match tag.as_str() {
                "CoordinateActuator" => {
                    let c = text(f, "coordinate")
                        .filter(|s| !s.is_empty())
                        .or_else(|| text(f, "socket_coordinate"))
                        .unwrap_or("");
                    let coord = self.coord_ref(f, c)?;
                    self.src.actuators.push(SActuator {
                        name: fname,
                        coord,
                        optimal_force: xml::number(doc, f, "optimal_force", Some(1.0))?,
                        control_range: [
                            xml::number(doc, f, "min_control", Some(-1.0))?.max(-1e6),
                            xml::number(doc, f, "max_control", Some(1.0))?.min(1e6),
                        ],
                        at: location(doc, f),
                    });
                }
                "SmoothSphereHalfSpaceForce" => {
                    let s = text(f, "socket_sphere").unwrap_or("");
                    let h = text(f, "socket_half_space").unwrap_or("");
                    let sn = last_segment(s).to_string();
                    let Some(sphere) = spheres.get(&sn).cloned() else {
                        return Err(self.missing_ref(f, s, "contact sphere"));
                    };
                    let Some(hs) = half_spaces.get(last_segment(h)).cloned() else {
                        return Err(self.missing_ref(f, h, "contact half space"));
                    };
                    let e = xml::number(doc, f, "stiffness", Some(1.0))?;
                    let c = xml::number(doc, f, "dissipation", Some(0.0))?;
                    let law = self.law(f, &hs, sphere.2, e, c, f)?;
                    used_spheres.push(sn.clone());
                    self.src.contacts.push(SContact {
                        name: sn,
                        body: sphere.0,
                        location: sphere.1,
                        radius: sphere.2,
                        law,
                        at: location(doc, f),
                    });
                }
                "HuntCrossleyForce" => {
                    let params = child(f, "contact_parameters")
                        .and_then(|c| elements(c).next())
                        .map(|set| set_objects_of(set))
                        .unwrap_or_default();
                    if params.is_empty() {
                        return Err(OsimError::Missing {
                            at: location(doc, f),
                            what: "<contact_parameters> with ContactParameters".into(),
                        });
                    }
                    for p in params {
                        let geoms: Vec<String> = text(p, "geometry")
                            .unwrap_or("")
                            .split_whitespace()
                            .map(|g| last_segment(g).to_string())
                            .collect();
                        let Some(hs) = geoms.iter().find_map(|g| half_spaces.get(g).cloned())
                        else {
                            self.warn(
                                WarningKind::Unsupported,
                                p,
                                format!(
                                    "HuntCrossleyForce `{fname}`: geometry {} has no half space: not imported",
                                    geoms.join(" ")
                                ),
                            );
                            continue;
                        };
                        let e = xml::number(doc, p, "stiffness", Some(1.0))?;
                        let c = xml::number(doc, p, "dissipation", Some(0.0))?;
                        for g in &geoms {
                            if let Some(sphere) = spheres.get(g).cloned() {
                                let law = self.law(p, &hs, sphere.2, e, c, f)?;
                                used_spheres.push(g.clone());
                                self.src.contacts.push(SContact {
                                    name: g.clone(),
                                    body: sphere.0,
                                    location: sphere.1,
                                    radius: sphere.2,
                                    law,
                                    at: location(doc, p),
                                });
                            } else if !half_spaces.contains_key(g) {
                                return Err(self.missing_ref(p, g, "contact geometry"));
                            }
                        }
                    }
                }
                _ => self.warn(
                    WarningKind::Unsupported,
                    f,
                    format!("force {tag} `{fname}` is not supported: not imported"),
                ),
            }
        }
        Ok(())
    }

    /// Hilltop contact law from an OpenSim sphere-on-half-space law with Young's-modulus-like
    /// stiffness `e` [N/m²] and Hunt-Crossley dissipation `c` [s/m].
    fn law(
        &mut self,
        p: Node,
        hs: &(String, Iso),
        radius: f64,
        e: f64,
        c: f64,
        force: Node,
    ) -> Result<ContactParams, OsimError> {
        let doc = self.doc;
        // The half space's outward normal is -x of its frame (OpenSim convention).
        let n = [-hs.1.r[0][0], -hs.1.r[1][0], -hs.1.r[2][0]];
        if hs.0 != "ground" || (n[1] - 1.0).abs() > 1e-6 {
            self.warn(
                WarningKind::Approximated,
                p,
                format!(
                    "contact half space is not the ground's horizontal plane (body {}, normal \
                     {:.3} {:.3} {:.3}): taken as the ground line y = {}",
                    hs.0, n[0], n[1], n[2], hs.1.p[1]
                ),
            );
        }
        if !(e > 0.0 && radius > 0.0) {
            return Err(OsimError::BadValue {
                at: location(doc, p),
                found: format!("stiffness {e}, radius {radius}"),
                expected: "a positive stiffness and sphere radius".into(),
            });
        }
        // Hertz sphere on plane, both surfaces of stiffness E: k_eff = E^(2/3) / 2,
        // F = 4/3 sqrt(R) k_eff^(3/2) delta^(3/2); Hunt-Crossley F (1 + 3/2 c v).
        let k_eff = 0.5 * e.powf(2.0 / 3.0);
        let num = |t: &str, d: f64| -> Result<f64, OsimError> {
            match xml::numbers_opt(doc, p, t)? {
                Some(v) if !v.is_empty() => Ok(v[0]),
                _ => xml::number(doc, force, t, Some(d)),
            }
        };
        Ok(ContactParams {
            stiffness: 4.0 / 3.0 * radius.sqrt() * k_eff.powf(1.5),
            exponent: 1.5,
            dissipation: 1.5 * c,
            friction: num("dynamic_friction", 0.0)?,
            transition_velocity: num("transition_velocity", 0.01)?.max(1e-6),
            viscous_friction: num("viscous_friction", 0.0)?,
            ground_height: hs.1.p[1],
            ..ContactParams::default()
        })
    }

    fn muscle(
        &mut self,
        f: Node,
        tag: &str,
        tau: Option<(f64, f64)>,
        strain: Option<f64>,
    ) -> Result<(), OsimError> {
        let doc = self.doc;
        let mname = name(f).to_string();
        let path = child(f, "GeometryPath").ok_or_else(|| OsimError::Missing {
            at: location(doc, f),
            what: "<GeometryPath>".into(),
        })?;
        let mut points = Vec::new();
        for p in set_objects(path, "PathPointSet") {
            let ptag = p.tag_name().name();
            let frame = text(p, "socket_parent_frame")
                .or_else(|| text(p, "body"))
                .unwrap_or("");
            let body = self.body_ref(child(p, "socket_parent_frame").unwrap_or(p), frame)?;
            let loc = xml::fixed(doc, p, "location", Some([0.0; 3]))?;
            let kind = match ptag {
                "PathPoint" => PointKind::Fixed,
                "ConditionalPathPoint" => {
                    let c = text(p, "socket_coordinate")
                        .filter(|s| !s.is_empty())
                        .or_else(|| text(p, "coordinate"))
                        .unwrap_or("");
                    PointKind::Conditional {
                        coord: self.coord_ref(p, c)?,
                        range: xml::fixed(doc, p, "range", None)?,
                    }
                }
                "MovingPathPoint" => {
                    let mut comps: [Option<(usize, Function)>; 3] = [None, None, None];
                    for (k, a) in ["x", "y", "z"].iter().enumerate() {
                        let Some(h) = child(p, &format!("{a}_location")) else {
                            continue;
                        };
                        let Some(func) = function::parse_in(doc, h, &mut self.src.approximations)?
                        else {
                            continue;
                        };
                        let c = text(p, &format!("socket_{a}_coordinate"))
                            .or_else(|| text(p, &format!("{a}_coordinate")))
                            .unwrap_or("");
                        let ci = self.coord_ref(p, c)?;
                        comps[k] = Some((ci, func));
                    }
                    PointKind::Moving(Box::new(comps))
                }
                other => {
                    return Err(OsimError::Unsupported {
                        at: location(doc, p),
                        message: format!("path point type {other} is not supported"),
                    });
                }
            };
            points.push(SPoint {
                name: name(p).to_string(),
                body,
                location: loc,
                kind,
            });
        }
        if points.len() < 2 {
            return Err(OsimError::Missing {
                at: location(doc, path),
                what: format!(
                    "path points of muscle `{mname}` (found {}, need 2)",
                    points.len()
                ),
            });
        }
        let mut wraps = Vec::new();
        for w in set_objects(path, "PathWrapSet") {
            let wo = text(w, "wrap_object").unwrap_or("");
            if !self.src.wraps.contains_key(wo) {
                let at = child(w, "wrap_object").unwrap_or(w);
                return Err(self.missing_ref(at, wo, "wrap object"));
            }
            wraps.push(wo.to_string());
        }
        let strain = strain.map(|d| -> Result<f64, OsimError> {
            match tag {
                "Thelen2003Muscle" | "Thelen2003Muscle_Deprecated" => {
                    xml::number(doc, f, "FmaxTendonStrain", Some(d))
                }
                "DeGrooteFregly2016Muscle" => {
                    xml::number(doc, f, "tendon_strain_at_one_norm_force", Some(d))
                }
                _ => match child(f, "TendonForceLengthCurve") {
                    Some(c) => xml::number(doc, c, "strain_at_one_norm_force", Some(d)),
                    None => Ok(d),
                },
            }
        });
        let strain = match strain {
            Some(r) => Some(r?),
            None => None,
        };
        let tau = match tau {
            Some((a, d)) => {
                // Millard 4.x keeps its time constants on the muscle; older files in a
                // MuscleFirstOrderActivationDynamicModel child.
                let holder = child(f, "MuscleFirstOrderActivationDynamicModel").unwrap_or(f);
                Some((
                    xml::number(doc, holder, "activation_time_constant", Some(a))?,
                    xml::number(doc, holder, "deactivation_time_constant", Some(d))?,
                ))
            }
            None => None,
        };
        let m = SMuscle {
            name: mname,
            class: tag.to_string(),
            f_max: xml::number(doc, f, "max_isometric_force", Some(1000.0))?,
            l_opt: xml::number(doc, f, "optimal_fiber_length", Some(0.1))?,
            l_slack: xml::number(doc, f, "tendon_slack_length", Some(0.2))?,
            pennation: xml::number(doc, f, "pennation_angle_at_optimal", Some(0.0))?,
            vmax: xml::number(doc, f, "max_contraction_velocity", Some(10.0))?,
            tau,
            tendon_strain: strain,
            rigid_tendon: xml::boolean(doc, f, "ignore_tendon_compliance", false)?,
            points,
            wraps,
            at: location(doc, f),
        };
        for (v, what) in [
            (m.f_max, "max_isometric_force"),
            (m.l_opt, "optimal_fiber_length"),
        ] {
            if v <= 0.0 {
                return Err(OsimError::BadValue {
                    at: location(doc, child(f, what).unwrap_or(f)),
                    found: v.to_string(),
                    expected: format!("a positive {what}"),
                });
            }
        }
        self.src.muscles.push(m);
        Ok(())
    }
}

/// Objects of a set element (`<X><objects>...</objects></X>`).
fn set_objects_of<'a, 'i>(set: Node<'a, 'i>) -> Vec<Node<'a, 'i>> {
    child(set, "objects")
        .map(|o| elements(o).collect())
        .unwrap_or_default()
}
