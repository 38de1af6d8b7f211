//! The chapter's Fig. 3 with a full model: activation during a 400 ms burst of maximal
//! excitation for FT = 0, 0.5 and 1 (Eqs. 11-15), simulated with the two-muscle pendulum
//! (problems/models/pendulum.toml, both muscles excited together).
//!
//! Before and after the burst the excitation is 0.01 rather than the figure's 0: at zero
//! activation the CC produces no force and the explicit form has no fiber velocity.
//!
//! `cargo run -p hilltop-model --example fig3_burst [OUT.csv]` writes columns
//! `t, e, a_ft0, a_ft0.5, a_ft1, q_ft0, q_ft0.5, q_ft1` (s, -, -, rad); stdout without a path.

use std::io::Write;

use hilltop_body::Model;
use hilltop_model::{InitialState, MuscleMapping, MusculoskeletalModel, simulate};
use hilltop_sim::{Extrapolation, IntegratorSettings, Interpolated, Interpolation};

/// Baseline excitation outside the burst.
const BASELINE: f64 = 0.01;
/// Burst start and end [s].
const BURST: (f64, f64) = (0.1, 0.5);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../problems/models/pendulum.toml"
    ))?;
    let body = Model::from_toml_str(&text)?;
    let times: Vec<f64> = (0..=800).map(|i| i as f64 * 1e-3).collect();
    let excitation = Interpolated::new(
        vec![0.0, BURST.0, BURST.1],
        &[
            vec![BASELINE, BASELINE],
            vec![1.0, 1.0],
            vec![BASELINE, BASELINE],
        ],
        Interpolation::ZeroOrderHold,
        Extrapolation::Clamp,
    )?;
    let mut settings = IntegratorSettings::default();
    settings.set_tolerances(1e-8, 1e-10);
    let mut columns = Vec::new();
    for ft in [0.0, 0.5, 1.0] {
        let mut model = MusculoskeletalModel::new(body.clone(), &MuscleMapping::default())?;
        let mut muscles = model.muscles().to_vec();
        for m in &mut muscles {
            m.params.ft = ft;
        }
        model = MusculoskeletalModel::with_muscles(body.clone(), muscles)?;
        let start = InitialState::Equilibrium {
            q: vec![0.0],
            qd: vec![0.0],
        };
        let r = simulate(&model, Some(&excitation), &start, &settings, &times)?;
        if !r.status.is_success() {
            return Err(format!("FT = {ft}: {}", r.status).into());
        }
        eprintln!(
            "FT = {ft}: {} steps, {} rejected, q at 0.5 s = {:.4} rad",
            r.stats.steps, r.stats.rejected, r.states[500][0]
        );
        columns.push((r.state_series(model.activation_index(0)), r.state_series(0)));
    }
    let mut out: Box<dyn Write> = match std::env::args().nth(1) {
        Some(path) => Box::new(std::io::BufWriter::new(std::fs::File::create(path)?)),
        None => Box::new(std::io::stdout().lock()),
    };
    writeln!(out, "t,e,a_ft0,a_ft0.5,a_ft1,q_ft0,q_ft0.5,q_ft1")?;
    for (i, &t) in times.iter().enumerate() {
        let e = excitation.value(t, 0)?;
        write!(out, "{t:.3},{e}")?;
        for (a, _) in &columns {
            write!(out, ",{:.8}", a[i])?;
        }
        for (_, q) in &columns {
            write!(out, ",{:.8}", q[i])?;
        }
        writeln!(out)?;
    }
    Ok(())
}
