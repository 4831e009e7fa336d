//! Helpers shared by the integration tests.
#![allow(dead_code)]
use std::path::PathBuf;

/// The shared folder (`samples/`, `realdata/`, ...): `$CROSSRIDE_SHARED` if
/// set, else `<manifest>/../shared` (the repository beside it), else
/// `/work/shared`.
///
/// # Panics
/// With a message that says what to do when none of them exists, rather
/// than a file-not-found deep inside a test.
pub fn shared_dir() -> PathBuf {
    let env = std::env::var("CROSSRIDE_SHARED").ok();
    find_shared(env.as_deref()).unwrap_or_else(|e| panic!("{e}"))
}

/// The shared folder given the value of `$CROSSRIDE_SHARED`, or the message
/// saying what to do when it is not there.
pub fn find_shared(env: Option<&str>) -> Result<PathBuf, String> {
    let candidates = match env {
        Some(p) => vec![PathBuf::from(p)],
        None => vec![
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"),
            PathBuf::from("/work/shared"),
        ],
    };
    match candidates.iter().find(|p| p.join("samples").is_dir()) {
        Some(p) => Ok(p.clone()),
        None => Err(format!(
            "shared data folder not found: set CROSSRIDE_SHARED or put shared/ beside the checkout (looked in {})",
            candidates
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

/// The repository (the `crossride-cli` package's folder).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A file of the bundled `fixtures/`.
pub fn fixture(name: &str) -> PathBuf {
    root().join("fixtures").join(name)
}

/// gpsd's receiver logs with its own decodings (`realdata/gpsd`).
pub fn gpsd_dir() -> PathBuf {
    shared("realdata/gpsd")
}

/// A validator of one of the project's JSON Schemas (`schemas/NAME`).
pub fn schema_validator(name: &str) -> jsonschema::Validator {
    let p = root().join("schemas").join(name);
    let text = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let schema: serde_json::Value =
        serde_json::from_slice(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    jsonschema::validator_for(&schema).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A file under the shared folder.
pub fn shared(rel: &str) -> PathBuf {
    shared_dir().join(rel)
}

/// Stem of the sample capture written by another implementation.
pub fn sample_stem() -> String {
    shared("samples/sample-30kmh")
        .to_string_lossy()
        .into_owned()
}

/// Bytes of a shared file.
pub fn shared_bytes(rel: &str) -> Vec<u8> {
    let p = shared(rel);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Run the `crossride` binary: (exit code, stdout, stderr).
pub fn crossride(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_crossride"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Make a synthesized field day in-process (the `crossride-synth` command
/// line without its program name); panics with the synthesizer's message if
/// it refuses the options or cannot write.
pub fn synth<I, T>(args: I) -> crossride_synth::cli::Made
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    crossride_synth::cli::run(args).unwrap_or_else(|e| panic!("crossride-synth: {e}"))
}

/// A property test's configuration with a fixed seed, so that CI runs the
/// same cases each time (a failure found once stays found); set
/// `PROPTEST_SEED` to explore other cases locally.
pub fn seeded(cases: u32, seed: u64) -> proptest::test_runner::Config {
    let seed = std::env::var("PROPTEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(seed);
    proptest::test_runner::Config {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed),
        failure_persistence: None,
        ..proptest::test_runner::Config::default()
    }
}
