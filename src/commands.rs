//! Running the commands: each handler loads its input with hilltop-problem or hilltop-fit,
//! calls the library, prints what the user sees and maps failures to exit codes
//! ([`crate::exit`]).

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Result;
use hilltop_problem::Problem;
use hilltop_problem::animate::{Scene, load_solution_dir};
use hilltop_problem::animation;
use hilltop_problem::curves::{CurveInputs, write_curves};
use hilltop_problem::exit::Failure;
use hilltop_problem::simulate::{self, ControlSource, SimulateOptions};
use hilltop_problem::solve::{self, RunResult};

use crate::cli::{AnimateArgs, CheckArgs, Cli, Command, CurvesArgs, SimulateArgs, SolveArgs};

/// The loader's warnings (`Problem::warnings`), on stderr.
fn print_warnings(p: &Problem) {
    for w in &p.warnings {
        eprintln!("warning: {w}");
    }
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Check(args) => check(args),
        Command::Solve(args) => solve(args),
        Command::Simulate(args) => simulate(&args),
        Command::Curves(args) => curves(args),
        Command::Fit(a) => fit(
            a.file.as_deref(),
            a.out.as_deref(),
            a.quiet,
            a.synthesize.as_deref(),
        ),
        Command::Import(a) => crate::import::run_command(&a),
        Command::Animate(a) => animate(&a),
    }
}

/// `hilltop check`: load, transcribe, print the summary.
fn check(args: CheckArgs) -> Result<()> {
    let p = hilltop_problem::load(&args.file).map_err(Failure::from)?;
    print_warnings(&p);
    // Before the real transcription, which is what would not fit.
    let limit = memory_limit(args.memory_limit);
    let ocp = hilltop_problem::build_ocp(&p);
    let est = hilltop_problem::memory::check_limit(&p, &ocp, &limit)?;
    let s = crate::check::summary(&p, &ocp)?;
    println!("hilltop check: {} is valid", args.file.display());
    print!("{s}");
    let peak = est.iter().map(|e| e.bytes).max().unwrap_or(0);
    // The default limit depends on the machine; the line does not (golden outputs).
    let lim = match args.memory_limit {
        Some(g) => format!("--memory-limit {g} GiB"),
        None => "75% of physical memory; --memory-limit GIB".into(),
    };
    println!(
        "memory      estimated peak {:.3} GiB for a solve (limit: {lim})",
        peak as f64 / hilltop_problem::memory::GIB
    );
    Ok(())
}

/// `--memory-limit GIB` or the default (75% of physical memory).
fn memory_limit(gib: Option<f64>) -> hilltop_problem::memory::MemoryLimit {
    gib.map_or_else(
        hilltop_problem::memory::MemoryLimit::default_limit,
        hilltop_problem::memory::MemoryLimit::gib,
    )
}

