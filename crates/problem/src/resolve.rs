//! From text to a checked [`Problem`]: parse (syntax and types, with spans), then resolve every
//! name, file and number, reporting the first problem as a [`Diagnostic`] located at the
//! offending key or value. Nothing here panics on user data.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use hilltop_body::ModelDescription;
use hilltop_collocation::{Bounds, Duration, Link, Periodic, Transcription};
use hilltop_muscle::{Muscle, MuscleError, MuscleModel, MuscleParams};
use hilltop_sqp::{SqpError, SqpSettings};

use super::diag::{Diagnostic, KeyPath, Seg, Source, improve_serde_message, key_path, suggest};
use super::model::{
    ResolvedModel, activation_row, activation_state, base_params, build_dynamics, builtin_dynamics,
    contraction_row, dynamics_row, excitation_control, fiber_state, speed_state,
};
use super::names::{
    Kind, Scope, by_kind, is_pattern, list as name_list, matches, parse_scoped, substitute,
};
use super::schema::{
    ConstraintKind, DurationSpec, DynamicsBackend, FiberGuess, GoalKind, GoalSection, GuessKind,
    MuscleDefaults, Normalize, ProblemFile, Range, Selection, SpeedGuess, ValueOrRange,
};
use super::terms::{MAX_TORQUE_COORDINATES, Reference};
use super::{
    ConstraintSpec, GoalDetail, GoalSpec, GrfTrackItem, GuessSpec, PatternUse, PhaseSpec, Problem,
    Stage, TrackItem,
};
use crate::grf::GrfReference;
use crate::sto::{DataTable, Labels, VarRef, degree_factor, parse_table, read_trajectory};

/// Largest mesh accepted (a guard against absurd allocations).
pub const MAX_INTERVALS: i64 = 100_000;

type R<T> = Result<T, Diagnostic>;

/// FNV-1a, 64 bit: the problem hash over the problem file and every file it reads.
pub fn fnv1a(chunks: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for c in chunks {
        for &b in *c {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        // separate files
        h ^= 0xff;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

struct Ctx<'a> {
    src: Source<'a>,
    dir: &'a Path,
    phase_array: bool,
    files: Vec<(PathBuf, Vec<u8>)>,
    /// Patterns resolved so far, with their matches (for `hilltop check`).
    patterns: RefCell<Vec<PatternUse>>,
}

impl Ctx<'_> {
    fn err(&self, p: &KeyPath, msg: impl Into<String>) -> Diagnostic {
        self.src.at_path(p, msg)
    }
    fn err_key(&self, p: &KeyPath, msg: impl Into<String>) -> Diagnostic {
        self.src.at_key(p, msg)
    }
    fn phase_path(&self, i: usize) -> KeyPath {
        if self.phase_array {
            key_path!["phase", i]
        } else {
            key_path!["phase"]
        }
    }
    /// Reads a file named at `p` (relative to the problem file's directory).
    fn read(&mut self, p: &KeyPath, file: &str, what: &str) -> R<(PathBuf, String)> {
        let full = if self.dir == Path::new(".") {
            PathBuf::from(file)
        } else {
            self.dir.join(file)
        };
        let bytes = std::fs::read(&full).map_err(|e| {
            self.err(
                p,
                if full == Path::new(file) {
                    format!("cannot read {what} `{file}`: {}", io_reason(&e))
                } else {
                    format!(
                        "cannot read {what} `{file}` (looked for {}): {}",
                        full.display(),
                        io_reason(&e)
                    )
                },
            )
        })?;
        let text = String::from_utf8(bytes.clone())
            .map_err(|_| self.err(p, format!("{what} `{file}` is not UTF-8 text")))?;
        self.files.push((full.clone(), bytes));
        Ok((full, text))
    }
}

fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}

fn finite(x: f64) -> bool {
    x.is_finite()
}

