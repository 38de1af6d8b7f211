//! The command line (clap derive). Each subcommand is one variant of [`Command`]; later issues add
//! `check`, `solve`, `simulate` and `fit`.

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
    /// Write the chapter's muscle curves (Figs. 2-5) as CSV tables and SVG plots.
    Curves(CurvesArgs),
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
        Command::Curves(args) => curves(args),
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
