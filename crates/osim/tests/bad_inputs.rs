//! Bad `.osim` inputs get a clear error naming the element (path) and its line; nothing
//! panics. Each case edits the arm26 source (or a small inline file) and checks the message.

use std::path::Path;

use hilltop_osim::{ImportSettings, OsimError, import};

fn arm26() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../problems/data/arm26/arm26.osim");
    std::fs::read_to_string(p).unwrap()
}

/// 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> u32 {
    let i = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle} not in text"));
    text[..i].matches('\n').count() as u32 + 1
}

fn replace_once(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1)
}

fn error_of(text: &str, settings: &ImportSettings) -> String {
    match import(text, "bad.osim", settings) {
        Ok(_) => panic!("imported a bad file"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_inputs_give_element_and_line() {
    let good = arm26();
    let d = ImportSettings::default();
    // (case, text, settings, expected fragments)
    let mut cases: Vec<(&str, String, ImportSettings, Vec<String>)> = Vec::new();
    cases.push((
        "not XML",
        "this is not a model\n".into(),
        d.clone(),
        vec!["not an XML file".into(), "line 1".into()],
    ));
    let cut = &good[..good.len() / 2];
    cases.push((
        "truncated XML",
        cut.to_string(),
        d.clone(),
        vec!["not an XML file".into()],
    ));
    cases.push((
        "XML but not OpenSim",
        "<?xml version=\"1.0\"?>\n<svg><g/></svg>\n".into(),
        d.clone(),
        vec![
            "not an OpenSim 4.x model".into(),
            "<svg>".into(),
            "line 2".into(),
        ],
    ));
    cases.push((
        "OpenSim 3.x document",
        replace_once(&good, "Version=\"40000\"", "Version=\"30000\""),
        d.clone(),
        vec!["Version 30000".into(), "OpenSim 4".into()],
    ));
    cases.push((
        "no Model element",
        "<OpenSimDocument Version=\"40000\">\n  <Nothing/>\n</OpenSimDocument>\n".into(),
        d.clone(),
        vec!["has no <Model>".into()],
    ));
    let t = replace_once(
        &good,
        "<mass>1.8645719999999999</mass>",
        "<mass>heavy</mass>",
    );
    let line = line_of(&t, "<mass>heavy");
    cases.push((
        "non-numeric mass",
        t,
        d.clone(),
        vec![
            "Body[r_humerus]/mass".into(),
            format!("line {line}"),
            "`heavy` is not a list of finite numbers".into(),
        ],
    ));
    let t = replace_once(
        &good,
        "<socket_parent_frame>/bodyset/base</socket_parent_frame>",
        "<socket_parent_frame>/bodyset/scapula</socket_parent_frame>",
    );
    let line = line_of(&t, "/bodyset/scapula");
    cases.push((
        "path point on a missing body",
        t,
        d.clone(),
        vec![
            "PathPoint[TRIlong-P1]/socket_parent_frame".into(),
            format!("line {line}"),
            "`/bodyset/scapula` names no body".into(),
        ],
    ));
    let t = replace_once(
        &good,
        "<socket_parent>/bodyset/base</socket_parent>",
        "<socket_parent>/bodyset/nowhere</socket_parent>",
    );
    let line = line_of(&t, "/bodyset/nowhere");
    cases.push((
        "joint frame on a missing body",
        t,
        d.clone(),
        vec![
            "socket_parent".into(),
            format!("line {line}"),
            "`/bodyset/nowhere` names no body".into(),
        ],
    ));
    let t = replace_once(
        &good,
        "<CustomJoint name=\"r_elbow\">",
        "<BallJoint name=\"r_elbow\">",
    );
    let t = replace_once(
        &t,
        "</CustomJoint>\n\t\t\t</objects>",
        "</BallJoint>\n\t\t\t</objects>",
    );
    let line = line_of(&t, "<BallJoint");
    cases.push((
        "unsupported joint type",
        t,
        d.clone(),
        vec![
            "BallJoint[r_elbow]".into(),
            format!("line {line}"),
            "joint type BallJoint is not supported".into(),
        ],
    ));
    let t = replace_once(
        &good,
        "<wrap_object>TRI</wrap_object>",
        "<wrap_object>TRIX</wrap_object>",
    );
    let line = line_of(&t, "<wrap_object>TRIX");
    cases.push((
        "missing wrap object",
        t,
        d.clone(),
        vec![
            "PathWrap[TRIlong-wrap-cylinder1]".into(),
            format!("line {line}"),
            "`TRIX` names no wrap object".into(),
        ],
    ));
    let t = replace_once(
        &good,
        "<range>0 2.2689280300000001</range>",
        "<range>2.3 0</range>",
    );
    let line = line_of(&t, "<range>2.3 0");
    cases.push((
        "inverted coordinate range",
        t,
        d.clone(),
        vec![
            "Coordinate[r_elbow_flex]/range".into(),
            format!("line {line}"),
            "a range min <= max".into(),
        ],
    ));
    let t = replace_once(
        &good,
        "<coordinates>r_elbow_flex</coordinates>",
        "<coordinates>r_elbow_flexx</coordinates>",
    );
    let line = line_of(&t, "r_elbow_flexx");
    cases.push((
        "transform axis names a missing coordinate",
        t,
        d.clone(),
        vec![
            "TransformAxis[rotation1]/coordinates".into(),
            format!("line {line}"),
            "`r_elbow_flexx` names no coordinate".into(),
        ],
    ));
    let t = replace_once(
        &good,
        "<max_isometric_force>798.51999999999998</max_isometric_force>",
        "<max_isometric_force>-5</max_isometric_force>",
    );
    let line = line_of(&t, "<max_isometric_force>-5");
    cases.push((
        "negative muscle force",
        t,
        d.clone(),
        vec![
            "Thelen2003Muscle[TRIlong]/max_isometric_force".into(),
            format!("line {line}"),
            "a positive max_isometric_force".into(),
        ],
    ));
    // A muscle with a single path point.
    let start = good.find("<PathPoint name=\"TRIlat-P2\">").unwrap();
    let end = good[start..]
        .find("<PathPointSet>")
        .map(|_| ())
        .and(good[start..].find("</PathPointSet>"))
        .unwrap()
        + start;
    let mut t = good.clone();
    let p1 = good.find("<PathPoint name=\"TRIlat-P1\">").unwrap();
    let p1_end = good[p1..].find("</PathPoint>").unwrap() + p1 + "</PathPoint>".len();
    t.replace_range(p1_end..end, "\n\t\t\t\t\t\t\t</objects>\n\t\t\t\t\t\t\t");
    cases.push((
        "muscle with one path point",
        t.replace(
            "\t\t\t\t\t\t\t</objects>\n\t\t\t\t\t\t\t</objects>",
            "\t\t\t\t\t\t\t</objects>",
        ),
        d.clone(),
        vec![
            "TRIlat".into(),
            "path points of muscle `TRIlat` (found 1, need 2)".into(),
        ],
    ));
    let t = replace_once(
        &good,
        "<gravity>0 -9.8065999999999995 0</gravity>",
        "<gravity>0 -9.81</gravity>",
    );
    let line = line_of(&t, "<gravity>0 -9.81<");
    cases.push((
        "gravity with two components",
        t,
        d.clone(),
        vec![
            "Model[arm26]/gravity".into(),
            format!("line {line}"),
            "3 number(s)".into(),
        ],
    ));
    // Settings errors.
    cases.push((
        "keep names a missing coordinate",
        good.clone(),
        ImportSettings {
            keep: Some(vec!["r_wrist".into()]),
            ..Default::default()
        },
        vec!["keep: no coordinate `r_wrist`".into()],
    ));
    cases.push((
        "strict import with warnings",
        good.clone(),
        ImportSettings {
            strict: true,
            ..Default::default()
        },
        vec!["strict import".into(), "MarkerSet".into()],
    ));
    let mut failures = Vec::new();
    for (name, text, settings, expected) in &cases {
        let msg = error_of(text, settings);
        eprintln!("{name}:\n    {msg}");
        for e in expected {
            if !msg.contains(e.as_str()) {
                failures.push(format!("{name}: `{msg}` lacks `{e}`"));
            }
        }
    }
    assert!(cases.len() >= 10);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn error_variants_are_specific() {
    let e = import("<a>", "x", &ImportSettings::default()).unwrap_err();
    assert!(matches!(e, OsimError::NotXml { line: 1, .. }), "{e:?}");
    let e = import("<a/>", "x", &ImportSettings::default()).unwrap_err();
    assert!(matches!(e, OsimError::NotAModel(_)), "{e:?}");
    let bad = ImportSettings {
        via_tolerance: -1.0,
        ..Default::default()
    };
    assert!(matches!(bad.validate(), Err(OsimError::Settings(_))));
}

/// A 3D model without `keep` or `plane` is refused with the way out named.
#[test]
fn three_d_model_needs_keep_or_plane() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../problems/data/gait2392/gait2392_millard2012muscle.osim");
    let text = std::fs::read_to_string(p).unwrap();
    let msg = error_of(&text, &ImportSettings::default());
    eprintln!("{msg}");
    assert!(
        msg.contains("--keep") && msg.contains("--plane sagittal") && msg.contains("pelvis_list"),
        "{msg}"
    );
}
