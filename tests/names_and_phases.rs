//! Issue 13, findings 5 and 6: name patterns scoped by kind (a pattern matching across kinds is
//! an error; `check` lists what every pattern matched) and linked phases (state and time
//! continuity by default, `link = "none"`, the left/right swap).

use std::path::Path;

use hilltop_collocation::CollocationNlp;
use hilltop_problem::sto::parse_table;
use hilltop_problem::{build_ocp, from_text};

mod common;
use common::{hilltop, root};

/// Two gait2d phases (18 muscles, coordinates `hip_flexion_l`, `knee_angle_l`,
/// `ankle_angle_l` and their right twins: problems/models/gait2d.toml); `BOUNDS` goes into the
/// first phase's bounds, `LINK` into the second phase.
fn gait2d(bounds: &str, link: &str) -> String {
    let model = root().join("problems/models/gait2d.toml");
    format!(
        "name = \"g\"\n[model]\nfile = \"{}\"\n[transcription]\nintervals = 4\n\
         [[phase]]\nname = \"right\"\nduration = 0.2\n[phase.bounds]\n{bounds}\n\
         [[phase]]\nname = \"left\"\nduration = 0.2\n{link}\n[[goal]]\ntype = \"effort\"\n",
        model.display()
    )
}

/// The left-side names of the model file, read from it (the independent reference).
fn left_coordinates() -> Vec<String> {
    let text = std::fs::read_to_string(root().join("problems/models/gait2d.toml")).unwrap();
    let desc: hilltop_body::ModelDescription = toml::from_str(&text).unwrap();
    let names: Vec<String> = desc
        .joints
        .iter()
        .flat_map(|j| j.coordinates.iter().map(|c| c.name.clone()))
        .filter(|n| n.ends_with("_l"))
        .collect();
    assert_eq!(names, ["hip_flexion_l", "knee_angle_l", "ankle_angle_l"]);
    names
}

fn muscles() -> Vec<String> {
    let text = std::fs::read_to_string(root().join("problems/models/gait2d.toml")).unwrap();
    let desc: hilltop_body::ModelDescription = toml::from_str(&text).unwrap();
    let m: Vec<String> = desc.muscles.iter().map(|m| m.name.clone()).collect();
    assert_eq!(m.len(), 18);
    m
}

/// The documented `"*_l"` on gait2d also matches the left coordinates: an error naming the
/// matches by kind at the pattern's file:line:column, exit 3 (it silently changed their bounds).
#[test]
fn unscoped_pattern_across_kinds_is_an_error_listing_the_matches() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("g.toml"),
        gait2d("\"*_l\" = [0.3, 1.7]", ""),
    )
    .unwrap();
    let (code, _, err) = hilltop(&["check", "g.toml"], dir.path());
    assert_eq!(code, 3, "{err}");
    let left_fibers: Vec<String> = muscles()
        .iter()
        .map(|m| format!("{m}_l"))
        .collect::<Vec<_>>();
    let expected = format!(
        "error: g.toml:10:1: `phase[0].bounds.\"*_l\"`: pattern `*_l` matches variables of 2 \
         kinds: coordinates {}; fiber lengths {}; write `coordinate:*_l` or `fiber:*_l` for one \
         kind (or `any:*_l` for all of them)",
        left_coordinates().join(", "),
        left_fibers.join(", ")
    );
    assert_eq!(err.lines().next().unwrap(), expected);
}

/// `"fiber:*_l"` matches the 18 fiber lengths only: the left coordinates keep the model's
/// ranges, and `check` prints the matches.
#[test]
fn scoped_pattern_matches_only_its_kind_and_check_lists_it() {
    let dir = tempfile::tempdir().unwrap();
    let text = gait2d("\"fiber:*_l\" = [0.3, 1.7]", "");
    std::fs::write(dir.path().join("g.toml"), &text).unwrap();
    let p = from_text(&text, "g.toml", dir.path()).unwrap();
    let fibers: Vec<String> = muscles().iter().map(|m| format!("{m}_l")).collect();
    let bounds = &p.phases[0].state_bounds;
    for (i, s) in p.dynamics.states.iter().enumerate() {
        if fibers.contains(&s.name) {
            assert_eq!((bounds[i].lower, bounds[i].upper), (0.3, 1.7), "{}", s.name);
        } else {
            // untouched: the model's own bounds (gait2d's coordinate ranges are its fitted
            // paths' valid ranges, so nothing is tightened; tests/path_ranges.rs covers that)
            assert_eq!(bounds[i], s.bounds, "{}", s.name);
        }
    }
    assert!(p.warnings.is_empty(), "{:?}", p.warnings);
    for c in left_coordinates() {
        let i = p.dynamics.state(&c).unwrap();
        assert_ne!((bounds[i].lower, bounds[i].upper), (0.3, 1.7), "{c}");
    }
    assert_eq!(p.patterns.len(), 1);
    assert_eq!(p.patterns[0].matched, fibers);
    let (code, out, err) = hilltop(&["check", "g.toml"], dir.path());
    assert_eq!(code, 0, "{err}");
    assert_eq!(err.lines().count(), 0, "{err}");
    let line = out
        .lines()
        .find(|l| l.starts_with("pattern "))
        .expect("a pattern line");
    assert_eq!(
        line,
        format!(
            "pattern     `fiber:*_l` at g.toml:10:1 (phase[0].bounds.\"fiber:*_l\"): fiber lengths {}",
            fibers.join(", ")
        )
    );
    assert!(!line.contains("knee_angle_l"));
}