/// Parses and checks problem-file text. `name` is used in messages, `dir` resolves relative
/// paths.
pub fn resolve(text: &str, name: &str, dir: &Path) -> R<Problem> {
    let src = Source { name, text };
    let file: ProblemFile = toml::from_str(text).map_err(|e| src.from_toml_error(&e))?;
    let raw: toml::Table = toml::from_str(text).map_err(|e| src.from_toml_error(&e))?;
    let phase_array = matches!(raw.get("phase"), Some(toml::Value::Array(_)));
    let mut cx = Ctx {
        src,
        dir,
        phase_array,
        files: Vec::new(),
        patterns: RefCell::new(Vec::new()),
    };

    let problem_name = file.name.clone().unwrap_or_else(|| {
        Path::new(name)
            .file_stem()
            .map_or("problem".into(), |s| s.to_string_lossy().into_owned())
    });
    if problem_name.trim().is_empty() {
        return Err(cx.err(&key_path!["name"], "expected a non-empty name"));
    }

    // ---- model
    let model = resolve_model(&mut cx, &file)?;
    let built = match file.model.dynamics {
        DynamicsBackend::Pieces => build_dynamics(&model),
        DynamicsBackend::Builtin => builtin_dynamics(&model),
    }
    .map_err(|m| cx.err(&key_path!["model", "dynamics"], m))?;
    let dynamics = built.dynamics.clone();
    let state_names: Vec<String> = dynamics.states.iter().map(|v| v.name.clone()).collect();
    let control_names: Vec<String> = dynamics.controls.iter().map(|v| v.name.clone()).collect();
    let coords = model.coordinate_names();
    let muscles = model.muscle_names();
    let coord_info: Vec<(String, String, bool)> = model
        .body
        .coordinates()
        .iter()
        .map(|c| (c.name.clone(), c.opensim_path.clone(), c.rotational))
        .collect();
    let labels = Labels::new(&state_names, &control_names, &coord_info, &muscles);
    let state_kinds: Vec<Kind> = state_names
        .iter()
        .map(|n| state_kind(n, &coords, &muscles))
        .collect();
    let control_kinds: Vec<Kind> = control_names
        .iter()
        .map(|n| {
            if muscles.iter().any(|m| excitation_control(m) == *n) {
                Kind::Excitation
            } else {
                Kind::Actuator
            }
        })
        .collect();
    let vars = Vars {
        states: &state_names,
        controls: &control_names,
        state_kinds: &state_kinds,
        control_kinds: &control_kinds,
    };

    // ---- transcription
    let tr = file.transcription;
    let intervals = check_intervals(&cx, &key_path!["transcription", "intervals"], tr.intervals)?;

    // ---- phases
    if file.phase.0.is_empty() {
        return Err(cx.err(&key_path!["phase"], "expected at least one `[[phase]]`"));
    }
    let nphase = file.phase.0.len();
    let mut phases: Vec<PhaseSpec> = Vec::new();
    let mut warnings = Vec::new();
    for (i, ph) in file.phase.0.iter().enumerate() {
        let p = cx.phase_path(i);
        let pname = ph.name.clone().unwrap_or_else(|| {
            if nphase == 1 {
                problem_name.clone()
            } else {
                format!("phase{i}")
            }
        });
        if phases.iter().any(|q| q.name == pname) {
            return Err(cx.err(&p.join("name"), format!("duplicate phase name `{pname}`")));
        }
        let duration = match ph.duration {
            DurationSpec::Fixed(t) => {
                if !(finite(t) && t > 0.0) {
                    return Err(cx.err(
                        &p.join("duration"),
                        format!("expected a duration > 0 s, found {t}"),
                    ));
                }
                Duration::Fixed(t)
            }
            DurationSpec::Free { min, max, guess } => {
                let dp = p.join("duration");
                if !(finite(min) && min > 0.0) {
                    return Err(cx.err(
                        &dp.join("min"),
                        format!("expected a minimum duration > 0 s, found {min}"),
                    ));
                }
                if !finite(max) {
                    return Err(cx.err(
                        &dp.join("max"),
                        format!("expected a finite maximum duration, found {max}"),
                    ));
                }
                if min > max {
                    return Err(cx.err(
                        &dp.join("min"),
                        format!("minimum duration {min} s is above the maximum {max} s"),
                    ));
                }
                let g = guess.unwrap_or(0.5 * (min + max));
                if !(finite(g) && g >= min && g <= max) {
                    return Err(cx.err(
                        &dp.join("guess"),
                        format!("expected a guess in [{min}, {max}] s, found {g}"),
                    ));
                }
                Duration::Free {
                    bounds: Bounds::new(min, max),
                    guess: g,
                }
            }
        };
        // path bounds
        let mut state_bounds: Vec<Bounds> = dynamics.states.iter().map(|v| v.bounds).collect();
        let mut control_bounds: Vec<Bounds> = dynamics.controls.iter().map(|v| v.bounds).collect();
        let set = resolve_map(&cx, &p.join("bounds"), &ph.bounds, &vars, true, |bp, r| {
            check_range(&cx, bp, *r)
        })?;
        for (v, b) in set {
            match v {
                VarRef::State(i) => state_bounds[i] = b,
                VarRef::Control(j) => control_bounds[j] = b,
            }
        }
        path_range_bounds(
            &cx,
            &p.join("bounds"),
            &ph.bounds,
            &pname,
            &model.body,
            &state_names,
            &mut state_bounds,
            &mut warnings,
        )?;
        // boundary values
        let mut ends = Vec::new();
        for key in ["start", "end"] {
            let map = if key == "start" { &ph.start } else { &ph.end };
            let mut bounds = vec![Bounds::FREE; state_names.len()];
            let set = resolve_map(&cx, &p.join(key), map, &vars, false, |bp, v| match *v {
                ValueOrRange::Value(x) => {
                    if !finite(x) {
                        return Err(cx.err(bp, format!("expected a finite value, found {x}")));
                    }
                    Ok(Bounds::fixed(x))
                }
                ValueOrRange::Range(r) => check_range(&cx, bp, r),
            })?;
            for (v, b) in set {
                let VarRef::State(i) = v else {
                    unreachable!("states only")
                };
                let pb = state_bounds[i];
                if !b.intersect(&pb).is_valid() {
                    let key_of = map_key_for(map, &state_names[i]).unwrap_or_default();
                    return Err(cx.err(
                        &p.join(key).join(key_of),
                        format!(
                            "{key} value{} of `{}` lies outside its bounds [{}, {}]",
                            if b.lower == b.upper {
                                format!(" {}", b.lower)
                            } else {
                                format!("s [{}, {}]", b.lower, b.upper)
                            },
                            state_names[i],
                            pb.lower,
                            pb.upper
                        ),
                    ));
                }
                bounds[i] = b;
            }
            ends.push(bounds);
        }
        let final_bounds = ends.pop().expect("two");
        let initial_bounds = ends.pop().expect("two");
        // equilibrium rows
        let mut equilibrium = Vec::new();
        let eq = &ph.equilibrium;
        for (key, sel, universe, row) in [
            (
                "fibers",
                &eq.fibers,
                &muscles,
                contraction_row as fn(&str) -> String,
            ),
            ("activations", &eq.activations, &muscles, activation_row),
            ("coordinates", &eq.coordinates, &coords, dynamics_row),
        ] {
            let kind = if key == "coordinates" {
                "coordinate"
            } else {
                "muscle"
            };
            let names = select(&cx, &p.join("equilibrium").join(key), sel, universe, kind)?;
            for n in names {
                let rname = row(&universe[n]);
                let r = dynamics
                    .residual(&rname)
                    .map_err(|e| cx.err(&p.join("equilibrium").join(key), e.to_string()))?;
                if !equilibrium.contains(&r) {
                    equilibrium.push(r);
                }
            }
        }
        // rows in model order (the order the residual rows have)
        equilibrium.sort_unstable();
        // periodicity
        let mut periodicity = Vec::new();
        for (j, per) in ph.periodic.iter().enumerate() {
            let pp = p.join("periodic").join(j);
            let starts = per.start.clone().unwrap_or_else(|| per.end.clone());
            if starts.len() != per.end.len() {
                return Err(cx.err(
                    &pp.join("start"),
                    format!(
                        "`end` lists {} states and `start` {}; expected lists of equal length \
                         (entry k of `end` pairs with entry k of `start`)",
                        per.end.len(),
                        starts.len()
                    ),
                ));
            }
            if !finite(per.sign) || !finite(per.offset) {
                return Err(cx.err(&pp, "expected finite `sign` and `offset`"));
            }
            for (k, (e, s)) in per.end.iter().zip(&starts).enumerate() {
                let ep = pp.join("end").join(k);
                let sp = pp
                    .join(if per.start.is_some() { "start" } else { "end" })
                    .join(k);
                let hits = match_scoped(
                    &cx,
                    &ep,
                    false,
                    e,
                    &state_names,
                    Some(&state_kinds),
                    "state",
                )?;
                if hits.is_empty() {
                    return Err(cx.err(&ep, unknown_var(e, &vars, true)));
                }
                let start_scoped = parse_scoped(s).map_err(|m| cx.err(&sp, m))?;
                let s_text = start_scoped.text;
                if hits.len() > 1 && !is_pattern(s_text) && per.start.is_some() {
                    return Err(cx.err(
                        &sp,
                        format!(
                            "`{e}` matches {} states but `{s}` names one; use a `*` pattern \
                             in `start` too",
                            hits.len()
                        ),
                    ));
                }
                let mut derived: Vec<(Kind, String)> = Vec::new();
                for (fi, cap) in hits {
                    let sname = if is_pattern(s_text) {
                        substitute(s_text, &cap)
                    } else {
                        s_text.to_string()
                    };
                    let Some(si) = state_names.iter().position(|n| *n == sname) else {
                        return Err(cx.err(
                            &sp,
                            format!(
                                "`{s}` gives `{sname}` for `{}`, which is not a state{}",
                                state_names[fi],
                                hint(&sname, &state_names)
                            ),
                        ));
                    };
                    if let Scope::Kind(k) = start_scoped.scope
                        && state_kinds[si] != k
                    {
                        return Err(cx.err(
                            &sp,
                            format!(
                                "`{s}` gives `{sname}` for `{}`, which is not one of the {}",
                                state_names[fi],
                                k.plural()
                            ),
                        ));
                    }
                    derived.push((state_kinds[si], sname.clone()));
                    periodicity.push(Periodic {
                        final_state: fi,
                        initial_state: si,
                        sign: per.sign,
                        offset: per.offset,
                    });
                }
                if per.start.is_some()
                    && (is_pattern(s_text) || start_scoped.scope != Scope::Unscoped)
                {
                    record(&cx, &sp, false, s, &derived);
                }
            }
        }
        let link = resolve_link(&cx, &p.join("link"), i, ph.link.as_ref(), &vars)?;
        phases.push(PhaseSpec {
            name: pname,
            duration,
            state_bounds,
            control_bounds,
            initial_bounds,
            final_bounds,
            equilibrium,
            periodicity,
            link,
        });
    }
    let phase_index = |cx: &Ctx, p: &KeyPath, name: &Option<String>| -> R<Vec<usize>> {
        match name {
            None => Ok((0..phases.len()).collect()),
            Some(n) => match phases.iter().position(|ph| &ph.name == n) {
                Some(i) => Ok(vec![i]),
                None => {
                    let names: Vec<String> = phases.iter().map(|p| p.name.clone()).collect();
                    Err(cx.err(
                        p,
                        format!(
                            "unknown phase `{n}`{} (phases: {})",
                            hint(n, &names),
                            name_list(&names)
                        ),
                    ))
                }
            },
        }
    };

    // ---- goals
    let mut goals: Vec<GoalSpec> = Vec::new();
    let mut grf_reference: Option<GrfReference> = None;
    if let Some(f) = &file.output.grf_reference {
        let op = key_path!["output", "grf_reference"];
        let (full, text) = cx.read(&op, f, "data file")?;
        let table = parse_data(&cx, &op, &full, &text)?;
        if model.body.contacts().is_empty() {
            return Err(cx.err(
                &op,
                format!(
                    "`grf_reference` needs a model with contact spheres; model `{}` has none",
                    model.body.name()
                ),
            ));
        }
        let labels: Vec<String> = crate::grf::columns(&model.body)
            .into_iter()
            .map(|c| c.label)
            .collect();
        if !table.labels.iter().any(|l| labels.contains(l)) {
            return Err(cx.err(
                &op,
                format!(
                    "no column of `{f}` is a ground-reaction column of the model (columns: {}; \
                     the model's: {})",
                    name_list(&table.labels),
                    name_list(&labels)
                ),
            ));
        }
        grf_reference = Some(GrfReference {
            file: f.clone(),
            table,
        });
    }
    for (j, g) in file.goal.iter().enumerate() {
        let gp = key_path!["goal", j];
        check_goal_keys(&cx, &gp, g)?;
        let weight = g.weight.unwrap_or(1.0);
        if !(finite(weight) && weight >= 0.0) {
            return Err(cx.err(
                &gp.join("weight"),
                format!("expected a finite weight >= 0, found {weight}"),
            ));
        }
        let on = phase_index(&cx, &gp.join("phase"), &g.phase)?;
        let name = match &g.name {
            Some(n) => {
                if goals.iter().any(|x| &x.name == n) {
                    return Err(cx.err(&gp.join("name"), format!("duplicate goal name `{n}`")));
                }
                n.clone()
            }
            None => {
                let base = g.kind.name().to_string();
                let mut n = base.clone();
                let mut k = 2;
                while goals.iter().any(|x| x.name == n) {
                    n = format!("{base}_{k}");
                    k += 1;
                }
                n
            }
        };
        let detail = match g.kind {
            GoalKind::Effort => {
                let sel = match &g.controls {
                    Some(list) => names_to_indices(
                        &cx,
                        &gp.join("controls"),
                        list,
                        &control_names,
                        Some(&control_kinds),
                        "control",
                    )?,
                    None => (0..control_names.len()).collect(),
                };
                if sel.is_empty() {
                    return Err(cx.err(&gp, "the model has no controls to penalize"));
                }
                let factors = weight_factors(
                    &cx,
                    &gp.join("weights"),
                    g.weights.as_ref(),
                    &sel,
                    &control_names,
                    Some(&control_kinds),
                )?;
                GoalDetail::Effort {
                    controls: sel.into_iter().zip(factors).collect(),
                }
            }
            GoalKind::TrackStates => {
                let (table, fp) = read_data(&mut cx, &gp, g)?;
                // The header's `inDegrees` and an explicit `degrees` must agree: a conflict is
                // an error, not a silent choice of one of them.
                let header_degrees = table.header_value("inDegrees").map(|v| {
                    let v = v.trim();
                    (v.eq_ignore_ascii_case("yes"), v.to_string())
                });
                if let (Some(d), Some((h, written))) = (g.degrees, &header_degrees)
                    && d != *h
                {
                    return Err(cx.err(
                        &gp.join("degrees"),
                        format!(
                            "`degrees = {d}` conflicts with `inDegrees={written}` in the header \
                             of data file `{fp}`; expected them to agree (leave out `degrees` \
                             to use the header)"
                        ),
                    ));
                }
                let degrees = g.degrees.unwrap_or(table.in_degrees);
                let mut cols: Vec<Option<usize>> = vec![None; state_names.len()];
                for (c, l) in table.labels.iter().enumerate() {
                    if let Some(VarRef::State(i)) = labels.lookup(l) {
                        cols[i] = Some(c);
                    }
                }
                let sel: Vec<usize> = match &g.states {
                    Some(list) => {
                        let sel = names_to_indices(
                            &cx,
                            &gp.join("states"),
                            list,
                            &state_names,
                            Some(&state_kinds),
                            "state",
                        )?;
                        if let Some(&i) = sel.iter().find(|&&i| cols[i].is_none()) {
                            return Err(cx.err(
                                &gp.join("states"),
                                format!(
                                    "data file `{fp}` has no column for state `{}` (expected \
                                     `{}` or `{}`; columns: {})",
                                    state_names[i],
                                    state_names[i],
                                    labels.state_labels[i],
                                    name_list(&table.labels)
                                ),
                            ));
                        }
                        sel
                    }
                    None => (0..state_names.len())
                        .filter(|&i| cols[i].is_some())
                        .collect(),
                };
                if sel.is_empty() {
                    return Err(cx.err(
                        &gp.join("file"),
                        format!(
                            "no column of `{fp}` matches a state of the model (columns: {}; \
                             states: {})",
                            name_list(&table.labels),
                            name_list(&state_names)
                        ),
                    ));
                }
                for &pi in &on {
                    check_coverage(&cx, &gp.join("file"), &fp, &table.time, &phases[pi])?;
                }
                let factors = weight_factors(
                    &cx,
                    &gp.join("weights"),
                    g.weights.as_ref(),
                    &sel,
                    &state_names,
                    Some(&state_kinds),
                )?;
                let times: Arc<[f64]> = table.time.clone().into();
                let items = sel
                    .iter()
                    .zip(factors)
                    .map(|(&i, w)| {
                        let f = degree_factor(&labels, i, degrees);
                        let values: Vec<f64> = table.columns[cols[i].expect("selected")]
                            .iter()
                            .map(|v| v * f)
                            .collect();
                        TrackItem {
                            state: i,
                            factor: w,
                            reference: Reference {
                                times: times.clone(),
                                values: values.into(),
                            },
                        }
                    })
                    .collect();
                GoalDetail::TrackStates { items }
            }
            GoalKind::TrackTorque => {
                let Some(c) = &g.coordinate else {
                    return Err(cx.err(
                        &gp,
                        "missing required key `coordinate` for goals of type `track_torque`",
                    ));
                };
                let Some(k) = coords.iter().position(|x| x == c) else {
                    return Err(cx.err(
                        &gp.join("coordinate"),
                        format!(
                            "unknown coordinate `{c}`{} (coordinates: {})",
                            hint(c, &coords),
                            name_list(&coords)
                        ),
                    ));
                };
                let (table, fp) = read_data(&mut cx, &gp, g)?;
                let column = g.column.clone().unwrap_or_else(|| "torque".into());
                let Some(values) = table.column(&column) else {
                    return Err(cx.err(
                        &gp.join(if g.column.is_some() { "column" } else { "file" }),
                        format!(
                            "data file `{fp}` has no column `{column}`{} (columns: {})",
                            hint(&column, &table.labels),
                            name_list(&table.labels)
                        ),
                    ));
                };
                for &pi in &on {
                    check_coverage(&cx, &gp.join("file"), &fp, &table.time, &phases[pi])?;
                }
                let crossing: Vec<usize> = (0..muscles.len())
                    .filter(|&m| model.body.muscle_dependencies(m).contains(&k))
                    .collect();
                if crossing.is_empty() {
                    return Err(cx.err(&gp.join("coordinate"), format!("no muscle crosses `{c}`")));
                }
                if model.body.nq() > MAX_TORQUE_COORDINATES {
                    return Err(cx.err(
                        &gp,
                        format!(
                            "torque tracking supports models with at most {MAX_TORQUE_COORDINATES} \
                             coordinates; this one has {}",
                            model.body.nq()
                        ),
                    ));
                }
                GoalDetail::TrackTorque {
                    coordinate: k,
                    muscles: crossing,
                    reference: Reference {
                        times: table.time.clone().into(),
                        values: values.to_vec().into(),
                    },
                }
            }
            GoalKind::TrackGrf => {
                let grf_cols: Vec<crate::grf::GrfColumn> = crate::grf::columns(&model.body)
                    .into_iter()
                    .filter(|c| c.component.is_force())
                    .collect();
                if grf_cols.is_empty() {
                    return Err(cx.err(
                        &gp,
                        format!(
                            "goals of type `track_grf` need a model with contact spheres; model \
                             `{}` has none",
                            model.body.name()
                        ),
                    ));
                }
                let gv = model.body.gravity();
                let body_weight = model.body.total_mass() * gv[0].hypot(gv[1]);
                if body_weight.is_nan() || body_weight <= 0.0 {
                    return Err(cx.err(
                        &gp,
                        "goals of type `track_grf` measure forces in body weights; the model's \
                         mass times gravity is not > 0",
                    ));
                }
                let (table, fp) = read_data(&mut cx, &gp, g)?;
                let universe: Vec<String> = grf_cols.iter().map(|c| c.label.clone()).collect();
                let sel: Vec<usize> = match &g.columns {
                    Some(list) => {
                        let all = crate::grf::columns(&model.body);
                        for (k, n) in list.iter().enumerate() {
                            if all.iter().any(|c| &c.label == n && !c.component.is_force()) {
                                return Err(cx.err(
                                    &gp.join("columns").join(k),
                                    format!(
                                        "`{n}` is not a force column: `track_grf` tracks the \
                                         forces `_vx` and `_vy` only (the centre of pressure is \
                                         undefined while a foot is in the air)"
                                    ),
                                ));
                            }
                        }
                        let sel = names_to_indices(
                            &cx,
                            &gp.join("columns"),
                            list,
                            &universe,
                            None,
                            "ground-reaction force column",
                        )?;
                        if let Some(&i) =
                            sel.iter().find(|&&i| table.column(&universe[i]).is_none())
                        {
                            return Err(cx.err(
                                &gp.join("columns"),
                                format!(
                                    "data file `{fp}` has no column `{}` (columns: {})",
                                    universe[i],
                                    name_list(&table.labels)
                                ),
                            ));
                        }
                        sel
                    }
                    None => (0..universe.len())
                        .filter(|&i| table.column(&universe[i]).is_some())
                        .collect(),
                };
                if sel.is_empty() {
                    return Err(cx.err(
                        &gp.join("file"),
                        format!(
                            "no column of `{fp}` is a ground-reaction force of the model \
                             (columns: {}; the model's: {})",
                            name_list(&table.labels),
                            name_list(&universe)
                        ),
                    ));
                }
                for &pi in &on {
                    check_coverage(&cx, &gp.join("file"), &fp, &table.time, &phases[pi])?;
                }
                if model.body.nq() > crate::grf::MAX_GRF_COORDINATES {
                    return Err(cx.err(
                        &gp,
                        format!(
                            "ground-reaction tracking supports models with at most {} \
                             coordinates; this one has {}",
                            crate::grf::MAX_GRF_COORDINATES,
                            model.body.nq()
                        ),
                    ));
                }
                let factors = weight_factors(
                    &cx,
                    &gp.join("weights"),
                    g.weights.as_ref(),
                    &sel,
                    &universe,
                    None,
                )?;
                let times: Arc<[f64]> = table.time.clone().into();
                let items = sel
                    .iter()
                    .zip(factors)
                    .map(|(&i, w)| GrfTrackItem {
                        label: universe[i].clone(),
                        group: grf_cols[i].group,
                        component: grf_cols[i].component,
                        factor: w,
                        reference: Reference {
                            times: times.clone(),
                            values: table.column(&universe[i]).expect("checked").to_vec().into(),
                        },
                    })
                    .collect();
                if grf_reference.is_none() {
                    grf_reference = Some(GrfReference {
                        file: fp.clone(),
                        table: table.clone(),
                    });
                }
                GoalDetail::TrackGrf { items }
            }
            GoalKind::MetabolicEnergy => {
                let sel = match &g.muscles {
                    Some(list) => {
                        names_to_indices(&cx, &gp.join("muscles"), list, &muscles, None, "muscle")?
                    }
                    None => (0..muscles.len()).collect(),
                };
                if sel.is_empty() {
                    return Err(cx.err(&gp, "the model has no muscles"));
                }
                let scale = match g.normalize.unwrap_or_default() {
                    Normalize::None => 1.0,
                    Normalize::BodyMass => model.body.total_mass(),
                };
                if !(scale > 0.0 && finite(scale)) {
                    return Err(cx.err(&gp.join("normalize"), "the model's mass is not > 0"));
                }
                GoalDetail::Metabolic {
                    muscles: sel,
                    scale,
                }
            }
            GoalKind::FinalTime => GoalDetail::FinalTime,
        };
        goals.push(GoalSpec {
            name,
            kind: g.kind,
            weight,
            phases: on,
            detail,
        });
    }

    // ---- constraints
    let mut constraints = Vec::new();
    for (j, c) in file.constraint.iter().enumerate() {
        let cp = key_path!["constraint", j];
        let on = phase_index(&cx, &cp.join("phase"), &c.phase)?;
        match c.kind {
            ConstraintKind::AverageSpeed => {
                let Some(i) = coords.iter().position(|x| *x == c.coordinate) else {
                    return Err(cx.err(
                        &cp.join("coordinate"),
                        format!(
                            "unknown coordinate `{}`{} (coordinates: {})",
                            c.coordinate,
                            hint(&c.coordinate, &coords),
                            name_list(&coords)
                        ),
                    ));
                };
                let state = state_names
                    .iter()
                    .position(|s| *s == coords[i])
                    .ok_or_else(|| cx.err(&cp.join("coordinate"), "coordinate has no state"))?;
                check_range(&cx, &cp.join("min"), Range(c.min, c.max))?;
                constraints.push(ConstraintSpec {
                    name: format!("average speed {}", c.coordinate),
                    phases: on,
                    state,
                    min: c.min,
                    max: c.max,
                });
            }
        }
    }

    // ---- guess
    let g = &file.guess;
    let gp = key_path!["guess"];
    let mut guess_values = vec![None; state_names.len() + control_names.len()];
    let all_vars: Vec<String> = state_names.iter().chain(&control_names).cloned().collect();
    for (key, v) in resolve_map(&cx, &gp.join("values"), &g.values, &vars, true, |bp, x| {
        if finite(*x) {
            Ok(*x)
        } else {
            Err(cx.err(bp, format!("expected a finite value, found {x}")))
        }
    })? {
        let idx = match key {
            VarRef::State(i) => i,
            VarRef::Control(j) => state_names.len() + j,
        };
        guess_values[idx] = Some(v);
    }
    let mut start_end = Vec::new();
    for key in ["start", "end"] {
        let map = if key == "start" { &g.start } else { &g.end };
        let mut v = vec![None; state_names.len()];
        for (r, x) in resolve_map(&cx, &gp.join(key), map, &vars, false, |bp, x| {
            if finite(*x) {
                Ok(*x)
            } else {
                Err(cx.err(bp, format!("expected a finite value, found {x}")))
            }
        })? {
            if let VarRef::State(i) = r {
                v[i] = Some(x);
            }
        }
        start_end.push(v);
    }
    let guess_end = start_end.pop().expect("two");
    let guess_start = start_end.pop().expect("two");
    let guess_file = match (g.kind, &g.file) {
        (GuessKind::File, None) => {
            return Err(cx.err(&gp, "missing required key `file` for `type = \"file\"`"));
        }
        (GuessKind::File, Some(f)) => {
            let (full, text) = cx.read(&gp.join("file"), f, "guess file")?;
            let table = parse_data(&cx, &gp.join("file"), &full, &text)?;
            if table.time.len() < 2 {
                return Err(cx.err(
                    &gp.join("file"),
                    format!(
                        "guess file `{f}` has {} row; expected at least 2",
                        table.time.len()
                    ),
                ));
            }
            Some((full, table))
        }
        (_, Some(_)) => {
            return Err(cx.err(
                &gp.join("file"),
                "`file` needs `type = \"file\"` (the guess type is not `file`)",
            ));
        }
        (_, None) => None,
    };
    let _ = all_vars;
    let default_fibers: Vec<String> = if g.fibers == FiberGuess::Auto {
        (0..state_names.len())
            .filter(|&i| {
                state_kinds[i] == Kind::Fiber
                    && guess_values[i].is_none()
                    && guess_start[i].is_none()
                    && guess_end[i].is_none()
            })
            .map(|i| state_names[i].clone())
            .collect()
    } else {
        Vec::new()
    };
    let guess = GuessSpec {
        kind: g.kind,
        values: guess_values,
        start: guess_start,
        end: guess_end,
        average_speeds: g.speeds == SpeedGuess::Average && g.kind == GuessKind::Linear,
        fiber_equilibrium: g.fibers == FiberGuess::Equilibrium,
        default_fibers,
        file: guess_file.map(|(p, t)| {
            let exact = read_trajectory(&t, &labels);
            super::GuessFile {
                path: p,
                table: t,
                exact,
            }
        }),
    };

    // ---- solver and stages
    let solver = file.solver.clone();
    check_settings(&cx, &solver, |f| key_path!["solver", f])?;
    let base_table: toml::Table = raw
        .get("solver")
        .and_then(|v| v.as_table())
        .cloned()
        .unwrap_or_default();
    let mut stages = Vec::new();
    if file.stage.is_empty() {
        stages.push(Stage {
            transcription: Transcription::new(tr.scheme, intervals),
            settings: solver.clone(),
        });
    }
    for (j, st) in file.stage.iter().enumerate() {
        let sp = key_path!["stage", j];
        let n = match st.intervals {
            Some(n) => check_intervals(&cx, &sp.join("intervals"), n)?,
            None => intervals,
        };
        let mut merged = base_table.clone();
        for (k, v) in &st.solver {
            let mut one = toml::Table::new();
            one.insert(k.clone(), v.clone());
            if let Err(e) = toml::Value::Table(one).try_into::<SqpSettings>() {
                let kp = sp.join("solver").join(k.as_str());
                let msg = improve_serde_message(e.message().trim());
                return Err(if msg.starts_with("unknown key") {
                    cx.err_key(&kp, msg)
                } else {
                    cx.err(&kp, msg)
                });
            }
            merged.insert(k.clone(), v.clone());
        }
        let settings: SqpSettings = toml::Value::Table(merged).try_into().map_err(|e| {
            cx.err(
                &sp.join("solver"),
                improve_serde_message(e.message().trim()),
            )
        })?;
        check_settings(&cx, &settings, |f| {
            if st.solver.contains_key(f) {
                key_path!["stage", j, "solver", f]
            } else {
                key_path!["solver", f]
            }
        })?;
        stages.push(Stage {
            transcription: Transcription::new(st.scheme.unwrap_or(tr.scheme), n),
            settings,
        });
    }

    // ---- re-simulation thresholds
    if let Err((field, v)) = file.resimulation.validate() {
        return Err(cx.err(
            &key_path!["resimulation", field],
            format!("expected a finite threshold > 0, found {v}"),
        ));
    }

    let mut chunks: Vec<&[u8]> = vec![text.as_bytes()];
    chunks.extend(cx.files.iter().map(|(_, b)| b.as_slice()));
    let hash = fnv1a(&chunks);
    Ok(Problem {
        name: problem_name,
        description: file.description.clone(),
        source: name.to_string(),
        dir: dir.to_path_buf(),
        hash,
        files: cx.files.iter().map(|(p, _)| p.clone()).collect(),
        model,
        backend: built.backend,
        dynamics,
        labels,
        phases,
        goals,
        constraints,
        guess,
        stages,
        patterns: {
            let mut v = cx.patterns.into_inner();
            v.sort_by_key(|u| u.position);
            v
        },
        grf_reference,
        resimulation: file.resimulation,
        warnings,
    })
}

