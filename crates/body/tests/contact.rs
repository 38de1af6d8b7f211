//! Smooth contact: continuity of force and derivatives across touchdown, the contact
//! generalized force as J^T f (power balance), and a block settling at the closed-form static
//! penetration.

use hilltop_body::contact::{friction_force, normal_force, static_penetration};
use hilltop_body::{ContactParams, Model, Workspace};
use num_dual::{Dual2_64, Dual64, DualNum};

fn law() -> ContactParams {
    ContactParams {
        stiffness: 1e5,
        exponent: 1.5,
        dissipation: 3.0,
        smoothing: 1e-3,
        rate_smoothing: 0.01,
        friction: 0.8,
        transition_velocity: 0.05,
        viscous_friction: 0.5,
        ground_height: 0.0,
    }
}

/// F, dF/ddelta, d2F/ddelta2 at penetration `delta` (rate `rate`), by second-order duals.
fn derivs(law: &ContactParams, delta: f64, rate: f64, kinked: bool) -> [f64; 3] {
    let x = Dual2_64::from(delta).derivative();
    let r = Dual2_64::from(rate);
    let f = if kinked {
        // A non-smooth reference law: max(delta, 0)^1.5 (1 + d rate).
        if delta > 0.0 {
            x.powf(1.5) * law.stiffness * (r * law.dissipation + 1.0)
        } else {
            Dual2_64::from(0.0)
        }
    } else {
        normal_force(law, x, r)
    };
    [f.re, f.v1, f.v2]
}

/// Largest change of F, F', F'' between neighbouring samples of a grid across touchdown
/// (delta in [-5 eps, 5 eps]), relative to each quantity's magnitude on the grid.
fn max_jumps(law: &ContactParams, n: usize, kinked: bool) -> [f64; 3] {
    let eps = law.smoothing;
    let pts: Vec<[f64; 3]> = (0..=n)
        .map(|i| {
            derivs(
                law,
                -5.0 * eps + 10.0 * eps * i as f64 / n as f64 + 1e-13,
                0.1,
                kinked,
            )
        })
        .collect();
    let mut out = [0.0; 3];
    for d in 0..3 {
        let scale = pts.iter().map(|p| p[d].abs()).fold(0.0, f64::max);
        out[d] = pts
            .windows(2)
            .map(|w| (w[1][d] - w[0][d]).abs())
            .fold(0.0, f64::max)
            / scale;
    }
    out
}

/// Continuity test: on a continuous function with bounded derivative the largest jump between
/// neighbouring samples halves when the grid is refined twice; at a discontinuity it does not.
/// The same check is shown to flag a kinked law, so it can fail.
#[test]
fn normal_force_and_derivatives_are_continuous_across_touchdown() {
    let law = law();
    let coarse = max_jumps(&law, 2000, false);
    let fine = max_jumps(&law, 4000, false);
    for d in 0..3 {
        let ratio = fine[d] / coarse[d];
        assert!(
            ratio < 0.55,
            "derivative {d}: jump ratio {ratio} (not continuous)"
        );
    }
    let kc = max_jumps(&law, 2000, true);
    let kf = max_jumps(&law, 4000, true);
    assert!(
        kf[2] / kc[2] > 0.9,
        "the kinked reference must fail the check"
    );
    // Dual derivatives against central differences of the lower one, straddling touchdown.
    for delta in [-2e-3, -1e-4, 0.0, 1e-4, 2e-3] {
        let h = 1e-8;
        let d0 = derivs(&law, delta, 0.1, false);
        let dp = derivs(&law, delta + h, 0.1, false);
        let dm = derivs(&law, delta - h, 0.1, false);
        let fd1 = (dp[0] - dm[0]) / (2.0 * h);
        let fd2 = (dp[1] - dm[1]) / (2.0 * h);
        assert!(
            (d0[1] - fd1).abs() < 1e-6 * (1.0 + d0[1].abs()),
            "F' at {delta}"
        );
        assert!(
            (d0[2] - fd2).abs() < 1e-5 * (1.0 + d0[2].abs()),
            "F'' at {delta}"
        );
        assert!(d0[0] > 0.0, "the force never pulls");
    }
    // Far above the ground the force vanishes; deep in contact it is the Hunt-Crossley value.
    assert!(normal_force(&law, -0.05, 0.0) < 1e-15);
    let d = 0.02_f64;
    let hc = law.stiffness * d.powf(1.5) * 1.0;
    assert!((normal_force(&law, d, 0.0) - hc).abs() < 1e-6 * hc);
    // Fast separation: the clamped damping factor keeps the force >= 0 and smooth.
    assert!(normal_force(&law, d, -10.0) >= 0.0);
}