/// `link = { swap = ["l", "r"] }` ties every left state at the start of phase 2 to the right
/// state at the end of phase 1 (and the reverse), suffixes kept (`soleus_l_l` is a fiber of
/// `soleus_l`, taken from `soleus_r_l`); states without a side link to themselves. The NLP gets
/// one row per state more than with `link = "none"`.
#[test]
fn swap_link_maps_left_and_right() {
    let dir = tempfile::tempdir().unwrap();
    let text = gait2d("", "link = { swap = [\"l\", \"r\"] }");
    let p = from_text(&text, "g.toml", dir.path()).unwrap();
    assert!(p.phases[0].link.is_none());
    let links = p.phases[1].link.as_ref().expect("linked");
    let names: Vec<&str> = p.dynamics.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(links.len(), names.len());
    let prev = |n: &str| {
        let i = names.iter().position(|x| *x == n).unwrap();
        let l = links.iter().find(|l| l.state == i).unwrap();
        names[l.previous_state]
    };
    assert_eq!(prev("hip_flexion_l"), "hip_flexion_r");
    assert_eq!(prev("knee_angle_r_dot"), "knee_angle_l_dot");
    assert_eq!(prev("soleus_l_l"), "soleus_r_l");
    assert_eq!(prev("soleus_r_a"), "soleus_l_a");
    assert_eq!(prev("pelvis_tx"), "pelvis_tx");
    assert_eq!(prev("pelvis_tilt_dot"), "pelvis_tilt_dot");
    // an involution: swapping twice is the identity
    for l in links {
        let back = links.iter().find(|b| b.state == l.previous_state).unwrap();
        assert_eq!(back.previous_state, l.state);
    }
    let rows = |text: &str| {
        let p = from_text(text, "g.toml", dir.path()).unwrap();
        let ocp = build_ocp(&p);
        CollocationNlp::new(&ocp, p.stages[0].transcription)
            .unwrap()
            .sizes()
            .constraints
    };
    let unlinked = rows(&gait2d("", "link = \"none\""));
    assert_eq!(rows(&text), unlinked + names.len());
    assert_eq!(rows(&gait2d("", "")), unlinked + names.len());
}

/// Two pendulum phases, both with free durations: swing up for 0.2-0.4 s, then reach
/// q = 1 rad at rest in 0.25-0.45 s; the start of phase 2 is not constrained by itself.
const TWO_PHASES: &str = r#"name = "two"
[model]
file = "models/pendulum.toml"
[model.muscle_model]
force_length = "gaussian"
pennation = false
[transcription]
intervals = 20
[[phase]]
name = "up"
duration = { min = 0.2, max = 0.4, guess = 0.3 }
[phase.bounds]
q = [-0.5, 1.5]
q_dot = [-20.0, 20.0]
"*_a" = [0.01, 1.0]
"fiber:*_l" = [0.3, 1.7]
"*_e" = [0.01, 1.0]
[phase.start]
q = 0.0
q_dot = 0.0
"*_a" = 0.01
[phase.equilibrium]
fibers = true
[[phase]]
name = "on"
duration = { min = 0.25, max = 0.45, guess = 0.3 }
LINK
[phase.bounds]
q = [-0.5, 1.5]
q_dot = [-20.0, 20.0]
"*_a" = [0.01, 1.0]
"*_l" = [0.3, 1.7]
"*_e" = [0.01, 1.0]
[phase.end]
q = 1.0
q_dot = 0.0
[[goal]]
type = "effort"
[[goal]]
type = "final_time"
weight = 0.001
[guess]
type = "linear"
values = { "*_a" = 0.1, "*_e" = 0.1 }
fibers = "equilibrium"
"#;

