//! The editable model description: plain serde (TOML) structs, checked by
//! [`ModelDescription::validate`] and frozen into a [`crate::Model`] by [`crate::Model::new`].
//!
//! SI units throughout: m, kg, kg m², rad, N, N m, s. Angles in radians.
//!
//! A model file is a TOML document with `[[body]]`, `[[joint]]` (each with `[[joint.coordinate]]`),
//! `[[muscle]]` (each with a `[muscle.path]`), `[[passive]]`, `[[actuator]]` and `[[contact]]`
//! tables; see `problems/models/*.toml` for complete examples.

use serde::{Deserialize, Serialize};

use crate::error::{ModelError, ParseError};

/// Name of the fixed ground frame, usable as a joint parent and as a path-point body.
pub const GROUND: &str = "ground";

fn default_gravity() -> [f64; 2] {
    [0.0, -9.81]
}

/// A whole planar model: rigid bodies in a tree of joints, muscles, passive joint moments, torque
/// actuators and ground contacts. The plane is x (forward) and y (up); rotations are about +z
/// (counter-clockwise positive).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelDescription {
    /// Model name.
    pub name: String,
    /// Free text: origin of the data, simplifications.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// Gravity vector in the ground frame [m/s²]. Default `[0, -9.81]`.
    pub gravity: [f64; 2],
    /// Rigid bodies (TOML `[[body]]`).
    #[serde(rename = "body")]
    pub bodies: Vec<BodyDesc>,
    /// Joints, each connecting a parent (a body or `"ground"`) to a child body (TOML `[[joint]]`).
    /// A joint's parent must be ground or the child of an earlier joint; the coordinates of the
    /// model are the joints' coordinates in this order.
    #[serde(rename = "joint")]
    pub joints: Vec<JointDesc>,
    /// Muscles (TOML `[[muscle]]`).
    #[serde(rename = "muscle", skip_serializing_if = "Vec::is_empty")]
    pub muscles: Vec<MuscleDesc>,
    /// Passive joint moments (TOML `[[passive]]`).
    #[serde(rename = "passive", skip_serializing_if = "Vec::is_empty")]
    pub passive: Vec<PassiveMomentDesc>,
    /// Ideal torque (or force) actuators (TOML `[[actuator]]`).
    #[serde(rename = "actuator", skip_serializing_if = "Vec::is_empty")]
    pub actuators: Vec<ActuatorDesc>,
    /// Ground contact points (TOML `[[contact]]`).
    #[serde(rename = "contact", skip_serializing_if = "Vec::is_empty")]
    pub contacts: Vec<ContactDesc>,
    /// Where an imported model came from (TOML `[source]`; information only, written by
    /// `hilltop import`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<SourceDesc>,
}

/// Provenance of an imported model: the source file, its hash, the source's name of every
/// coordinate and the approximations made (information only; nothing reads it back).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SourceDesc {
    /// Source file name as given to the importer.
    pub file: String,
    /// SHA-256 of the source file's bytes (lower-case hex).
    pub sha256: String,
    /// Program that wrote the model (name and version).
    pub importer: String,
    /// Every model coordinate with its path in the source (OpenSim `/jointset/<joint>/<coord>`;
    /// `solution.sto` columns `<path>/value` load back onto the source).
    #[serde(rename = "coordinate", skip_serializing_if = "Vec::is_empty")]
    pub coordinates: Vec<SourceCoordinate>,
    /// Source coordinates not in the model, with the value they are locked at.
    #[serde(rename = "locked", skip_serializing_if = "Vec::is_empty")]
    pub locked: Vec<SourceCoordinate>,
    /// Approximations made by the importer, each with its size.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub approximations: Vec<String>,
    /// Warnings of the importer (unsupported elements, dropped items).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// One coordinate of an imported model and its source path.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SourceCoordinate {
    /// Coordinate name (the same in the model and the source).
    pub name: String,
    /// Path in the source model (OpenSim: `/jointset/<joint>/<coordinate>`).
    pub path: String,
    /// Value a locked coordinate is held at [rad or m] (locked coordinates only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
}

