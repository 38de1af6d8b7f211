//! OpenSim storage files (`.sto`) for solutions, and reading data tables (.sto/.mot/.csv).
//!
//! # Solution files
//! `solution.sto` is an OpenSim Storage file: a name line, `version=1`, `nRows`, `nColumns`,
//! `inDegrees=no`, Hilltop's own `hilltop_*` header keys, `endheader`, then tab-separated columns
//! `time`, the states, the controls and the state derivatives, with OpenSim labels:
//!
//! | variable | label |
//! |---|---|
//! | coordinate `q` [rad or m] | `<path>/value` |
//! | its speed `q_dot` | `<path>/speed` |
//! | muscle `m` activation `m_a` | `/forceset/m/activation` |
//! | normalized fiber length `m_l` = L_CC / L_o | `/forceset/m/normalized_fiber_length` |
//! | excitation `m_e` | `/forceset/m` |
//! | actuator `u` control | `/forceset/u` |
//! | derivative of a state as the scheme sees it | `<state label>/derivative` |
//!
//! `<path>` is the coordinate's OpenSim path, `/jointset/<joint>/<coordinate>` (the model file's
//! `opensim_path`, else this model's joint name), so the columns load onto the source model.
//! The reader ([`Labels::lookup`], [`read_trajectory`]) takes any joint path before
//! `/<coordinate>/value`: files written with Hilltop's own joint names still load.
//!
//! One row per mesh node. States are node values. Controls and derivatives live on the
//! scheme's evaluation points: trapezoidal at the nodes (row k), backward Euler at nodes 1..N
//! (row k holds point k), midpoint at the interval midpoints (row k holds interval k's value,
//! at time `t_k - h/2`); for the last two, row 0 repeats row 1. The `hilltop_scheme`,
//! `hilltop_intervals` and `hilltop_duration` keys say which, so [`read_trajectory`] restores the
//! [`Trajectory`] exactly (numbers are written in Rust's shortest round-trip form).

use std::collections::HashMap;
use std::f64::consts::PI;
use std::fmt::Write as _;

use hilltop_body::sto::StoTable;
use hilltop_collocation::{Scheme, Trajectory};

use crate::{Diagnostic, Failure};

/// A variable of the model: state or control index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VarRef {
    /// State `i`.
    State(usize),
    /// Control `j`.
    Control(usize),
}

/// OpenSim labels of a model's variables and the way back.
#[derive(Clone, Debug)]
pub struct Labels {
    /// State names (hilltop-model convention).
    pub state_names: Vec<String>,
    /// Control names.
    pub control_names: Vec<String>,
    /// Label per state.
    pub state_labels: Vec<String>,
    /// Label per control.
    pub control_labels: Vec<String>,
    /// Per state: is it a rotational coordinate or its speed (degree conversion).
    pub rotational: Vec<bool>,
    by_name: HashMap<String, VarRef>,
    by_label: HashMap<String, VarRef>,
    muscles: Vec<String>,
    coordinates: Vec<String>,
}

