//! Smooth ground contact: a sphere (centre `c`, radius `R`) on a body against the ground line
//! `y = h`. Every quantity is C-infinity in (q, qd), so force and all its derivatives are
//! continuous across touchdown.
//!
//! * Penetration `delta = h - (c_y - R)` \[m\], rate `delta' = -v_y` [m/s] of the body point at the
//!   sphere's lowest point `p = c - (0, R)`; slip speed `v_t = v_x` of that point.
//! * Smoothed penetration `s = softplus_eps(delta) = eps ln(1 + exp(delta/eps))` (> 0, equal
//!   to delta within `eps e^(-delta/eps)` once in contact).
//! * Normal force (Hunt-Crossley with a smooth clamp):
//!   `F_n = k s^n softplus_eta(1 + d delta')`; `softplus_eta(x) = eta ln(1 + exp(x/eta))`
//!   keeps the force from pulling when the point leaves the ground fast (`delta' < -1/d`).
//! * Friction (tanh-regularized Coulomb plus viscous):
//!   `F_t = -F_n (mu tanh(v_t / v_0) + mu_v v_t)`.
//! * The force `(F_t, F_n)` acts on the body at `p`; its generalized force is `J_p(q)^T F`.
//!
//! At rest (`delta' = v_t = 0`) a load W is carried at `s = (W / (k softplus_eta(1)))^(1/n)`,
//! i.e. `delta = s + eps ln(1 - exp(-s/eps))` ([`static_penetration`]).

use crate::Scalar;
use crate::desc::ContactParams;
use crate::model::Model;
use crate::spatial::{Pose, point_velocity};

/// Numerically stable softplus `w ln(1 + exp(x/w))` (smooth max(x, 0) of width `w`).
#[inline]
pub fn softplus<T: Scalar>(x: T, width: f64) -> T {
    let z = x * (1.0 / width);
    if z.re() > 0.0 {
        x + (-z).exp().ln_1p() * width
    } else {
        z.exp().ln_1p() * width
    }
}

/// Normal force \[N\] for penetration `delta` \[m\] and penetration rate `rate` [m/s].
#[inline]
pub fn normal_force<T: Scalar>(law: &ContactParams, delta: T, rate: T) -> T {
    let s = softplus(delta, law.smoothing);
    // Far from the ground `s` and all its derivatives underflow to 0 (they scale as
    // exp(delta / eps)); `s^n` there is 0 with zero derivatives, while num-dual's power rule
    // would form 0 * inf = NaN from `s^(n-2)`.
    if s.re() < 1e-200 {
        return T::zero();
    }
    let elastic = if law.exponent == 1.0 {
        s * law.stiffness
    } else {
        s.powf(law.exponent) * law.stiffness
    };
    let damping = softplus(rate * law.dissipation + 1.0, law.rate_smoothing);
    elastic * damping
}

/// Friction force \[N\] along +x for normal force `normal` \[N\] and slip speed `slip` [m/s].
#[inline]
pub fn friction_force<T: Scalar>(law: &ContactParams, normal: T, slip: T) -> T {
    let coulomb = (slip * (1.0 / law.transition_velocity)).tanh() * law.friction;
    -normal * (coulomb + slip * law.viscous_friction)
}

/// Penetration \[m\] at which the contact carries a static load `load` \[N\] (closed-form inverse of
/// the law at zero rate); `None` for a non-positive load.
pub fn static_penetration(law: &ContactParams, load: f64) -> Option<f64> {
    if load <= 0.0 || !load.is_finite() {
        return None;
    }
    let h1 = softplus(1.0, law.rate_smoothing);
    let s = (load / (law.stiffness * h1)).powf(1.0 / law.exponent);
    let eps = law.smoothing;
    Some(s + eps * (-(-s / eps).exp()).ln_1p())
}