impl Default for ModelDescription {
    fn default() -> Self {
        Self {
            name: String::new(),
            description: String::new(),
            gravity: default_gravity(),
            bodies: Vec::new(),
            joints: Vec::new(),
            muscles: Vec::new(),
            passive: Vec::new(),
            actuators: Vec::new(),
            contacts: Vec::new(),
            source: None,
        }
    }
}

/// A rigid body. Its frame origin is at the joint that connects it to its parent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyDesc {
    /// Unique name (not `"ground"`).
    pub name: String,
    /// Mass \[kg\], >= 0.
    pub mass: f64,
    /// Centre of mass in the body frame \[m\].
    pub com: [f64; 2],
    /// Moment of inertia about the z axis through the centre of mass [kg m²], >= 0.
    pub inertia: f64,
}

/// Joint type. The joint frame J is the parent frame moved by `location` and turned by
/// `orientation`; the child body frame is J moved by the joint's coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum JointType {
    /// One rotation `q` \[rad\] about z at the joint centre.
    Revolute,
    /// One translation `q` \[m\] along `axis` (a direction in J).
    Prismatic,
    /// Planar floating joint, three coordinates in this order: translation x, translation y
    /// (both along the axes of J) \[m\], then rotation about z \[rad\] of the translated frame.
    Planar,
}

/// A joint connecting `parent` to `child`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointDesc {
    /// Unique name.
    pub name: String,
    /// Joint type.
    #[serde(rename = "type")]
    pub kind: JointType,
    /// Parent body name or `"ground"`.
    pub parent: String,
    /// Child body name.
    pub child: String,
    /// Joint centre in the parent frame \[m\].
    #[serde(default)]
    pub location: [f64; 2],
    /// Out-of-plane (z) offset of the child frame from the parent frame \[m\]. It does not enter the
    /// dynamics; it keeps 3D muscle path lengths exact (z stays constant under planar motion).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub z_offset: f64,
    /// Fixed rotation of J relative to the parent frame \[rad\].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub orientation: f64,
    /// Prismatic axis in J (normalized on load); required for prismatic joints only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f64; 2]>,
    /// The joint's coordinates (1 for revolute and prismatic, 3 for planar: x, y, rotation).
    #[serde(rename = "coordinate")]
    pub coordinates: Vec<CoordinateDesc>,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// A generalized coordinate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoordinateDesc {
    /// Unique name (matched against reference data columns).
    pub name: String,
    /// The coordinate's path in the OpenSim model it comes from,
    /// `/jointset/<joint>/<coordinate>`: `solution.sto` labels its columns `<path>/value` and
    /// `<path>/speed`, so they load onto that model. Absent: `/jointset/<joint>/<name>` with
    /// this model's joint name. `hilltop import` writes it for every coordinate it keeps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opensim_path: Option<String>,
    /// Default value [rad or m].
    #[serde(default)]
    pub default: f64,
    /// Allowed range `[min, max]` [rad or m]; absent means unbounded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<[f64; 2]>,
    /// Allowed speed range `[min, max]` [rad/s or m/s]; absent means unbounded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_range: Option<[f64; 2]>,
}

/// A muscle: plain parameters (turned into `hilltop-muscle` parameters by the caller; field names
/// match `hilltop_muscle::MuscleParams`) and its path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleDesc {
    /// Unique name.
    pub name: String,
    /// Maximum isometric force `F_o` \[N\].
    pub f_max: f64,
    /// Optimal fiber (CC) length `L_o` \[m\].
    pub l_opt: f64,
    /// Tendon (SEC) slack length `L_u` \[m\].
    pub l_slack: f64,
    /// Pennation angle at optimal fiber length \[rad\].
    #[serde(default)]
    pub pennation_opt: f64,
    /// Maximum shortening velocity [L_o/s], if the source gives one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vmax: Option<f64>,
    /// Fast-twitch fiber fraction `FT` in [0, 1], if known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ft: Option<f64>,
    /// Activation time constant \[s\], if the source gives one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tau_act: Option<f64>,
    /// Deactivation time constant \[s\], if the source gives one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tau_deact: Option<f64>,
    /// Tendon strain at `F_o` in the source model [-], if given (information only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tendon_strain: Option<f64>,
    /// The path giving the origin-to-insertion length `L_m(q)`.
    pub path: PathDesc,
}

