//! Ground reaction forces of models with contact spheres: per contact group (a foot side, see
//! [`hilltop_body::Model::contact_groups`]) the resultant force, centre of pressure and free
//! moment at every node of a solution, under OpenSim's external-loads column names (those of
//! Moco's `referenceGRF.sto`); the comparison with a reference file (RMS per component) and the
//! `track_grf` goal term.
//!
//! Columns, in `referenceGRF.sto`'s order: `ground_force_<g>_vx`, `_vy`, `_vz` for every group
//! `g`, then per group `ground_force_<g>_px`, `_py`, `_pz`, `ground_torque_<g>_x`, `_y`, `_z`.
//! Forces [N] act on the model, points [m] and torques [N m] are in the ground frame; the planar
//! model has `vz = pz = 0` and torques about x and y of 0.

use std::sync::Arc;

use hilltop_body::{ContactGroup, GroundReaction, Model};
use hilltop_collocation::{Scalar, Term, Trajectory};

use crate::Problem;
use crate::model::speed_state;
use crate::sto::DataTable;
use crate::terms::Reference;

/// One ground-reaction component.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Component {
    /// Force along x (forward) \[N\].
    Vx,
    /// Force along y (up) \[N\].
    Vy,
    /// Force along z (0 in the plane) \[N\].
    Vz,
    /// Centre of pressure x \[m\].
    Px,
    /// Centre of pressure y (the ground) \[m\].
    Py,
    /// Centre of pressure z (0) \[m\].
    Pz,
    /// Moment about x (0 in the plane) [N m].
    Tx,
    /// Moment about y (0 in the plane) [N m].
    Ty,
    /// Free moment about z [N m].
    Tz,
}

impl Component {
    /// The value of this component in a reaction.
    pub fn of<T: Scalar>(self, r: &GroundReaction<T>) -> T {
        match self {
            Component::Vx => r.force[0],
            Component::Vy => r.force[1],
            Component::Px => r.cop[0],
            Component::Py => r.cop[1],
            Component::Tz => r.torque,
            Component::Vz | Component::Pz | Component::Tx | Component::Ty => T::zero(),
        }
    }

    /// Whether this is a force component (the ones `track_grf` can track).
    pub fn is_force(self) -> bool {
        matches!(self, Component::Vx | Component::Vy)
    }
}

/// One output column: its OpenSim label, the contact group (index into
/// [`hilltop_body::Model::contact_groups`]) and the component.
#[derive(Clone, Debug, PartialEq)]
pub struct GrfColumn {
    /// Label, e.g. `ground_force_r_vy`.
    pub label: String,
    /// Group index.
    pub group: usize,
    /// Component.
    pub component: Component,
}

/// The ground-reaction columns of a model (empty without contacts), in `referenceGRF.sto`'s
/// order (see the module documentation).
pub fn columns(body: &Model) -> Vec<GrfColumn> {
    let groups = body.contact_groups();
    let mut out = Vec::new();
    let col = |g: usize, label: String, component| GrfColumn {
        label,
        group: g,
        component,
    };
    for (g, grp) in groups.iter().enumerate() {
        for (s, c) in [
            ("vx", Component::Vx),
            ("vy", Component::Vy),
            ("vz", Component::Vz),
        ] {
            out.push(col(g, format!("ground_force_{}_{s}", grp.name), c));
        }
    }
    for (g, grp) in groups.iter().enumerate() {
        for (s, c) in [
            ("px", Component::Px),
            ("py", Component::Py),
            ("pz", Component::Pz),
        ] {
            out.push(col(g, format!("ground_force_{}_{s}", grp.name), c));
        }
        for (s, c) in [
            ("x", Component::Tx),
            ("y", Component::Ty),
            ("z", Component::Tz),
        ] {
            out.push(col(g, format!("ground_torque_{}_{s}", grp.name), c));
        }
    }
    out
}

/// `(q, qd)` of every node of `tr` (coordinates the trajectory lacks are 0).
fn node_states(body: &Model, tr: &Trajectory) -> Vec<(Vec<f64>, Vec<f64>)> {
    let idx = |n: &str| tr.state_names.iter().position(|s| s == n);
    let cs = body.coordinates();
    let qi: Vec<Option<usize>> = cs.iter().map(|c| idx(&c.name)).collect();
    let vi: Vec<Option<usize>> = cs.iter().map(|c| idx(&speed_state(&c.name))).collect();
    tr.states
        .iter()
        .map(|x| {
            let get = |ix: &[Option<usize>]| ix.iter().map(|i| i.map_or(0.0, |i| x[i])).collect();
            (get(&qi), get(&vi))
        })
        .collect()
}

/// The ground-reaction columns of `tr` at every node: `(label, values)`, empty for a model
/// without contacts.
pub fn table(body: &Model, tr: &Trajectory) -> Vec<(String, Vec<f64>)> {
    let cols = columns(body);
    if cols.is_empty() {
        return Vec::new();
    }
    let groups = body.contact_groups();
    let reactions: Vec<Vec<GroundReaction<f64>>> = node_states(body, tr)
        .iter()
        .map(|(q, qd)| {
            groups
                .iter()
                .map(|g| body.ground_reaction(&g.contacts, q, qd))
                .collect()
        })
        .collect();
    cols.iter()
        .map(|c| {
            let v = reactions
                .iter()
                .map(|r| c.component.of(&r[c.group]))
                .collect();
            (c.label.clone(), v)
        })
        .collect()
}

