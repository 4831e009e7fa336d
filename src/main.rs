//! The `crossride` binary: parse the command line, run the library, exit.
//!
//! Everything the command line adds to the library lives in [`cli`]: clap
//! arguments, progress bars, human text and exit codes.
use clap::Parser;
use std::process::ExitCode;

mod cli;

fn main() -> ExitCode {
    cli::run(cli::Cli::parse())
}
