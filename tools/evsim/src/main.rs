//! The evsim command line (the arguments and the commands are in `evsim::cli`).

use std::process::ExitCode;

/// The crate version and, when built from a git checkout, the commit it was built from.
const VERSION: &str = env!("EVSIM_VERSION");

fn main() -> ExitCode {
    evsim::cli::main(VERSION)
}
