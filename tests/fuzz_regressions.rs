//! The fuzz targets' inputs as plain tests: every committed seed
//! (`fuzz/seeds/TARGET/`) and every input a fuzz run found crashing
//! (`tests/fuzz_regressions/TARGET/`, minimised with `cargo fuzz tmin`) is
//! fed to the same parser as the target `TARGET` (see `docs/fuzz.md`),
//! which must not panic; a capture it returns must hold the invariants of
//! `fuzz/checks.rs`, shared with the fuzz targets.
use std::path::{Path, PathBuf};

#[path = "../fuzz/checks.rs"]
mod checks;

/// The files of `fuzz/seeds/TARGET/` and `tests/fuzz_regressions/TARGET/`.
fn inputs(target: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    for dir in [
        root.join("fuzz/seeds").join(target),
        root.join("tests/fuzz_regressions").join(target),
    ] {
        let Ok(rd) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in rd {
            let p = e.expect("read_dir entry").path();
            if p.is_file() {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// Run `f` on the bytes of every input of `target`; returns how many.
fn each(target: &str, f: impl Fn(&[u8])) -> usize {
    let files = inputs(target);
    for p in &files {
        let data = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(&data)));
        if r.is_err() {
            panic!("target {target}: {} panics", p.display());
        }
    }
    files.len()
}

#[test]
fn mcap_inputs() {
    assert!(each("mcap", checks::mcap) > 0, "no mcap seed");
}

#[test]
fn mcap_seeds_read() {
    // the seeds are real captures: they must read, with samples
    for p in inputs("mcap")
        .iter()
        .filter(|p| p.starts_with(Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds")))
    {
        let data = std::fs::read(p).unwrap();
        let cap = crossride::capture::read_mcap_bytes(&data, "seed.mcap")
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(cap.samples() > 0, "{}: no samples", p.display());
    }
}

#[test]
fn csv_inputs() {
    assert!(each("csv", checks::csv) > 0, "no csv seed");
}

#[test]
fn nmea_inputs() {
    assert!(each("nmea", checks::nmea) > 0, "no nmea seed");
}

#[test]
fn catalog_inputs() {
    assert!(each("catalog", checks::catalog) > 0, "no catalog seed");
}

#[test]
fn awz_inputs() {
    assert!(each("awz", checks::awz) > 0, "no awz seed");
}