/// State and force of one contact.
#[derive(Clone, Copy, Debug)]
pub struct ContactForce<T> {
    /// Penetration `delta` \[m\] (positive into the ground).
    pub penetration: T,
    /// Penetration rate [m/s].
    pub penetration_rate: T,
    /// Slip speed of the contact point along x [m/s].
    pub slip_velocity: T,
    /// Normal (vertical) force on the body \[N\].
    pub normal: T,
    /// Friction (horizontal) force on the body \[N\].
    pub friction: T,
    /// Point of application (the sphere's lowest point) \[m\].
    pub point: [T; 2],
}

impl Model {
    /// Position and velocity of contact c's application point.
    fn contact_point<T: Scalar>(&self, c: usize, q: &[T], qd: &[T]) -> ([T; 2], [T; 2]) {
        let ct = &self.contacts[c];
        let pose = self.walk_chain(Pose::identity(), &ct.chain, q, |_, _| {});
        let centre = pose.point_f64(ct.location);
        let p = [centre[0], centre[1] - ct.radius];
        let mut v = [T::zero(), T::zero()];
        self.walk_chain(Pose::identity(), &ct.chain, q, |k, s| {
            let pv = point_velocity(&s, p);
            v[0] += pv[0] * qd[k];
            v[1] += pv[1] * qd[k];
        });
        (p, v)
    }

    /// Penetration, rates and forces of contact c (see [`crate::contact`]). Generic, no
    /// allocation; reads the q and qd of [`Model::contact_dependencies`].
    pub fn contact_force<T: Scalar>(&self, c: usize, q: &[T], qd: &[T]) -> ContactForce<T> {
        let law = &self.contacts[c].law;
        let (p, v) = self.contact_point(c, q, qd);
        let penetration = -(p[1] - law.ground_height);
        let penetration_rate = -v[1];
        let normal = normal_force(law, penetration, penetration_rate);
        let friction = friction_force(law, normal, v[0]);
        ContactForce {
            penetration,
            penetration_rate,
            slip_velocity: v[0],
            normal,
            friction,
            point: p,
        }
    }

    /// Contact c's generalized force `J_p(q)^T (F_t, F_n)`, written into `out` (length nq, zero
    /// outside the dependencies).
    pub fn contact_generalized_force<T: Scalar>(&self, c: usize, q: &[T], qd: &[T], out: &mut [T]) {
        assert_eq!(out.len(), self.nq(), "out must have length nq");
        out.fill(T::zero());
        self.add_contact_force(c, q, qd, out, 1.0);
    }

    pub(crate) fn add_contact_force<T: Scalar>(
        &self,
        c: usize,
        q: &[T],
        qd: &[T],
        out: &mut [T],
        sign: f64,
    ) {
        let f = self.contact_force(c, q, qd);
        let fx = f.friction * sign;
        let fy = f.normal * sign;
        self.walk_chain(Pose::identity(), &self.contacts[c].chain, q, |k, s| {
            let pv = point_velocity(&s, f.point);
            out[k] += pv[0] * fx + pv[1] * fy;
        });
    }

    /// The coordinates contact c depends on (every coordinate from the root to its body, e.g.
    /// the floating base and the leg's joints), sorted.
    pub fn contact_dependencies(&self, c: usize) -> &[usize] {
        &self.contacts[c].deps
    }

    /// Generalized force `J_p(q)^T force` of an external force \[N\] (ground frame) applied at a
    /// point `local` \[m\] of `body`, added into `out`.
    pub fn add_point_force<T: Scalar>(
        &self,
        body: usize,
        local: [f64; 2],
        q: &[T],
        force: [T; 2],
        out: &mut [T],
    ) {
        assert_eq!(out.len(), self.nq(), "out must have length nq");
        let chain = self.chain_between(None, Some(body));
        let p = self
            .walk_chain(Pose::identity(), &chain, q, |_, _| {})
            .point_f64(local);
        self.walk_chain(Pose::identity(), &chain, q, |k, s| {
            let pv = point_velocity(&s, p);
            out[k] += pv[0] * force[0] + pv[1] * force[1];
        });
    }
}

