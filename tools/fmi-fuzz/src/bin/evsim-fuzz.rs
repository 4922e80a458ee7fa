//! evsim-fuzz: the command line of the fmi-fuzz crate (see `evsim-fuzz --help`).

use clap::Parser;

fn main() -> std::process::ExitCode {
    match fmi_fuzz::cli::main_with(fmi_fuzz::cli::Args::parse()) {
        Ok(0) => std::process::ExitCode::SUCCESS,
        Ok(_) => std::process::ExitCode::from(1),
        Err(e) => {
            eprintln!("evsim-fuzz: {e}");
            std::process::ExitCode::from(2)
        }
    }
}
