//! The frozen, validated model ([`Model`]) and its kinematics.

use std::collections::HashMap;

use crate::Scalar;
use crate::desc::{
    ContactParams, GROUND, JointType, LimitDesc, ModelDescription, MuscleDesc, PathDesc,
    PathPointDesc,
};
use crate::error::ModelError;
use crate::spatial::{Pose, Twist, rotation_twist, translation_twist};

/// A rigid body of the frozen model.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Name.
    pub name: String,
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass in the body frame \[m\].
    pub com: [f64; 2],
    /// Moment of inertia about the centre of mass [kg m²].
    pub inertia: f64,
    /// Index of the joint connecting the body to its parent.
    pub parent_joint: usize,
    /// Out-of-plane coordinate of the body frame (sum of joint `z_offset`s from ground) \[m\].
    pub z: f64,
}

/// Motion of one coordinate within its joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum DofMotion {
    /// Rotation about z at the current frame origin.
    Rotation,
    /// Translation along a unit direction given in the joint frame J.
    Translation([f64; 2]),
}

/// A joint of the frozen model.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Joint {
    pub(crate) kind: JointType,
    /// Parent body, `None` for ground.
    pub(crate) parent: Option<usize>,
    pub(crate) child: usize,
    pub(crate) location: [f64; 2],
    pub(crate) orientation: f64,
    pub(crate) first_dof: usize,
    pub(crate) motions: Vec<DofMotion>,
}

/// A generalized coordinate of the frozen model.
#[derive(Clone, Debug, PartialEq)]
pub struct Coordinate {
    /// Name.
    pub name: String,
    /// Default value [rad or m].
    pub default: f64,
    /// Range `[min, max]` (infinite when unbounded).
    pub range: [f64; 2],
    /// Speed range `[min, max]` (infinite when unbounded).
    pub speed_range: [f64; 2],
    /// True for rotations \[rad\], false for translations \[m\].
    pub rotational: bool,
    /// Index of the joint that owns the coordinate.
    pub joint: usize,
    /// Name of the joint that owns the coordinate.
    pub joint_name: String,
    /// OpenSim path of the coordinate (`/jointset/<joint>/<coordinate>`): the model file's
    /// `opensim_path`, else `/jointset/<joint_name>/<name>`. Storage-file labels are
    /// `<opensim_path>/value` and `<opensim_path>/speed`.
    pub opensim_path: String,
}

/// Plain muscle parameters, as in the model file (see [`MuscleDesc`] for units).
#[derive(Clone, Debug, PartialEq)]
pub struct MuscleParameters {
    /// `F_o` \[N\].
    pub f_max: f64,
    /// `L_o` \[m\].
    pub l_opt: f64,
    /// `L_u` \[m\].
    pub l_slack: f64,
    /// Pennation at `L_o` \[rad\].
    pub pennation_opt: f64,
    /// `v_max` [L_o/s], if given.
    pub vmax: Option<f64>,
    /// Fast-twitch fraction, if given.
    pub ft: Option<f64>,
    /// Activation time constant \[s\], if given.
    pub tau_act: Option<f64>,
    /// Deactivation time constant \[s\], if given.
    pub tau_deact: Option<f64>,
    /// Source tendon strain at `F_o`, if given.
    pub tendon_strain: Option<f64>,
}

/// A path point of a frozen via-point path.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ViaPoint {
    /// Location in its body frame.
    pub(crate) local: [f64; 2],
    /// Out-of-plane coordinate (body z + point z).
    pub(crate) z: f64,
    /// Joints from the path's reference body down to the point's body.
    pub(crate) chain: Vec<usize>,
}

/// A frozen muscle path.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Path {
    MomentArms {
        length_at_zero: f64,
        arms: Vec<(usize, f64)>,
    },
    Polynomial {
        coordinates: Vec<usize>,
        terms: Vec<(f64, Vec<u32>)>,
    },
    ViaPoints {
        /// Lowest common ancestor of the point bodies (`None`: ground); all geometry is computed
        /// in its frame so that the length depends on the crossed coordinates only.
        reference: Option<usize>,
        points: Vec<ViaPoint>,
    },
}

