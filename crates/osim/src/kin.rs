//! 3D rigid transforms (rotation matrix + translation) for the source model's kinematics.

/// 3-vector.
pub type V3 = [f64; 3];
/// Row-major 3x3 matrix.
pub type M3 = [[f64; 3]; 3];

/// `x -> r x + p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iso {
    /// Rotation.
    pub r: M3,
    /// Translation.
    pub p: V3,
}

/// Identity matrix.
pub const EYE: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// `m v`.
pub fn mv(m: &M3, v: V3) -> V3 {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// `a b`.
pub fn mm(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

/// Transpose.
pub fn tr(a: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = a[j][i];
        }
    }
    c
}

/// `a + b`.
pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a - b`.
pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `s a`.
pub fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Euclidean norm.
pub fn norm(a: V3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Rotation by `angle` about `axis` (normalized here; zero axis -> identity).
pub fn rot(axis: V3, angle: f64) -> M3 {
    let n = norm(axis);
    if n == 0.0 {
        return EYE;
    }
    let (x, y, z) = (axis[0] / n, axis[1] / n, axis[2] / n);
    let (s, c) = angle.sin_cos();
    let v = 1.0 - c;
    [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]
}

/// OpenSim frame orientation: body-fixed X-Y-Z rotation angles [rad].
pub fn body_xyz(a: V3) -> M3 {
    mm(
        &mm(&rot([1.0, 0.0, 0.0], a[0]), &rot([0.0, 1.0, 0.0], a[1])),
        &rot([0.0, 0.0, 1.0], a[2]),
    )
}

/// Angle between two nonzero vectors [rad].
pub fn angle_between(a: V3, b: V3) -> f64 {
    let c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (norm(a) * norm(b));
    c.clamp(-1.0, 1.0).acos()
}

impl Iso {
    /// Identity.
    pub const IDENTITY: Iso = Iso {
        r: EYE,
        p: [0.0; 3],
    };

    /// Pure translation.
    pub fn trans(p: V3) -> Self {
        Iso { r: EYE, p }
    }

    /// Pure rotation.
    pub fn rotation(r: M3) -> Self {
        Iso { r, p: [0.0; 3] }
    }

    /// `self * other` (apply `other` first).
    pub fn then(&self, other: &Iso) -> Iso {
        Iso {
            r: mm(&self.r, &other.r),
            p: add(mv(&self.r, other.p), self.p),
        }
    }

    /// Inverse.
    pub fn inv(&self) -> Iso {
        let rt = tr(&self.r);
        Iso {
            r: rt,
            p: scale(mv(&rt, self.p), -1.0),
        }
    }

    /// Maps a point.
    pub fn apply(&self, x: V3) -> V3 {
        add(mv(&self.r, x), self.p)
    }

    /// In-plane rotation angle (about z) of the x axis [rad].
    pub fn planar_angle(&self) -> f64 {
        self.r[1][0].atan2(self.r[0][0])
    }

    /// Angle between this frame's z axis and z [rad] (out-of-plane tilt).
    pub fn tilt(&self) -> f64 {
        angle_between([self.r[0][2], self.r[1][2], self.r[2][2]], [0.0, 0.0, 1.0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transforms_compose_and_invert() {
        let a = Iso {
            r: body_xyz([0.1, -0.4, 0.7]),
            p: [0.3, -0.2, 0.5],
        };
        let b = Iso {
            r: rot([1.0, 2.0, 3.0], 0.9),
            p: [-0.1, 0.4, 0.0],
        };
        let x = [0.2, 0.7, -1.1];
        let c = a.then(&b);
        let y = c.apply(x);
        let z = a.apply(b.apply(x));
        for k in 0..3 {
            assert!((y[k] - z[k]).abs() < 1e-14);
        }
        let back = c.inv().apply(y);
        for k in 0..3 {
            assert!((back[k] - x[k]).abs() < 1e-14);
        }
        assert!((Iso::rotation(rot([0.0, 0.0, 1.0], 0.3)).planar_angle() - 0.3).abs() < 1e-15);
    }
}
