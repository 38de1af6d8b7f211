//! Inverse dynamics (recursive Newton-Euler, generic scalar), passive moments and actuators, the
//! skeleton residual, and f64 mass matrix (composite rigid body), forward dynamics and energy.
//!
//! Equations of motion: `M(q) qdd + b(q, qd) = tau`, where `b` holds Coriolis, centrifugal and
//! gravity terms and `tau` the applied generalized forces (passive, actuators, muscles, contacts).

use nalgebra::{DMatrix, DVector};

use crate::Scalar;
use crate::error::DynamicsError;
use crate::model::{DofMotion, Model};
use crate::spatial::{
    Pose, Twist, Wrench, cross_force, cross_motion, dot3, inertia_matrix, inertia_times,
    point_velocity, rotation_twist, translation_twist, zero3,
};

/// Scratch space for [`Model::inverse_dynamics`] and friends: created once per scalar type with
/// [`Model::workspace`], reused without allocation.
#[derive(Clone, Debug)]
pub struct Workspace<T> {
    pose: Vec<Pose<T>>,
    vel: Vec<Twist<T>>,
    acc: Vec<Twist<T>>,
    force: Vec<Wrench<T>>,
    twist: Vec<Twist<T>>,
}

fn check_len(what: &'static str, found: usize, expected: usize) {
    assert!(
        found == expected,
        "{what} has length {found}, expected {expected}"
    );
}

impl Model {
    /// A workspace for this model and scalar type.
    pub fn workspace<T: Scalar>(&self) -> Workspace<T> {
        let nb = self.bodies.len();
        Workspace {
            pose: vec![Pose::identity(); nb],
            vel: vec![zero3(); nb],
            acc: vec![zero3(); nb],
            force: vec![zero3(); nb],
            twist: vec![zero3(); self.nq()],
        }
    }

