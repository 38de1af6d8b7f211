//! Output files of `hilltop fit`, all written atomically: `summary.json`, `parameters.csv`,
//! `correlation.csv`, `torque.csv`, `torque.svg` (measured vs model, one panel per trial),
//! `<muscle>.params.toml` (hilltop-muscle `MuscleParams`, readable by `hilltop curves --params`),
//! `muscles.toml` (`[model.muscles.<name>]` tables to paste into a `hilltop solve` problem file)
//! and `report.txt` (the printed summary).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use hilltop_problem::error::{Context, Result};
use serde_json::json;

use hilltop_problem::output::write_files_and_summary;
use hilltop_problem::plot::{Dash, Figure, Legend, Panel, Series};

use super::schema::Role;
use super::{FitProblem, FitResult, TrialResult};

/// A number with 6 significant digits.
pub fn num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    if (-3..6).contains(&mag) {
        let dec = (5 - mag).max(0) as usize;
        let s = format!("{x:.dec$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.5e}")
    }
}

fn opt(x: Option<f64>) -> serde_json::Value {
    match x {
        Some(v) if v.is_finite() => json!(v),
        _ => serde_json::Value::Null,
    }
}

fn trial_json(t: &TrialResult) -> serde_json::Value {
    json!({
        "name": t.name,
        "role": if t.role == Role::Fit { "fit" } else { "predict" },
        "nodes": t.measured.len(),
        "rms_Nm": t.rms,
        "rms_percent_of_peak": 100.0 * t.rms / t.peak.max(1e-300),
        "r2": opt(Some(t.r2)),
        "peak_measured_Nm": t.peak,
        "mean_angle_deg": t.angle.iter().sum::<f64>() / t.angle.len() as f64 * 180.0 / std::f64::consts::PI,
    })
}

/// RMS over all nodes of several trials [N m].
pub fn pooled_rms(ts: &[TrialResult]) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for t in ts {
        for (a, b) in t.measured.iter().zip(&t.model) {
            s += (a - b) * (a - b);
            n += 1;
        }
    }
    (s / n.max(1) as f64).sqrt()
}

/// R^2 over all nodes of several trials (for isometric plateaus the per-trial R^2 is not
/// informative: the torque-angle relation is in the differences between trials).
pub fn pooled_r2(ts: &[TrialResult]) -> f64 {
    let all: Vec<(f64, f64)> = ts
        .iter()
        .flat_map(|t| t.measured.iter().copied().zip(t.model.iter().copied()))
        .collect();
    let mean = all.iter().map(|x| x.0).sum::<f64>() / all.len().max(1) as f64;
    let ss_res: f64 = all.iter().map(|(a, b)| (a - b) * (a - b)).sum();
    let ss_tot: f64 = all.iter().map(|(a, _)| (a - mean) * (a - mean)).sum();
    1.0 - ss_res / ss_tot.max(1e-300)
}

