//! NMEA text parser and the NMEA decoding layer on arbitrary bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let lines = crossride::capture::csv::parse_nmea_text(data);
    let report = crossride::capture::nmea::decode_with(&lines, &Default::default());
    // Every line read is counted; the report's own views must not panic.
    let _ = report.dropped_by_reason();
    let _ = report.valid_fixes();
    let _ = report.sentences();
    let _ = report.defects("fuzz.gps.nmea");
    let _ = crossride::capture::nmea::distance_m(&report.fixes);
});