    /// Forward pass: body poses, twists of every coordinate, body velocities and (spatial)
    /// accelerations, the base accelerating at `-gravity` so gravity enters as an inertial load.
    fn forward_pass<T: Scalar>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: Option<&[T]>,
        qdd: Option<&[T]>,
    ) {
        let g = self.gravity;
        let a_base: Twist<T> = [T::zero(), T::from(-g[0]), T::from(-g[1])];
        for jt in &self.joints {
            let (parent_pose, mut v, mut a) = match jt.parent {
                None => (Pose::identity(), zero3(), a_base),
                Some(p) => (ws.pose[p], ws.vel[p], ws.acc[p]),
            };
            let o = parent_pose.point_f64(jt.location);
            let mut pose = Pose {
                origin: o,
                ..parent_pose
            }
            .turned_f64(jt.orientation);
            let rj = pose;
            for (i, m) in jt.motions.iter().enumerate() {
                let k = jt.first_dof + i;
                let s = match m {
                    DofMotion::Rotation => {
                        let s = rotation_twist(pose.origin);
                        pose = pose.turned(q[k]);
                        s
                    }
                    DofMotion::Translation(ax) => {
                        let d = rj.rotate_f64(*ax);
                        pose = pose.shifted([d[0] * q[k], d[1] * q[k]]);
                        translation_twist(d)
                    }
                };
                ws.twist[k] = s;
                if let Some(qd) = qd {
                    let sqd = [s[0] * qd[k], s[1] * qd[k], s[2] * qd[k]];
                    for r in 0..3 {
                        v[r] += sqd[r];
                    }
                    // The twist of a 1-dof joint is fixed in its successor: d/dt S = v x S.
                    let c = cross_motion(&v, &sqd);
                    for r in 0..3 {
                        a[r] += c[r];
                    }
                }
                if let Some(qdd) = qdd {
                    for r in 0..3 {
                        a[r] += s[r] * qdd[k];
                    }
                }
            }
            ws.pose[jt.child] = pose;
            ws.vel[jt.child] = v;
            ws.acc[jt.child] = a;
        }
    }

    /// Inverse dynamics by recursive Newton-Euler: writes `M(q) qdd + b(q, qd)` into `tau`
    /// (gravity included, no applied forces) without forming M. Generic over the scalar; no
    /// allocation. Panics if a slice length differs from [`Model::nq`].
    pub fn inverse_dynamics<T: Scalar>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        tau: &mut [T],
    ) {
        let n = self.nq();
        check_len("q", q.len(), n);
        check_len("qd", qd.len(), n);
        check_len("qdd", qdd.len(), n);
        check_len("tau", tau.len(), n);
        self.forward_pass(ws, q, Some(qd), Some(qdd));
        for (b, body) in self.bodies.iter().enumerate() {
            let c = ws.pose[b].point_f64(body.com);
            let h = inertia_times(body.mass, body.inertia, c, &ws.vel[b]);
            let ia = inertia_times(body.mass, body.inertia, c, &ws.acc[b]);
            let vxh = cross_force(&ws.vel[b], &h);
            ws.force[b] = [ia[0] + vxh[0], ia[1] + vxh[1], ia[2] + vxh[2]];
        }
        for jt in self.joints.iter().rev() {
            let f = ws.force[jt.child];
            for i in 0..jt.motions.len() {
                let k = jt.first_dof + i;
                tau[k] = dot3(&ws.twist[k], &f);
            }
            if let Some(p) = jt.parent {
                for (acc, fr) in ws.force[p].iter_mut().zip(f) {
                    *acc += fr;
                }
            }
        }
    }

    /// Smooth passive joint moments ([`crate::desc::PassiveMomentDesc`]) written into `out`
    /// (length nq, zero where no passive element acts). Coordinate k's moment reads q_k and qd_k
    /// only.
    pub fn passive_moments<T: Scalar>(&self, q: &[T], qd: &[T], out: &mut [T]) {
        check_len("out", out.len(), self.nq());
        out.fill(T::zero());
        self.add_passive(q, qd, out, 1.0);
    }

    pub(crate) fn add_passive<T: Scalar>(&self, q: &[T], qd: &[T], out: &mut [T], sign: f64) {
        for p in &self.passive {
            let k = p.coordinate;
            let mut t = T::zero();
            if let Some(l) = &p.lower {
                t += ((q[k] - l.position) * (-1.0 / l.width)).exp() * l.stiffness;
            }
            if let Some(u) = &p.upper {
                t -= ((q[k] - u.position) * (1.0 / u.width)).exp() * u.stiffness;
            }
            if p.stiffness != 0.0 {
                t -= (q[k] - p.rest) * p.stiffness;
            }
            if p.damping != 0.0 {
                t -= qd[k] * p.damping;
            }
            out[k] += t * sign;
        }
    }

    /// Generalized forces of the ideal actuators, `optimal_force * u`, written into `out`
    /// (length nq). `u` has one control per actuator in model order.
    pub fn actuator_forces<T: Scalar>(&self, u: &[T], out: &mut [T]) {
        check_len("out", out.len(), self.nq());
        check_len("u (actuator controls)", u.len(), self.actuators.len());
        out.fill(T::zero());
        self.add_actuators(u, out, 1.0);
    }

    pub(crate) fn add_actuators<T: Scalar>(&self, u: &[T], out: &mut [T], sign: f64) {
        for (a, &ua) in self.actuators.iter().zip(u) {
            out[a.coordinate] += ua * (a.optimal_force * sign);
        }
    }

    /// The skeleton piece of the implicit residual:
    /// `RNEA(q, qd, qdd) - tau_passive(q, qd) - tau_actuators(u)`, written into `out`.
    /// The full residual is this minus every muscle's [`Model::muscle_generalized_force`] and
    /// every contact's [`Model::contact_generalized_force`]. Row k reads the q, qd and qdd of
    /// [`Model::skeleton_row_dependencies`]`(k)` and the actuators of coordinate k.
    pub fn skeleton_residual<T: Scalar>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        u: &[T],
        out: &mut [T],
    ) {
        check_len("u (actuator controls)", u.len(), self.actuators.len());
        self.inverse_dynamics(ws, q, qd, qdd, out);
        self.add_passive(q, qd, out, -1.0);
        self.add_actuators(u, out, -1.0);
    }

    /// The whole implicit residual `M qdd + b - tau_passive - tau_act - sum r F - sum J^T f_c`,
    /// with one force per muscle \[N\] (the tendon force acting along the path) in model order.
    #[allow(clippy::too_many_arguments)]
    pub fn residual<T: Scalar>(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        u: &[T],
        muscle_forces: &[T],
        out: &mut [T],
    ) {
        check_len("muscle_forces", muscle_forces.len(), self.muscles.len());
        self.skeleton_residual(ws, q, qd, qdd, u, out);
        for (m, &f) in muscle_forces.iter().enumerate() {
            self.add_muscle_force(m, q, f, out, -1.0);
        }
        for c in 0..self.contacts.len() {
            self.add_contact_force(c, q, qd, out, -1.0);
        }
    }

    /// The applied generalized forces `tau_passive + tau_act + sum r F + sum J^T f_c` (the
    /// right-hand side of the equations of motion), written into `out`.
    pub fn applied_forces<T: Scalar>(
        &self,
        q: &[T],
        qd: &[T],
        u: &[T],
        muscle_forces: &[T],
        out: &mut [T],
    ) {
        check_len("out", out.len(), self.nq());
        check_len("u (actuator controls)", u.len(), self.actuators.len());
        check_len("muscle_forces", muscle_forces.len(), self.muscles.len());
        out.fill(T::zero());
        self.add_passive(q, qd, out, 1.0);
        self.add_actuators(u, out, 1.0);
        for (m, &f) in muscle_forces.iter().enumerate() {
            self.add_muscle_force(m, q, f, out, 1.0);
        }
        for c in 0..self.contacts.len() {
            self.add_contact_force(c, q, qd, out, 1.0);
        }
    }

    /// The coordinates on coordinate k's branch of the tree (its ancestors, itself and its
    /// descendants), sorted: row k of the skeleton residual depends on exactly these q, qd, qdd
    /// (the mass matrix's sparsity).
    pub fn skeleton_row_dependencies(&self, k: usize) -> &[usize] {
        &self.branch[k]
    }

    /// The coordinate preceding k on its chain to the root (`None` at a root coordinate).
    pub fn coordinate_parent(&self, k: usize) -> Option<usize> {
        self.dof_parent[k]
    }

    // ---------------------------------------------------------------------------------------
    // f64 simulation side.

    /// Mass matrix by the composite-rigid-body algorithm (all spatial inertias about the ground
    /// origin, so composites are plain sums).
    pub fn mass_matrix(&self, ws: &mut Workspace<f64>, q: &[f64]) -> DMatrix<f64> {
        let n = self.nq();
        check_len("q", q.len(), n);
        self.forward_pass(ws, q, None, None);
        let mut composite: Vec<[[f64; 3]; 3]> = self
            .bodies
            .iter()
            .enumerate()
            .map(|(b, body)| {
                let c = ws.pose[b].point_f64(body.com);
                inertia_matrix(body.mass, body.inertia, c)
            })
            .collect();
        for jt in self.joints.iter().rev() {
            if let Some(p) = jt.parent {
                let c = composite[jt.child];
                for (r, row) in composite[p].iter_mut().enumerate() {
                    for (col, x) in row.iter_mut().enumerate() {
                        *x += c[r][col];
                    }
                }
            }
        }
        let mut m = DMatrix::zeros(n, n);
        for jt in &self.joints {
            let ic = &composite[jt.child];
            for i in 0..jt.motions.len() {
                let k = jt.first_dof + i;
                let s = ws.twist[k];
                let f: [f64; 3] = std::array::from_fn(|r| (0..3).map(|c| ic[r][c] * s[c]).sum());
                let mut l = Some(k);
                while let Some(lk) = l {
                    let v = dot3(&ws.twist[lk], &f);
                    m[(k, lk)] = v;
                    m[(lk, k)] = v;
                    l = self.dof_parent[lk];
                }
            }
        }
        m
    }

    /// Bias forces `b(q, qd) = RNEA(q, qd, 0)` (Coriolis, centrifugal, gravity).
    pub fn bias_forces(&self, ws: &mut Workspace<f64>, q: &[f64], qd: &[f64]) -> DVector<f64> {
        let n = self.nq();
        let mut tau = vec![0.0; n];
        self.inverse_dynamics(ws, q, qd, &vec![0.0; n], &mut tau);
        DVector::from_vec(tau)
    }

    /// Forward dynamics `qdd = M^-1 (tau - b)` by Cholesky; `tau` are the applied generalized
    /// forces (e.g. from [`Model::applied_forces`]).
    pub fn forward_dynamics(
        &self,
        ws: &mut Workspace<f64>,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
    ) -> Result<Vec<f64>, DynamicsError> {
        let n = self.nq();
        for (what, len) in [("q", q.len()), ("qd", qd.len()), ("tau", tau.len())] {
            if len != n {
                return Err(DynamicsError::Dimension {
                    what,
                    found: len,
                    expected: n,
                });
            }
        }
        let m = self.mass_matrix(ws, q);
        let b = self.bias_forces(ws, q, qd);
        let rhs = DVector::from_column_slice(tau) - b;
        let min_diagonal = (0..n).map(|i| m[(i, i)]).fold(f64::INFINITY, f64::min);
        match m.cholesky() {
            Some(ch) => {
                let x = ch.solve(&rhs);
                if x.iter().all(|v| v.is_finite()) {
                    Ok(x.iter().copied().collect())
                } else {
                    Err(DynamicsError::SingularMassMatrix { min_diagonal })
                }
            }
            None => Err(DynamicsError::SingularMassMatrix { min_diagonal }),
        }
    }

    /// Kinetic and potential energy `(T, V)` \[J\] from the body velocities:
    /// `T = sum 1/2 m |v_c|^2 + 1/2 I_c w^2`, `V = -sum m g . c` (zero at the ground origin).
    pub fn energy(&self, ws: &mut Workspace<f64>, q: &[f64], qd: &[f64]) -> (f64, f64) {
        check_len("q", q.len(), self.nq());
        check_len("qd", qd.len(), self.nq());
        self.forward_pass(ws, q, Some(qd), None);
        let g = self.gravity;
        let mut kinetic = 0.0;
        let mut potential = 0.0;
        for (b, body) in self.bodies.iter().enumerate() {
            let c = ws.pose[b].point_f64(body.com);
            let vc = point_velocity(&ws.vel[b], c);
            let w = ws.vel[b][0];
            kinetic +=
                0.5 * body.mass * (vc[0] * vc[0] + vc[1] * vc[1]) + 0.5 * body.inertia * w * w;
            potential -= body.mass * (g[0] * c[0] + g[1] * c[1]);
        }
        (kinetic, potential)
    }

    /// Whole-body centre of mass position \[m\].
    pub fn center_of_mass(&self, ws: &mut Workspace<f64>, q: &[f64]) -> [f64; 2] {
        check_len("q", q.len(), self.nq());
        self.forward_pass(ws, q, None, None);
        let mut c = [0.0; 2];
        let mut m = 0.0;
        for (b, body) in self.bodies.iter().enumerate() {
            let p = ws.pose[b].point_f64(body.com);
            c[0] += body.mass * p[0];
            c[1] += body.mass * p[1];
            m += body.mass;
        }
        if m > 0.0 { [c[0] / m, c[1] / m] } else { c }
    }
}