/// Resolves only the `[model]` part of problem-file `text` (skeleton and muscles, before the
/// dynamics are built): for tests and tools that inspect muscle parameters.
pub fn resolve_model_only(text: &str, dir: &Path) -> R<ResolvedModel> {
    let src = Source {
        name: "problem",
        text,
    };
    let file: ProblemFile = toml::from_str(text).map_err(|e| src.from_toml_error(&e))?;
    let mut cx = Ctx {
        src,
        dir,
        phase_array: true,
        files: Vec::new(),
        patterns: RefCell::new(Vec::new()),
    };
    resolve_model(&mut cx, &file)
}

fn check_intervals(cx: &Ctx, p: &KeyPath, n: i64) -> R<usize> {
    if n < 1 {
        return Err(cx.err(
            p,
            format!("expected at least 1 mesh interval (N >= 1), found {n}"),
        ));
    }
    if n > MAX_INTERVALS {
        return Err(cx.err(
            p,
            format!("expected at most {MAX_INTERVALS} mesh intervals, found {n}"),
        ));
    }
    Ok(n as usize)
}

fn check_range(cx: &Ctx, p: &KeyPath, r: Range) -> R<Bounds> {
    let Range(lo, hi) = r;
    if lo.is_nan() || hi.is_nan() {
        return Err(cx.err(p, format!("expected numbers, found [{lo}, {hi}]")));
    }
    if lo > hi {
        return Err(cx.err(p, format!("lower bound {lo} is above upper bound {hi}")));
    }
    Ok(Bounds::new(lo, hi))
}

