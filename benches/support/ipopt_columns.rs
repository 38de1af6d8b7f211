//! The IPOPT part of `benches/examples.rs`: IPOPT (hilltop-ipopt: tol 1e-6, mu_strategy
//! adaptive, MUMPS) on the same NLP and start point as Hilltop's SQP, measured in the same run;
//! the example table's extra columns, the variants table (pendulum and hanging_mass at N = 50,
//! 100, 200 in every scheme, from the file's guess and from the plain linear guess) and the
//! gait2d_predict N = 50 variant. Kept apart from the Hilltop columns so that either side can
//! change alone. Without IPOPT every part says it was skipped and the Hilltop numbers remain.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use hilltop_collocation::{CollocationNlp, Scheme, Transcription};
use hilltop_ipopt::{IpoptSettings, IpoptStatus};
use hilltop_problem::solve::{RunOptions, run_stages, status_name};
use hilltop_problem::{Problem, Stage, build_guess, build_ocp, load};

/// One IPOPT run of a problem (all its stages, each from the previous stage's IPOPT solution,
/// as `run_stages` chains Hilltop's).
#[derive(Clone, Debug)]
pub struct IpoptRun {
    /// IPOPT iterations summed over stages.
    pub iterations: usize,
    /// Final stage's status.
    pub status: IpoptStatus,
    /// Final objective.
    pub objective: f64,
    /// Wall time of the whole run: transcription, start point and solves (as Hilltop's column).
    pub wall: f64,
    /// Time in NLP callbacks.
    pub eval: f64,
}

/// The loaded IPOPT, or why the IPOPT columns are skipped.
pub struct IpoptColumns {
    lib: Result<&'static hilltop_ipopt::Ipopt, String>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The bench's IPOPT settings: tol 1e-6, mu_strategy adaptive, a stage's time limit as
/// `max_cpu_time`.
pub fn settings(time_limit: Option<f64>) -> IpoptSettings {
    IpoptSettings {
        tol: 1e-6,
        mu_strategy: "adaptive".into(),
        max_cpu_time: time_limit,
        ..IpoptSettings::default()
    }
}

/// `a / b` formatted, or `-`.
fn ratio(a: f64, b: f64) -> String {
    if a.is_finite() && b > 0.0 {
        format!("{:.2}", a / b)
    } else {
        "-".into()
    }
}

impl IpoptColumns {
    /// Loads IPOPT (or remembers why not, printing it).
    pub fn new() -> Self {
        let lib = hilltop_ipopt::library().map_err(|e| e.to_string());
        if let Err(e) = &lib {
            eprintln!("IPOPT columns skipped: {e}");
        }
        Self { lib }
    }

    /// Whether IPOPT runs.
    pub fn available(&self) -> bool {
        self.lib.is_ok()
    }

    /// The visible line for BENCHMARKS.md: what IPOPT runs with, or that it was skipped.
    pub fn preamble(&self) -> String {
        match &self.lib {
            Ok(l) => format!(
                "IPOPT columns: IPOPT ({}, MUMPS; hilltop-ipopt) on the identical NLP and start \
                 point, tol 1e-6, mu_strategy adaptive, each stage's `time_limit` as \
                 `max_cpu_time`; measured in the same runs as Hilltop's (run 1 Hilltop, run 1 \
                 IPOPT, run 2 ...), medians. Hilltop / IPOPT is the ratio of the median wall \
                 times (> 1: IPOPT is faster).\n",
                l.library_name()
            ),
            Err(e) => format!("**IPOPT columns skipped**: {e}.\n"),
        }
    }

    /// Runs IPOPT on every stage of `p` from the problem's guess; `Err` describes a setup
    /// failure.
    pub fn run(&self, p: &Problem) -> Option<Result<IpoptRun, String>> {
        let lib = self.lib.as_ref().ok()?;
        Some(run_ipopt(lib, p))
    }

