//! The hand parser (used where the `nmea` crate refuses a sentence) must
//! read every sentence the crate accepts exactly as the crate does: checked
//! on every RMC, GGA and VTG of gpsd's logs. (The time of day is read from
//! the text on both paths, so its equality here only checks that both
//! accept it; positions, speeds, course, quality, satellites, HDOP and
//! altitude are the crate's on one side and the hand parser's on the other.)

use crossride::capture::nmea::sentence::{self, crate_decode, hand_decode, Sentence};

mod common;

use common::gpsd_dir;

fn close(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(x), Some(y)) => (x - y).abs() <= 1e-9 * x.abs().max(1.0),
        (None, None) => true,
        _ => false,
    }
}

fn close_pos(a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> bool {
    close(a.map(|p| p.0), b.map(|p| p.0)) && close(a.map(|p| p.1), b.map(|p| p.1))
}

fn agree(c: &Sentence, h: &Sentence) -> bool {
    match (c, h) {
        (Sentence::Rmc(c), Sentence::Rmc(h)) => {
            c.time == h.time
                && c.active == h.active
                && close_pos(c.pos, h.pos)
                && close(c.speed_kn, h.speed_kn)
                && close(c.course_deg, h.course_deg)
                && c.date_text == h.date_text
        }
        (Sentence::Gga(c), Sentence::Gga(h)) => {
            c.time == h.time
                && close_pos(c.pos, h.pos)
                && c.quality == h.quality
                && c.satellites == h.satellites
                && close(c.hdop, h.hdop)
                && close(c.alt_m, h.alt_m)
        }
        (Sentence::Vtg(c), Sentence::Vtg(h)) => {
            close(c.speed_mps, h.speed_mps) && close(c.course_deg, h.course_deg)
        }
        _ => false,
    }
}

#[test]
fn hand_parser_agrees_with_the_crate_wherever_the_crate_accepts() {
    let mut compared = 0;
    let mut refused = 0;
    for e in std::fs::read_dir(gpsd_dir()).expect("gpsd logs") {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "log") {
            continue;
        }
        let text = String::from_utf8_lossy(&std::fs::read(&p).unwrap()).into_owned();
        for line in text.lines().filter(|l| !l.starts_with('#')) {
            let Ok(frames) = sentence::frame(line) else {
                continue;
            };
            for f in frames
                .iter()
                .filter(|f| matches!(f.kind(), "RMC" | "GGA" | "VTG"))
            {
                let Some(c) = crate_decode(f) else {
                    refused += 1;
                    let name = p.file_name().unwrap_or_default().to_string_lossy();
                    println!("refused by the crate: {name}: {line}");
                    continue;
                };
                let h = hand_decode(f).unwrap_or_else(|r| {
                    panic!("{}: hand parser refused ({r}) {line}", p.display())
                });
                assert!(
                    agree(&c, &h),
                    "{}: {line}\ncrate {c:?}\nhand  {h:?}",
                    p.display()
                );
                compared += 1;
            }
        }
    }
    println!("compared {compared}, refused by the crate {refused}");
    assert!(compared > 1500, "only {compared} sentences compared");
}
