//! The command line's types (clap derive): each subcommand is one variant of [`Command`];
//! `commands::run` runs them. Exit codes: see the `exit` module.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use hilltop_problem::simulate::Method;
use hilltop_sim::Interpolation;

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
    /// Simulate a problem's model forward under given excitations (a controls table or a
    /// solution); writes states and muscle outputs (.sto, CSV), SVG plots and summary.json.
    Simulate(SimulateArgs),
    /// Write the chapter's muscle curves (Figs. 2-5) as CSV tables and SVG plots.
    Curves(CurvesArgs),
    /// Fit muscle parameters to measured joint torques (a fit file); writes parameters with
    /// intervals, warnings, goodness of fit, plots and muscle-parameter files.
    Fit(FitArgs),
    /// Import an OpenSim 4.x model (.osim) as a Hilltop model file (TOML); prints what was not
    /// imported and every approximation with its size (docs/import.md).
    Import(crate::import::ImportArgs),
    /// Draw a solution (a `hilltop solve` output directory): animation.html (play/pause, time
    /// slider) and strobe.svg (key frames overlaid).
    ///
    /// The page is self-contained (inline SVG and JavaScript): the skeleton's segments, muscle
    /// paths coloured by activation, contact spheres, ground reaction force arrows and the
    /// ground; `animation.html#t=SECONDS` shows one time, paused.
    Animate(AnimateArgs),
}

/// Arguments of `hilltop fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// The fit file (TOML; see docs/fit-format.md).
    #[arg(value_name = "FILE", required_unless_present = "synthesize")]
    pub file: Option<PathBuf>,
    /// Output directory (created if missing; default `out/<file stem>-<hash of its path>`).
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Only print where the outputs went.
    #[arg(short, long)]
    pub quiet: bool,
    /// Write the synthetic demo trials (forward simulation with known parameters, 1% noise)
    /// into DIR instead of fitting.
    #[arg(long, value_name = "DIR", conflicts_with = "file")]
    pub synthesize: Option<PathBuf>,
}

/// Arguments of `hilltop check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The problem file (TOML).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Memory limit [GiB] for the estimated peak memory of a solve (default: 75% of physical
    /// memory); a problem estimated above it is refused (exit 3).
    #[arg(long, value_name = "GIB", value_parser = positive)]
    pub memory_limit: Option<f64>,
}

/// Arguments of `hilltop solve`.
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// The problem file (TOML).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Output directory, replaced as a whole by this run (default `out/<file stem>-<hash of
    /// the file's path>`).
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Initial guess from this file (a previous solution.sto, any .sto/.mot, or .csv),
    /// replacing the problem's `[guess]`.
    #[arg(long, value_name = "FILE", conflicts_with = "resume")]
    pub guess: Option<PathBuf>,
    /// Continue the run saved in DIR exactly (its resume.bin: stage, every variable and the
    /// multipliers); from a converged run the solve ends at iteration 0 or 1.
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// Replace the output folder even when it holds a converged run and this one fails or is
    /// interrupted (without it, such a run goes beside it: DIR.failed-<n>, DIR.interrupted-<n>).
    #[arg(long)]
    pub overwrite: bool,
    /// Do not print the iteration table.
    #[arg(short, long)]
    pub quiet: bool,
    /// Also write animation.html and strobe.svg (as `hilltop animate`).
    #[arg(long)]
    pub animate: bool,
    /// Memory limit [GiB] for the estimated peak memory (default: 75% of physical memory); a
    /// problem estimated above it is refused before anything large is allocated (exit 3).
    #[arg(long, value_name = "GIB", value_parser = positive)]
    pub memory_limit: Option<f64>,
}

/// Arguments of `hilltop animate`.
#[derive(Debug, Args)]
pub struct AnimateArgs {
    /// A `hilltop solve` output directory (summary.json, solution.sto).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// The problem file (default: `problem_file` of DIR/summary.json, a path relative to the
    /// directory `hilltop solve` ran in).
    #[arg(long, value_name = "FILE")]
    pub problem: Option<PathBuf>,
    /// Where to write the two files (default: DIR).
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// Arguments of `hilltop simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The problem file (TOML): its model, muscles and start values are used.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Controls table (.csv with a `time` column first, or .sto/.mot): one column per muscle
    /// excitation (`<muscle>_e` or `/forceset/<muscle>`) and actuator.
    #[arg(long, value_name = "CSV", required_unless_present = "from_solution")]
    pub controls: Option<PathBuf>,
    /// Take controls and initial state from a `hilltop solve` output directory (solution.sto).
    #[arg(long, value_name = "DIR", conflicts_with = "controls")]
    pub from_solution: Option<PathBuf>,
    /// Output directory, replaced as a whole (default: solve's default folder + `_simulation`).
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Integrator.
    #[arg(long, value_enum, default_value = "radau5")]
    pub integrator: MethodArg,
    /// Relative tolerance (default 1e-6).
    #[arg(long, value_name = "TOL", value_parser = positive)]
    pub rtol: Option<f64>,
    /// Absolute tolerance (default 1e-8).
    #[arg(long, value_name = "TOL", value_parser = positive)]
    pub atol: Option<f64>,
    /// End time [s] (default: the last control sample, or the solution's end).
    #[arg(long, value_name = "SECONDS")]
    pub t_end: Option<f64>,
    /// Output interval [s] (default: 500 intervals; the solution's nodes with --from-solution).
    #[arg(long, value_name = "SECONDS", value_parser = positive)]
    pub dt: Option<f64>,
    /// Interpolation of the controls (default: linear for a table; for a solution the
    /// scheme's: zero-order hold for backward Euler and midpoint, linear for trapezoidal).
    #[arg(long, value_enum)]
    pub interpolation: Option<InterpolationArg>,
    /// Print only errors.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Arguments of `hilltop curves`.
#[derive(Debug, Args)]
pub struct CurvesArgs {
    /// Output directory (created if missing).
    #[arg(
        short = 'o',
        long,
        value_name = "DIR",
        required_unless_present = "list_muscles"
    )]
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

/// Integrator choice on the command line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Explicit Dormand-Prince 5(4).
    Dopri5,
    /// Implicit Radau IIA order 5 (stiff tendons).
    #[default]
    Radau5,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Dopri5 => Method::Dopri5,
            MethodArg::Radau5 => Method::Radau5,
        }
    }
}

/// Interpolation of a controls table on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum InterpolationArg {
    /// Piecewise linear between samples.
    Linear,
    /// Sample k's value held on `[t_k, t_(k+1))`.
    #[value(name = "zero-order-hold", alias = "zoh")]
    ZeroOrderHold,
}

impl From<InterpolationArg> for Interpolation {
    fn from(i: InterpolationArg) -> Self {
        match i {
            InterpolationArg::Linear => Interpolation::Linear,
            InterpolationArg::ZeroOrderHold => Interpolation::ZeroOrderHold,
        }
    }
}

/// A finite number > 0 (tolerances, intervals): refused on the command line, not later.
fn positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("{v} is not a finite number > 0")),
        Err(_) => Err(format!(
            "`{s}` is not a number (expected a finite number > 0)"
        )),
    }
}
