//! Model assembly, layout, parameter mapping, equilibrium and the error paths of `simulate`:
//! every bad input is an `Err` naming what was wrong; every numerical failure is a status with
//! a diagnosis naming the muscle.

mod support;

use hilltop_model::{
    InitialState, ModelError, MuscleMapping, MusculoskeletalModel, PieceKind, SimulationError,
    simulate,
};
use hilltop_muscle::MuscleModel;
use hilltop_sim::{Extrapolation, IntegratorSettings, Interpolated, Interpolation, Status};
use support::{body, model};

fn constant(values: &[f64]) -> Interpolated {
    Interpolated::new(
        vec![0.0],
        &[values.to_vec()],
        Interpolation::ZeroOrderHold,
        Extrapolation::Clamp,
    )
    .unwrap()
}

#[test]
fn layout_names_and_indices() {
    let m = model("gait2d");
    assert_eq!((m.nq(), m.n_muscles(), m.n_actuators()), (9, 18, 0));
    assert_eq!(m.n_states(), 2 * 9 + 2 * 18);
    assert_eq!(m.state_names().len(), m.n_states());
    assert_eq!(m.state_index("pelvis_ty"), Some(1));
    let knee = m.body().coordinate_index("knee_angle_r").unwrap();
    assert_eq!(m.state_index("knee_angle_r_dot"), Some(9 + knee));
    let soleus = m.body().muscle_index("soleus_r").unwrap();
    assert_eq!(
        m.state_index("soleus_r_a"),
        Some(m.activation_index(soleus))
    );
    assert_eq!(m.state_index("soleus_r_l"), Some(m.fiber_index(soleus)));
    assert_eq!(
        m.control_index("soleus_r_e"),
        Some(m.excitation_index(soleus))
    );
    assert_eq!(
        m.residual_names()[m.fiber_index(soleus)],
        "contraction/soleus_r"
    );
    // every residual row is written by some piece, kinematic/activation/contraction rows by
    // exactly one
    let mut writers = vec![0; m.n_states()];
    for p in m.pieces() {
        for &r in &p.rows {
            writers[r] += 1;
        }
    }
    for (r, &w) in writers.iter().enumerate() {
        if (9..18).contains(&r) {
            assert!(w >= 1);
        } else {
            assert_eq!(w, 1, "row {}", m.residual_names()[r]);
        }
    }
    // default bounds: body ranges, then the design card's a, l and e bounds
    let b = m.state_bounds();
    assert_eq!(b.len(), m.n_states());
    assert_eq!(b[1], m.body().coordinates()[1].range);
    assert_eq!(b[m.activation_index(soleus)], [0.01, 1.0]);
    // soleus is pennated (theta_o = 0.436 rad): fibers must stay above sin(theta_o)
    let sin_o = m.muscles()[soleus].params.pennation_opt.sin();
    assert!(sin_o > 0.25);
    assert_eq!(b[m.fiber_index(soleus)], [sin_o + 0.05, 1.7]);
    let hams = m.body().muscle_index("hamstrings_r").unwrap();
    assert_eq!(b[m.fiber_index(hams)], [0.3, 1.7]);
    assert_eq!(m.control_bounds(), vec![[0.01, 1.0]; 18]);
    // a muscle's contraction piece reads its activation, fiber state, fiber rate and path
    // coordinates only
    let p = m
        .pieces()
        .iter()
        .find(|p| p.kind == PieceKind::Contraction { muscle: soleus })
        .unwrap();
    assert_eq!(
        p.inputs.len(),
        3 + m.body().muscle_dependencies(soleus).len()
    );
}

