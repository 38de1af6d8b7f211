//! A small reader for OpenSim storage files (`.sto`, `.mot`): an optional name line and
//! `key=value` header lines up to `endheader`, a line of column labels, then rows of numbers
//! (tab or space separated). Plus the mapping of a coordinates file onto a [`Model`]'s
//! coordinates, so reference kinematics can be tracked.

use crate::error::StoError;
use crate::model::Model;

/// A parsed storage table.
#[derive(Clone, Debug, PartialEq)]
pub struct StoTable {
    /// Header `key=value` pairs in file order (a bare first line is stored as `("name", line)`).
    pub header: Vec<(String, String)>,
    /// Column labels (the first is usually `time`).
    pub labels: Vec<String>,
    /// Rows of values, one per time.
    pub rows: Vec<Vec<f64>>,
}

impl StoTable {
    /// Parses storage-file text.
    pub fn parse(text: &str) -> Result<Self, StoError> {
        let mut lines = text.lines().enumerate();
        let mut header = Vec::new();
        let mut found_end = false;
        for (i, line) in lines.by_ref() {
            let t = line.trim();
            if t.eq_ignore_ascii_case("endheader") {
                found_end = true;
                break;
            }
            if t.is_empty() {
                continue;
            }
            match t.split_once('=') {
                Some((k, v)) => header.push((k.trim().to_string(), v.trim().to_string())),
                None if header.is_empty() => header.push(("name".to_string(), t.to_string())),
                None => {
                    return Err(StoError::Parse {
                        line: i + 1,
                        message: format!(
                            "header line `{t}` is not `key=value`; expected header lines then `endheader`"
                        ),
                    });
                }
            }
        }
        if !found_end {
            return Err(StoError::Parse {
                line: text.lines().count(),
                message: "no `endheader` line found; expected a header ending in `endheader`"
                    .to_string(),
            });
        }
        let (label_line, labels) = loop {
            match lines.next() {
                Some((i, l)) if !l.trim().is_empty() => {
                    let labels: Vec<String> = split(l).map(str::to_string).collect();
                    break (i + 1, labels);
                }
                Some(_) => continue,
                None => {
                    return Err(StoError::Parse {
                        line: text.lines().count(),
                        message: "no column labels after `endheader`".to_string(),
                    });
                }
            }
        };
        let mut rows = Vec::new();
        for (i, l) in lines {
            if l.trim().is_empty() {
                continue;
            }
            let mut row = Vec::with_capacity(labels.len());
            for tok in split(l) {
                let v: f64 = tok.parse().map_err(|_| StoError::Parse {
                    line: i + 1,
                    message: format!("`{tok}` is not a number"),
                })?;
                row.push(v);
            }
            if row.len() != labels.len() {
                return Err(StoError::Parse {
                    line: i + 1,
                    message: format!(
                        "{} values, expected {} (one per label of line {label_line})",
                        row.len(),
                        labels.len()
                    ),
                });
            }
            rows.push(row);
        }
        let table = StoTable {
            header,
            labels,
            rows,
        };
        for (key, n) in [
            ("nRows", table.rows.len()),
            ("nColumns", table.labels.len()),
        ] {
            if let Some(v) = table.header_value(key) {
                let declared: usize = v.parse().map_err(|_| StoError::Parse {
                    line: 0,
                    message: format!("header `{key}={v}` is not an integer"),
                })?;
                if declared != n {
                    return Err(StoError::Parse {
                        line: 0,
                        message: format!("header says {key}={declared} but the file has {n}"),
                    });
                }
            }
        }
        Ok(table)
    }