fn check_settings(cx: &Ctx, s: &SqpSettings, at: impl Fn(&'static str) -> KeyPath) -> R<()> {
    match s.validate() {
        Ok(()) => Ok(()),
        Err(SqpError::InvalidSettings {
            field,
            value,
            expected,
        }) => Err(cx.err(&at(field), format!("expected {expected}, found {value}"))),
        Err(e) => Err(cx.err(&key_path!["solver"], e.to_string())),
    }
}

fn hint(name: &str, candidates: &[String]) -> String {
    match suggest(name, candidates.iter().map(String::as_str)) {
        Some(s) => format!("; did you mean `{s}`?"),
        None => String::new(),
    }
}

/// The `link` of phase `i` to phase `i - 1`: `None` for the first phase (without `link`) and
/// for `link = "none"`; every state continuous for no `link` or `link = "states"`; with
/// `link = { swap = [a, b] }` the start state whose coordinate or muscle name has the segment
/// `a` (between `_`) takes the end state with `b` there, and the reverse.
fn resolve_link(
    cx: &Ctx,
    lp: &KeyPath,
    i: usize,
    v: Option<&toml::Value>,
    vars: &Vars,
) -> R<Option<Vec<Link>>> {
    const EXPECTED: &str = "expected `\"states\"` (every state continuous, the default), `\"none\"` \
                            (unlinked) or `{ swap = [\"l\", \"r\"] }` (continuous with the two name \
                            segments exchanged)";
    let states = vars.states;
    let swap: Option<(String, String)> = match v {
        None if i == 0 => return Ok(None),
        None => None,
        Some(toml::Value::String(s)) if s == "none" => return Ok(None),
        Some(toml::Value::String(s)) if s == "states" => None,
        Some(toml::Value::Table(t)) => {
            if let Some(k) = t.keys().find(|k| *k != "swap") {
                return Err(cx.err_key(
                    &lp.join(k.as_str()),
                    format!("unknown key `{k}` in `link`; {EXPECTED}"),
                ));
            }
            let sp = lp.join("swap");
            let pair: Option<Vec<&str>> = t
                .get("swap")
                .and_then(|v| v.as_array())
                .map(|a| a.iter().filter_map(|x| x.as_str()).collect());
            match pair.as_deref() {
                Some([a, b])
                    if a != b
                        && !a.is_empty()
                        && !b.is_empty()
                        && !a.contains('_')
                        && !b.contains('_')
                        && t.get("swap").and_then(|v| v.as_array()).map(Vec::len) == Some(2) =>
                {
                    Some((a.to_string(), b.to_string()))
                }
                _ => {
                    return Err(cx.err(
                        if t.contains_key("swap") { &sp } else { lp },
                        "expected `swap = [\"<a>\", \"<b>\"]`: two different name segments \
                         without `_` (e.g. `[\"l\", \"r\"]` swaps `hip_flexion_l` and \
                         `hip_flexion_r`)",
                    ));
                }
            }
        }
        Some(other) => {
            let found = match other {
                toml::Value::String(s) => format!("`\"{s}\"`"),
                o => format!("a {}", o.type_str()),
            };
            return Err(cx.err(lp, format!("{EXPECTED}, found {found}")));
        }
    };
    if i == 0 {
        return Err(cx.err(
            lp,
            "the first phase has no previous phase to link to; `link` applies from the second \
             `[[phase]]` on (the link of phase k ties its start to the end of phase k - 1)",
        ));
    }
    let Some((a, b)) = swap else {
        return Ok(Some(
            (0..states.len())
                .map(|s| Link {
                    state: s,
                    previous_state: s,
                })
                .collect(),
        ));
    };
    let mut links = Vec::with_capacity(states.len());
    for (s, name) in states.iter().enumerate() {
        let suffix = match vars.state_kinds[s] {
            Kind::Speed => "_dot",
            Kind::Activation => "_a",
            Kind::Fiber => "_l",
            _ => "",
        };
        let base = name.strip_suffix(suffix).unwrap_or(name);
        let swapped: Vec<&str> = base
            .split('_')
            .map(|seg| {
                if seg == a {
                    b.as_str()
                } else if seg == b {
                    a.as_str()
                } else {
                    seg
                }
            })
            .collect();
        let mapped = format!("{}{suffix}", swapped.join("_"));
        let Some(ps) = states.iter().position(|n| *n == mapped) else {
            return Err(cx.err(
                &lp.join("swap"),
                format!(
                    "state `{name}` maps to `{mapped}`, which is not a state (states: {})",
                    name_list(states)
                ),
            ));
        };
        links.push(Link {
            state: s,
            previous_state: ps,
        });
    }
    Ok(Some(links))
}

struct Vars<'a> {
    states: &'a [String],
    controls: &'a [String],
    state_kinds: &'a [Kind],
    control_kinds: &'a [Kind],
}

