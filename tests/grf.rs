//! Ground reaction forces end to end: the `track_grf` goal's derivatives against finite
//! differences, and a block on one contact sphere with a lifting actuator that reaches the
//! closed-form optimum of effort plus GRF tracking (and does not track without the goal); the
//! GRF columns of solution.sto / solution.csv, summary.json's `grf_rms` and grf.svg.

use std::path::Path;

use hilltop_collocation::{
    CheckSettings, CollocationNlp, Scheme, Transcription, check_derivatives, random_point,
};
use hilltop_problem::solve::{RunOptions, run_stages};
use hilltop_problem::{build_ocp, from_text};

const M: f64 = 10.0; // kg
const G: f64 = 9.81; // m/s^2
const GAIN: f64 = 100.0; // N per unit control
const R: f64 = 49.05; // N, the reference vertical force (half the weight)
const W_GOAL: f64 = 10.0;
const PAD_X: f64 = 0.03; // m, the contact sphere's x on the block (and on the ground)

/// A 10 kg block on a vertical slider standing on one contact point at x = `PAD_X` (group
/// `block`: no side),
/// lifted by an actuator `lift` (100 N per unit control); half a second, periodic, effort plus
/// (optionally) GRF tracking towards a constant 49.05 N.
fn problem(dir: &Path, track: bool, scheme: &str) -> String {
    std::fs::write(
        dir.join("grf.csv"),
        format!("time,ground_force_block_vx,ground_force_block_vy\n0,0,{R}\n0.5,0,{R}\n"),
    )
    .unwrap();
    let goal = if track {
        format!(
            "[[goal]]\ntype = \"track_grf\"\nfile = \"grf.csv\"\ncolumns = [\"ground_force_block_vy\"]\nweight = {W_GOAL}\n"
        )
    } else {
        String::new()
    };
    format!(
        r#"name = "block_grf"
[model.inline]
name = "block"
gravity = [0.0, -{G}]
[[model.inline.body]]
name = "block"
mass = {M}
com = [0.0, 0.0]
inertia = 0.1
[[model.inline.joint]]
name = "slide"
type = "prismatic"
parent = "ground"
child = "block"
axis = [0.0, 1.0]
[[model.inline.joint.coordinate]]
name = "y"
default = -0.01
[[model.inline.actuator]]
name = "lift"
coordinate = "y"
optimal_force = {GAIN}
[[model.inline.contact]]
name = "pad"
body = "block"
location = [{PAD_X}, 0.0]
[transcription]
scheme = "{scheme}"
intervals = 10
[[phase]]
duration = 0.5
[phase.bounds]
y = [-0.05, 0.05]
y_dot = [-1.0, 1.0]
[[phase.periodic]]
end = ["y", "y_dot"]
[[goal]]
type = "effort"
{goal}[guess]
type = "constant"
values = {{ y = -0.0099, y_dot = 0.0, lift = 0.0 }}
[output]
grf_reference = "grf.csv"
"#
    )
}

/// The goal's gradient, its Jacobian-free Hessian contribution and every other derivative of
/// the NLP against central differences (hilltop-collocation's checker), every scheme, at a
/// random point near the ground (so the contact carries force).
#[test]
fn track_grf_derivatives_match_finite_differences() {
    let dir = tempfile::tempdir().unwrap();
    for scheme in ["backward_euler", "midpoint", "trapezoidal"] {
        let p = from_text(&problem(dir.path(), true, scheme), "b.toml", dir.path()).unwrap();
        let ocp = build_ocp(&p);
        let sch = match scheme {
            "midpoint" => Scheme::Midpoint,
            "trapezoidal" => Scheme::Trapezoidal,
            _ => Scheme::BackwardEuler,
        };
        let mut nlp = CollocationNlp::new(&ocp, Transcription::new(sch, 6)).unwrap();
        let (mut x, lambda) = random_point(&nlp, 3);
        let lay = nlp.layout(0).clone();
        let y = p.dynamics.state("y").unwrap();
        let v = p.dynamics.state("y_dot").unwrap();
        for k in 0..=6 {
            x[lay.state(k, y)] = -0.008 - 0.0005 * (k % 3) as f64;
            x[lay.state(k, v)] = 0.02 * (k as f64 - 3.0);
        }
        let rep = check_derivatives(&mut nlp, &x, 0.7, &lambda, &CheckSettings::default()).unwrap();
        println!(
            "{scheme}: gradient {:.1e}, Jacobian {:.1e}, Hessian {:.1e} ({} entries)",
            rep.gradient_max, rep.jacobian_max, rep.hessian_max, rep.entries_checked
        );
        assert!(rep.passed, "{scheme}: {rep}");
        // the goal is really there: objective breakdown names it with a nonzero value
        let br = nlp.objective_breakdown(&x).unwrap();
        assert!(
            br.iter().any(|(n, v)| n == "track_grf" && *v > 0.0),
            "{br:?}"
        );
    }
}