/// How a muscle's length `L_m(q)` depends on the pose (chapter Eqs. 36-39).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum PathDesc {
    /// Constant moment arms (first-degree Eq. 38): `L_m = length_at_zero - sum_j r_j q_j`, so that
    /// the moment arm about coordinate j is `r_j` (Eq. 39).
    MomentArms {
        /// `L_m` at q = 0 \[m\].
        length_at_zero: f64,
        /// The moment arms.
        arms: Vec<MomentArmDesc>,
    },
    /// Polynomial length (Eq. 38): `L_m = sum_i a_i prod_j q_j^p_ij`; moment arms `-dL_m/dq_j`
    /// (Eq. 39).
    Polynomial(PolynomialPathDesc),
    /// Path points fixed on bodies (Eq. 36): `L_m = sum |p_{i+1} - p_i|`, origin first.
    ViaPoints {
        /// At least two points, origin to insertion.
        points: Vec<PathPointDesc>,
    },
}

/// One constant moment arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MomentArmDesc {
    /// Coordinate name.
    pub coordinate: String,
    /// Moment arm \[m\] (or [-] for a translational coordinate): positive when the muscle force
    /// drives the coordinate positive.
    pub r: f64,
}

/// A polynomial path (Eq. 38) over a few coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolynomialPathDesc {
    /// The coordinates the polynomial reads (M in Eq. 38).
    pub coordinates: Vec<String>,
    /// The terms (N in Eq. 38).
    pub terms: Vec<PolynomialTerm>,
    /// Where the polynomial was fitted and how well (see [`crate::fit`]). Its `ranges` are
    /// where the path is valid: problems tighten coordinate bounds to them
    /// ([`crate::Muscle::valid_ranges`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<FitInfo>,
    /// Points drawn by `hilltop animate` (the replaced geometry's path points, origin to
    /// insertion); never used for the length. Empty: the path is not drawn.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub display: Vec<PathPointDesc>,
}

/// One term `a_i prod_j q_j^p_ij`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolynomialTerm {
    /// Coefficient `a_i` [m / unit^sum p].
    pub coefficient: f64,
    /// Exponents `p_ij`, one per coordinate of the path.
    pub exponents: Vec<u32>,
}

/// Provenance of a fitted polynomial path: range and errors against the geometry it replaces.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitInfo {
    /// Fitted range of each coordinate `[min, max]` \[rad or m\], also the range where the
    /// path is valid (it extrapolates badly outside).
    pub ranges: Vec<[f64; 2]>,
    /// RMS length error over the fit grid \[m\].
    pub rms_length_error: f64,
    /// Maximum length error over the fit grid \[m\].
    pub max_length_error: f64,
    /// RMS moment-arm error over the fit grid \[m\].
    pub rms_moment_arm_error: f64,
    /// Maximum moment-arm error over the fit grid \[m\].
    pub max_moment_arm_error: f64,
}

/// A path point fixed on a body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathPointDesc {
    /// Body name or `"ground"`.
    pub body: String,
    /// Location in the body frame \[m\].
    pub location: [f64; 2],
    /// Out-of-plane coordinate in the body frame \[m\] (constant under planar motion; it only
    /// lengthens segments, keeping 3D lengths exact).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub z: f64,
}