/// The kind of state `name`: by the model's coordinate and muscle names, else by its suffix.
fn state_kind(name: &str, coords: &[String], muscles: &[String]) -> Kind {
    if coords.iter().any(|c| c == name) {
        Kind::Coordinate
    } else if coords.iter().any(|c| speed_state(c) == name) {
        Kind::Speed
    } else if muscles.iter().any(|m| activation_state(m) == name) {
        Kind::Activation
    } else if muscles.iter().any(|m| fiber_state(m) == name) {
        Kind::Fiber
    } else if name.ends_with("_dot") {
        Kind::Speed
    } else {
        Kind::Coordinate
    }
}

/// Records pattern `key` (at `kp`) and what it matched, for `hilltop check`.
fn record(cx: &Ctx, kp: &KeyPath, at_key: bool, key: &str, matched: &[(Kind, String)]) {
    let d = if at_key {
        cx.err_key(kp, "")
    } else {
        cx.err(kp, "")
    };
    let refs: Vec<(Kind, &str)> = matched.iter().map(|(k, n)| (*k, n.as_str())).collect();
    cx.patterns.borrow_mut().push(PatternUse {
        at: format!("{}:{}:{}", d.file, d.line, d.column),
        position: (d.line, d.column),
        field: kp.to_string(),
        pattern: key.to_string(),
        matched: matched.iter().map(|(_, n)| n.clone()).collect(),
        summary: by_kind(&refs),
    });
}

/// The names of `names` that `key` (a name or pattern, with an optional `kind:` prefix when
/// `kinds` is given) matches, with the text the `*` matched. An unscoped pattern matching
/// names of more than one kind is an error listing the matches by kind. Patterns and scoped
/// names are recorded for `hilltop check`. `what` names one entry in messages (`state`).
fn match_scoped(
    cx: &Ctx,
    kp: &KeyPath,
    at_key: bool,
    key: &str,
    names: &[String],
    kinds: Option<&[Kind]>,
    what: &str,
) -> R<Vec<(usize, String)>> {
    let err = |msg: String| {
        if at_key {
            cx.err_key(kp, msg)
        } else {
            cx.err(kp, msg)
        }
    };
    let (scope, text) = match kinds {
        Some(_) => {
            let sc = parse_scoped(key).map_err(err)?;
            (sc.scope, sc.text)
        }
        None => (Scope::Unscoped, key),
    };
    let kind_of = |i: usize| kinds.map_or(Kind::Coordinate, |k| k[i]);
    let hits: Vec<(usize, String)> = names
        .iter()
        .enumerate()
        .filter(|(i, _)| match scope {
            Scope::Kind(k) => kind_of(*i) == k,
            _ => true,
        })
        .filter_map(|(i, n)| matches(text, n).map(|c| (i, c.to_string())))
        .collect();
    if !is_pattern(text) && scope == Scope::Unscoped {
        return Ok(hits);
    }
    let matched: Vec<(Kind, String)> = hits
        .iter()
        .map(|(i, _)| (kind_of(*i), names[*i].clone()))
        .collect();
    if kinds.is_some() && scope == Scope::Unscoped {
        let mut ks: Vec<Kind> = matched.iter().map(|m| m.0).collect();
        ks.sort_unstable();
        ks.dedup();
        if ks.len() > 1 {
            let refs: Vec<(Kind, &str)> = matched.iter().map(|(k, n)| (*k, n.as_str())).collect();
            let scoped: Vec<String> = ks
                .iter()
                .map(|k| format!("`{}:{key}`", k.prefix()))
                .collect();
            return Err(err(format!(
                "pattern `{key}` matches {what}s of {} kinds: {}; write {} for one kind (or \
                 `any:{key}` for all of them)",
                ks.len(),
                by_kind(&refs),
                scoped.join(" or ")
            )));
        }
    }
    if kinds.is_some() {
        record(cx, kp, at_key, key, &matched);
    } else {
        let d = if at_key {
            cx.err_key(kp, "")
        } else {
            cx.err(kp, "")
        };
        let names: Vec<String> = matched.into_iter().map(|(_, n)| n).collect();
        cx.patterns.borrow_mut().push(PatternUse {
            at: format!("{}:{}:{}", d.file, d.line, d.column),
            position: (d.line, d.column),
            field: kp.to_string(),
            pattern: key.to_string(),
            summary: format!("{what}s {}", names.join(", ")),
            matched: names,
        });
    }
    Ok(hits)
}

