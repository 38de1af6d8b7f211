//! Trial data: reading CSV or .sto files, checking them (columns, monotonic time, finite values,
//! units) with errors naming the file, line and what was expected, windowing and resampling
//! onto the collocation mesh.

use std::path::Path;

use hilltop_problem::Diagnostic;

use super::schema::{AngleUnit, TrialKind, TrialSpec};

/// A data table as read: labels, columns and the 1-based line of every row.
#[derive(Clone, Debug, PartialEq)]
pub struct RawTable {
    /// Column labels as written.
    pub labels: Vec<String>,
    /// Columns (one value per row).
    pub columns: Vec<Vec<f64>>,
    /// Line of each row in the file.
    pub lines: Vec<usize>,
    /// `.sto` header `inDegrees` (None for CSV).
    pub in_degrees: Option<bool>,
}

fn at_line(file: &str, text: &str, line: usize, message: String) -> Diagnostic {
    let mut d = Diagnostic::file(file, message);
    if line > 0 {
        d.line = line;
        d.column = 1;
        d.source_line = text.lines().nth(line - 1).map(|l| l.trim_end().to_string());
    }
    d
}

/// Reads a CSV (header row of labels; `#` comment lines and blank lines skipped) or an OpenSim
/// .sto/.mot file. Every value must be a finite number; NaN, Inf and empty fields are errors
/// with their line and column name.
pub fn read_table(path: &Path, file: &str) -> Result<RawTable, Diagnostic> {
    // named as the fit file wrote it (`file`), not by its resolved path
    let text = Diagnostic::read_text(path, "the data file").map_err(|mut d| {
        d.file = file.to_string();
        d
    })?;
    let is_csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if !is_csv {
        return read_sto(&text, file);
    }
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((hl, head)) = lines.next() else {
        return Err(Diagnostic::file(
            file,
            "empty file; expected a header row of column names (e.g. `time,angle,torque`)",
        ));
    };
    let labels: Vec<String> = head.split(',').map(|s| s.trim().to_string()).collect();
    if let Some(j) = labels
        .iter()
        .position(|l| l.parse::<f64>().is_ok() || l.is_empty())
    {
        return Err(at_line(
            file,
            &text,
            hl + 1,
            format!(
                "header field {} is `{}`; expected a header row of column names (e.g. \
                 `time,angle,torque`) before the numbers",
                j + 1,
                labels[j]
            ),
        ));
    }
    let mut columns = vec![Vec::new(); labels.len()];
    let mut row_lines = Vec::new();
    for (i, l) in lines {
        let toks: Vec<&str> = l.split(',').map(str::trim).collect();
        if toks.len() != labels.len() {
            return Err(at_line(
                file,
                &text,
                i + 1,
                format!(
                    "{} values, expected {} (one per column of the header on line {})",
                    toks.len(),
                    labels.len(),
                    hl + 1
                ),
            ));
        }
        for (j, tok) in toks.iter().enumerate() {
            let v = parse_value(tok).map_err(|m| {
                at_line(
                    file,
                    &text,
                    i + 1,
                    format!("column `{}`: {m}; expected a finite number", labels[j]),
                )
            })?;
            columns[j].push(v);
        }
        row_lines.push(i + 1);
    }
    if row_lines.is_empty() {
        return Err(Diagnostic::file(
            file,
            "no data rows after the header; expected at least 2 samples",
        ));
    }
    Ok(RawTable {
        labels,
        columns,
        lines: row_lines,
        in_degrees: None,
    })
}

fn parse_value(tok: &str) -> Result<f64, String> {
    if tok.is_empty() {
        return Err("empty field".into());
    }
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(format!("`{tok}` is {v}")),
        Err(_) => Err(format!("`{tok}` is not a number")),
    }
}

fn read_sto(text: &str, file: &str) -> Result<RawTable, Diagnostic> {
    let t = hilltop_problem::sto::parse_table(text, false)
        .map_err(|(line, msg)| at_line(file, text, line, msg))?;
    let lines = hilltop_problem::sto::data_line_numbers(text);
    let mut labels = vec!["time".to_string()];
    labels.extend(t.labels.iter().cloned());
    let mut columns = vec![t.time.clone()];
    columns.extend(t.columns.iter().cloned());
    Ok(RawTable {
        labels,
        columns,
        lines,
        in_degrees: Some(t.in_degrees),
    })
}