/// Smooth passive moment on one coordinate:
/// `tau = k_lo exp(-(q - q_lo)/w_lo) - k_up exp((q - q_up)/w_up) - k (q - q_rest) - c qdot`.
/// Every term is C-infinity; each limit term equals its stiffness at its limit angle and decays
/// by a factor e per width inside the range.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassiveMomentDesc {
    /// Coordinate name.
    pub coordinate: String,
    /// Lower limit (pushes the coordinate up).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower: Option<LimitDesc>,
    /// Upper limit (pushes the coordinate down).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper: Option<LimitDesc>,
    /// Linear stiffness `k` [N m/rad or N/m], default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub stiffness: f64,
    /// Rest value `q_rest` of the linear spring.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rest: f64,
    /// Linear damping `c` [N m s/rad or N s/m], default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub damping: f64,
}

/// One exponential joint limit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitDesc {
    /// Limit value `q_lo` or `q_up` [rad or m].
    pub position: f64,
    /// Moment at the limit [N m or N], > 0.
    pub stiffness: f64,
    /// Decay width [rad or m], > 0.
    pub width: f64,
}

/// Ideal actuator on one coordinate: generalized force `optimal_force * u`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorDesc {
    /// Unique name.
    pub name: String,
    /// Coordinate name.
    pub coordinate: String,
    /// Gain [N m or N per unit control], > 0.
    pub optimal_force: f64,
    /// Control bounds `[min, max]`, default `[-1, 1]`.
    #[serde(default = "default_control_range")]
    pub control_range: [f64; 2],
}

fn default_control_range() -> [f64; 2] {
    [-1.0, 1.0]
}

/// A contact sphere (a point when `radius = 0`) on a body against the horizontal ground line
/// `y = ground_height`. See [`crate::contact`] for the force law.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactDesc {
    /// Unique name.
    pub name: String,
    /// Body name.
    pub body: String,
    /// Sphere centre in the body frame \[m\].
    pub location: [f64; 2],
    /// Sphere radius \[m\], >= 0.
    #[serde(default)]
    pub radius: f64,
    /// Force law parameters (TOML inline table `law = { stiffness = ..., ... }`); defaults if
    /// absent.
    #[serde(default)]
    pub law: ContactParams,
}

/// Smooth contact law parameters (see [`crate::contact`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactParams {
    /// Stiffness `k` [N/m^n], > 0. Default 1e5.
    pub stiffness: f64,
    /// Exponent `n` of the penetration (1.5 for Hertz), >= 1. Default 1.5.
    pub exponent: f64,
    /// Hunt-Crossley dissipation `d` [s/m], >= 0. Default 1.
    pub dissipation: f64,
    /// Softplus width `eps` of the penetration \[m\], > 0. Default 1e-3.
    pub smoothing: f64,
    /// Softplus width `eta` of the Hunt-Crossley factor [-], > 0. Default 0.01.
    pub rate_smoothing: f64,
    /// Coulomb friction coefficient `mu` [-], >= 0. Default 0.8.
    pub friction: f64,
    /// Slip speed `v_t` of the tanh friction regularization [m/s], > 0. Default 0.05.
    pub transition_velocity: f64,
    /// Viscous friction `mu_v` [s/m] (force per unit normal force per unit slip speed), >= 0.
    /// Default 0.
    pub viscous_friction: f64,
    /// Ground height \[m\]. Default 0.
    pub ground_height: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            stiffness: 1e5,
            exponent: 1.5,
            dissipation: 1.0,
            smoothing: 1e-3,
            rate_smoothing: 0.01,
            friction: 0.8,
            transition_velocity: 0.05,
            viscous_friction: 0.0,
            ground_height: 0.0,
        }
    }
}

