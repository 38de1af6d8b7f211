//! The assembled model: a hilltop-body skeleton plus one hilltop-muscle `Muscle` per body muscle,
//! and the layout of its states, controls and residual rows.

use hilltop_body::{Model, MuscleParameters};
use hilltop_muscle::{Muscle, MuscleModel, MuscleParams};
use serde::{Deserialize, Serialize};

use crate::error::ModelError;

/// How a body muscle's plain [`MuscleParameters`] become hilltop-muscle [`MuscleParams`].
///
/// Fields the body model gives are used as given:
/// - `f_max` (F_o), `l_opt` (L_o), `l_slack` (L_u), `pennation_opt` (theta_o, Eq. 5);
/// - `vmax` [L_o/s] when the model gives one (OpenSim's `max_contraction_velocity`, 10 in arm26
///   and gait2d), else [`MuscleMapping::default_vmax`] (12 L_o/s: the chapter's typical range is
///   9-13, and 12 is the design card's value);
/// - `ft` when given, else [`MuscleMapping::default_ft`] (0.5, no fiber-type data);
/// - `tau_act`, `tau_deact` when given override Eqs. 14-15 (hilltop-muscle's `tau_act`,
///   `tau_deact`); else the time constants follow from FT (Eqs. 14-15);
/// - `tendon_strain` (the source's tendon strain at F_o) becomes `U_0` of Eq. 7 when given, else
///   [`MuscleMapping::default_u0`] (0.04, the chapter's traditional value).
///
/// Every other number (K_0, W_2, C_ecc, A_H, B_H, ...) is hilltop-muscle's default
/// ([`MuscleParams::DEFAULT`]), and the formalism is [`MuscleMapping::model`] for every muscle.
/// To set parameters per muscle, build the muscles yourself and use
/// [`MusculoskeletalModel::with_muscles`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MuscleMapping {
    /// Formalism of every muscle. Default: [`MuscleModel::default`], the design card's choice
    /// (K0-regularized quadratic SEC, Gaussian FL, Hatze FV, no PEC, no activation scaling);
    /// pennation (Eqs. 3-5) is on, which changes nothing for muscles with `pennation_opt = 0`.
    pub model: MuscleModel,
    /// `v_max` [L_o/s] for muscles whose model gives none. Default 12.
    pub default_vmax: f64,
    /// Fast-twitch fraction for muscles whose model gives none. Default 0.5.
    pub default_ft: f64,
    /// SEC strain at F_o, `U_0` (Eq. 7), for muscles whose model gives no tendon strain.
    /// Default 0.04.
    pub default_u0: f64,
}

impl Default for MuscleMapping {
    fn default() -> Self {
        MuscleMapping {
            model: MuscleModel::default(),
            default_vmax: 12.0,
            default_ft: 0.5,
            default_u0: 0.04,
        }
    }
}

impl MuscleMapping {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |field, value, expected| {
            Err(ModelError::InvalidMapping {
                field,
                value,
                expected,
            })
        };
        if !(self.default_vmax.is_finite() && self.default_vmax > 0.0) {
            return bad("default_vmax", self.default_vmax, "a finite number > 0");
        }
        if !(self.default_ft.is_finite() && (0.0..=1.0).contains(&self.default_ft)) {
            return bad("default_ft", self.default_ft, "a fraction in [0, 1]");
        }
        if !(self.default_u0.is_finite() && self.default_u0 > 0.0) {
            return bad("default_u0", self.default_u0, "a finite number > 0");
        }
        self.model.validate().map_err(|source| ModelError::Muscle {
            muscle: "(every muscle)".into(),
            source,
        })
    }

    /// The hilltop-muscle parameters of one body muscle (not yet validated).
    pub fn params(&self, p: &MuscleParameters) -> MuscleParams {
        MuscleParams {
            f_max: p.f_max,
            l_opt: p.l_opt,
            l_slack: p.l_slack,
            pennation_opt: p.pennation_opt,
            vmax: p.vmax.unwrap_or(self.default_vmax),
            ft: p.ft.unwrap_or(self.default_ft),
            u0: p.tendon_strain.unwrap_or(self.default_u0),
            tau_act: p.tau_act,
            tau_deact: p.tau_deact,
            ..MuscleParams::DEFAULT
        }
    }
}

