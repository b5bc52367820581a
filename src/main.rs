use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = quadmc::cli::args::Cli::parse();
    quadmc::cli::init_logging(cli.verbosity);
    match quadmc::cli::run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}
