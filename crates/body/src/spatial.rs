//! Planar spatial algebra, generic over the scalar.
//!
//! A twist `(w, vx, vy)` is an angular velocity about z and the velocity of the body-fixed point
//! that currently sits at the origin of the frame it is expressed in; a wrench `(n, fx, fy)` is a
//! moment about that origin and a force. All dynamics use one frame (the ground frame, or for
//! muscle paths the frame of the path's reference body), so no frame transforms are needed.

use crate::Scalar;

/// Planar twist (motion vector) `[w, vx, vy]`.
pub type Twist<T> = [T; 3];
/// Planar wrench (force vector) `[n, fx, fy]`.
pub type Wrench<T> = [T; 3];

#[inline]
pub(crate) fn zero3<T: Scalar>() -> [T; 3] {
    [T::zero(), T::zero(), T::zero()]
}

/// Pose of a frame: rotation angle and origin, with the angle's cosine and sine cached.
#[derive(Clone, Copy, Debug)]
pub struct Pose<T> {
    /// Rotation about z \[rad\].
    pub angle: T,
    /// cos(angle).
    pub cos: T,
    /// sin(angle).
    pub sin: T,
    /// Origin \[m\].
    pub origin: [T; 2],
}

impl<T: Scalar> Pose<T> {
    /// The identity (a frame coinciding with its reference).
    pub fn identity() -> Self {
        Pose {
            angle: T::zero(),
            cos: T::one(),
            sin: T::zero(),
            origin: [T::zero(), T::zero()],
        }
    }

    /// Rotates a vector given in this frame into the reference frame.
    #[inline]
    pub fn rotate(&self, v: [T; 2]) -> [T; 2] {
        [
            self.cos * v[0] - self.sin * v[1],
            self.sin * v[0] + self.cos * v[1],
        ]
    }

    /// Rotates a constant vector given in this frame into the reference frame.
    #[inline]
    pub fn rotate_f64(&self, v: [f64; 2]) -> [T; 2] {
        [
            self.cos * v[0] - self.sin * v[1],
            self.sin * v[0] + self.cos * v[1],
        ]
    }

    /// Maps a constant point given in this frame into the reference frame.
    #[inline]
    pub fn point_f64(&self, p: [f64; 2]) -> [T; 2] {
        let r = self.rotate_f64(p);
        [self.origin[0] + r[0], self.origin[1] + r[1]]
    }

    /// Turns the frame by a constant angle about its own origin.
    #[inline]
    pub fn turned_f64(&self, a: f64) -> Self {
        if a == 0.0 {
            return *self;
        }
        self.turned(T::from(a))
    }

    /// Turns the frame by angle `a` about its own origin.
    #[inline]
    pub fn turned(&self, a: T) -> Self {
        let angle = self.angle + a;
        let (sin, cos) = angle.sin_cos();
        Pose {
            angle,
            cos,
            sin,
            origin: self.origin,
        }
    }

    /// Moves the origin by `d` (given in the reference frame).
    #[inline]
    pub fn shifted(&self, d: [T; 2]) -> Self {
        Pose {
            origin: [self.origin[0] + d[0], self.origin[1] + d[1]],
            ..*self
        }
    }
}

/// Twist of a rotation about point `o`: `(1, o_y, -o_x)`.
#[inline]
pub(crate) fn rotation_twist<T: Scalar>(o: [T; 2]) -> Twist<T> {
    [T::one(), o[1], -o[0]]
}

/// Twist of a translation along direction `d`: `(0, d_x, d_y)`.
#[inline]
pub(crate) fn translation_twist<T: Scalar>(d: [T; 2]) -> Twist<T> {
    [T::zero(), d[0], d[1]]
}

/// Velocity of the body-fixed point at `p` for twist `s`: `v + w k x p`.
#[inline]
pub(crate) fn point_velocity<T: Scalar>(s: &Twist<T>, p: [T; 2]) -> [T; 2] {
    [s[1] - s[0] * p[1], s[2] + s[0] * p[0]]
}

/// Motion cross product `a x b` (the derivative of motion vector b moving with twist a).
#[inline]
pub(crate) fn cross_motion<T: Scalar>(a: &Twist<T>, b: &Twist<T>) -> Twist<T> {
    [
        T::zero(),
        -a[0] * b[2] + b[0] * a[2],
        a[0] * b[1] - b[0] * a[1],
    ]
}

/// Force cross product `a x* f` (the derivative of force vector f moving with twist a).
#[inline]
pub(crate) fn cross_force<T: Scalar>(a: &Twist<T>, f: &Wrench<T>) -> Wrench<T> {
    [a[1] * f[2] - a[2] * f[1], -a[0] * f[2], a[0] * f[1]]
}

/// Power pairing of a twist and a wrench.
#[inline]
pub(crate) fn dot3<T: Scalar>(s: &Twist<T>, f: &Wrench<T>) -> T {
    s[0] * f[0] + s[1] * f[1] + s[2] * f[2]
}

/// Spatial inertia of a rigid body about the reference origin, applied to twist `v`:
/// momentum `(I_c w + c x p, p)` with `p = m (v + w k x c)`, `c` the centre of mass.
#[inline]
pub(crate) fn inertia_times<T: Scalar>(
    mass: f64,
    inertia: f64,
    c: [T; 2],
    v: &Twist<T>,
) -> Wrench<T> {
    let vc = point_velocity(v, c);
    let px = vc[0] * mass;
    let py = vc[1] * mass;
    [v[0] * inertia + c[0] * py - c[1] * px, px, py]
}

/// The 3x3 spatial inertia (about the reference origin) of a body with centre of mass `c`.
pub(crate) fn inertia_matrix(mass: f64, inertia: f64, c: [f64; 2]) -> [[f64; 3]; 3] {
    [
        [
            inertia + mass * (c[0] * c[0] + c[1] * c[1]),
            -mass * c[1],
            mass * c[0],
        ],
        [-mass * c[1], mass, 0.0],
        [mass * c[0], 0.0, mass],
    ]
}
