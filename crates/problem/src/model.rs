//! The model part of a problem: the skeleton (a hilltop-body model file or inline description),
//! one hilltop-muscle [`Muscle`] per body muscle (formalism and parameters resolved from the
//! model file, `[model.defaults]`, library entries and per-muscle overrides), and the implicit
//! dynamics handed to hilltop-collocation.
//!
//! [`build_dynamics`] is the single place that turns a [`ResolvedModel`] into collocation terms
//! (hilltop-model's residual pieces through hilltop-collocation's musculoskeletal adapter).
//! [`builtin_dynamics`] maps models shaped like hilltop-collocation's two hand-written test
//! models (issue 4's hanging mass and pendulum) onto those, renamed to hilltop-model's variable
//! names, so the same problem can be solved both ways and compared.

use std::sync::Arc;

use hilltop_body::{JointType, ModelDescription, PathDesc};
use hilltop_collocation::Model as Dynamics;
use hilltop_collocation::models::{HangingMass, Pendulum, PendulumMuscle, default_muscle};
use hilltop_collocation::musculoskeletal::musculoskeletal_model;
use hilltop_model::MusculoskeletalModel;
use hilltop_muscle::{Muscle, MuscleModel, MuscleParams};

use super::schema::MuscleDefaults;

/// The resolved model: skeleton, muscles, and where they came from.
#[derive(Clone, Debug)]
pub struct ResolvedModel {
    /// The description (as read; muscles' parameters as in the file).
    pub description: ModelDescription,
    /// The frozen skeleton.
    pub body: Arc<hilltop_body::Model>,
    /// One muscle per body muscle, in body order, with the problem's formalism and parameters.
    pub muscles: Vec<Muscle>,
    /// `file <path>` or `inline`.
    pub origin: String,
}

impl ResolvedModel {
    /// Coordinate names in model order.
    pub fn coordinate_names(&self) -> Vec<String> {
        self.body
            .coordinates()
            .iter()
            .map(|c| c.name.clone())
            .collect()
    }
    /// Muscle names in model order.
    pub fn muscle_names(&self) -> Vec<String> {
        self.body.muscles().iter().map(|m| m.name.clone()).collect()
    }
    /// Actuator names in model order.
    pub fn actuator_names(&self) -> Vec<String> {
        self.body
            .actuators()
            .iter()
            .map(|a| a.name.clone())
            .collect()
    }
    /// The joint that owns coordinate `k` (this model's name; storage-file labels use the
    /// coordinate's `opensim_path`).
    pub fn joint_of(&self, k: usize) -> &str {
        &self.body.coordinates()[k].joint_name
    }
}

/// State name of coordinate `c`'s value (hilltop-model convention).
pub fn coordinate_state(c: &str) -> String {
    c.to_string()
}
/// State name of coordinate `c`'s speed.
pub fn speed_state(c: &str) -> String {
    format!("{c}_dot")
}
/// State name of muscle `m`'s activation.
pub fn activation_state(m: &str) -> String {
    format!("{m}_a")
}
/// State name of muscle `m`'s normalized fiber length `L_CC / L_o`.
pub fn fiber_state(m: &str) -> String {
    format!("{m}_l")
}
/// Control name of muscle `m`'s excitation.
pub fn excitation_control(m: &str) -> String {
    format!("{m}_e")
}
/// Residual row of coordinate `c`'s equation of motion.
pub fn dynamics_row(c: &str) -> String {
    format!("dynamics/{c}")
}
/// Residual row of muscle `m`'s activation dynamics (Eq. 40).
pub fn activation_row(m: &str) -> String {
    format!("activation/{m}")
}
/// Residual row of muscle `m`'s contraction dynamics (Eq. 41).
pub fn contraction_row(m: &str) -> String {
    format!("contraction/{m}")
}

/// The hilltop-muscle parameters of a body muscle before per-muscle overrides: the model file's
/// numbers, `defaults` where it gives none (the same rule as hilltop-model's `MuscleMapping`).
pub fn base_params(p: &hilltop_body::MuscleParameters, d: &MuscleDefaults) -> MuscleParams {
    MuscleParams {
        f_max: p.f_max,
        l_opt: p.l_opt,
        l_slack: p.l_slack,
        pennation_opt: p.pennation_opt,
        vmax: p.vmax.unwrap_or(d.vmax),
        ft: p.ft.unwrap_or(d.ft),
        u0: p.tendon_strain.unwrap_or(d.u0),
        tau_act: p.tau_act,
        tau_deact: p.tau_deact,
        ..MuscleParams::DEFAULT
    }
}

