//! Inverse dynamics (RNEA) against closed-form equations of motion, mass matrix against RNEA,
//! forward dynamics, and energy conservation under RK4.

use hilltop_body::{Model, ModelDescription};

/// Small deterministic generator (xorshift64*), so the tests need no extra dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

struct DoublePendulum {
    m1: f64,
    l1: f64,
    lc1: f64,
    i1: f64,
    m2: f64,
    lc2: f64,
    i2: f64,
    g: f64,
}

impl DoublePendulum {
    fn model(&self) -> Model {
        let text = format!(
            r#"
name = "double_pendulum"
gravity = [0.0, {g}]
[[body]]
name = "link1"
mass = {m1}
com = [0.0, {c1}]
inertia = {i1}
[[body]]
name = "link2"
mass = {m2}
com = [0.0, {c2}]
inertia = {i2}
[[joint]]
name = "shoulder"
type = "revolute"
parent = "ground"
child = "link1"
[[joint.coordinate]]
name = "q1"
[[joint]]
name = "elbow"
type = "revolute"
parent = "link1"
child = "link2"
location = [0.0, {l1}]
[[joint.coordinate]]
name = "q2"
"#,
            g = -self.g,
            m1 = self.m1,
            c1 = -self.lc1,
            i1 = self.i1,
            m2 = self.m2,
            c2 = -self.lc2,
            i2 = self.i2,
            l1 = -self.l1,
        );
        Model::from_toml_str(&text).unwrap()
    }

    /// Textbook Lagrangian equations of motion (angles from hanging down, q2 relative).
    fn tau(&self, q: [f64; 2], qd: [f64; 2], qdd: [f64; 2]) -> [f64; 2] {
        let (m1, l1, lc1, i1, m2, lc2, i2, g) = (
            self.m1, self.l1, self.lc1, self.i1, self.m2, self.lc2, self.i2, self.g,
        );
        let c2 = q[1].cos();
        let h = m2 * l1 * lc2 * q[1].sin();
        let m11 = m1 * lc1 * lc1 + i1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i2;
        let m12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
        let m22 = m2 * lc2 * lc2 + i2;
        let g1 = g * ((m1 * lc1 + m2 * l1) * q[0].sin() + m2 * lc2 * (q[0] + q[1]).sin());
        let g2 = g * m2 * lc2 * (q[0] + q[1]).sin();
        [
            m11 * qdd[0] + m12 * qdd[1] - h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]) + g1,
            m12 * qdd[0] + m22 * qdd[1] + h * qd[0] * qd[0] + g2,
        ]
    }
}

fn random_pendulum(rng: &mut Rng) -> DoublePendulum {
    DoublePendulum {
        m1: rng.range(0.5, 5.0),
        l1: rng.range(0.2, 1.0),
        lc1: rng.range(0.1, 0.5),
        i1: rng.range(0.01, 0.3),
        m2: rng.range(0.5, 5.0),
        lc2: rng.range(0.1, 0.5),
        i2: rng.range(0.01, 0.3),
        g: 9.81,
    }
}

#[test]
fn rnea_matches_double_pendulum_closed_form() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let p = random_pendulum(&mut rng);
        let model = p.model();
        let mut ws = model.workspace::<f64>();
        for _ in 0..20 {
            let q = [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0)];
            let qd = [rng.range(-5.0, 5.0), rng.range(-5.0, 5.0)];
            let qdd = [rng.range(-20.0, 20.0), rng.range(-20.0, 20.0)];
            let mut tau = [0.0; 2];
            model.inverse_dynamics(&mut ws, &q, &qd, &qdd, &mut tau);
            let expected = p.tau(q, qd, qdd);
            for i in 0..2 {
                worst = worst.max((tau[i] - expected[i]).abs() / (1.0 + expected[i].abs()));
            }
        }
    }
    eprintln!("double pendulum: worst relative RNEA error {worst:e}");
    assert!(worst < 1e-10, "worst relative error {worst:e}");
}

struct CartPole {
    cart: f64,
    pole: f64,
    l: f64,
    inertia: f64,
    g: f64,
}

impl CartPole {
    fn model(&self) -> Model {
        let text = format!(
            r#"
name = "cart_pole"
gravity = [0.0, {g}]
[[body]]
name = "cart"
mass = {mc}
com = [0.0, 0.0]
inertia = 0.1
[[body]]
name = "pole"
mass = {mp}
com = [0.0, {l}]
inertia = {ip}
[[joint]]
name = "rail"
type = "prismatic"
parent = "ground"
child = "cart"
axis = [1.0, 0.0]
[[joint.coordinate]]
name = "x"
[[joint]]
name = "pivot"
type = "revolute"
parent = "cart"
child = "pole"
[[joint.coordinate]]
name = "theta"
"#,
            g = -self.g,
            mc = self.cart,
            mp = self.pole,
            l = self.l,
            ip = self.inertia,
        );
        Model::from_toml_str(&text).unwrap()
    }