/// A trial's samples after checking: time [s] (data clock), joint angle `q` [rad] (after the
/// joint offset) and measured torque [N m], all at the file's rows inside the window.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples {
    /// Times [s], strictly increasing.
    pub time: Vec<f64>,
    /// Joint angle [rad].
    pub angle: Vec<f64>,
    /// Measured torque [N m].
    pub torque: Vec<f64>,
}

/// Labels that state a unit: `angle_deg`, `angle [rad]`, `torque_Nm`, ...
fn label_unit(label: &str) -> Option<&'static str> {
    let l = label.to_ascii_lowercase();
    let ends = |s: &str| {
        l.ends_with(&format!("_{s}"))
            || l.ends_with(&format!("[{s}]"))
            || l.ends_with(&format!("({s})"))
    };
    for (u, name) in [
        ("deg", "deg"),
        ("degrees", "deg"),
        ("rad", "rad"),
        ("radians", "rad"),
        ("nmm", "N mm"),
        ("n mm", "N mm"),
        ("nm", "N m"),
        ("n m", "N m"),
        ("n*m", "N m"),
    ] {
        if ends(u) {
            return Some(name);
        }
    }
    None
}

/// Checks the columns named by `spec` and converts them (angle to joint radians with the
/// joint offset, torque to N m).
pub fn samples(
    spec: &TrialSpec,
    table: &RawTable,
    file: &str,
    offset_deg: f64,
) -> Result<Samples, Diagnostic> {
    let col = |name: &str, key: &str| -> Result<usize, Diagnostic> {
        table.labels.iter().position(|l| l == name).ok_or_else(|| {
            Diagnostic::file(
                file,
                format!(
                    "missing column `{name}` (named by `{key}` of trial `{}`); the file's \
                     columns are: {}",
                    spec.name,
                    table.labels.join(", ")
                ),
            )
        })
    };
    let time_name = spec.time_column.as_deref().unwrap_or("time");
    let torque_name = spec.torque_column.as_deref().unwrap_or("torque");
    let ti = col(time_name, "time_column")?;
    let qi = col(torque_name, "torque_column")?;
    let time = &table.columns[ti];
    if time.len() < 2 {
        return Err(Diagnostic::file(
            file,
            "only one data row; expected at least 2 samples",
        ));
    }
    for k in 1..time.len() {
        if time[k] <= time[k - 1] {
            let mut d = Diagnostic::file(
                file,
                format!(
                    "time `{time_name}` = {} s does not increase (previous row: {} s); expected \
                     strictly increasing times",
                    time[k],
                    time[k - 1]
                ),
            );
            d.line = table.lines[k];
            d.column = 1;
            return Err(d);
        }
    }
    // torque unit
    let unit = spec.torque_unit.as_deref().unwrap_or("N m");
    let tscale = match unit.replace(['*', '.', '·'], " ").trim() {
        "N m" | "Nm" => 1.0,
        "N mm" | "Nmm" => 1e-3,
        _ => {
            return Err(Diagnostic::file(
                file,
                format!(
                    "trial `{}`: torque_unit = \"{unit}\"; expected \"N m\" or \"N mm\"",
                    spec.name
                ),
            ));
        }
    };
    let tunit = if tscale == 1.0 { "N m" } else { "N mm" };
    if let Some(u) = label_unit(torque_name)
        && (u == "N m" || u == "N mm")
        && u != tunit
    {
        return Err(Diagnostic::file(
            file,
            format!(
                "mismatched units: column `{torque_name}` is labelled in {u} but trial `{}` \
                 says torque_unit = \"{unit}\"; expected the two to agree",
                spec.name
            ),
        ));
    }
    let torque: Vec<f64> = table.columns[qi].iter().map(|v| v * tscale).collect();
    // angle
    let to_rad = spec.angle_unit.to_rad();
    let angle: Vec<f64> = match (&spec.angle_column, spec.angle) {
        (Some(_), Some(_)) => {
            return Err(Diagnostic::file(
                file,
                format!(
                    "trial `{}` gives both `angle_column` and `angle`; expected one",
                    spec.name
                ),
            ));
        }
        (None, None) => {
            return Err(Diagnostic::file(
                file,
                format!(
                    "trial `{}` has no angle: expected `angle_column` (or `angle` for an \
                     isometric trial)",
                    spec.name
                ),
            ));
        }
        (None, Some(a)) => {
            if spec.kind != TrialKind::Isometric {
                return Err(Diagnostic::file(
                    file,
                    format!(
                        "trial `{}`: a constant `angle` only makes sense for kind = \
                         \"isometric\"; expected `angle_column`",
                        spec.name
                    ),
                ));
            }
            vec![a; time.len()]
        }
        (Some(name), None) => {
            let ai = col(name, "angle_column")?;
            if let Some(u) = label_unit(name)
                && (u == "deg" || u == "rad")
                && u != spec.angle_unit.name()
            {
                return Err(Diagnostic::file(
                    file,
                    format!(
                        "mismatched units: column `{name}` is labelled in {u} but trial `{}` \
                         says angle_unit = \"{}\"; expected the two to agree",
                        spec.name,
                        spec.angle_unit.name()
                    ),
                ));
            }
            if let Some(deg) = table.in_degrees {
                let stated = if deg { "deg" } else { "rad" };
                if stated != spec.angle_unit.name() {
                    return Err(Diagnostic::file(
                        file,
                        format!(
                            "mismatched units: the .sto header says inDegrees={} but trial `{}` \
                             says angle_unit = \"{}\"",
                            if deg { "yes" } else { "no" },
                            spec.name,
                            spec.angle_unit.name()
                        ),
                    ));
                }
            }
            table.columns[ai].clone()
        }
    };
    if spec.angle_unit == AngleUnit::Rad
        && let Some((k, a)) = angle
            .iter()
            .enumerate()
            .find(|(_, a)| a.abs() > 2.0 * std::f64::consts::PI)
    {
        let mut d = Diagnostic::file(
            file,
            format!(
                "mismatched units: angle {a} with angle_unit = \"rad\" is more than a full \
                 turn; expected radians (|angle| <= 2 pi), or set angle_unit = \"deg\""
            ),
        );
        if spec.angle_column.is_some() {
            d.line = table.lines[k];
            d.column = 1;
        }
        return Err(d);
    }
    let angle: Vec<f64> = angle
        .iter()
        .map(|a| a * to_rad - offset_deg.to_radians())
        .collect();
    let range = angle.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - angle.iter().cloned().fold(f64::INFINITY, f64::min);
    match spec.kind {
        TrialKind::Isometric if range > 2f64.to_radians() => {
            return Err(Diagnostic::file(
                file,
                format!(
                    "trial `{}` is isometric but its angle varies by {:.1} deg; expected a \
                     constant angle (or kind = \"free\")",
                    spec.name,
                    range.to_degrees()
                ),
            ));
        }
        TrialKind::Isokinetic | TrialKind::Free if range < 1e-9 => {
            return Err(Diagnostic::file(
                file,
                format!(
                    "trial `{}` is {} but its angle never changes; expected a moving joint \
                     (or kind = \"isometric\")",
                    spec.name,
                    if spec.kind == TrialKind::Free {
                        "free"
                    } else {
                        "isokinetic"
                    }
                ),
            ));
        }
        _ => {}
    }
    Ok(Samples {
        time: time.clone(),
        angle,
        torque,
    })
}