/// The kind of a muscle path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum PathKind {
    /// Constant moment arms.
    MomentArms,
    /// Polynomial (Eq. 38).
    Polynomial,
    /// Via points (Eq. 36).
    ViaPoints,
}

/// A muscle of the frozen model.
#[derive(Clone, Debug, PartialEq)]
pub struct Muscle {
    /// Name.
    pub name: String,
    /// Parameters.
    pub params: MuscleParameters,
    pub(crate) path: Path,
    pub(crate) deps: Vec<usize>,
    pub(crate) valid: Vec<PathRange>,
    /// Points drawn for a polynomial path (`[muscle.path] display`): reference body and points,
    /// as a via-point path's; `None`: not drawn.
    pub(crate) display: Option<(Option<usize>, Vec<ViaPoint>)>,
}

/// Where a muscle path is valid along one coordinate: a fitted polynomial path holds its fit
/// error only inside its fit range (`[muscle.path.fit] ranges`) and extrapolates badly outside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathRange {
    /// Coordinate index.
    pub coordinate: usize,
    /// `[min, max]` \[rad or m\].
    pub range: [f64; 2],
}

/// A coordinate value outside a muscle path's valid range (see [`Model::path_range_violation`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PathRangeViolation {
    /// Muscle name.
    pub muscle: String,
    /// Coordinate name.
    pub coordinate: String,
    /// The path's valid range \[rad or m\].
    pub range: [f64; 2],
    /// The coordinate's value \[rad or m\].
    pub value: f64,
}

impl std::fmt::Display for PathRangeViolation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "`{}` = {} lies outside [{}, {}], where muscle `{}`'s fitted path is valid",
            self.coordinate, self.value, self.range[0], self.range[1], self.muscle
        )
    }
}

impl Muscle {
    /// The coordinate ranges the path is valid in (empty: valid everywhere). Polynomial paths
    /// with a `[fit]` table are valid inside its `ranges`; other paths everywhere.
    pub fn valid_ranges(&self) -> &[PathRange] {
        &self.valid
    }

    /// The kind of the muscle's path.
    pub fn path_kind(&self) -> PathKind {
        match self.path {
            Path::MomentArms { .. } => PathKind::MomentArms,
            Path::Polynomial { .. } => PathKind::Polynomial,
            Path::ViaPoints { .. } => PathKind::ViaPoints,
        }
    }
}

/// A frozen passive joint moment.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Passive {
    pub(crate) coordinate: usize,
    pub(crate) lower: Option<LimitDesc>,
    pub(crate) upper: Option<LimitDesc>,
    pub(crate) stiffness: f64,
    pub(crate) rest: f64,
    pub(crate) damping: f64,
}

/// An ideal actuator of the frozen model.
#[derive(Clone, Debug, PartialEq)]
pub struct Actuator {
    /// Name.
    pub name: String,
    /// Coordinate it drives.
    pub coordinate: usize,
    /// Gain [N m or N per unit control].
    pub optimal_force: f64,
    /// Control bounds.
    pub control_range: [f64; 2],
}

/// A contact sphere of the frozen model.
#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    /// Name.
    pub name: String,
    /// Body index.
    pub body: usize,
    /// Sphere centre in the body frame \[m\].
    pub location: [f64; 2],
    /// Sphere radius \[m\].
    pub radius: f64,
    /// Force law.
    pub law: ContactParams,
    pub(crate) chain: Vec<usize>,
    pub(crate) deps: Vec<usize>,
}

/// A validated, frozen planar model. Coordinates are numbered in joint order (the order of the
/// model file); `q`, `qdot`, `qddot` and generalized forces use that numbering.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub(crate) description: ModelDescription,
    pub(crate) gravity: [f64; 2],
    pub(crate) bodies: Vec<Body>,
    pub(crate) joints: Vec<Joint>,
    pub(crate) coordinates: Vec<Coordinate>,
    /// Per coordinate: the previous coordinate on the chain to the root.
    pub(crate) dof_parent: Vec<Option<usize>>,
    /// Per coordinate: the coordinates on its branch (ancestors, itself, descendants), sorted.
    pub(crate) branch: Vec<Vec<usize>>,
    pub(crate) muscles: Vec<Muscle>,
    pub(crate) passive: Vec<Passive>,
    pub(crate) actuators: Vec<Actuator>,
    pub(crate) contacts: Vec<Contact>,
    coordinate_index: HashMap<String, usize>,
    body_index: HashMap<String, usize>,
}

