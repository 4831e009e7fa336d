//! The `crossride` binary: parse the command line, run the library, exit.
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    crossride::cli::run(crossride::cli::Cli::parse())
}
