//! Muscle paths: length `L_m(q)`, its velocity, moment arms and the muscle's generalized force.
//!
//! * Constant moment arms: `L_m = L_0 - sum_j r_j q_j`.
//! * Polynomial (Eq. 38): `L_m = sum_i a_i prod_j q_j^p_ij`, moment arms by Eq. 39,
//!   `r_j = -dL_m/dq_j`, differentiated analytically.
//! * Via points (Eq. 36): `L_m = sum_i |p_{i+1} - p_i|` with 3D points whose out-of-plane
//!   coordinate is constant. Moment arms by the partial-velocity method (Eq. 37), generalized to
//!   any number of crossed joints and segments:
//!   `r_j = -sum_i u_i . (dp_{i+1}/dq_j - dp_i/dq_j)`, `u_i` the unit vector of segment i and
//!   `dp/dq_j = k x (p - o_j)` for a rotation about `o_j` (Eq. 37's `df_r/dq x p`) or the axis of
//!   a translation (Eq. 37's `df_t/dq`). The sign follows Eq. 39 (positive when the muscle force
//!   drives q_j positive). All geometry is computed in the frame of the lowest common ancestor
//!   of the point bodies, so the length depends on the crossed coordinates only.
//!
//! A muscle's generalized force is `tau_j = r_j(q) F` (equivalently `J(q)^T` applied to the
//! tension along the path), `L_m' = -sum_j r_j qd_j`.

use num_dual::Dual64;

use crate::Scalar;
use crate::model::{Model, Path};
use crate::spatial::{Pose, point_velocity};

impl Model {
    /// Evaluates a muscle path: returns `L_m(q)` and calls `grad(k, dL/dq_k)` (possibly several
    /// times per k; contributions add) for the coordinates of the muscle's dependencies.
    fn path_eval<T: Scalar>(&self, m: usize, q: &[T], mut grad: impl FnMut(usize, T)) -> T {
        match &self.muscles[m].path {
            Path::MomentArms {
                length_at_zero,
                arms,
            } => {
                let mut l = T::from(*length_at_zero);
                for &(k, r) in arms {
                    l -= q[k] * r;
                    grad(k, T::from(-r));
                }
                l
            }
            Path::Polynomial { coordinates, terms } => {
                let mut l = T::zero();
                for (a, p) in terms {
                    let mut prod = T::from(*a);
                    for (&k, &e) in coordinates.iter().zip(p) {
                        if e > 0 {
                            prod *= q[k].powi(e as i32);
                        }
                    }
                    l += prod;
                    for (jj, (&k, &e)) in coordinates.iter().zip(p).enumerate() {
                        if e == 0 {
                            continue;
                        }
                        let mut d = T::from(*a * e as f64);
                        for (ii, (&k2, &e2)) in coordinates.iter().zip(p).enumerate() {
                            let pw = if ii == jj { e2 - 1 } else { e2 };
                            if pw > 0 {
                                d *= q[k2].powi(pw as i32);
                            }
                        }
                        grad(k, d);
                    }
                }
                l
            }
            Path::ViaPoints { points, .. } => {
                let n = points.len();
                let position = |i: usize| -> [T; 3] {
                    let p = &points[i];
                    let pose = self.walk_chain(Pose::identity(), &p.chain, q, |_, _| {});
                    let xy = pose.point_f64(p.local);
                    [xy[0], xy[1], T::from(p.z)]
                };
                // Sliding window over the points: point i weighs u_{i-1} - u_i in Eq. 37, so
                // each point's chain is walked once for its position and once for its partial
                // velocities; nothing is stored per point.
                let mut l = T::zero();
                let mut p_cur = position(0);
                let mut u_prev = [T::zero(), T::zero()];
                for (i, p) in points.iter().enumerate() {
                    let mut u_next = [T::zero(), T::zero()];
                    let mut p_next = p_cur;
                    if i + 1 < n {
                        p_next = position(i + 1);
                        let d = [
                            p_next[0] - p_cur[0],
                            p_next[1] - p_cur[1],
                            p_next[2] - p_cur[2],
                        ];
                        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                        l += len;
                        if len.re() > 0.0 {
                            u_next = [d[0] / len, d[1] / len];
                        }
                    }
                    if !p.chain.is_empty() {
                        let w = [u_prev[0] - u_next[0], u_prev[1] - u_next[1]];
                        let xy = [p_cur[0], p_cur[1]];
                        self.walk_chain(Pose::identity(), &p.chain, q, |k, s| {
                            let v = point_velocity(&s, xy);
                            grad(k, w[0] * v[0] + w[1] * v[1]);
                        });
                    }
                    u_prev = u_next;
                    p_cur = p_next;
                }
                l
            }
        }
    }

