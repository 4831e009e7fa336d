//! The independent sample capture (`shared/samples/`, written by another
//! tool) and its catalogue: every crossing and bump found once in each
//! direction, in both file forms, and the two forms agree.

mod common;

use common::shared_dir;
use crossride::capture;
use crossride::places::{analyze, Catalog, Direction, PassConfig, PassFlag, PassRecord};

fn passes(form: &str) -> Vec<PassRecord> {
    let dir = shared_dir().join("samples");
    let cat = Catalog::read(dir.join("crossings.geojson").to_str().unwrap()).unwrap();
    let cap = capture::read(dir.join(form).to_str().unwrap()).unwrap();
    let (passes, summary) = analyze(&cap, &cat, &PassConfig::default());
    assert!(summary.error.is_none(), "{summary:?}");
    assert_eq!(summary.passes, passes.len());
    passes
}

#[test]
fn sample_capture_every_place_found_once_each_way() {
    let p = passes("sample-30kmh");
    let ids = ["B1", "B2", "C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8"];
    for id in ids {
        for dir in [Direction::Forward, Direction::Backward] {
            let n = p
                .iter()
                .filter(|x| x.place_id == id && x.direction == dir)
                .count();
            assert_eq!(n, 1, "{id} {dir:?}");
        }
    }
    assert_eq!(p.len(), 20);
    for x in &p {
        assert_eq!(x.status, "ok", "{x:?}");
        assert!(!x.flags.contains(&PassFlag::WeakAlignment), "{x:?}");
        // "about 30 km/h" (samples/README.md).
        let v = x.speed_kmh.unwrap();
        assert!((25.0..35.0).contains(&v), "{x:?}");
        let (t0, t1) = (x.t_start_s.unwrap(), x.t_end_s.unwrap());
        assert!(t1 > t0 && t0 > 0.0 && t1 < 241.0);
        assert!(x.awz_seat_mps2.unwrap() > 0.0 && x.comfort.is_some());
    }
    // Out first, back later: every forward pass precedes every backward one.
    let last_fwd = p
        .iter()
        .filter(|x| x.direction == Direction::Forward)
        .map(|x| x.t_start_s.unwrap())
        .fold(0.0, f64::max);
    let first_back = p
        .iter()
        .filter(|x| x.direction == Direction::Backward)
        .map(|x| x.t_start_s.unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(last_fwd < first_back);
}

#[test]
fn sample_mcap_and_csv_give_the_same_passes() {
    let (a, b) = (passes("sample-30kmh"), passes("sample-30kmh.mcap"));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((&x.place_id, x.direction), (&y.place_id, y.direction));
        assert_eq!(x.t_start_s, y.t_start_s);
        assert_eq!(x.awz_seat_mps2, y.awz_seat_mps2);
    }
}