impl ContactParams {
    /// Checks every parameter's sign and finiteness.
    pub fn validate(&self) -> Result<(), ModelError> {
        let checks: [(&str, f64, bool, &str); 9] = [
            ("stiffness", self.stiffness, self.stiffness > 0.0, "> 0"),
            ("exponent", self.exponent, self.exponent >= 1.0, ">= 1"),
            (
                "dissipation",
                self.dissipation,
                self.dissipation >= 0.0,
                ">= 0",
            ),
            ("smoothing", self.smoothing, self.smoothing > 0.0, "> 0"),
            (
                "rate_smoothing",
                self.rate_smoothing,
                self.rate_smoothing > 0.0,
                "> 0",
            ),
            ("friction", self.friction, self.friction >= 0.0, ">= 0"),
            (
                "transition_velocity",
                self.transition_velocity,
                self.transition_velocity > 0.0,
                "> 0",
            ),
            (
                "viscous_friction",
                self.viscous_friction,
                self.viscous_friction >= 0.0,
                ">= 0",
            ),
            ("ground_height", self.ground_height, true, "finite"),
        ];
        for (name, value, ok, expected) in checks {
            if !value.is_finite() || !ok {
                return Err(ModelError::invalid(
                    format!("contact parameter `{name}`"),
                    format!("{value}"),
                    expected,
                ));
            }
        }
        Ok(())
    }
}

impl ModelDescription {
    /// Parses a TOML model description (no validation; see [`ModelDescription::validate`]).
    /// Errors carry the line and column of the offending TOML.
    pub fn from_toml_str(text: &str) -> Result<Self, ParseError> {
        toml::from_str(text).map_err(|e| ParseError::from_toml(text, e))
    }

    /// Writes the description as TOML.
    pub fn to_toml_string(&self) -> Result<String, ParseError> {
        toml::to_string(self).map_err(|e| ParseError::Serialize(e.to_string()))
    }

    /// [`Self::to_toml_string`] laid out for reading: path points and polynomial terms one
    /// inline table per line, `[source]` string arrays one element per line (the shipped model
    /// files and `hilltop import` use it).
    pub fn to_toml_readable(&self) -> Result<String, ParseError> {
        Ok(compact(&self.to_toml_string()?))
    }

    /// Checks names, references and values; the first problem is reported with what was found
    /// and what was expected. [`crate::Model::new`] calls this.
    pub fn validate(&self) -> Result<(), ModelError> {
        crate::validate::validate(self)
    }
}

/// Rewrites runs of `[[muscle.path.terms]]` / `[[muscle.path.points]]` tables as one inline
/// array (one table per line), and long `[source]` string arrays one element per line.
fn compact(text: &str) -> String {
    let mut out = String::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        // Long string arrays of [source]: one element per line.
        if let Some(rest) = ["approximations = [\"", "warnings = [\""]
            .iter()
            .find_map(|k| line.strip_prefix(k).map(|r| (k, r)))
        {
            let (key, body) = rest;
            let body = body.strip_suffix("\"]").unwrap_or(body);
            out.push_str(&key[..key.len() - 1]);
            out.push('\n');
            let mut start = 0;
            let bytes = body.as_bytes();
            let mut i = 0;
            while i + 3 < bytes.len() + 1 {
                if bytes[i..].starts_with(b"\", \"") && (i == 0 || bytes[i - 1] != b'\\') {
                    out.push_str(&format!("    \"{}\",\n", &body[start..i]));
                    start = i + 4;
                    i += 4;
                } else {
                    i += 1;
                }
            }
            out.push_str(&format!("    \"{}\",\n]\n", &body[start..]));
            continue;
        }
        let key = match line.trim() {
            "[[muscle.path.terms]]" => "terms",
            "[[muscle.path.points]]" => "points",
            _ => {
                out.push_str(line);
                out.push('\n');
                continue;
            }
        };
        let header = line.trim().to_string();
        let mut items = Vec::new();
        let mut current = vec![];
        loop {
            match lines.peek() {
                Some(l) if l.trim().is_empty() => {
                    lines.next();
                }
                Some(l) if l.trim() == header => {
                    lines.next();
                    items.push(std::mem::take(&mut current));
                }
                Some(l) if !l.trim_start().starts_with('[') => {
                    current.push(l.trim().to_string());
                    lines.next();
                }
                _ => break,
            }
        }
        items.push(current);
        out.push_str(&format!("{key} = [\n"));
        for it in items {
            out.push_str(&format!("    {{ {} }},\n", it.join(", ")));
        }
        out.push_str("]\n\n");
    }
    out
}
