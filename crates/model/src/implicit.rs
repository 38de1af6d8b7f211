//! Implicit form `F(x, xdot, u) = 0` for collocation, as small pieces generic over the scalar.
//!
//! The residual (layout in [`MusculoskeletalModel`]) is the sum of the pieces' outputs, each
//! added into its [`Piece::rows`]:
//!
//! | piece | rows | inputs | output |
//! |---|---|---|---|
//! | [`PieceKind::Kinematics`] `k` | kinematics `k` | `qdot_k`, `qd_k` | `qdot_k - qd_k` |
//! | [`PieceKind::Skeleton`] | all skeleton rows | `q`, `qd`, `qdd` | RNEA - passive moments ([`hilltop_body::Model::skeleton_residual`] without actuators) |
//! | [`PieceKind::Actuator`] `j` | skeleton row of the actuator's coordinate | its control | `-optimal_force u_j` |
//! | [`PieceKind::MuscleForce`] `m` | skeleton rows of the muscle's path coordinates | `l`, (`l_dot`), `q_deps`, (`qd_deps`) | `-r_j(q) F_m` (Eqs. 37-39; `F_m` = SEC force plus whole-muscle PEC, Eq. 32) |
//! | [`PieceKind::Contact`] `c` | skeleton rows from the root to the contact's body | `q_deps`, `qd_deps` | `-J^T f_c` |
//! | [`PieceKind::Activation`] `m` | activation `m` | `a`, `a_dot`, `e` | Eq. 40 [1/s] |
//! | [`PieceKind::Contraction`] `m` | contraction `m` | `a`, `l`, `l_dot`, `q_deps`, (`qd_deps`) | Eq. 41 / F_o (with Eqs. 3-5, 31-32) [-] |
//!
//! Inputs in parentheses are present only when the SEC has a damper (`d_sec > 0`, Eq. 10), the
//! only way muscle rates enter the force. `q_deps` are the muscle's path coordinates
//! ([`hilltop_body::Model::muscle_dependencies`]). Every piece lists its inputs as [`Input`]s
//! (which entry of `x`, `xdot` or `u`) in the order [`MusculoskeletalModel::eval_piece`] expects
//! them, so a collocation builder can gather them, differentiate with small static duals and
//! scatter into its patterns.
//!
//! The skeleton piece has `3 nq` inputs (27 for gait2d), independent of the number of
//! actuators; its row-level structure is [`hilltop_body::Model::skeleton_row_dependencies`].
//!
//! Scaling: activation rows in 1/s, contraction rows dimensionless (divided by F_o), fiber
//! state normalized by L_o; kinematic and skeleton rows in the model's units.

use std::any::{Any, TypeId};
use std::cell::RefCell;
use std::collections::HashMap;

use hilltop_body::Workspace;
use hilltop_muscle::Muscle;

use crate::error::ModelError;
use crate::{MusculoskeletalModel, Scalar};

/// Where one piece input comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Input {
    /// State `x[i]`.
    State(usize),
    /// State derivative `xdot[i]`.
    StateDot(usize),
    /// Control `u[i]`.
    Control(usize),
}

/// What a piece computes (see the table in the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum PieceKind {
    /// Kinematic row of coordinate `coordinate`: `qdot - qd`.
    Kinematics {
        /// Coordinate index.
        coordinate: usize,
    },
    /// The skeleton rows: RNEA minus passive joint moments.
    Skeleton,
    /// Actuator `actuator`'s generalized force, subtracted from its coordinate's row.
    Actuator {
        /// Actuator index.
        actuator: usize,
    },
    /// Muscle `muscle`'s generalized force, subtracted from the skeleton rows.
    MuscleForce {
        /// Muscle index.
        muscle: usize,
    },
    /// Contact `contact`'s generalized force, subtracted from the skeleton rows.
    Contact {
        /// Contact index.
        contact: usize,
    },
    /// Activation residual (Eq. 40) of muscle `muscle`.
    Activation {
        /// Muscle index.
        muscle: usize,
    },
    /// Contraction residual (Eq. 41 / F_o) of muscle `muscle`.
    Contraction {
        /// Muscle index.
        muscle: usize,
    },
}