/// The contacts of one foot (or other group), whose forces are reported as one resultant
/// ground reaction ([`Model::ground_reaction`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ContactGroup {
    /// Group name: `r` or `l` for a foot side, else the body name (see
    /// [`Model::contact_groups`]).
    pub name: String,
    /// Contact indices, in model order.
    pub contacts: Vec<usize>,
    /// The coordinates the group's forces read (union of the contacts' dependencies), sorted.
    pub deps: Vec<usize>,
}

/// Resultant ground reaction of a group of contacts, in the ground frame, as OpenSim's external
/// loads give it: a force applied at a centre of pressure on the ground plus a free moment.
#[derive(Clone, Copy, Debug)]
pub struct GroundReaction<T> {
    /// Sum of the contact forces `(F_x, F_y)` on the body \[N\].
    pub force: [T; 2],
    /// Centre of pressure \[m\]: x the normal-force-weighted mean of the contact points' x
    /// (`sum F_n,i x_i / sum F_n,i`; 0 when no contact carries force), y the ground height
    /// (weighted the same way when the group's ground heights differ).
    pub cop: [T; 2],
    /// Free moment about z at the centre of pressure [N m]: what remains of the contact forces'
    /// moment once the resultant acts at the centre of pressure, `sum_i (h - p_y,i) F_t,i`
    /// (penetration times friction: small, nonzero only because the points are below ground).
    pub torque: T,
}

impl Model {
    /// Which group contact c belongs to: the side suffix `_r` / `_l` of its body's name, or of
    /// the nearest ancestor body with one (so toes on `toes_r` and heels on `calcn_r` are both
    /// `r`); a contact with no sided body up its chain forms a group named after its body.
    pub fn contact_side(&self, c: usize) -> String {
        let mut body = Some(self.contacts[c].body);
        while let Some(b) = body {
            let name = &self.bodies[b].name;
            for side in ["r", "l"] {
                if name.ends_with(&format!("_{side}")) {
                    return side.to_string();
                }
            }
            body = self.joints[self.bodies[b].parent_joint].parent;
        }
        self.bodies[self.contacts[c].body].name.clone()
    }

    /// The contact groups ([`Model::contact_side`]) in the order their first contact appears.
    pub fn contact_groups(&self) -> Vec<ContactGroup> {
        let mut groups: Vec<ContactGroup> = Vec::new();
        for c in 0..self.contacts.len() {
            let name = self.contact_side(c);
            let k = match groups.iter().position(|g| g.name == name) {
                Some(k) => k,
                None => {
                    groups.push(ContactGroup {
                        name,
                        contacts: Vec::new(),
                        deps: Vec::new(),
                    });
                    groups.len() - 1
                }
            };
            groups[k].contacts.push(c);
            groups[k].deps.extend_from_slice(&self.contacts[c].deps);
        }
        for g in &mut groups {
            g.deps.sort_unstable();
            g.deps.dedup();
        }
        groups
    }

    /// Resultant ground reaction of `contacts` at (q, qd) (see [`GroundReaction`]). Generic, no
    /// allocation; reads the q and qd of the contacts' dependencies.
    pub fn ground_reaction<T: Scalar>(
        &self,
        contacts: &[usize],
        q: &[T],
        qd: &[T],
    ) -> GroundReaction<T> {
        let (mut fx, mut fy) = (T::zero(), T::zero());
        let (mut mx, mut mh, mut tz) = (T::zero(), T::zero(), T::zero());
        let mut h_plain = 0.0;
        for &c in contacts {
            let f = self.contact_force(c, q, qd);
            let h = self.contacts[c].law.ground_height;
            h_plain = h;
            fx += f.friction;
            fy += f.normal;
            mx += f.normal * f.point[0];
            mh += f.normal * h;
            tz += f.friction * f.penetration;
        }
        let cop = if fy.re() > 0.0 {
            [mx / fy, mh / fy]
        } else {
            [T::zero(), T::from(h_plain)]
        };
        GroundReaction {
            force: [fx, fy],
            cop,
            torque: tz,
        }
    }
}
