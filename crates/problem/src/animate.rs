//! What `hilltop animate` draws, as numbers: per mesh node of a solution, the skeleton's
//! segments, the muscle paths with their activations, the contact spheres and the ground
//! reaction force of each, all from hilltop-body's forward kinematics at the solution's
//! coordinates (ground frame, metres, newtons). [`crate::animation`] turns a [`Scene`] into
//! `animation.html` and `strobe.svg`.
//!
//! * Segments: per body, lines from the body's origin (its joint) to each child joint, to its
//!   centre of mass and to its contact spheres' centres, and between consecutive spheres of the
//!   body (the sole of a foot).
//! * Muscles: via-point paths, and polynomial paths through their `display` points, as
//!   polylines (`Model::muscle_path_points`); moment-arm paths and polynomial paths without
//!   display points have no geometry and are listed in [`Scene::undrawn_muscles`].
//! * Contacts: force on the body from the model's contact law (`Model::contact_force`) at the
//!   node's coordinates and speeds, applied at the sphere's lowest point: one arrow per sphere
//!   (per-foot resultants and centres of pressure are `Model::ground_reaction` and
//!   [`crate::grf::table`]).
//!
//! [`load_solution_dir`] reads a `hilltop solve` output directory back (summary.json names the
//! problem file, solution.sto holds the trajectory).

use std::path::{Path, PathBuf};

use hilltop_body::{GROUND, Model};
use hilltop_collocation::Trajectory;

use crate::model::{activation_state, coordinate_state, speed_state};
use crate::sto::read_solution;
use crate::{Diagnostic, Failure, Problem};

/// A line segment `[from, to]` in the plane \[m\].
pub type Line = [[f64; 2]; 2];

/// A solution's geometry over time, ready to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Problem name (the title).
    pub name: String,
    /// Body names, in model order (one segment group each).
    pub bodies: Vec<String>,
    /// Names of the drawn muscles (via-point paths, polynomial paths with display points), in
    /// model order.
    pub muscles: Vec<String>,
    /// Muscles without geometry (moment-arm paths, polynomial paths without display points):
    /// not drawn.
    pub undrawn_muscles: Vec<String>,
    /// Contact spheres: name and radius \[m\].
    pub contacts: Vec<(String, f64)>,
    /// Height of the ground line \[m\]: the contacts' ground height, 0 without contacts.
    pub ground: f64,
    /// Body weight `m |g|` \[N\] (the scale of the force arrows).
    pub weight: f64,
    /// One frame per mesh node.
    pub frames: Vec<Frame>,
}

/// The geometry at one time.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Time \[s\].
    pub time: f64,
    /// Per body, its segment lines.
    pub segments: Vec<Vec<Line>>,
    /// Per body, its centre of mass.
    pub coms: Vec<[f64; 2]>,
    /// Per drawn muscle, its path (origin to insertion) and activation (NaN when the solution has
    /// no activation state for it).
    pub muscles: Vec<(Vec<[f64; 2]>, f64)>,
    /// Per contact sphere.
    pub contacts: Vec<ContactFrame>,
}

/// One contact sphere at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactFrame {
    /// Sphere centre \[m\].
    pub centre: [f64; 2],
    /// Point of application, the sphere's lowest point \[m\].
    pub point: [f64; 2],
    /// Ground reaction force on the body `[friction, normal]` \[N\].
    pub force: [f64; 2],
}