impl Labels {
    /// Every state and control label, comma separated (the columns a solution file needs).
    pub fn column_list(&self) -> String {
        self.state_labels
            .iter()
            .chain(&self.control_labels)
            .cloned()
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Labels for states and controls named by hilltop-model's convention; `coordinates` are
    /// `(name, OpenSim path, rotational)` (the path `/jointset/<joint>/<name>` gives the labels
    /// `<path>/value` and `<path>/speed`), `muscles` the muscle names.
    pub fn new(
        state_names: &[String],
        control_names: &[String],
        coordinates: &[(String, String, bool)],
        muscles: &[String],
    ) -> Self {
        let mut state_labels = Vec::new();
        let mut rotational = Vec::new();
        for s in state_names {
            let mut label = s.clone();
            let mut rot = false;
            for (c, path, r) in coordinates {
                if s == c {
                    label = format!("{path}/value");
                    rot = *r;
                } else if *s == format!("{c}_dot") {
                    label = format!("{path}/speed");
                    rot = *r;
                }
            }
            for m in muscles {
                if *s == format!("{m}_a") {
                    label = format!("/forceset/{m}/activation");
                } else if *s == format!("{m}_l") {
                    label = format!("/forceset/{m}/normalized_fiber_length");
                }
            }
            state_labels.push(label);
            rotational.push(rot);
        }
        let control_labels: Vec<String> = control_names
            .iter()
            .map(|u| {
                let m = u
                    .strip_suffix("_e")
                    .filter(|m| muscles.iter().any(|x| x == m));
                format!("/forceset/{}", m.unwrap_or(u))
            })
            .collect();
        let mut by_name = HashMap::new();
        for (i, n) in state_names.iter().enumerate() {
            by_name.insert(n.clone(), VarRef::State(i));
        }
        for (j, n) in control_names.iter().enumerate() {
            by_name.insert(n.clone(), VarRef::Control(j));
        }
        let by_label = state_labels
            .iter()
            .enumerate()
            .map(|(i, l)| (l.clone(), VarRef::State(i)))
            .chain(
                control_labels
                    .iter()
                    .enumerate()
                    .map(|(j, l)| (l.clone(), VarRef::Control(j))),
            )
            .collect();
        Labels {
            state_names: state_names.to_vec(),
            control_names: control_names.to_vec(),
            state_labels,
            control_labels,
            rotational,
            by_name,
            by_label,
            muscles: muscles.to_vec(),
            coordinates: coordinates.iter().map(|c| c.0.clone()).collect(),
        }
    }

    /// The variable a column label refers to: a plain variable name, a label this model
    /// writes, or an OpenSim label (`.../<coordinate>/value` or `/speed` under any joint path,
    /// e.g. Hilltop's own joint name of files written before `opensim_path`,
    /// `/forceset/<muscle>/activation`, `/forceset/<muscle>/normalized_fiber_length`,
    /// `/forceset/<muscle or actuator>`).
    pub fn lookup(&self, label: &str) -> Option<VarRef> {
        if let Some(v) = self.by_name.get(label).or_else(|| self.by_label.get(label)) {
            return Some(*v);
        }
        let segs: Vec<&str> = label.trim_start_matches('/').split('/').collect();
        let name = match segs.as_slice() {
            [.., c, "value"] if self.coordinates.iter().any(|x| x == c) => c.to_string(),
            [.., c, "speed"] if self.coordinates.iter().any(|x| x == c) => format!("{c}_dot"),
            ["forceset", m, "activation"] => format!("{m}_a"),
            ["forceset", m, "normalized_fiber_length"] => format!("{m}_l"),
            ["forceset", m] if self.muscles.iter().any(|x| x == m) => format!("{m}_e"),
            ["forceset", u] => u.to_string(),
            _ => return None,
        };
        self.by_name.get(&name).copied()
    }
}

/// Formats `x` so that parsing gives back exactly `x` (shortest round-trip digits; exponent
/// notation outside `[1e-5, 1e16)`).
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-5..1e16).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Row `k` (node) -> index into the trajectory's evaluation points.
fn point_of_row(scheme: Scheme, k: usize) -> usize {
    match scheme {
        Scheme::Trapezoidal => k,
        _ => k.max(1) - 1,
    }
}

/// 1-based line numbers of the data rows of a storage file (after `endheader` and the column
/// labels, blank lines skipped), for messages about a row.
pub fn data_line_numbers(text: &str) -> Vec<usize> {
    let end = text
        .lines()
        .position(|l| l.trim().eq_ignore_ascii_case("endheader"))
        .unwrap_or(0);
    text.lines()
        .enumerate()
        .skip(end + 1)
        .filter(|(_, l)| !l.trim().is_empty())
        .skip(1)
        .map(|(i, _)| i + 1)
        .collect()
}

