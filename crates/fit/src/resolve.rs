//! From fit-file text to a checked [`FitProblem`]: names resolved, data read, checked, windowed
//! and resampled onto the mesh. Every error is a [`Diagnostic`] with file, line, column, field
//! and what was expected.

use std::path::Path;
use std::sync::Arc;

use hilltop_collocation::{Bounds, Scheme, Transcription};
use hilltop_muscle::{Muscle, MuscleModel, MuscleParams, library};
use serde::Deserialize;

use hilltop_problem::Diagnostic;
use hilltop_problem::diag::{KeyPath, Source, suggest};

use super::data::{self, Samples};
use super::schema::{ExcitationSpec, FitFile, Normalize, Onset, Role, SchemeSpec, SettingsSpec};
use super::terms::{Binding, Excitation, Field, FitModel, MomentArm, ParamDef, TrialMesh};

/// A checked fit problem.
#[derive(Clone, Debug)]
pub struct FitProblem {
    /// Name.
    pub name: String,
    /// Joint name.
    pub joint: String,
    /// Muscles, arms and bindings at the starting values.
    pub model: Arc<FitModel>,
    /// Library entry each muscle started from.
    pub library: Vec<Option<String>>,
    /// Fitted parameters.
    pub params: Vec<ParamDef>,
    /// Trials to fit.
    pub trials: Vec<TrialMesh>,
    /// Trials to predict.
    pub predict: Vec<TrialMesh>,
    /// Settings.
    pub settings: SettingsSpec,
    /// Transcription.
    pub transcription: Transcription,
}

fn kp(segs: &[&dyn std::fmt::Display]) -> KeyPath {
    KeyPath(
        segs.iter()
            .map(|s| {
                let t = s.to_string();
                match t.parse::<usize>() {
                    Ok(i) => hilltop_problem::diag::Seg::Index(i),
                    Err(_) => hilltop_problem::diag::Seg::Key(t),
                }
            })
            .collect(),
    )
}

/// Reads and checks a fit file.
pub fn load(path: &Path) -> Result<FitProblem, Diagnostic> {
    let name = path.display().to_string();
    let text = Diagnostic::read_text(path, "the fit file")?;
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let stem = path
        .file_stem()
        .map_or("fit".to_string(), |s| s.to_string_lossy().into_owned());
    from_text(&text, &name, &stem, dir)
}

fn find_library(name: &str) -> Result<&'static str, String> {
    if library::get(name).is_some() {
        return Ok(library::names()
            .into_iter()
            .find(|n| *n == name)
            .unwrap_or_default());
    }
    let hits: Vec<&str> = library::names()
        .into_iter()
        .filter(|n| n.rsplit('/').next() == Some(name))
        .collect();
    match hits.len() {
        1 => Ok(hits[0]),
        0 => Err(format!(
            "unknown library muscle `{name}`{}; expected a name listed by `hilltop curves \
             --list-muscles`",
            suggest(name, library::names())
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default()
        )),
        _ => Err(format!(
            "library muscle `{name}` is ambiguous: {}; expected the full name",
            hits.join(", ")
        )),
    }
}

