//! CSV pair reader on arbitrary bytes: the whole input as both the accel
//! CSV and the NMEA text, then the input split at its first 0xFF byte into
//! an accel part and an NMEA part.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../checks.rs"]
mod checks;

fuzz_target!(|data: &[u8]| {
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