#[test]
fn friction_is_smooth_and_opposes_slip() {
    let law = law();
    let n = 100.0;
    for v in [-1.0, -0.01, 0.0, 0.01, 1.0] {
        let f: f64 = friction_force(&law, n, v);
        assert!(f * v <= 0.0);
        let x = Dual2_64::from(v).derivative();
        let fd = friction_force(&law, Dual2_64::from(n), x);
        // d/dv at 0: -n (mu / v_t + mu_v).
        if v == 0.0 {
            let expected = -n * (law.friction / law.transition_velocity + law.viscous_friction);
            assert!((fd.v1 - expected).abs() < 1e-9);
        }
    }
    // Saturates at mu n (+ viscous) for fast slip.
    let f = friction_force(&law, n, 2.0);
    assert!((f + n * (law.friction + law.viscous_friction * 2.0)).abs() < 1e-9);
}

const BLOCK: &str = r#"
name = "block"
[[body]]
name = "block"
mass = 10.0
com = [0.0, 0.0]
inertia = 0.05
[[joint]]
name = "free"
type = "planar"
parent = "ground"
child = "block"
[[joint.coordinate]]
name = "x"
[[joint.coordinate]]
name = "y"
[[joint.coordinate]]
name = "rz"
[[contact]]
name = "left"
body = "block"
location = [-0.1, -0.04]
radius = 0.01
law = { stiffness = 1e5, exponent = 1.5, dissipation = 3.0, smoothing = 1e-3, rate_smoothing = 0.01, friction = 0.8, transition_velocity = 0.05, viscous_friction = 0.0 }
[[contact]]
name = "right"
body = "block"
location = [0.1, -0.04]
radius = 0.01
law = { stiffness = 1e5, exponent = 1.5, dissipation = 3.0, smoothing = 1e-3, rate_smoothing = 0.01, friction = 0.8, transition_velocity = 0.05, viscous_friction = 0.0 }
"#;

fn accel(model: &Model, ws: &mut Workspace<f64>, q: &[f64], qd: &[f64]) -> Vec<f64> {
    let mut tau = vec![0.0; 3];
    model.applied_forces(q, qd, &[], &[], &mut tau);
    model.forward_dynamics(ws, q, qd, &tau).unwrap()
}