/// The summary as JSON.
pub fn summary_json(p: &FitProblem, r: &FitResult) -> serde_json::Value {
    json!({
        "name": r.name,
        "status": r.status,
        "success": r.success,
        "iterations": r.iterations,
        "seconds": r.seconds,
        "objective": r.objective,
        "data_objective": r.data_objective,
        "residual_variance": r.sigma2,
        "observations": r.observations,
        "degrees_of_freedom": r.dof,
        "confidence": p.settings.confidence,
        "transcription": {"scheme": p.transcription.scheme.name(), "intervals": p.transcription.intervals},
        "parameters": r.params.iter().map(|q| json!({
            "name": q.name,
            "value": q.value,
            "start": q.start,
            "lower": q.bounds.lower,
            "upper": q.bounds.upper,
            "se": opt(q.se),
            "interval": q.interval.map(|(a, b)| json!([a, b])),
            "on_bound": q.on_bound,
        })).collect::<Vec<_>>(),
        "correlation": r.correlation.iter().map(|row| row.iter().map(|c| opt(*c)).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "eigen": {
            "parameters": r.eigen_names,
            "values_relative": r.eigen.iter().map(|e| e.0).collect::<Vec<_>>(),
            "directions": r.eigen.iter().map(|e| e.1.clone()).collect::<Vec<_>>(),
        },
        "covariance_note": r.covariance_note,
        "warnings": r.warnings.iter().map(|w| json!({
            "kind": w.kind,
            "message": w.message,
            "parameters": w.parameters,
            "direction": w.direction,
            "value": opt(Some(w.value)),
        })).collect::<Vec<_>>(),
        "trials": r.trials.iter().map(trial_json).collect::<Vec<_>>(),
        "predictions": r.predictions.iter().map(trial_json).collect::<Vec<_>>(),
        "fit_rms_Nm": pooled_rms(&r.trials),
        "fit_r2_pooled": pooled_r2(&r.trials),
        "prediction_r2_pooled": (!r.predictions.is_empty()).then(|| pooled_r2(&r.predictions)),
        "prediction_rms_Nm": (!r.predictions.is_empty()).then(|| pooled_rms(&r.predictions)),
        "multistart": {
            "runs": r.starts.iter().map(|s| json!({
                "start": s.start, "values": s.values, "objective": s.objective, "success": s.success,
            })).collect::<Vec<_>>(),
            "max_relative_difference": r.start_spread,
            "converged": r.starts.iter().filter(|x| x.success).count(),
            "agree": r.start_spread.map(|s| s < 1e-3 && r.starts.iter().any(|x| x.success)),
        },
        "muscles": r.model.names.iter().zip(&r.model.muscles).zip(&r.model.arms).map(|((n, m), a)| json!({
            "name": n,
            "params": m.params,
            "moment_arm_scale": a.scale,
            "length_at_zero": a.length_at_zero,
        })).collect::<Vec<_>>(),
    })
}

/// The printed summary.
pub fn text(p: &FitProblem, r: &FitResult) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "hilltop fit {}: {} after {} iterations ({:.1} s); {} trials fitted, {} predicted",
        r.name,
        r.status,
        r.iterations,
        r.seconds,
        r.trials.len(),
        r.predictions.len()
    );
    let pct = (100.0 * p.settings.confidence).round();
    let _ = writeln!(
        s,
        "{:<24} {:>12} {:>12} {:>27} {:>12}",
        "parameter",
        "value",
        "std. error",
        format!("{pct}% interval"),
        "start"
    );
    for q in &r.params {
        let (se, iv) = match (q.se, q.interval) {
            (Some(e), Some((a, b))) => (num(e), format!("[{}, {}]", num(a), num(b))),
            _ => (
                "-".into(),
                if q.on_bound {
                    "on bound".into()
                } else {
                    "not identifiable".into()
                },
            ),
        };
        let _ = writeln!(
            s,
            "{:<24} {:>12} {:>12} {:>27} {:>12}",
            q.name,
            num(q.value),
            se,
            iv,
            num(q.start)
        );
    }
    let _ = writeln!(
        s,
        "residual sd of the scaled torque error {:.3e} ({} observations, {} dof)",
        r.sigma2.sqrt(),
        r.observations,
        r.dof
    );
    for t in r.trials.iter().chain(&r.predictions) {
        let _ = writeln!(
            s,
            "  {:<8} {:<20} RMS {:>9} N m ({:.2}% of peak)  R^2 {:.4}",
            if t.role == Role::Fit {
                "fit"
            } else {
                "predict"
            },
            t.name,
            num(t.rms),
            100.0 * t.rms / t.peak.max(1e-300),
            t.r2
        );
    }
    let _ = writeln!(
        s,
        "fit RMS {} N m, pooled R^2 {:.4}",
        num(pooled_rms(&r.trials)),
        pooled_r2(&r.trials)
    );
    if !r.predictions.is_empty() {
        let _ = writeln!(
            s,
            "prediction RMS {} N m, pooled R^2 {:.4}",
            num(pooled_rms(&r.predictions)),
            pooled_r2(&r.predictions)
        );
    }
    if let Some(sp) = r.start_spread {
        let ok = r.starts.iter().filter(|x| x.success).count();
        let _ = writeln!(
            s,
            "multi-start: {} perturbed starts, {ok} converged; largest relative parameter \
             difference of the converged ones from this fit {:.2e} ({})",
            r.starts.len(),
            sp,
            if ok == 0 {
                "no comparison"
            } else if sp < 1e-3 {
                "agree"
            } else {
                "DISAGREE"
            }
        );
    }
    if let Some(n) = &r.covariance_note {
        let _ = writeln!(s, "note: {n}");
    }
    for w in &r.warnings {
        let _ = writeln!(s, "warning [{}]: {}", w.kind, w.message);
    }
    s
}

