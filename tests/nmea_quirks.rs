//! One test per receiver quirk the NMEA layer handles, on hand-made
//! sentences. Checksums are computed here, independently of the library
//! (`nmea_checksum`), or are the published ones of the capture-format
//! document and of gpsd's logs.

use chrono::{DateTime, NaiveDate, Utc};
use crossride::capture::nmea::{
    decode, decode_with, parse_log, sentence, DecodeOptions, DropReason, NmeaReport,
};
use crossride::capture::NmeaLine;

/// XOR of the characters between `$` and `*` (NMEA 0183 §5.3.1), written
/// out here so that tests do not trust the library's own.
fn nmea_checksum(body: &str) -> String {
    let mut c = 0u8;
    for b in body.bytes() {
        c ^= b;
    }
    format!("{c:02X}")
}

/// `$body*hh` with a correct checksum.
fn s(body: &str) -> String {
    format!("${body}*{}", nmea_checksum(body))
}

/// Plain (unstamped) lines.
fn plain(sentences: &[String]) -> Vec<NmeaLine> {
    parse_log(&sentences.join("\n"), "test.nmea")
}

fn run(sentences: &[String]) -> NmeaReport {
    decode(&plain(sentences))
}

fn utc(t: &str) -> DateTime<Utc> {
    DateTime::parse_from_rfc3339(t).unwrap().with_timezone(&Utc)
}

const RMC: &str = "GPRMC,093012.00,A,3959.1234,N,03245.6789,E,16.2,91.3,140621,,,A";
const GGA: &str = "GPGGA,093012.00,3959.1234,N,03245.6789,E,1,09,0.9,912.3,M,36.1,M,,";

#[test]
fn published_example_merges_into_one_fix() {
    // The three lines of capture-format.md, checksums as published there.
    let text = "12.874\t$GPRMC,093012.00,A,3959.1234,N,03245.6789,E,16.2,91.3,140621,,,A*5B\n\
                12.902\t$GPGGA,093012.00,3959.1234,N,03245.6789,E,1,09,0.9,912.3,M,36.1,M,,*6A\n\
                12.921\t$GPVTG,91.3,T,,M,16.2,N,30.0,K,A*30\n";
    let r = decode(&parse_log(text, "x.gps.nmea"));
    assert_eq!(r.fixes.len(), 1, "{:?}", r.dropped);
    let f = &r.fixes[0];
    assert_eq!(f.utc, utc("2021-06-14T09:30:12Z"));
    assert_eq!(
        f.t_s,
        Some(12.874),
        "t_s is the stamp of the epoch's first sentence"
    );
    assert!((f.lat_deg - (39.0 + 59.1234 / 60.0)).abs() < 1e-12);
    assert!((f.lon_deg - (32.0 + 45.6789 / 60.0)).abs() < 1e-12);
    assert!((f.speed_mps.unwrap() - 16.2 * 1852.0 / 3600.0).abs() < 1e-12);
    assert_eq!(f.course_deg, Some(91.3));
    assert_eq!(
        (f.quality, f.satellites, f.hdop, f.alt_m),
        (1, Some(9), Some(0.9), Some(912.3))
    );
    assert!(f.valid);
    assert!(r.dropped.is_empty());
    assert_eq!(r.sentences_by_kind.get("VTG"), Some(&1));
}

#[test]
fn bad_checksum_is_dropped_and_counted() {
    let good = s(RMC);
    let bad = good
        .replace("*", "*0")
        .chars()
        .take(good.len())
        .collect::<String>();
    let flipped = good.replacen("3959.1234", "3959.1235", 1);
    let r = run(&[flipped.clone(), bad]);
    assert!(r.fixes.is_empty());
    assert_eq!(r.dropped_count(DropReason::BadChecksum), 2);
    assert_eq!(r.dropped[0].text, flipped);
    assert_eq!(r.dropped[0].line, 1);
}

#[test]
fn cut_lines_are_truncated() {
    let good = s(RMC);
    let r = run(&[good[..30].to_string(), good[..good.len() - 1].to_string()]);
    assert_eq!(r.dropped_count(DropReason::Truncated), 2);
    assert!(r.fixes.is_empty());
}

