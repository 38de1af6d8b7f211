//! `hilltop import`: an OpenSim `.osim` model to a Hilltop model file (hilltop-osim does the
//! work; this is the command-line shell: arguments, printing, writing).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use hilltop_osim::{ImportSettings, OsimError, Plane};

/// Arguments of `hilltop import`.
#[derive(Debug, Args)]
pub struct ImportArgs {
    /// The OpenSim model (.osim, OpenSim 4.x).
    #[arg(value_name = "MODEL.osim")]
    pub file: PathBuf,
    /// The model file to write (TOML; default: the input with extension .toml).
    #[arg(short = 'o', long = "out", value_name = "MODEL.toml")]
    pub out: Option<PathBuf>,
    /// Coordinates to keep (comma-separated); the others are locked at their defaults.
    #[arg(long, value_name = "A,B,...", value_delimiter = ',')]
    pub keep: Option<Vec<String>>,
    /// Keep the coordinates moving in this plane (3D models).
    #[arg(long, value_name = "PLANE", value_parser = ["sagittal"], conflicts_with = "keep")]
    pub plane: Option<String>,
    /// Lock a coordinate at a value (rad or m), e.g. `--lock lumbar=0.17`; repeatable.
    #[arg(long, value_name = "NAME=VALUE", value_parser = name_value)]
    pub lock: Vec<(String, f64)>,
    /// Override a coordinate's range (also the fit range of polynomial paths), e.g.
    /// `--range knee_angle_r=-1.4,0.15`; repeatable.
    #[arg(long, value_name = "NAME=MIN,MAX", value_parser = name_range)]
    pub range: Vec<(String, [f64; 2])>,
    /// Set a kept coordinate's default value (rad or m), e.g. `--default pelvis_ty=0.946`;
    /// repeatable. Only the written default changes (merging and fits use the source's pose).
    #[arg(long = "default", value_name = "NAME=VALUE", value_parser = name_value)]
    pub defaults: Vec<(String, f64)>,
    /// Fail on any warning (unsupported or dropped elements).
    #[arg(long)]
    pub strict: bool,
    /// Model name (default: the source's).
    #[arg(long)]
    pub name: Option<String>,
    /// Print only where the model went.
    #[arg(short, long)]
    pub quiet: bool,
}

/// A finite number (clap value parsers: a bad value is a command-line error, exit 2).
fn number(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("`{s}` is not a finite number"))
}

/// `NAME=VALUE`.
fn name_value(s: &str) -> Result<(String, f64), String> {
    let (n, v) = s
        .split_once('=')
        .ok_or_else(|| "expected NAME=VALUE".to_string())?;
    Ok((n.trim().to_string(), number(v)?))
}

/// `NAME=MIN,MAX`.
fn name_range(s: &str) -> Result<(String, [f64; 2]), String> {
    let (n, lo, hi) = s
        .split_once('=')
        .and_then(|(n, v)| v.split_once(',').map(|(lo, hi)| (n, lo, hi)))
        .ok_or_else(|| "expected NAME=MIN,MAX".to_string())?;
    Ok((n.trim().to_string(), [number(lo)?, number(hi)?]))
}

/// Settings from the command line.
pub fn settings(a: &ImportArgs) -> ImportSettings {
    ImportSettings {
        keep: a.keep.clone(),
        plane: a.plane.as_ref().map(|_| Plane::Sagittal),
        lock: a.lock.iter().cloned().collect(),
        ranges: a.range.iter().cloned().collect(),
        defaults: a.defaults.iter().cloned().collect(),
        strict: a.strict,
        name: a.name.clone(),
        ..Default::default()
    }
}

/// Runs `hilltop import`.
pub fn run_command(a: &ImportArgs) -> Result<()> {
    let s = settings(a);
    let shown = a.file.display().to_string();
    let input =
        |m: String| crate::exit::Failure::from(hilltop_problem::Diagnostic::file(&shown, m));
    let text = std::fs::read_to_string(&a.file)
        .map_err(|e| input(format!("cannot read the model: {e}")))?;
    let name = a
        .file
        .file_name()
        .map_or(shown.clone(), |n| n.to_string_lossy().into_owned());
    let imp = match hilltop_osim::import(&text, &name, &s) {
        Ok(i) => i,
        Err(OsimError::Strict(ws)) => {
            for w in &ws {
                eprintln!("warning: {w}");
            }
            return Err(input(format!("--strict: {} warning(s) (listed above)", ws.len())).into());
        }
        Err(e) => return Err(input(e.to_string()).into()),
    };
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| a.file.with_extension("toml"));
    let toml = imp.to_toml()?;
    hilltop_problem::output::write_atomic(&out, toml.as_bytes())
        .with_context(|| format!("cannot write {}", out.display()))?;
    if !a.quiet {
        for w in &imp.report.warnings {
            println!("warning: {w}");
        }
        for ap in &imp.report.approximations {
            println!("approximation: {ap}");
        }
        let d = &imp.description;
        println!(
            "hilltop import: {} -> {} ({} coordinates, {} bodies, {} muscles, {} contacts, {} \
             actuators; {} warnings, {} approximations)",
            shown,
            display(&out),
            d.joints.iter().map(|j| j.coordinates.len()).sum::<usize>(),
            d.bodies.len(),
            d.muscles.len(),
            d.contacts.len(),
            d.actuators.len(),
            imp.report.warnings.len(),
            imp.report.approximations.len()
        );
    } else {
        println!("{}", display(&out));
    }
    Ok(())
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
