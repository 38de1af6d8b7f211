//! Synthetic dynamometry by forward simulation (`hilltop fit --synthesize DIR`): a lumped
//! plantar-flexor-like muscle with known parameters on a constant 5 cm moment arm, isometric
//! trials at 5 angles and isokinetic trials at 3 velocities, with 1% Gaussian noise from a
//! fixed-seed [`SplitMix`] generator.
//!
//! The simulation is independent of the collocation fit: classical RK4 (step 0.1 ms) on
//! `a' = Eq. 11` and `l' = ` hilltop-muscle's `fiber_velocity` (the forward algorithm's step 6:
//! FV inverted so that Eq. 41 holds), starting from static equilibrium.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use hilltop_muscle::{Muscle, MuscleModel, MuscleParams, library};
use hilltop_problem::error::{Context, Result};

use super::SplitMix;
use hilltop_problem::output::write_atomic;

/// The known generating values (F_o [N], L_o [m], L_u [m]); everything else is the library
/// entry [`BASE`].
pub const TRUE_F_MAX: f64 = 4000.0;
/// True `L_o` [m].
pub const TRUE_L_OPT: f64 = 0.055;
/// True `L_u` [m].
pub const TRUE_L_SLACK: f64 = 0.24;
/// Library entry the other parameters come from.
pub const BASE: &str = "gait10dof18musc/soleus_r";
/// Moment arm [m] (constant; `dL_m/dq = -r`).
pub const MOMENT_ARM: f64 = 0.05;
/// Muscle-tendon length at `q = 0` [m].
pub const LENGTH_AT_ZERO: f64 = 0.29;
/// Relative noise: standard deviation = `NOISE` x the trial's peak torque.
pub const NOISE: f64 = 0.01;
/// Seed of the noise.
pub const SEED: u64 = 20_240_608;
/// Isometric angles [deg].
pub const ISOMETRIC_DEG: [f64; 5] = [-20.0, -10.0, 0.0, 10.0, 20.0];
/// Isokinetic velocities [deg/s] (shortening: the angle increases).
pub const ISOKINETIC_DEG_S: [f64; 3] = [60.0, 120.0, 240.0];

/// The generating muscle.
pub fn true_muscle() -> Muscle {
    let base = library::get(BASE).unwrap_or_default();
    Muscle {
        params: MuscleParams {
            f_max: TRUE_F_MAX,
            l_opt: TRUE_L_OPT,
            l_slack: TRUE_L_SLACK,
            ..base
        },
        model: MuscleModel::default(),
    }
}

/// Simulates torque at `times` for the prescribed angle `q(t)` [rad] (and its rate) and
/// excitation `e(t)`. Errors if a fiber velocity does not exist.
pub fn simulate(
    m: &Muscle,
    q: &dyn Fn(f64) -> (f64, f64),
    e: &dyn Fn(f64) -> f64,
    times: &[f64],
    dt: f64,
) -> Result<Vec<f64>> {
    let lm = |t: f64| {
        let (qq, qd) = q(t);
        (LENGTH_AT_ZERO - MOMENT_ARM * qq, -MOMENT_ARM * qd)
    };
    let rhs = |t: f64, y: [f64; 2]| -> Result<[f64; 2]> {
        let (l, ld) = lm(t);
        let a = y[0].clamp(1e-4, 1.0);
        let v = m
            .fiber_velocity(a, y[1], l, ld)
            .with_context(|| format!("no fiber velocity at t = {t} s"))?;
        Ok([m.activation_derivative(y[0], e(t)), v])
    };
    let (l0, _) = lm(times[0]);
    let a0 = e(times[0]);
    let mut y = [a0, m.equilibrium_fiber_length(a0, l0)?];
    let mut t = times[0];
    let mut out = Vec::with_capacity(times.len());
    for &target in times {
        while t < target - 1e-12 {
            let h = dt.min(target - t);
            // evaluate inside the step so a jump at a step boundary is seen one-sided
            let k1 = rhs(t + 1e-12, y)?;
            let y2 = [y[0] + 0.5 * h * k1[0], y[1] + 0.5 * h * k1[1]];
            let k2 = rhs(t + 0.5 * h, y2)?;
            let y3 = [y[0] + 0.5 * h * k2[0], y[1] + 0.5 * h * k2[1]];
            let k3 = rhs(t + 0.5 * h, y3)?;
            let y4 = [y[0] + h * k3[0], y[1] + h * k3[1]];
            let k4 = rhs(t + h - 1e-12, y4)?;
            for i in 0..2 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            t += h;
        }
        let (l, _) = lm(target);
        out.push(MOMENT_ARM * m.muscle_force(y[1], 0.0, l, 0.0));
    }
    Ok(out)
}

/// One generated trial: name, times, angles [deg], torque with noise [N m].
pub type Trial = (String, Vec<f64>, Vec<f64>, Vec<f64>);

