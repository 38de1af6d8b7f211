//! Harness bench: solves every example problem (`problems/*.toml`) three times with the release
//! profile and writes `BENCHMARKS.md`: NLP sizes, SQP and QP iterations, and the wall time split
//! into evaluation (NLP callbacks: values, Jacobians, Hessians) / QP (Clarabel) / other (the
//! SQP's own work), medians of the three runs. `cargo bench -p hilltop --bench examples`
//! (`-- <name> [<name> ...]` to run only problems whose file name contains one of them;
//! `benches/examples_notes.md` is appended to the output). IPOPT on the same NLPs (columns, the
//! variants table, gait2d_predict at N = 50: `-- gait2d_predict_n50`) is in
//! `support/ipopt_columns.rs`; without IPOPT those parts say they were skipped.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use hilltop_problem::load;
use hilltop_problem::solve::{RunOptions, run_stages, status_name};

#[path = "support/ipopt_columns.rs"]
mod ipopt_columns;
use ipopt_columns::IpoptColumns;

const RUNS: usize = 3;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let mut all: Vec<_> = std::fs::read_dir(root.join("problems"))
        .expect("problems/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    all.sort();
    let mut notes = String::new();
    // Fit files are `hilltop fit` inputs, not `hilltop solve` problems.
    all.retain(|p| {
        let name = p.file_stem().unwrap().to_string_lossy().into_owned();
        let fit = name.starts_with("fit_");
        if fit {
            let _ = writeln!(notes, "- `{name}`: a `hilltop fit` input (see the notes)");
        }
        !fit
    });
    let ipopt = IpoptColumns::new();
    let (files, skipped): (Vec<_>, Vec<_>) = all.into_iter().partition(|p| {
        let n = p.file_name().unwrap().to_string_lossy().into_owned();
        filters.is_empty() || filters.iter().any(|f| n.contains(f.as_str()))
    });
    for p in &skipped {
        let name = p.file_stem().unwrap().to_string_lossy();
        let _ = writeln!(
            notes,
            "- `{name}`: not selected on this run (filters {filters:?})"
        );
    }
    let mut table = String::new();
    let mut tails = String::new();
    for f in &files {
        let name = f.file_stem().unwrap().to_string_lossy().into_owned();
        let p = match load(f) {
            Ok(p) => p,
            Err(d) => {
                let _ = writeln!(notes, "- `{name}`: not run: {}", d.headline());
                eprintln!("{name}: not run: {}", d.headline());
                continue;
            }
        };
        let mut wall = Vec::new();
        let (mut ev, mut qp, mut other, mut setup) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut last = None;
        let mut ipopt_runs = Vec::new();
        for run in 0..RUNS {
            let t0 = Instant::now();
            let r = match run_stages(&p, None, &RunOptions::default()) {
                Ok(r) => r,
                Err(e) => {
                    let _ = writeln!(notes, "- `{name}`: failed to run: {e}");
                    break;
                }
            };
            wall.push(t0.elapsed().as_secs_f64());
            ev.push(
                r.stages
                    .iter()
                    .map(|s| s.stats.eval_time.as_secs_f64())
                    .sum(),
            );
            qp.push(r.stages.iter().map(|s| s.stats.qp_time.as_secs_f64()).sum());
            other.push(
                r.stages
                    .iter()
                    .map(|s| s.stats.other_time().as_secs_f64())
                    .sum(),
            );
            setup.push(r.stages.iter().map(|s| s.setup_time.as_secs_f64()).sum());
            eprintln!(
                "{name} run {}: {} in {:.3} s",
                run + 1,
                status_name(&r.last().status),
                wall[wall.len() - 1]
            );
            if let Some(i) = ipopt.run(&p) {
                match &i {
                    Ok(i) => eprintln!(
                        "{name} run {}: IPOPT {} in {:.3} s",
                        run + 1,
                        i.status,
                        i.wall
                    ),
                    Err(e) => eprintln!("{name} run {}: IPOPT failed to run: {e}", run + 1),
                }
                ipopt_runs.push(i);
            }
            last = Some(r);
        }
        let Some(r) = last else { continue };
        let s = r.last();
        let stages = if r.stages.len() > 1 {
            format!(" ({} stages)", r.stages.len())
        } else {
            String::new()
        };
        let ipopt_cells = ipopt.cells(&ipopt_runs, median(wall.clone()));
        let per_it: Vec<f64> = r
            .stages
            .iter()
            .flat_map(|s| s.qp_history.iter().skip(1).map(|&q| q as f64))
            .collect();
        let qp_median = if per_it.is_empty() {
            0.0
        } else {
            median(per_it)
        };
        if ["pendulum", "arm26_reach", "gait2d_track"].contains(&name.as_str()) {
            let e = &r.last().kkt_history;
            let tail = &e[e.len().saturating_sub(6)..];
            let cells: Vec<String> = tail.iter().map(|v| format!("{v:.1e}")).collect();
            let ratios: Vec<String> = tail
                .windows(2)
                .map(|w| format!("{:.2}", w[1] / w[0]))
                .collect();
            let _ = writeln!(
                tails,
                "| {name} | {} | {} |",
                cells.join(", "),
                ratios.join(", ")
            );
        }
        let _ = writeln!(
            table,
            "| {name} | {} N = {}{stages} | {} | {} | {} | {} | {} | {} | {qp_median} | {} | {:.4e} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |{ipopt_cells}",
            s.transcription.scheme.name(),
            s.transcription.intervals,
            s.sizes.variables,
            s.sizes.constraints,
            s.sizes.jacobian_nnz,
            s.sizes.hessian_nnz,
            r.stages.iter().map(|s| s.stats.iterations).sum::<usize>(),
            r.stages
                .iter()
                .map(|s| s.stats.qp_iterations)
                .sum::<usize>(),
            status_name(&s.status),
            s.objective,
            median(wall),
            median(setup),
            median(ev),
            median(qp),
            median(other),
        );
    }
    let mut md = String::new();
    let _ = writeln!(md, "# Benchmarks: example problems\n");
    let _ = writeln!(
        md,
        "Generated by `cargo bench -p hilltop --bench examples` (release profile; {RUNS} runs per \
         problem, medians). Machine: shared, 2 cores; figures are indicative only. Columns: NLP \
         sizes of the final stage (variables, constraint rows, stored Jacobian and upper-triangle \
         Hessian nonzeros), SQP iterations and Clarabel interior-point iterations summed over \
         stages, the median of Clarabel iterations per SQP iteration (0: the active-set solve \
         answered without Clarabel), final status and objective, wall time of the whole run, and its split: setup \
         (transcription patterns and start point), evaluation (NLP callbacks), QP (Clarabel), \
         other (SQP linear algebra, line search, scaling).\n"
    );
    let _ = writeln!(md, "{}", ipopt.preamble());
    let (ipopt_header, ipopt_rule) = ipopt.header();
    let _ = writeln!(
        md,
        "| problem | mesh | variables | constraints | Jacobian nnz | Hessian nnz | SQP it | QP it | QP it / SQP it (median) | status | objective | wall [s] | setup [s] | evaluation [s] | QP [s] | other [s] |{ipopt_header}"
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|{ipopt_rule}"
    );
    md.push_str(&table);
    if !tails.is_empty() {
        let _ = writeln!(
            md,
            "\nLocal convergence: the last six scaled KKT errors of the final stage (one run) and \
             their ratios `e_(k+1) / e_k` (linear convergence at rate r keeps them near r; \
             superlinear drives them to 0).\n\n| problem | last KKT errors | ratios |\n|---|---|---|"
        );
        md.push_str(&tails);
    }
    let variants = ipopt_columns::variants(&ipopt, root, &filters, RUNS, &mut notes);
    if !notes.is_empty() {
        let _ = writeln!(md, "\nNot benchmarked:\n\n{notes}");
    }
    md.push_str(&variants);
    // Hand-written remarks (measurements outside this harness), kept across regenerations.
    if let Ok(extra) = std::fs::read_to_string(root.join("benches/examples_notes.md")) {
        md.push('\n');
        md.push_str(&extra);
    }
    let out = root.join("BENCHMARKS.md");
    std::fs::write(&out, &md).expect("write BENCHMARKS.md");
    print!("{md}");
    eprintln!("wrote {}", out.display());
}