    /// Lagrangian equations of motion; theta from upright, pole centre of mass at
    /// (x - l sin theta, l cos theta).
    fn tau(&self, q: [f64; 2], qd: [f64; 2], qdd: [f64; 2]) -> [f64; 2] {
        let (mc, m, l, i, g) = (self.cart, self.pole, self.l, self.inertia, self.g);
        let (s, c) = q[1].sin_cos();
        [
            (mc + m) * qdd[0] - m * l * c * qdd[1] + m * l * s * qd[1] * qd[1],
            -m * l * c * qdd[0] + (m * l * l + i) * qdd[1] - m * g * l * s,
        ]
    }
}

#[test]
fn rnea_matches_cart_pole_closed_form() {
    let mut rng = Rng(0xdead_beef_cafe_f00d);
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let p = CartPole {
            cart: rng.range(0.5, 10.0),
            pole: rng.range(0.1, 3.0),
            l: rng.range(0.1, 1.5),
            inertia: rng.range(0.001, 0.5),
            g: 9.81,
        };
        let model = p.model();
        let mut ws = model.workspace::<f64>();
        for _ in 0..20 {
            let q = [rng.range(-2.0, 2.0), rng.range(-3.2, 3.2)];
            let qd = [rng.range(-3.0, 3.0), rng.range(-6.0, 6.0)];
            let qdd = [rng.range(-20.0, 20.0), rng.range(-40.0, 40.0)];
            let mut tau = [0.0; 2];
            model.inverse_dynamics(&mut ws, &q, &qd, &qdd, &mut tau);
            let expected = p.tau(q, qd, qdd);
            for i in 0..2 {
                worst = worst.max((tau[i] - expected[i]).abs() / (1.0 + expected[i].abs()));
            }
        }
    }
    eprintln!("cart-pole: worst relative RNEA error {worst:e}");
    assert!(worst < 1e-10, "worst relative error {worst:e}");
}

/// A free planar body (x, y, rotation) with an offset centre of mass against Newton-Euler:
/// Q_xy = m (a_c - g), Q_theta = I theta'' + (R c) x m (a_c - g).
#[test]
fn rnea_matches_free_body_newton_euler() {
    let (m, i, c) = (3.0, 0.2, [0.15, -0.1]);
    let text = format!(
        r#"
name = "free"
[[body]]
name = "b"
mass = {m}
com = [{}, {}]
inertia = {i}
[[joint]]
name = "base"
type = "planar"
parent = "ground"
child = "b"
[[joint.coordinate]]
name = "x"
[[joint.coordinate]]
name = "y"
[[joint.coordinate]]
name = "rz"
"#,
        c[0], c[1]
    );
    let model = Model::from_toml_str(&text).unwrap();
    let mut ws = model.workspace::<f64>();
    let mut rng = Rng(42);
    for _ in 0..50 {
        let q: Vec<f64> = (0..3).map(|_| rng.range(-2.0, 2.0)).collect();
        let qd: Vec<f64> = (0..3).map(|_| rng.range(-3.0, 3.0)).collect();
        let qdd: Vec<f64> = (0..3).map(|_| rng.range(-10.0, 10.0)).collect();
        let mut tau = vec![0.0; 3];
        model.inverse_dynamics(&mut ws, &q, &qd, &qdd, &mut tau);
        let (s, co) = q[2].sin_cos();
        let rc = [co * c[0] - s * c[1], s * c[0] + co * c[1]];
        // a_c = a_o + theta'' k x rc - theta'^2 rc
        let ac = [
            qdd[0] - qdd[2] * rc[1] - qd[2] * qd[2] * rc[0],
            qdd[1] + qdd[2] * rc[0] - qd[2] * qd[2] * rc[1],
        ];
        let f = [m * ac[0], m * (ac[1] + 9.81)];
        let expected = [f[0], f[1], i * qdd[2] + rc[0] * f[1] - rc[1] * f[0]];
        for k in 0..3 {
            assert!(
                (tau[k] - expected[k]).abs() < 1e-10 * (1.0 + expected[k].abs()),
                "coordinate {k}: {} vs {}",
                tau[k],
                expected[k]
            );
        }
    }
}

