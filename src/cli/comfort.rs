//! `awz`.
use super::CliResult;
use clap::Args;

/// Arguments of `crossride awz`.
#[derive(Debug, Args)]
pub struct AwzArgs {
    /// A capture (omit with --signal).
    pub capture: Option<String>,
    /// Machine-readable output on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `crossride awz`.
pub fn run_awz(_a: AwzArgs) -> CliResult {
    Err(super::CliError::input("awz: not implemented yet"))
}
