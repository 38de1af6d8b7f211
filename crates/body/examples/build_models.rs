//! Regenerates `problems/models/arm26.toml` and `problems/models/gait2d.toml` from the OpenSim
//! data in `problems/data/arm26` and `problems/data/gait2d`:
//!
//! ```text
//! cargo run -p hilltop-body --example build_models
//! ```
//!
//! arm26: bodies, joints (rotations about z instead of the source's slightly tilted axes), and
//! the six muscles as via-point paths (wrapping surfaces ignored).
//!
//! gait2d: pelvis and torso merged into one trunk (lumbar locked at the mean of the reference
//! kinematics), talus, calcaneus and toes merged into one foot; the 18 muscles as via-point paths
//! where the source path is made of fixed points, and as polynomial paths (Eq. 38) fitted to the
//! source geometry (moving and conditional points, the length OpenSim computes with each point
//! present or dropped) for iliopsoas, rectus femoris, vasti and gastrocnemius; each fit range is
//! recorded in the file as the path's valid range; contact spheres at heel and toe.

#[path = "../tests/support/osim.rs"]
mod osim;

use std::collections::HashMap;

use hilltop_body::fit::{FitSettings, fit_polynomial_path};
use hilltop_body::sto::StoTable;
use hilltop_body::{
    BodyDesc, ContactDesc, ContactParams, CoordinateDesc, JointDesc, JointType, ModelDescription,
    MuscleDesc, PathDesc, PathPointDesc,
};
use osim::{OsimModel, OsimMuscle, PointKind, read};

fn coordinate(j: &osim::OsimJoint, name: &str) -> CoordinateDesc {
    let (n, d, r) = j.coordinates.iter().find(|c| c.0 == name).unwrap();
    CoordinateDesc {
        name: n.clone(),
        // The source's joint: solution.sto labels load onto the .osim (joint names differ,
        // e.g. gait2d's `ground_pelvis` is the source's `groundPelvis`).
        opensim_path: Some(format!("/jointset/{}/{n}", j.name)),
        default: *d,
        range: Some(*r),
        speed_range: None,
    }
}

fn muscle_desc(m: &OsimMuscle, path: PathDesc) -> MuscleDesc {
    let opt = |k: &str| m.params.get(k).and_then(|v| v.parse::<f64>().ok());
    MuscleDesc {
        name: m.name.clone(),
        f_max: m.param("max_isometric_force_N"),
        l_opt: m.param("optimal_fiber_length_m"),
        l_slack: m.param("tendon_slack_length_m"),
        pennation_opt: opt("pennation_angle_rad").unwrap_or(0.0),
        vmax: opt("max_contraction_velocity_lopt_per_s"),
        ft: opt("ratio_slow_twitch_fibers").map(|s| 1.0 - s),
        tau_act: opt("activation_time_constant_s"),
        tau_deact: opt("deactivation_time_constant_s"),
        tendon_strain: opt("tendon_strain_at_one_norm_force"),
        path,
    }
}

fn write(rel: &str, header: &str, d: &ModelDescription) {
    let text = d.to_toml_readable().unwrap();
    // Check that it loads, unchanged, before writing.
    let back = hilltop_body::Model::from_toml_str(&text).unwrap();
    assert_eq!(back.description(), d);
    let path = osim::repo_root().join(rel);
    std::fs::write(&path, format!("{header}\n{text}")).unwrap();
    println!("wrote {}", path.display());
}

fn arm26() {
    let text = read("problems/data/arm26/arm26.osim");
    let model = OsimModel::parse(&text);
    let muscles = osim::muscles(
        &read("problems/data/arm26/arm26_muscles.csv"),
        &read("problems/data/arm26/arm26_pathpoints.csv"),
        &text,
    );
    let body = |n: &str| {
        let b = &model.bodies[n];
        BodyDesc {
            name: n.to_string(),
            mass: b.mass,
            com: [b.com[0], b.com[1]],
            inertia: b.inertia[2],
        }
    };
    let sh = model.joint("r_shoulder");
    let el = model.joint("r_elbow");
    let joint = |j: &osim::OsimJoint, parent: &str| JointDesc {
        name: j.name.clone(),
        kind: JointType::Revolute,
        parent: parent.to_string(),
        child: j.child.clone(),
        location: [j.parent_offset[0], j.parent_offset[1]],
        z_offset: j.parent_offset[2],
        orientation: 0.0,
        axis: None,
        coordinates: vec![coordinate(j, &j.coordinates[0].0)],
    };
    let d = ModelDescription {
        name: "arm26".into(),
        description:
            "OpenSim arm26 (Holzbaur 2005 based): shoulder elevation and elbow flexion, 6 \
                      muscles with via-point paths; ground is the source's base frame; joint axes \
                      taken as z (source axes tilt 3.4 and 3.6 deg); wrapping surfaces ignored."
                .into(),
        gravity: [model.gravity[0], model.gravity[1]],
        bodies: vec![body("r_humerus"), body("r_ulna_radius_hand")],
        joints: vec![joint(sh, "ground"), joint(el, "r_humerus")],
        muscles: muscles
            .iter()
            .map(|m| {
                let points = m
                    .points
                    .iter()
                    .map(|p| {
                        assert!(matches!(p.kind, PointKind::Fixed));
                        PathPointDesc {
                            body: if p.body == "base" {
                                "ground".into()
                            } else {
                                p.body.clone()
                            },
                            location: [p.location[0], p.location[1]],
                            z: p.location[2],
                        }
                    })
                    .collect();
                muscle_desc(m, PathDesc::ViaPoints { points })
            })
            .collect(),
        ..Default::default()
    };
    let header = "# arm26: generated by `cargo run -p hilltop-body --example build_models` from\n\
# problems/data/arm26 (OpenSim arm26.osim and its tidy muscle/path-point CSVs); see\n\
# problems/models/SOURCE.md for the simplifications and their measured errors. Do not edit by hand.";
    write("problems/models/arm26.toml", header, &d);
}

