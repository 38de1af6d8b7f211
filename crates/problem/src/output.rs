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

/// Where a run's outputs went ([`write_files_and_summary`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The folder that holds them: the requested one, or, when that held a successful run and
    /// this one did not succeed, a sibling `<name>.failed-<n>` / `<name>.interrupted-<n>`.
    pub dir: PathBuf,
    /// The files written (names inside `dir`).
    pub files: Vec<String>,
    /// `dir` is a sibling because the requested folder holds a successful run that was kept.
    pub kept_beside: bool,
}

/// Whether a folder may receive a run: it does not exist, is empty, or holds an earlier run
/// (a `summary.json`). Anything else is refused, so that replacing the folder as a whole never
/// deletes files that are not Hilltop's.
pub fn check_target(dir: &Path) -> Result<()> {
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        bail!("{} exists and is not a folder", dir.display());
    }
    let empty = fs::read_dir(dir)
        .with_context(|| format!("cannot read output folder {}", dir.display()))?
        .next()
        .is_none();
    if !empty && !dir.join("summary.json").is_file() {
        bail!(
            "{} is not empty and holds no Hilltop run (no summary.json); an output folder is \
             replaced as a whole, so choose a new or empty folder",
            dir.display()
        );
    }
    Ok(())
}

/// `true` when `dir/summary.json` says `"success": true`.
fn holds_success(dir: &Path) -> bool {
    fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| v["success"] == serde_json::Value::Bool(true))
}

/// The two fields of a summary that decide where a run goes.
#[derive(serde::Deserialize, Default)]
struct Outcome {
    success: Option<serde_json::Value>,
    status: Option<serde_json::Value>,
}