/// CRBA mass matrix equals the RNEA columns M e_j = RNEA(q, 0, e_j) - RNEA(q, 0, 0), and forward
/// dynamics inverts inverse dynamics.
#[test]
fn mass_matrix_and_forward_dynamics_agree_with_rnea() {
    let text = r#"
name = "chain"
[[body]]
name = "a"
mass = 2.0
com = [0.1, -0.2]
inertia = 0.05
[[body]]
name = "b"
mass = 1.5
com = [-0.05, -0.3]
inertia = 0.04
[[body]]
name = "c"
mass = 0.7
com = [0.02, -0.1]
inertia = 0.01
[[body]]
name = "d"
mass = 1.1
com = [0.0, -0.2]
inertia = 0.02
[[joint]]
name = "base"
type = "planar"
parent = "ground"
child = "a"
location = [0.1, 1.0]
orientation = 0.3
[[joint.coordinate]]
name = "x"
[[joint.coordinate]]
name = "y"
[[joint.coordinate]]
name = "rz"
[[joint]]
name = "j1"
type = "revolute"
parent = "a"
child = "b"
location = [0.05, -0.4]
[[joint.coordinate]]
name = "q1"
[[joint]]
name = "j2"
type = "prismatic"
parent = "b"
child = "c"
location = [0.0, -0.5]
axis = [0.3, -1.0]
[[joint.coordinate]]
name = "s"
[[joint]]
name = "j3"
type = "revolute"
parent = "a"
child = "d"
location = [-0.05, -0.4]
orientation = -0.2
[[joint.coordinate]]
name = "q3"
"#;
    let model = Model::from_toml_str(text).unwrap();
    let n = model.nq();
    let mut ws = model.workspace::<f64>();
    let mut rng = Rng(7);
    for _ in 0..10 {
        let q: Vec<f64> = (0..n).map(|_| rng.range(-1.5, 1.5)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
        let m = model.mass_matrix(&mut ws, &q);
        let zero = vec![0.0; n];
        let mut t0 = vec![0.0; n];
        model.inverse_dynamics(&mut ws, &q, &zero, &zero, &mut t0);
        for j in 0..n {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            let mut tj = vec![0.0; n];
            model.inverse_dynamics(&mut ws, &q, &zero, &e, &mut tj);
            for i in 0..n {
                let col = tj[i] - t0[i];
                assert!((m[(i, j)] - col).abs() < 1e-12, "M[{i},{j}]");
            }
        }
        // Sparsity: entries off the branch are zero (legs j2 and j3 are on different branches).
        let (s, q3) = (4, 5);
        assert!(!model.skeleton_row_dependencies(s).contains(&q3));
        assert_eq!(m[(s, q3)], 0.0);
        // Forward dynamics inverts RNEA.
        let tau: Vec<f64> = (0..n).map(|_| rng.range(-5.0, 5.0)).collect();
        let qdd = model.forward_dynamics(&mut ws, &q, &qd, &tau).unwrap();
        let mut back = vec![0.0; n];
        model.inverse_dynamics(&mut ws, &q, &qd, &qdd, &mut back);
        for i in 0..n {
            assert!((back[i] - tau[i]).abs() < 1e-9, "row {i}");
        }
        // Kinetic energy from body velocities equals 1/2 qd' M qd.
        let (kin, _) = model.energy(&mut ws, &q, &qd);
        let qdv = nalgebra::DVector::from_vec(qd.clone());
        let quad = 0.5 * (qdv.transpose() * &m * &qdv)[(0, 0)];
        assert!((kin - quad).abs() < 1e-12 * (1.0 + kin));
    }
}

fn rk4_step(
    model: &Model,
    ws: &mut hilltop_body::Workspace<f64>,
    q: &mut [f64],
    qd: &mut [f64],
    h: f64,
) {
    let n = q.len();
    let zero = vec![0.0; n];
    let f = |ws: &mut hilltop_body::Workspace<f64>, q: &[f64], qd: &[f64]| -> Vec<f64> {
        model.forward_dynamics(ws, q, qd, &zero).unwrap()
    };
    let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| x + s * y).collect()
    };
    let k1v = qd.to_vec();
    let k1a = f(ws, q, qd);
    let q2 = add(q, &k1v, h / 2.0);
    let v2 = add(qd, &k1a, h / 2.0);
    let k2a = f(ws, &q2, &v2);
    let q3 = add(q, &v2, h / 2.0);
    let v3 = add(qd, &k2a, h / 2.0);
    let k3a = f(ws, &q3, &v3);
    let q4 = add(q, &v3, h);
    let v4 = add(qd, &k3a, h);
    let k4a = f(ws, &q4, &v4);
    for i in 0..n {
        q[i] += h / 6.0 * (k1v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        qd[i] += h / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i]);
    }
}