/// One body to merge: mass, centre of mass (own frame), Izz about it, frame offset and rotation
/// in the merged frame.
type Part = (f64, [f64; 2], f64, [f64; 2], f64);
/// Which coordinates a polynomial path reads, their fit ranges and the degree.
type FitSpec = (Vec<&'static str>, Vec<[f64; 2]>, u32);

/// Merges bodies rigidly: (mass, com, Izz about com) in the frame of the first.
fn merge(parts: &[Part]) -> (f64, [f64; 2], f64) {
    let mut m = 0.0;
    let mut c = [0.0; 2];
    let coms: Vec<[f64; 2]> = parts
        .iter()
        .map(|&(_, com, _, off, ang)| {
            let (s, co) = ang.sin_cos();
            [
                off[0] + co * com[0] - s * com[1],
                off[1] + s * com[0] + co * com[1],
            ]
        })
        .collect();
    for (p, cc) in parts.iter().zip(&coms) {
        m += p.0;
        c[0] += p.0 * cc[0];
        c[1] += p.0 * cc[1];
    }
    c = [c[0] / m, c[1] / m];
    let mut i = 0.0;
    for (p, cc) in parts.iter().zip(&coms) {
        i += p.2 + p.0 * ((cc[0] - c[0]).powi(2) + (cc[1] - c[1]).powi(2));
    }
    (m, c, i)
}

fn gait2d() {
    let text = read("problems/data/gait2d/2D_gait.osim");
    let model = OsimModel::parse(&text);
    let muscles = osim::muscles(
        &read("problems/data/gait2d/2D_gait_muscles.csv"),
        &read("problems/data/gait2d/2D_gait_pathpoints.csv"),
        &text,
    );
    let reference =
        StoTable::parse(&read("problems/data/gait2d/referenceCoordinates.sto")).unwrap();
    let lumbar_col = reference.column("/jointset/lumbar/lumbar/value").unwrap();
    let lumbar = lumbar_col.iter().sum::<f64>() / lumbar_col.len() as f64;
    // Round to 1e-4 rad so the file states a plain number.
    let lumbar = (lumbar * 1e4).round() / 1e4;

    let b = |n: &str| &model.bodies[n];
    let lum = model.joint("lumbar");
    let (tm, tc, ti) = merge(&[
        (
            b("pelvis").mass,
            [b("pelvis").com[0], b("pelvis").com[1]],
            b("pelvis").inertia[2],
            [0.0, 0.0],
            0.0,
        ),
        (
            b("torso").mass,
            [b("torso").com[0], b("torso").com[1]],
            b("torso").inertia[2],
            [lum.parent_offset[0], lum.parent_offset[1]],
            lumbar,
        ),
    ]);
    let mut bodies = vec![BodyDesc {
        name: "trunk".into(),
        mass: tm,
        com: tc,
        inertia: ti,
    }];
    let mut joints = vec![JointDesc {
        name: "ground_pelvis".into(),
        kind: JointType::Planar,
        parent: "ground".into(),
        child: "trunk".into(),
        location: [0.0, 0.0],
        z_offset: 0.0,
        orientation: 0.0,
        axis: None,
        coordinates: {
            let j = model.joint("groundPelvis");
            vec![
                coordinate(j, "pelvis_tx"),
                coordinate(j, "pelvis_ty"),
                coordinate(j, "pelvis_tilt"),
            ]
        },
    }];
    let mut foot_offset: HashMap<String, [f64; 3]> = HashMap::new();
    let mut contacts = Vec::new();
    for side in ["r", "l"] {
        let femur = format!("femur_{side}");
        let tibia = format!("tibia_{side}");
        let foot = format!("foot_{side}");
        for n in [&femur, &tibia] {
            let bb = b(n);
            bodies.push(BodyDesc {
                name: n.to_string(),
                mass: bb.mass,
                com: [bb.com[0], bb.com[1]],
                inertia: bb.inertia[2],
            });
        }
        let sub = model.joint(&format!("subtalar_{side}"));
        let mtp = model.joint(&format!("mtp_{side}"));
        let calcn_off = sub.parent_offset;
        let toes_off = [
            calcn_off[0] + mtp.parent_offset[0],
            calcn_off[1] + mtp.parent_offset[1],
        ];
        let talus = b(&format!("talus_{side}"));
        let calcn = b(&format!("calcn_{side}"));
        let toes = b(&format!("toes_{side}"));
        let (fm, fc, fi) = merge(&[
            (
                talus.mass,
                [talus.com[0], talus.com[1]],
                talus.inertia[2],
                [0.0, 0.0],
                0.0,
            ),
            (
                calcn.mass,
                [calcn.com[0], calcn.com[1]],
                calcn.inertia[2],
                [calcn_off[0], calcn_off[1]],
                0.0,
            ),
            (
                toes.mass,
                [toes.com[0], toes.com[1]],
                toes.inertia[2],
                toes_off,
                0.0,
            ),
        ]);
        bodies.push(BodyDesc {
            name: foot.clone(),
            mass: fm,
            com: fc,
            inertia: fi,
        });
        foot_offset.insert(format!("calcn_{side}"), calcn_off);
        foot_offset.insert(format!("talus_{side}"), [0.0; 3]);
        for (jn, parent, child, cn) in [
            (
                format!("hip_{side}"),
                "trunk".to_string(),
                femur.clone(),
                format!("hip_flexion_{side}"),
            ),
            (
                format!("knee_{side}"),
                femur.clone(),
                tibia.clone(),
                format!("knee_angle_{side}"),
            ),
            (
                format!("ankle_{side}"),
                tibia.clone(),
                foot.clone(),
                format!("ankle_angle_{side}"),
            ),
        ] {
            let j = model.joint(&jn);
            joints.push(JointDesc {
                name: jn.clone(),
                kind: JointType::Revolute,
                parent,
                child,
                location: [j.parent_offset[0], j.parent_offset[1]],
                z_offset: j.parent_offset[2],
                orientation: 0.0,
                axis: None,
                coordinates: vec![coordinate(j, &cn)],
            });
        }
        // Contact spheres (SmoothSphereHalfSpaceForce parameters of the source).
        for (sphere, force) in [("heel", "contactHeel"), ("front", "contactFront")] {
            let sb = osim::block(
                &text,
                &format!("<ContactSphere name=\"{sphere}_{side}\">"),
                "ContactSphere",
            )
            .unwrap();
            let radius = osim::numbers(osim::tag(sb, "radius").unwrap())[0];
            let loc = osim::numbers(osim::tag(sb, "location").unwrap());
            let fb = osim::block(
                &text,
                &format!("<SmoothSphereHalfSpaceForce name=\"{force}_{side}\">"),
                "SmoothSphereHalfSpaceForce",
            )
            .unwrap();
            let num = |t: &str| osim::numbers(osim::tag(fb, t).unwrap())[0];
            let e = num("stiffness");
            // Hertz sphere on plane: F = 4/3 sqrt(R) k^(3/2) delta^(3/2) with k = E^(2/3) / 2.
            let k_eff = 0.5 * e.powf(2.0 / 3.0);
            let stiffness = 4.0 / 3.0 * radius.sqrt() * k_eff.powf(1.5);
            contacts.push(ContactDesc {
                name: format!("{sphere}_{side}"),
                body: foot.clone(),
                location: [calcn_off[0] + loc[0], calcn_off[1] + loc[1]],
                radius,
                law: ContactParams {
                    stiffness,
                    exponent: 1.5,
                    // Hunt-Crossley F_H (1 + 3/2 c v) with the source's dissipation c.
                    dissipation: 1.5 * num("dissipation"),
                    smoothing: 1e-3,
                    rate_smoothing: 0.01,
                    friction: num("dynamic_friction"),
                    transition_velocity: num("transition_velocity"),
                    viscous_friction: num("viscous_friction"),
                    ground_height: 0.0,
                },
            });
        }
    }

    // Muscles.
    let fit_spec: HashMap<&str, FitSpec> = HashMap::from([
        (
            "rect_fem",
            (
                vec!["hip_flexion", "knee_angle"],
                vec![[-0.6, 1.2], [-1.4, 0.15]],
                5,
            ),
        ),
        ("vasti", (vec!["knee_angle"], vec![[-1.4, 0.15]], 7)),
        // The source drops the conditional point above 0.785 rad hip flexion: the length is
        // continuous there, the moment arm jumps by about 1 mm; the fit smooths that kink.
        ("iliopsoas", (vec!["hip_flexion"], vec![[-0.6, 1.2]], 7)),
        (
            "gastroc",
            (
                vec!["knee_angle", "ankle_angle"],
                vec![[-1.4, 0.15], [-0.65, 0.5]],
                4,
            ),
        ),
    ]);
    let mut mdescs = Vec::new();
    let mut fits = Vec::new();
    for m in &muscles {
        let (base, side) = m.name.rsplit_once('_').unwrap();
        let map_body = |body: &str| -> (String, [f64; 3]) {
            match body {
                "pelvis" => ("trunk".into(), [0.0; 3]),
                n if foot_offset.contains_key(n) => (format!("foot_{side}"), foot_offset[n]),
                n => (n.to_string(), [0.0; 3]),
            }
        };
        // The source's points on the merged bodies (moving points at their default location):
        // the via-point path itself, or what a fitted path draws.
        let points: Vec<PathPointDesc> = m
            .points
            .iter()
            .map(|p| {
                let (body, off) = map_body(&p.body);
                PathPointDesc {
                    body,
                    location: [p.location[0] + off[0], p.location[1] + off[1]],
                    z: p.location[2] + off[2],
                }
            })
            .collect();
        let path = if let Some((coords, ranges, degree)) = fit_spec.get(base) {
            let names: Vec<String> = coords.iter().map(|c| format!("{c}_{side}")).collect();
            let q0 = model.default_coordinates();
            let fit = fit_polynomial_path(
                &names,
                ranges,
                &FitSettings {
                    degree: *degree,
                    samples: 21,
                    fd_step: 1e-6,
                },
                |x| {
                    let mut qq = q0.clone();
                    for (n, v) in names.iter().zip(x) {
                        qq.insert(n.clone(), *v);
                    }
                    m.length(&model, &qq)
                },
            );
            let mut fit = fit.unwrap();
            fits.push((m.name.clone(), fit.report.clone()));
            fit.path.display = points;
            PathDesc::Polynomial(fit.path)
        } else {
            PathDesc::ViaPoints { points }
        };
        mdescs.push(muscle_desc(m, path));
    }
    for (n, r) in &fits {
        println!(
            "fit {n}: length rms {:.3e} max {:.3e} m, moment arm rms {:.3e} max {:.3e} m",
            r.rms_length_error, r.max_length_error, r.rms_moment_arm_error, r.max_moment_arm_error
        );
    }
    // Default pose: the source's (all zero), except pelvis_ty, raised so that the lowest contact
    // sphere just touches the ground (all joints zero, feet flat): 0 would bury the feet.
    {
        let dd = ModelDescription {
            bodies: bodies.clone(),
            joints: joints.clone(),
            contacts: contacts.clone(),
            ..Default::default()
        };
        let mm = hilltop_body::Model::new(dd).unwrap();
        let q = mm.default_q();
        let lowest = mm
            .contacts()
            .iter()
            .map(|c| mm.point_position(&q, c.body, c.location)[1] - c.radius)
            .fold(f64::INFINITY, f64::min);
        let ty = (-lowest * 1e3).ceil() / 1e3;
        joints[0].coordinates[1].default = ty;
        println!("gait2d default pelvis_ty = {ty} m");
    }
    let d = ModelDescription {
        name: "gait2d".into(),
        description: format!(
            "Sagittal walking model from OpenSim Moco example2DWalking (2D_gait.osim): 7 segments \
             (trunk = pelvis + torso with lumbar locked at {lumbar} rad, thighs, shanks, feet = \
             talus + calcaneus + toes), planar floating base, 9 DOF, 18 muscles (via points, or \
             polynomials fitted to the source's moving/conditional points), heel and toe \
             contact spheres; default pose: all zero except pelvis_ty (feet touching the ground)."
        ),
        gravity: [model.gravity[0], model.gravity[1]],
        bodies,
        joints,
        muscles: mdescs,
        contacts,
        ..Default::default()
    };
    let header = "# gait2d: generated by `cargo run -p hilltop-body --example build_models` from\n\
# problems/data/gait2d (OpenSim Moco example2DWalking 2D_gait.osim and its tidy CSVs); see\n\
# problems/models/SOURCE.md for the simplifications and their measured errors. Do not edit by hand.";
    write("problems/models/gait2d.toml", header, &d);
}

fn main() {
    arm26();
    gait2d();
}
