//! `solution.sto` labels follow the source model's OpenSim paths (issue 13, item 9; issue 17):
//! every `/jointset/<joint>/<coordinate>/...` and `/forceset/<muscle>...` column written for the
//! arm26 and gait2d examples names a joint, coordinate and muscle of the `.osim` files in
//! problems/data (read with hilltop-osim's reader), and files written with Hilltop's own joint
//! names (before `opensim_path`) still load as complete solutions.

use std::path::Path;

use hilltop_collocation::{CollocationNlp, Scheme, Transcription};
use hilltop_problem::sto::{parse_table, read_trajectory, write_trajectory};
use hilltop_problem::{build_guess, build_guess_sources, build_ocp, load};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The column labels of a `solution.sto` written for `problem` (its guess on a 3-interval
/// mesh, backward Euler).
fn written_labels(problem: &str) -> (hilltop_problem::Problem, String, Vec<String>) {
    let p = load(&root().join(problem)).unwrap();
    let ocp = build_ocp(&p);
    let nlp = CollocationNlp::new(&ocp, Transcription::new(Scheme::BackwardEuler, 3)).unwrap();
    let guess = build_guess(&p, &ocp, None).unwrap();
    let x = nlp.initial_guess(&guess).unwrap();
    let tr = &nlp.trajectories(&x)[0];
    let text = write_trajectory(&p.name, tr, &p.labels, Scheme::BackwardEuler, "converged");
    let labels = parse_table(&text, false).unwrap().labels;
    (p, text, labels)
}

#[test]
fn labels_name_joints_coordinates_and_muscles_of_the_osim_files() {
    for (problem, osim, joints_renamed) in [
        (
            "problems/arm26_reach.toml",
            "problems/data/arm26/arm26.osim",
            0,
        ),
        (
            "problems/gait2d_track.toml",
            "problems/data/gait2d/2D_gait.osim",
            0,
        ),
    ] {
        let src = hilltop_osim::read::parse(&std::fs::read_to_string(root().join(osim)).unwrap())
            .unwrap();
        let (p, _, labels) = written_labels(problem);
        let (mut coords, mut muscles, mut renamed) = (0, 0, 0);
        for l in &labels {
            let base = l.strip_suffix("/derivative").unwrap_or(l);
            let segs: Vec<&str> = base.split('/').collect();
            match segs.as_slice() {
                ["", "jointset", joint, coord, "value" | "speed"] => {
                    let c = src
                        .coords
                        .iter()
                        .find(|c| c.name == *coord)
                        .unwrap_or_else(|| panic!("{osim} has no coordinate `{coord}` ({l})"));
                    assert_eq!(
                        src.joints[c.joint].name, *joint,
                        "{osim}: coordinate `{coord}` belongs to joint `{}` ({l})",
                        src.joints[c.joint].name
                    );
                    let k = p.model.body.coordinate_index(coord).unwrap();
                    if p.model.body.coordinates()[k].joint_name != *joint && l.ends_with("/value") {
                        renamed += 1;
                    }
                    coords += 1;
                }
                ["", "forceset", m, ..] => {
                    assert!(
                        src.muscles.iter().any(|s| s.name == *m),
                        "{osim} has no muscle `{m}` ({l})"
                    );
                    muscles += 1;
                }
                // ground reactions (gait2d), OpenSim external-loads names
                _ if l.starts_with("ground_") => {}
                _ => panic!("{problem}: unexpected column `{l}`"),
            }
        }
        let nq = p.model.body.nq();
        let nm = p.model.muscle_names().len();
        // value, speed and their derivatives; activation, fiber, excitation and 2 derivatives
        assert_eq!((coords, muscles), (4 * nq, 5 * nm), "{problem}: {labels:?}");
        assert_eq!(renamed, joints_renamed, "{problem}");
    }
}

/// A file labelled with Hilltop's joint names (as written before `opensim_path`) reads back as
/// the same complete solution; so does the shipped `track_solution.sto` (old labels), the guess
/// of gait2d_predict.
#[test]
fn old_hilltop_joint_labels_still_load() {
    let (p, text, labels) = written_labels("problems/gait2d_track.toml");
    assert!(
        labels.contains(&"/jointset/groundPelvis/pelvis_tx/value".to_string()),
        "{labels:?}"
    );
    let new = read_trajectory(&parse_table(&text, false).unwrap(), &p.labels).unwrap();
    let old_text = text.replace("/jointset/groundPelvis/", "/jointset/ground_pelvis/");
    assert_ne!(old_text, text);
    let old = read_trajectory(&parse_table(&old_text, false).unwrap(), &p.labels)
        .expect("old labels load");
    assert_eq!(old, new);

    let predict = load(&root().join("problems/gait2d_predict.toml")).unwrap();
    let table = &predict.guess.file.as_ref().unwrap().table;
    assert!(
        table
            .labels
            .contains(&"/jointset/ground_pelvis/pelvis_tx/value".to_string())
    );
    let ocp = build_ocp(&predict);
    let (_, src) = build_guess_sources(&predict, &ocp, None).unwrap();
    assert!(src.unwrap().complete);
}