/// A passive double pendulum conserves energy: RK4 with h = 1 ms over 3 s keeps the total energy
/// within 1e-8 of its scale (RK4's local error is O(h^5); the motion is large-amplitude).
#[test]
fn passive_double_pendulum_conserves_energy() {
    let p = DoublePendulum {
        m1: 2.0,
        l1: 0.6,
        lc1: 0.3,
        i1: 0.06,
        m2: 1.2,
        lc2: 0.25,
        i2: 0.03,
        g: 9.81,
    };
    let model = p.model();
    let mut ws = model.workspace::<f64>();
    let mut q = vec![1.2, -0.7];
    let mut qd = vec![0.0, 1.0];
    let (k0, v0) = model.energy(&mut ws, &q, &qd);
    let e0 = k0 + v0;
    // Independent potential energy from the closed-form centre-of-mass heights.
    let v_closed = -9.81
        * (p.m1 * p.lc1 * q[0].cos() + p.m2 * (p.l1 * q[0].cos() + p.lc2 * (q[0] + q[1]).cos()));
    assert!((v0 - v_closed).abs() < 1e-12);
    let scale = (p.m1 + p.m2) * 9.81 * (p.l1 + p.lc2);
    let mut worst: f64 = 0.0;
    let mut moved: f64 = 0.0;
    for _ in 0..3000 {
        rk4_step(&model, &mut ws, &mut q, &mut qd, 1e-3);
        let (k, v) = model.energy(&mut ws, &q, &qd);
        worst = worst.max((k + v - e0).abs());
        moved = moved.max(k);
    }
    assert!(
        moved > 0.1 * scale,
        "the pendulum should swing (max KE {moved})"
    );
    eprintln!("double pendulum RK4: energy drift {worst:e} J over 3 s (scale {scale} J)");
    assert!(
        worst < 1e-8 * scale,
        "energy drift {worst:e} J (scale {scale} J)"
    );
}

#[test]
fn description_round_trips_through_toml() {
    let p = DoublePendulum {
        m1: 1.0,
        l1: 0.5,
        lc1: 0.25,
        i1: 0.02,
        m2: 1.0,
        lc2: 0.25,
        i2: 0.02,
        g: 9.81,
    };
    let model = p.model();
    let text = model.description().to_toml_string().unwrap();
    let back = ModelDescription::from_toml_str(&text).unwrap();
    assert_eq!(&back, model.description());
}

/// An external point force maps to generalized forces by J^T f: on the cart-pole, a force F at
/// the pole tip (0, L) gives Q_x = F_x and Q_theta = (p - o) x F with p - o = (-L sin, L cos).
#[test]
fn external_point_force_generalized_forces() {
    let p = CartPole {
        cart: 1.0,
        pole: 0.5,
        l: 0.4,
        inertia: 0.01,
        g: 9.81,
    };
    let model = p.model();
    let (len, theta): (f64, f64) = (0.8, 0.6);
    let f: [f64; 2] = [3.0, -2.0];
    let mut out = vec![0.0; 2];
    model.add_point_force(1, [0.0, len], &[0.2, theta], f, &mut out);
    let r = [-len * theta.sin(), len * theta.cos()];
    assert!((out[0] - f[0]).abs() < 1e-14);
    assert!((out[1] - (r[0] * f[1] - r[1] * f[0])).abs() < 1e-14);
}

/// A massless, inertia-free chain has a singular mass matrix: the model is rejected when it is
/// built (naming the coordinate), and forward dynamics reports a singular mass matrix (here at a
/// non-finite state) instead of returning garbage.
#[test]
fn singular_mass_matrix_is_reported() {
    let text = r#"
name = "massless"
[[body]]
name = "a"
mass = 0.0
com = [0.0, 0.0]
inertia = 0.0
[[joint]]
name = "j"
type = "revolute"
parent = "ground"
child = "a"
[[joint.coordinate]]
name = "q"
"#;
    let e = Model::from_toml_str(text).unwrap_err().to_string();
    assert!(
        e.contains("coordinate(s) `q` move no mass or inertia"),
        "{e}"
    );
    let model = Model::from_toml_str(&text.replace("inertia = 0.0", "inertia = 0.1")).unwrap();
    let mut ws = model.workspace::<f64>();
    let e = model
        .forward_dynamics(&mut ws, &[f64::NAN], &[0.0], &[1.0])
        .unwrap_err();
    assert!(e.to_string().contains("not positive definite"), "{e}");
    assert!(
        model
            .forward_dynamics(&mut ws, &[0.0], &[0.0], &[1.0, 2.0])
            .is_err()
    );
}
