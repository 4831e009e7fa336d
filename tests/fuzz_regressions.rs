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
    let n = each("mcap", |data| {
        if let Ok(cap) = crossride::capture::read_mcap_bytes(data, "fuzz.mcap") {
            checks::capture_invariants(&cap);
        }
    });
    assert!(n > 0, "no mcap seed");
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
    let n = each("csv", |data| {
        if let Ok(cap) = crossride::capture::read_csv_text(data, Some(data), "fuzz") {
            checks::capture_invariants(&cap);
        }
        let (accel, nmea) = match data.iter().position(|&b| b == 0xFF) {
            Some(i) => (&data[..i], Some(&data[i + 1..])),
            None => (data, None),
        };
        if let Ok(cap) = crossride::capture::read_csv_text(accel, nmea, "fuzz") {
            checks::capture_invariants(&cap);
        }
    });
    assert!(n > 0, "no csv seed");
}

#[test]
fn nmea_inputs() {
    let n = each("nmea", |data| {
        let lines = crossride::capture::csv::parse_nmea_text(data);
        let report = crossride::capture::nmea::decode_with(&lines, &Default::default());
        let _ = report.dropped_by_reason();
        let _ = report.defects("fuzz.gps.nmea");
        let _ = crossride::capture::nmea::distance_m(&report.fixes);
    });
    assert!(n > 0, "no nmea seed");
}

#[test]
fn catalog_inputs() {
    let n = each("catalog", |data| {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        if let Ok(cat) = crossride::places::catalog::Catalog::parse(text, "fuzz.geojson") {
            for p in &cat.places {
                let _ = p.window_m();
                for x in p.rails_m() {
                    let _ = p.surface_m(x);
                }
            }
        }
    });
    assert!(n > 0, "no catalog seed");
}

#[test]
fn awz_inputs() {
    use crossride::comfort::{self, Method, Weighting};
    // the byte layout of fuzz/fuzz_targets/awz.rs
    let n = each("awz", |data| {
        let Some((&sel, rest)) = data.split_first() else {
            return;
        };
        let ws = Weighting::all();
        let w = &ws[usize::from(sel & 0x07) % ws.len()];
        let method = if sel & 0x08 == 0 {
            Method::Iir
        } else {
            Method::Fft
        };
        let fs_hz = [250.0, 500.0][usize::from(sel >> 4) % 2];
        let x: Vec<f64> = rest
            .chunks_exact(8)
            .filter_map(|c| {
                let v = f64::from_le_bytes(c.try_into().ok()?);
                v.is_finite().then_some(v)
            })
            .collect();
        if let Ok(a) = comfort::a_w(&x, fs_hz, w, method) {
            assert!(a.is_nan() || a >= 0.0, "a_w {a} < 0");
        }
    });
    assert!(n > 0, "no awz seed");
}
