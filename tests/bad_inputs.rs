//! A table of bad problem files: each must fail `hilltop check` with exit code 3 and exactly the
//! stated first line of the message (file, line, column, field, what was expected).

use std::path::Path;
use std::process::Command;

/// A valid problem (the pendulum of issue 4 on a coarse mesh); cases edit it.
const BASE: &str = r#"name = "p"
[model]
file = "models/pendulum.toml"
[transcription]
intervals = 10
[[phase]]
duration = 0.6
[phase.bounds]
q = [-0.5, 1.5]
[phase.start]
q = 0.0
[[goal]]
type = "effort"
"#;

const BLOCK_MODEL: &str = r#"name = "block"
[[body]]
name = "block"
mass = 10.0
com = [0.0, 0.0]
inertia = 0.1
[[joint]]
name = "slide"
type = "prismatic"
parent = "ground"
child = "block"
axis = [0.0, 1.0]
[[joint.coordinate]]
name = "y"
[[actuator]]
name = "lift"
coordinate = "y"
optimal_force = 100.0
[[contact]]
name = "pad"
body = "block"
location = [0.0, 0.0]
"#;

/// A valid problem on the block (ground contact); GRF cases append a goal.
const BLOCK: &str = r#"name = "b"
[model]
file = "models/block.toml"
[transcription]
intervals = 10
[[phase]]
duration = 0.6
[[goal]]
type = "effort"
"#;

fn fixture(dir: &Path) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::create_dir_all(dir.join("models")).unwrap();
    std::fs::copy(
        root.join("problems/models/pendulum.toml"),
        dir.join("models/pendulum.toml"),
    )
    .unwrap();
    // The pendulum without mass and inertia (issue 13, finding 7).
    let pendulum = std::fs::read_to_string(dir.join("models/pendulum.toml")).unwrap();
    let massless = pendulum
        .replace("mass = 4.0", "mass = 0.0")
        .replace("inertia = 0.05", "inertia = 0.0");
    assert_ne!(massless, pendulum);
    std::fs::write(dir.join("models/massless.toml"), massless).unwrap();
    // Non-positive masses and muscle lengths, located in the model file (issue 13, finding 7).
    let negative = pendulum.replace("mass = 4.0", "mass = -1.0");
    assert_ne!(negative, pendulum);
    std::fs::write(dir.join("models/negative_mass.toml"), negative).unwrap();
    let no_fiber = pendulum.replacen("l_opt = 0.08", "l_opt = 0.0", 1);
    assert_ne!(no_fiber, pendulum);
    std::fs::write(dir.join("models/no_fiber.toml"), no_fiber).unwrap();
    let no_tau = pendulum.replacen("ft = 0.5", "ft = 0.5\ntau_act = 0.0", 1);
    assert_ne!(no_tau, pendulum);
    std::fs::write(dir.join("models/no_tau.toml"), no_tau).unwrap();
    // A polynomial path whose term has two exponents for one coordinate: located at the path.
    let bad_poly = pendulum.replacen(
        "type = \"moment_arms\"\nlength_at_zero = 0.3525\narms = [{ coordinate = \"q\", r = 0.04 }]",
        "type = \"polynomial\"\ncoordinates = [\"q\"]\nterms = [{ coefficient = 0.3525, exponents = [0, 1] }]",
        1,
    );
    assert_ne!(bad_poly, pendulum);
    std::fs::write(dir.join("models/bad_poly.toml"), bad_poly).unwrap();
    // A coordinate path that is not an OpenSim coordinate path (the .sto labels come from it).
    let bad_path = pendulum.replacen(
        "name = \"q\"\n",
        "name = \"q\"\nopensim_path = \"/hinge/q\"\n",
        1,
    );
    assert_ne!(bad_path, pendulum);
    std::fs::write(dir.join("models/bad_path.toml"), bad_path).unwrap();
    // A storage file in degrees (issue 13, finding 7: tracked under `degrees = false`).
    std::fs::write(
        dir.join("degrees.sto"),
        "ref\nversion=1\nnRows=2\nnColumns=2\ninDegrees=yes\nendheader\ntime\tq\n0\t0\n0.6\t57.3\n",
    )
    .unwrap();
    std::fs::write(dir.join("short.csv"), "time,q\n0,0\n0.3,0.5\n").unwrap();
    // A block on one contact point (ground-reaction group `block`) and a vertical GRF record.
    std::fs::write(dir.join("models/block.toml"), BLOCK_MODEL).unwrap();
    std::fs::write(
        dir.join("grf.csv"),
        "time,ground_force_block_vy\n0,49\n0.6,49\n",
    )
    .unwrap();
    std::fs::write(dir.join("nan.csv"), "time,q\n0,0\n0.3,nan\n0.6,1\n").unwrap();
}