/// Generates the trials (100 Hz samples).
pub fn trials() -> Result<Vec<Trial>> {
    let m = true_muscle();
    let mut rng = SplitMix(SEED);
    let mut out = Vec::new();
    let fs = 100.0;
    let mut add = |name: String,
                   dur: f64,
                   q: &dyn Fn(f64) -> (f64, f64),
                   e: &dyn Fn(f64) -> f64|
     -> Result<()> {
        let n = (dur * fs).round() as usize;
        let times: Vec<f64> = (0..=n).map(|k| k as f64 / fs).collect();
        let tau = simulate(&m, q, e, &times, 1e-4)?;
        let peak = tau.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let noisy: Vec<f64> = tau
            .iter()
            .map(|v| v + NOISE * peak * rng.normal())
            .collect();
        let ang: Vec<f64> = times.iter().map(|&t| q(t).0.to_degrees()).collect();
        out.push((name, times, ang, noisy));
        Ok(())
    };
    for &deg in &ISOMETRIC_DEG {
        let q0 = deg.to_radians();
        add(
            format!("isometric_{}", signed(deg)),
            0.6,
            &move |_| (q0, 0.0),
            &|t| if t >= 0.1 { 1.0 } else { 0.01 },
        )?;
    }
    for &w in &ISOKINETIC_DEG_S {
        let (qa, qb) = ((-20f64).to_radians(), 20f64.to_radians());
        let wr = w.to_radians();
        let hold = 0.2;
        let ramp = (qb - qa) / wr;
        add(
            format!("isokinetic_{}", w as i64),
            hold + ramp + 0.1,
            &move |t| {
                if t < hold {
                    (qa, 0.0)
                } else if t < hold + ramp {
                    (qa + wr * (t - hold), wr)
                } else {
                    (qb, 0.0)
                }
            },
            &|_| 1.0,
        )?;
    }
    Ok(out)
}

fn signed(deg: f64) -> String {
    if deg < 0.0 {
        format!("m{}", -deg as i64)
    } else {
        format!("p{}", deg as i64)
    }
}

/// Writes the trials as `<name>.csv` (`time,angle_deg,torque`) and a SOURCE.md into `dir`.
pub fn write(dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut files = Vec::new();
    for (name, t, a, tau) in trials()? {
        let mut s = String::from("time,angle_deg,torque\n");
        for k in 0..t.len() {
            let _ = writeln!(s, "{:.2},{:.6},{:.6}", t[k], a[k], tau[k]);
        }
        let f = dir.join(format!("{name}.csv"));
        write_atomic(&f, s.as_bytes())?;
        files.push(f);
    }
    let m = true_muscle();
    let src = format!(
        "# Synthetic dynamometry for `hilltop fit` (generated, not measured)\n\n\
         Generated by `hilltop fit --synthesize problems/data/fit_synthetic` (crates/fit/src/synth.rs);\n\
         rerunning it reproduces these files bit for bit (tests/fit_recovery.rs checks this).\n\n\
         - Muscle: library entry `{BASE}` with F_o = {TRUE_F_MAX} N, L_o = {TRUE_L_OPT} m,\n\
           L_u = {TRUE_L_SLACK} m (the known values a fit must recover); pennation {} rad, FT {},\n\
           v_max {} L_o/s, U_0 {}; default formalism (K0-regularized quadratic SEC, Gaussian FL,\n\
           Hatze FV, no PEC).\n\
         - Joint: constant moment arm {MOMENT_ARM} m, L_m(q) = {LENGTH_AT_ZERO} m - {MOMENT_ARM} m * q\n\
           (q in rad); torque = {MOMENT_ARM} m * F_SEC, positive in the direction of increasing q.\n\
         - Isometric trials at {:?} deg: excitation 0.01 until 0.1 s, then 1; 0.6 s.\n\
         - Isokinetic trials at {:?} deg/s: excitation 1 throughout, held at -20 deg for 0.2 s,\n\
           then constant velocity to +20 deg (the muscle shortens), then held for 0.1 s.\n\
         - Integration: classical RK4, step 0.1 ms, on Eq. 11 and the fiber velocity that makes\n\
           Eq. 41 hold (hilltop-muscle `fiber_velocity`), from static equilibrium.\n\
         - Sampling 100 Hz; noise: Gaussian, standard deviation {}% of each trial's peak torque,\n\
           SplitMix64 seed {SEED} (Box-Muller), drawn trial by trial in file order.\n\
         - Columns: time [s], angle_deg [deg], torque [N m].\n\
         - License: generated by this project (same license as Hilltop).\n",
        m.params.pennation_opt,
        m.params.ft,
        m.params.vmax,
        m.params.u0,
        ISOMETRIC_DEG,
        ISOKINETIC_DEG_S,
        NOISE * 100.0
    );
    let f = dir.join("SOURCE.md");
    write_atomic(&f, src.as_bytes())?;
    files.push(f);
    Ok(files)
}