/// `hilltop solve`: load, solve every stage, write the outputs, print the summary. Exit codes: 3
/// for bad input, 4 when the solver does not converge, 5 on Ctrl-C (outputs written).
fn solve(args: SolveArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let p = hilltop_problem::load(&args.file).map_err(Failure::from)?;
    print_warnings(&p);
    let guess = match &args.guess {
        Some(g) => Some(solve::read_guess_file(g)?),
        None => None,
    };
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| solve::default_out_dir(&p));
    check_out(&dir)?;
    let resume = match &args.resume {
        Some(d) => Some(std::sync::Arc::new(solve::read_resume(d)?)),
        None => None,
    };
    crate::signal::install();
    let opts = solve::RunOptions {
        verbose: !args.quiet,
        cancel: Some(crate::signal::flag()),
        memory_limit: Some(memory_limit(args.memory_limit)),
        resume: resume.clone(),
    };
    let r = solve::run_stages(&p, guess.as_ref(), &opts)?;
    let total = t0.elapsed();
    let resim = solve::resimulation_summary(&p, &r);
    let mut w = solve::write_outputs_with(&p, &r, &dir, total, args.overwrite, &resim)?;
    if args.animate {
        let tr = r.last().trajectories.first();
        let scene = tr
            .map(|tr| Scene::of_problem(&p, tr))
            .transpose()
            .map_err(anyhow::Error::msg)?;
        if let Some(scene) = scene {
            w.files.extend(animation::write(&scene, &w.dir)?);
        }
    }
    print_summary(&p, &r, &w.dir, &w.files, total);
    println!("  re-simulation: {}", resim.verdict_line());
    if resim.deviates() {
        // Exit 0 (the optimum itself converged); the verdict is a warning and `deviates` in
        // summary.json (docs/simulate.md).
        eprintln!(
            "WARNING: the re-simulation of the optimal controls deviates from the solution ({}); the solution is not a trustworthy trajectory of the model: refine the mesh or use midpoint or trapezoidal (summary.json `resimulation`; thresholds in `[resimulation]`)",
            resim.verdict_line().trim_start_matches("DEVIATES: ")
        );
    }
    if let Some(at) = &resim.path_range {
        eprintln!(
            "WARNING: the re-simulation leaves a fitted path's valid range at {at}; muscle lengths and moment arms there are extrapolated"
        );
    }
    if let (Some(src), Some(g)) = (&r.guess_sources, &args.guess) {
        println!(
            "  {}",
            hilltop_problem::describe_guess(&g.display().to_string(), src)
        );
    }
    if let Some(rs) = &resume {
        println!(
            "  resumed from {}: stage {}/{}, every variable and multiplier as saved (run {})",
            rs.file,
            rs.stage + 1,
            rs.stages,
            rs.status
        );
    }
    if w.kept_beside {
        println!(
            "  {} holds a converged run, kept; this run went to {} (--overwrite replaces it)",
            dir.display(),
            w.dir.display()
        );
    }
    let dir = w.dir;
    match solve::exit_code(&p, &r) {
        crate::exit::SUCCESS => Ok(()),
        crate::exit::INTERRUPTED => Err(Failure::Interrupted(format!(
            "interrupted; the current iterate is in {} (marked `interrupted`)",
            dir.display()
        ))
        .into()),
        _ => Err(Failure::Solver(format!(
            "the solver did not converge ({}: {}); the last iterate is in {} (marked `failed`)",
            solve::status_name(&r.last().status),
            r.last().diagnostics.message,
            dir.display()
        ))
        .into()),
    }
}

/// `hilltop animate`: read a solve output directory, write animation.html and strobe.svg.
/// Exit code 3 when the directory, its summary, solution or problem file is unusable.
fn animate(args: &AnimateArgs) -> Result<()> {
    let solved = load_solution_dir(&args.dir, args.problem.as_deref())?;
    for w in &solved.warnings {
        eprintln!("warning: {w}");
    }
    let p = &solved.problem;
    let scene = Scene::of_problem(p, &solved.trajectory).map_err(|m| {
        Failure::from(hilltop_problem::Diagnostic::file(
            &args.dir.join("solution.sto").display().to_string(),
            m,
        ))
    })?;
    let out = args.out.as_deref().unwrap_or(&args.dir);
    let files = animation::write(&scene, out)?;
    let t = |k: usize| scene.frames.get(k).map_or(0.0, |f| f.time);
    println!(
        "hilltop animate {}: {} frames, t = {} .. {} s; wrote {} to {}",
        p.name,
        scene.frames.len(),
        t(0),
        t(scene.frames.len().saturating_sub(1)),
        files.join(", "),
        out.display()
    );
    if !scene.undrawn_muscles.is_empty() {
        println!(
            "  not drawn (no path geometry): {}",
            scene.undrawn_muscles.join(", ")
        );
    }
    Ok(())
}

/// An output folder must be new, empty or an earlier run's (exit 3 otherwise, before any work).
fn check_out(dir: &Path) -> Result<()> {
    hilltop_problem::output::check_target(dir).map_err(|e| {
        Failure::Input(Box::new(hilltop_problem::Diagnostic::file(
            "--out",
            e.to_string(),
        )))
    })?;
    Ok(())
}