impl Scene {
    /// The geometry of `tr` (a trajectory of `model`'s coordinates, speeds and activations, named
    /// by hilltop-model's convention) at its mesh nodes. Missing speeds count as zero (no
    /// contact damping or friction), missing activations as NaN; a missing coordinate is an
    /// error naming it.
    pub fn new(name: &str, model: &Model, tr: &Trajectory) -> Result<Scene, String> {
        let find = |s: &str| tr.state_names.iter().position(|n| n == s);
        let mut q_idx = Vec::new();
        for c in model.coordinates() {
            let s = coordinate_state(&c.name);
            q_idx.push(find(&s).ok_or_else(|| {
                format!(
                    "the solution has no state `{s}` (coordinate of model `{}`)",
                    model.name()
                )
            })?);
        }
        let qd_idx: Vec<Option<usize>> = model
            .coordinates()
            .iter()
            .map(|c| find(&speed_state(&c.name)))
            .collect();
        let desc = model.description();
        let drawn: Vec<usize> = (0..model.muscles().len())
            .filter(|&m| model.muscle_path_points(m, &model.default_q()).is_some())
            .collect();
        let a_idx: Vec<Option<usize>> = drawn
            .iter()
            .map(|&m| find(&activation_state(&model.muscles()[m].name)))
            .collect();
        // Per body: child joint locations and contact centres, in the body frame.
        let nb = model.bodies().len();
        let mut keys: Vec<Vec<[f64; 2]>> = vec![Vec::new(); nb];
        let mut soles: Vec<Vec<[f64; 2]>> = vec![Vec::new(); nb];
        for j in &desc.joints {
            if j.parent != GROUND
                && let Some(b) = model.body_index(&j.parent)
            {
                keys[b].push(j.location);
            }
        }
        for c in model.contacts() {
            keys[c.body].push(c.location);
            soles[c.body].push(c.location);
        }
        let mut frames = Vec::with_capacity(tr.time.len());
        for (k, &time) in tr.time.iter().enumerate() {
            let x = &tr.states[k];
            let q: Vec<f64> = q_idx.iter().map(|&i| x[i]).collect();
            let qd: Vec<f64> = qd_idx.iter().map(|i| i.map_or(0.0, |i| x[i])).collect();
            let mut segments = Vec::with_capacity(nb);
            let mut coms = Vec::with_capacity(nb);
            for (b, body) in model.bodies().iter().enumerate() {
                let pose = model.body_pose(&q, b);
                let o = pose.origin;
                let mut lines: Vec<Line> =
                    keys[b].iter().map(|&p| [o, pose.point_f64(p)]).collect();
                let com = pose.point_f64(body.com);
                lines.push([o, com]);
                for w in soles[b].windows(2) {
                    lines.push([pose.point_f64(w[0]), pose.point_f64(w[1])]);
                }
                segments.push(lines);
                coms.push(com);
            }
            let muscles = drawn
                .iter()
                .zip(&a_idx)
                .map(|(&m, a)| {
                    let pts = model
                        .muscle_path_points(m, &q)
                        .expect("drawn muscles have geometry")
                        .iter()
                        .map(|p| [p[0], p[1]])
                        .collect();
                    (pts, a.map_or(f64::NAN, |i| x[i]))
                })
                .collect();
            let contacts = model
                .contacts()
                .iter()
                .enumerate()
                .map(|(c, ct)| {
                    let f = model.contact_force(c, &q, &qd);
                    ContactFrame {
                        centre: model.point_position(&q, ct.body, ct.location),
                        point: f.point,
                        force: [f.friction, f.normal],
                    }
                })
                .collect();
            frames.push(Frame {
                time,
                segments,
                coms,
                muscles,
                contacts,
            });
        }
        let g = model.gravity();
        Ok(Scene {
            name: name.to_string(),
            bodies: model.bodies().iter().map(|b| b.name.clone()).collect(),
            muscles: drawn
                .iter()
                .map(|&m| model.muscles()[m].name.clone())
                .collect(),
            undrawn_muscles: model
                .muscles()
                .iter()
                .enumerate()
                .filter(|(m, _)| !drawn.contains(m))
                .map(|(_, mu)| mu.name.clone())
                .collect(),
            contacts: model
                .contacts()
                .iter()
                .map(|c| (c.name.clone(), c.radius))
                .collect(),
            ground: model
                .contacts()
                .first()
                .map_or(0.0, |c| c.law.ground_height),
            weight: model.total_mass() * g[0].hypot(g[1]),
            frames,
        })
    }

    /// The scene of a solved problem's first phase.
    pub fn of_problem(p: &Problem, tr: &Trajectory) -> Result<Scene, String> {
        Scene::new(&p.name, &p.model.body, tr)
    }

