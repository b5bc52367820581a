use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = quadmc::cli::args::Cli::parse();
    quadmc::cli::init_logging(cli.verbosity);
    match quadmc::cli::run(cli) {
        Ok(code) => code,
        Err(e) => {
            // Not eprintln!: it panics when standard error is a closed pipe.
            let _ = writeln!(std::io::stderr(), "error: {e}");
            e.exit_code()
        }
    }
}