#[test]
fn mapping_uses_model_values_and_documented_defaults() {
    // arm26 gives vmax 10, tau 0.01/0.04 and tendon strain 0.033 (OpenSim); no FT.
    let arm = model("arm26");
    let p = &arm.muscles()[0].params;
    assert_eq!(p.vmax, 10.0);
    assert_eq!(p.u0, 0.033);
    assert_eq!(p.time_constants(), (0.01, 0.04));
    assert_eq!(p.ft, 0.5);
    assert_eq!(
        p.pennation_opt,
        arm.body().muscles()[0].params.pennation_opt
    );
    // the pendulum gives vmax and FT but no tendon strain or time constants
    let pend = model("pendulum");
    let p = &pend.muscles()[1].params;
    assert_eq!((p.vmax, p.ft, p.u0), (12.0, 0.3, 0.04));
    // time constants from Eqs. 14-15 with FT = 0.3
    let (t1, t2) = p.time_constants();
    assert!((t1 - (0.080 - 0.050 * 0.3)).abs() < 1e-15);
    assert!((t2 - (0.095 - 0.060 * 0.3)).abs() < 1e-15);
    // custom defaults apply where the model is silent
    let mapping = MuscleMapping {
        default_ft: 0.2,
        default_u0: 0.06,
        ..MuscleMapping::default()
    };
    let arm = MusculoskeletalModel::new(body("arm26"), &mapping).unwrap();
    assert_eq!(
        (arm.muscles()[2].params.ft, arm.muscles()[2].params.u0),
        (0.2, 0.033)
    );
    let pend = MusculoskeletalModel::new(body("pendulum"), &mapping).unwrap();
    assert_eq!(pend.muscles()[0].params.u0, 0.06);
}

#[test]
fn invalid_mapping_and_muscles_are_named() {
    let bad = MuscleMapping {
        default_ft: 1.5,
        ..MuscleMapping::default()
    };
    let e = MusculoskeletalModel::new(body("pendulum"), &bad).unwrap_err();
    assert_eq!(
        e.to_string(),
        "muscle mapping: `default_ft` = 1.5, expected a fraction in [0, 1]"
    );
    // a muscle hilltop-muscle rejects: the message names the muscle and the field
    let b = body("pendulum");
    let mut muscles = MusculoskeletalModel::new(b.clone(), &MuscleMapping::default())
        .unwrap()
        .muscles()
        .to_vec();
    muscles[1].params.cecc = 0.9;
    let e = MusculoskeletalModel::with_muscles(b.clone(), muscles.clone()).unwrap_err();
    assert!(matches!(e, ModelError::Muscle { ref muscle, .. } if muscle == "muscle2"));
    assert!(
        e.to_string()
            .starts_with("muscle `muscle2`: invalid muscle parameter `cecc` = 0.9")
    );
    muscles.pop();
    let e = MusculoskeletalModel::with_muscles(b, muscles).unwrap_err();
    assert!(
        e.to_string()
            .contains("1 muscles given, the body model `pendulum` has 2")
    );
    // a formalism hilltop-muscle rejects
    let mapping = MuscleMapping {
        model: MuscleModel {
            activation_scaling: hilltop_muscle::ActivationScaling::McLean,
            ..MuscleModel::default()
        },
        ..MuscleMapping::default()
    };
    let e = MusculoskeletalModel::new(body("pendulum"), &mapping).unwrap_err();
    assert!(e.to_string().contains("activation_scaling"));
}

#[test]
fn equilibrium_state_zeroes_the_residual_at_rest() {
    // At the equilibrium state with zero state derivatives, the activation and contraction
    // rows vanish (Eqs. 40-41 with a = e, l_dot = 0, qd = 0).
    for name in support::MODELS {
        let m = model(name);
        let q = m.body().default_q();
        let qd = vec![0.0; m.nq()];
        let e: Vec<f64> = (0..m.n_muscles())
            .map(|i| 0.05 + 0.9 * i as f64 / 20.0)
            .collect();
        let x = m.equilibrium_state(&q, &qd, &e).unwrap();
        let mut u = e.clone();
        u.extend(vec![0.0; m.n_actuators()]);
        let mut res = vec![0.0; m.n_states()];
        m.implicit_residual(&x, &vec![0.0; m.n_states()], &u, &mut res)
            .unwrap();
        for i in 0..m.n_muscles() {
            assert!(res[m.activation_index(i)].abs() < 1e-15);
            assert!(
                res[m.fiber_index(i)].abs() < 1e-9,
                "{name}: {}",
                res[m.fiber_index(i)]
            );
        }
    }
}