    /// Header cells appended to the example table (empty without IPOPT).
    pub fn header(&self) -> (&'static str, &'static str) {
        if self.available() {
            (
                " IPOPT it | IPOPT status | IPOPT objective | IPOPT wall [s] | IPOPT evaluation [s] | Hilltop / IPOPT |",
                "---|---|---|---|---|---|",
            )
        } else {
            ("", "")
        }
    }

    /// Row cells for the example table: the runs' medians against Hilltop's median wall time.
    pub fn cells(&self, runs: &[Result<IpoptRun, String>], hilltop_wall: f64) -> String {
        if !self.available() {
            return String::new();
        }
        let ok: Vec<&IpoptRun> = runs.iter().filter_map(|r| r.as_ref().ok()).collect();
        let Some(last) = ok.last() else {
            let why = runs
                .iter()
                .find_map(|r| r.as_ref().err().cloned())
                .unwrap_or_else(|| "not run".into());
            return format!(" - | {why} | - | - | - | - |");
        };
        let wall = median(ok.iter().map(|r| r.wall).collect());
        let eval = median(ok.iter().map(|r| r.eval).collect());
        format!(
            " {} | {} | {:.4e} | {wall:.3} | {eval:.3} | {} |",
            last.iterations,
            last.status,
            last.objective,
            ratio(hilltop_wall, wall)
        )
    }
}

fn run_ipopt(lib: &hilltop_ipopt::Ipopt, p: &Problem) -> Result<IpoptRun, String> {
    let t0 = Instant::now();
    let ocp = build_ocp(p);
    let mut start = build_guess(p, &ocp, None)?;
    let mut run = IpoptRun {
        iterations: 0,
        status: IpoptStatus::InternalError,
        objective: f64::NAN,
        wall: 0.0,
        eval: 0.0,
    };
    for st in &p.stages {
        let mut nlp = CollocationNlp::new(&ocp, st.transcription).map_err(|e| e.to_string())?;
        let x0 = nlp.initial_guess(&start).map_err(|e| e.to_string())?;
        let sol = lib
            .solve(&mut nlp, &x0, &settings(st.settings.time_limit))
            .map_err(|e| e.to_string())?;
        run.iterations += sol.iterations;
        run.status = sol.status;
        run.objective = sol.objective;
        run.eval += sol.eval.total_time().as_secs_f64();
        start = nlp.trajectories(&sol.x);
        if !sol.status.is_success() {
            break;
        }
    }
    run.wall = t0.elapsed().as_secs_f64();
    Ok(run)
}

/// Which guess a variant starts from.
#[derive(Clone, Copy, PartialEq, Eq)]
enum GuessKind {
    /// The file's `[guess]` as written.
    File,
    /// The file's `[guess]` without `fibers = "equilibrium"` (fiber lengths as the values give
    /// them: 1.0 in both files).
    Plain,
}

impl GuessKind {
    fn name(self) -> &'static str {
        match self {
            GuessKind::File => "file",
            GuessKind::Plain => "plain linear",
        }
    }
}

struct Pair {
    hilltop: Option<(usize, String, bool, f64)>,
    hilltop_wall: f64,
    ipopt: Option<IpoptRun>,
    ipopt_wall: f64,
    note: String,
}

