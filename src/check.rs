//! `hilltop check`: load and check a problem file, transcribe every stage, print a summary
//! (with what every name pattern matched).

use std::fmt::Write as _;

use anyhow::Result;
use hilltop_collocation::{CollocationNlp, Duration, Ocp};

use hilltop_problem::exit::Failure;
use hilltop_problem::schema::GoalKind;
use hilltop_problem::{Diagnostic, GoalDetail, Problem};

/// The summary `check` prints (also used by tests): problem, model, phases, goals, and per
/// stage the NLP's variables, constraints and nonzeros; `ocp` is [`hilltop_problem::build_ocp`] of `p`.
pub fn summary(p: &Problem, ocp: &Ocp) -> Result<String, Failure> {
    let mut s = String::new();
    let m = &p.model;
    let _ = writeln!(s, "problem     {} (hash {})", p.name, p.hash_hex());
    if !p.description.is_empty() {
        let _ = writeln!(s, "            {}", p.description);
    }
    let _ = writeln!(
        s,
        "model       {}: {} coordinates, {} muscles, {} actuators, {} contacts ({})",
        m.origin,
        m.body.nq(),
        m.muscles.len(),
        m.body.actuators().len(),
        m.body.contacts().len(),
        p.backend
    );
    let _ = writeln!(
        s,
        "variables   {} states ({}), {} controls ({})",
        p.dynamics.states.len(),
        // Every name: `check` is where a user looks up what patterns can match.
        p.labels.state_names.join(", "),
        p.dynamics.controls.len(),
        p.labels.control_names.join(", ")
    );
    // What every pattern matched (a user's `"*_l"` must not silently reach coordinates).
    for u in &p.patterns {
        let _ = writeln!(
            s,
            "pattern     `{}` at {} ({}): {}",
            u.pattern,
            u.at,
            u.field,
            if u.matched.is_empty() {
                "nothing".to_string()
            } else {
                u.summary.clone()
            }
        );
    }
    for ph in &p.phases {
        let d = match ph.duration {
            Duration::Fixed(t) => format!("{t} s"),
            Duration::Free { bounds, guess } => {
                format!(
                    "free in [{}, {}] s (guess {guess} s)",
                    bounds.lower, bounds.upper
                )
            }
        };
        let link = match &ph.link {
            Some(l) => format!(", {} link rows to the previous phase", l.len()),
            None => String::new(),
        };
        let _ = writeln!(
            s,
            "phase       {}: duration {d}, {} equilibrium rows, {} periodicity rows{link}",
            ph.name,
            ph.equilibrium.len(),
            ph.periodicity.len()
        );
    }
    for g in &p.goals {
        let what = match &g.detail {
            GoalDetail::Effort { controls } => format!("{} controls", controls.len()),
            GoalDetail::TrackStates { items } => format!("{} states", items.len()),
            GoalDetail::TrackTorque { muscles, .. } => format!("{} muscles", muscles.len()),
            GoalDetail::TrackGrf { items } => format!("{} ground-reaction forces", items.len()),
            GoalDetail::Metabolic { muscles, .. } => format!("{} muscles", muscles.len()),
            GoalDetail::FinalTime => "duration".into(),
        };
        let on: Vec<&str> = g
            .phases
            .iter()
            .map(|&i| p.phases[i].name.as_str())
            .collect();
        let _ = writeln!(
            s,
            "goal        {} ({}, weight {}, {what}, phases {})",
            g.name,
            g.kind.name(),
            g.weight,
            on.join(", ")
        );
        let _ = GoalKind::Effort;
    }
    for c in &p.constraints {
        let _ = writeln!(s, "constraint  {} in [{}, {}]", c.name, c.min, c.max);
    }
    for (k, st) in p.stages.iter().enumerate() {
        let nlp = CollocationNlp::new(ocp, st.transcription).map_err(|e| {
            Failure::from(Diagnostic::file(
                &p.source,
                format!("the problem cannot be transcribed: {e}"),
            ))
        })?;
        let z = nlp.sizes();
        let _ = writeln!(
            s,
            "stage {}/{}   {} N = {}: {} variables, {} constraints, {} Jacobian nonzeros, {} Hessian nonzeros",
            k + 1,
            p.stages.len(),
            st.transcription.scheme.name(),
            st.transcription.intervals,
            z.variables,
            z.constraints,
            z.jacobian_nnz,
            z.hessian_nnz
        );
    }
    Ok(s)
}
