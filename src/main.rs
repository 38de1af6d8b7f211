//! The `hilltop` binary: parse the command line, run, report errors; exit codes in
//! [`hilltop::exit`].

use clap::Parser;

fn main() -> std::process::ExitCode {
    quiet_on_closed_stdout();
    let cli = hilltop::cli::Cli::parse();
    match hilltop::commands::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(hilltop::exit::code_of(&e))
        }
    }
}

/// `hilltop ... | head` closes our stdout early; `println!` then panics with "Broken pipe".
/// Exit quietly instead (as Unix tools do on SIGPIPE); every other panic keeps the default report.
fn quiet_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.contains("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(hilltop::exit::OTHER.into());
        }
        default(info);
    }));
}