fn unknown_var(name: &str, vars: &Vars, states_only: bool) -> String {
    let mut all: Vec<String> = vars.states.to_vec();
    if !states_only {
        all.extend(vars.controls.iter().cloned());
    }
    let kind = if states_only { "state" } else { "variable" };
    if let Ok(sc) = parse_scoped(name)
        && let Scope::Kind(k) = sc.scope
    {
        let mut of_kind: Vec<String> = Vec::new();
        for (n, nk) in vars.states.iter().zip(vars.state_kinds) {
            if *nk == k {
                of_kind.push(n.clone());
            }
        }
        if !states_only {
            for (n, nk) in vars.controls.iter().zip(vars.control_kinds) {
                if *nk == k {
                    of_kind.push(n.clone());
                }
            }
        }
        let what = if is_pattern(sc.text) {
            format!(
                "pattern `{name}` matches no {kind} of kind `{}`",
                k.prefix()
            )
        } else {
            format!(
                "`{}` is not a {kind} of kind `{}`{}",
                sc.text,
                k.prefix(),
                hint(sc.text, &of_kind)
            )
        };
        return format!(
            "{what} ({}: {})",
            k.plural(),
            if of_kind.is_empty() {
                "none".to_string()
            } else {
                name_list(&of_kind)
            }
        );
    }
    if is_pattern(name) {
        return format!("pattern `{name}` matches no {kind}");
    }
    let mut s = format!("unknown {kind} `{name}`{}", hint(name, &all));
    s.push_str(&format!(" (states: {}", name_list(vars.states)));
    if !states_only {
        s.push_str(&format!("; controls: {}", name_list(vars.controls)));
    }
    s.push(')');
    s
}

/// Tightens the path bounds of coordinates to the ranges where the model's fitted muscle paths
/// are valid ([`hilltop_body::Muscle::valid_ranges`]), with one warning per tightened
/// coordinate; bounds that miss such a range entirely are an error naming the muscle, the
/// coordinate, the range and the bounds.
#[allow(clippy::too_many_arguments)]
fn path_range_bounds<V>(
    cx: &Ctx,
    p: &KeyPath,
    map: &BTreeMap<String, V>,
    phase: &str,
    body: &hilltop_body::Model,
    state_names: &[String],
    state_bounds: &mut [Bounds],
    warnings: &mut Vec<String>,
) -> R<()> {
    for (k, c) in body.coordinates().iter().enumerate() {
        let Some(i) = state_names.iter().position(|n| *n == c.name) else {
            continue;
        };
        let b = state_bounds[i];
        let key = map_key_for(map, &c.name);
        let given = match &key {
            Some(key) if *key == c.name => format!("bounds [{}, {}]", b.lower, b.upper),
            Some(key) => format!("bounds [{}, {}] (from `{key}`)", b.lower, b.upper),
            None => format!(
                "bounds [{}, {}] (the model's coordinate range)",
                b.lower, b.upper
            ),
        };
        let at = key
            .as_ref()
            .map_or_else(|| p.clone(), |key| p.join(key.as_str()));
        let mut t = b;
        let mut cut = Vec::new();
        for m in body.muscles() {
            for r in m.valid_ranges().iter().filter(|r| r.coordinate == k) {
                let valid = Bounds::new(r.range[0], r.range[1]);
                if !b.intersect(&valid).is_valid() {
                    return Err(cx.err(
                        &at,
                        format!(
                            "{given} of `{}` lie outside [{}, {}], where muscle `{}`'s fitted \
                             path is valid (its `[muscle.path.fit] ranges`): bound the \
                             coordinate inside that range",
                            c.name, r.range[0], r.range[1], m.name
                        ),
                    ));
                }
                if valid.lower > b.lower || valid.upper < b.upper {
                    cut.push(format!("`{}`", m.name));
                    t = t.intersect(&valid);
                }
            }
        }
        if !t.is_valid() {
            return Err(cx.err(
                &at,
                format!(
                    "the fitted paths of {} are valid for `{}` in ranges that do not overlap: \
                     no bound of the coordinate keeps them all valid",
                    cut.join(", "),
                    c.name
                ),
            ));
        }
        if !cut.is_empty() {
            warnings.push(format!(
                "phase `{phase}`: {given} of `{}` tightened to [{}, {}], where the fitted \
                 path{} of {} {} valid (`[muscle.path.fit] ranges`; fitted paths extrapolate badly \
                 outside)",
                c.name,
                t.lower,
                t.upper,
                if cut.len() == 1 { "" } else { "s" },
                cut.join(", "),
                if cut.len() == 1 { "is" } else { "are" },
            ));
            state_bounds[i] = t;
        }
    }
    Ok(())
}

/// The key of `map` that sets `name` (exact key first, then the first matching pattern).
fn map_key_for<V>(map: &BTreeMap<String, V>, name: &str) -> Option<String> {
    if map.contains_key(name) {
        return Some(name.to_string());
    }
    map.keys()
        .find(|k| parse_scoped(k).is_ok_and(|s| matches(s.text, name).is_some()))
        .cloned()
}

/// Resolves a map keyed by variable names or patterns (optionally `kind:`-scoped): exact
/// names override patterns; two patterns setting one variable to different values is an
/// error; an unscoped pattern matching several kinds is an error.
fn resolve_map<V, T: PartialEq + Clone>(
    cx: &Ctx,
    p: &KeyPath,
    map: &BTreeMap<String, V>,
    vars: &Vars,
    controls_too: bool,
    mut check: impl FnMut(&KeyPath, &V) -> R<T>,
) -> R<Vec<(VarRef, T)>> {
    let ns = vars.states.len();
    let (names, kinds): (Vec<String>, Vec<Kind>) = if controls_too {
        (
            vars.states.iter().chain(vars.controls).cloned().collect(),
            vars.state_kinds
                .iter()
                .chain(vars.control_kinds)
                .copied()
                .collect(),
        )
    } else {
        (vars.states.to_vec(), vars.state_kinds.to_vec())
    };
    let mut exact: Vec<(VarRef, T)> = Vec::new();
    let mut by_pattern: Vec<(VarRef, T, String)> = Vec::new();
    for (key, v) in map {
        let kp = p.join(key.as_str());
        let value = check(&kp, v)?;
        let sc = parse_scoped(key).map_err(|m| cx.err_key(&kp, m))?;
        if !controls_too && !is_pattern(sc.text) && vars.controls.iter().any(|c| c == sc.text) {
            return Err(cx.err_key(
                &kp,
                format!(
                    "`{}` is a control; start and end values are for states",
                    sc.text
                ),
            ));
        }
        let pattern = is_pattern(sc.text);
        let hits: Vec<VarRef> = match_scoped(cx, &kp, true, key, &names, Some(&kinds), "variable")?
            .into_iter()
            .map(|(i, _)| {
                if i < ns {
                    VarRef::State(i)
                } else {
                    VarRef::Control(i - ns)
                }
            })
            .collect();
        if hits.is_empty() {
            return Err(cx.err_key(&kp, unknown_var(key, vars, !controls_too)));
        }
        for h in hits {
            if pattern {
                if let Some((_, other, okey)) = by_pattern.iter().find(|(r, _, _)| *r == h)
                    && *other != value
                {
                    let name = match h {
                        VarRef::State(i) => &vars.states[i],
                        VarRef::Control(j) => &vars.controls[j],
                    };
                    return Err(cx.err_key(
                        &kp,
                        format!(
                            "`{name}` is matched by both `{okey}` and `{key}` with different \
                             values; give it explicitly"
                        ),
                    ));
                }
                by_pattern.push((h, value.clone(), key.clone()));
            } else {
                exact.push((h, value.clone()));
            }
        }
    }
    let mut out: Vec<(VarRef, T)> = Vec::new();
    for (r, v, _) in by_pattern {
        if !exact.iter().any(|(e, _)| *e == r) && !out.iter().any(|(o, _)| *o == r) {
            out.push((r, v));
        }
    }
    out.extend(exact);
    Ok(out)
}