/// The implicit dynamics of a resolved model, with hilltop-model's variable names, and a note
/// on how they were made.
#[derive(Clone, Debug)]
pub struct BuiltDynamics {
    /// The collocation model.
    pub dynamics: Arc<Dynamics>,
    /// How it was built (for summaries).
    pub backend: String,
}

/// Turns the resolved model into collocation terms: hilltop-model's implicit residual pieces
/// through hilltop-collocation's musculoskeletal adapter (one term per piece).
pub fn build_dynamics(m: &ResolvedModel) -> Result<BuiltDynamics, String> {
    let msk = MusculoskeletalModel::with_muscles((*m.body).clone(), m.muscles.clone())
        .map_err(|e| e.to_string())?;
    let dynamics =
        musculoskeletal_model(m.body.name(), Arc::new(msk)).map_err(|e| e.to_string())?;
    Ok(BuiltDynamics {
        dynamics: Arc::new(dynamics),
        backend: "hilltop-model pieces (hilltop-body skeleton, hilltop-muscle muscles)".into(),
    })
}

/// The same dynamics through hilltop-collocation's hand-written test models (issue 4's hanging
/// mass and pendulum), for models shaped like them: the independent second way of solving
/// those problems (issue 5). Other models are refused with the reason.
pub fn builtin_dynamics(m: &ResolvedModel) -> Result<BuiltDynamics, String> {
    builtin_bridge(m)
}

const NOT_BUILTIN: &str = "this model is not one of hilltop-collocation's built-in test \
     models (hanging mass, pendulum)";

