use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = quadmc::cli::Cli::parse();
    match quadmc::commands::run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}