/// Indices of `universe` selected by `sel` (names or patterns).
fn select(
    cx: &Ctx,
    p: &KeyPath,
    sel: &Selection,
    universe: &[String],
    kind: &str,
) -> R<Vec<usize>> {
    match sel {
        Selection::None => Ok(Vec::new()),
        Selection::All => Ok((0..universe.len()).collect()),
        Selection::Names(list) => names_to_indices(cx, p, list, universe, None, kind),
    }
}

/// Indices of `universe` named by `names` (names or patterns; `kind:` prefixes when `kinds`,
/// the kinds of `universe`, are given).
fn names_to_indices(
    cx: &Ctx,
    p: &KeyPath,
    names: &[String],
    universe: &[String],
    kinds: Option<&[Kind]>,
    kind: &str,
) -> R<Vec<usize>> {
    let mut out = Vec::new();
    for (k, n) in names.iter().enumerate() {
        let hits = match_scoped(cx, &p.join(k), false, n, universe, kinds, kind)?;
        if hits.is_empty() {
            let scoped = kinds.and_then(|_| match parse_scoped(n) {
                Ok(sc) => match sc.scope {
                    Scope::Kind(kk) => Some(kk),
                    _ => None,
                },
                Err(_) => None,
            });
            let msg = if let Some(kk) = scoped {
                format!(
                    "`{n}` matches no {kind} of kind `{}` ({kind}s: {})",
                    kk.prefix(),
                    name_list(universe)
                )
            } else if is_pattern(n) {
                format!(
                    "pattern `{n}` matches no {kind} ({kind}s: {})",
                    name_list(universe)
                )
            } else {
                format!(
                    "unknown {kind} `{n}`{} ({kind}s: {})",
                    hint(n, universe),
                    name_list(universe)
                )
            };
            return Err(cx.err(&p.join(k), msg));
        }
        for (i, _) in hits {
            if !out.contains(&i) {
                out.push(i);
            }
        }
    }
    Ok(out)
}

/// Weight factors of a goal's selected variables `sel` (indices into `names`, whose kinds are
/// `kinds`) from its `weights` table (names or patterns).
fn weight_factors(
    cx: &Ctx,
    p: &KeyPath,
    weights: Option<&BTreeMap<String, f64>>,
    sel: &[usize],
    names: &[String],
    kinds: Option<&[Kind]>,
) -> R<Vec<f64>> {
    let mut f = vec![1.0; sel.len()];
    let Some(w) = weights else { return Ok(f) };
    let chosen: Vec<String> = sel.iter().map(|&i| names[i].clone()).collect();
    let chosen_kinds: Option<Vec<Kind>> = kinds.map(|k| sel.iter().map(|&i| k[i]).collect());
    for (key, &v) in w {
        let kp = p.join(key.as_str());
        if !(finite(v) && v >= 0.0) {
            return Err(cx.err(&kp, format!("expected a finite weight >= 0, found {v}")));
        }
        let hits = match_scoped(
            cx,
            &kp,
            true,
            key,
            &chosen,
            chosen_kinds.as_deref(),
            "variable",
        )?;
        let pattern = parse_scoped(key).is_ok_and(|s| is_pattern(s.text));
        for (slot, _) in &hits {
            // exact keys (also scoped ones, `activation:m_a`) win over patterns
            let exact_key = || {
                w.keys().any(|k| {
                    parse_scoped(k).is_ok_and(|s| !is_pattern(s.text) && s.text == chosen[*slot])
                })
            };
            if !pattern || !exact_key() {
                f[*slot] = v;
            }
        }
        if hits.is_empty() {
            return Err(cx.err_key(
                &kp,
                format!(
                    "`{key}` matches none of this goal's variables{} ({})",
                    hint(key, &chosen),
                    name_list(&chosen)
                ),
            ));
        }
    }
    Ok(f)
}

