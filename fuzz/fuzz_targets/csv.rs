//! CSV pair reader on arbitrary bytes: the whole input as both the accel
//! CSV and the NMEA text, then the input split at its first 0xFF byte into
//! an accel part and an NMEA part.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../checks.rs"]
mod checks;

fuzz_target!(|data: &[u8]| checks::csv(data));
