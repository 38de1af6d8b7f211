//! The command line's output and files on the examples, compared with golden copies made by the
//! binary before the issue-14 split into hilltop-problem / hilltop-fit (see tests/golden/README.md).
//! Wall-clock times are masked; everything else must match byte for byte, except the `fit`
//! case, whose numbers come from the statistics (eigen-decomposition, quantiles) that moved to
//! library code and are compared to a relative 1e-9, and the solve/simulate cases, whose
//! numbers are the SQP's converged iterates: they were byte-identical across the split
//! (7b31e5f); solver changes since move their last digits, so they compare to a relative 1e-8
//! plus an absolute 1e-9 (constraint violations and KKT errors are ~1e-8 noise).
//!
//! `HILLTOP_BLESS=1 cargo test --test golden_cli` rewrites the goldens.

use std::path::{Path, PathBuf};

mod common;
use common::{hilltop, root};

/// How numbers compare.
#[derive(Clone, Copy, PartialEq)]
enum Numbers {
    Exact,
    Close,
    /// Solver output: relative 1e-8 plus absolute 1e-9.
    Solver,
}

/// One command: its name, arguments (`{OUT}` = the output directory), the files it writes.
struct Case {
    name: &'static str,
    args: &'static [&'static str],
    files: &'static [&'static str],
    numbers: Numbers,
}

const CASES: &[Case] = &[
    Case {
        name: "help",
        args: &["--help"],
        files: &[],
        numbers: Numbers::Exact,
    },
    Case {
        name: "simulate_help",
        args: &["simulate", "--help"],
        files: &[],
        numbers: Numbers::Exact,
    },
    Case {
        name: "check_hanging_mass",
        args: &["check", "problems/hanging_mass.toml"],
        files: &[],
        numbers: Numbers::Exact,
    },
    Case {
        name: "check_pendulum",
        args: &["check", "problems/pendulum.toml"],
        files: &[],
        numbers: Numbers::Exact,
    },
    Case {
        name: "check_missing",
        args: &["check", "problems/no_such_problem.toml"],
        files: &[],
        numbers: Numbers::Exact,
    },
    Case {
        name: "solve_hanging_mass",
        args: &["solve", "problems/hanging_mass.toml", "-o", "{OUT}", "-q"],
        files: &[
            "solution.sto",
            "solution.csv",
            "summary.json",
            "coordinates.svg",
            "activations.svg",
            "muscle_forces.svg",
        ],
        numbers: Numbers::Solver,
    },
    Case {
        name: "solve_pendulum",
        args: &["solve", "problems/pendulum.toml", "-o", "{OUT}", "-q"],
        files: &["solution.sto", "solution.csv", "summary.json"],
        numbers: Numbers::Solver,
    },
    Case {
        name: "simulate_hanging_mass",
        args: &[
            "simulate",
            "problems/hanging_mass.toml",
            "--controls",
            "tests/golden/hanging_mass_controls.csv",
            "-o",
            "{OUT}",
        ],
        files: &[
            "states.sto",
            "states.csv",
            "muscles.sto",
            "muscles.csv",
            "summary.json",
            "coordinates.svg",
            "activations.svg",
            "muscle_forces.svg",
        ],
        numbers: Numbers::Solver,
    },
    Case {
        name: "fit_synthesize",
        args: &["fit", "--synthesize", "{OUT}"],
        files: &[
            "SOURCE.md",
            "isokinetic_60.csv",
            "isokinetic_240.csv",
            "isometric_m20.csv",
            "isometric_p20.csv",
        ],
        numbers: Numbers::Exact,
    },
    Case {
        name: "curves_soleus",
        args: &["curves", "--muscle", "soleus", "--out", "{OUT}"],
        files: &[
            "fig2_sec.csv",
            "fig2_sec.svg",
            "fig3_activation.csv",
            "fig3_activation.svg",
            "fig4_force_length.csv",
            "fig4_force_length.svg",
            "fig5_force_velocity.csv",
            "fig5_force_velocity.svg",
            "params_used.toml",
        ],
        numbers: Numbers::Exact,
    },
    Case {
        name: "fit_synthetic",
        args: &["fit", "problems/fit_synthetic.toml", "-o", "{OUT}"],
        files: &[
            "correlation.csv",
            "lumped.params.toml",
            "muscles.toml",
            "parameters.csv",
            "report.txt",
            "summary.json",
            "torque.csv",
            "torque.svg",
        ],
        numbers: Numbers::Close,
    },
];

fn golden_dir() -> PathBuf {
    root().join("tests").join("golden")
}