fn builtin_bridge(m: &ResolvedModel) -> Result<BuiltDynamics, String> {
    let d = &m.description;
    let refuse = |why: String| Err(format!("{NOT_BUILTIN} ({why})"));
    if d.bodies.len() != 1 || d.joints.len() != 1 {
        return refuse(format!(
            "{} bodies and {} joints; the built-in models have one of each",
            d.bodies.len(),
            d.joints.len()
        ));
    }
    if !d.passive.is_empty() || !d.actuators.is_empty() || !d.contacts.is_empty() {
        return refuse("passive moments, actuators or contacts".into());
    }
    let (body, joint) = (&d.bodies[0], &d.joints[0]);
    if joint.parent != hilltop_body::GROUND || joint.orientation != 0.0 {
        return refuse("the joint must hang from ground without orientation".into());
    }
    let g = d.gravity;
    let coord = &joint.coordinates[0].name;
    // Every muscle must be the default muscle with its own F_o, L_o, L_u, FT.
    let mut plain = Vec::new();
    for (i, mu) in m.muscles.iter().enumerate() {
        let p = mu.params;
        let want = default_muscle(p.f_max, p.l_opt, p.l_slack, p.ft).map_err(|e| e.to_string())?;
        let model_ok = MuscleModel {
            pennation: want.model.pennation,
            ..mu.model
        } == want.model
            && (mu.model.pennation == want.model.pennation || p.pennation_opt == 0.0);
        if p != want.params || !model_ok {
            return refuse(format!(
                "muscle `{}` differs from the built-in models' default muscle (only f_max, \
                 l_opt, l_slack and ft may be set)",
                d.muscles[i].name
            ));
        }
        plain.push(p);
    }
    let (dynamics, backend) = match joint.kind {
        JointType::Prismatic => {
            let axis = joint.axis.unwrap_or([0.0, 0.0]);
            let norm = (axis[0] * axis[0] + axis[1] * axis[1]).sqrt();
            let g_along = (g[0] * axis[0] + g[1] * axis[1]) / norm;
            let g_across = (g[1] * axis[0] - g[0] * axis[1]) / norm;
            if !(norm > 0.0 && g_along.is_finite() && g_across == 0.0) {
                return refuse(format!(
                    "the hanging mass needs gravity along the slider axis, found {g:?}"
                ));
            }
            if d.muscles.len() != 1 || !is_identity_path(&d.muscles[0].path, coord) {
                return refuse(
                    "the hanging mass has one muscle whose length is the coordinate (L_m = y)"
                        .into(),
                );
            }
            let p = plain[0];
            let hm = HangingMass {
                mass: body.mass,
                f_max: p.f_max,
                l_opt: p.l_opt,
                l_slack: p.l_slack,
                ft: p.ft,
                gravity: g_along,
                ..HangingMass::default()
            };
            let model = hm.model().map_err(|e| e.to_string())?;
            let mname = &d.muscles[0].name;
            let states = [
                coordinate_state(coord),
                speed_state(coord),
                activation_state(mname),
                fiber_state(mname),
            ];
            let residuals = [
                format!("kinematics/{coord}"),
                dynamics_row(coord),
                activation_row(mname),
                contraction_row(mname),
            ];
            let controls = [excitation_control(mname)];
            (
                rename(model, &states, &controls, &residuals),
                "hilltop-collocation built-in hanging mass",
            )
        }
        JointType::Revolute => {
            if g[0] != 0.0 || g[1].is_nan() || g[1] > 0.0 || body.com[0] != 0.0 || body.com[1] > 0.0
            {
                return refuse(format!(
                    "the pendulum needs gravity [0, -g] and the centre of mass straight below \
                     the joint at q = 0, found gravity {g:?} and centre of mass {:?}",
                    body.com
                ));
            }
            let mut muscles = Vec::new();
            for (i, md) in d.muscles.iter().enumerate() {
                match &md.path {
                    PathDesc::MomentArms {
                        length_at_zero,
                        arms,
                    } if arms.len() == 1 && &arms[0].coordinate == coord => {
                        muscles.push(PendulumMuscle {
                            moment_arm: arms[0].r,
                            length_at_zero: *length_at_zero,
                            f_max: plain[i].f_max,
                            l_opt: plain[i].l_opt,
                            l_slack: plain[i].l_slack,
                            ft: plain[i].ft,
                        });
                    }
                    _ => {
                        return refuse(format!(
                            "muscle `{}` needs a constant moment arm about `{coord}`",
                            md.name
                        ));
                    }
                }
            }
            let pend = Pendulum {
                mass: body.mass,
                com: -body.com[1],
                inertia_com: body.inertia,
                muscles,
                gravity: -g[1],
                ..Pendulum::default()
            };
            let model = pend.model().map_err(|e| e.to_string())?;
            let mut states = vec![coordinate_state(coord), speed_state(coord)];
            let mut residuals = vec![format!("kinematics/{coord}"), dynamics_row(coord)];
            let mut controls = Vec::new();
            for md in &d.muscles {
                states.push(activation_state(&md.name));
                states.push(fiber_state(&md.name));
                residuals.push(activation_row(&md.name));
                residuals.push(contraction_row(&md.name));
                controls.push(excitation_control(&md.name));
            }
            (
                rename(model, &states, &controls, &residuals),
                "hilltop-collocation built-in pendulum",
            )
        }
        _ => return refuse("a planar joint".into()),
    };
    // Default path bounds from the model file's coordinate ranges.
    let mut dynamics = dynamics;
    let c = &m.body.coordinates()[0];
    set_bounds(&mut dynamics, &coordinate_state(coord), c.range);
    set_bounds(&mut dynamics, &speed_state(coord), c.speed_range);
    Ok(BuiltDynamics {
        dynamics: Arc::new(dynamics),
        backend: backend.to_string(),
    })
}

fn set_bounds(m: &mut Dynamics, name: &str, r: [f64; 2]) {
    if let Some(v) = m.states.iter_mut().find(|v| v.name == name) {
        v.bounds = hilltop_collocation::Bounds::new(r[0], r[1]);
    }
}

fn is_identity_path(p: &PathDesc, coord: &str) -> bool {
    match p {
        PathDesc::Polynomial(poly) => {
            poly.coordinates.len() == 1
                && poly.coordinates[0] == coord
                && poly.terms.len() == 1
                && poly.terms[0].coefficient == 1.0
                && poly.terms[0].exponents == [1]
        }
        PathDesc::MomentArms {
            length_at_zero,
            arms,
        } => {
            *length_at_zero == 0.0
                && arms.len() == 1
                && arms[0].coordinate == coord
                && arms[0].r == -1.0
        }
        _ => false,
    }
}

fn rename(
    mut m: Dynamics,
    states: &[String],
    controls: &[String],
    residuals: &[String],
) -> Dynamics {
    debug_assert_eq!(m.states.len(), states.len());
    for (v, n) in m.states.iter_mut().zip(states) {
        v.name = n.clone();
    }
    for (v, n) in m.controls.iter_mut().zip(controls) {
        v.name = n.clone();
    }
    for (r, n) in m.residuals.iter_mut().zip(residuals) {
        *r = n.clone();
    }
    m
}
