//! Bad fit files and bad data files give errors naming the file, the line and what was
//! expected (references: the files written here, whose defects are known by construction).

use std::path::Path;

use hilltop_fit as fit;
use hilltop_problem::Diagnostic;

const HEAD: &str = r#"
[[muscle]]
name = "m"
library = "gait10dof18musc/soleus_r"
moment_arm = [0.05]

[parameters.f_max]
lower = 1000.0
upper = 10000.0
"#;

fn trial(file: &str, extra: &str) -> String {
    format!(
        "{HEAD}\n[[trial]]\nname = \"t\"\nfile = \"{file}\"\nkind = \"isometric\"\n\
         angle_column = \"angle_deg\"\nangle_unit = \"deg\"\n{extra}\n"
    )
}

fn run(dir: &Path, text: &str) -> Diagnostic {
    match fit::from_text(text, "fit.toml", "fit", dir) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(d) => d,
    }
}

fn write(dir: &Path, name: &str, body: &str) {
    std::fs::write(dir.join(name), body).unwrap();
}

#[test]
fn bad_data_files_name_file_line_and_expectation() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    write(
        dir,
        "ok.csv",
        "time,angle_deg,torque\n0,10,1\n0.1,10,2\n0.2,10,3\n",
    );
    // the good file loads
    fit::from_text(&trial("ok.csv", ""), "fit.toml", "fit", dir).unwrap();

    // missing column
    write(
        dir,
        "nocol.csv",
        "time,angle_deg,moment\n0,10,1\n0.1,10,2\n",
    );
    let e = run(dir, &trial("nocol.csv", ""));
    assert!(e.file.ends_with("nocol.csv"), "{e}");
    assert!(
        e.message.contains("missing column `torque`")
            && e.message
                .contains("the file's columns are: time, angle_deg, moment"),
        "{e}"
    );

    // non-monotonic time: the row on line 4 goes back
    write(
        dir,
        "back.csv",
        "time,angle_deg,torque\n0,10,1\n0.1,10,2\n0.05,10,3\n",
    );
    let e = run(dir, &trial("back.csv", ""));
    assert_eq!((e.line, e.file.ends_with("back.csv")), (4, true), "{e}");
    assert!(
        e.message.contains("time `time` = 0.05 s does not increase")
            && e.message.contains("expected strictly increasing times"),
        "{e}"
    );

    // NaN on line 3 (and an empty field on line 4 in another file)
    write(
        dir,
        "nan.csv",
        "time,angle_deg,torque\n0,10,1\n0.1,10,NaN\n",
    );
    let e = run(dir, &trial("nan.csv", ""));
    assert_eq!(e.line, 3, "{e}");
    assert!(
        e.message
            .contains("column `torque`: `NaN` is NaN; expected a finite number"),
        "{e}"
    );
    assert_eq!(e.source_line.as_deref(), Some("0.1,10,NaN"));
    write(
        dir,
        "empty.csv",
        "time,angle_deg,torque\n0,10,1\n0.1,10,2\n0.2,,3\n",
    );
    let e = run(dir, &trial("empty.csv", ""));
    assert_eq!(e.line, 4, "{e}");
    assert!(e.message.contains("column `angle_deg`: empty field"), "{e}");

    // mismatched units: a column labelled in degrees declared as radians
    let e = run(
        dir,
        &trial("ok.csv", "").replace("angle_unit = \"deg\"", "angle_unit = \"rad\""),
    );
    assert!(
        e.message.contains(
            "mismatched units: column `angle_deg` is labelled in deg but trial `t` says \
             angle_unit = \"rad\""
        ),
        "{e}"
    );
    // ... and degrees in an unlabelled column declared as radians (line of the first bad row)
    write(dir, "a.csv", "time,angle,torque\n0,0.1,1\n0.1,95,2\n");
    let text = trial("a.csv", "")
        .replace("angle_column = \"angle_deg\"", "angle_column = \"angle\"")
        .replace("angle_unit = \"deg\"", "angle_unit = \"rad\"");
    let e = run(dir, &text);
    assert_eq!(e.line, 3, "{e}");
    assert!(
        e.message
            .contains("angle 95 with angle_unit = \"rad\" is more than a full turn"),
        "{e}"
    );
    // torque labelled in N mm declared N m
    write(
        dir,
        "nmm.csv",
        "time,angle_deg,torque_Nmm\n0,10,1\n0.1,10,2\n",
    );
    let e = run(dir, &trial("nmm.csv", "torque_column = \"torque_Nmm\""));
    assert!(
        e.message.contains(
            "mismatched units: column `torque_Nmm` is labelled in N mm but trial `t` says \
             torque_unit = \"N m\""
        ),
        "{e}"
    );
    // missing file
    let e = run(dir, &trial("nope.csv", ""));
    assert!(
        e.message
            .contains("cannot read the data file: no such file"),
        "{e}"
    );
    // header row missing
    write(dir, "nohead.csv", "0,10,1\n0.1,10,2\n");
    let e = run(dir, &trial("nohead.csv", ""));
    assert_eq!(e.line, 1, "{e}");
    assert!(
        e.message.contains("expected a header row of column names"),
        "{e}"
    );
    // an isometric trial whose angle moves
    write(
        dir,
        "moves.csv",
        "time,angle_deg,torque\n0,10,1\n0.1,30,2\n",
    );
    let e = run(dir, &trial("moves.csv", ""));
    assert!(
        e.message
            .contains("is isometric but its angle varies by 20.0 deg"),
        "{e}"
    );
}

