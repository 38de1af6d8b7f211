//! The command line (clap derive). Each subcommand is one variant of [`Command`]; later issues add
//! `simulate` and `fit`. Exit codes: see [`crate::exit`].

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};

use crate::curves::{CurveInputs, write_curves};

/// Hilltop: direct-collocation trajectory optimization for Hill-muscle-driven planar models.
#[derive(Debug, Parser)]
#[command(name = "hilltop", version, about, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
#[non_exhaustive]
pub enum Command {
    /// Check a problem file and print its size (variables, constraints, nonzeros, goals).
    Check(CheckArgs),
    /// Solve a problem file; writes solution.sto, solution.csv, summary.json and SVG plots.
    Solve(SolveArgs),
    /// Write the chapter's muscle curves (Figs. 2-5) as CSV tables and SVG plots.
    Curves(CurvesArgs),
}

/// Arguments of `hilltop check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The problem file (TOML).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
}

/// Arguments of `hilltop solve`.
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// The problem file (TOML).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Output directory (created if missing; default `out/<problem name>`).
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Initial guess from this file (a previous solution.sto, any .sto/.mot, or .csv),
    /// replacing the problem's `[guess]`.
    #[arg(long, value_name = "FILE")]
    pub guess: Option<PathBuf>,
    /// Do not print the iteration table.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Arguments of `hilltop curves`.
#[derive(Debug, Args)]
pub struct CurvesArgs {
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR", required_unless_present = "list_muscles")]
    pub out: Option<PathBuf>,
    /// A muscle of the built-in library, e.g. `gait10dof18musc/soleus_r` (or an unambiguous
    /// muscle name such as `soleus`).
    #[arg(long, value_name = "NAME", conflicts_with = "params")]
    pub muscle: Option<String>,
    /// A TOML file of muscle parameters (fields of `MuscleParams`; missing ones take defaults).
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// List the library's muscle names and exit.
    #[arg(long, conflicts_with_all = ["muscle", "params"])]
    pub list_muscles: bool,
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Check(args) => check(args),
        Command::Solve(args) => solve(args),
        Command::Curves(args) => curves(args),
    }
}

fn check(args: CheckArgs) -> Result<()> {
    let p = crate::problem::load(&args.file).map_err(crate::exit::Failure::from)?;
    let s = crate::check::summary(&p)?;
    println!("hilltop check: {} is valid", args.file.display());
    print!("{s}");
    Ok(())
}

fn solve(args: SolveArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let p = crate::problem::load(&args.file).map_err(crate::exit::Failure::from)?;
    let guess = match &args.guess {
        Some(g) => Some(crate::solve::read_guess_file(g)?),
        None => None,
    };
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| crate::solve::default_out_dir(&p));
    crate::signal::install();
    let opts = crate::solve::RunOptions {
        verbose: !args.quiet,
    };
    let r = crate::solve::run_stages(&p, guess.as_ref(), &opts)?;
    let total = t0.elapsed();
    let files = crate::solve::write_outputs(&p, &r, &dir, total)?;
    crate::solve::print_summary(&p, &r, &dir, &files, total);
    match crate::solve::exit_code(&p, &r) {
        crate::exit::SUCCESS => Ok(()),
        crate::exit::INTERRUPTED => Err(crate::exit::Failure::Interrupted(format!(
            "interrupted; the current iterate is in {} (marked `interrupted`)",
            dir.display()
        ))
        .into()),
        _ => Err(crate::exit::Failure::Solver(format!(
            "the solver did not converge ({}: {}); the last iterate is in {} (marked `failed`)",
            crate::solve::status_name(&r.last().status),
            r.last().diagnostics.message,
            dir.display()
        ))
        .into()),
    }
}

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
    let inputs = CurveInputs::from_args(args.muscle.as_deref(), args.params.as_deref())?;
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