/// One piece of the implicit residual: what it computes, which residual rows its outputs add
/// into (output `i` into row `rows[i]`), and which entries of `x`, `xdot`, `u` it reads.
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    /// Name for diagnostics, e.g. `contraction/BIClong`.
    pub name: String,
    /// What it computes.
    pub kind: PieceKind,
    /// Residual rows, one per output.
    pub rows: Vec<usize>,
    /// Inputs in evaluation order.
    pub inputs: Vec<Input>,
    /// Whether the outputs are affine in the inputs (zero Hessian).
    pub linear: bool,
}

/// Scratch buffers for generic evaluation (full-length coordinate vectors and the RNEA
/// workspace), made once per scalar type with [`MusculoskeletalModel::scratch`] and reused, so
/// piece evaluation does not allocate.
#[derive(Clone, Debug)]
pub struct Scratch<T> {
    q: Vec<T>,
    qd: Vec<T>,
    qdd: Vec<T>,
    tau: Vec<T>,
    act: Vec<T>,
    forces: Vec<T>,
    ws: Workspace<T>,
}

/// Whether muscle `m`'s force depends on rates (SEC damper, Eq. 10).
fn damped(m: &Muscle<f64>) -> bool {
    m.params.d_sec != 0.0
}

pub(crate) fn build_pieces(model: &MusculoskeletalModel) -> Vec<Piece> {
    let body = model.body();
    let (nq, nm, na) = (model.nq(), model.n_muscles(), model.n_actuators());
    let coord = |k: usize| body.coordinates()[k].name.clone();
    let mut pieces = Vec::new();
    for k in 0..nq {
        pieces.push(Piece {
            name: format!("kinematics/{}", coord(k)),
            kind: PieceKind::Kinematics { coordinate: k },
            rows: vec![k],
            inputs: vec![Input::StateDot(k), Input::State(nq + k)],
            linear: true,
        });
    }
    let mut inputs: Vec<Input> = (0..2 * nq).map(Input::State).collect();
    inputs.extend((nq..2 * nq).map(Input::StateDot));
    pieces.push(Piece {
        name: "skeleton".into(),
        kind: PieceKind::Skeleton,
        rows: (nq..2 * nq).collect(),
        inputs,
        linear: false,
    });
    for (j, act) in body.actuators().iter().enumerate() {
        pieces.push(Piece {
            name: format!("actuator/{}", act.name),
            kind: PieceKind::Actuator { actuator: j },
            rows: vec![nq + act.coordinate],
            inputs: vec![Input::Control(nm + j)],
            linear: true,
        });
    }
    debug_assert_eq!(na, body.actuators().len());
    for (m, muscle) in model.muscles().iter().enumerate() {
        let deps = body.muscle_dependencies(m);
        let name = model.muscle_name(m);
        let mut inputs = vec![Input::State(model.fiber_index(m))];
        if damped(muscle) {
            inputs.push(Input::StateDot(model.fiber_index(m)));
        }
        inputs.extend(deps.iter().map(|&j| Input::State(j)));
        if damped(muscle) {
            inputs.extend(deps.iter().map(|&j| Input::State(nq + j)));
        }
        pieces.push(Piece {
            name: format!("muscle_force/{name}"),
            kind: PieceKind::MuscleForce { muscle: m },
            rows: deps.iter().map(|&j| nq + j).collect(),
            inputs,
            linear: false,
        });
    }
    for (c, contact) in body.contacts().iter().enumerate() {
        let deps = body.contact_dependencies(c);
        let mut inputs: Vec<Input> = deps.iter().map(|&j| Input::State(j)).collect();
        inputs.extend(deps.iter().map(|&j| Input::State(nq + j)));
        pieces.push(Piece {
            name: format!("contact/{}", contact.name),
            kind: PieceKind::Contact { contact: c },
            rows: deps.iter().map(|&j| nq + j).collect(),
            inputs,
            linear: false,
        });
    }
    for m in 0..nm {
        let ia = model.activation_index(m);
        pieces.push(Piece {
            name: format!("activation/{}", model.muscle_name(m)),
            kind: PieceKind::Activation { muscle: m },
            rows: vec![ia],
            inputs: vec![
                Input::State(ia),
                Input::StateDot(ia),
                Input::Control(model.excitation_index(m)),
            ],
            linear: false,
        });
    }
    for (m, muscle) in model.muscles().iter().enumerate() {
        let deps = body.muscle_dependencies(m);
        let il = model.fiber_index(m);
        let mut inputs = vec![
            Input::State(model.activation_index(m)),
            Input::State(il),
            Input::StateDot(il),
        ];
        inputs.extend(deps.iter().map(|&j| Input::State(j)));
        if damped(muscle) {
            inputs.extend(deps.iter().map(|&j| Input::State(nq + j)));
        }
        pieces.push(Piece {
            name: format!("contraction/{}", model.muscle_name(m)),
            kind: PieceKind::Contraction { muscle: m },
            rows: vec![il],
            inputs,
            linear: false,
        });
    }
    pieces
}