#[test]
fn spliced_line_keeps_the_complete_sentence() {
    // The head of a GGA cut by the logger, then a whole RMC on the same line.
    let line = format!("{}{}", &s(GGA)[..25], s(RMC));
    let r = run(&[line]);
    assert_eq!(r.fixes.len(), 1);
    assert_eq!(r.corrections.get("salvaged"), Some(&1));
    // Two whole sentences glued together are both used.
    let r = run(&[format!("{}{}", s(GGA), s(RMC))]);
    assert_eq!(r.fixes.len(), 1);
    assert_eq!(
        r.fixes[0].satellites,
        Some(9),
        "GGA of the glued pair merged"
    );
    assert!(
        r.fixes[0].speed_mps.is_some(),
        "RMC of the glued pair merged"
    );
}

#[test]
fn double_dollar_prefix_is_accepted() {
    // st-teseo-liv4f writes `$$GNRMC...`.
    let r = run(&[format!("${}", s(RMC))]);
    assert_eq!(r.fixes.len(), 1);
    assert!(!r.corrections.contains_key("salvaged"));
}

#[test]
fn junk_and_proprietary_are_counted_not_fatal() {
    let pmtk = s("PMTK001,604,3");
    let r = run(&[
        "\u{1}\u{2}garbage".into(),
        pmtk,
        "!AIVDM,1,1,,A,13u?etPv2;0n:dDPwUM1U1Cb069D,0*24".into(),
        // mtk-3301 writes this one without a checksum.
        "$POLYN,TIME,RESTART_OCCURRED".into(),
        s(RMC),
    ]);
    assert_eq!(r.fixes.len(), 1);
    assert_eq!(r.dropped_count(DropReason::Junk), 1);
    assert_eq!(r.dropped_count(DropReason::Unsupported), 3);
    assert_eq!(r.sentences_by_kind.get("PMTK001"), Some(&1));
    let by = r.dropped_by_reason();
    assert_eq!(by.values().sum::<usize>(), r.dropped.len());
}

#[test]
fn lowercase_hemispheres() {
    let body = "GPRMC,093012.00,A,3959.1234,s,03245.6789,w,16.2,91.3,140621,,,A";
    let r = run(&[s(body)]);
    assert_eq!(r.fixes.len(), 1, "{:?}", r.dropped);
    assert!((r.fixes[0].lat_deg + (39.0 + 59.1234 / 60.0)).abs() < 1e-12);
    assert!((r.fixes[0].lon_deg + (32.0 + 45.6789 / 60.0)).abs() < 1e-12);
}

#[test]
fn missing_fields_are_none() {
    let rmc = "GPRMC,093012.00,A,3959.1234,N,03245.6789,E,,,140621,,";
    let gga = "GPGGA,093012.00,3959.1234,N,03245.6789,E,1,,,,M,,M,,";
    let r = run(&[s(rmc), s(gga)]);
    assert_eq!(r.fixes.len(), 1, "{:?}", r.dropped);
    let f = &r.fixes[0];
    assert_eq!(
        (f.speed_mps, f.course_deg, f.satellites, f.hdop, f.alt_m),
        (None, None, None, None, None)
    );
    assert!(f.valid);
}

#[test]
fn no_fix_placeholders_give_no_fix() {
    // Verbatim from gpsd's mtk-3301.log (published checksums): position
    // 89°60' N (minutes = 60) and date 05-01-1980, before GPS time began.
    let lines = [
        "$GPGGA,235946.005,8960.000000,N,00000.000000,E,0,0,,137.000,M,13.000,M,,*49".to_string(),
        "$GPRMC,235946.005,V,8960.000000,N,00000.000000,E,0.000,0.00,050180,,,N*47".to_string(),
        "$GPVTG,0.00,T,,M,0.000,N,0.000,K,N*32".to_string(),
        // SiRF style: empty everything.
        "$GPRMC,,V,,,,,,,,,,N*53".to_string(),
        "$GPVTG,,T,,M,,N,,K,N*2C".to_string(),
        // 0°, 0° with status V (gp-320fw).
        "$GPRMC,235948.00,V,0000.0000,N,00000.0000,E,,,161206,,,N*45".to_string(),
    ];
    let r = run(&lines);
    assert!(r.fixes.is_empty(), "{:?}", r.fixes);
    assert_eq!(r.dropped_count(DropReason::NoFix), 6);
}

