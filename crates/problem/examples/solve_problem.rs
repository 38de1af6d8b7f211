//! The README's library example: load a problem file, solve it, print the trajectory, write the
//! outputs. Run from the repository root: `cargo run -p hilltop-problem --example solve_problem`.

use hilltop_problem::solve::{RunOptions, run_stages};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let problem = hilltop_problem::load("problems/hanging_mass.toml".as_ref())?; // file:line:column errors
    let run = run_stages(&problem, None, &RunOptions::default())?;
    assert!(run.success(&problem));
    let tr = &run.last().trajectories[0]; // the first (only) phase
    let y = tr.state_names.iter().position(|n| n == "y").unwrap(); // depth of the mass [m]
    for (t, x) in tr.time.iter().zip(&tr.states) {
        println!("{t:.3} s  y = {:.4} m", x[y]);
    }
    hilltop_problem::solve::write_outputs(
        &problem,
        &run,
        "out/hanging_mass".as_ref(),
        Default::default(),
    )?;
    Ok(())
}