/// A planar skeleton ([`hilltop_body::Model`]) driven by Hill muscles ([`hilltop_muscle::Muscle`],
/// one per body muscle, same order), ideal actuators and ground contact.
///
/// # State, control and residual layout
/// With `nq` coordinates, `nm` muscles and `na` actuators (all in body-model order):
///
/// | vector | entries | index of entry `k` / muscle `m` / actuator `j` | units |
/// |---|---|---|---|
/// | state `x` (`2 nq + 2 nm`) | `q`, `qd`, `a`, `l = L_CC / L_o` | `k`, `nq + k`, `2 nq + m`, `2 nq + nm + m` | rad or m, rad/s or m/s, -, - |
/// | control `u` (`nm + na`) | excitation `e`, actuator control | `m`, `nm + j` | -, - |
/// | residual `F(x, xdot, u)` (`2 nq + 2 nm`) | kinematics, skeleton, activation, contraction | same as `x` | rad/s or m/s, N m or N, 1/s, - |
///
/// Names: states `<coordinate>`, `<coordinate>_dot`, `<muscle>_a`, `<muscle>_l`; controls
/// `<muscle>_e`, `<actuator>`; residual rows `kinematics/<coordinate>`,
/// `dynamics/<coordinate>`, `activation/<muscle>`, `contraction/<muscle>`.
#[derive(Clone, Debug)]
pub struct MusculoskeletalModel {
    body: Model,
    muscles: Vec<Muscle<f64>>,
    state_names: Vec<String>,
    control_names: Vec<String>,
    residual_names: Vec<String>,
    pub(crate) pieces: Vec<crate::implicit::Piece>,
    /// Identity for per-thread scratch caches (clones share it: same shapes).
    pub(crate) id: u64,
}

static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