impl MusculoskeletalModel {
    /// The pieces of the implicit residual, computed once when the model is built. Their row
    /// sets cover every residual row; several pieces add into the skeleton rows.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// Scratch buffers for evaluating pieces with scalar `T`.
    pub fn scratch<T: Scalar>(&self) -> Scratch<T> {
        let nq = self.nq();
        Scratch {
            q: vec![T::zero(); nq],
            qd: vec![T::zero(); nq],
            qdd: vec![T::zero(); nq],
            tau: vec![T::zero(); nq],
            act: vec![T::zero(); self.n_actuators()],
            forces: vec![T::zero(); self.n_muscles()],
            ws: self.body().workspace(),
        }
    }

    /// Eq. 40 for muscle `m`: `a_dot - (e - a)(c_1 e + c_2)` [1/s] (time constants from the
    /// muscle's parameters, Eqs. 12-15). Reads `x[activation_index(m)]`, `xdot[..]` and
    /// `u[excitation_index(m)]`.
    pub fn activation_residual<T: Scalar>(&self, m: usize, a: T, a_dot: T, e: T) -> T {
        let muscle: Muscle<T> = self.muscles()[m].cast();
        muscle.activation_residual(a, a_dot, e)
    }

    /// Eq. 41 divided by F_o for muscle `m` (with pennation Eqs. 3-5 and PEC Eqs. 31-32):
    /// `(F_SEC - (F_CC + F_PEC) cos(theta)) / F_o` [-]. `q_deps`, `qd_deps` are the values at
    /// [`hilltop_body::Model::muscle_dependencies`]`(m)`, in that order; `qd_deps` is read only
    /// when the SEC is damped (pass an empty slice otherwise).
    #[allow(clippy::too_many_arguments)]
    pub fn contraction_residual<T: Scalar>(
        &self,
        m: usize,
        a: T,
        l: T,
        l_dot: T,
        q_deps: &[T],
        qd_deps: &[T],
        scratch: &mut Scratch<T>,
    ) -> T {
        let muscle: Muscle<T> = self.muscles()[m].cast();
        let (lm, lm_dot) = self.path_state(m, q_deps, qd_deps, scratch);
        muscle.contraction_residual(a, l, l_dot, lm, lm_dot)
    }

    /// Muscle `m`'s generalized force `tau_j = r_j(q) F_m` (Eqs. 37-39), `F_m` the force on the
    /// skeleton (SEC force plus whole-muscle PEC, Eq. 32), written into `out_deps` (one entry per
    /// path coordinate, [`hilltop_body::Model::muscle_dependencies`] order). `l_dot` and
    /// `qd_deps` are read only when the SEC is damped. The implicit residual subtracts it from
    /// the skeleton rows.
    #[allow(clippy::too_many_arguments)]
    pub fn muscle_generalized_force<T: Scalar>(
        &self,
        m: usize,
        l: T,
        l_dot: T,
        q_deps: &[T],
        qd_deps: &[T],
        out_deps: &mut [T],
        scratch: &mut Scratch<T>,
    ) {
        let muscle: Muscle<T> = self.muscles()[m].cast();
        let (lm, lm_dot) = self.path_state(m, q_deps, qd_deps, scratch);
        let f = muscle.muscle_force(l, l_dot, lm, lm_dot);
        let body = self.body();
        body.muscle_generalized_force(m, &scratch.q, f, &mut scratch.tau);
        for (o, &j) in out_deps.iter_mut().zip(body.muscle_dependencies(m)) {
            *o = scratch.tau[j];
        }
    }