/// Values on `nodes` uniform points over `[t0, t1]`: the mean of the samples within half a
/// spacing of each point when there are at least two (a box filter, when the data are denser
/// than the mesh), otherwise linear interpolation.
pub fn resample(time: &[f64], values: &[f64], t0: f64, t1: f64, nodes: usize) -> Vec<f64> {
    let h = (t1 - t0) / (nodes - 1) as f64;
    (0..nodes)
        .map(|k| {
            let t = t0 + k as f64 * h;
            let (lo, hi) = (t - 0.5 * h, t + 0.5 * h);
            let a = time.partition_point(|&s| s < lo);
            let b = time.partition_point(|&s| s <= hi);
            if b >= a + 2 {
                values[a..b].iter().sum::<f64>() / (b - a) as f64
            } else {
                interp(time, values, t)
            }
        })
        .collect()
}

/// Linear interpolation, ends held.
pub fn interp(time: &[f64], values: &[f64], t: f64) -> f64 {
    let n = time.len();
    if t <= time[0] {
        return values[0];
    }
    if t >= time[n - 1] {
        return values[n - 1];
    }
    let k = time.partition_point(|&s| s <= t).clamp(1, n - 1);
    let (ta, tb) = (time[k - 1], time[k]);
    let w = (t - ta) / (tb - ta);
    values[k - 1] * (1.0 - w) + values[k] * w
}