impl Model {
    /// Validates and freezes a description.
    pub fn new(description: ModelDescription) -> Result<Self, ModelError> {
        description.validate()?;
        let d = &description;
        let body_index: HashMap<String, usize> = d
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| (b.name.clone(), i))
            .collect();
        let body_of = |name: &str| -> Option<usize> {
            if name == GROUND {
                None
            } else {
                Some(body_index[name])
            }
        };

        // Joints, coordinates, dof tree.
        let mut joints = Vec::with_capacity(d.joints.len());
        let mut coordinates = Vec::new();
        let mut dof_parent: Vec<Option<usize>> = Vec::new();
        let mut parent_joint = vec![usize::MAX; d.bodies.len()];
        let mut body_z = vec![0.0; d.bodies.len()];
        for (ji, j) in d.joints.iter().enumerate() {
            let parent = body_of(&j.parent);
            let child = body_index[&j.child];
            parent_joint[child] = ji;
            body_z[child] = parent.map_or(0.0, |p| body_z[p]) + j.z_offset;
            let motions = match j.kind {
                JointType::Revolute => vec![DofMotion::Rotation],
                JointType::Prismatic => {
                    let a = j.axis.unwrap_or([1.0, 0.0]);
                    let n = (a[0] * a[0] + a[1] * a[1]).sqrt();
                    vec![DofMotion::Translation([a[0] / n, a[1] / n])]
                }
                JointType::Planar => vec![
                    DofMotion::Translation([1.0, 0.0]),
                    DofMotion::Translation([0.0, 1.0]),
                    DofMotion::Rotation,
                ],
            };
            let first_dof = coordinates.len();
            // Last coordinate of the parent body's joint.
            let mut prev = parent.map(|p| {
                let pj: &Joint = &joints[parent_joint[p]];
                pj.first_dof + pj.motions.len() - 1
            });
            for (c, m) in j.coordinates.iter().zip(&motions) {
                coordinates.push(Coordinate {
                    name: c.name.clone(),
                    default: c.default,
                    range: c.range.unwrap_or([f64::NEG_INFINITY, f64::INFINITY]),
                    speed_range: c.speed_range.unwrap_or([f64::NEG_INFINITY, f64::INFINITY]),
                    rotational: matches!(m, DofMotion::Rotation),
                    joint: ji,
                    joint_name: j.name.clone(),
                    opensim_path: c
                        .opensim_path
                        .clone()
                        .unwrap_or_else(|| format!("/jointset/{}/{}", j.name, c.name)),
                });
                dof_parent.push(prev);
                prev = Some(coordinates.len() - 1);
            }
            joints.push(Joint {
                kind: j.kind,
                parent,
                child,
                location: j.location,
                orientation: j.orientation,
                first_dof,
                motions,
            });
        }
        let nq = coordinates.len();
        let bodies: Vec<Body> = d
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| Body {
                name: b.name.clone(),
                mass: b.mass,
                com: b.com,
                inertia: b.inertia,
                parent_joint: parent_joint[i],
                z: body_z[i],
            })
            .collect();

        // Branches: ancestors and descendants of every coordinate.
        let ancestors = |k: usize| -> Vec<usize> {
            let mut v = vec![k];
            let mut p = dof_parent[k];
            while let Some(a) = p {
                v.push(a);
                p = dof_parent[a];
            }
            v
        };
        let mut branch: Vec<Vec<usize>> = vec![Vec::new(); nq];
        for k in 0..nq {
            let anc = ancestors(k);
            for &a in &anc {
                branch[k].push(a);
                if a != k {
                    branch[a].push(k);
                }
            }
        }
        for b in &mut branch {
            b.sort_unstable();
            b.dedup();
        }
        let coordinate_index: HashMap<String, usize> = coordinates
            .iter()
            .enumerate()
            .map(|(i, c)| (c.name.clone(), i))
            .collect();

        let mut model = Model {
            description: description.clone(),
            gravity: d.gravity,
            bodies,
            joints,
            coordinates,
            dof_parent,
            branch,
            muscles: Vec::new(),
            passive: Vec::new(),
            actuators: Vec::new(),
            contacts: Vec::new(),
            coordinate_index,
            body_index,
        };

        for m in &d.muscles {
            let muscle = model.compile_muscle(m);
            model.muscles.push(muscle);
        }
        for p in &d.passive {
            model.passive.push(Passive {
                coordinate: model.coordinate_index[&p.coordinate],
                lower: p.lower.clone(),
                upper: p.upper.clone(),
                stiffness: p.stiffness,
                rest: p.rest,
                damping: p.damping,
            });
        }
        for a in &d.actuators {
            model.actuators.push(Actuator {
                name: a.name.clone(),
                coordinate: model.coordinate_index[&a.coordinate],
                optimal_force: a.optimal_force,
                control_range: a.control_range,
            });
        }
        for c in &d.contacts {
            let body = model.body_index[&c.body];
            let chain = model.chain_between(None, Some(body));
            let deps = model.chain_dofs(&chain);
            model.contacts.push(Contact {
                name: c.name.clone(),
                body,
                location: c.location,
                radius: c.radius,
                law: c.law.clone(),
                chain,
                deps,
            });
        }
        model.check_mass_matrix()?;
        Ok(model)
    }

    /// Rejects a model whose mass matrix at the default pose is singular (a coordinate that
    /// moves no mass or inertia): forward simulation and the skeleton rows would fail later.
    fn check_mass_matrix(&self) -> Result<(), ModelError> {
        let n = self.nq();
        if n == 0 {
            return Ok(());
        }
        let mut ws = self.workspace::<f64>();
        let m = self.mass_matrix(&mut ws, &self.default_q());
        let dmax = (0..n).map(|i| m[(i, i)].abs()).fold(0.0, f64::max);
        let light: Vec<String> = (0..n)
            .filter(|&i| m[(i, i)].is_nan() || m[(i, i)] <= 1e-12 * dmax.max(1e-300))
            .map(|i| format!("`{}`", self.coordinates[i].name))
            .collect();
        if light.is_empty() && m.clone().cholesky().is_some() {
            return Ok(());
        }
        Err(ModelError::invalid(
            "mass matrix at the default pose",
            if light.is_empty() {
                "singular".to_string()
            } else {
                format!(
                    "singular: coordinate(s) {} move no mass or inertia",
                    light.join(", ")
                )
            },
            "positive definite (every coordinate moves a body with mass > 0 or inertia > 0)",
        ))
    }

    /// Parses, validates and freezes a TOML model description.
    pub fn from_toml_str(text: &str) -> Result<Self, crate::error::LoadError> {
        let d = ModelDescription::from_toml_str(text)?;
        Ok(Model::new(d)?)
    }

    fn compile_muscle(&self, m: &MuscleDesc) -> Muscle {
        let params = MuscleParameters {
            f_max: m.f_max,
            l_opt: m.l_opt,
            l_slack: m.l_slack,
            pennation_opt: m.pennation_opt,
            vmax: m.vmax,
            ft: m.ft,
            tau_act: m.tau_act,
            tau_deact: m.tau_deact,
            tendon_strain: m.tendon_strain,
        };
        let mut valid = Vec::new();
        let (path, mut deps) = match &m.path {
            PathDesc::MomentArms {
                length_at_zero,
                arms,
            } => {
                let arms: Vec<(usize, f64)> = arms
                    .iter()
                    .map(|a| (self.coordinate_index[&a.coordinate], a.r))
                    .collect();
                let deps = arms.iter().map(|a| a.0).collect();
                (
                    Path::MomentArms {
                        length_at_zero: *length_at_zero,
                        arms,
                    },
                    deps,
                )
            }
            PathDesc::Polynomial(p) => {
                let coordinates: Vec<usize> = p
                    .coordinates
                    .iter()
                    .map(|c| self.coordinate_index[c])
                    .collect();
                let terms = p
                    .terms
                    .iter()
                    .map(|t| (t.coefficient, t.exponents.clone()))
                    .collect();
                let deps = coordinates.clone();
                if let Some(fit) = &p.fit {
                    valid = coordinates
                        .iter()
                        .zip(&fit.ranges)
                        .map(|(&coordinate, &range)| PathRange { coordinate, range })
                        .collect();
                }
                (Path::Polynomial { coordinates, terms }, deps)
            }
            PathDesc::ViaPoints { points } => {
                let (reference, pts, deps) = self.compile_points(points);
                (
                    Path::ViaPoints {
                        reference,
                        points: pts,
                    },
                    deps,
                )
            }
        };
        let display = match &m.path {
            PathDesc::Polynomial(p) if p.display.len() >= 2 => {
                let (reference, pts, _) = self.compile_points(&p.display);
                Some((reference, pts))
            }
            _ => None,
        };
        deps.sort_unstable();
        deps.dedup();
        Muscle {
            name: m.name.clone(),
            params,
            path,
            deps,
            valid,
            display,
        }
    }

    /// Path points on bodies, frozen: their lowest common ancestor (`None`: ground), the points
    /// with their joint chains from it, and the coordinates those chains cross.
    fn compile_points(
        &self,
        points: &[PathPointDesc],
    ) -> (Option<usize>, Vec<ViaPoint>, Vec<usize>) {
        let bodies: Vec<Option<usize>> = points
            .iter()
            .map(|p| {
                if p.body == GROUND {
                    None
                } else {
                    Some(self.body_index[&p.body])
                }
            })
            .collect();
        let reference = bodies
            .iter()
            .skip(1)
            .fold(bodies[0], |acc, &b| self.common_ancestor(acc, b));
        let mut deps = Vec::new();
        let pts = points
            .iter()
            .zip(&bodies)
            .map(|(p, &b)| {
                let chain = self.chain_between(reference, b);
                deps.extend(self.chain_dofs(&chain));
                ViaPoint {
                    local: p.location,
                    z: b.map_or(0.0, |b| self.bodies[b].z) + p.z,
                    chain,
                }
            })
            .collect();
        (reference, pts, deps)
    }

    /// Bodies from `b` up to the root, `b` first (empty for ground).
    fn body_ancestry(&self, mut b: Option<usize>) -> Vec<usize> {
        let mut v = Vec::new();
        while let Some(x) = b {
            v.push(x);
            b = self.joints[self.bodies[x].parent_joint].parent;
        }
        v
    }

    /// Lowest common ancestor of two bodies (`None` = ground).
    fn common_ancestor(&self, a: Option<usize>, b: Option<usize>) -> Option<usize> {
        let anc_a = self.body_ancestry(a);
        let anc_b = self.body_ancestry(b);
        anc_a.into_iter().find(|x| anc_b.contains(x))
    }

    /// Joints from `reference` (an ancestor of `target`, or ground) down to `target`, root first.
    pub(crate) fn chain_between(
        &self,
        reference: Option<usize>,
        target: Option<usize>,
    ) -> Vec<usize> {
        let mut chain = Vec::new();
        let mut b = target;
        while b != reference {
            let x = b.expect("reference is an ancestor of target");
            let j = self.bodies[x].parent_joint;
            chain.push(j);
            b = self.joints[j].parent;
        }
        chain.reverse();
        chain
    }

    /// The coordinates of a chain of joints, sorted.
    pub(crate) fn chain_dofs(&self, chain: &[usize]) -> Vec<usize> {
        let mut v: Vec<usize> = chain
            .iter()
            .flat_map(|&j| {
                let jt = &self.joints[j];
                jt.first_dof..jt.first_dof + jt.motions.len()
            })
            .collect();
        v.sort_unstable();
        v
    }

    // ---------------------------------------------------------------------------------------
    // Names and sizes.

    /// Number of coordinates (degrees of freedom).
    pub fn nq(&self) -> usize {
        self.coordinates.len()
    }

    /// Model name.
    pub fn name(&self) -> &str {
        &self.description.name
    }

    /// The description the model was built from.
    pub fn description(&self) -> &ModelDescription {
        &self.description
    }

    /// Gravity [m/s²].
    pub fn gravity(&self) -> [f64; 2] {
        self.gravity
    }

    /// Coordinates in model order.
    pub fn coordinates(&self) -> &[Coordinate] {
        &self.coordinates
    }

    /// Index of a coordinate by name.
    pub fn coordinate_index(&self, name: &str) -> Option<usize> {
        self.coordinate_index.get(name).copied()
    }

    /// Default coordinate values.
    pub fn default_q(&self) -> Vec<f64> {
        self.coordinates.iter().map(|c| c.default).collect()
    }

    /// Bodies in model order.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// Index of a body by name.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.body_index.get(name).copied()
    }

    /// Muscles in model order.
    pub fn muscles(&self) -> &[Muscle] {
        &self.muscles
    }

    /// Index of a muscle by name.
    pub fn muscle_index(&self, name: &str) -> Option<usize> {
        self.muscles.iter().position(|m| m.name == name)
    }

    /// The first coordinate value of `q` (length nq) outside a muscle path's valid range
    /// ([`Muscle::valid_ranges`]), in muscle order; `None` when every path is valid at `q`.
    pub fn path_range_violation(&self, q: &[f64]) -> Option<PathRangeViolation> {
        self.muscles.iter().find_map(|m| {
            m.valid.iter().find_map(|r| {
                let v = q[r.coordinate];
                (v < r.range[0] || v > r.range[1]).then(|| PathRangeViolation {
                    muscle: m.name.clone(),
                    coordinate: self.coordinates[r.coordinate].name.clone(),
                    range: r.range,
                    value: v,
                })
            })
        })
    }

    /// Actuators in model order (their controls are numbered in this order).
    pub fn actuators(&self) -> &[Actuator] {
        &self.actuators
    }

    /// Contacts in model order.
    pub fn contacts(&self) -> &[Contact] {
        &self.contacts
    }

    /// Total mass \[kg\].
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    // ---------------------------------------------------------------------------------------
    // Kinematics.

    /// Walks a chain of joints starting from `start` (the pose of the chain's first parent
    /// frame), returning the pose of the last child frame. `on_dof(k, twist)` is called for every
    /// coordinate with its twist in the start pose's reference frame.
    #[inline]
    pub(crate) fn walk_chain<T: Scalar>(
        &self,
        start: Pose<T>,
        chain: &[usize],
        q: &[T],
        mut on_dof: impl FnMut(usize, Twist<T>),
    ) -> Pose<T> {
        let mut pose = start;
        for &j in chain {
            let jt = &self.joints[j];
            let o = pose.point_f64(jt.location);
            pose = Pose { origin: o, ..pose }.turned_f64(jt.orientation);
            let rj = pose; // J frame: translations are along its axes
            for (i, m) in jt.motions.iter().enumerate() {
                let k = jt.first_dof + i;
                match m {
                    DofMotion::Rotation => {
                        on_dof(k, rotation_twist(pose.origin));
                        pose = pose.turned(q[k]);
                    }
                    DofMotion::Translation(a) => {
                        let d = rj.rotate_f64(*a);
                        on_dof(k, translation_twist(d));
                        pose = pose.shifted([d[0] * q[k], d[1] * q[k]]);
                    }
                }
            }
        }
        pose
    }

    /// Pose of a body in the ground frame (generic).
    pub fn body_pose<T: Scalar>(&self, q: &[T], body: usize) -> Pose<T> {
        assert_eq!(q.len(), self.nq(), "q has length {}, expected nq", q.len());
        let chain = self.chain_between(None, Some(body));
        self.walk_chain(Pose::identity(), &chain, q, |_, _| {})
    }

    /// Ground-frame position of a point given in a body frame (generic).
    pub fn point_position<T: Scalar>(&self, q: &[T], body: usize, local: [f64; 2]) -> [T; 2] {
        self.body_pose(q, body).point_f64(local)
    }
}