fn svg(r: &FitResult) -> String {
    let panels: Vec<Panel> = r
        .trials
        .iter()
        .chain(&r.predictions)
        .map(|t| {
            let title = format!(
                "{}{} ({:.1} deg)",
                t.name,
                if t.role == Role::Predict {
                    " [predicted]"
                } else {
                    ""
                },
                t.angle.iter().sum::<f64>() / t.angle.len() as f64 * 180.0 / std::f64::consts::PI
            );
            Panel::new(title, "time [s]", "torque [N m]")
                .with(Series::new("measured", t.time.clone(), t.measured.clone()).color("#444444"))
                .with(
                    Series::new("model", t.time.clone(), t.model.clone())
                        .color("#d62728")
                        .dash(if t.role == Role::Predict {
                            Dash::Dashed
                        } else {
                            Dash::Solid
                        }),
                )
                .legend(Legend::BottomRight)
        })
        .collect();
    let n = panels.len();
    Figure::new(panels)
        .title(format!("{}: measured vs model torque", r.name))
        .columns(n.clamp(1, 3))
        .to_svg()
}

/// TOML of one muscle's parameters (`MuscleParams` fields).
pub fn params_toml(m: &hilltop_muscle::Muscle) -> Result<String> {
    toml::to_string(&m.params).context("cannot write muscle parameters as TOML")
}

/// Writes every output into `dir` as one run (hilltop-problem's
/// `output::write_files_and_summary`: a temporary folder swapped in as a whole; a fit that did
/// not converge into a folder holding a converged one goes beside it, `<dir>.failed-<n>`);
/// returns the files written (full paths, so their folder shows where they went).
pub fn write(p: &FitProblem, r: &FitResult, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<(String, String)> = Vec::new();
    let mut put = |name: &str, body: String| -> Result<()> {
        files.push((name.to_string(), body));
        Ok(())
    };
    let mut csv = String::from("name,value,se,lower_ci,upper_ci,start,lower,upper,on_bound\n");
    for q in &r.params {
        let f = |x: Option<f64>| x.map_or(String::new(), num);
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{}",
            q.name,
            num(q.value),
            f(q.se),
            f(q.interval.map(|x| x.0)),
            f(q.interval.map(|x| x.1)),
            num(q.start),
            num(q.bounds.lower),
            num(q.bounds.upper),
            q.on_bound
        );
    }
    put("parameters.csv", csv)?;
    let mut corr = String::from("parameter");
    for q in &r.params {
        corr.push(',');
        corr.push_str(&q.name);
    }
    corr.push('\n');
    for (q, row) in r.params.iter().zip(&r.correlation) {
        corr.push_str(&q.name);
        for c in row {
            corr.push(',');
            if let Some(v) = c {
                corr.push_str(&format!("{v:.6}"));
            }
        }
        corr.push('\n');
    }
    put("correlation.csv", corr)?;
    let mut tq = String::from("trial,role,time_s,angle_rad,measured_Nm,model_Nm\n");
    for t in r.trials.iter().chain(&r.predictions) {
        for k in 0..t.time.len() {
            let _ = writeln!(
                tq,
                "{},{},{},{},{},{}",
                t.name,
                if t.role == Role::Fit {
                    "fit"
                } else {
                    "predict"
                },
                num(t.time[k]),
                num(t.angle[k]),
                num(t.measured[k]),
                num(t.model[k])
            );
        }
    }
    put("torque.csv", tq)?;
    put("torque.svg", svg(r))?;
    let mut snippet = format!(
        "# Fitted by `hilltop fit` ({}). Paste into a `hilltop solve` problem file whose model has\n\
         # muscles of these names; the moment-arm scale and length at zero are path properties\n\
         # of the fit's joint model and are listed as comments only.\n",
        r.name
    );
    for ((name, m), a) in r
        .model
        .names
        .iter()
        .zip(&r.model.muscles)
        .zip(&r.model.arms)
    {
        let body = params_toml(m)?;
        put(
            &format!("{name}.params.toml"),
            format!(
                "# {name}: fitted by `hilltop fit` ({}); hilltop-muscle MuscleParams, usable with\n\
                 # `hilltop curves --params`. moment_arm_scale = {}, length_at_zero = {} m\n{body}",
                r.name,
                num(a.scale),
                num(a.length_at_zero)
            ),
        )?;
        let _ = write!(
            snippet,
            "\n[model.muscles.{name}]\n# moment_arm_scale = {}, length_at_zero = {} m\n{body}",
            num(a.scale),
            num(a.length_at_zero)
        );
    }
    put("muscles.toml", snippet)?;
    put("report.txt", text(p, r))?;
    let w = write_files_and_summary(dir, &files, &[], &summary_json(p, r), false)?;
    Ok(w.files.iter().map(|n| w.dir.join(n)).collect())
}