/// Writes one phase's trajectory as an OpenSim storage file; `status` goes into the header
/// (`converged`, `failed`, `interrupted`, ...).
pub fn write_trajectory(
    name: &str,
    tr: &Trajectory,
    labels: &Labels,
    scheme: Scheme,
    status: &str,
) -> String {
    write_trajectory_with(name, tr, labels, scheme, status, &[])
}

/// [`write_trajectory`] with further node-aligned columns `(label, value per node)` after the
/// derivatives (e.g. the ground reactions of [`crate::grf::table`]); readers ignore them.
pub fn write_trajectory_with(
    name: &str,
    tr: &Trajectory,
    labels: &Labels,
    scheme: Scheme,
    status: &str,
    extra: &[(String, Vec<f64>)],
) -> String {
    let n = tr.time.len().saturating_sub(1);
    let ns = tr.state_names.len();
    let nc = tr.control_names.len();
    let has_deriv = !tr.state_derivatives.is_empty();
    let label_state = |i: usize| -> String {
        labels
            .state_names
            .iter()
            .position(|s| *s == tr.state_names[i])
            .map_or_else(
                || tr.state_names[i].clone(),
                |p| labels.state_labels[p].clone(),
            )
    };
    let label_control = |j: usize| -> String {
        labels
            .control_names
            .iter()
            .position(|s| *s == tr.control_names[j])
            .map_or_else(
                || tr.control_names[j].clone(),
                |p| labels.control_labels[p].clone(),
            )
    };
    let mut cols = vec!["time".to_string()];
    cols.extend((0..ns).map(label_state));
    cols.extend((0..nc).map(label_control));
    if has_deriv {
        cols.extend((0..ns).map(|i| format!("{}/derivative", label_state(i))));
    }
    cols.extend(extra.iter().map(|(l, _)| l.clone()));
    let mut s = String::new();
    let _ = writeln!(s, "{}", if name.is_empty() { "solution" } else { name });
    let _ = writeln!(s, "version=1");
    let _ = writeln!(s, "nRows={}", n + 1);
    let _ = writeln!(s, "nColumns={}", cols.len());
    let _ = writeln!(s, "inDegrees=no");
    let _ = writeln!(s, "hilltop_phase={}", tr.phase);
    let _ = writeln!(s, "hilltop_scheme={}", scheme.name());
    let _ = writeln!(s, "hilltop_intervals={n}");
    let _ = writeln!(s, "hilltop_duration={}", num(tr.duration));
    let _ = writeln!(s, "hilltop_status={status}");
    for (p, v) in &tr.parameters {
        let _ = writeln!(s, "hilltop_parameter.{p}={}", num(*v));
    }
    let _ = writeln!(s, "endheader");
    let _ = writeln!(s, "{}", cols.join("\t"));
    for k in 0..=n {
        let mut row: Vec<String> = vec![num(tr.time[k])];
        row.extend(tr.states[k].iter().map(|&v| num(v)));
        let c = point_of_row(scheme, k);
        if nc > 0 {
            row.extend(tr.controls[c].iter().map(|&v| num(v)));
        }
        if has_deriv {
            row.extend(tr.state_derivatives[c].iter().map(|&v| num(v)));
        }
        row.extend(extra.iter().map(|(_, v)| num(v[k])));
        let _ = writeln!(s, "{}", row.join("\t"));
    }
    s
}

/// A data table read from a .sto/.mot or .csv file: time and named columns.
#[derive(Clone, Debug, PartialEq)]
pub struct DataTable {
    /// Header `key=value` pairs (.sto only).
    pub header: Vec<(String, String)>,
    /// Times [s], strictly increasing.
    pub time: Vec<f64>,
    /// Column labels (without `time`).
    pub labels: Vec<String>,
    /// Columns (same length as `time`).
    pub columns: Vec<Vec<f64>>,
    /// Angles in degrees (`inDegrees=yes`).
    pub in_degrees: bool,
}