#[test]
fn time_going_backwards_is_dropped() {
    let r = run(&[
        s("GPRMC,120000.00,A,3959.1234,N,03245.6789,E,1.0,0.0,140621,,,A"),
        s("GPRMC,120001.00,A,3959.1234,N,03245.6789,E,1.0,0.0,140621,,,A"),
        s("GPRMC,115959.00,A,3959.1234,N,03245.6789,E,1.0,0.0,140621,,,A"),
        s("GPRMC,120002.00,A,3959.1234,N,03245.6789,E,1.0,0.0,140621,,,A"),
    ]);
    assert_eq!(r.fixes.len(), 3);
    assert_eq!(r.dropped_count(DropReason::TimeBackwards), 1);
    assert_eq!(r.dropped[0].line, 3);
    assert!(r.fixes.windows(2).all(|w| w[0].utc < w[1].utc));
}

#[test]
fn midnight_advances_the_date_of_gga_only_epochs() {
    let r = run(&[
        s("GPRMC,235959.00,A,3959.1234,N,03245.6789,E,1.0,0.0,311221,,,A"),
        s("GPGGA,000000.00,3959.1234,N,03245.6789,E,1,09,0.9,912.3,M,36.1,M,,"),
        s("GPGGA,000001.00,3959.1234,N,03245.6789,E,1,09,0.9,912.3,M,36.1,M,,"),
    ]);
    let t: Vec<_> = r.fixes.iter().map(|f| f.utc).collect();
    assert_eq!(
        t,
        [
            utc("2021-12-31T23:59:59Z"),
            utc("2022-01-01T00:00:00Z"),
            utc("2022-01-01T00:00:01Z")
        ]
    );
    assert_eq!(r.corrections.get("midnight"), Some(&1));
}

#[test]
fn stale_rmc_date_after_midnight_is_advanced() {
    // The receiver keeps yesterday's date in the first RMC after midnight.
    let r = run(&[
        s("GPRMC,235959.00,A,3959.1234,N,03245.6789,E,1.0,0.0,311221,,,A"),
        s("GPRMC,000000.00,A,3959.1234,N,03245.6789,E,1.0,0.0,311221,,,A"),
        s("GPRMC,000001.00,A,3959.1234,N,03245.6789,E,1.0,0.0,010122,,,A"),
    ]);
    let t: Vec<_> = r.fixes.iter().map(|f| f.utc).collect();
    assert_eq!(
        t,
        [
            utc("2021-12-31T23:59:59Z"),
            utc("2022-01-01T00:00:00Z"),
            utc("2022-01-01T00:00:01Z")
        ]
    );
    assert_eq!(r.corrections.get("stale_date"), Some(&1));
}

#[test]
fn epochs_before_the_first_date_are_backfilled() {
    let r = run(&[
        s("GPGGA,235959.00,3959.1234,N,03245.6789,E,1,09,0.9,912.3,M,36.1,M,,"),
        s("GPRMC,000000.00,A,3959.1234,N,03245.6789,E,1.0,0.0,010122,,,A"),
    ]);
    assert_eq!(r.fixes[0].utc, utc("2021-12-31T23:59:59Z"));
    // With no date at all and no reference the epoch cannot be placed.
    let r = run(&[s(GGA)]);
    assert!(r.fixes.is_empty());
    assert_eq!(r.dropped_count(DropReason::NoDate), 1);
    // A capture's logger clock dates it.
    let opts = DecodeOptions {
        reference_utc: Some(utc("2021-06-14T09:29:55Z")),
        ..DecodeOptions::default()
    };
    let r = decode_with(&plain(&[s(GGA)]), &opts);
    assert_eq!(r.fixes[0].utc, utc("2021-06-14T09:30:12Z"));
}