    /// `(L_m, dL_m/dt)` of muscle `m` from its dependency values (rate zero when `qd_deps` is
    /// empty). Leaves the dependency values in `scratch.q`.
    fn path_state<T: Scalar>(
        &self,
        m: usize,
        q_deps: &[T],
        qd_deps: &[T],
        scratch: &mut Scratch<T>,
    ) -> (T, T) {
        let deps = self.body().muscle_dependencies(m);
        assert_eq!(
            q_deps.len(),
            deps.len(),
            "q_deps: one value per path coordinate"
        );
        for (&j, &v) in deps.iter().zip(q_deps) {
            scratch.q[j] = v;
        }
        if qd_deps.is_empty() {
            (self.body().muscle_length(m, &scratch.q), T::zero())
        } else {
            assert_eq!(
                qd_deps.len(),
                deps.len(),
                "qd_deps: one value per path coordinate"
            );
            for (&j, &v) in deps.iter().zip(qd_deps) {
                scratch.qd[j] = v;
            }
            self.body()
                .muscle_length_velocity(m, &scratch.q, &scratch.qd)
        }
    }

    /// Evaluates piece `p` ([`MusculoskeletalModel::pieces`]) at `input` (values in the order of
    /// [`Piece::inputs`]) into `out` (one value per [`Piece::rows`] entry, overwritten). No
    /// allocation. Panics if the slice lengths do not match the piece.
    pub fn eval_piece<T: Scalar>(
        &self,
        p: usize,
        input: &[T],
        out: &mut [T],
        scratch: &mut Scratch<T>,
    ) {
        let piece = &self.pieces[p];
        assert_eq!(
            input.len(),
            piece.inputs.len(),
            "{}: input length",
            piece.name
        );
        assert_eq!(out.len(), piece.rows.len(), "{}: output length", piece.name);
        let nq = self.nq();
        let body = self.body();
        match piece.kind {
            PieceKind::Kinematics { .. } => out[0] = input[0] - input[1],
            PieceKind::Skeleton => {
                scratch.q.copy_from_slice(&input[..nq]);
                scratch.qd.copy_from_slice(&input[nq..2 * nq]);
                scratch.qdd.copy_from_slice(&input[2 * nq..3 * nq]);
                // actuators are their own pieces: zero controls here
                scratch.act.iter_mut().for_each(|a| *a = T::zero());
                body.skeleton_residual(
                    &mut scratch.ws,
                    &scratch.q,
                    &scratch.qd,
                    &scratch.qdd,
                    &scratch.act,
                    out,
                );
            }
            PieceKind::Actuator { actuator: j } => {
                out[0] = -input[0] * body.actuators()[j].optimal_force;
            }
            PieceKind::MuscleForce { muscle: m } => {
                let nd = body.muscle_dependencies(m).len();
                let (l, l_dot, q_deps, qd_deps) = if damped(&self.muscles()[m]) {
                    (input[0], input[1], &input[2..2 + nd], &input[2 + nd..])
                } else {
                    (input[0], T::zero(), &input[1..], &input[..0])
                };
                self.muscle_generalized_force(m, l, l_dot, q_deps, qd_deps, out, scratch);
                out.iter_mut().for_each(|o| *o = -*o);
            }
            PieceKind::Contact { contact: c } => {
                let deps = body.contact_dependencies(c);
                let nd = deps.len();
                for (i, &j) in deps.iter().enumerate() {
                    scratch.q[j] = input[i];
                    scratch.qd[j] = input[nd + i];
                }
                body.contact_generalized_force(c, &scratch.q, &scratch.qd, &mut scratch.tau);
                for (o, &j) in out.iter_mut().zip(deps) {
                    *o = -scratch.tau[j];
                }
            }
            PieceKind::Activation { muscle: m } => {
                out[0] = self.activation_residual(m, input[0], input[1], input[2]);
            }
            PieceKind::Contraction { muscle: m } => {
                let nd = body.muscle_dependencies(m).len();
                let qd_deps = if damped(&self.muscles()[m]) {
                    &input[3 + nd..]
                } else {
                    &input[..0]
                };
                out[0] = self.contraction_residual(
                    m,
                    input[0],
                    input[1],
                    input[2],
                    &input[3..3 + nd],
                    qd_deps,
                    scratch,
                );
            }
        }
    }

