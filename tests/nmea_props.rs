//! Property tests: damaged lines never panic the NMEA layer, and a single
//! changed character in a valid sentence is always caught by its checksum.
//!
//! The corpus is every RMC, GGA and VTG with a good checksum in gpsd's logs
//! (real receivers' output). Seeds are fixed so that runs are reproducible.

use crossride::capture::nmea::{decode, parse_log, sentence, DropReason};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

use std::sync::OnceLock;

mod common;

use common::gpsd_dir;

/// Valid position sentences of real receivers.
fn corpus() -> &'static [String] {
    static C: OnceLock<Vec<String>> = OnceLock::new();
    C.get_or_init(|| {
        let mut v = Vec::new();
        let mut paths: Vec<_> = std::fs::read_dir(gpsd_dir())
            .expect("gpsd logs")
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "log"))
            .collect();
        paths.sort();
        for p in paths {
            let text = String::from_utf8_lossy(&std::fs::read(&p).unwrap()).into_owned();
            for l in text.lines() {
                let l = l.trim_end();
                let ok = sentence::frame(l).is_ok_and(|f| {
                    f.len() == 1 && !f[0].salvaged && matches!(f[0].kind(), "RMC" | "GGA" | "VTG")
                });
                if ok && l.starts_with('$') && !l.starts_with("$$") {
                    v.push(l.to_string());
                }
            }
        }
        assert!(v.len() > 1000, "corpus too small: {}", v.len());
        v
    })
}

fn config(seed: u64) -> Config {
    Config {
        cases: 1024,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    }
}

/// One way to damage a line.
#[derive(Debug, Clone)]
enum Damage {
    /// Flip bit `bit` of byte `at` (as a fraction of the length).
    Flip { at: f64, bit: u8 },
    /// Keep the first `at` of the line.
    Cut { at: f64 },
    /// The head of this line, then the tail of sentence `other` from `from`.
    Splice { at: f64, other: usize, from: f64 },
    /// Leave it alone.
    None,
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        (0.0..1.0f64, 0u8..8).prop_map(|(at, bit)| Damage::Flip { at, bit }),
        (0.0..1.0f64).prop_map(|at| Damage::Cut { at }),
        (0.0..1.0f64, any::<usize>(), 0.0..1.0f64).prop_map(|(at, other, from)| Damage::Splice {
            at,
            other,
            from
        }),
        Just(Damage::None),
    ]
}

fn apply(line: &str, d: &Damage, corpus: &[String]) -> String {
    let mut b = line.as_bytes().to_vec();
    let pos = |f: f64, n: usize| ((f * n as f64) as usize).min(n.saturating_sub(1));
    match *d {
        Damage::Flip { at, bit } => {
            let i = pos(at, b.len());
            b[i] ^= 1 << bit;
        }
        Damage::Cut { at } => b.truncate(pos(at, b.len())),
        Damage::Splice { at, other, from } => {
            let o = corpus[other % corpus.len()].as_bytes();
            b.truncate(pos(at, b.len()));
            b.extend_from_slice(&o[pos(from, o.len())..]);
        }
        Damage::None => {}
    }
    String::from_utf8_lossy(&b).into_owned()
}

proptest! {
    #![proptest_config(config(0x6e6d_6561))]

    #[test]
    fn damaged_logs_never_panic(picks in prop::collection::vec((any::<usize>(), damage()), 1..40)) {
        let c = corpus();
        let text: Vec<String> = picks.iter().map(|(i, d)| apply(&c[i % c.len()], d, c)).collect();
        let r = decode(&parse_log(&text.join("\n"), "damaged.nmea"));
        prop_assert_eq!(r.dropped_by_reason().values().sum::<usize>(), r.dropped.len());
        for f in &r.fixes {
            prop_assert!(f.lat_deg.abs() <= 90.0 && f.lon_deg.abs() <= 180.0, "{:?}", f);
            prop_assert!(f.speed_mps.is_none_or(|v| v.is_finite()));
        }
        let valid: Vec<_> = r.fixes.iter().filter(|f| f.valid).map(|f| f.utc).collect();
        prop_assert!(valid.windows(2).all(|w| w[0] < w[1]), "valid fixes out of order");
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        let text = String::from_utf8_lossy(&bytes);
        let r = decode(&parse_log(&text, "random.nmea"));
        prop_assert!(r.fixes.len() <= r.lines);
    }
}

proptest! {
    #![proptest_config(config(0x6368_6b73))]

    /// Any one character between `$` and `*` replaced by another printable
    /// one changes the XOR, so the line is refused as `bad_checksum`.
    /// (`$` itself is left out of the replacements: it starts a new
    /// candidate sentence, whose own checksum is a separate question.)
    #[test]
    fn one_changed_character_is_rejected_by_checksum(
        i in any::<usize>(), at in 0.0..1.0f64, ch in 0x20u8..0x7f
    ) {
        prop_assume!(ch != b'$');
        let c = corpus();
        let line = &c[i % c.len()];
        let star = line.rfind('*').unwrap();
        let k = 1 + ((at * (star - 1) as f64) as usize).min(star - 2);
        prop_assume!(line.as_bytes()[k] != ch);
        let mut b = line.as_bytes().to_vec();
        b[k] = ch;
        let damaged = String::from_utf8(b).unwrap();
        let r = decode(&parse_log(&damaged, "flip.nmea"));
        prop_assert!(r.fixes.is_empty(), "{} accepted", damaged);
        prop_assert_eq!(r.dropped.len(), 1);
        prop_assert_eq!(r.dropped[0].reason, DropReason::BadChecksum, "{}", damaged);
    }
}