#[test]
fn year_80_is_1980_not_2080() {
    // The crate maps 80..=82 to 2080..=2082.
    assert_eq!(
        sentence::rmc_date("150680"),
        NaiveDate::from_ymd_opt(1980, 6, 15)
    );
    assert_eq!(
        sentence::rmc_date("150679"),
        NaiveDate::from_ymd_opt(2079, 6, 15)
    );
    assert_eq!(
        sentence::rmc_date("311299"),
        NaiveDate::from_ymd_opt(1999, 12, 31)
    );
    let opts = DecodeOptions {
        not_before: NaiveDate::from_ymd_opt(1980, 1, 1).unwrap(),
        ..DecodeOptions::default()
    };
    let r = decode_with(
        &plain(&[s(
            "GPRMC,120000.00,A,3959.1234,N,03245.6789,E,1.0,0.0,150680,,,A",
        )]),
        &opts,
    );
    assert_eq!(r.fixes[0].utc, utc("1980-06-15T12:00:00Z"));
}

#[test]
fn gps_week_rollover_is_corrected_by_1024_weeks() {
    // Verbatim from gpsd's april6_2019.log: a Telit after the April 2019
    // rollover says 22 Aug 1999 (year written `99` or `-1`). 1024 weeks =
    // 7168 days later is 7 Apr 2019.
    let lines = [
        "$GPRMC,000231.099,A,4829.0005,N,00022.0015,E,0.15,212.28,2208-1,,,A*73".to_string(),
        "$GPRMC,000231.42,A,4829.0005,N,00022.0016,E,0.16,212.28,220899,,,A*59".to_string(),
    ];
    let r = run(&lines);
    let t: Vec<_> = r.fixes.iter().map(|f| f.utc).collect();
    assert_eq!(
        t,
        [
            utc("2019-04-07T00:02:31.099Z"),
            utc("2019-04-07T00:02:31.420Z")
        ]
    );
    assert_eq!(r.corrections.get("week_rollover"), Some(&2));
    // With a logger clock in 1999 the date is believed.
    let opts = DecodeOptions {
        reference_utc: Some(utc("1999-08-22T00:00:00Z")),
        ..DecodeOptions::default()
    };
    let r = decode_with(&plain(&lines), &opts);
    assert_eq!(r.fixes[1].utc, utc("1999-08-22T00:02:31.420Z"));
    // With a logger clock in 2038 it is moved twice.
    let opts = DecodeOptions {
        reference_utc: Some(utc("2038-11-21T00:00:00Z")),
        ..DecodeOptions::default()
    };
    let r = decode_with(&plain(&lines), &opts);
    assert_eq!(r.fixes[1].utc, utc("2038-11-21T00:02:31.420Z"));
}

#[test]
fn five_hz_epochs_merge_by_exact_time() {
    let mut lines = Vec::new();
    for ms in ["00", "20", "40", "60", "80"] {
        lines.push(s(&format!(
            "GNGGA,120000.{ms},3959.1234,N,03245.6789,E,1,09,0.9,912.3,M,36.1,M,,"
        )));
        lines.push(s(&format!(
            "GNRMC,120000.{ms},A,3959.1234,N,03245.6789,E,1.0,0.0,140621,,,A"
        )));
    }
    let r = run(&lines);
    assert_eq!(r.fixes.len(), 5, "{:?}", r.dropped);
    assert!(r
        .fixes
        .iter()
        .all(|f| f.satellites == Some(9) && f.speed_mps.is_some()));
    assert_eq!(r.fixes[3].utc, utc("2021-06-14T12:00:00.600Z"));
    assert!(r.gaps.is_empty());
}

#[test]
fn every_talker_id_is_read() {
    for talker in ["GP", "GN", "GL", "GA", "BD", "GB"] {
        let r = run(&[s(&RMC.replacen("GP", talker, 1))]);
        assert_eq!(r.fixes.len(), 1, "{talker}");
        assert_eq!(r.sentences_by_kind.get("RMC"), Some(&1));
    }
}

