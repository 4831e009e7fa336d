//! `info`, `convert`.
use super::CliResult;
use clap::Args;

/// Arguments of `crossride info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// An `.mcap` file, a `NAME.accel.csv` path, or the `NAME` stem.
    pub capture: String,
    /// Machine-readable output on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `crossride convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// Input capture.
    pub input: String,
    /// Output capture (`.mcap`, or a CSV `NAME` / `NAME.accel.csv`).
    pub output: String,
}

/// `crossride info`.
pub fn run_info(_a: InfoArgs) -> CliResult {
    Err(super::CliError::input("info: not implemented yet"))
}

/// `crossride convert`.
pub fn run_convert(_a: ConvertArgs) -> CliResult {
    Err(super::CliError::input("convert: not implemented yet"))
}