/// A 10 kg block on two contact spheres, dropped from 5 mm with a small tilt, settles (RK4,
/// h = 0.5 ms, 3 s) level, at rest, at the closed-form penetration of the law for half its
/// weight per sphere: with s = (W / (k eta ln(1 + e^(1/eta))))^(1/n),
/// delta = eps ln(exp(s/eps) - 1) (Hunt-Crossley damping vanishes at rest).
#[test]
fn block_settles_at_closed_form_penetration() {
    let model = Model::from_toml_str(BLOCK).unwrap();
    let mut ws = model.workspace::<f64>();
    let g = 9.81;
    let w = 10.0 * g / 2.0;
    let l = &model.contacts()[0].law;
    let h1 = l.rate_smoothing * (1.0 + (1.0 / l.rate_smoothing).exp()).ln();
    let s = (w / (l.stiffness * h1)).powf(1.0 / l.exponent);
    let expected = l.smoothing * ((s / l.smoothing).exp() - 1.0).ln();
    assert!((static_penetration(l, w).unwrap() - expected).abs() < 1e-12);
    assert!(
        expected > 5e-3 && expected < 7e-3,
        "about (49/1e5)^(2/3) = 6.2 mm"
    );

    // Sphere bottoms at y = centre_y - 0.04 - 0.01: start 5 mm above the ground, tilted.
    let mut q = vec![0.0, 0.055, 0.02];
    let mut qd = vec![0.0, 0.0, 0.0];
    let h = 5e-4;
    for _ in 0..6000 {
        let add = |a: &[f64], b: &[f64], c: f64| -> Vec<f64> {
            a.iter().zip(b).map(|(x, y)| x + c * y).collect()
        };
        let a1 = accel(&model, &mut ws, &q, &qd);
        let (q2, v2) = (add(&q, &qd, h / 2.0), add(&qd, &a1, h / 2.0));
        let a2 = accel(&model, &mut ws, &q2, &v2);
        let (q3, v3) = (add(&q, &v2, h / 2.0), add(&qd, &a2, h / 2.0));
        let a3 = accel(&model, &mut ws, &q3, &v3);
        let (q4, v4) = (add(&q, &v3, h), add(&qd, &a3, h));
        let a4 = accel(&model, &mut ws, &q4, &v4);
        for i in 0..3 {
            q[i] += h / 6.0 * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qd[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
    }
    for c in 0..2 {
        let f = model.contact_force(c, &q, &qd);
        assert!(
            (f.penetration - expected).abs() < 1e-9,
            "contact {c}: penetration {} m, expected {expected} m",
            f.penetration
        );
        assert!((f.normal - w).abs() < 1e-5, "normal force {}", f.normal);
    }
    assert!(q[2].abs() < 1e-9, "level: tilt {}", q[2]);
    assert!(qd.iter().all(|v| v.abs() < 1e-8), "at rest: {qd:?}");

    // Standing still, the ground carries the whole weight m g, at the centre of pressure midway
    // between the two spheres (equal loads), on the ground line; the block has no `_r`/`_l`
    // body, so its contacts form one group named after the body.
    let groups = model.contact_groups();
    assert_eq!(groups.len(), 1);
    assert_eq!(
        (groups[0].name.as_str(), groups[0].contacts.as_slice()),
        ("block", &[0, 1][..])
    );
    let r = model.ground_reaction(&groups[0].contacts, &q, &qd);
    assert!((r.force[1] - 10.0 * g).abs() < 1e-5, "F_y {}", r.force[1]);
    assert!(r.force[0].abs() < 1e-6, "F_x {}", r.force[0]);
    assert!((r.cop[0] - q[0]).abs() < 1e-8, "COP x {}", r.cop[0]);
    assert_eq!(r.cop[1], 0.0);
}

/// Power balance: the contact's generalized force dotted with qd equals the contact force
/// dotted with the contact point's velocity (J^T f is the transpose of the point Jacobian).
/// The point velocity is taken from AD of the point position along qd.
#[test]
fn contact_generalized_force_is_jacobian_transpose() {
    let model = Model::from_toml_str(
        &std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../problems/models/gait2d.toml"),
        )
        .unwrap(),
    )
    .unwrap();
    let n = model.nq();
    let mut q = model.default_q();
    q[model.coordinate_index("pelvis_ty").unwrap()] -= 0.004;
    q[model.coordinate_index("ankle_angle_r").unwrap()] = 0.05;
    let qd: Vec<f64> = (0..n).map(|i| 0.3 * ((i as f64) * 1.3).sin()).collect();
    for c in 0..model.contacts().len() {
        let f = model.contact_force(c, &q, &qd);
        let mut tau = vec![0.0; n];
        model.contact_generalized_force(c, &q, &qd, &mut tau);
        let power_q: f64 = tau.iter().zip(&qd).map(|(a, b)| a * b).sum();
        // Velocity of the body point at the contact point, by AD along qd.
        let ct = &model.contacts()[c];
        let local = {
            let pose = model.body_pose(&q, ct.body);
            let d = [f.point[0] - pose.origin[0], f.point[1] - pose.origin[1]];
            [
                pose.cos * d[0] + pose.sin * d[1],
                -pose.sin * d[0] + pose.cos * d[1],
            ]
        };
        let qdual: Vec<Dual64> = q
            .iter()
            .zip(&qd)
            .map(|(x, v)| Dual64::new(*x, *v))
            .collect();
        let p = model.point_position(&qdual, ct.body, local);
        let v = [p[0].eps, p[1].eps];
        let power_f = f.friction * v[0] + f.normal * v[1];
        assert!(f.normal > 1.0 || f.penetration < 0.0);
        assert!(
            (power_q - power_f).abs() < 1e-9 * (1.0 + power_f.abs()),
            "{}: {power_q} vs {power_f}",
            ct.name
        );
    }
}

#[test]
fn derivatives_stay_finite_far_from_the_ground() {
    // Regression: 3 m above the ground (delta / eps = -3000) the smoothed penetration underflows
    // to 0 and the power law's second derivative formed 0 * inf = NaN. Force and derivatives must
    // be exactly 0 there, and tiny but finite where the penetration is merely small.
    let law = law();
    for delta in [-3.0, -0.8, -0.05] {
        let [f, df, d2f] = derivs(&law, delta, 0.3, false);
        assert!(
            f.is_finite() && df.is_finite() && d2f.is_finite(),
            "{delta}"
        );
        assert!(
            f.abs() <= 1e-20 && df.abs() <= 1e-15 && d2f.abs() <= 1e-10,
            "{delta}: {f} {df} {d2f}"
        );
    }
    let [f, df, d2f] = derivs(&law, -0.01, 0.0, false);
    assert!(f > 0.0 && df > 0.0 && d2f.is_finite());
}

/// The ground reaction of a foot against the contact law written out here (not the library's
/// functions): per sphere F_n = k s^n eta ln(1 + exp((1 + d delta') / eta)) with
/// s = eps ln(1 + exp(delta / eps)), F_t = -F_n (mu tanh(v / v_0) + mu_v v), delta and the
/// velocities of the sphere's lowest point from the body pose and AD along qd. The resultant
/// is their sum, the centre of pressure the normal-force-weighted mean of the two points'
/// x (closed form for two spheres: (F_1 x_1 + F_2 x_2) / (F_1 + F_2)), the free moment
/// sum delta_i F_t,i. Sides come from the body names: heel_r, front_r on talus_r -> `r`.
#[test]
fn ground_reaction_of_a_foot_is_the_sum_of_its_spheres() {
    let model = Model::from_toml_str(
        &std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../problems/models/gait2d.toml"),
        )
        .unwrap(),
    )
    .unwrap();
    let groups = model.contact_groups();
    let names = |g: &hilltop_body::ContactGroup| -> Vec<String> {
        g.contacts
            .iter()
            .map(|&c| model.contacts()[c].name.clone())
            .collect()
    };
    assert_eq!(groups.len(), 2);
    assert_eq!(groups[0].name, "r");
    assert_eq!(names(&groups[0]), ["heel_r", "front_r"]);
    assert_eq!(groups[1].name, "l");
    assert_eq!(names(&groups[1]), ["heel_l", "front_l"]);

    let n = model.nq();
    let mut q = model.default_q();
    q[model.coordinate_index("pelvis_ty").unwrap()] -= 0.01;
    q[model.coordinate_index("ankle_angle_r").unwrap()] = 0.04;
    q[model.coordinate_index("knee_angle_l").unwrap()] = -0.3;
    let qd: Vec<f64> = (0..n)
        .map(|i| 0.05 * ((i as f64) * 0.7 + 0.3).cos())
        .collect();
    let qdual: Vec<Dual64> = q
        .iter()
        .zip(&qd)
        .map(|(x, v)| Dual64::new(*x, *v))
        .collect();
    for g in &groups {
        let (mut fx, mut fy, mut mx, mut tz) = (0.0, 0.0, 0.0, 0.0);
        let mut normals = Vec::new();
        for &c in &g.contacts {
            let ct = &model.contacts()[c];
            let l = &ct.law;
            // lowest point of the sphere, in the body frame: centre - R along ground y
            let pose = model.body_pose(&q, ct.body);
            let centre = model.point_position(&q, ct.body, ct.location);
            let d = [
                centre[0] - pose.origin[0],
                centre[1] - ct.radius - pose.origin[1],
            ];
            let local = [
                pose.cos * d[0] + pose.sin * d[1],
                -pose.sin * d[0] + pose.cos * d[1],
            ];
            let p = model.point_position(&qdual, ct.body, local);
            let delta = l.ground_height - p[1].re;
            let rate = -p[1].eps;
            let s = l.smoothing * (1.0 + (delta / l.smoothing).exp()).ln();
            let fn_ = l.stiffness
                * s.powf(l.exponent)
                * l.rate_smoothing
                * (1.0 + ((1.0 + l.dissipation * rate) / l.rate_smoothing).exp()).ln();
            let v = p[0].eps;
            let ft =
                -fn_ * (l.friction * (v / l.transition_velocity).tanh() + l.viscous_friction * v);
            fx += ft;
            fy += fn_;
            mx += fn_ * p[0].re;
            tz += delta * ft;
            normals.push((fn_, p[0].re));
        }
        let r = model.ground_reaction(&g.contacts, &q, &qd);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
        assert!(
            close(r.force[0], fx),
            "{}: F_x {} vs {fx}",
            g.name,
            r.force[0]
        );
        assert!(
            close(r.force[1], fy),
            "{}: F_y {} vs {fy}",
            g.name,
            r.force[1]
        );
        let [(f1, x1), (f2, x2)] = [normals[0], normals[1]];
        assert!(close(r.cop[0], (f1 * x1 + f2 * x2) / (f1 + f2)));
        assert!(close(r.cop[0], mx / fy));
        assert_eq!(r.cop[1], 0.0);
        assert!(close(r.torque, tz), "{}: T_z {} vs {tz}", g.name, r.torque);
        if g.name == "r" {
            assert!(
                fy > 100.0 && f1 > 1.0 && f2 > 1.0,
                "right foot loaded: {f1} {f2}"
            );
        }
    }
}