#[test]
fn motorola_t805_rmc_refused_by_the_crate_is_read_by_hand() {
    // Verbatim from gpsd's motorola-t805.log: magnetic variation `0` with no
    // E/W, which the nmea crate refuses.
    let line = "$GPRMC,212614.879,A,4839.9488,N,00214.8863,E,0.56,344.41,181207,0,A*77";
    let r = run(&[line.to_string()]);
    assert_eq!(r.fixes.len(), 1);
    assert_eq!(r.corrections.get("hand_parsed"), Some(&1));
    assert_eq!(r.fixes[0].utc, utc("2007-12-18T21:26:14.879Z"));
    assert!((r.fixes[0].lat_deg - 48.665813333).abs() < 1e-6);
}

#[test]
fn vtg_gives_speed_when_rmc_has_none_and_orphans_are_dropped() {
    let rmc = "GPRMC,093012.00,A,3959.1234,N,03245.6789,E,,,140621,,,A";
    let r = run(&[
        s("GPVTG,91.3,T,,M,16.2,N,30.0,K,A"),
        s(rmc),
        s("GPVTG,91.3,T,,M,,N,36.0,K,A"),
    ]);
    assert_eq!(r.dropped_count(DropReason::Orphan), 1);
    assert!(
        (r.fixes[0].speed_mps.unwrap() - 10.0).abs() < 1e-12,
        "36 km/h"
    );
    assert_eq!(r.fixes[0].course_deg, Some(91.3));
}

#[test]
fn invalid_status_gives_an_invalid_fix() {
    let r = run(&[s(
        "GPRMC,093012.00,V,3959.1234,N,03245.6789,E,0.0,0.0,140621,,,N",
    )]);
    assert_eq!(r.fixes.len(), 1);
    assert!(!r.fixes[0].valid);
    assert_eq!(r.valid_fixes(), 0);
}

#[test]
fn missing_epochs_are_gaps() {
    let lines: Vec<String> = [0, 1, 2, 5, 6]
        .iter()
        .map(|sec| {
            s(&format!(
                "GPRMC,12000{sec}.00,A,3959.1234,N,03245.6789,E,1.0,0.0,140621,,,A"
            ))
        })
        .collect();
    let r = run(&lines);
    assert_eq!(r.gaps.len(), 1);
    assert_eq!(r.gaps[0].missing, 2);
    assert_eq!(r.gaps[0].after_utc, utc("2021-06-14T12:00:02Z"));
    assert_eq!(r.gaps[0].before_utc, utc("2021-06-14T12:00:05Z"));
}

#[test]
fn parse_log_reads_stamps_plain_lines_comments_and_crlf() {
    let text = "# comment\r\n12.874\t$GPRMC,x*00\r\n\r\n$GPGGA,y*00\r\n0012.900\t$GPVTG,z*00";
    let l = parse_log(text, "x");
    assert_eq!(l.len(), 3);
    assert_eq!(
        (l[0].t_s, l[0].t_text.as_deref(), l[0].line),
        (Some(12.874), Some("12.874"), 2)
    );
    assert_eq!(l[0].sentence, "$GPRMC,x*00");
    assert_eq!((l[1].t_s, l[1].line), (None, 4));
    assert_eq!(
        l[2].t_text.as_deref(),
        Some("0012.900"),
        "stamp text kept as written"
    );
}

#[test]
fn fix_json_has_the_documented_keys() {
    let r = run(&[s(RMC), s(GGA)]);
    let v = serde_json::to_value(&r.fixes[0]).unwrap();
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "alt_m",
            "course_deg",
            "hdop",
            "lat",
            "lon",
            "quality",
            "satellites",
            "speed_mps",
            "utc",
            "valid"
        ]
    );
    assert_eq!(v["utc"], "2021-06-14T09:30:12Z");
    let stamped = decode(&parse_log(&format!("1.5\t{}", s(RMC)), "x"));
    assert_eq!(serde_json::to_value(&stamped.fixes[0]).unwrap()["t_s"], 1.5);
}

