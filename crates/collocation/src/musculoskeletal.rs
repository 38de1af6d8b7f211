//! hilltop-model's musculoskeletal models (hilltop-body skeleton, paths and contacts with
//! hilltop-muscle muscles) as collocation dynamics.
//!
//! Each [`hilltop_model::Piece`] of the implicit residual (kinematics, skeleton RNEA, actuator,
//! muscle force, contact, activation Eq. 40, contraction Eq. 41 / F_o) becomes one term reading
//! exactly the piece's inputs, so the Jacobian and Hessian patterns are the pieces' own
//! dependency structure and every derivative comes from num-dual through
//! [`MusculoskeletalModel::eval_piece_cached`] (per-thread scratch, no allocation after the first
//! evaluation). Variable names, order, units and scaling are hilltop-model's: states
//! `[q, q_dot, <muscle>_a, <muscle>_l]`, controls `[<muscle>_e, <actuator>]`, residual rows
//! `kinematics/<q>`, `dynamics/<q>`, `activation/<m>`, `contraction/<m>`.

use std::sync::Arc;

use hilltop_model::{Input, MusculoskeletalModel};

use crate::error::CollocationError;
use crate::problem::{Model, Var, VarInfo};
use crate::term::{Scalar, Term, TermSpec};

/// One piece of a musculoskeletal model's implicit residual, as a term.
#[derive(Clone, Debug)]
pub struct PieceTerm {
    model: Arc<MusculoskeletalModel>,
    piece: usize,
    inputs: usize,
    outputs: usize,
}

impl PieceTerm {
    /// Piece `piece` of `model` ([`MusculoskeletalModel::pieces`]); `None` if out of range.
    pub fn new(model: Arc<MusculoskeletalModel>, piece: usize) -> Option<Self> {
        let p = model.pieces().get(piece)?;
        let (inputs, outputs) = (p.inputs.len(), p.rows.len());
        Some(PieceTerm {
            model,
            piece,
            inputs,
            outputs,
        })
    }
}

impl Term for PieceTerm {
    fn num_inputs(&self) -> usize {
        self.inputs
    }
    fn num_outputs(&self) -> usize {
        self.outputs
    }
    fn eval<T: Scalar>(&self, input: &[T], _data: &[f64], out: &mut [T]) {
        self.model.eval_piece_cached(self.piece, input, out);
    }
}

fn var(i: &Input) -> Var {
    match *i {
        Input::State(k) => Var::State(k),
        Input::StateDot(k) => Var::StateDot(k),
        Input::Control(k) => Var::Control(k),
    }
}

/// The collocation model of `model`: its states, controls and residual rows with
/// hilltop-model's names and default bounds ([`MusculoskeletalModel::state_bounds`],
/// [`MusculoskeletalModel::control_bounds`]), one term per piece.
pub fn musculoskeletal_model(
    name: impl Into<String>,
    model: Arc<MusculoskeletalModel>,
) -> Result<Model, CollocationError> {
    let vars = |names: &[String], bounds: Vec<[f64; 2]>| -> Vec<VarInfo> {
        names
            .iter()
            .zip(bounds)
            .map(|(n, b)| VarInfo::new(n.clone(), b[0], b[1]))
            .collect()
    };
    let states = vars(model.state_names(), model.state_bounds());
    let controls = vars(model.control_names(), model.control_bounds());
    let terms = model
        .pieces()
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let term = PieceTerm::new(model.clone(), k).expect("k indexes the pieces");
            let spec = TermSpec::new(
                p.name.clone(),
                p.rows.clone(),
                p.inputs.iter().map(var).collect(),
                term,
            );
            if p.linear { spec.linear() } else { spec }
        })
        .collect();
    let m = Model {
        name: name.into(),
        states,
        controls,
        parameters: Vec::new(),
        residuals: model.residual_names().to_vec(),
        terms,
    };
    m.validate()?;
    Ok(m)
}