/// `hilltop curves`: the chapter's muscle curves.
fn curves(args: CurvesArgs) -> Result<()> {
    if args.list_muscles {
        for name in hilltop_muscle::library::names() {
            println!("{name}");
        }
        return Ok(());
    }
    let Some(out) = args.out else {
        anyhow::bail!("--out DIR is required");
    };
    // Bad input is exit 3 as in the other commands, named by the argument it came from.
    let arg = if args.muscle.is_some() {
        "--muscle"
    } else {
        "--params"
    };
    let inputs =
        CurveInputs::from_args(args.muscle.as_deref(), args.params.as_deref()).map_err(|e| {
            Failure::Input(Box::new(hilltop_problem::Diagnostic::file(
                arg,
                e.to_string(),
            )))
        })?;
    let files = write_curves(&out, &inputs)?;
    println!(
        "hilltop curves ({}): wrote {} files to {}",
        inputs.label,
        files.len(),
        out.display()
    );
    for f in files {
        println!("  {}", f.display());
    }
    Ok(())
}

/// Prints the human summary of a run to standard output.
fn print_summary(p: &Problem, r: &RunResult, dir: &Path, files: &[String], total: Duration) {
    let last = r.last();
    println!(
        "hilltop solve {}: {} after {} SQP iterations ({} QP iterations) in {:.3} s",
        p.name,
        if r.interrupted {
            "interrupted".to_string()
        } else {
            solve::status_name(&last.status)
        },
        r.stages.iter().map(|s| s.stats.iterations).sum::<usize>(),
        r.stages
            .iter()
            .map(|s| s.stats.qp_iterations)
            .sum::<usize>(),
        total.as_secs_f64()
    );
    if !last.diagnostics.message.is_empty() {
        println!("  {}", last.diagnostics.message);
    }
    println!(
        "  objective {:.10e}   max constraint violation {:.2e}   KKT error {:.2e}",
        last.objective, last.kkt.constraint_violation, last.kkt.overall
    );
    for g in &p.goals {
        let v: f64 = last
            .breakdown
            .iter()
            .filter(|(n, _)| *n == g.name)
            .map(|(_, v)| v)
            .sum();
        println!("  goal {:<24} {:>16.10e}  (weight {})", g.name, v, g.weight);
    }
    if let Some(c) = last
        .trajectories
        .first()
        .and_then(|tr| hilltop_problem::grf::problem_comparison(p, tr))
    {
        let parts: Vec<String> = c.rms.iter().map(|(l, v)| format!("{l} {v:.1}")).collect();
        println!(
            "  ground reaction RMS vs {} [N; m, N m]: {}",
            c.file,
            parts.join(", ")
        );
    }
    if r.stages.len() > 1 || p.stages.len() > 1 {
        for (k, s) in r.stages.iter().enumerate() {
            println!(
                "  stage {}/{}: {} N = {}: {} in {} iterations, objective {:.10e}",
                r.first_stage + k + 1,
                p.stages.len(),
                s.transcription.scheme.name(),
                s.transcription.intervals,
                solve::status_name(&s.status),
                s.stats.iterations,
                s.objective
            );
        }
    }
    for ph in solve::phase_times(p, r) {
        if let Some((lo, hi)) = ph.bounds {
            println!(
                "  phase {}: final time {:.6} s (free duration in [{lo}, {hi}] s)",
                ph.name, ph.final_time
            );
        }
    }
    let s = &last.stats;
    println!(
        "  time: evaluation {:.3} s, QP {:.3} s, other {:.3} s",
        s.eval_time.as_secs_f64(),
        s.qp_time.as_secs_f64(),
        s.other_time().as_secs_f64()
    );
    println!(
        "  wrote {} files to {}: {}",
        files.len(),
        dir.display(),
        files.join(", ")
    );
}