#[test]
fn one_damaged_date_does_not_make_the_rest_backwards() {
    // The third RMC's date was damaged to 2091 and its checksum still
    // matches (recomputed here): only that epoch is lost.
    let dates = ["140621", "140621", "140691", "140621", "140621"];
    let lines: Vec<String> = dates
        .iter()
        .enumerate()
        .map(|(i, d)| {
            s(&format!(
                "GPRMC,12000{i}.00,A,3959.1234,N,03245.6789,E,1.0,0.0,{d},,,A"
            ))
        })
        .collect();
    let r = run(&lines);
    assert_eq!(r.fixes.len(), 4, "{:?}", r.dropped);
    assert_eq!(r.dropped_count(DropReason::TimeJump), 1);
    assert_eq!(r.dropped[0].line, 3);
    // A real outage (a tunnel) is not a jump: the fix after it agrees.
    let lines: Vec<String> = [0, 1, 2, 300, 301]
        .iter()
        .map(|t: &u32| {
            let (m, sec) = (t / 60, t % 60);
            s(&format!(
                "GPRMC,12{m:02}{sec:02}.00,A,3959.1234,N,03245.6789,E,1.0,0.0,140621,,,A"
            ))
        })
        .collect();
    let r = run(&lines);
    assert_eq!(r.fixes.len(), 5);
    assert_eq!(r.gaps.len(), 1);
    assert_eq!(r.gaps[0].missing, 297);
}

#[test]
fn distance_driven_sums_valid_steps() {
    use crossride::capture::nmea::{distance_m, haversine_m};
    // 1° of latitude on the 6 371 008.8 m sphere: R·π/180 = 111 195.080 m.
    assert!((haversine_m(40.0, 30.0, 41.0, 30.0) - 111_195.080_233_5).abs() < 1e-3);
    // Three fixes 0.001° of longitude apart at 40° N, the middle one invalid:
    // the distance is the one direct step of 0.002°: 170.3607 m (haversine
    // computed in Python).
    let rmc = |t: &str, st: &str, lon_min: &str| {
        s(&format!(
            "GPRMC,{t},{st},4000.0000,N,030{lon_min},E,1.0,90.0,140621,,,A"
        ))
    };
    let r = run(&[
        rmc("120000", "A", "00.0000"),
        rmc("120001", "V", "00.0600"),
        rmc("120002", "A", "00.1200"),
    ]);
    assert_eq!(r.fixes.len(), 3);
    assert!(
        (distance_m(&r.fixes) - 170.360_746_6).abs() < 1e-6,
        "{}",
        distance_m(&r.fixes)
    );
}

#[test]
fn decode_capture_uses_the_logger_clock() {
    use crossride::capture::{nmea::decode_capture, Capture};
    let line = "$GPRMC,000231.42,A,4829.0005,N,00022.0016,E,0.16,212.28,220899,,,A*59";
    let mut cap = Capture {
        nmea: parse_log(&format!("3.25\t{line}"), "x"),
        ..Capture::default()
    };
    cap.meta.logger_start_utc = "1999-08-22T00:02:28.000Z".into();
    assert_eq!(
        decode_capture(&cap).fixes[0].utc,
        utc("1999-08-22T00:02:31.420Z")
    );
    cap.meta.logger_start_utc = "2019-04-07T00:02:28.000Z".into();
    let r = decode_capture(&cap);
    assert_eq!(r.fixes[0].utc, utc("2019-04-07T00:02:31.420Z"));
    assert_eq!(r.fixes[0].t_s, Some(3.25));
}

#[test]
fn a_repeated_sentence_keeps_the_first() {
    let second = RMC.replacen("3959.1234", "3959.9999", 1);
    let r = run(&[s(RMC), s(&second)]);
    assert_eq!(r.fixes.len(), 1);
    assert!((r.fixes[0].lat_deg - (39.0 + 59.1234 / 60.0)).abs() < 1e-12);
    assert_eq!(r.dropped_count(DropReason::Duplicate), 1);
    assert_eq!(r.dropped[0].line, 2);
}

#[test]
fn a_glued_line_that_is_used_is_not_dropped() {
    // gp-320fw glues a GSA and an RMC into one line.
    let r = run(&[format!("{}{}", s("GPGSA,A,1,,,,,,,,,,,,,,,"), s(RMC))]);
    assert_eq!(r.fixes.len(), 1);
    assert!(r.dropped.is_empty(), "{:?}", r.dropped);
    assert_eq!(r.sentences_by_kind.get("GSA"), Some(&1));
}