/// Closed form: standing still, the ground carries `F = m g - G c`; effort plus tracking,
/// `c^2 + w ((F - R) / (m g))^2`, is smallest at `c* = w a b / (1 + w a^2)` with `a = G / (m g)`,
/// `b = (m g - R) / (m g)` (and by convexity the periodic optimum is this steady state), so the
/// GRF RMS against R drops from `m g - R` (no tracking: c = 0) to `(m g - R) / (1 + w a^2)`.
#[test]
fn track_grf_reaches_the_closed_form_and_reduces_the_rms() {
    let dir = tempfile::tempdir().unwrap();
    let weight = M * G;
    let a = GAIN / weight;
    let b = (weight - R) / weight;
    let c_star = W_GOAL * a * b / (1.0 + W_GOAL * a * a);
    let rms_with = (weight - R) / (1.0 + W_GOAL * a * a);
    let mut rms = Vec::new();
    for track in [false, true] {
        let p = from_text(
            &problem(dir.path(), track, "backward_euler"),
            "b.toml",
            dir.path(),
        )
        .unwrap();
        let run = run_stages(&p, None, &RunOptions::default()).unwrap();
        assert!(run.success(&p), "track = {track}: {:?}", run.last().status);
        let tr = &run.last().trajectories[0];
        let c = tr.control("lift").unwrap();
        let expected_c = if track { c_star } else { 0.0 };
        for &ck in &c {
            assert!(
                (ck - expected_c).abs() < 1e-5,
                "track = {track}: c = {ck}, expected {expected_c}"
            );
        }
        // the output columns: vertical force m g - G c at every node, centre of pressure at the
        // single sphere's contact point (x = PAD_X; the block only slides vertically) on the
        // ground (y = z = 0)
        let grf = hilltop_problem::grf::table(&p.model.body, tr);
        let col = |l: &str| &grf.iter().find(|(n, _)| n == l).unwrap().1;
        for &f in col("ground_force_block_vy") {
            assert!(
                (f - (weight - GAIN * expected_c)).abs() < 1e-3,
                "track = {track}: F_y {f}"
            );
        }
        for (l, expected) in [
            ("ground_force_block_px", PAD_X),
            ("ground_force_block_py", 0.0),
            ("ground_force_block_pz", 0.0),
        ] {
            let v = col(l);
            assert_eq!(
                v.len(),
                tr.state("y").unwrap().len(),
                "{l}: one value per node"
            );
            for &x in v {
                assert!(
                    (x - expected).abs() < 1e-12,
                    "track = {track}: {l} {x}, expected {expected}"
                );
            }
        }
        let cmp = hilltop_problem::grf::problem_comparison(&p, tr).unwrap();
        assert_eq!(cmp.rms[0].0, "ground_force_block_vy");
        // vx is 0 in the reference: not compared
        assert_eq!(cmp.skipped, ["ground_force_block_vx"]);
        rms.push(cmp.rms[0].1);
        if track {
            let out = dir.path().join("out");
            let files =
                hilltop_problem::solve::write_outputs(&p, &run, &out, Default::default()).unwrap();
            assert!(files.contains(&"grf.svg".to_string()), "{files:?}");
            let sto = std::fs::read_to_string(out.join("solution.sto")).unwrap();
            let header = sto
                .lines()
                .skip_while(|l| !l.starts_with("endheader"))
                .nth(1)
                .unwrap();
            for l in [
                "ground_force_block_vx",
                "ground_force_block_vy",
                "ground_force_block_vz",
                "ground_force_block_px",
                "ground_force_block_py",
                "ground_force_block_pz",
                "ground_torque_block_x",
                "ground_torque_block_y",
                "ground_torque_block_z",
            ] {
                assert!(header.split('\t').any(|c| c == l), "{l} in {header}");
            }
            let csv = std::fs::read_to_string(out.join("solution.csv")).unwrap();
            assert!(
                csv.lines()
                    .next()
                    .unwrap()
                    .contains("ground_force_block_vy")
            );
            let summary: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                    .unwrap();
            let v = summary["grf_rms"]["ground_force_block_vy"]
                .as_f64()
                .unwrap();
            assert!((v - rms_with).abs() < 1e-3, "summary {v} vs {rms_with}");
            assert_eq!(summary["grf_reference"], "grf.csv");
            let svg = std::fs::read_to_string(out.join("grf.svg")).unwrap();
            assert!(svg.contains(">F_y reference<"), "reference in the legend");
            assert!(
                svg.contains("(dashed: grf.csv)"),
                "reference file in the title"
            );
        }
    }
    println!(
        "GRF RMS without tracking {:.4} N (closed form {:.4}), with {:.4} N (closed form {rms_with:.4})",
        rms[0],
        weight - R,
        rms[1]
    );
    assert!((rms[0] - (weight - R)).abs() < 1e-3);
    assert!((rms[1] - rms_with).abs() < 1e-3);
    assert!(rms[1] < 0.2 * rms[0]);
}