fn solve_two(
    dir: &Path,
    link: &str,
) -> (
    hilltop_problem::sto::DataTable,
    hilltop_problem::sto::DataTable,
) {
    std::fs::create_dir_all(dir.join("models")).unwrap();
    std::fs::copy(
        root().join("problems/models/pendulum.toml"),
        dir.join("models/pendulum.toml"),
    )
    .unwrap();
    std::fs::write(dir.join("two.toml"), TWO_PHASES.replace("LINK", link)).unwrap();
    let (code, out, err) = hilltop(&["solve", "two.toml", "-o", "out", "--quiet"], dir);
    assert_eq!(code, 0, "{out}\n{err}");
    let read = |f: &str| {
        parse_table(
            &std::fs::read_to_string(dir.join("out").join(f)).unwrap(),
            false,
        )
        .unwrap()
    };
    (read("solution.sto"), read("solution_on.sto"))
}

/// State columns (values, speeds, activations, fiber lengths) of a solution file.
fn state_labels(t: &hilltop_problem::sto::DataTable) -> Vec<String> {
    let l: Vec<String> = t
        .labels
        .iter()
        .filter(|l| {
            !l.ends_with("/derivative")
                && (l.ends_with("/value")
                    || l.ends_with("/speed")
                    || l.ends_with("/activation")
                    || l.ends_with("/normalized_fiber_length"))
        })
        .cloned()
        .collect();
    assert_eq!(l.len(), 6, "{:?}", t.labels);
    l
}

/// By default the end state of phase 1 is the start state of phase 2 (to the solver's
/// constraint tolerance, 1e-6) and phase 2's clock starts at phase 1's solved (free) duration.
#[test]
fn two_phase_solution_is_continuous_in_state_and_time() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = solve_two(dir.path(), "");
    let last = a.time.len() - 1;
    for l in state_labels(&a) {
        let (x1, x2) = (a.column(&l).unwrap()[last], b.column(&l).unwrap()[0]);
        assert!(
            (x1 - x2).abs() <= 1e-6,
            "{l}: end of phase 1 {x1}, start of phase 2 {x2}"
        );
    }
    let d1: f64 = a.header_value("hilltop_duration").unwrap().parse().unwrap();
    let d2: f64 = b.header_value("hilltop_duration").unwrap().parse().unwrap();
    assert!(d1 > 0.2 && d1 < 0.4, "free duration {d1}");
    assert_eq!(a.time[0], 0.0);
    assert!((a.time[last] - d1).abs() < 1e-12);
    assert!(
        (b.time[0] - a.time[last]).abs() < 1e-12,
        "{} vs {}",
        b.time[0],
        a.time[last]
    );
    assert!((b.time[b.time.len() - 1] - (d1 + d2)).abs() < 1e-12);
    // summary.json's final times are those of the files (the output clock)
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/summary.json")).unwrap(),
    )
    .unwrap();
    let final_time = |k: usize| summary["phases"][k]["final_time"].as_f64().unwrap();
    assert!((final_time(0) - a.time[last]).abs() < 1e-9);
    assert!((final_time(1) - b.time[b.time.len() - 1]).abs() < 1e-9);
}

/// `link = "none"`: independent phases; phase 2's clock restarts at 0 and its start state is
/// free (the activation drops to its bound instead of continuing).
#[test]
fn unlinked_phases_restart_their_clock() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = solve_two(dir.path(), "link = \"none\"");
    assert_eq!(b.time[0], 0.0);
    let last = a.time.len() - 1;
    let jump = state_labels(&a)
        .iter()
        .map(|l| (a.column(l).unwrap()[last] - b.column(l).unwrap()[0]).abs())
        .fold(0.0, f64::max);
    assert!(jump > 1e-3, "largest jump {jump}");
}

/// Goal weights: an exact key wins over a pattern also when it is scoped
/// (`excitation:muscle1_e` beats `muscle*_e`, which sorts after it and so is applied later).
#[test]
fn scoped_exact_weight_beats_a_pattern() {
    let text = std::fs::read_to_string(root().join("problems/pendulum.toml"))
        .unwrap()
        .replace(
            "type = \"effort\"",
            "type = \"effort\"\nweights = { \"excitation:muscle1_e\" = 5.0, \"*_e\" = 2.0 }",
        );
    let p = from_text(&text, "weights.toml", &root().join("problems")).unwrap();
    let hilltop_problem::GoalDetail::Effort { controls } = &p.goals[0].detail else {
        panic!("an effort goal");
    };
    let names = &p.labels.control_names;
    let w = |n: &str| {
        controls
            .iter()
            .find(|(i, _)| names[*i] == n)
            .map(|(_, f)| *f)
            .unwrap()
    };
    assert_eq!(w("muscle1_e"), 5.0);
    assert_eq!(w("muscle2_e"), 2.0);
}
