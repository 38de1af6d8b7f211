//! Writing result files: atomically (temporary file in the same directory, then rename), so a
//! crash or a concurrent reader never sees half a file. CSV tables of named columns.

use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{Context, Result, bail};

/// Write `bytes` to `path` atomically: create `path.<pid>.tmp` next to it, write, sync, rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .with_context(|| format!("{} is not a file path", path.display()))?;
    let tmp: PathBuf = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> Result<()> {
        let mut f =
            fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        f.write_all(bytes)
            .with_context(|| format!("cannot write {}", tmp.display()))?;
        f.sync_all()
            .with_context(|| format!("cannot sync {}", tmp.display()))?;
        fs::rename(&tmp, path)
            .with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Writes each `(file name, contents)` of `files` and then `summary` as pretty JSON
/// (`summary.json`) into `dir`, each atomically; the summary goes last, so its presence marks a
/// complete set.
pub fn write_files_and_summary(
    dir: &Path,
    files: &[(String, String)],
    summary: &impl serde::Serialize,
) -> Result<()> {
    let json = serde_json::to_string_pretty(summary).context("cannot serialize summary.json")?;
    for (name, text) in files {
        write_atomic(&dir.join(name), text.as_bytes())?;
    }
    write_atomic(&dir.join("summary.json"), (json + "\n").as_bytes())
}

/// A table of equally long named columns (names carry units, e.g. `"t [s]"`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Table {
    /// Column names.
    pub names: Vec<String>,
    /// Column data.
    pub columns: Vec<Vec<f64>>,
}

impl Table {
    /// An empty table.
    pub fn new() -> Self {
        Table::default()
    }

    /// Append a column (must match the length of the existing ones).
    pub fn push(&mut self, name: impl Into<String>, data: Vec<f64>) -> Result<()> {
        let name = name.into();
        if let Some(first) = self.columns.first()
            && first.len() != data.len()
        {
            bail!(
                "column `{name}` has {} rows, the table has {}",
                data.len(),
                first.len()
            );
        }
        self.names.push(name);
        self.columns.push(data);
        Ok(())
    }

    /// The column with this name.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// CSV text: a header row, then one row per sample (shortest round-trip float formatting).
    pub fn to_csv(&self) -> String {
        let quote = |n: &str| {
            if n.contains([',', '"']) {
                format!("\"{}\"", n.replace('"', "\"\""))
            } else {
                n.to_string()
            }
        };
        let mut s = self
            .names
            .iter()
            .map(|n| quote(n))
            .collect::<Vec<_>>()
            .join(",");
        s.push('\n');
        for r in 0..self.rows() {
            let row: Vec<String> = self.columns.iter().map(|c| format!("{}", c[r])).collect();
            s.push_str(&row.join(","));
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_and_atomic_write() {
        let mut t = Table::new();
        t.push("t [s]", vec![0.0, 0.5]).unwrap();
        t.push("a, b", vec![1.0, 0.25]).unwrap();
        assert!(t.push("bad", vec![1.0]).is_err());
        assert_eq!(t.to_csv(), "t [s],\"a, b\"\n0,1\n0.5,0.25\n");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.csv");
        write_atomic(&p, t.to_csv().as_bytes()).unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), t.to_csv());
        // no temporary files left behind
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
        // a missing directory is an error naming the path
        let err = write_atomic(&dir.path().join("nope/x.csv"), b"1").unwrap_err();
        assert!(format!("{err:#}").contains("nope"), "{err:#}");
    }
}