    /// Smallest box `[x_min, y_min, x_max, y_max]` \[m\] holding every frame's segments, muscle
    /// paths, contact spheres and the ground line's height.
    pub fn bounds(&self) -> [f64; 4] {
        let mut b = [f64::INFINITY, self.ground, f64::NEG_INFINITY, self.ground];
        let mut add = |p: [f64; 2], r: f64| {
            b[0] = b[0].min(p[0] - r);
            b[1] = b[1].min(p[1] - r);
            b[2] = b[2].max(p[0] + r);
            b[3] = b[3].max(p[1] + r);
        };
        for f in &self.frames {
            for l in f.segments.iter().flatten() {
                add(l[0], 0.0);
                add(l[1], 0.0);
            }
            for &c in &f.coms {
                add(c, 0.0);
            }
            for (pts, _) in &f.muscles {
                for &p in pts {
                    add(p, 0.0);
                }
            }
            for (c, (_, r)) in f.contacts.iter().zip(&self.contacts) {
                add(c.centre, *r);
            }
        }
        if !b[0].is_finite() {
            return [-0.5, -0.5, 0.5, 0.5];
        }
        b
    }
}

/// An input error at summary.json's `problem_file` field.
fn field_error(file: &Path, message: String) -> Failure {
    let mut d = Diagnostic::file(&file.display().to_string(), message);
    d.field = "problem_file".into();
    Failure::from(d)
}

/// A solution read back from a `hilltop solve` output directory.
#[derive(Debug)]
pub struct SolvedDir {
    /// The problem (from `problem`, or the file recorded in summary.json).
    pub problem: Problem,
    /// The first phase's trajectory (solution.sto).
    pub trajectory: Trajectory,
    /// Notes for the user (e.g. the problem changed since the solve).
    pub warnings: Vec<String>,
}

