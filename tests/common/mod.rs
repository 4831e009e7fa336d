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

/// A synthesized 35-minute day read back: the capture, its catalogue, its
/// truth and the passes stage's output.
pub struct SynthDay {
    pub cap: crossride::capture::Capture,
    pub cat: crossride::places::Catalog,
    pub truth: serde_json::Value,
    pub passes: Vec<crossride::places::PassRecord>,
    pub summary: crossride::places::CaptureSummary,
}

impl SynthDay {
    /// The day as the calibration and the diagnosis take it.
    pub fn data(&self) -> [crossride::calibrate::calibration::CaptureData<'_>; 1] {
        [crossride::calibrate::calibration::CaptureData {
            capture: &self.cap,
            passes: &self.passes,
            latency: self.summary.latency_fit.as_ref(),
        }]
    }
}

/// Synthesize 35 minutes of seed `seed` with the `extra` arguments (as
/// MCAP, in a temporary folder) and read the day back, passes found.
pub fn synth_day(seed: u64, extra: &[&str]) -> SynthDay {
    synth_day_of(seed, "35", extra)
}

/// [`synth_day`] of `minutes` minutes.
pub fn synth_day_of(seed: u64, minutes: &str, extra: &[&str]) -> SynthDay {
    use crossride::places::{analyze, Catalog, PassConfig};
    let dir = tempfile::tempdir().unwrap();
    let seed = seed.to_string();
    let mut args = vec!["--seed", &seed, "--minutes", minutes, "--format", "mcap"];
    args.extend(["--name", "d", "--out", dir.path().to_str().unwrap()]);
    args.extend(extra);
    synth(args);
    let path = |f: &str| dir.path().join(f).display().to_string();
    let cap = crossride::capture::read(&path("d.mcap")).unwrap();
    let cat = Catalog::read(&path("d.catalog.geojson")).unwrap();
    let truth =
        serde_json::from_str(&std::fs::read_to_string(path("d.truth.json")).unwrap()).unwrap();
    let (passes, summary) = analyze(&cap, &cat, &PassConfig::default());
    SynthDay {
        cap,
        cat,
        truth,
        passes,
        summary,
    }
}

/// Run `case` on `seeds` in order and assert that at least `need` pass;
/// `case` gives a label and its outcome. It stops as soon as the answer is
/// settled (`need` passed, or too few seeds left to reach it): the
/// assertion is the one over all seeds, the seeds after it are not run.
pub fn require_seeds(
    seeds: &[u64],
    need: usize,
    what: &str,
    case: impl Fn(u64) -> (String, Result<(), String>),
) {
    let mut report = Vec::new();
    let mut ok = 0;
    for (i, &seed) in seeds.iter().enumerate() {
        let left = seeds.len() - i;
        if ok >= need || ok + left < need {
            report.push(format!("{left} seeds not run: the answer was settled"));
            break;
        }
        let (label, r) = case(seed);
        ok += usize::from(r.is_ok());
        eprintln!("{what}: seed {seed} {label}: {r:?}");
        report.push(format!("seed {seed} {label}: {r:?}"));
    }
    assert!(
        ok >= need,
        "{what}: {ok} of {} found, need {need}:\n{}",
        seeds.len(),
        report.join("\n")
    );
}

/// Install a Debian package when the tests run as root on a machine with
/// apt-get (a fresh machine of this project, or CI), so that `cargo test`
/// alone sets up the tools a test drives; false where it cannot or failed.
pub fn apt_install(package: &str) -> bool {
    use std::process::Command;
    let uid = Command::new("id").arg("-u").output();
    if !uid.is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        || !std::path::Path::new("/usr/bin/apt-get").is_file()
    {
        return false;
    }
    eprintln!("{package} not found: installing Debian's {package} with apt-get");
    let apt = |args: &[&str]| {
        Command::new("apt-get")
            .args(args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .is_ok_and(|s| s.success())
    };
    // the package lists of a fresh machine are empty
    apt(&["install", "-y", "-qq", package])
        || (apt(&["update", "-qq"]) && apt(&["install", "-y", "-qq", package]))
}
