//! The README's library example: load a fit file, fit, print the parameters, write the report.
//! Run from the repository root: `cargo run -p hilltop-fit --example fit_file`.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let problem = hilltop_fit::load("problems/fit_synthetic.toml".as_ref())?;
    let result = hilltop_fit::fit(&problem)?;
    for p in &result.params {
        println!(
            "{} = {} +- {:?} (95% interval {:?})",
            p.name, p.value, p.se, p.interval
        );
    }
    hilltop_fit::report::write(&problem, &result, "out/fit_synthetic".as_ref())?;
    Ok(())
}