impl DataTable {
    /// A header value.
    pub fn header_value(&self, key: &str) -> Option<&str> {
        self.header
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(key))
            .map(|(_, v)| v.as_str())
    }
    /// A column by label.
    pub fn column(&self, label: &str) -> Option<&[f64]> {
        self.labels
            .iter()
            .position(|l| l == label)
            .map(|i| self.columns[i].as_slice())
    }
}

/// [`parse_table`] of the text of the file `name` (in messages): a parse error is an input
/// error at its line.
pub(crate) fn parse_table_in(text: &str, csv: bool, name: &str) -> Result<DataTable, Failure> {
    parse_table(text, csv).map_err(|(line, msg)| {
        let mut d = Diagnostic::file(name, msg);
        d.line = line;
        d.column = usize::from(line > 0);
        Failure::from(d)
    })
}

/// Parses a data table; `csv` selects comma-separated text (header row of labels, first column
/// `time`), otherwise an OpenSim storage file. Errors give the 1-based line when known, and name
/// what was expected. Times must increase strictly; every value must be finite.
pub fn parse_table(text: &str, csv: bool) -> Result<DataTable, (usize, String)> {
    let (header, labels, rows, first_row_line) = if csv {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let Some((hl, head)) = lines.next() else {
            return Err((
                1,
                "empty file; expected a header row `time,<column>,...`".into(),
            ));
        };
        let labels: Vec<String> = head.split(',').map(|s| s.trim().to_string()).collect();
        let mut rows = Vec::new();
        let mut first = 0;
        for (i, l) in lines {
            if first == 0 {
                first = i + 1;
            }
            let mut row = Vec::with_capacity(labels.len());
            for tok in l.split(',') {
                let tok = tok.trim();
                let v: f64 = tok
                    .parse()
                    .map_err(|_| (i + 1, format!("`{tok}` is not a number")))?;
                row.push(v);
            }
            if row.len() != labels.len() {
                return Err((
                    i + 1,
                    format!(
                        "{} values, expected {} (one per label of line {})",
                        row.len(),
                        labels.len(),
                        hl + 1
                    ),
                ));
            }
            rows.push((i + 1, row));
        }
        (Vec::new(), labels, rows, first)
    } else {
        let t = StoTable::parse(text).map_err(|e| match e {
            hilltop_body::StoError::Parse { line, message } => (line, message),
            other => (0, other.to_string()),
        })?;
        // StoTable does not keep line numbers of rows; recover them for messages.
        let data_lines = data_line_numbers(text);
        let rows = t
            .rows
            .into_iter()
            .enumerate()
            .map(|(r, row)| (data_lines.get(r).copied().unwrap_or(0), row))
            .collect();
        (t.header, t.labels, rows, 0)
    };
    let _ = first_row_line;
    let ti = labels
        .iter()
        .position(|l| l.eq_ignore_ascii_case("time"))
        .ok_or_else(|| {
            (
                0,
                format!(
                    "no `time` column (columns: {}); expected the first column to be `time` [s]",
                    labels.join(", ")
                ),
            )
        })?;
    if rows.is_empty() {
        return Err((0, "no data rows".into()));
    }
    for (line, row) in &rows {
        if let Some(j) = row.iter().position(|v| !v.is_finite()) {
            return Err((
                *line,
                format!(
                    "column `{}` is {}; expected finite numbers",
                    labels[j], row[j]
                ),
            ));
        }
    }
    let time: Vec<f64> = rows.iter().map(|(_, r)| r[ti]).collect();
    for (w, (line, _)) in time.windows(2).zip(rows.iter().skip(1)) {
        if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
            return Err((
                *line,
                format!(
                    "time {} does not increase (previous {}); expected strictly increasing times",
                    w[1], w[0]
                ),
            ));
        }
    }
    let mut out_labels = Vec::new();
    let mut columns = Vec::new();
    for (j, l) in labels.iter().enumerate() {
        if j == ti {
            continue;
        }
        out_labels.push(l.clone());
        columns.push(rows.iter().map(|(_, r)| r[j]).collect());
    }
    let in_degrees = header
        .iter()
        .any(|(k, v)| k.eq_ignore_ascii_case("inDegrees") && v.eq_ignore_ascii_case("yes"));
    Ok(DataTable {
        header,
        time,
        labels: out_labels,
        columns,
        in_degrees,
    })
}

