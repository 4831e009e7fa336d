//! Helpers shared by the integration tests.
#![allow(dead_code)]
use std::path::PathBuf;

/// The shared folder (`samples/`, `realdata/`, ...): `$CROSSRIDE_SHARED` if
/// set, else `<manifest>/../shared` (the repository beside it), else
/// `/work/shared`.
pub fn shared_dir() -> PathBuf {
    if let Ok(p) = std::env::var("CROSSRIDE_SHARED") {
        return PathBuf::from(p);
    }
    let beside = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared");
    if beside.join("samples").is_dir() {
        return beside;
    }
    PathBuf::from("/work/shared")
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
