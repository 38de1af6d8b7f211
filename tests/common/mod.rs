//! Helpers shared by the CLI and regression tests (each test file includes this module).
#![allow(dead_code)] // each test crate uses a subset

use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository root (problems/, tests/reference/ are below it).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// Runs the `hilltop` binary in `cwd`: (exit code, stdout, stderr).
pub fn hilltop(args: &[&str], cwd: &Path) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hilltop"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// summary.json of a `hilltop solve` output directory.
pub fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// `hilltop solve PROBLEM -q -o OUT` in `cwd`, which must exit 0: its stderr and summary.json.
pub fn solve_quiet(problem: &Path, out: &Path, cwd: &Path) -> (String, serde_json::Value) {
    let (code, o, e) = hilltop(
        &[
            "solve",
            problem.to_str().unwrap(),
            "-q",
            "-o",
            out.to_str().unwrap(),
        ],
        cwd,
    );
    assert_eq!(code, 0, "{o}{e}");
    (e, summary(out))
}