/// Checks fit-file `text` (`file` for messages, `stem` the default name, `dir` for data paths).
pub fn from_text(text: &str, file: &str, stem: &str, dir: &Path) -> Result<FitProblem, Diagnostic> {
    let src = Source { name: file, text };
    let ff: FitFile = toml::from_str(text).map_err(|e| src.from_toml_error(&e))?;
    let err = |path: KeyPath, msg: String| src.at_path(&path, msg);
    let st = ff.settings.clone();
    check_settings(&st).map_err(|(k, m)| err(kp(&[&"settings", &k]), m))?;
    if !(ff.joint.torque_sign == 1.0 || ff.joint.torque_sign == -1.0) {
        return Err(err(
            kp(&[&"joint", &"torque_sign"]),
            format!("torque_sign = {}; expected 1 or -1", ff.joint.torque_sign),
        ));
    }
    if !ff.joint.offset_deg.is_finite() {
        return Err(err(
            kp(&[&"joint", &"offset_deg"]),
            "expected a finite angle [deg]".into(),
        ));
    }
    // ---- muscles
    if ff.muscles.is_empty() {
        return Err(err(
            KeyPath::root(),
            "no `[[muscle]]`; expected at least one".into(),
        ));
    }
    let mut names = Vec::new();
    let mut muscles = Vec::new();
    let mut arms = Vec::new();
    let mut libs = Vec::new();
    for (i, ms) in ff.muscles.iter().enumerate() {
        let mp = |k: &str| kp(&[&"muscle", &i, &k]);
        if ms.name.is_empty()
            || !ms
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err(err(
                mp("name"),
                format!(
                    "muscle name `{}`; expected letters, digits and `_`",
                    ms.name
                ),
            ));
        }
        if names.contains(&ms.name) {
            return Err(err(mp("name"), format!("duplicate muscle `{}`", ms.name)));
        }
        let (base, lib) = match &ms.library {
            Some(l) => {
                let n = find_library(l).map_err(|m| err(mp("library"), m))?;
                (library::get(n).unwrap_or_default(), Some(n.to_string()))
            }
            None => (MuscleParams::default(), None),
        };
        let params = match &ms.params {
            None => base,
            Some(over) => {
                let mut t = toml::Table::try_from(base).map_err(|e| {
                    err(
                        mp("params"),
                        format!("internal: cannot serialize params: {e}"),
                    )
                })?;
                for (k, v) in over {
                    t.insert(k.clone(), v.clone());
                }
                MuscleParams::<f64>::deserialize(t).map_err(|e| {
                    let msg = hilltop_problem::diag::improve_serde_message(e.message());
                    let key = over
                        .keys()
                        .find(|k| msg.contains(&format!("`{k}`")))
                        .cloned();
                    match key {
                        Some(k) => err(kp(&[&"muscle", &i, &"params", &k]), msg),
                        None => err(mp("params"), msg),
                    }
                })?
            }
        };
        let model = ms.model.unwrap_or_else(MuscleModel::default);
        let muscle = Muscle::new(params, model).map_err(|e| {
            err(
                if ms.params.is_some() {
                    mp("params")
                } else {
                    mp("library")
                },
                format!("muscle `{}`: {e}", ms.name),
            )
        })?;
        if muscle.params.d_sec != 0.0 {
            return Err(err(
                mp("params"),
                "d_sec != 0: SEC damping is not supported by `hilltop fit`; expected d_sec = 0"
                    .into(),
            ));
        }
        if ms.moment_arm.is_empty() || ms.moment_arm.iter().any(|c| !c.is_finite()) {
            return Err(err(
                mp("moment_arm"),
                "expected a non-empty list of finite polynomial coefficients [m, m/rad, ...]"
                    .into(),
            ));
        }
        let l0 = ms.length_at_zero.unwrap_or(
            muscle.params.l_opt * muscle.params.pennation_opt.cos() + muscle.params.l_slack,
        );
        if !(l0.is_finite() && l0 > 0.0) {
            return Err(err(
                mp("length_at_zero"),
                format!("{l0}; expected a positive length [m]"),
            ));
        }
        arms.push(MomentArm {
            coeffs: ms.moment_arm.clone(),
            length_at_zero: l0,
            scale: 1.0,
        });
        names.push(ms.name.clone());
        muscles.push(muscle);
        libs.push(lib);
    }
    // ---- parameters
    let mut bindings = Vec::new();
    let mut params = Vec::new();
    let field_names: Vec<&str> = Field::ALL.iter().map(|x| x.1).collect();
    for (pname, ps) in &ff.parameters {
        let path = kp(&[&"parameters", pname]);
        let (muscle, fname) = match pname.split_once('.') {
            Some((m, f)) => {
                let Some(mi) = names.iter().position(|n| n == m) else {
                    return Err(src.at_key(
                        &path,
                        format!(
                            "unknown muscle `{m}` in parameter `{pname}`; the muscles are: {}",
                            names.join(", ")
                        ),
                    ));
                };
                (Some(mi), f)
            }
            None => {
                if names.len() > 1 && pname != "moment_arm_scale" {
                    return Err(src.at_key(
                        &path,
                        format!(
                            "`{pname}` with {} muscles: expected `<muscle>.{pname}` (e.g. `{}.{pname}`)",
                            names.len(),
                            names[0]
                        ),
                    ));
                }
                (None, pname.as_str())
            }
        };
        let Some(field) = Field::parse(fname) else {
            return Err(src.at_key(
                &path,
                format!(
                    "`{fname}` is not a fittable parameter{}; expected one of: {}",
                    suggest(fname, field_names.iter().copied())
                        .map(|s| format!(" (did you mean `{s}`?)"))
                        .unwrap_or_default(),
                    field_names.join(", ")
                ),
            ));
        };
        let b = Binding { muscle, field };
        if bindings.iter().any(|c: &Binding| {
            c.field == field && (c.muscle.is_none() || muscle.is_none() || c.muscle == muscle)
        }) {
            return Err(src.at_key(&path, format!("parameter `{pname}` is fitted twice")));
        }
        if !(ps.lower.is_finite() && ps.upper.is_finite() && ps.lower < ps.upper) {
            return Err(err(
                path.join("lower"),
                format!(
                    "bounds [{}, {}]; expected finite lower < upper",
                    ps.lower, ps.upper
                ),
            ));
        }
        let m0 = muscle.unwrap_or(0);
        let start = ps.start.unwrap_or(field.get(&muscles[m0], &arms[m0]));
        if !(start >= ps.lower && start <= ps.upper) {
            return Err(err(
                if ps.start.is_some() {
                    path.join("start")
                } else {
                    path.clone()
                },
                format!(
                    "starting value {start} lies outside the bounds [{}, {}]{}",
                    ps.lower,
                    ps.upper,
                    if ps.start.is_none() {
                        " (it comes from the muscle; give `start` or widen the bounds)"
                    } else {
                        ""
                    }
                ),
            ));
        }
        let prior = match &ps.prior {
            Some(pr) => {
                if !(pr.sd.is_finite() && pr.sd > 0.0 && pr.mean.is_finite()) {
                    return Err(err(
                        path.join("prior"),
                        format!(
                            "prior mean {} sd {}; expected a finite mean and sd > 0",
                            pr.mean, pr.sd
                        ),
                    ));
                }
                Some((pr.mean, pr.sd))
            }
            None => None,
        };
        bindings.push(b);
        params.push(ParamDef {
            name: pname.clone(),
            bounds: Bounds::new(ps.lower, ps.upper),
            start,
            prior,
        });
    }
    if params.is_empty() {
        return Err(err(
            KeyPath::root(),
            "no `[parameters.<name>]`; expected at least one fitted parameter".into(),
        ));
    }
    let model = Arc::new(FitModel {
        names: names.clone(),
        muscles,
        arms,
        scales: params
            .iter()
            .map(|d| {
                if d.start != 0.0 {
                    d.start.abs()
                } else {
                    d.bounds.upper - d.bounds.lower
                }
            })
            .collect(),
        bindings,
        torque_sign: ff.joint.torque_sign,
    });
    // ---- trials
    let nodes = st.intervals + 1;
    let mut trials = Vec::new();
    let mut predict = Vec::new();
    let mut seen: Vec<&str> = Vec::new();
    for (i, ts) in ff.trials.iter().enumerate() {
        let tp = |k: &str| kp(&[&"trial", &i, &k]);
        if seen.contains(&ts.name.as_str()) {
            return Err(err(tp("name"), format!("duplicate trial `{}`", ts.name)));
        }
        seen.push(&ts.name);
        let full = dir.join(&ts.file);
        let dfile = full.display().to_string();
        let table = data::read_table(&full, &dfile).map_err(|mut d| {
            if d.line == 0 {
                // a file-level problem: point at the `file` key of the fit file too
                let at = err(tp("file"), String::new());
                d.message = format!("{} (trial `{}`, {}:{})", d.message, ts.name, file, at.line);
            }
            d
        })?;
        let s = data::samples(ts, &table, &dfile, ff.joint.offset_deg)?;
        let mesh = trial_mesh(ts, &s, nodes).map_err(|(k, m)| err(tp(&k), m))?;
        match ts.role {
            Role::Fit => trials.push(mesh),
            Role::Predict => predict.push(mesh),
        }
    }
    if trials.is_empty() {
        return Err(err(
            KeyPath::root(),
            "no trial with role = \"fit\"; expected at least one `[[trial]]` to fit".into(),
        ));
    }
    let scheme = match st.scheme {
        SchemeSpec::BackwardEuler => Scheme::BackwardEuler,
        SchemeSpec::Midpoint => Scheme::Midpoint,
        SchemeSpec::Trapezoidal => Scheme::Trapezoidal,
    };
    Ok(FitProblem {
        name: ff.name.clone().unwrap_or_else(|| stem.to_string()),
        joint: ff.joint.name.clone(),
        model,
        library: libs,
        params,
        trials,
        predict,
        transcription: Transcription::new(scheme, st.intervals),
        settings: st,
    })
}