#[test]
fn bad_fit_files_name_line_column_and_field() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    write(
        dir,
        "ok.csv",
        "time,angle_deg,torque\n0,10,1\n0.1,10,2\n0.2,10,3\n",
    );
    let good = trial("ok.csv", "");
    // unknown key, with a suggestion, at its line
    let e = run(dir, &good.replace("kind = ", "knd = \"x\"\nkind = "));
    assert_eq!(e.field, "trial[0].knd", "{e}");
    assert!(e.line > 0 && e.message.contains("unknown key `knd`"), "{e}");
    // unknown fittable parameter
    let e = run(
        dir,
        &good.replace("[parameters.f_max]", "[parameters.f_maxx]"),
    );
    assert!(
        e.message
            .contains("`f_maxx` is not a fittable parameter (did you mean `f_max`?)"),
        "{e}"
    );
    assert_eq!(e.line, 7, "{e}");
    // bounds that exclude the library's value
    let e = run(dir, &good.replace("lower = 1000.0", "lower = 6000.0"));
    assert!(
        e.message
            .contains("starting value 5137 lies outside the bounds [6000, 10000]"),
        "{e}"
    );
    // bad enum value
    let e = run(
        dir,
        &good.replace("kind = \"isometric\"", "kind = \"isometrik\""),
    );
    assert_eq!(e.field, "trial[0].kind", "{e}");
    // window outside the data
    let e = run(dir, &trial("ok.csv", "window = [0.0, 5.0]"));
    assert_eq!(e.field, "trial[0].window", "{e}");
    assert!(
        e.message
            .contains("inside the data's time range [0, 0.2] s"),
        "{e}"
    );
    // several muscles need qualified names
    let two = good.replace(
        "[parameters.f_max]",
        "[[muscle]]\nname = \"n\"\nmoment_arm = [0.04]\n\n[parameters.f_max]",
    );
    let e = run(dir, &two);
    assert!(e.message.contains("expected `<muscle>.f_max`"), "{e}");
    // and the CLI exits with code 3 (invalid input)
    let f = dir.join("bad.toml");
    std::fs::write(&f, good.replace("kind = ", "knd = \"x\"\nkind = ")).unwrap();
    let out = assert_cmd::Command::cargo_bin("hilltop")
        .unwrap()
        .args(["fit", f.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml:") && err.contains("unknown key `knd`"),
        "{err}"
    );
}