/// Masks what changes from run to run: the output directory and wall-clock seconds.
fn normalize(text: &str, out: &Path) -> String {
    let text = text.replace(&out.display().to_string(), "{OUT}");
    let mut s = String::with_capacity(text.len());
    for line in text.lines() {
        s.push_str(&mask_seconds(line));
        s.push('\n');
    }
    s
}

/// `1.234 s` -> `# s`, and JSON members named `*_s`, `seconds` or `wall*` -> `#`.
fn mask_seconds(line: &str) -> String {
    let trimmed = line.trim_start();
    for key in ["_s\":", "\"seconds\":", "\"wall"] {
        if trimmed.starts_with('"') && trimmed.contains(key) {
            let colon = line.find("\":").unwrap() + 2;
            let comma = if line.ends_with(',') { "," } else { "" };
            return format!("{} #{comma}", &line[..colon]);
        }
    }
    let words: Vec<&str> = line.split(' ').collect();
    let mut out = Vec::with_capacity(words.len());
    for (i, w) in words.iter().enumerate() {
        let next_is_s = words
            .get(i + 1)
            .is_some_and(|n| *n == "s" || n.starts_with("s,") || n.starts_with("s)"));
        let num = w.trim_start_matches('(');
        if next_is_s && num.parse::<f64>().is_ok() && num.contains('.') {
            out.push(format!("{}#", &w[..w.len() - num.len()]));
        } else {
            out.push((*w).to_string());
        }
    }
    out.join(" ")
}

/// Compares two texts; numbers within the tolerance of [`Numbers::Close`] / [`Numbers::Solver`].
fn same(a: &str, b: &str, numbers: Numbers) -> bool {
    if numbers == Numbers::Exact {
        return a == b;
    }
    let split = |s: &str| -> Vec<String> {
        let mut v = Vec::new();
        let mut cur = String::new();
        for c in s.chars() {
            let num = c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E' | '-' | '+');
            if num {
                cur.push(c);
            } else {
                if !cur.is_empty() {
                    v.push(std::mem::take(&mut cur));
                }
                v.push(c.to_string());
            }
        }
        if !cur.is_empty() {
            v.push(cur);
        }
        v
    };
    let (ta, tb) = (split(a), split(b));
    ta.len() == tb.len()
        && ta.iter().zip(&tb).all(|(x, y)| {
            x == y
                || match (x.parse::<f64>(), y.parse::<f64>()) {
                    (Ok(u), Ok(v)) => {
                        let (rel, abs): (f64, f64) = if numbers == Numbers::Solver {
                            (1e-8, 1e-9)
                        } else {
                            (1e-9, 0.0)
                        };
                        (u - v).abs() <= rel * u.abs().max(v.abs()) + abs.max(1e-300)
                    }
                    _ => false,
                }
        })
}

fn check(name: &str, actual: &str, numbers: Numbers, bless: bool, failures: &mut Vec<String>) {
    let path = golden_dir().join(name);
    if bless {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, actual).unwrap();
        return;
    }
    let expected = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
    if !same(&expected, actual, numbers) {
        let line = expected
            .lines()
            .zip(actual.lines())
            .position(|(a, b)| !same(a, b, numbers))
            .unwrap_or(expected.lines().count().min(actual.lines().count()));
        failures.push(format!(
            "{name} differs at line {}:\n  golden: {:?}\n  actual: {:?}",
            line + 1,
            expected.lines().nth(line).unwrap_or(""),
            actual.lines().nth(line).unwrap_or("")
        ));
    }
}

#[test]
fn cli_output_and_files_match_the_goldens() {
    let bless = std::env::var_os("HILLTOP_BLESS").is_some();
    let tmp = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for case in CASES {
        let out = tmp.path().join(case.name);
        let out_s = out.display().to_string();
        let args: Vec<String> = case
            .args
            .iter()
            .map(|a| a.replace("{OUT}", &out_s))
            .collect();
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, stdout, stderr) = hilltop(&refs, &root());
        let head = format!(
            "exit code {code}\n--- stdout\n{}--- stderr\n{}",
            normalize(&stdout, &out),
            normalize(&stderr, &out)
        );
        let n = case.numbers;
        check(
            &format!("{}/run.txt", case.name),
            &head,
            n,
            bless,
            &mut failures,
        );
        for f in case.files {
            let text = std::fs::read_to_string(out.join(f))
                .unwrap_or_else(|e| panic!("{}: {f}: {e}", case.name));
            let text = normalize(&text, &out);
            check(
                &format!("{}/{f}", case.name),
                &text,
                n,
                bless,
                &mut failures,
            );
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