#[test]
fn equilibrium_failure_names_the_muscle() {
    // the hanging mass at y = 0.15 m: the muscle (L_u = 0.2 m) is shorter than its tendon
    let m = model("hanging_mass");
    let e = m.equilibrium_state(&[0.15], &[0.0], &[0.2]).unwrap_err();
    assert!(matches!(e, ModelError::Equilibrium { ref muscle, .. } if muscle == "muscle"));
    assert!(
        e.to_string()
            .starts_with("muscle `muscle`: no fiber equilibrium at L_m = 0.15 m")
    );
    let r = simulate(
        &m,
        Some(&constant(&[0.2])),
        &InitialState::Equilibrium {
            q: vec![0.15],
            qd: vec![0.0],
        },
        &IntegratorSettings::default(),
        &[0.0, 0.1],
    );
    assert!(matches!(
        r,
        Err(SimulationError::Model(ModelError::Equilibrium { .. }))
    ));
}

#[test]
fn bad_simulation_inputs_are_errors() {
    let m = model("pendulum");
    let start = InitialState::Equilibrium {
        q: vec![0.0],
        qd: vec![0.0],
    };
    let ok = constant(&[0.1, 0.1]);
    let s = IntegratorSettings::default();
    let err = |r: Result<_, SimulationError>| r.unwrap_err().to_string();
    assert_eq!(
        err(simulate(
            &m,
            Some(&constant(&[0.1])),
            &start,
            &s,
            &[0.0, 1.0]
        )),
        "control signal has 1 channels, expected 2 (one excitation per muscle, then one control per actuator)"
    );
    assert_eq!(
        err(simulate(
            &m,
            Some(&constant(&[0.1, 1.2])),
            &start,
            &s,
            &[0.0, 1.0]
        )),
        "excitation of muscle `muscle2` is 1.2 at t = 0 s: expected a value in [0, 1]"
    );
    assert_eq!(
        err(simulate(&m, Some(&ok), &start, &s, &[0.0])),
        "output times: 1 output times given, expected at least two (start and end)"
    );
    assert_eq!(
        err(simulate(&m, Some(&ok), &start, &s, &[0.0, 0.5, 0.2])),
        "output times: not non-decreasing at index 2: 0.5 then 0.2"
    );
    assert_eq!(
        err(simulate(&m, Some(&ok), &start, &s, &[0.0, f64::NAN])),
        "output times: time 1 is NaN, expected finite"
    );
    assert_eq!(
        err(simulate(&m, Some(&ok), &start, &s, &[0.3, 0.3])),
        "output times: end time 0.3 is not after the start time 0.3"
    );
    // zero activation: the CC produces no force, so no fiber velocity exists
    let e = err(simulate(
        &m,
        Some(&constant(&[0.0, 0.1])),
        &start,
        &s,
        &[0.0, 1.0],
    ));
    assert!(
        e.starts_with("activation of muscle `muscle1` = 0: expected a value in (0, 1]"),
        "{e}"
    );
    let e = err(simulate(
        &m,
        Some(&ok),
        &InitialState::State(vec![0.0; 5]),
        &s,
        &[0.0, 1.0],
    ));
    assert_eq!(e, "`x` has length 5, expected 6");
    let mut bad = IntegratorSettings::default();
    bad.set_tolerances(-1.0, 1e-8);
    assert!(err(simulate(&m, Some(&ok), &start, &bad, &[0.0, 1.0])).contains("rtol"));
}