/// Writes one run into `dir` as a whole: every `(file name, contents)` of `files` (text) and
/// `binary`, then `summary` as pretty JSON (`summary.json`, last, so its presence marks a
/// complete set), into a temporary sibling folder `.<name>.tmp-<pid>`, which then replaces
/// `dir` (old folder renamed away, new one renamed in, old one removed): no file of an earlier
/// run remains. One exception: when `dir` holds a successful run (`"success": true`), the new
/// run is not successful (its summary's `success` is false) and `overwrite` is false, the old
/// run is kept and the new one goes beside it into `<name>.interrupted-<n>` (its `status` is
/// `interrupted`) or `<name>.failed-<n>` (first free n >= 1). `dir` must pass
/// [`check_target`].
pub fn write_files_and_summary(
    dir: &Path,
    files: &[(String, String)],
    binary: &[(String, Vec<u8>)],
    summary: &impl serde::Serialize,
    overwrite: bool,
) -> Result<Written> {
    check_target(dir)?;
    // Serialized once, from the struct itself (field order as declared); `success` and
    // `status` are read back from that text (every other field ignored).
    let json = serde_json::to_string_pretty(summary).context("cannot serialize summary.json")?;
    let outcome: Outcome = serde_json::from_str(&json).unwrap_or_default();
    let success = outcome.success == Some(serde_json::Value::Bool(true));
    let label = if outcome.status.as_ref().is_some_and(|s| s == "interrupted") {
        "interrupted"
    } else {
        "failed"
    };
    let name = dir
        .file_name()
        .with_context(|| format!("{} is not a folder path", dir.display()))?
        .to_string_lossy()
        .into_owned();
    let parent = dir
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(parent)
        .with_context(|| format!("cannot create output directory {}", parent.display()))?;
    let pid = std::process::id();
    let tmp = parent.join(format!(".{name}.tmp-{pid}"));
    if tmp.exists() {
        let _ = fs::remove_dir_all(&tmp);
    }
    fs::create_dir(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    let written = (|| -> Result<Vec<String>> {
        let mut names = Vec::new();
        for (n, text) in files {
            write_atomic(&tmp.join(n), text.as_bytes())?;
            names.push(n.clone());
        }
        for (n, bytes) in binary {
            write_atomic(&tmp.join(n), bytes)?;
            names.push(n.clone());
        }
        write_atomic(&tmp.join("summary.json"), (json + "\n").as_bytes())?;
        names.push("summary.json".into());
        Ok(names)
    })();
    let names = match written {
        Ok(n) => n,
        Err(e) => {
            let _ = fs::remove_dir_all(&tmp);
            return Err(e);
        }
    };
    if !dir.exists() {
        fs::rename(&tmp, dir)
            .with_context(|| format!("cannot move {} to {}", tmp.display(), dir.display()))?;
        return Ok(Written {
            dir: dir.to_path_buf(),
            files: names,
            kept_beside: false,
        });
    }
    if !success && !overwrite && holds_success(dir) {
        let beside = (1..)
            .map(|n| parent.join(format!("{name}.{label}-{n}")))
            .find(|c| !c.exists())
            .expect("a free name");
        fs::rename(&tmp, &beside)
            .with_context(|| format!("cannot move {} to {}", tmp.display(), beside.display()))?;
        return Ok(Written {
            dir: beside,
            files: names,
            kept_beside: true,
        });
    }
    let old = parent.join(format!(".{name}.old-{pid}"));
    if old.exists() {
        let _ = fs::remove_dir_all(&old);
    }
    fs::rename(dir, &old)
        .with_context(|| format!("cannot move {} away to {}", dir.display(), old.display()))?;
    if let Err(e) = fs::rename(&tmp, dir) {
        let _ = fs::rename(&old, dir);
        return Err(e)
            .with_context(|| format!("cannot move {} to {}", tmp.display(), dir.display()));
    }
    fs::remove_dir_all(&old)
        .with_context(|| format!("cannot remove the earlier run in {}", old.display()))?;
    Ok(Written {
        dir: dir.to_path_buf(),
        files: names,
        kept_beside: false,
    })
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

    /// Where a run goes follows its summary's `success` and `status`: over an unsuccessful run
    /// or (successful) over a successful one, else beside a successful one (`interrupted-<n>` or `failed-<n>` by its status), over it with
    /// `overwrite`; summary.json holds the text of the struct in declared field order.
    #[test]
    fn a_run_goes_where_its_summary_says() {
        #[derive(serde::Serialize)]
        struct Summary {
            success: bool,
            status: &'static str,
            iterations: u32,
        }
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        let write = |success, status, overwrite| {
            let s = Summary {
                success,
                status,
                iterations: 7,
            };
            write_files_and_summary(&dir, &[], &[], &s, overwrite).unwrap()
        };
        let w = write(false, "max_iter", false);
        assert_eq!((w.dir.clone(), w.kept_beside), (dir.clone(), false));
        // unsuccessful over unsuccessful: replaced
        let w = write(true, "converged", false);
        assert_eq!((w.dir.clone(), w.kept_beside), (dir.clone(), false));
        assert_eq!(
            fs::read_to_string(dir.join("summary.json")).unwrap(),
            "{\n  \"success\": true,\n  \"status\": \"converged\",\n  \"iterations\": 7\n}\n"
        );
        // successful over successful: replaced
        let w = write(true, "converged", false);
        assert_eq!((w.dir.clone(), w.kept_beside), (dir.clone(), false));
        let w = write(false, "interrupted", false);
        assert_eq!(w.dir, tmp.path().join("run.interrupted-1"));
        assert!(w.kept_beside);
        let w = write(false, "max_iter", false);
        assert_eq!(w.dir, tmp.path().join("run.failed-1"));
        let w = write(false, "interrupted", false);
        assert_eq!(w.dir, tmp.path().join("run.interrupted-2"));
        // the converged run is still there
        assert!(holds_success(&dir));
        let w = write(false, "max_iter", true);
        assert_eq!((w.dir, w.kept_beside), (dir.clone(), false));
        assert!(!holds_success(&dir));
    }
}