fn check(dir: &Path, text: &str) -> (i32, String) {
    std::fs::write(dir.join("bad.toml"), text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hilltop"))
        .args(["check", "bad.toml"])
        .current_dir(dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    (
        out.status.code().unwrap_or(-1),
        err.lines().next().unwrap_or("").to_string(),
    )
}

fn with(extra: &str) -> String {
    format!("{BASE}{extra}")
}

#[test]
fn base_problem_is_valid() {
    let dir = tempfile::tempdir().unwrap();
    fixture(dir.path());
    let (code, err) = check(dir.path(), BASE);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn bad_inputs_have_exact_messages_and_exit_code_3() {
    let dir = tempfile::tempdir().unwrap();
    fixture(dir.path());
    let cases: Vec<(&str, String, &str)> = vec![
        // ---- malformed TOML
        (
            "unclosed inline table",
            "model = { file = \"models/pendulum.toml\"\n".into(),
            "error: bad.toml:1:40: unclosed inline table, expected `}`",
        ),
        (
            "missing equals sign",
            BASE.replace("duration = 0.6", "duration 0.6"),
            "error: bad.toml:7:10: key with no value, expected `=`",
        ),
        (
            "duplicate key",
            BASE.replace("duration = 0.6", "duration = 0.6\nduration = 0.7"),
            "error: bad.toml:8:1: duplicate key `duration`: each key may be set once",
        ),
        (
            "empty file",
            String::new(),
            "error: bad.toml:1:1: missing required key `model`",
        ),
        // ---- wrong types
        (
            "string duration",
            BASE.replace("duration = 0.6", "duration = \"long\""),
            "error: bad.toml:7:12: `phase[0].duration`: expected a duration in seconds or a table `{ min = .., max = .., guess = .. }`, found string \"long\"",
        ),
        (
            "fractional intervals",
            BASE.replace("intervals = 10", "intervals = 2.5"),
            "error: bad.toml:5:13: `transcription.intervals`: expected an integer, found floating point `2.5`",
        ),
        (
            "bounds not an array",
            BASE.replace("q = [-0.5, 1.5]", "q = \"wide\""),
            "error: bad.toml:9:5: `phase[0].bounds.q`: expected `[lower, upper]` (2 numbers), found string \"wide\"",
        ),
        (
            "three-number range",
            BASE.replace("q = [-0.5, 1.5]", "q = [-0.5, 0.0, 1.5]"),
            "error: bad.toml:9:5: `phase[0].bounds.q`: expected `[lower, upper]` (2 numbers), found 3 numbers",
        ),
        (
            "string weight",
            with("weight = \"high\"\n"),
            "error: bad.toml:14:10: `goal[0].weight`: expected a number, found string \"high\"",
        ),
        // ---- unknown keys and values
        (
            "unknown top-level key",
            with("[solverr]\ntol = 1e-6\n"),
            "error: bad.toml:14:2: `solverr`: unknown key `solverr`; did you mean `solver`? (expected one of: `name`, `description`, `model`, `transcription`, `phase`, `goal`, `constraint`, `guess`, `solver`, `stage`, `output`, `resimulation`)",
        ),
        (
            "unknown phase key",
            BASE.replace("duration = 0.6", "duratoin = 0.6"),
            "error: bad.toml:7:1: `phase[0].duratoin`: unknown key `duratoin`; did you mean `duration`? (expected one of: `name`, `duration`, `bounds`, `start`, `end`, `equilibrium`, `periodic`, `link`)",
        ),
        (
            "unknown solver key",
            with("[solver]\nmax_iterations = 3\n"),
            "error: bad.toml:15:1: `solver.max_iterations`: unknown key `max_iterations`; did you mean `max_iter`? (expected one of: `tol`, `constr_viol_tol`, `acceptable_tol`, `acceptable_constr_viol_tol`, `acceptable_iter`, `max_iter`, `time_limit`, `hessian`, `scaling`, `scaling_max_gradient`, `scaling_min_factor`, `infinity`, `eigenvalue_floor`, `augmentation_init`, `augmentation_max`, `exact_hessian_tol`, `regularization_init`, `regularization_min`, `regularization_max`, `regularization_increase`, `regularization_decrease`, `bfgs_max_variables`, `armijo`, `backtrack`, `min_step`, `second_order_correction`, `max_soc`, `restoration_max_iter`, `qp_max_iter`, `qp_tol`, `qp_adaptive_tol`, `qp_active_set`, `qp_linear_solver`)",
        ),
        (
            "unknown scheme",
            BASE.replace("intervals = 10", "intervals = 10\nscheme = \"trapezoid\""),
            "error: bad.toml:6:10: `transcription.scheme`: unknown value `trapezoid`; did you mean `trapezoidal`? (expected one of: `backward_euler`, `midpoint`, `trapezoidal`)",
        ),
        (
            "unknown goal type",
            BASE.replace("type = \"effort\"", "type = \"efort\""),
            "error: bad.toml:13:8: `goal[0].type`: unknown value `efort`; did you mean `effort`? (expected one of: `effort`, `track_states`, `track_torque`, `track_grf`, `metabolic_energy`, `final_time`)",
        ),
        (
            "key not used by the goal type",
            with("file = \"short.csv\"\n"),
            "error: bad.toml:14:1: `goal[0].file`: key `file` does not apply to goals of type `effort` (they take: type, name, weight, phase, controls, weights)",
        ),
        // ---- invalid values
        (
            "no mesh intervals",
            BASE.replace("intervals = 10", "intervals = 0"),
            "error: bad.toml:5:13: `transcription.intervals`: expected at least 1 mesh interval (N >= 1), found 0",
        ),
        (
            "negative duration",
            BASE.replace("duration = 0.6", "duration = -1"),
            "error: bad.toml:7:12: `phase[0].duration`: expected a duration > 0 s, found -1",
        ),
        (
            "NaN start value",
            BASE.replace("q = 0.0", "q = nan"),
            "error: bad.toml:11:5: `phase[0].start.q`: expected a finite value, found NaN",
        ),
        (
            "non-positive optimal fiber length",
            with("[model.muscles.muscle1]\nl_opt = -0.1\n"),
            "error: bad.toml:15:9: `model.muscles.muscle1.l_opt`: `l_opt` = -0.1: expected a finite number > 0",
        ),
        (
            "negative tolerance",
            with("[solver]\ntol = -1\n"),
            "error: bad.toml:15:7: `solver.tol`: expected a finite number > 0, found -1",
        ),
        (
            "negative goal weight",
            with("weight = -2\n"),
            "error: bad.toml:14:10: `goal[0].weight`: expected a finite weight >= 0, found -2",
        ),
        (
            "unknown library muscle",
            with("[model.muscles.muscle1]\nlibrary = \"soleos\"\n"),
            "error: bad.toml:15:11: `model.muscles.muscle1.library`: unknown library muscle `soleos`; did you mean `ward2009/soleus`? (`hilltop curves --list-muscles` lists the 70 entries)",
        ),
        (
            "massless model",
            BASE.replace("models/pendulum.toml", "models/massless.toml"),
            "error: bad.toml:3:8: `model.file`: model file `models/massless.toml`: mass matrix at the default pose: found singular: coordinate(s) `q` move no mass or inertia, expected positive definite (every coordinate moves a body with mass > 0 or inertia > 0)",
        ),
        // ---- missing files
        (
            "missing model file",
            BASE.replace("models/pendulum.toml", "models/pendulm.toml"),
            "error: bad.toml:3:8: `model.file`: cannot read model file `models/pendulm.toml`: no such file",
        ),
        (
            "missing data file",
            with("[[goal]]\ntype = \"track_states\"\nfile = \"nope.sto\"\n"),
            "error: bad.toml:16:8: `goal[1].file`: cannot read data file `nope.sto`: no such file",
        ),
        (
            "missing guess file",
            with("[guess]\ntype = \"file\"\nfile = \"old/solution.sto\"\n"),
            "error: bad.toml:16:8: `guess.file`: cannot read guess file `old/solution.sto`: no such file",
        ),
        // ---- inconsistent bounds and names
        (
            "lower above upper",
            BASE.replace("q = [-0.5, 1.5]", "q = [1.5, -0.5]"),
            "error: bad.toml:9:5: `phase[0].bounds.q`: lower bound 1.5 is above upper bound -0.5",
        ),
        (
            "start outside bounds",
            BASE.replace("q = 0.0", "q = 2.0"),
            "error: bad.toml:11:5: `phase[0].start.q`: start value 2 of `q` lies outside its bounds [-0.5, 1.5]",
        ),
        (
            "free duration min above max",
            BASE.replace("duration = 0.6", "duration = { min = 0.8, max = 0.4 }"),
            "error: bad.toml:7:20: `phase[0].duration.min`: minimum duration 0.8 s is above the maximum 0.4 s",
        ),
        (
            "unknown coordinate",
            BASE.replace("q = [-0.5, 1.5]", "qq = [-0.5, 1.5]"),
            "error: bad.toml:9:1: `phase[0].bounds.qq`: unknown variable `qq`; did you mean `q`? (states: q, q_dot, muscle1_a, muscle2_a, muscle1_l, muscle2_l; controls: muscle1_e, muscle2_e)",
        ),
        (
            "unknown muscle",
            with("[model.muscles.musle1]\nl_opt = 0.1\n"),
            "error: bad.toml:14:16: `model.muscles.musle1`: unknown muscle `musle1`; did you mean `muscle1`? (muscles of the model: muscle1, muscle2)",
        ),
        (
            "periodicity lists of different length",
            with("[[phase.periodic]]\nend = [\"q\", \"q_dot\"]\nstart = [\"q\"]\n"),
            "error: bad.toml:16:9: `phase[0].periodic[0].start`: `end` lists 2 states and `start` 1; expected lists of equal length (entry k of `end` pairs with entry k of `start`)",
        ),
        (
            "tracking data too short",
            with("[[goal]]\ntype = \"track_states\"\nfile = \"short.csv\"\n"),
            "error: bad.toml:16:8: `goal[1].file`: data file `short.csv` covers t = [0, 0.3] s; phase `p` needs [0, 0.6] s (times are measured from the phase start)",
        ),
        (
            "NaN in a data file",
            with("[[goal]]\ntype = \"track_states\"\nfile = \"nan.csv\"\n"),
            "error: nan.csv:3:1: column `q` is NaN; expected finite numbers",
        ),
        // ---- name patterns scoped by kind (issue 13, finding 5)
        (
            "pattern across kinds",
            BASE.replace(
                "q = [-0.5, 1.5]",
                "q = [-0.5, 1.5]\n\"muscle1_*\" = [0.0, 1.0]",
            ),
            "error: bad.toml:10:1: `phase[0].bounds.\"muscle1_*\"`: pattern `muscle1_*` matches variables of 3 kinds: activations muscle1_a; fiber lengths muscle1_l; excitations muscle1_e; write `activation:muscle1_*` or `fiber:muscle1_*` or `excitation:muscle1_*` for one kind (or `any:muscle1_*` for all of them)",
        ),
        (
            "unknown kind prefix",
            BASE.replace(
                "q = [-0.5, 1.5]",
                "q = [-0.5, 1.5]\n\"fibre:*_l\" = [0.3, 1.7]",
            ),
            "error: bad.toml:10:1: `phase[0].bounds.\"fibre:*_l\"`: unknown kind `fibre` in `fibre:*_l`; expected `<kind>:<pattern>` with kind one of `coordinate`, `speed`, `activation`, `fiber`, `excitation`, `actuator`, `parameter`, or `any`",
        ),
        (
            "scoped pattern of the wrong kind",
            BASE.replace(
                "q = [-0.5, 1.5]",
                "q = [-0.5, 1.5]\n\"speed:*_a\" = [0.0, 1.0]",
            ),
            "error: bad.toml:10:1: `phase[0].bounds.\"speed:*_a\"`: pattern `speed:*_a` matches no variable of kind `speed` (speeds: q_dot)",
        ),
        (
            "scoped name of the wrong kind",
            BASE.replace("q = 0.0", "\"coordinate:q_dot\" = 0.0"),
            "error: bad.toml:11:1: `phase[0].start.\"coordinate:q_dot\"`: `q_dot` is not a state of kind `coordinate` (coordinates: q)",
        ),
        // ---- linked phases (issue 13, finding 6)
        (
            "link on the first phase",
            BASE.replace("duration = 0.6", "duration = 0.6\nlink = \"states\""),
            "error: bad.toml:8:8: `phase[0].link`: the first phase has no previous phase to link to; `link` applies from the second `[[phase]]` on (the link of phase k ties its start to the end of phase k - 1)",
        ),
        (
            "unknown link",
            with("[[phase]]\nname = \"b\"\nduration = 0.2\nlink = \"continuous\"\n"),
            "error: bad.toml:17:8: `phase[1].link`: expected `\"states\"` (every state continuous, the default), `\"none\"` (unlinked) or `{ swap = [\"l\", \"r\"] }` (continuous with the two name segments exchanged), found `\"continuous\"`",
        ),
        (
            "swap of one segment",
            with("[[phase]]\nname = \"b\"\nduration = 0.2\nlink = { swap = [\"l\"] }\n"),
            "error: bad.toml:17:17: `phase[1].link.swap`: expected `swap = [\"<a>\", \"<b>\"]`: two different name segments without `_` (e.g. `[\"l\", \"r\"]` swaps `hip_flexion_l` and `hip_flexion_r`)",
        ),
        (
            "swap to a missing state",
            with("[[phase]]\nname = \"b\"\nduration = 0.2\nlink = { swap = [\"q\", \"x\"] }\n"),
            "error: bad.toml:17:17: `phase[1].link.swap`: state `q` maps to `x`, which is not a state (states: q, q_dot, muscle1_a, muscle2_a, muscle1_l, muscle2_l)",
        ),
        // ---- conflicting units and non-positive model values (issue 13, finding 7)
        (
            "degrees conflict with the storage header",
            with("[[goal]]\ntype = \"track_states\"\nfile = \"degrees.sto\"\ndegrees = false\n"),
            "error: bad.toml:17:11: `goal[1].degrees`: `degrees = false` conflicts with `inDegrees=yes` in the header of data file `degrees.sto`; expected them to agree (leave out `degrees` to use the header)",
        ),
        (
            "negative mass in the model file",
            BASE.replace("models/pendulum.toml", "models/negative_mass.toml"),
            "error: models/negative_mass.toml:13:8: `body[0].mass`: body `segment`: mass [kg]: found -1, expected >= 0",
        ),
        (
            "zero optimal fiber length in the model file",
            BASE.replace("models/pendulum.toml", "models/no_fiber.toml"),
            "error: models/no_fiber.toml:33:9: `muscle[0].l_opt`: muscle `muscle1`: l_opt [m]: found 0, expected > 0",
        ),
        (
            "a coordinate's opensim_path not of the form /jointset/<joint>/<coordinate>",
            BASE.replace("models/pendulum.toml", "models/bad_path.toml"),
            "error: models/bad_path.toml:26:16: `joint[0].coordinate[0].opensim_path`: coordinate `q`: opensim_path: found `/hinge/q`, expected an OpenSim coordinate path `/jointset/<joint>/<coordinate>` (names without spaces)",
        ),
        (
            "a polynomial path term with more exponents than coordinates",
            BASE.replace("models/pendulum.toml", "models/bad_poly.toml"),
            "error: models/bad_poly.toml:39:1: `muscle[0].path`: muscle `muscle1`: polynomial term 0 exponents: found 2 exponents, expected one per coordinate (1)",
        ),
        (
            "zero activation time constant in the model file",
            BASE.replace("models/pendulum.toml", "models/no_tau.toml"),
            "error: models/no_tau.toml:38:11: `muscle[0].tau_act`: muscle `muscle1`: tau_act [s]: found 0, expected > 0",
        ),
        (
            "re-simulation threshold zero",
            with("[resimulation]\nmax_coordinate_error = 0.0\n"),
            "error: bad.toml:15:24: `resimulation.max_coordinate_error`: expected a finite threshold > 0, found 0",
        ),
        (
            "re-simulation threshold NaN",
            with("[resimulation]\nmax_fiber_length_error = nan\n"),
            "error: bad.toml:15:26: `resimulation.max_fiber_length_error`: expected a finite threshold > 0, found NaN",
        ),
        (
            "unknown re-simulation key",
            with("[resimulation]\nmax_angle_error = 0.1\n"),
            "error: bad.toml:15:1: `resimulation.max_angle_error`: unknown key `max_angle_error`; did you mean `max_speed_error`? (expected one of: `max_coordinate_error`, `max_speed_error`, `max_activation_error`, `max_fiber_length_error`)",
        ),
        (
            "no model",
            BASE.replace("[model]\nfile = \"models/pendulum.toml\"\n", ""),
            "error: bad.toml:1:1: missing required key `model`",
        ),
        // ---- ground reaction forces
        (
            "GRF tracking without contacts",
            with("[[goal]]\ntype = \"track_grf\"\nfile = \"grf.csv\"\n"),
            "error: bad.toml:14:1: `goal[1]`: goals of type `track_grf` need a model with contact spheres; model `pendulum` has none",
        ),
        (
            "GRF tracking file missing",
            format!("{BLOCK}[[goal]]\ntype = \"track_grf\"\nfile = \"nope.sto\"\n"),
            "error: bad.toml:12:8: `goal[1].file`: cannot read data file `nope.sto`: no such file",
        ),
        (
            "GRF tracking unknown column",
            format!(
                "{BLOCK}[[goal]]\ntype = \"track_grf\"\nfile = \"grf.csv\"\ncolumns = [\"ground_force_r_vy\"]\n"
            ),
            "error: bad.toml:13:12: `goal[1].columns[0]`: unknown ground-reaction force column `ground_force_r_vy`; did you mean `ground_force_block_vy`? (ground-reaction force columns: ground_force_block_vx, ground_force_block_vy)",
        ),
        (
            "GRF tracking a centre-of-pressure column",
            format!(
                "{BLOCK}[[goal]]\ntype = \"track_grf\"\nfile = \"grf.csv\"\ncolumns = [\"ground_force_block_px\"]\n"
            ),
            "error: bad.toml:13:12: `goal[1].columns[0]`: `ground_force_block_px` is not a force column: `track_grf` tracks the forces `_vx` and `_vy` only (the centre of pressure is undefined while a foot is in the air)",
        ),
        (
            "GRF tracking column not in the file",
            format!(
                "{BLOCK}[[goal]]\ntype = \"track_grf\"\nfile = \"grf.csv\"\ncolumns = [\"ground_force_block_vx\"]\n"
            ),
            "error: bad.toml:13:11: `goal[1].columns`: data file `grf.csv` has no column `ground_force_block_vx` (columns: ground_force_block_vy)",
        ),
        (
            "GRF tracking file without GRF columns",
            format!("{BLOCK}[[goal]]\ntype = \"track_grf\"\nfile = \"short.csv\"\n"),
            "error: bad.toml:12:8: `goal[1].file`: no column of `short.csv` is a ground-reaction force of the model (columns: q; the model's: ground_force_block_vx, ground_force_block_vy)",
        ),
        (
            "GRF reference without contacts",
            with("[output]\ngrf_reference = \"grf.csv\"\n"),
            "error: bad.toml:15:17: `output.grf_reference`: `grf_reference` needs a model with contact spheres; model `pendulum` has none",
        ),
        (
            "GRF reference file missing",
            format!("{BLOCK}[output]\ngrf_reference = \"nope.sto\"\n"),
            "error: bad.toml:11:17: `output.grf_reference`: cannot read data file `nope.sto`: no such file",
        ),
        (
            "GRF reference without GRF columns",
            format!("{BLOCK}[output]\ngrf_reference = \"short.csv\"\n"),
            "error: bad.toml:11:17: `output.grf_reference`: no column of `short.csv` is a ground-reaction column of the model (columns: q; the model's: ground_force_block_vx, ground_force_block_vy, ground_force_block_vz, ground_force_block_px, ground_force_block_py, ground_force_block_pz, ground_torque_block_x, ground_torque_block_y, ground_torque_block_z)",
        ),
        (
            "unknown output key",
            format!("{BLOCK}[output]\ngrf = \"grf.csv\"\n"),
            "error: bad.toml:11:1: `output.grf`: unknown key `grf`; did you mean `grf_reference`? (expected one of: `grf_reference`)",
        ),
    ];
    assert!(cases.len() >= 20);
    let mut failures = Vec::new();
    for (what, text, expected) in &cases {
        let (code, first) = check(dir.path(), text);
        if code != 3 || first != *expected {
            failures.push(format!(
                "{what}: exit {code}\n    got:      {first}\n    expected: {expected}"
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases differ:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
