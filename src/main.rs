//! The `hilltop` binary: parse the command line, run, report errors; exit codes in
//! [`hilltop::exit`].

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = hilltop::cli::Cli::parse();
    match hilltop::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(hilltop::exit::code_of(&e))
        }
    }
}