/// Reads a `hilltop solve` run's `solution.sto` at `file` for the model of `labels`: the table
/// (for its `hilltop_*` header keys) and the [`Trajectory`] ([`read_trajectory`]). Errors are
/// input errors naming the file: a file that cannot be read (the message with `read_note`
/// appended), a table that does not parse (at its line), and one that is not a complete
/// solution ("not a complete Hilltop solution of `whose`; expected ..." with the header keys and
/// columns).
pub fn read_solution(
    file: &std::path::Path,
    labels: &Labels,
    whose: &str,
    read_note: &str,
) -> Result<(DataTable, Trajectory), Failure> {
    let fname = file.display().to_string();
    let text = Diagnostic::read_text(file, "the solution").map_err(|mut d| {
        d.message.push_str(read_note);
        Failure::from(d)
    })?;
    let table = parse_table_in(&text, false, &fname)?;
    let trajectory = read_trajectory(&table, labels).ok_or_else(|| {
        Failure::from(Diagnostic::file(
            &fname,
            format!(
                "not a complete Hilltop solution of {whose}; expected the \
                 hilltop_scheme/hilltop_intervals/hilltop_duration header keys and the columns {}",
                labels.column_list()
            ),
        ))
    })?;
    Ok((table, trajectory))
}

/// Restores a [`Trajectory`] written by [`write_trajectory`] (all variables of `labels` must be
/// present). Returns `None` when the table is not a complete Hilltop solution of this model
/// (then it can still be used as a guess column by column).
pub fn read_trajectory(t: &DataTable, labels: &Labels) -> Option<Trajectory> {
    let scheme = match t.header_value("hilltop_scheme")? {
        "backward_euler" => Scheme::BackwardEuler,
        "midpoint" => Scheme::Midpoint,
        "trapezoidal" => Scheme::Trapezoidal,
        _ => return None,
    };
    let n: usize = t.header_value("hilltop_intervals")?.parse().ok()?;
    let duration: f64 = t.header_value("hilltop_duration")?.parse().ok()?;
    if t.time.len() != n + 1 || n == 0 || t.in_degrees {
        return None;
    }
    let ns = labels.state_names.len();
    let nc = labels.control_names.len();
    // Columns by what they label (any label `lookup` accepts: a file with Hilltop's own joint
    // names loads as one with the model's OpenSim paths); the first column of a variable wins.
    let mut state_cols: Vec<Option<&[f64]>> = vec![None; ns];
    let mut deriv_cols: Vec<Option<&[f64]>> = vec![None; ns];
    let mut control_cols: Vec<Option<&[f64]>> = vec![None; nc];
    for (l, c) in t.labels.iter().zip(&t.columns) {
        let (target, derivative) = match l.strip_suffix("/derivative") {
            Some(base) => (labels.lookup(base), true),
            None => (labels.lookup(l), false),
        };
        let slot = match (target, derivative) {
            (Some(VarRef::State(i)), false) => &mut state_cols[i],
            (Some(VarRef::State(i)), true) => &mut deriv_cols[i],
            (Some(VarRef::Control(j)), false) => &mut control_cols[j],
            _ => continue,
        };
        slot.get_or_insert(c.as_slice());
    }
    let state_cols: Vec<&[f64]> = state_cols.into_iter().collect::<Option<_>>()?;
    let control_cols: Vec<&[f64]> = control_cols.into_iter().collect::<Option<_>>()?;
    let points: Vec<usize> = match scheme {
        Scheme::Trapezoidal => (0..=n).collect(),
        _ => (1..=n).collect(),
    };
    let nf = n as f64;
    let point_time = points
        .iter()
        .map(|&c| {
            let frac = match scheme {
                Scheme::Midpoint => (c as f64 - 0.5) / nf,
                _ => c as f64 / nf,
            };
            frac * duration
        })
        .collect();
    let states = (0..=n)
        .map(|k| state_cols.iter().map(|c| c[k]).collect())
        .collect();
    let controls = points
        .iter()
        .map(|&r| control_cols.iter().map(|c| c[r]).collect())
        .collect::<Vec<Vec<f64>>>();
    let state_derivatives = if deriv_cols.iter().all(Option::is_some) && ns > 0 {
        points
            .iter()
            .map(|&r| deriv_cols.iter().map(|c| c.expect("checked")[r]).collect())
            .collect()
    } else {
        Vec::new()
    };
    let parameters = t
        .header
        .iter()
        .filter_map(|(k, v)| {
            let name = k.strip_prefix("hilltop_parameter.")?;
            Some((name.to_string(), v.parse().ok()?))
        })
        .collect();
    Some(Trajectory {
        phase: t.header_value("hilltop_phase").unwrap_or("").to_string(),
        duration,
        // A linked phase's file continues the previous phase's clock; the trajectory's time is
        // measured from its phase start.
        time: t.time.iter().map(|x| x - t.time[0]).collect(),
        state_names: labels.state_names.clone(),
        states,
        point_time,
        control_names: labels.control_names.clone(),
        controls,
        state_derivatives,
        parameters,
    })
}