    /// A header value by key (case-insensitive).
    pub fn header_value(&self, key: &str) -> Option<&str> {
        self.header
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(key))
            .map(|(_, v)| v.as_str())
    }

    /// True if the header says `inDegrees=yes`.
    pub fn in_degrees(&self) -> bool {
        self.header_value("inDegrees")
            .is_some_and(|v| v.eq_ignore_ascii_case("yes"))
    }

    /// Index of a column by label.
    pub fn column_index(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label)
    }

    /// A column by label.
    pub fn column(&self, label: &str) -> Result<Vec<f64>, StoError> {
        let j = self
            .column_index(label)
            .ok_or_else(|| StoError::MissingColumn(label.to_string()))?;
        Ok(self.rows.iter().map(|r| r[j]).collect())
    }

    /// The `time` column.
    pub fn time(&self) -> Result<Vec<f64>, StoError> {
        self.column("time")
    }

    /// Maps columns onto the model's coordinates. A label matches coordinate `c` if it is `c`,
    /// `<opensim_path of c>/value` or a path ending in `/c/value` (OpenSim state names; `/speed`
    /// columns are skipped).
    /// Rotational values are converted to radians when the file is `inDegrees=yes`.
    pub fn coordinate_trajectory(&self, model: &Model) -> Result<CoordinateTrajectory, StoError> {
        let time = self.time()?;
        if time
            .windows(2)
            .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(StoError::Parse {
                line: 0,
                message: "time column is not strictly increasing".to_string(),
            });
        }
        let deg = self.in_degrees();
        let mut columns: Vec<Option<Vec<f64>>> = vec![None; model.nq()];
        let mut unused = Vec::new();
        for (j, label) in self.labels.iter().enumerate() {
            if label == "time" {
                continue;
            }
            let by_path = label.strip_suffix("/value").and_then(|p| {
                model
                    .coordinates()
                    .iter()
                    .find(|c| c.opensim_path == p)
                    .map(|c| c.name.as_str())
            });
            let name = match label.strip_suffix("/value") {
                Some(p) => by_path.unwrap_or_else(|| p.rsplit('/').next().unwrap_or(p)),
                None if label.ends_with("/speed") => {
                    unused.push(label.clone());
                    continue;
                }
                None => label.as_str(),
            };
            match model.coordinate_index(name) {
                Some(k) => {
                    let f = if deg && model.coordinates()[k].rotational {
                        std::f64::consts::PI / 180.0
                    } else {
                        1.0
                    };
                    columns[k] = Some(self.rows.iter().map(|r| r[j] * f).collect());
                }
                None => unused.push(label.clone()),
            }
        }
        let missing = model
            .coordinates()
            .iter()
            .zip(&columns)
            .filter(|(_, c)| c.is_none())
            .map(|(c, _)| c.name.clone())
            .collect();
        Ok(CoordinateTrajectory {
            time,
            values: columns,
            missing,
            unused,
        })
    }
}

fn split(line: &str) -> impl Iterator<Item = &str> {
    line.split(['\t', ' ']).filter(|s| !s.is_empty())
}

/// Reference coordinates on a model's numbering.
#[derive(Clone, Debug, PartialEq)]
pub struct CoordinateTrajectory {
    /// Times \[s\], strictly increasing.
    pub time: Vec<f64>,
    /// Per model coordinate, its values at each time [rad or m], or `None` if the file has no
    /// column for it.
    pub values: Vec<Option<Vec<f64>>>,
    /// Model coordinates without a column.
    pub missing: Vec<String>,
    /// Columns that match no model coordinate (e.g. of a locked joint).
    pub unused: Vec<String>,
}

impl CoordinateTrajectory {
    /// Linear interpolation of coordinate k at time t (clamped to the time range); `None` if the
    /// coordinate has no column.
    pub fn value(&self, k: usize, t: f64) -> Option<f64> {
        let v = self.values.get(k)?.as_ref()?;
        let n = self.time.len();
        if n == 0 {
            return None;
        }
        if t <= self.time[0] || n == 1 {
            return Some(v[0]);
        }
        if t >= self.time[n - 1] {
            return Some(v[n - 1]);
        }
        let i = self.time.partition_point(|&x| x <= t) - 1;
        let s = (t - self.time[i]) / (self.time[i + 1] - self.time[i]);
        Some(v[i] + s * (v[i + 1] - v[i]))
    }
}