fn check_goal_keys(cx: &Ctx, p: &KeyPath, g: &GoalSection) -> R<()> {
    let given: [(&str, bool); 11] = [
        ("controls", g.controls.is_some()),
        ("weights", g.weights.is_some()),
        ("file", g.file.is_some()),
        ("states", g.states.is_some()),
        ("degrees", g.degrees.is_some()),
        ("coordinate", g.coordinate.is_some()),
        ("column", g.column.is_some()),
        ("muscles", g.muscles.is_some()),
        ("normalize", g.normalize.is_some()),
        ("columns", g.columns.is_some()),
        ("phase", false),
    ];
    let allowed: &[&str] = match g.kind {
        GoalKind::Effort => &["controls", "weights"],
        GoalKind::TrackStates => &["file", "states", "weights", "degrees"],
        GoalKind::TrackTorque => &["file", "coordinate", "column"],
        GoalKind::TrackGrf => &["file", "columns", "weights"],
        GoalKind::MetabolicEnergy => &["muscles", "normalize"],
        GoalKind::FinalTime => &[],
    };
    for (key, present) in given {
        if present && !allowed.contains(&key) {
            let mut takes = vec!["type", "name", "weight", "phase"];
            takes.extend(allowed);
            return Err(cx.err_key(
                &p.join(key),
                format!(
                    "key `{key}` does not apply to goals of type `{}` (they take: {})",
                    g.kind.name(),
                    takes.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

fn read_data(cx: &mut Ctx, gp: &KeyPath, g: &GoalSection) -> R<(DataTable, String)> {
    let Some(f) = &g.file else {
        return Err(cx.err(
            gp,
            format!(
                "missing required key `file` for goals of type `{}`",
                g.kind.name()
            ),
        ));
    };
    let (full, text) = cx.read(&gp.join("file"), f, "data file")?;
    let table = parse_data(cx, &gp.join("file"), &full, &text)?;
    Ok((table, f.clone()))
}

fn parse_data(cx: &Ctx, p: &KeyPath, full: &Path, text: &str) -> R<DataTable> {
    let csv = full
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    parse_table(text, csv).map_err(|(line, msg)| {
        let name = full.display().to_string();
        if line > 0 {
            let src = Source { name: &name, text };
            let start = text
                .lines()
                .take(line - 1)
                .map(|l| l.len() + 1)
                .sum::<usize>();
            src.at_span(Some(start..start), &KeyPath::root(), msg)
        } else {
            let mut d = cx.err(p, format!("data file `{name}`: {msg}"));
            d.message = format!("data file `{name}`: {msg}");
            d
        }
    })
}

fn check_coverage(cx: &Ctx, p: &KeyPath, file: &str, time: &[f64], ph: &PhaseSpec) -> R<()> {
    let need = match ph.duration {
        Duration::Fixed(t) => t,
        Duration::Free { bounds, .. } => bounds.lower,
    };
    let (a, b) = (time[0], time[time.len() - 1]);
    if a > 1e-9 || b < need - 1e-9 {
        return Err(cx.err(
            p,
            format!(
                "data file `{file}` covers t = [{a}, {b}] s; phase `{}` needs [0, {need}] s (times \
                 are measured from the phase start)",
                ph.name
            ),
        ));
    }
    Ok(())
}

// ---- model

fn resolve_model(cx: &mut Ctx, file: &ProblemFile) -> R<ResolvedModel> {
    let ms = &file.model;
    // The model file's path and text, to locate its own errors at its line and field.
    let mut model_text: Option<(String, String)> = None;
    let (desc, origin, where_) = match (&ms.file, &ms.inline) {
        (Some(_), Some(_)) => {
            return Err(cx.err(
                &key_path!["model", "inline"],
                "give either `file` or `[model.inline]`, not both",
            ));
        }
        (None, None) => {
            return Err(cx.err(
                &key_path!["model"],
                "expected `file = \"models/<name>.toml\"` or a `[model.inline]` model",
            ));
        }
        (Some(f), None) => {
            let (full, text) = cx.read(&key_path!["model", "file"], f, "model file")?;
            let name = full.display().to_string();
            let msrc = Source {
                name: &name,
                text: &text,
            };
            let desc: ModelDescription =
                toml::from_str(&text).map_err(|e| msrc.from_toml_error(&e))?;
            model_text = Some((name.clone(), text.clone()));
            (desc, format!("file {f}"), key_path!["model", "file"])
        }
        (None, Some(d)) => (
            d.clone(),
            "inline".to_string(),
            key_path!["model", "inline"],
        ),
    };
    let what = if ms.file.is_some() {
        format!("model file `{}`", ms.file.as_deref().unwrap_or(""))
    } else {
        "inline model".to_string()
    };
    let body = hilltop_body::Model::new(desc.clone()).map_err(|e| {
        // A bad value of a body, joint or muscle: at its line and field in the model file
        // (or the inline table), not at `model.file`.
        let at = match &e {
            hilltop_body::ModelError::Invalid { at, .. } if !at.is_empty() => Some(KeyPath(
                at.iter()
                    .map(|s| match s {
                        hilltop_body::FieldStep::Index(i) => Seg::Index(*i),
                        hilltop_body::FieldStep::Key(k) => Seg::Key(k.to_string()),
                    })
                    .collect(),
            )),
            _ => None,
        };
        match (at, &model_text) {
            (Some(kp), Some((mname, mtext))) => Source {
                name: mname,
                text: mtext,
            }
            .at_path(&kp, e.to_string()),
            (Some(kp), None) => {
                let mut full = key_path!["model", "inline"];
                full.0.extend(kp.0);
                cx.err(&full, format!("{what}: {e}"))
            }
            (None, _) => cx.err(&where_, format!("{what}: {e}")),
        }
    })?;
    let d = ms.defaults;
    check_defaults(cx, &d)?;
    let global = ms.muscle_model.unwrap_or_default();
    global
        .validate()
        .map_err(|e| cx.err(&key_path!["model", "muscle_model"], muscle_message(&e)))?;
    let global_table = toml::Table::try_from(global).unwrap_or_default();
    let names: Vec<String> = body.muscles().iter().map(|m| m.name.clone()).collect();
    for key in ms.muscles.keys() {
        if !names.contains(key) {
            return Err(cx.err_key(
                &key_path!["model", "muscles", key.as_str()],
                format!(
                    "unknown muscle `{key}`{} (muscles of the model: {})",
                    hint(key, &names),
                    if names.is_empty() {
                        "none".into()
                    } else {
                        name_list(&names)
                    }
                ),
            ));
        }
    }
    let param_fields = muscle_param_fields();
    let mut muscles = Vec::new();
    for (mi, m) in body.muscles().iter().enumerate() {
        let mut params = base_params(&m.params, &d);
        let mut model = global;
        let mut from_library = None;
        let mut overridden: Vec<String> = Vec::new();
        if let Some(ov) = ms.muscles.get(&m.name) {
            let mp = key_path!["model", "muscles", m.name.as_str()];
            if let Some(lib) = ov.get("library") {
                let Some(lib) = lib.as_str() else {
                    return Err(cx.err(
                        &mp.join("library"),
                        "expected a library muscle name (a string)",
                    ));
                };
                let e = find_library_muscle(lib).map_err(|msg| cx.err(&mp.join("library"), msg))?;
                params = e.params;
                from_library = Some(e.name.clone());
            }
            if let Some(mm) = ov.get("model") {
                let Some(mt) = mm.as_table() else {
                    return Err(cx.err(
                        &mp.join("model"),
                        "expected a table of muscle-model choices",
                    ));
                };
                let mut merged = global_table.clone();
                for (k, v) in mt {
                    let mut one = toml::Table::new();
                    one.insert(k.clone(), v.clone());
                    if let Err(e) = toml::Value::Table(one).try_into::<MuscleModel>() {
                        let msg = improve_serde_message(e.message().trim());
                        let kp = mp.join("model").join(k.as_str());
                        return Err(if msg.starts_with("unknown key") {
                            cx.err_key(&kp, msg)
                        } else {
                            cx.err(&kp, msg)
                        });
                    }
                    merged.insert(k.clone(), v.clone());
                }
                model = toml::Value::Table(merged).try_into().map_err(|e| {
                    cx.err(&mp.join("model"), improve_serde_message(e.message().trim()))
                })?;
                model
                    .validate()
                    .map_err(|e| cx.err(&mp.join("model"), muscle_message(&e)))?;
            }
            let mut json = serde_json::to_value(params).unwrap_or_default();
            for (k, v) in ov {
                if k == "library" || k == "model" {
                    continue;
                }
                let kp = mp.join(k.as_str());
                if !param_fields.iter().any(|f| f == k) {
                    let mut cands: Vec<String> = vec!["library".into(), "model".into()];
                    cands.extend(param_fields.iter().cloned());
                    return Err(cx.err_key(
                        &kp,
                        format!(
                            "unknown key `{k}`{} (expected `library`, `model` or a muscle \
                             parameter: {})",
                            hint(k, &cands),
                            param_fields.join(", ")
                        ),
                    ));
                }
                let Some(x) = v.as_float().or_else(|| v.as_integer().map(|i| i as f64)) else {
                    return Err(cx.err(&kp, format!("expected a number, found {}", v.type_str())));
                };
                if let Some(obj) = json.as_object_mut() {
                    obj.insert(k.clone(), serde_json::json!(x));
                }
                if !finite(x) {
                    return Err(cx.err(&kp, format!("expected a finite number, found {x}")));
                }
                overridden.push(k.clone());
            }
            params = serde_json::from_value::<MuscleParams>(json)
                .map_err(|e| cx.err(&mp, format!("muscle parameters: {e}")))?;
        }
        let muscle = Muscle::new(params, model).map_err(|e| {
            let field = match &e {
                MuscleError::InvalidParameter { field, .. } => Some(*field),
                _ => None,
            };
            let mp = key_path!["model", "muscles", m.name.as_str()];
            match field {
                Some(f) if overridden.iter().any(|o| o == f) => {
                    cx.err(&mp.join(f), muscle_message(&e))
                }
                _ => match &from_library {
                    Some(lib) => cx.err(
                        &mp.join("library"),
                        format!(
                            "muscle `{}` (library entry `{lib}`): {}",
                            m.name,
                            muscle_message(&e)
                        ),
                    ),
                    None => cx.err(
                        &where_,
                        format!("{what}, muscle `{}`: {}", m.name, muscle_message(&e)),
                    ),
                },
            }
        })?;
        let _ = mi;
        muscles.push(muscle);
    }
    Ok(ResolvedModel {
        description: desc,
        body: Arc::new(body),
        muscles,
        origin,
    })
}

/// A library entry by qualified name (`gait10dof18musc/soleus_r`) or unambiguous muscle name.
fn find_library_muscle(
    name: &str,
) -> Result<&'static hilltop_muscle::library::LibraryEntry, String> {
    let entries = hilltop_muscle::library::entries()
        .map_err(|e| format!("the built-in muscle library is unreadable: {e}"))?;
    if let Some(e) = entries.iter().find(|e| e.name == name) {
        return Ok(e);
    }
    let same: Vec<_> = entries.iter().filter(|e| e.muscle == name).collect();
    match same.as_slice() {
        [one] => Ok(one),
        [] => {
            let mut cands: Vec<&str> = entries.iter().map(|e| e.name.as_str()).collect();
            cands.extend(entries.iter().map(|e| e.muscle.as_str()));
            let hint = match suggest(name, cands.iter().copied()) {
                Some(s) => {
                    let q = entries
                        .iter()
                        .find(|e| e.muscle == s)
                        .map_or(s, |e| e.name.as_str());
                    format!("; did you mean `{q}`?")
                }
                None => String::new(),
            };
            Err(format!(
                "unknown library muscle `{name}`{hint} (`hilltop curves --list-muscles` lists \
                 the {} entries)",
                entries.len()
            ))
        }
        many => Err(format!(
            "library muscle `{name}` is ambiguous; use one of: {}",
            many.iter()
                .map(|e| e.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

fn muscle_message(e: &MuscleError) -> String {
    match e {
        MuscleError::InvalidParameter {
            field,
            value,
            expected,
        } => format!("`{field}` = {value}: expected {expected}"),
        other => other.to_string(),
    }
}

fn check_defaults(cx: &Ctx, d: &MuscleDefaults) -> R<()> {
    let p = key_path!["model", "defaults"];
    if !(finite(d.vmax) && d.vmax > 0.0) {
        return Err(cx.err(
            &p.join("vmax"),
            format!("expected a finite number > 0, found {}", d.vmax),
        ));
    }
    if !(finite(d.ft) && (0.0..=1.0).contains(&d.ft)) {
        return Err(cx.err(
            &p.join("ft"),
            format!("expected a fraction in [0, 1], found {}", d.ft),
        ));
    }
    if !(finite(d.u0) && d.u0 > 0.0) {
        return Err(cx.err(
            &p.join("u0"),
            format!("expected a finite number > 0, found {}", d.u0),
        ));
    }
    Ok(())
}

/// The keys of `hilltop_muscle::MuscleParams` (from its serde form).
pub fn muscle_param_fields() -> Vec<String> {
    let p = MuscleParams {
        hill_a: Some(0.25),
        tau_act: Some(0.01),
        tau_deact: Some(0.04),
        ..MuscleParams::DEFAULT
    };
    match serde_json::to_value(p) {
        Ok(serde_json::Value::Object(m)) => m.keys().cloned().collect(),
        _ => Vec::new(),
    }
}

#[allow(dead_code)]
fn seg_name(s: &Seg) -> String {
    match s {
        Seg::Key(k) => k.clone(),
        Seg::Index(i) => i.to_string(),
    }
}