/// `hilltop simulate`: load, simulate, write, print a summary. Exit codes: 3 for bad input, 4
/// when the integration stops before the end time (outputs written, marked `failed`).
fn simulate(args: &SimulateArgs) -> Result<()> {
    let p = hilltop_problem::load(&args.file).map_err(Failure::from)?;
    let controls = match (&args.controls, &args.from_solution) {
        (Some(c), _) => ControlSource::Table(c.clone()),
        (None, Some(d)) => ControlSource::Solution(d.clone()),
        (None, None) => anyhow::bail!("expected --controls FILE or --from-solution DIR"),
    };
    let opts = SimulateOptions {
        controls,
        interpolation: args.interpolation.map(hilltop_sim::Interpolation::from),
        method: args.integrator.into(),
        rtol: args.rtol,
        atol: args.atol,
        t_end: args.t_end,
        dt: args.dt,
    };
    let dir = args.out.clone().unwrap_or_else(|| {
        let mut d = solve::default_out_dir(&p).into_os_string();
        d.push("_simulation");
        PathBuf::from(d)
    });
    check_out(&dir)?;
    print_warnings(&p);
    let run = simulate::run(&p, &opts)?;
    if let Some((t, v)) = &run.path_range {
        eprintln!(
            "WARNING: at t = {t} s the simulation leaves a fitted path's valid range: {v}; muscle lengths and moment arms there are extrapolated"
        );
    }
    if let Some(status) = run.unconverged_source() {
        eprintln!(
            "WARNING: the source solution {} is marked `{status}`, not `converged`: its controls are the solver's last iterate, not an optimum",
            run.controls_file
        );
    }
    let w = simulate::write_outputs(&p, &run, &dir)?;
    let (dir, files) = (w.dir, w.files);
    let r = &run.result;
    if !args.quiet {
        println!(
            "hilltop simulate {}: {} ({}, t = {} .. {} s) in {:.3} s",
            p.name,
            r.status,
            simulate::method_name(&run.settings),
            r.times.first().copied().unwrap_or(f64::NAN),
            r.t_final,
            run.wall.as_secs_f64()
        );
        println!(
            "  {} steps ({} accepted, {} rejected), {} rhs and {} Jacobian evaluations",
            r.stats.steps,
            r.stats.accepted,
            r.stats.rejected,
            r.stats.rhs_evals,
            r.stats.jacobian_evals
        );
        println!(
            "  wrote {} files to {}: {}",
            files.len(),
            dir.display(),
            files.join(", ")
        );
    }
    if simulate::success(&run) {
        Ok(())
    } else {
        Err(Failure::Solver(format!(
            "the simulation stopped early ({}); the states up to t = {} s are in {} (marked `failed`)",
            r.status,
            r.t_final,
            dir.display()
        ))
        .into())
    }
}

/// `hilltop fit`: with `synthesize`, write the synthetic trials there; otherwise load `file`,
/// fit, write the outputs into `out` (default `out/<file stem>-<hash>` as for `solve`) and
/// print the summary. Bad input
/// exits with code 3, a fit that does not converge with code 4 (outputs written).
fn fit(
    file: Option<&std::path::Path>,
    out: Option<&std::path::Path>,
    quiet: bool,
    synthesize: Option<&std::path::Path>,
) -> anyhow::Result<()> {
    if let Some(dir) = synthesize {
        // Bad input is exit 3 as in the other commands: the argument must name a directory.
        if let Some(f) = dir.ancestors().find(|a| a.exists()).filter(|a| !a.is_dir()) {
            return Err(Failure::Input(Box::new(hilltop_problem::Diagnostic::file(
                "--synthesize",
                format!(
                    "`{}` is not a directory; expected a directory (created if missing) for the synthetic trials",
                    f.display()
                ),
            )))
            .into());
        }
        let files = hilltop_fit::synth::write(dir)?;
        println!(
            "hilltop fit --synthesize: wrote {} files to {}",
            files.len(),
            dir.display()
        );
        return Ok(());
    }
    let Some(file) = file else {
        anyhow::bail!("expected a fit file: hilltop fit FILE [-o DIR]");
    };
    let p = hilltop_fit::load(file).map_err(Failure::from)?;
    let r = hilltop_fit::fit(&p).map_err(|e| Failure::Solver(format!("fit failed: {e}")))?;
    let dir = out
        .map(|d| d.to_path_buf())
        .unwrap_or_else(|| solve::default_out_dir_for(file, &p.name));
    check_out(&dir)?;
    let files = hilltop_fit::report::write(&p, &r, &dir)?;
    let dir = files
        .first()
        .and_then(|f| f.parent())
        .map_or(dir.clone(), Path::to_path_buf);
    if !quiet {
        print!("{}", hilltop_fit::report::text(&p, &r));
    }
    for w in r.warnings.iter().filter(|w| w.kind == "poor_fit") {
        eprintln!("WARNING: {}", w.message);
    }
    println!("wrote {} files to {}", files.len(), dir.display());
    if r.success {
        Ok(())
    } else {
        Err(Failure::Solver(format!(
            "the fit did not converge ({}); the last iterate is in {}",
            r.status,
            dir.display()
        ))
        .into())
    }
}