    /// Ground-frame positions `[x, y, z]` \[m\] of muscle m's path points at `q`, origin to
    /// insertion (z is the constant out-of-plane coordinate), for drawing. Via-point paths: the
    /// 3D polyline whose length is [`Model::muscle_length`]. Polynomial paths: their `display`
    /// points (the replaced geometry, drawn only); `None` without them and for moment-arm paths.
    pub fn muscle_path_points(&self, m: usize, q: &[f64]) -> Option<Vec<[f64; 3]>> {
        let mu = &self.muscles[m];
        let (reference, points) = match (&mu.path, &mu.display) {
            (Path::ViaPoints { reference, points }, _) => (reference, points),
            (_, Some((reference, points))) => (reference, points),
            _ => return None,
        };
        let start = match reference {
            Some(b) => self.body_pose(q, *b),
            None => Pose::identity(),
        };
        Some(
            points
                .iter()
                .map(|p| {
                    let xy = self
                        .walk_chain(start, &p.chain, q, |_, _| {})
                        .point_f64(p.local);
                    [xy[0], xy[1], p.z]
                })
                .collect(),
        )
    }

    /// Muscle-tendon length `L_m(q)` \[m\] (Eqs. 36 or 38). Generic, no allocation.
    pub fn muscle_length<T: Scalar>(&self, m: usize, q: &[T]) -> T {
        self.path_eval(m, q, |_, _| {})
    }

    /// Length `L_m` and lengthening velocity `dL_m/dt = -sum_j r_j qd_j` [m, m/s].
    pub fn muscle_length_velocity<T: Scalar>(&self, m: usize, q: &[T], qd: &[T]) -> (T, T) {
        let mut v = T::zero();
        let l = self.path_eval(m, q, |k, g| v += g * qd[k]);
        (l, v)
    }

    /// Moment arms `r_j = -dL_m/dq_j` (Eqs. 37 and 39) written into `arms` (length nq, zero
    /// outside [`Model::muscle_dependencies`]); returns `L_m`.
    pub fn muscle_moment_arms<T: Scalar>(&self, m: usize, q: &[T], arms: &mut [T]) -> T {
        assert_eq!(arms.len(), self.nq(), "arms must have length nq");
        arms.fill(T::zero());
        self.path_eval(m, q, |k, g| arms[k] -= g)
    }

    /// The muscle's generalized force `tau_j = r_j(q) * force` for a tension `force` \[N\] along
    /// the path, written into `out` (length nq, zero outside the dependencies).
    pub fn muscle_generalized_force<T: Scalar>(&self, m: usize, q: &[T], force: T, out: &mut [T]) {
        assert_eq!(out.len(), self.nq(), "out must have length nq");
        out.fill(T::zero());
        self.add_muscle_force(m, q, force, out, 1.0);
    }

    pub(crate) fn add_muscle_force<T: Scalar>(
        &self,
        m: usize,
        q: &[T],
        force: T,
        out: &mut [T],
        sign: f64,
    ) {
        let fs = force * (-sign);
        self.path_eval(m, q, |k, g| out[k] += g * fs);
    }

    /// The coordinates muscle m's length depends on, sorted: the polynomial's or moment arms'
    /// coordinates, or for via points those of the joints between the point bodies and their
    /// lowest common ancestor. The muscle's length, velocity and generalized force read q (and
    /// qd) only at these entries and write only these rows.
    pub fn muscle_dependencies(&self, m: usize) -> &[usize] {
        &self.muscles[m].deps
    }

    /// Moment arms by forward-mode automatic differentiation of the length function (one
    /// `Dual64` sweep per dependency), for checking [`Model::muscle_moment_arms`].
    pub fn muscle_moment_arms_ad(&self, m: usize, q: &[f64]) -> Vec<f64> {
        let mut arms = vec![0.0; self.nq()];
        let mut qd: Vec<Dual64> = q.iter().map(|&x| Dual64::from(x)).collect();
        for &k in self.muscle_dependencies(m) {
            qd[k] = Dual64::from(q[k]).derivative();
            let l = self.muscle_length(m, &qd);
            arms[k] = -l.eps;
            qd[k] = Dual64::from(q[k]);
        }
        arms
    }
}

/// Central finite-difference moment arms `-(L(q + h e_k) - L(q - h e_k)) / 2h` of any length
/// function, for tests and fit reports.
pub fn moment_arms_fd(length: impl Fn(&[f64]) -> f64, q: &[f64], h: f64) -> Vec<f64> {
    let mut x = q.to_vec();
    (0..q.len())
        .map(|k| {
            x[k] = q[k] + h;
            let lp = length(&x);
            x[k] = q[k] - h;
            let lm = length(&x);
            x[k] = q[k];
            -(lp - lm) / (2.0 * h)
        })
        .collect()
}