/// A reference ground-reaction file (`[output] grf_reference`, or the file of a `track_grf`
/// goal).
#[derive(Clone, Debug, PartialEq)]
pub struct GrfReference {
    /// The file as written in the problem file.
    pub file: String,
    /// Its table (times from the phase start).
    pub table: DataTable,
}

/// The solution's ground reactions against a reference: RMS over the nodes of the first phase
/// of (solution - reference interpolated linearly at the node times), per column.
#[derive(Clone, Debug, PartialEq)]
pub struct GrfComparison {
    /// The reference file as written in the problem file.
    pub file: String,
    /// `(label, RMS)` of every column the solution and the reference share and the reference
    /// has data for, in the solution's column order [N, m or N m].
    pub rms: Vec<(String, f64)>,
    /// Shared columns not compared because the reference is 0 throughout (Moco's
    /// `referenceGRF.sto` writes no centre of pressure or torque).
    pub skipped: Vec<String>,
}

/// Compares the ground reactions `grf` of `tr` ([`table`]) with `reference` (see
/// [`GrfComparison`]).
pub fn compare(
    grf: &[(String, Vec<f64>)],
    tr: &Trajectory,
    reference: &GrfReference,
) -> GrfComparison {
    let t = &reference.table;
    let times: Arc<[f64]> = t.time.clone().into();
    let mut rms = Vec::new();
    let mut skipped = Vec::new();
    for (label, values) in grf {
        let Some(r) = t.column(label) else { continue };
        if r.iter().all(|&v| v == 0.0) {
            skipped.push(label.clone());
            continue;
        }
        let reference = Reference {
            times: times.clone(),
            values: r.to_vec().into(),
        };
        let n = values.len().max(1) as f64;
        let ss: f64 = tr
            .time
            .iter()
            .zip(values)
            .map(|(&tk, &v)| (v - reference.at(tk)).powi(2))
            .sum();
        rms.push((label.clone(), (ss / n).sqrt()));
    }
    GrfComparison {
        file: reference.file.clone(),
        rms,
        skipped,
    }
}

/// The comparison of a solved problem's first phase with its GRF reference, if it has one and
/// the model has contacts.
pub fn problem_comparison(p: &Problem, tr: &Trajectory) -> Option<GrfComparison> {
    problem_comparison_with(p, tr, &table(&p.model.body, tr))
}

/// [`problem_comparison`] with the ground reactions of `tr` already tabled ([`table`]).
pub fn problem_comparison_with(
    p: &Problem,
    tr: &Trajectory,
    grf: &[(String, Vec<f64>)],
) -> Option<GrfComparison> {
    let r = p.grf_reference.as_ref()?;
    if p.model.body.contacts().is_empty() {
        return None;
    }
    Some(compare(grf, tr, r))
}

/// Largest number of model coordinates a [`GrfTrackTerm`] supports (stack scratch size).
pub const MAX_GRF_COORDINATES: usize = 32;

/// `sqrt(w) (F_c(q, qd) - F_ref(t)) / W`: one force component of a contact group's resultant
/// ([`hilltop_body::Model::ground_reaction`]) minus its reference, in body weights
/// (`W = m g` of the whole model), squared and integrated by the goal.
///
/// Inputs: the coordinates `deps` (values), then their speeds, last the time `t`.
#[derive(Clone, Debug)]
pub struct GrfTrackTerm {
    /// The skeleton (contacts).
    pub body: Arc<Model>,
    /// The group's contacts and dependencies.
    pub group: ContactGroup,
    /// `Vx` or `Vy`.
    pub component: Component,
    /// The measured force \[N\].
    pub reference: Reference,
    /// Square root of the weight factor divided by the body weight [1/N].
    pub scale: f64,
}

impl Term for GrfTrackTerm {
    fn num_inputs(&self) -> usize {
        2 * self.group.deps.len() + 1
    }
    fn num_outputs(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], _data: &[f64], out: &mut [T]) {
        let nq = self.body.nq();
        let nd = self.group.deps.len();
        let mut q = [T::zero(); MAX_GRF_COORDINATES];
        let mut qd = [T::zero(); MAX_GRF_COORDINATES];
        for (j, &k) in self.group.deps.iter().enumerate() {
            q[k] = x[j];
            qd[k] = x[nd + j];
        }
        let r = self
            .body
            .ground_reaction(&self.group.contacts, &q[..nq], &qd[..nq]);
        out[0] = (self.component.of(&r) - self.reference.at(x[x.len() - 1])) * self.scale;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_names_follow_reference_grf_sto() {
        let text = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../problems/models/gait2d.toml"),
        )
        .unwrap();
        let body = Model::from_toml_str(&text).unwrap();
        let labels: Vec<String> = columns(&body).into_iter().map(|c| c.label).collect();
        // the header line of problems/data/gait2d/referenceGRF.sto, without `time`
        let sto = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../problems/data/gait2d/referenceGRF.sto"),
        )
        .unwrap();
        let header = sto
            .lines()
            .skip_while(|l| !l.starts_with("endheader"))
            .nth(1)
            .unwrap();
        let expected: Vec<&str> = header.split_whitespace().skip(1).collect();
        assert_eq!(labels, expected);
    }
}