/// `runs` runs of Hilltop (`run_stages`) and IPOPT, alternating.
fn measure_pair(cols: &IpoptColumns, p: &Problem, runs: usize, label: &str) -> Pair {
    let (mut hw, mut iw) = (Vec::new(), Vec::new());
    let mut pair = Pair {
        hilltop: None,
        hilltop_wall: f64::NAN,
        ipopt: None,
        ipopt_wall: f64::NAN,
        note: String::new(),
    };
    for run in 0..runs {
        let t0 = Instant::now();
        match run_stages(p, None, &RunOptions::default()) {
            Ok(r) => {
                hw.push(t0.elapsed().as_secs_f64());
                let s = r.last();
                pair.hilltop = Some((
                    r.stages.iter().map(|s| s.stats.iterations).sum(),
                    status_name(&s.status),
                    r.success(p),
                    s.objective,
                ));
            }
            Err(e) => pair.note = format!("Hilltop failed to run: {e}"),
        }
        if let Some(r) = cols.run(p) {
            match r {
                Ok(r) => {
                    iw.push(r.wall);
                    pair.ipopt = Some(r);
                }
                Err(e) => pair.note = format!("IPOPT failed to run: {e}"),
            }
        }
        eprintln!(
            "{label} run {}: Hilltop {} in {:.3} s, IPOPT {} in {:.3} s",
            run + 1,
            pair.hilltop.as_ref().map_or("-".into(), |h| h.1.clone()),
            hw.last().copied().unwrap_or(f64::NAN),
            pair.ipopt
                .as_ref()
                .map_or("-".into(), |i| i.status.to_string()),
            iw.last().copied().unwrap_or(f64::NAN),
        );
    }
    if !hw.is_empty() {
        pair.hilltop_wall = median(hw);
    }
    if !iw.is_empty() {
        pair.ipopt_wall = median(iw);
    }
    pair
}

fn pair_cells(pair: &Pair) -> String {
    let h = pair.hilltop.as_ref().map_or_else(
        || " - | - | - | - |".to_string(),
        |(it, st, _, obj)| format!(" {it} | {st} | {obj:.6e} | {:.3} |", pair.hilltop_wall),
    );
    let i = pair.ipopt.as_ref().map_or_else(
        || " - | - | - | - |".to_string(),
        |r| {
            format!(
                " {} | {} | {:.6e} | {:.3} |",
                r.iterations, r.status, r.objective, pair.ipopt_wall
            )
        },
    );
    let rel = match (&pair.hilltop, &pair.ipopt) {
        (Some(h), Some(i)) => format!("{:.1e}", (h.3 - i.objective).abs() / i.objective.abs()),
        _ => "-".into(),
    };
    format!(
        "{h}{i} {} | {rel} |",
        ratio(pair.hilltop_wall, pair.ipopt_wall)
    )
}

const PAIR_HEADER: &str = "Hilltop it | Hilltop status | Hilltop objective | Hilltop wall [s] | IPOPT it | IPOPT status | IPOPT objective | IPOPT wall [s] | Hilltop / IPOPT | objective difference (relative) |";
const PAIR_RULE: &str = "---|---|---|---|---|---|---|---|---|---|";

fn selected(filters: &[String], name: &str) -> bool {
    filters.is_empty() || filters.iter().any(|f| name.contains(f.as_str()))
}

fn with_stage(mut p: Problem, scheme: Scheme, intervals: usize) -> Problem {
    let settings = p.stages[0].settings.clone();
    p.stages = vec![Stage {
        transcription: Transcription::new(scheme, intervals),
        settings,
    }];
    p
}

