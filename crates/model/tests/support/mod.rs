//! Shared test helpers: model loading from problems/models, a small deterministic RNG and
//! random admissible states.
#![allow(dead_code)]

use hilltop_body::Model;
use hilltop_model::{MuscleMapping, MusculoskeletalModel};

/// The body model file `problems/models/<name>.toml`.
pub fn body(name: &str) -> Model {
    let path = format!(
        "{}/../../problems/models/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    Model::from_toml_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The model with the default muscle mapping; `arm26_variant` is [`arm26_variant`].
pub fn model(name: &str) -> MusculoskeletalModel {
    if name == "arm26_variant" {
        return arm26_variant();
    }
    MusculoskeletalModel::new(body(name), &MuscleMapping::default()).unwrap()
}

/// The four model files and a variant exercising the remaining options.
pub const MODELS: [&str; 5] = [
    "hanging_mass",
    "pendulum",
    "arm26",
    "gait2d",
    "arm26_variant",
];

/// arm26 with every option the model files leave out: damped SECs (Eq. 10), CC-parallel and
/// whole-muscle PECs (Eqs. 31-32), McLean FV (Eqs. 22-27) with activation scaling (Eq. 28) on
/// some muscles, exponential SEC (Eq. 9) on one, smooth joint limits with damping, and a
/// shoulder torque actuator.
pub fn arm26_variant() -> MusculoskeletalModel {
    use hilltop_body::{ActuatorDesc, LimitDesc, PassiveMomentDesc};
    use hilltop_muscle::{ActivationScaling, ForceVelocityModel, PecModel, SecModel};
    let mut d = body("arm26").description().clone();
    d.passive.push(PassiveMomentDesc {
        coordinate: "r_elbow_flex".into(),
        lower: Some(LimitDesc {
            position: 0.0,
            stiffness: 5.0,
            width: 0.1,
        }),
        upper: Some(LimitDesc {
            position: 2.2,
            stiffness: 5.0,
            width: 0.1,
        }),
        stiffness: 0.5,
        rest: 0.3,
        damping: 0.2,
    });
    d.actuators.push(ActuatorDesc {
        name: "shoulder_motor".into(),
        coordinate: "r_shoulder_elev".into(),
        optimal_force: 20.0,
        control_range: [-1.0, 1.0],
    });
    let b = Model::new(d).unwrap();
    let mut muscles = MusculoskeletalModel::new(b.clone(), &MuscleMapping::default())
        .unwrap()
        .muscles()
        .to_vec();
    for (i, m) in muscles.iter_mut().enumerate() {
        m.params.d_sec = if i % 2 == 0 { 30.0 } else { 0.0 };
        m.model.pec = [
            PecModel::ParallelToCc,
            PecModel::ParallelToMuscle,
            PecModel::None,
        ][i % 3];
        if i >= 3 {
            m.model.force_velocity = ForceVelocityModel::McLean;
            m.model.activation_scaling = ActivationScaling::McLean;
        }
        if i == 4 {
            m.model.sec = SecModel::Exponential;
        }
    }
    MusculoskeletalModel::with_muscles(b, muscles).unwrap()
}

/// xorshift64* generator: reproducible, no dependencies.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// Random coordinates near the model's default pose (within its ranges) and speeds.
pub fn random_q_qd(model: &MusculoskeletalModel, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let body = model.body();
    let mut q = body.default_q();
    let mut qd = vec![0.0; model.nq()];
    for (k, c) in body.coordinates().iter().enumerate() {
        let span = if c.rotational { 0.4 } else { 0.02 };
        let (lo, hi) = (c.range[0].max(q[k] - span), c.range[1].min(q[k] + span));
        q[k] = rng.range(lo, hi);
        qd[k] = rng.range(-1.0, 1.0) * if c.rotational { 2.0 } else { 0.2 };
    }
    // gait2d: keep the feet near the ground so contacts are active in some samples.
    if let Some(ty) = body.coordinate_index("pelvis_ty") {
        q[ty] = rng.range(0.90, 0.95);
    }
    (q, qd)
}

/// A random state whose explicit right-hand side exists: random pose, speeds, activations in
/// [0.05, 1], fiber lengths near equilibrium, and random controls.
pub fn random_state(model: &MusculoskeletalModel, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let (nq, nm) = (model.nq(), model.n_muscles());
    let mut s = model.explicit_scratch();
    let mut xdot = vec![0.0; model.n_states()];
    for _attempt in 0..200 {
        let (q, qd) = random_q_qd(model, rng);
        let a: Vec<f64> = (0..nm).map(|_| rng.range(0.05, 1.0)).collect();
        let Ok(mut x) = model.equilibrium_state(&q, &qd, &a) else {
            continue;
        };
        // Perturb each fiber so its tendon stretch changes by up to 20 %: the tendon force
        // then needs FV in about (0.6, 1.4) times the isometric value, which Hatze's FV reaches.
        for (m, muscle) in model.muscles().iter().enumerate() {
            let il = 2 * nq + nm + m;
            let p = &muscle.params;
            let lm = model.body().muscle_length(m, &q);
            let stretch = muscle.sec_length(x[il], lm) - p.l_slack;
            x[il] += rng.range(-0.2, 0.2) * stretch.max(0.0) / p.l_opt;
        }
        let mut u: Vec<f64> = (0..nm).map(|_| rng.range(0.0, 1.0)).collect();
        u.extend((0..model.n_actuators()).map(|_| rng.range(-1.0, 1.0)));
        if model.explicit_rhs(&x, &u, &mut xdot, &mut s).is_ok() {
            return (x, u);
        }
    }
    panic!(
        "no admissible random state found for {}",
        model.body().name()
    );
}
