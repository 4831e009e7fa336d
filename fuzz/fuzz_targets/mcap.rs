//! MCAP reader on arbitrary bytes; a capture it returns must hold the
//! invariants of `fuzz/checks.rs`.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../checks.rs"]
mod checks;

fuzz_target!(|data: &[u8]| checks::mcap(data));