    /// [`Self::eval_piece`] with a scratch kept per thread, model and scalar type (created on
    /// first use, then reused): for callers that cannot hold a mutable scratch, such as a
    /// `&self` term evaluation. No allocation after the first call on a thread.
    pub fn eval_piece_cached<T: Scalar + 'static>(&self, p: usize, input: &[T], out: &mut [T]) {
        thread_local! {
            static SCRATCH: RefCell<HashMap<(u64, TypeId), Box<dyn Any>>> =
                RefCell::new(HashMap::new());
        }
        SCRATCH.with(|cache| {
            let mut cache = cache.borrow_mut();
            let scratch = cache
                .entry((self.id, TypeId::of::<T>()))
                .or_insert_with(|| Box::new(self.scratch::<T>()))
                .downcast_mut::<Scratch<T>>()
                .expect("the cache key holds the scalar type");
            self.eval_piece(p, input, out, scratch);
        });
    }

    /// Gathers piece `p`'s inputs from full `x`, `xdot`, `u` vectors into `input`.
    pub fn gather_inputs<T: Scalar>(
        &self,
        p: usize,
        x: &[T],
        xdot: &[T],
        u: &[T],
        input: &mut [T],
    ) {
        for (v, inp) in input.iter_mut().zip(&self.pieces[p].inputs) {
            *v = match *inp {
                Input::State(i) => x[i],
                Input::StateDot(i) => xdot[i],
                Input::Control(i) => u[i],
            };
        }
    }

    /// The whole implicit residual `F(x, xdot, u)` (layout in [`MusculoskeletalModel`]),
    /// computed directly from hilltop-body's full residual ([`hilltop_body::Model::residual`])
    /// and hilltop-muscle's residuals, not from the pieces: the reference the pieces are tested
    /// against. Allocates its buffers (use the pieces in hot loops).
    pub fn implicit_residual<T: Scalar>(
        &self,
        x: &[T],
        xdot: &[T],
        u: &[T],
        out: &mut [T],
    ) -> Result<(), ModelError> {
        let (nq, nm) = (self.nq(), self.n_muscles());
        let n = self.n_states();
        self.check_len("x", x.len(), n)?;
        self.check_len("xdot", xdot.len(), n)?;
        self.check_len("u", u.len(), self.n_controls())?;
        self.check_len("out", out.len(), n)?;
        let mut s = self.scratch::<T>();
        let body = self.body();
        let (q, qd) = (&x[..nq], &x[nq..2 * nq]);
        for k in 0..nq {
            out[k] = xdot[k] - qd[k];
        }
        for m in 0..nm {
            let muscle: Muscle<T> = self.muscles()[m].cast();
            let (a, l) = (x[self.activation_index(m)], x[self.fiber_index(m)]);
            let (a_dot, l_dot) = (xdot[self.activation_index(m)], xdot[self.fiber_index(m)]);
            let e = u[self.excitation_index(m)];
            let (lm, lm_dot) = body.muscle_length_velocity(m, q, qd);
            s.forces[m] = muscle.muscle_force(l, l_dot, lm, lm_dot);
            out[self.activation_index(m)] = muscle.activation_residual(a, a_dot, e);
            out[self.fiber_index(m)] = muscle.contraction_residual(a, l, l_dot, lm, lm_dot);
        }
        body.residual(
            &mut s.ws,
            q,
            qd,
            &xdot[nq..2 * nq],
            &u[nm..],
            &s.forces,
            &mut out[nq..2 * nq],
        );
        Ok(())
    }

    /// The implicit residual assembled from the pieces (gather, [`Self::eval_piece`], add into
    /// rows): what a collocation builder computes. Allocates small buffers; for tests and
    /// diagnostics.
    pub fn residual_from_pieces<T: Scalar>(
        &self,
        x: &[T],
        xdot: &[T],
        u: &[T],
        out: &mut [T],
    ) -> Result<(), ModelError> {
        let n = self.n_states();
        self.check_len("x", x.len(), n)?;
        self.check_len("xdot", xdot.len(), n)?;
        self.check_len("u", u.len(), self.n_controls())?;
        self.check_len("out", out.len(), n)?;
        let mut s = self.scratch::<T>();
        out.iter_mut().for_each(|o| *o = T::zero());
        for (p, piece) in self.pieces.iter().enumerate() {
            let mut input = vec![T::zero(); piece.inputs.len()];
            let mut o = vec![T::zero(); piece.rows.len()];
            self.gather_inputs(p, x, xdot, u, &mut input);
            self.eval_piece(p, &input, &mut o, &mut s);
            for (&r, v) in piece.rows.iter().zip(o) {
                out[r] += v;
            }
        }
        Ok(())
    }
}
