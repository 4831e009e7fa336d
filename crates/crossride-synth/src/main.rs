//! The `crossride-synth` binary: parse the command line, make the day, exit.
use clap::Parser;
use crossride_synth::cli::{run_args, Args, Failed};
use std::io::Write as _;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = Args::parse();
    match run_args(&args) {
        Ok(made) => {
            // A closed stdout (`| head`) is not an error of the generator.
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out, "{}", made.summary);
            for f in made.files {
                let _ = writeln!(out, "  {}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("crossride-synth: {e}");
            ExitCode::from(match e {
                Failed::Usage(_) => 2,
                Failed::Write(_) => 1,
            })
        }
    }
}