fn check_settings(s: &SettingsSpec) -> Result<(), (String, String)> {
    let bad = |k: &str, m: String| Err((k.to_string(), m));
    if !(2..=2000).contains(&s.intervals) {
        return bad("intervals", format!("{}; expected 2 to 2000", s.intervals));
    }
    if s.max_iter == 0 {
        return bad("max_iter", "0; expected at least 1".into());
    }
    if !(s.tol > 0.0 && s.tol < 1.0) {
        return bad("tol", format!("{}; expected 0 < tol < 1", s.tol));
    }
    if !(s.multistart_spread > 0.0 && s.multistart_spread < 1.0) {
        return bad(
            "multistart_spread",
            format!("{}; expected 0 < spread < 1", s.multistart_spread),
        );
    }
    if !(s.confidence > 0.5 && s.confidence < 1.0) {
        return bad(
            "confidence",
            format!("{}; expected 0.5 < confidence < 1", s.confidence),
        );
    }
    if !(s.correlation_warning > 0.0 && s.correlation_warning < 1.0) {
        return bad(
            "correlation_warning",
            format!("{}; expected a number in (0, 1)", s.correlation_warning),
        );
    }
    if !(s.condition_warning > 0.0 && s.condition_warning < 1.0) {
        return bad(
            "condition_warning",
            format!("{}; expected a number in (0, 1)", s.condition_warning),
        );
    }
    Ok(())
}