impl MusculoskeletalModel {
    /// Builds the muscles from the body model's parameters with `mapping` and validates them.
    /// Errors name the muscle and the parameter.
    pub fn new(body: Model, mapping: &MuscleMapping) -> Result<Self, ModelError> {
        mapping.validate()?;
        let muscles = body
            .muscles()
            .iter()
            .map(|m| {
                Muscle::new(mapping.params(&m.params), mapping.model).map_err(|source| {
                    ModelError::Muscle {
                        muscle: m.name.clone(),
                        source,
                    }
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Self::with_muscles(body, muscles)
    }

    /// Uses the given muscles (one per body muscle, in body order), e.g. with per-muscle
    /// parameter overrides or parameter-library values. Validates each.
    pub fn with_muscles(body: Model, muscles: Vec<Muscle<f64>>) -> Result<Self, ModelError> {
        if muscles.len() != body.muscles().len() {
            return Err(ModelError::MuscleList(format!(
                "{} muscles given, the body model `{}` has {} (expected one per body muscle, in body order)",
                muscles.len(),
                body.name(),
                body.muscles().len()
            )));
        }
        for (m, bm) in muscles.iter().zip(body.muscles()) {
            m.validate().map_err(|source| ModelError::Muscle {
                muscle: bm.name.clone(),
                source,
            })?;
        }
        let coords: Vec<&str> = body.coordinates().iter().map(|c| c.name.as_str()).collect();
        let mnames: Vec<&str> = body.muscles().iter().map(|m| m.name.as_str()).collect();
        let mut state_names: Vec<String> = coords.iter().map(|c| c.to_string()).collect();
        state_names.extend(coords.iter().map(|c| format!("{c}_dot")));
        state_names.extend(mnames.iter().map(|m| format!("{m}_a")));
        state_names.extend(mnames.iter().map(|m| format!("{m}_l")));
        let mut control_names: Vec<String> = mnames.iter().map(|m| format!("{m}_e")).collect();
        control_names.extend(body.actuators().iter().map(|a| a.name.clone()));
        let mut residual_names: Vec<String> =
            coords.iter().map(|c| format!("kinematics/{c}")).collect();
        residual_names.extend(coords.iter().map(|c| format!("dynamics/{c}")));
        residual_names.extend(mnames.iter().map(|m| format!("activation/{m}")));
        residual_names.extend(mnames.iter().map(|m| format!("contraction/{m}")));
        let mut model = MusculoskeletalModel {
            body,
            muscles,
            state_names,
            control_names,
            residual_names,
            pieces: Vec::new(),
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        };
        model.pieces = crate::implicit::build_pieces(&model);
        Ok(model)
    }

    /// The skeleton.
    pub fn body(&self) -> &Model {
        &self.body
    }

    /// The muscles, in body order.
    pub fn muscles(&self) -> &[Muscle<f64>] {
        &self.muscles
    }

    /// Muscle `m`'s name (the body model's).
    pub fn muscle_name(&self, m: usize) -> &str {
        &self.body.muscles()[m].name
    }

    /// Number of coordinates `nq`.
    pub fn nq(&self) -> usize {
        self.body.nq()
    }

    /// Number of muscles `nm`.
    pub fn n_muscles(&self) -> usize {
        self.muscles.len()
    }

    /// Number of ideal actuators `na`.
    pub fn n_actuators(&self) -> usize {
        self.body.actuators().len()
    }

    /// Number of states (= number of residual rows), `2 nq + 2 nm`.
    pub fn n_states(&self) -> usize {
        2 * self.nq() + 2 * self.n_muscles()
    }

    /// Number of controls, `nm + na`.
    pub fn n_controls(&self) -> usize {
        self.n_muscles() + self.n_actuators()
    }

    /// State index of coordinate `k`.
    pub fn q_index(&self, k: usize) -> usize {
        k
    }

    /// State index of coordinate `k`'s speed.
    pub fn qd_index(&self, k: usize) -> usize {
        self.nq() + k
    }

    /// State index of muscle `m`'s activation.
    pub fn activation_index(&self, m: usize) -> usize {
        2 * self.nq() + m
    }

    /// State index of muscle `m`'s normalized CC length `l = L_CC / L_o`.
    pub fn fiber_index(&self, m: usize) -> usize {
        2 * self.nq() + self.n_muscles() + m
    }

    /// Control index of muscle `m`'s excitation.
    pub fn excitation_index(&self, m: usize) -> usize {
        m
    }

    /// Control index of actuator `j`.
    pub fn actuator_index(&self, j: usize) -> usize {
        self.n_muscles() + j
    }

    /// State names in layout order.
    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }

    /// Control names in layout order.
    pub fn control_names(&self) -> &[String] {
        &self.control_names
    }

    /// Residual row names in layout order.
    pub fn residual_names(&self) -> &[String] {
        &self.residual_names
    }

    /// Index of a state by name.
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.state_names.iter().position(|n| n == name)
    }

    /// Index of a control by name.
    pub fn control_index(&self, name: &str) -> Option<usize> {
        self.control_names.iter().position(|n| n == name)
    }

    /// Default state bounds `[lower, upper]` in layout order, for collocation: coordinate and
    /// speed ranges of the body model (infinite where it gives none); activation in
    /// `[0.01, 1]` and normalized fiber length in `[0.3, 1.7]` (the design card's bounds; the
    /// lower fiber bound is raised to `sin(theta_o) + 0.05` for strongly pennated muscles).
    pub fn state_bounds(&self) -> Vec<[f64; 2]> {
        let c = self.body.coordinates();
        let mut b: Vec<[f64; 2]> = c.iter().map(|c| c.range).collect();
        b.extend(c.iter().map(|c| c.speed_range));
        b.extend(self.muscles.iter().map(|_| [0.01, 1.0]));
        b.extend(
            self.muscles
                .iter()
                .map(|m| [f64::max(0.3, m.min_normalized_length() + 0.05), 1.7]),
        );
        b
    }

    /// Default control bounds: excitations in `[0.01, 1]` (the design card's), actuator
    /// controls in their `control_range`.
    pub fn control_bounds(&self) -> Vec<[f64; 2]> {
        let mut b: Vec<[f64; 2]> = self.muscles.iter().map(|_| [0.01, 1.0]).collect();
        b.extend(self.body.actuators().iter().map(|a| a.control_range));
        b
    }

    pub(crate) fn check_len(
        &self,
        what: &'static str,
        found: usize,
        expected: usize,
    ) -> Result<(), ModelError> {
        if found == expected {
            Ok(())
        } else {
            Err(ModelError::Dimension {
                what,
                found,
                expected,
            })
        }
    }

    /// The static-equilibrium state at coordinates `q` and speeds `qd` for initial excitations
    /// `e0` (one per muscle): activation equilibrium of Eq. 11 (`a = e0`) and fiber equilibrium
    /// (Eq. 41 with zero CC velocity) at the muscle lengths `L_m(q)`
    /// ([`hilltop_muscle::Muscle::equilibrium_fiber_length`], shortest-fiber root).
    pub fn equilibrium_state(
        &self,
        q: &[f64],
        qd: &[f64],
        e0: &[f64],
    ) -> Result<Vec<f64>, ModelError> {
        let (nq, nm) = (self.nq(), self.n_muscles());
        self.check_len("q", q.len(), nq)?;
        self.check_len("qd", qd.len(), nq)?;
        self.check_len("e0 (initial excitations)", e0.len(), nm)?;
        for (what, v) in [("q", q), ("qd", qd)] {
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                return Err(ModelError::InvalidValue {
                    what: format!("{what} of coordinate `{}`", self.body.coordinates()[k].name),
                    value: v[k],
                    expected: "a finite number".into(),
                });
            }
        }
        let mut x = Vec::with_capacity(self.n_states());
        x.extend_from_slice(q);
        x.extend_from_slice(qd);
        x.extend_from_slice(e0);
        for (m, muscle) in self.muscles.iter().enumerate() {
            let a = e0[m];
            if !(a.is_finite() && (0.0..=1.0).contains(&a)) {
                return Err(ModelError::InvalidValue {
                    what: format!("initial excitation of muscle `{}`", self.muscle_name(m)),
                    value: a,
                    expected: "a value in [0, 1]".into(),
                });
            }
            let lm = self.body.muscle_length(m, q);
            let l = muscle.equilibrium_fiber_length(a, lm).map_err(|source| {
                ModelError::Equilibrium {
                    muscle: self.muscle_name(m).to_string(),
                    muscle_length: lm,
                    activation: a,
                    source,
                }
            })?;
            x.push(l);
        }
        Ok(x)
    }

    /// Checks a state for use in forward simulation: finite, activations in (0, 1] (at zero
    /// activation the CC produces no force and Eq. 41 fixes no CC velocity), fiber lengths above
    /// the pennation limit `sin(theta_o)`.
    pub fn check_state(&self, x: &[f64]) -> Result<(), ModelError> {
        self.check_len("x", x.len(), self.n_states())?;
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::InvalidValue {
                what: format!("state `{}`", self.state_names[i]),
                value: x[i],
                expected: "a finite number".into(),
            });
        }
        for (m, muscle) in self.muscles.iter().enumerate() {
            let a = x[self.activation_index(m)];
            if !(a > 0.0 && a <= 1.0) {
                return Err(ModelError::InvalidValue {
                    what: format!("activation of muscle `{}`", self.muscle_name(m)),
                    value: a,
                    expected: "a value in (0, 1]: at zero activation the CC produces no force \
                               and no fiber velocity balances the tendon (use a small positive \
                               excitation such as 0.01)"
                        .into(),
                });
            }
            let l = x[self.fiber_index(m)];
            let lmin = muscle.min_normalized_length();
            if l <= lmin {
                return Err(ModelError::InvalidValue {
                    what: format!(
                        "normalized fiber length of muscle `{}`",
                        self.muscle_name(m)
                    ),
                    value: l,
                    expected: format!("a value above sin(theta_o) = {lmin}"),
                });
            }
        }
        Ok(())
    }
}