/// Reads `dir/summary.json` and `dir/solution.sto` of a `hilltop solve` run and loads the
/// problem file: `problem` if given, else the `problem_file` recorded in summary.json (a path as
/// given to `hilltop solve`, so relative to the directory it ran in). A problem whose hash
/// differs from the recorded `problem_hash` gives a warning, not an error (the skeleton may
/// still match). Errors are input errors (exit 3) naming the file.
pub fn load_solution_dir(dir: &Path, problem: Option<&Path>) -> Result<SolvedDir, Failure> {
    let sum_path = dir.join("summary.json");
    let text = Diagnostic::read_text(&sum_path, "the solve summary").map_err(|mut d| {
        d.message
            .push_str("; expected a `hilltop solve` output directory");
        Failure::from(d)
    })?;
    let summary: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        let mut d = Diagnostic::file(
            &sum_path.display().to_string(),
            format!("not JSON ({e}); expected the summary.json written by `hilltop solve`"),
        );
        d.line = e.line();
        d.column = e.column();
        Failure::from(d)
    })?;
    let recorded = summary.get("problem_file").and_then(|v| v.as_str());
    let problem_path: PathBuf = match (problem, recorded) {
        (Some(p), _) => p.to_path_buf(),
        (None, Some(r)) => PathBuf::from(r),
        (None, None) => {
            return Err(field_error(
                &sum_path,
                "missing; expected the problem file's path (or give --problem FILE)".into(),
            ));
        }
    };
    if problem.is_none() && !problem_path.exists() {
        return Err(field_error(
            &sum_path,
            format!(
                "`{}` does not exist (the path is as given to `hilltop \
                 solve`, relative to the directory it ran in); run from there or give --problem \
                 FILE",
                problem_path.display()
            ),
        ));
    }
    let p = crate::load(&problem_path).map_err(Failure::from)?;
    let mut warnings = Vec::new();
    if let Some(h) = summary.get("problem_hash").and_then(|v| v.as_str())
        && h != p.hash_hex()
    {
        warnings.push(format!(
            "{} (hash {}) differs from the solved problem (hash {h} in {}); drawing its model \
             at the solution's coordinates",
            problem_path.display(),
            p.hash_hex(),
            sum_path.display()
        ));
    }
    let (_, trajectory) = read_solution(
        &dir.join("solution.sto"),
        &p.labels,
        &format!("problem `{}`", p.name),
        "",
    )?;
    Ok(SolvedDir {
        problem: p,
        trajectory,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gait2d() -> Model {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let text = std::fs::read_to_string(root.join("problems/models/gait2d.toml")).unwrap();
        Model::from_toml_str(&text).unwrap()
    }

    fn trajectory(states: Vec<Vec<f64>>, names: Vec<String>) -> Trajectory {
        let n = states.len();
        Trajectory {
            phase: String::new(),
            duration: 1.0,
            time: (0..n).map(|k| k as f64).collect(),
            state_names: names,
            states,
            point_time: vec![],
            control_names: vec![],
            controls: vec![],
            state_derivatives: vec![],
            parameters: vec![],
        }
    }

    /// gait2d at its default pose: segment lines per body as documented (pelvis: 2 hips + COM;
    /// shank: ankle + COM; foot: 2 spheres + COM + sole), the sole joins the sphere centres the
    /// model file gives (mapped by the body pose), ground 0, weight m g, and the contact forces
    /// those of the contact law at zero speed (speeds missing from the trajectory).
    #[test]
    fn gait2d_scene_at_the_default_pose() {
        let model = gait2d();
        let q = model.default_q();
        let names: Vec<String> = model.coordinates().iter().map(|c| c.name.clone()).collect();
        let tr = trajectory(vec![q.clone()], names);
        let scene = Scene::new("g", &model, &tr).unwrap();
        let f = &scene.frames[0];
        let count = |b: &str| f.segments[model.body_index(b).unwrap()].len();
        // The source's names: the trunk is `pelvis` (+ torso), each foot `talus_*` (+ calcn,
        // toes).
        assert_eq!(
            (count("pelvis"), count("tibia_r"), count("talus_l")),
            (3, 2, 4)
        );
        let foot = model.body_index("talus_r").unwrap();
        let sphere = |n: &str| {
            let c = model.contacts().iter().find(|c| c.name == n).unwrap();
            assert_eq!(c.body, foot);
            model.point_position(&q, foot, c.location)
        };
        let heel = sphere("heel_r");
        assert_eq!(f.segments[foot][3], [heel, sphere("front_r")]);
        assert_eq!(scene.ground, 0.0);
        assert!((scene.weight - model.total_mass() * 9.80665).abs() < 1e-9);
        assert_eq!(scene.muscles.len() + scene.undrawn_muscles.len(), 18);
        // The 8 polynomial paths are drawn through their display points.
        assert!(
            scene.undrawn_muscles.is_empty(),
            "{:?}",
            scene.undrawn_muscles
        );
        let ilio = scene
            .muscles
            .iter()
            .position(|m| m == "iliopsoas_r")
            .unwrap();
        let pts = model
            .muscle_path_points(model.muscle_index("iliopsoas_r").unwrap(), &q)
            .unwrap();
        assert_eq!(pts.len(), 5, "the source's five iliopsoas points");
        assert_eq!(f.muscles[ilio].0.len(), pts.len());
        assert!(
            f.muscles.iter().all(|(_, a)| a.is_nan()),
            "no activation states"
        );
        let zero = vec![0.0; model.nq()];
        for (c, cf) in f.contacts.iter().enumerate() {
            let law = model.contact_force(c, &q, &zero);
            assert_eq!(cf.force, [law.friction, law.normal]);
            assert_eq!(cf.point, law.point);
        }
        let b = scene.bounds();
        assert!(b[1] <= heel[1] - 0.035 && b[3] >= f.coms[0][1]);
    }

    #[test]
    fn a_missing_coordinate_is_named() {
        let model = gait2d();
        let tr = trajectory(vec![vec![0.0]], vec!["pelvis_tx".into()]);
        assert_eq!(
            Scene::new("g", &model, &tr).unwrap_err(),
            "the solution has no state `pelvis_ty` (coordinate of model `gait2d`)"
        );
    }
}
