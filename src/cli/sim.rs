//! `simulate`, `profile`, `iri`, `replicate-paper`.
use super::CliResult;
use clap::Args;

/// Arguments of `crossride simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Machine-readable output on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `crossride profile`.
#[derive(Debug, Args)]
pub struct ProfileArgs {}

/// Arguments of `crossride iri`.
#[derive(Debug, Args)]
pub struct IriArgs {
    /// Profile CSV.
    pub profile: String,
}

/// Arguments of `crossride replicate-paper`.
#[derive(Debug, Args)]
pub struct ReplicateArgs {
    /// Machine-readable output on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `crossride simulate`.
pub fn run_simulate(_a: SimulateArgs) -> CliResult {
    Err(super::CliError::input("simulate: not implemented yet"))
}
/// `crossride profile`.
pub fn run_profile(_a: ProfileArgs) -> CliResult {
    Err(super::CliError::input("profile: not implemented yet"))
}
/// `crossride iri`.
pub fn run_iri(_a: IriArgs) -> CliResult {
    Err(super::CliError::input("iri: not implemented yet"))
}
/// `crossride replicate-paper`.
pub fn run_replicate(_a: ReplicateArgs) -> CliResult {
    Err(super::CliError::input(
        "replicate-paper: not implemented yet",
    ))
}