/// Factor converting a column of `t` for state `i` to SI (radians): `pi / 180` for rotational
/// coordinates and speeds when the data are in degrees, else 1.
pub fn degree_factor(labels: &Labels, i: usize, degrees: bool) -> f64 {
    if degrees && labels.rotational[i] {
        PI / 180.0
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels() -> Labels {
        let s: Vec<String> = ["q", "q_dot", "m_a", "m_l"].map(String::from).to_vec();
        let c = vec!["m_e".to_string()];
        Labels::new(
            &s,
            &c,
            &[("q".into(), "/jointset/hinge/q".into(), true)],
            &["m".into()],
        )
    }

    #[test]
    fn labels_both_ways() {
        let l = labels();
        assert_eq!(
            l.state_labels,
            [
                "/jointset/hinge/q/value",
                "/jointset/hinge/q/speed",
                "/forceset/m/activation",
                "/forceset/m/normalized_fiber_length"
            ]
        );
        assert_eq!(l.control_labels, ["/forceset/m"]);
        assert_eq!(l.lookup("/jointset/other/q/value"), Some(VarRef::State(0)));
        assert_eq!(l.lookup("q_dot"), Some(VarRef::State(1)));
        assert_eq!(l.lookup("/forceset/m"), Some(VarRef::Control(0)));
        assert_eq!(l.lookup("/forceset/x/activation"), None);
        assert_eq!(l.rotational, [true, true, false, false]);
    }

    #[test]
    fn numbers_round_trip() {
        for x in [
            0.0,
            -0.0,
            1.0 / 3.0,
            1e-300,
            5e-324,
            1.7e308,
            -2.5e-6,
            123456.789,
            1e16,
        ] {
            assert_eq!(num(x).parse::<f64>().unwrap().to_bits(), x.to_bits(), "{x}");
        }
    }

    #[test]
    fn csv_errors_name_lines() {
        assert_eq!(
            parse_table("time,q\n0,1\n0,2\n", true).unwrap_err(),
            (
                3,
                "time 0 does not increase (previous 0); expected strictly increasing times".into()
            )
        );
        assert_eq!(
            parse_table("time,q\n0,nan\n", true).unwrap_err(),
            (2, "column `q` is NaN; expected finite numbers".into())
        );
        assert!(
            parse_table(
                "t,q
0,1
", true
            )
            .unwrap_err()
            .1
            .starts_with("no `time`")
        );
        let t = parse_table("time, q\n0, 1\n0.5, 2\n", true).unwrap();
        assert_eq!(t.column("q"), Some(&[1.0, 2.0][..]));
    }
}