#[test]
fn unbalanceable_tendon_force_is_a_status_naming_the_muscle() {
    // Hanging mass at 5 % activation with the fiber so short that the tendon pulls 0.52 F_o:
    // the Hatze CC can hold at most C_ecc F_o a FL = 0.075 F_o, so step 6 has no solution.
    let m = model("hanging_mass");
    let x0 = vec![0.30, 0.0, 0.05, 0.9];
    let r = simulate(
        &m,
        Some(&constant(&[0.05])),
        &InitialState::State(x0),
        &IntegratorSettings::default(),
        &[0.0, 0.1],
    )
    .unwrap();
    match &r.status {
        Status::RhsError { t, error } => {
            assert_eq!(*t, 0.0);
            assert!(
                error.message.starts_with("muscle `muscle`: "),
                "{}",
                error.message
            );
            assert!(
                error.message.contains("eccentric limit"),
                "{}",
                error.message
            );
        }
        other => panic!("expected an rhs error, got {other}"),
    }
    // A run that fails on the way: the excitation is cut to 1 % at 0.05 s and the mass drops,
    // stretching the fiber far beyond the force-length plateau until even the eccentric limit
    // of the weakly active CC is below the tendon force. The result is the RhsError status,
    // with the trajectory up to there.
    let e = Interpolated::new(
        vec![0.0, 0.05],
        &[vec![0.3], vec![0.01]],
        Interpolation::ZeroOrderHold,
        Extrapolation::Clamp,
    )
    .unwrap();
    let start = InitialState::Equilibrium {
        q: vec![0.27],
        qd: vec![0.0],
    };
    let times: Vec<f64> = (0..=100).map(|i| i as f64 * 0.01).collect();
    let r = simulate(&m, Some(&e), &start, &IntegratorSettings::default(), &times).unwrap();
    println!(
        "hanging mass with 1 % excitation: {} after {} steps",
        r.status, r.stats.steps
    );
    match &r.status {
        Status::RhsError { t, error } => {
            assert!(*t > 0.05 && *t < 1.0);
            assert!(error.message.starts_with("muscle `muscle`: "));
        }
        other => panic!("expected an rhs error, got {other}"),
    }
    assert_eq!(
        r.t_final,
        match r.status {
            Status::RhsError { t, .. } => t,
            _ => unreachable!(),
        }
    );
    assert!(r.times.last().copied().unwrap() <= r.t_final);
    assert_eq!(r.times.len(), r.states.len());
    assert!(r.states.last().unwrap()[0] > 0.3, "the mass fell");
}

#[test]
fn muscle_outputs_are_consistent() {
    // Outputs satisfy Eqs. 1-4 (kinematic and kinetic equilibrium with pennation) and the
    // moment arms match hilltop-body's, for the pennated arm26 muscles.
    let m = model("arm26");
    let mut rng = support::Rng::new(21);
    let (x, u) = support::random_state(&m, &mut rng);
    let outs = m.explicit_muscle_outputs(&x, &u).unwrap();
    for (i, o) in outs.iter().enumerate() {
        let p = &m.muscles()[i].params;
        assert_eq!(o.pennation_angle > 0.0, p.pennation_opt > 0.0);
        // Eq. 3
        let lsec = o.muscle_length - o.fiber_length * o.pennation_angle.cos();
        assert!((lsec - o.tendon_length).abs() < 1e-14);
        // Eq. 5: L_CC sin(theta) = L_o sin(theta_o)
        assert!(
            (o.fiber_length * o.pennation_angle.sin() - p.l_opt * p.pennation_opt.sin()).abs()
                < 1e-14
        );
        // Eq. 4 with the CC force of Eq. 17 at the explicit fiber velocity
        let fcc = m.muscles()[i].cc_force(
            o.activation,
            o.normalized_fiber_length,
            o.normalized_fiber_velocity,
        );
        assert!(
            (fcc - o.cc_force).abs() < 1e-8 * p.f_max,
            "{} vs {}",
            fcc,
            o.cc_force
        );
        assert!((o.cc_force * o.pennation_angle.cos() - o.tendon_force).abs() < 1e-8 * p.f_max);
        let mut arms = vec![0.0; m.nq()];
        m.body().muscle_moment_arms(i, &x[..m.nq()], &mut arms);
        assert_eq!(arms, o.moment_arms);
        assert_eq!(o.scalars().len(), hilltop_model::MuscleOutput::FIELDS.len());
        assert!(o.metabolic_rate > 0.0);
    }
}