/// The variants section (markdown; empty when none is selected). Variants are selected by
/// `filters` as the examples are (substrings of `variants_hanging_mass`, `variants_pendulum`,
/// `gait2d_predict_n50`); those not selected are listed in `notes`.
pub fn variants(
    cols: &IpoptColumns,
    root: &Path,
    filters: &[String],
    runs: usize,
    notes: &mut String,
) -> String {
    let mut md = String::new();
    for v in [
        "variants_hanging_mass",
        "variants_pendulum",
        "gait2d_predict_n50",
    ] {
        if !selected(filters, v) {
            let _ = writeln!(
                notes,
                "- `{v}`: not selected on this run (filters {filters:?})"
            );
        }
    }
    let problems: Vec<&str> = ["hanging_mass", "pendulum"]
        .into_iter()
        .filter(|n| selected(filters, &format!("variants_{n}")))
        .collect();
    let gait = selected(filters, "gait2d_predict_n50");
    if problems.is_empty() && !gait {
        return md;
    }
    let _ = writeln!(
        md,
        "\n## Variants: both solvers on other meshes, schemes and guesses\n"
    );
    if !cols.available() {
        let _ = writeln!(md, "{}", cols.preamble());
    }
    if !problems.is_empty() {
        let _ = writeln!(
            md,
            "Each problem file with its one stage replaced by the scheme and mesh shown (file \
             solver settings), from the file's `[guess]` and from the plain linear guess (the same \
             `[guess]` without `fibers = \"equilibrium\"`: fiber lengths 1.0). {runs} runs each, \
             median wall times. \"Converged\" counts Hilltop `converged`/`acceptable` and IPOPT \
             `Solve_Succeeded`/`Solved_To_Acceptable_Level`; the last column compares the two \
             objectives (a large value: different local optima, or one did not converge).\n"
        );
        let _ = writeln!(md, "| problem | scheme | N | guess | {PAIR_HEADER}");
        let _ = writeln!(md, "|---|---|---|---|{PAIR_RULE}");
        let mut counts = [(0usize, 0usize, 0usize); 2];
        for name in &problems {
            let base = match load(&root.join(format!("problems/{name}.toml"))) {
                Ok(p) => p,
                Err(d) => {
                    let _ = writeln!(md, "| {name} | not loaded: {} |", d.headline());
                    continue;
                }
            };
            for (g, kind) in [GuessKind::File, GuessKind::Plain].into_iter().enumerate() {
                for n in [50, 100, 200] {
                    for scheme in Scheme::ALL {
                        let mut p = with_stage(base.clone(), scheme, n);
                        if kind == GuessKind::Plain {
                            p.guess.fiber_equilibrium = false;
                            p.guess.default_fibers.clear();
                        }
                        let label =
                            format!("{name} {} N = {n} {} guess", scheme.name(), kind.name());
                        let pair = measure_pair(cols, &p, runs, &label);
                        counts[g].0 += 1;
                        counts[g].1 += usize::from(pair.hilltop.as_ref().is_some_and(|h| h.2));
                        counts[g].2 +=
                            usize::from(pair.ipopt.as_ref().is_some_and(|i| i.status.is_success()));
                        let _ = writeln!(
                            md,
                            "| {name} | {} | {n} | {} |{}",
                            scheme.name(),
                            kind.name(),
                            pair_cells(&pair)
                        );
                        if !pair.note.is_empty() {
                            let _ = writeln!(md, "| | | | | {} |", pair.note);
                        }
                    }
                }
            }
        }
        let _ = writeln!(md);
        for (g, kind) in [GuessKind::File, GuessKind::Plain].into_iter().enumerate() {
            let (total, h, i) = counts[g];
            let ipopt = if cols.available() {
                format!("{i}/{total}")
            } else {
                "skipped".into()
            };
            let _ = writeln!(
                md,
                "- From the {} guess: converged: Hilltop {h}/{total}, IPOPT {ipopt}.",
                kind.name()
            );
        }
    }
    if gait {
        let _ = writeln!(
            md,
            "\n### gait2d_predict at N = 50 (`-- gait2d_predict_n50` runs it alone)\n\n\
             From the file's guess, file settings (its `time_limit` for both solvers: \
             `max_cpu_time` for IPOPT); one run each (minutes).\n"
        );
        match load(&root.join("problems/gait2d_predict.toml")) {
            Ok(base) => {
                let p = with_stage(base, Scheme::BackwardEuler, 50);
                let pair = measure_pair(cols, &p, 1, "gait2d_predict backward_euler N = 50");
                let _ = writeln!(md, "| problem | mesh | {PAIR_HEADER}");
                let _ = writeln!(md, "|---|---|{PAIR_RULE}");
                let _ = writeln!(
                    md,
                    "| gait2d_predict | backward_euler N = 50 |{}",
                    pair_cells(&pair)
                );
                if !pair.note.is_empty() {
                    let _ = writeln!(md, "\n{}", pair.note);
                }
            }
            Err(d) => {
                let _ = writeln!(md, "not loaded: {}", d.headline());
            }
        }
    }
    md
}
