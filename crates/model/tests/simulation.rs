//! Forward simulations checked against independent references: an isometric tetanus against
//! the closed-form curves (Eqs. 8, 19, 30), the chapter's Fig. 3 burst against the time
//! constants of Eqs. 14-15 and the exact solution of Eq. 11, energy conservation of a passive
//! pendulum, and the explicit and stiff integrators against each other.

mod support;

use hilltop_body::{Model, ModelDescription};
use hilltop_model::{InitialState, MuscleMapping, MusculoskeletalModel, simulate};
use hilltop_sim::{
    Dopri5Settings, Extrapolation, IntegratorSettings, Interpolated, Interpolation, Radau5Settings,
};

fn methods(rtol: f64, atol: f64) -> [(&'static str, IntegratorSettings); 2] {
    let mut d = IntegratorSettings::Dopri5(Dopri5Settings::default());
    d.set_tolerances(rtol, atol);
    let mut r = IntegratorSettings::Radau5(Radau5Settings::default());
    r.set_tolerances(rtol, atol);
    [("dopri5", d), ("radau5", r)]
}

fn zoh(times: Vec<f64>, rows: &[Vec<f64>]) -> Interpolated {
    Interpolated::new(
        times,
        rows,
        Interpolation::ZeroOrderHold,
        Extrapolation::Clamp,
    )
    .unwrap()
}

/// One muscle of fixed length `lm` (a moment arm of zero on a rail the muscle cannot move;
/// gravity acts across the rail), hilltop-muscle's default curves.
fn isometric_model(lm: f64) -> MusculoskeletalModel {
    let toml = format!(
        r#"
name = "isometric"
[[body]]
name = "block"
mass = 1.0
com = [0.0, 0.0]
inertia = 0.0
[[joint]]
name = "rail"
type = "prismatic"
parent = "ground"
child = "block"
location = [0.0, 0.0]
axis = [1.0, 0.0]
[[joint.coordinate]]
name = "x"
default = 0.0
[[muscle]]
name = "tetanus"
f_max = 1000.0
l_opt = 0.10
l_slack = 0.20
ft = 0.5
[muscle.path]
type = "moment_arms"
length_at_zero = {lm}
arms = [{{ coordinate = "x", r = 0.0 }}]
"#
    );
    MusculoskeletalModel::new(
        Model::from_toml_str(&toml).unwrap(),
        &MuscleMapping::default(),
    )
    .unwrap()
}

/// Closed-form isometric tetanus written from the chapter, independent of hilltop-muscle:
/// the `l` where the SEC force (Eq. 8, K1 from Eq. 7) equals `F_o FL(l) FV(0)` with Gaussian
/// FL (Eq. 19, W2 = 0.3) and Hatze FV at zero velocity (Eq. 30: C_ecc/2 (1 + tanh(-A_H B_H)),
/// C_ecc = 1.5, A_H = 3, B_H = -0.1, which is 0.96848). Returns (l, F_SEC).
fn tetanus_reference(lm: f64) -> (f64, f64) {
    let (f_o, l_o, l_u, u0, k0, w2): (f64, f64, f64, f64, f64, f64) =
        (1000.0, 0.10, 0.20, 0.04, 10.0, 0.3);
    let fv0 = 1.5 / 2.0 * (1.0 + (3.0f64 * 0.1).tanh());
    assert!((fv0 - 0.9685).abs() < 1e-4);
    let k1 = f_o / (u0 * l_u).powi(2);
    let sec = |l: f64| {
        let x = lm - l * l_o - l_u;
        k0 * x + if x > 0.0 { k1 * x * x } else { 0.0 }
    };
    let cc = |l: f64| f_o * (-(l - 1.0f64).powi(2) / w2).exp() * fv0;
    let (mut lo, mut hi) = (0.3, (lm - l_u) / l_o);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if sec(mid) > cc(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let l = 0.5 * (lo + hi);
    (l, sec(l))
}

#[test]
fn isometric_tetanus_settles_at_the_closed_form_force() {
    for lm in [0.31, 0.335] {
        let model = isometric_model(lm);
        let (l_ref, f_ref) = tetanus_reference(lm);
        // 20 ms at 5 % excitation, then maximal excitation for 1.5 s (28 time constants).
        let e = zoh(vec![0.0, 0.02], &[vec![0.05], vec![1.0]]);
        let start = InitialState::Equilibrium {
            q: vec![0.0],
            qd: vec![0.0],
        };
        for (method, settings) in methods(1e-8, 1e-10) {
            let r = simulate(&model, Some(&e), &start, &settings, &[0.0, 0.02, 1.52]).unwrap();
            assert!(r.status.is_success(), "{method}: {}", r.status);
            let before = &r.muscles[1][0];
            let end = &r.muscles[2][0];
            let fl = (-(end.normalized_fiber_length - 1.0f64).powi(2) / 0.3).exp();
            let fv0 = 1.5 / 2.0 * (1.0 + (0.3f64).tanh());
            println!(
                "L_m = {lm}, {method}: F_SEC {:.1} N -> {:.6} N (closed form {f_ref:.6} N), \
                 l {:.6} (closed form {l_ref:.6}), {} steps",
                before.tendon_force, end.tendon_force, end.normalized_fiber_length, r.stats.steps
            );
            // it did contract: far from the 5 % force at the start
            assert!(before.tendon_force < 0.2 * f_ref);
            assert!((end.activation - 1.0).abs() < 1e-9);
            assert!((end.tendon_force - f_ref).abs() < 1e-6 * f_ref);
            assert!((end.normalized_fiber_length - l_ref).abs() < 1e-8);
            // F_SEC = F_o FL(l) FV(0) at the simulated l
            assert!((end.tendon_force - 1000.0 * fl * fv0).abs() < 1e-6 * f_ref);
            // settled: the CC is (nearly) isometric; 1e-5 L_o/s is what a fiber-length error
            // of ~1e-9 (the tolerance) leaves through the stiff tendon and the FV slope
            assert!(end.normalized_fiber_velocity.abs() < 1e-5);
        }
    }
}

/// The pendulum with both muscles' FT set to `ft` (time constants from Eqs. 14-15).
fn pendulum_with_ft(ft: f64) -> MusculoskeletalModel {
    let body = support::body("pendulum");
    let mut muscles = MusculoskeletalModel::new(body.clone(), &MuscleMapping::default())
        .unwrap()
        .muscles()
        .to_vec();
    for m in &mut muscles {
        m.params.ft = ft;
    }
    MusculoskeletalModel::with_muscles(body, muscles).unwrap()
}

/// First time after `start` at which `series` crosses `level` (linear interpolation).
fn crossing(times: &[f64], series: &[f64], start: f64, level: f64) -> f64 {
    for i in 1..times.len() {
        if times[i - 1] < start {
            continue;
        }
        let (a, b) = (series[i - 1] - level, series[i] - level);
        if a == 0.0 {
            return times[i - 1];
        }
        if a * b < 0.0 {
            return times[i - 1] + (times[i] - times[i - 1]) * a / (a - b);
        }
    }
    panic!("no crossing of {level} after {start}");
}

#[test]
fn fig3_burst_rise_and_fall_follow_eqs_14_15() {
    // Chapter Fig. 3: a 400 ms burst of maximal excitation for FT = 0, 0.5, 1, here driving
    // both muscles of the pendulum model (full model: muscles, skeleton, forward dynamics).
    // Outside the burst the excitation is e_b = 0.01 instead of 0 (zero activation has no
    // fiber velocity). Eq. 11 gives, exactly:
    //   rise:  1 - a decays with rate c1 + c2 = 1/tau1            (Eq. 14: 0.080 - 0.050 FT)
    //   fall:  a - e_b decays with rate c1 e_b + c2 -> 1/tau2     (Eq. 15: 0.095 - 0.060 FT)
    let (eb, t_on, t_off) = (0.01, 0.1, 0.5);
    let e = zoh(
        vec![0.0, t_on, t_off],
        &[vec![eb, eb], vec![1.0, 1.0], vec![eb, eb]],
    );
    let times: Vec<f64> = (0..=8000).map(|i| i as f64 * 1e-4).collect();
    let start = InitialState::Equilibrium {
        q: vec![0.0],
        qd: vec![0.0],
    };
    let mut settings = IntegratorSettings::default();
    settings.set_tolerances(1e-9, 1e-11);
    let mut previous_rise = f64::INFINITY;
    for ft in [0.0, 0.5, 1.0] {
        let model = pendulum_with_ft(ft);
        let r = simulate(&model, Some(&e), &start, &settings, &times).unwrap();
        assert!(r.status.is_success(), "FT {ft}: {}", r.status);
        let (tau1, tau2) = (0.080 - 0.050 * ft, 0.095 - 0.060 * ft);
        let (c2, c1) = (1.0 / tau2, 1.0 / tau1 - 1.0 / tau2);
        let k_fall = c1 * eb + c2;
        for m in 0..2 {
            let a = r.state_series(model.activation_index(m));
            // rise: time to cover 1 - 1/e of the way from e_b to 1
            let rise = crossing(&times, &a, t_on, 1.0 - (1.0 - eb) / std::f64::consts::E) - t_on;
            // fall: time for a - e_b to drop by 1/e from its value at the burst's end
            let a_end = a[5000];
            let fall = crossing(&times, &a, t_off, eb + (a_end - eb) / std::f64::consts::E) - t_off;
            println!(
                "FT {ft}, muscle {m}: rise {rise:.6} s (tau1 {tau1:.6}), fall {fall:.6} s \
                 (1/(c1 e_b + c2) {:.6}, tau2 {tau2:.6})",
                1.0 / k_fall
            );
            assert!((rise - tau1).abs() < 1e-4 * tau1);
            assert!((fall - 1.0 / k_fall).abs() < 1e-4 * tau2);
            assert!(
                (fall - tau2).abs() < 0.01 * tau2,
                "e_b = 0.01 shifts the fall by < 1 %"
            );
            // whole curve against the exact piecewise solution of Eq. 11
            let exact = |t: f64| {
                if t < t_on {
                    eb
                } else if t < t_off {
                    1.0 - (1.0 - eb) * (-(t - t_on) / tau1).exp()
                } else {
                    let a1 = 1.0 - (1.0 - eb) * (-(t_off - t_on) / tau1).exp();
                    eb + (a1 - eb) * (-k_fall * (t - t_off)).exp()
                }
            };
            let worst = times
                .iter()
                .zip(&a)
                .map(|(&t, &v)| (v - exact(t)).abs())
                .fold(0.0, f64::max);
            println!("FT {ft}, muscle {m}: max |a - exact Eq. 11 solution| = {worst:.2e}");
            assert!(worst < 5e-8, "FT {ft}: activation error {worst:e}");
        }
        // faster fibers rise faster (Fig. 3)
        let rise0 = crossing(
            &times,
            &r.state_series(model.activation_index(0)),
            t_on,
            0.5,
        );
        assert!(rise0 < previous_rise);
        previous_rise = rise0;
        // the burst moved the skeleton: the stronger flexor lifted the pendulum
        assert!(r.states[5000][0] > 0.5);
    }
}

#[test]
fn passive_pendulum_conserves_energy() {
    // The pendulum model without its muscles: a conservative system. Energy from hilltop-body
    // (kinetic + potential) must stay constant to the integrator's accuracy.
    let mut desc: ModelDescription = support::body("pendulum").description().clone();
    desc.muscles.clear();
    let body = Model::new(desc).unwrap();
    let model = MusculoskeletalModel::new(body, &MuscleMapping::default()).unwrap();
    let times: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
    let x0 = vec![1.2, 0.0];
    let mut ws = model.body().workspace();
    let energy = |x: &[f64], ws: &mut hilltop_body::Workspace<f64>| {
        let (t, v) = model.body().energy(ws, &x[..1], &x[1..]);
        t + v
    };
    let e0 = energy(&x0, &mut ws);
    let scale = 4.0 * 9.81 * 0.25; // m g d [J]
    for (rtol, bound) in [(1e-6, 1e-5), (1e-9, 1e-7)] {
        for (method, settings) in methods(rtol, rtol * 1e-2) {
            let r = simulate(
                &model,
                None,
                &InitialState::State(x0.clone()),
                &settings,
                &times,
            )
            .unwrap();
            assert!(r.status.is_success());
            let drift = r
                .states
                .iter()
                .map(|x| (energy(x, &mut ws) - e0).abs() / scale)
                .fold(0.0, f64::max);
            println!("{method}, rtol {rtol:e}: max energy drift {drift:.2e} m g d over 2 s");
            assert!(drift < bound);
            // it swung: the angle changed sign
            assert!(r.states.iter().any(|x| x[0] < -1.0));
        }
    }
}

#[test]
fn explicit_and_stiff_integrators_agree_on_the_muscle_driven_pendulum() {
    let model = support::model("pendulum");
    // piecewise-linear excitations of both muscles over 0.8 s
    let e = Interpolated::new(
        vec![0.0, 0.1, 0.3, 0.45, 0.6, 0.8],
        &[
            vec![0.05, 0.05],
            vec![0.6, 0.05],
            vec![0.2, 0.4],
            vec![0.05, 0.8],
            vec![0.3, 0.1],
            vec![0.3, 0.1],
        ],
        Interpolation::Linear,
        Extrapolation::Clamp,
    )
    .unwrap();
    let times: Vec<f64> = (0..=80).map(|i| i as f64 * 0.01).collect();
    let start = InitialState::Equilibrium {
        q: vec![0.0],
        qd: vec![0.0],
    };
    let [(_, dopri), (_, radau)] = methods(1e-9, 1e-11);
    let rd = simulate(&model, Some(&e), &start, &dopri, &times).unwrap();
    let rr = simulate(&model, Some(&e), &start, &radau, &times).unwrap();
    assert!(rd.status.is_success() && rr.status.is_success());
    let n = model.n_states();
    for i in 0..n {
        let scale = rd
            .state_series(i)
            .iter()
            .fold(1e-3, |s, v| f64::max(s, v.abs()));
        let diff = rd
            .states
            .iter()
            .zip(&rr.states)
            .map(|(a, b)| (a[i] - b[i]).abs())
            .fold(0.0, f64::max);
        println!(
            "{}: max |dopri5 - radau5| = {diff:.2e} (scale {scale:.3})",
            model.state_names()[i]
        );
        assert!(diff < 1e-6 * scale, "{}", model.state_names()[i]);
    }
    println!(
        "steps: dopri5 {} ({} rhs), radau5 {} ({} rhs, {} Jacobians)",
        rd.stats.steps,
        rd.stats.rhs_evals,
        rr.stats.steps,
        rr.stats.rhs_evals,
        rr.stats.jacobian_evals
    );
    // the motion is not trivial
    let q = rd.state_series(0);
    assert!(q.iter().fold(0.0f64, |s, v| s.max(v.abs())) > 0.3);
}

#[test]
fn resimulation_reports_per_state_deviations() {
    // Reference: a Dopri5 trajectory of the muscle-driven pendulum. Re-simulated with Radau5
    // it deviates by about the tolerance (RMS and max checked against a direct computation);
    // a reference shifted by 0.01 rad in q starts 0.01 rad away from the re-simulation's own
    // motion, so its maximum q deviation is at least that.
    let model = support::model("pendulum");
    let e = zoh(vec![0.0, 0.1], &[vec![0.1, 0.05], vec![0.5, 0.1]]);
    let times: Vec<f64> = (0..=50).map(|i| i as f64 * 0.01).collect();
    let start = InitialState::Equilibrium {
        q: vec![0.0],
        qd: vec![0.0],
    };
    let [(_, dopri), (_, radau)] = methods(1e-9, 1e-11);
    let reference = simulate(&model, Some(&e), &start, &dopri, &times).unwrap();
    let r = hilltop_model::resimulate(&model, Some(&e), &times, &reference.states, &radau).unwrap();
    assert!(r.result.status.is_success());
    for i in 0..model.n_states() {
        // by definition: RMS <= max, and both match a direct computation
        let d: Vec<f64> = r
            .result
            .states
            .iter()
            .zip(&reference.states)
            .map(|(a, b)| (a[i] - b[i]).abs())
            .collect();
        let rms = (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt();
        assert!((r.rms[i] - rms).abs() <= 1e-15 && r.rms[i] <= r.max[i]);
        assert!(r.max[i] < 1e-6, "{}: {}", model.state_names()[i], r.max[i]);
    }
    println!(
        "re-simulation Radau5 vs Dopri5 reference: max deviations {:?}",
        r.max
    );
    // a reference whose first state is off by 0.01 rad: the deviation starts at 0.01 rad
    let mut shifted = reference.states.clone();
    for x in &mut shifted {
        x[0] += 0.01;
    }
    let r = hilltop_model::resimulate(&model, Some(&e), &times, &shifted, &radau).unwrap();
    assert!(r.max[0] >= 0.01 - 1e-9);
    assert!(r.result.states[0][0] == shifted[0][0]);
    // mismatched lengths are errors
    let e2 = hilltop_model::resimulate(&model, Some(&e), &times[..3], &shifted, &radau);
    assert!(
        e2.unwrap_err()
            .to_string()
            .contains("reference states for 3 times")
    );
}