/// Window, onset and resampling of one trial (errors name the trial key and what was expected).
fn trial_mesh(
    ts: &super::schema::TrialSpec,
    s: &Samples,
    nodes: usize,
) -> Result<TrialMesh, (String, String)> {
    let (first, last) = (s.time[0], s.time[s.time.len() - 1]);
    let (t0, t1) = match (ts.window, ts.peak_window) {
        (Some(_), Some(_)) => {
            return Err((
                "peak_window".into(),
                "both `window` and `peak_window` given; expected one".into(),
            ));
        }
        (Some([a, b]), None) => {
            if !(a < b && a >= first - 1e-9 && b <= last + 1e-9) {
                return Err((
                    "window".into(),
                    format!(
                        "window [{a}, {b}] s; expected t0 < t1 inside the data's time range \
                         [{first}, {last}] s"
                    ),
                ));
            }
            (a.max(first), b.min(last))
        }
        (None, Some(w)) => {
            if !(w > 0.0 && w < last - first) {
                return Err((
                    "peak_window".into(),
                    format!(
                        "{w} s; expected a length > 0 and shorter than the trial ({} s)",
                        last - first
                    ),
                ));
            }
            // the window of this length with the largest mean torque (the MVC plateau)
            let mut cum = vec![0.0; s.time.len() + 1];
            for (k, v) in s.torque.iter().enumerate() {
                let dt = if k + 1 < s.time.len() {
                    s.time[k + 1] - s.time[k]
                } else {
                    0.0
                };
                cum[k + 1] = cum[k] + v * dt;
            }
            let mut best = (f64::NEG_INFINITY, first);
            for (a, &ta) in s.time.iter().enumerate() {
                if ta + w > last {
                    break;
                }
                let b = s.time.partition_point(|&t| t <= ta + w) - 1;
                let mean = (cum[b] - cum[a]).abs() / (s.time[b] - ta).max(1e-12);
                if mean > best.0 {
                    best = (mean, ta);
                }
            }
            (best.1, best.1 + w)
        }
        (None, None) => (first, last),
    };
    let duration = t1 - t0;
    let angle = data::resample(&s.time, &s.angle, t0, t1, nodes);
    let torque = data::resample(&s.time, &s.torque, t0, t1, nodes);
    let h = duration / (nodes - 1) as f64;
    let excitation = match ts.excitation.clone().unwrap_or(ExcitationSpec::Maximal {
        onset: None,
        level: None,
        rest: None,
    }) {
        ExcitationSpec::Maximal { onset, level, rest } => {
            let level = level.unwrap_or(1.0);
            let rest = rest.unwrap_or(0.01);
            if !(level > 0.0 && level <= 1.0 && rest > 0.0 && rest <= level) {
                return Err((
                    "excitation".into(),
                    format!("level {level}, rest {rest}; expected 0 < rest <= level <= 1"),
                ));
            }
            let on = match onset {
                None => t0,
                Some(Onset::Time(t)) => {
                    if !t.is_finite() {
                        return Err(("excitation".into(), "onset is not finite".into()));
                    }
                    t
                }
                Some(Onset::Word(w)) if w == "detect" => detect_onset(&s.time, &s.torque),
                Some(Onset::Word(w)) => {
                    return Err((
                        "excitation".into(),
                        format!("onset = \"{w}\"; expected a time [s] or \"detect\""),
                    ));
                }
            };
            // snapped to the nearest node so the step falls on the mesh
            let k = ((on - t0) / h).round().clamp(0.0, (nodes - 1) as f64);
            Excitation::Prescribed {
                onset: k * h,
                level,
                rest,
            }
        }
        ExcitationSpec::Free { effort } => {
            let effort = effort.unwrap_or(1e-3);
            if !(effort.is_finite() && effort >= 0.0) {
                return Err((
                    "excitation".into(),
                    format!("effort {effort}; expected >= 0"),
                ));
            }
            Excitation::Free { effort }
        }
    };
    let weight = ts.weight.unwrap_or(1.0);
    if !(weight.is_finite() && weight > 0.0) {
        return Err(("weight".into(), format!("{weight}; expected > 0")));
    }
    let norm = match ts.normalize {
        Normalize::Peak => torque.iter().fold(0.0f64, |m, v| m.max(v.abs())),
        Normalize::Rms => (torque.iter().map(|v| v * v).sum::<f64>() / torque.len() as f64).sqrt(),
        Normalize::None => 1.0,
    };
    if norm.is_nan() || norm <= 0.0 {
        return Err((
            "normalize".into(),
            "the measured torque is zero throughout; expected a nonzero torque (or normalize = \"none\")"
                .into(),
        ));
    }
    Ok(TrialMesh {
        name: ts.name.clone(),
        duration,
        angle,
        torque,
        t0,
        excitation,
        weight,
        norm,
    })
}

/// First time the torque exceeds its baseline (mean of the first 5% of samples) by 10% of its
/// rise to the peak.
pub fn detect_onset(time: &[f64], torque: &[f64]) -> f64 {
    let nb = (torque.len() / 20).max(1);
    let base = torque[..nb].iter().sum::<f64>() / nb as f64;
    let peak = torque.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let thr = base + 0.1 * (peak - base);
    time[torque.iter().position(|&v| v > thr).unwrap_or(0)]
}
